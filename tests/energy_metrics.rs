//! The energy metrics and the metrics window, checked against physics and
//! against what the definitions imply, not against the code's own output:
//!
//! * the energy balance: ∫ Σ u_i φ̇_i dt over a window equals the change in
//!   kinetic energy plus the energy dissipated by friction, which is
//!   computed here independently (link velocities by walking the chain,
//!   friction in each link's own frame);
//! * the metrics do not depend on the output interval;
//! * the cost of transport does not depend on the unit of mass (scaling m,
//!   J, ct, cn, kp, kd by one factor leaves the book model's motion
//!   unchanged);
//! * a window outside the run, or more periods than fit, is an error.

mod common;

use common::energy::{friction_power, kinetic_energy};
use common::scenarios::{metrics_of, Discard};
use snake_core::integrate::Stepper;
use snake_core::{MetricsWindow, MetricsWindowError, RunError, Simulation};
use snake_scenario::run::{metrics_window, run_scenario, RunOptions};
use snake_scenario::FromScenario;
use snake_scenario::Scenario;

fn tight(mut s: Scenario) -> Scenario {
    s.solver.rtol = 1e-10;
    s.solver.atol = 1e-12;
    s
}

#[test]
fn joint_work_equals_kinetic_energy_change_plus_friction_losses() {
    for (links, form) in [(5, "links"), (8, "joints"), (3, "joints")] {
        let mut s = tight(Scenario::paper());
        s.robot.links = links;
        s.simulation.duration = 12.0;
        s.simulation.output_interval = 0.5;
        s = s
            .with_override_str(&format!("gait.applied_to={form}"), "test")
            .unwrap();
        let m = metrics_of(&s);
        let w = m.window;
        let work = m.mean_power * (w.end - w.start);

        // The same window, integrated independently step by step.
        let mut sim = Simulation::from_scenario(&s.to_valid("test").unwrap()).unwrap();
        let dim = sim.state().len();
        let mut y = vec![0.0; dim];
        let (mut dissipated, mut ke_start) = (0.0, None);
        let gauss = [
            (0.5 - 0.5 * (0.6f64).sqrt(), 5.0 / 18.0),
            (0.5, 8.0 / 18.0),
            (0.5 + 0.5 * (0.6f64).sqrt(), 5.0 / 18.0),
        ];
        while sim.time() < w.end {
            let t0 = sim.time();
            sim.step().unwrap();
            let t1 = sim.time().min(w.end);
            if ke_start.is_none() && t1 >= w.start {
                let obs_state = state_at(&mut sim, w.start, &mut y);
                ke_start = Some(kinetic_energy(&s, obs_state));
            }
            let (a, b) = (t0.max(w.start), t1);
            if b > a {
                for (node, weight) in gauss {
                    let st = state_at(&mut sim, a + node * (b - a), &mut y);
                    dissipated -= weight * (b - a) * friction_power(&s, st);
                }
            }
        }
        let end_state = state_at(&mut sim, w.end, &mut y).to_vec();
        let ke_change = kinetic_energy(&s, &end_state) - ke_start.unwrap();
        let balance = ke_change + dissipated;
        assert!(
            (work - balance).abs() <= 1e-7 * (1.0 + dissipated.abs()),
            "n = {links} ({form}): joint work {work} J vs ΔKE + losses {balance} J ({ke_change} + {dissipated})"
        );
        // The losses are real: the test is not 0 = 0.
        assert!(dissipated > 0.01, "{dissipated}");
        assert!(m.mean_absolute_power >= m.mean_power.abs());
        assert_eq!(m.energy, m.mean_absolute_power * (w.end - w.start));
        assert!(m.peak_torque >= m.rms_torque && m.rms_torque > 0.0);
    }
}

/// The state at `t` inside the simulation's last step (dense output).
fn state_at<'a>(sim: &mut Simulation, t: f64, y: &'a mut [f64]) -> &'a [f64] {
    sim.stepper().interpolate(t, y).unwrap();
    y
}

#[test]
fn metrics_do_not_depend_on_the_output_interval() {
    let mut base = Scenario::paper();
    base.simulation.duration = 20.0;
    let mut reference = None;
    for dt in [0.01, 0.37, 20.0] {
        let mut s = base.clone();
        s.simulation.output_interval = dt;
        let m = metrics_of(&s);
        match &reference {
            None => reference = Some(m),
            Some(r) => {
                for (a, b, what) in [
                    (m.mean_power, r.mean_power, "mean_power"),
                    (m.energy, r.energy, "energy"),
                    (m.rms_torque, r.rms_torque, "rms_torque"),
                    (m.peak_torque, r.peak_torque, "peak_torque"),
                    (
                        m.cost_of_transport.unwrap(),
                        r.cost_of_transport.unwrap(),
                        "cost_of_transport",
                    ),
                ] {
                    assert!(
                        (a - b).abs() <= 1e-12 * b.abs(),
                        "{what}: {a} vs {b} at Δt = {dt}"
                    );
                }
            }
        }
    }
}

#[test]
fn cost_of_transport_does_not_depend_on_the_unit_of_mass() {
    // The paper's link torque −cn·J·θ̇ is not homogeneous in the unit of
    // mass (cn·J scales with its square), so the invariance holds for the
    // book's model, which has none.
    let mut base = tight(Scenario::paper());
    base.simulation.duration = 10.0;
    base.friction.link_torque = false;
    base.friction.gravity = 3.7;
    let metrics = |factor: f64| {
        let mut s = base.clone();
        s.robot.mass *= factor;
        s.robot.inertia *= factor;
        s.friction.ct *= factor;
        s.friction.cn *= factor;
        s.controller.kp *= factor;
        s.controller.kd *= factor;
        metrics_of(&s)
    };
    let (one, scaled) = (metrics(1.0), metrics(7.5));
    let rel = |a: f64, b: f64| (a - b).abs() / b.abs();
    // The motion is the same; torques and energy scale with the factor.
    assert!(rel(scaled.mean_forward_velocity, one.mean_forward_velocity) < 1e-8);
    assert!(rel(scaled.energy, 7.5 * one.energy) < 1e-8);
    assert!(rel(scaled.peak_torque, 7.5 * one.peak_torque) < 1e-8);
    let (c1, c2) = (
        one.cost_of_transport.unwrap(),
        scaled.cost_of_transport.unwrap(),
    );
    assert!(rel(c2, c1) < 1e-8, "{c1} vs {c2}");
    // The definition: energy / (n m g d) with d the CM's travel over the
    // window, which is at most the travel over the whole run.
    let n = base.robot.links as f64;
    assert!(c1 >= one.energy / (n * 3.7 * one.distance));
}

#[test]
fn cost_of_transport_is_empty_when_the_snake_does_not_move() {
    // Isotropic friction: the CM stays put (exactly, up to rounding).
    let mut s = Scenario::paper();
    s.simulation.duration = 6.0;
    s.friction.ct = 3.0;
    s.friction.cn = 3.0;
    s.gait.amplitude_deg = 0.0;
    let m = metrics_of(&s);
    assert_eq!(m.cost_of_transport, None);
    assert_eq!(m.energy, 0.0);
}

#[test]
fn a_window_outside_the_run_is_an_error() {
    let s = Scenario::paper();
    let mut sim = Simulation::from_scenario(&s.to_valid("test").unwrap()).unwrap();
    let late = MetricsWindow {
        start: 50.0,
        end: 65.0,
        periods: 0,
    };
    let e = sim
        .run(&s.output_times(), Some(late), &mut Discard)
        .unwrap_err();
    assert!(
        matches!(e, RunError::Window(MetricsWindowError::OutsideRun { .. })),
        "{e}"
    );
    assert_eq!(sim.stats().accepted_steps, 0, "checked before any step");
    // More periods than fit: an error naming how many fit.
    let mut s = Scenario::paper();
    s.simulation.duration = 10.0;
    s.metrics.periods = Some(20);
    let e = metrics_window(&s, 0.0, None).unwrap_err();
    assert_eq!(
        e,
        MetricsWindowError::TooManyPeriods {
            requested: 20,
            fit: 4,
            period: 2.0 * std::f64::consts::PI / 3.0,
            duration: 10.0
        }
    );
    assert!(e.to_string().contains("only 4 whole gait period"), "{e}");
}

#[test]
fn a_resumed_run_gets_a_window_inside_its_own_span() {
    // A run resumed at t = 30 s for 30 s more averages over its own last
    // third, not over [41.15, 60] computed as if it had started at 0.
    let mut later = Scenario::paper();
    later.simulation.duration = 30.0;
    let window = metrics_window(&later, 30.0, None).unwrap();
    let period = 2.0 * std::f64::consts::PI / 3.0;
    assert_eq!(window.end, 60.0);
    assert_eq!(window.periods, (10.0 / period) as u32);
    assert!((window.start - (60.0 - window.periods as f64 * period)).abs() < 1e-12);
    assert!(window.check_inside(30.0, 60.0).is_ok());
    assert!(window.check_inside(55.0, 60.0).is_err());
}

#[test]
fn a_raised_cancel_flag_stops_the_run() {
    let flag = std::sync::atomic::AtomicBool::new(true);
    let options = RunOptions {
        cancel: Some(&flag),
        ..RunOptions::default()
    };
    let e = run_scenario(
        &Scenario::paper().to_valid("test").unwrap(),
        &options,
        &mut Discard,
    )
    .unwrap_err();
    assert!(
        matches!(e, RunError::Cancelled { time } if time == 0.0),
        "{e}"
    );
}
