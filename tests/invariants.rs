//! Properties every correct implementation has (docs/model.md, "Properties
//! the tests rely on"), checked along whole trajectories.

mod common;

use common::{chain_positions, chain_velocities, max_distance, Rng};
use snake_core::integrate::SolverOptions;
use snake_core::{Simulation, SnakeModel};
use snake_scenario::FromScenario;
use snake_scenario::Scenario;
use snake_scenario::{AppliedTo, ControllerKind};

fn tight() -> SolverOptions {
    SolverOptions {
        rtol: 1e-11,
        atol: 1e-13,
        ..SolverOptions::default()
    }
}

/// A simulation of `scenario` from `state` with `options`.
fn sim_from(scenario: &Scenario, state: &[f64], options: SolverOptions) -> Simulation {
    Simulation::new(
        scenario.to_valid("test").unwrap().build_model(),
        0.0,
        state,
        options,
    )
    .unwrap()
}

/// Linear momentum Σ m ṙ_i and angular momentum about the origin
/// Σ (J θ̇_i + m (x_i ẏ_i − y_i ẋ_i)), from the independent chain kinematics.
fn momenta(model: &SnakeModel, state: &[f64]) -> (f64, f64, f64) {
    let n = model.links();
    let p = *model.robot().params();
    let (x, y) = chain_positions(&state[0..n], p.half_length, state[n], state[n + 1]);
    let (xd, yd) = chain_velocities(
        &state[0..n],
        &state[n + 2..2 * n + 2],
        p.half_length,
        state[2 * n + 2],
        state[2 * n + 3],
    );
    let lin_x = p.mass * xd.iter().sum::<f64>();
    let lin_y = p.mass * yd.iter().sum::<f64>();
    let ang = (0..n)
        .map(|i| p.inertia * state[n + 2 + i] + p.mass * (x[i] * yd[i] - y[i] * xd[i]))
        .sum();
    (lin_x, lin_y, ang)
}

fn random_rates(rng: &mut Rng, n: usize, state: &mut [f64]) {
    for i in 0..n {
        state[n + 2 + i] = rng.range(-2.0, 2.0);
    }
}

#[test]
fn without_friction_and_torques_energy_is_conserved_and_the_cm_stays() {
    let mut rng = Rng::new(1);
    for n in [2, 3, 5, 8] {
        let mut scenario = Scenario::paper();
        scenario.robot.links = n as i64;
        scenario.friction.ct = 0.0;
        scenario.friction.cn = 0.0;
        scenario.controller.kp = 0.0;
        scenario.controller.kd = 0.0;
        let model = scenario.to_valid("test").unwrap().build_model();
        let mut state = model.rest_state();
        random_rates(&mut rng, n, &mut state);
        for i in 0..n {
            state[i] = rng.range(-0.5, 0.5);
        }
        let mut sim = sim_from(&scenario, &state, tight());
        let e0 = sim.model().kinetic_energy(sim.state());
        assert!(e0 > 1e-3, "the test needs motion");
        let (_, _, l0) = momenta(sim.model(), sim.state());
        for k in 1..=40 {
            sim.advance_to(k as f64 * 0.25).unwrap();
            let e = sim.model().kinetic_energy(sim.state());
            assert!(
                (e - e0).abs() < 1e-8 * e0,
                "n = {n}, t = {}: energy {e} vs {e0}",
                sim.time()
            );
            let s = sim.state();
            assert!(
                s[n].abs() < 1e-12 && s[n + 1].abs() < 1e-12,
                "CM moved: ({}, {})",
                s[n],
                s[n + 1]
            );
            let (_, _, l) = momenta(sim.model(), s);
            assert!(
                (l - l0).abs() < 1e-9 * (1.0 + l0.abs()),
                "angular momentum {l} vs {l0}"
            );
        }
    }
}

#[test]
fn without_friction_joint_torques_conserve_both_momenta() {
    // The joint torques are internal: with no ground contact, linear and
    // angular momentum are conserved while the gait drives the body.
    let mut rng = Rng::new(2);
    for (n, form) in [(4, AppliedTo::Links), (6, AppliedTo::Joints)] {
        let mut scenario = Scenario::paper();
        scenario.robot.links = n as i64;
        scenario.friction.ct = 0.0;
        scenario.friction.cn = 0.0;
        scenario.gait.applied_to = form;
        scenario.gait.offset_deg = 10.0;
        let model = scenario.to_valid("test").unwrap().build_model();
        let mut state = model.rest_state();
        random_rates(&mut rng, n, &mut state);
        state[2 * n + 2] = 0.1;
        state[2 * n + 3] = -0.05;
        let mut sim = sim_from(&scenario, &state, tight());
        let (px0, py0, l0) = momenta(sim.model(), sim.state());
        let mut torque_seen: f64 = 0.0;
        for k in 1..=40 {
            sim.advance_to(k as f64 * 0.25).unwrap();
            let t = sim.time();
            let s = sim.state().to_vec();
            let (px, py, l) = momenta(sim.model(), &s);
            assert!(
                (px - px0).abs() < 1e-10 && (py - py0).abs() < 1e-10,
                "linear momentum changed at t = {t}"
            );
            assert!(
                (l - l0).abs() < 1e-8 * (1.0 + l0.abs()),
                "angular momentum {l} vs {l0} at t = {t}"
            );
            // The CM moves uniformly.
            assert!((s[n] - 0.1 * t).abs() < 1e-9 && (s[n + 1] + 0.05 * t).abs() < 1e-9);
            torque_seen = torque_seen.max(
                sim.observe()
                    .torques
                    .iter()
                    .fold(0.0, |a, u| a.max(u.abs())),
            );
        }
        assert!(
            torque_seen > 1e-2,
            "the gait must actually apply torques: max |u| = {torque_seen}"
        );
    }
}

#[test]
fn isotropic_friction_keeps_the_cm_exactly_still() {
    for (n, c) in [(5, 1.0), (3, 0.2), (9, 4.0)] {
        let mut scenario = Scenario::paper();
        scenario.robot.links = n;
        scenario.friction.ct = c;
        scenario.friction.cn = c;
        let mut sim = Simulation::from_scenario(&scenario.to_valid("test").unwrap()).unwrap();
        let n = n as usize;
        let mut moved: f64 = 0.0;
        for k in 1..=40 {
            sim.advance_to(k as f64 * 0.5).unwrap();
            let s = sim.state();
            moved = moved.max(s[n].abs().max(s[n + 1].abs()));
            // …while the body itself undulates.
            assert!(k < 4 || sim.observe().phi.iter().any(|p| p.abs() > 0.1));
        }
        assert!(
            moved < 1e-12,
            "CM drifted {moved:e} m with isotropic friction"
        );
    }
}

#[test]
fn joint_constraints_hold_and_velocities_are_the_derivatives_of_positions() {
    // Positions and velocities of the model against the chain walk, and the
    // link velocities against central differences of the link positions
    // along the trajectory (this is where the paper's sign typo in Ẏ shows).
    let mut scenario = Scenario::paper();
    scenario.gait.applied_to = AppliedTo::Joints;
    scenario.gait.offset_deg = 15.0;
    let model = scenario.to_valid("test").unwrap().build_model();
    let n = model.links();
    let l = scenario.robot.half_length;
    let mut sim = Simulation::from_scenario(&scenario.to_valid("test").unwrap()).unwrap();
    sim.set_solver_options(tight()).unwrap();
    let dt = 1e-4;
    let (mut x, mut y) = (vec![0.0; n], vec![0.0; n]);
    let (mut xa, mut ya, mut xb, mut yb) = (vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    let (mut vx, mut vy) = (vec![0.0; n], vec![0.0; n]);
    for k in 1..=30 {
        let t = k as f64 * 0.7;
        sim.advance_to(t - dt).unwrap();
        let before = sim.state().to_vec();
        sim.advance_to(t).unwrap();
        let now = sim.state().to_vec();
        sim.advance_to(t + dt).unwrap();
        let after = sim.state().to_vec();
        let m = sim.model();
        m.link_positions(&now, &mut x, &mut y);
        let (cx, cy) = chain_positions(&now[0..n], l, now[n], now[n + 1]);
        for i in 0..n {
            assert!((x[i] - cx[i]).abs() < 1e-12 && (y[i] - cy[i]).abs() < 1e-12);
        }
        // Constraints: link ends meet.
        for i in 0..n - 1 {
            let gap_x = x[i] + l * now[i].cos() - (x[i + 1] - l * now[i + 1].cos());
            let gap_y = y[i] + l * now[i].sin() - (y[i + 1] - l * now[i + 1].sin());
            assert!(
                gap_x.abs() < 1e-12 && gap_y.abs() < 1e-12,
                "joint {i} open at t = {t}"
            );
        }
        let mean_x = x.iter().sum::<f64>() / n as f64;
        assert!((mean_x - now[n]).abs() < 1e-12);
        m.link_velocities(&now, &mut vx, &mut vy);
        m.link_positions(&before, &mut xb, &mut yb);
        m.link_positions(&after, &mut xa, &mut ya);
        for i in 0..n {
            let fdx = (xa[i] - xb[i]) / (2.0 * dt);
            let fdy = (ya[i] - yb[i]) / (2.0 * dt);
            assert!(
                (vx[i] - fdx).abs() < 1e-6,
                "ẋ_{i} = {} vs finite difference {fdx}",
                vx[i]
            );
            assert!(
                (vy[i] - fdy).abs() < 1e-6,
                "ẏ_{i} = {} vs finite difference {fdy}",
                vy[i]
            );
        }
    }
}

/// CM positions sampled every 0.5 s over 60 s at the given tolerances.
fn cm_track(scenario: &Scenario, rtol: f64, atol: f64) -> Vec<(f64, f64)> {
    let mut s = scenario.clone();
    s.solver.rtol = rtol;
    s.solver.atol = atol;
    s.simulation.output_interval = 0.5;
    let mut sim = Simulation::from_scenario(&s.to_valid("test").unwrap()).unwrap();
    let mut samples = Vec::new();
    sim.run(&s.output_times(), None, &mut samples).unwrap();
    samples.iter().map(|o| (o.px, o.py)).collect()
}

#[test]
fn results_converge_as_tolerances_tighten() {
    let scenario = Scenario::paper();
    let reference = cm_track(&scenario, 1e-12, 1e-14);
    let d10 = max_distance(&cm_track(&scenario, 1e-10, 1e-12), &reference);
    let d8 = max_distance(&cm_track(&scenario, 1e-8, 1e-10), &reference);
    let d6 = max_distance(&cm_track(&scenario, 1e-6, 1e-8), &reference);
    let d3 = max_distance(&cm_track(&scenario, 1e-3, 1e-6), &reference);
    eprintln!("max CM deviation from rtol 1e-12: 1e-3 → {d3:e}, 1e-6 → {d6:e}, 1e-8 → {d8:e}, 1e-10 → {d10:e}");
    assert!(d10 < 1e-8, "1e-10 vs 1e-12: {d10:e} m");
    assert!(d8 < 1e-6, "1e-8 vs 1e-12: {d8:e} m");
    assert!(
        d10 < d8 && d8 < d6,
        "errors must fall as tolerances tighten: {d6:e} {d8:e} {d10:e}"
    );
    // The default (ode45) tolerances give the trajectory to under a
    // millimetre over the paper's 60 s (about 0.2 mm measured).
    assert!(d3 < 1e-3, "defaults vs 1e-12: {d3:e} m");
}

#[test]
fn mirrored_gait_gives_the_mirrored_trajectory() {
    // Reflection y → −y, θ → −θ maps the model onto itself with α → −α and
    // γ → −γ. Any sign error between the x and y equations breaks this.
    for form in [AppliedTo::Links, AppliedTo::Joints] {
        let mut a = Scenario::paper();
        a.gait.applied_to = form;
        a.gait.offset_deg = 12.0;
        a.controller.kind = ControllerKind::PdReferenceRate;
        a.simulation.duration = 20.0;
        a.simulation.output_interval = 0.5;
        a.solver.rtol = 1e-10;
        a.solver.atol = 1e-12;
        let mut b = a.clone();
        b.gait.amplitude_deg = -a.gait.amplitude_deg;
        b.gait.offset_deg = -a.gait.offset_deg;
        let run = |s: &Scenario| {
            let mut sim = Simulation::from_scenario(&s.to_valid("test").unwrap()).unwrap();
            let mut samples = Vec::new();
            sim.run(&s.output_times(), None, &mut samples).unwrap();
            samples
        };
        let (ra, rb) = (run(&a), run(&b));
        let mut moved: f64 = 0.0;
        for (p, q) in ra.iter().zip(&rb) {
            assert!((p.px - q.px).abs() < 1e-8, "px {} vs {}", p.px, q.px);
            assert!((p.py + q.py).abs() < 1e-8, "py {} vs {}", p.py, q.py);
            assert!((p.heading + q.heading).abs() < 1e-8);
            moved = moved.max(p.px.abs());
        }
        assert!(
            moved > 0.5,
            "the snake must move for the test to mean anything"
        );
    }
}

#[test]
fn symmetric_gait_goes_straight_and_offset_steers() {
    // γ = 0: after the start-up transient the heading no longer drifts.
    // Joint form with γ ≠ 0: the heading turns steadily, the opposite way for −γ.
    let heading_drift = |form: AppliedTo, offset: f64| {
        let mut s = Scenario::paper();
        s.gait.applied_to = form;
        s.gait.offset_deg = offset;
        s.simulation.output_interval = 2.0 * std::f64::consts::PI / 3.0;
        s.simulation.duration = 30.0 * s.simulation.output_interval;
        let mut sim = Simulation::from_scenario(&s.to_valid("test").unwrap()).unwrap();
        let mut samples = Vec::new();
        sim.run(&s.output_times(), None, &mut samples).unwrap();
        // Heading sampled once per gait period: drift over the last 20 periods.
        samples[30].heading - samples[10].heading
    };
    for form in [AppliedTo::Links, AppliedTo::Joints] {
        let drift = heading_drift(form, 0.0);
        assert!(
            drift.abs() < 1e-3,
            "{form:?}, γ = 0: heading drifts {drift} rad over 20 periods"
        );
    }
    let left = heading_drift(AppliedTo::Joints, 10.0);
    let right = heading_drift(AppliedTo::Joints, -10.0);
    assert!(
        left.abs() > 0.3,
        "γ = 10° turns only {left} rad in 20 periods"
    );
    assert!(
        (left + right).abs() < 1e-6 * left.abs().max(1.0) + 1e-3,
        "±γ not opposite: {left} vs {right}"
    );
    // In the paper's link form γ cancels: no steering.
    let links = heading_drift(AppliedTo::Links, 10.0);
    assert!(links.abs() < 1e-3, "link form must not steer: {links}");
}

#[test]
fn paper_scenario_moves_forward_along_x() {
    let scenario = Scenario::paper();
    let mut sim = Simulation::from_scenario(&scenario.to_valid("test").unwrap()).unwrap();
    let mut s = scenario;
    s.simulation.output_interval = 1.0;
    let mut samples = Vec::new();
    sim.run(&s.output_times(), None, &mut samples).unwrap();
    let last = samples.last().unwrap();
    assert!(last.px > 1.0, "px(60) = {}", last.px);
    assert!(last.py.abs() < 0.1 * last.px, "py(60) = {}", last.py);
}
