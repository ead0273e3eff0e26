//! Actuators, joint limits, the gait's ramp and ILOS (issue 31, issue 27's
//! ILOS), checked against closed forms, hand formulas written here and
//! energy balances, not against the code's own output:
//!
//! * the torque lag's step response is u0 (1 − e^(−t/τ_m));
//! * every applied torque of a run lies inside the torque–speed envelope
//!   and the power limit, written here again from the motor's data, and
//!   the limits bind (the check is not vacuous);
//! * a joint driven into its stop stays within φ_max plus the stated
//!   overshoot, the stop contact is located as an event (no step
//!   straddles its onset or end), and joint work = ΔKE + ground losses +
//!   the stops' loss, each computed here independently;
//! * with a ramp the torque at t = 0 is zero and no torque of the run
//!   exceeds the steady-state peak (without it, the start does);
//! * ILOS on the straight path with no side force converges like LOS;
//! * the model applies the envelope and the power limit as computed by hand
//!   in all four quadrants of (u, φ̇), with and without the flat limit;
//! * the CSV's stop-torque columns are the stop law and integrate to the
//!   stops' loss;
//! * the stiff method (with the analytic Jacobian for every actuator
//!   option, finite differences on a slope) agrees with Dormand–Prince.

mod common;

use common::energy::{friction_power, kinetic_energy};
use common::samples_of;
use snake_core::integrate::{OdeSystem, Stepper};
use snake_core::{Metrics, Observation, Simulation};
use snake_scenario::run::{run_scenario, RunOptions};
use snake_scenario::FromScenario;
use snake_scenario::Scenario;

fn paper(sets: &[&str]) -> Scenario {
    Scenario::paper().with_overrides_str(sets, "test").unwrap()
}

fn metrics_of(s: &Scenario) -> Metrics {
    run_scenario(
        &s.to_valid("test").unwrap(),
        &RunOptions::default(),
        &mut Vec::<Observation>::new(),
    )
    .unwrap()
    .report
    .metrics
    .unwrap()
}

/// A constant external torque through a first-order lag: the applied
/// torque is u0 (1 − e^(−t/τ)) whatever the body does.
#[test]
fn the_torque_lag_has_the_first_order_step_response() {
    let tau = 0.05;
    let s = paper(&[
        "controller.kind=external",
        &format!("actuator.time_constant={tau}"),
        "simulation.duration=0.3",
        "simulation.output_interval=0.01",
        "solver.rtol=1e-10",
        "solver.atol=1e-12",
    ]);
    let valid = s.to_valid("test").unwrap();
    let mut sim = Simulation::from_scenario(&valid).unwrap();
    assert_eq!(sim.state().len(), 2 * 5 + 4 + 4, "four lag states");
    let u0 = [0.3, -0.2, 0.05, 0.4];
    sim.set_external_torques(&u0).unwrap();
    let mut worst = 0.0f64;
    for k in 1..=30 {
        let t = 0.01 * k as f64;
        sim.advance_to(t).unwrap();
        let u = sim.observe().torques.clone();
        for (ui, u0i) in u.iter().zip(u0) {
            let exact = u0i * (1.0 - (-t / tau).exp());
            worst = worst.max((ui - exact).abs());
        }
    }
    assert!(worst < 1e-8, "lag off its closed form by {worst} N·m");
    // Without the lag the torque is u0 at once.
    let mut s2 = s.clone();
    s2.actuator.time_constant = None;
    let mut sim = Simulation::from_scenario(&s2.to_valid("test").unwrap()).unwrap();
    sim.set_external_torques(&u0).unwrap();
    sim.advance_to(0.01).unwrap();
    assert_eq!(sim.observe().torques, u0);
}

/// The envelope written again from the motor's data (τ_stall, ω_0, P_max).
fn envelope_bound(u: f64, rate: f64, stall: f64, w0: f64, p: Option<f64>) -> f64 {
    let mut b = if u * rate > 0.0 {
        (stall * (1.0 - rate.abs() / w0)).max(0.0)
    } else {
        stall
    };
    if let Some(p) = p {
        if rate != 0.0 {
            b = b.min(p / rate.abs());
        }
    }
    b
}

/// Every applied torque of the paper gait with a weak motor lies in the
/// envelope (and under the power limit), with and without a lag; the
/// limits bind for part of the run.
#[test]
fn applied_torques_stay_inside_the_envelope_for_every_controller() {
    let (stall, w0, p) = (0.3, 2.0, 0.15);
    for extra in [
        &[][..],
        &["actuator.time_constant=0.02"][..],
        &["controller.kind=pd_reference_rate"][..],
        &[
            "controller.kind=feedback_linearizing",
            "controller.kp=20",
            "controller.kd=5",
        ][..],
    ] {
        let mut sets = vec!["simulation.duration=8", "simulation.output_interval=0.005"];
        let motor = [
            format!("actuator.stall_torque={stall}"),
            format!("actuator.no_load_speed={w0}"),
            format!("actuator.max_power={p}"),
        ];
        sets.extend(motor.iter().map(String::as_str));
        sets.extend(extra);
        let s = paper(&sets);
        let obs = samples_of(&s);
        let (mut binding, mut worst) = (0usize, 0.0f64);
        for o in &obs {
            for i in 0..4 {
                let rate = o.theta_rate[i] - o.theta_rate[i + 1];
                let u = o.torques[i];
                let b = envelope_bound(u, rate, stall, w0, Some(p));
                worst = worst.max(u.abs() - b);
                if (u.abs() - b).abs() < 1e-12 {
                    binding += 1;
                }
            }
        }
        assert!(
            worst <= 1e-12,
            "{extra:?}: a torque {worst} N·m outside the envelope"
        );
        assert!(
            binding > 50,
            "{extra:?}: the limit bound at only {binding} samples"
        );
        let m = metrics_of(&s);
        assert!(
            m.time_at_torque_limit > 0.5,
            "{extra:?}: {}",
            m.time_at_torque_limit
        );
        assert!(m.peak_power_run <= p * (1.0 + 1e-9), "{}", m.peak_power_run);
        assert!(m.peak_torque_run <= stall * (1.0 + 1e-12));
    }
}

/// The model's applied torques in all four quadrants of (u, φ̇), against
/// values computed by hand from the motor's data: τ_stall = 2 N·m,
/// ω_0 = 10 rad/s, P_max = 3 W, demanded |u| = 5 N·m (external control),
/// joint speeds 4, −4, 1, −1 rad/s.
///
/// * driving at 4 rad/s: line 2·(1 − 0.4) = 1.2, power 3/4 = 0.75: 0.75;
/// * braking at 4 rad/s: stall 2, power 0.75: 0.75;
/// * driving at 1 rad/s: line 1.8, power 3: 1.8;
/// * braking at 1 rad/s: stall 2, power 3: 2;
///
/// and with `controller.max_torque = 1.5` in front: min(1.5, bound).
#[test]
fn the_model_applies_the_envelope_in_all_four_quadrants() {
    let rates = [4.0, -4.0, 1.0, -1.0];
    // θ̇ with θ̇_5 = 0 and φ̇_i = θ̇_i − θ̇_(i+1) = rates[i].
    let mut theta_rate = [0.0; 5];
    for i in (0..4).rev() {
        theta_rate[i] = rates[i] + theta_rate[i + 1];
    }
    for (flat, sign) in [
        (None, 1.0),
        (None, -1.0),
        (Some(1.5), 1.0),
        (Some(1.5), -1.0),
    ] {
        let mut sets = vec![
            "controller.kind=external".to_string(),
            "actuator.stall_torque=2".to_string(),
            "actuator.no_load_speed=10".to_string(),
            "actuator.max_power=3".to_string(),
        ];
        if let Some(l) = flat {
            sets.push(format!("controller.max_torque={l}"));
        }
        let valid = Scenario::paper()
            .with_overrides_str(&sets, "test")
            .unwrap()
            .to_valid("test")
            .unwrap();
        let mut model = valid.build_model();
        let mut y = model.rest_state();
        y[7..12].copy_from_slice(&theta_rate);
        model.set_external_torques(&[5.0 * sign; 4]).unwrap();
        let mut u = [0.0; 4];
        model.joint_torques(0.0, &y, &mut u);
        // sign = +1: quadrants I, IV, I, IV; sign = −1: III, II, III, II.
        let by_hand = if sign > 0.0 {
            [0.75, 0.75, 1.8, 2.0]
        } else {
            [0.75, 0.75, 2.0, 1.8]
        };
        for i in 0..4 {
            let expected = sign * flat.map_or(by_hand[i], |l: f64| l.min(by_hand[i]));
            assert!(
                (u[i] - expected).abs() < 1e-14,
                "flat {flat:?}, u = {}, φ̇ = {}: {} vs {expected}",
                5.0 * sign,
                rates[i],
                u[i]
            );
        }
    }
}

/// The stop torque written again: −sign(φ) max(0, k δ (1 + c δ̇)).
fn stop_torque(phi: f64, rate: f64, max: f64, k: f64, c: f64) -> f64 {
    let depth = phi.abs() - max;
    if depth <= 0.0 {
        return 0.0;
    }
    let s = phi.signum();
    -s * (k * depth * (1.0 + c * s * rate)).max(0.0)
}

/// The paper gait asks for 30° joint angles; stops at 20° hold them
/// within the stated overshoot (0.5° at the default stiffness 1e4 N·m/rad,
/// 1.5° at 1e3), the overshoot of an impact falls as 1/√k, and the
/// contacts are located as events.
#[test]
fn a_joint_driven_into_its_stop_stays_within_the_overshoot() {
    let max = 20.0f64;
    let mut overshoots = Vec::new();
    for (k, allowed_deg) in [(None, 0.5), (Some(1e3), 1.5)] {
        let mut sets = vec![
            format!("joints.max_angle_deg={max}"),
            "simulation.duration=12".to_string(),
        ];
        if let Some(k) = k {
            sets.push(format!("joints.stop_stiffness={k}"));
        }
        let s = Scenario::paper().with_overrides_str(&sets, "test").unwrap();
        let m = metrics_of(&s);
        let over = m.max_joint_angle_run.to_degrees() - max;
        assert!(over > 0.0, "the gait must reach the stop ({over}°)");
        assert!(over < allowed_deg, "k = {k:?}: {over}° past the stop");
        overshoots.push(over);
        // Free joints reach the gait's amplitude, well past the stop.
        let free = metrics_of(&paper(&["simulation.duration=12"]));
        assert!(free.max_joint_angle_run.to_degrees() > max + 5.0);

        // No accepted step has a contact onset or end strictly inside it.
        let mut sim = Simulation::from_scenario(&s.to_valid("test").unwrap()).unwrap();
        let dim = sim.state().len();
        let mut y = vec![0.0; dim];
        let phi_max = max.to_radians();
        let side = |y: &[f64], j: usize| (y[j] - y[j + 1]).abs() > phi_max;
        let mut contacts = 0;
        while sim.time() < 6.0 {
            sim.step().unwrap();
            let (t0, t1) = (sim.stepper().t_previous(), sim.time());
            for j in 0..4 {
                let mut sides = Vec::new();
                for q in 1..10 {
                    sim.stepper()
                        .interpolate(t0 + (t1 - t0) * q as f64 / 10.0, &mut y)
                        .unwrap();
                    sides.push(side(&y, j));
                }
                assert!(
                    sides.iter().all(|&s| s == sides[0]),
                    "joint {j}: a stop contact begins or ends inside [{t0}, {t1}]"
                );
                contacts += usize::from(sides[0]);
            }
        }
        assert!(contacts > 10);
    }
    // An impact's overshoot v·√(I/k): a tenth of the stiffness, √10 ≈ 3.2
    // times the overshoot.
    let ratio = overshoots[1] / overshoots[0];
    assert!((2.5..4.0).contains(&ratio), "overshoot ratio {ratio}");
}

/// Joint work over the window = ΔKE + ground losses + the stops' loss
/// (each integrated here from the dense output with tests/common/energy.rs's
/// independent formulas),
/// and the `stop_loss` metric is that loss.
#[test]
fn the_energy_balance_closes_with_the_stops_loss() {
    let (max, k, c) = (20.0f64, 1e4, 0.5);
    let s = paper(&[
        "joints.max_angle_deg=20",
        "simulation.duration=12",
        "solver.rtol=1e-10",
        "solver.atol=1e-12",
    ]);
    let m = metrics_of(&s);
    let w = m.window;
    let work = m.mean_power * (w.end - w.start);
    let mut sim = Simulation::from_scenario(&s.to_valid("test").unwrap()).unwrap();
    let mut y = vec![0.0; sim.state().len()];
    let gauss = [
        (0.5 - 0.5 * 0.6f64.sqrt(), 5.0 / 18.0),
        (0.5, 8.0 / 18.0),
        (0.5 + 0.5 * 0.6f64.sqrt(), 5.0 / 18.0),
    ];
    let (mut ground, mut stops, mut ke0) = (0.0, 0.0, None);
    while sim.time() < w.end {
        let t0 = sim.time();
        sim.step().unwrap();
        let t1 = sim.time().min(w.end);
        if ke0.is_none() && t1 >= w.start {
            sim.stepper().interpolate(w.start, &mut y).unwrap();
            ke0 = Some(kinetic_energy(&s, &y));
        }
        let (a, b) = (t0.max(w.start), t1);
        if b > a {
            for (node, weight) in gauss {
                sim.stepper()
                    .interpolate(a + node * (b - a), &mut y)
                    .unwrap();
                ground -= weight * (b - a) * friction_power(&s, &y);
                for i in 0..4 {
                    let (phi, rate) = (y[i] - y[i + 1], y[7 + i] - y[7 + i + 1]);
                    stops -=
                        weight * (b - a) * stop_torque(phi, rate, max.to_radians(), k, c) * rate;
                }
            }
        }
    }
    sim.stepper().interpolate(w.end, &mut y).unwrap();
    let dke = kinetic_energy(&s, &y) - ke0.unwrap();
    let balance = dke + ground + stops;
    assert!(stops > 1e-3, "the stops must take energy: {stops} J");
    assert!(
        (work - balance).abs() < 1e-6 * work.abs(),
        "joint work {work} J vs ΔKE + ground + stops {balance} J ({dke} + {ground} + {stops})"
    );
    assert!(
        (m.stop_loss - stops).abs() < 1e-6 * stops,
        "{} vs {stops}",
        m.stop_loss
    );
}

/// With a ramp over two periods the torque at t = 0 is zero and no
/// torque of the run exceeds the steady-state (window) peak by more than
/// 1.5 % (measured: 1.3 % in the link form, 0.7 % in the joint form; the
/// body's start from rest, not the ramp, makes that last bit); without it
/// the start-up transient peaks at about a hundred times the steady peak.
#[test]
fn a_ramped_gait_starts_at_zero_torque_and_never_exceeds_its_steady_peak() {
    let period = 2.0 * std::f64::consts::PI / 3.0;
    for form in ["links", "joints"] {
        let ramped = paper(&[
            &format!("gait.ramp_time={}", 2.0 * period),
            &format!("gait.applied_to={form}"),
            "simulation.duration=30",
        ]);
        let obs = samples_of(&ramped);
        assert_eq!(obs[0].t, 0.0);
        assert!(
            obs[0].torques.iter().all(|&u| u == 0.0),
            "{:?}",
            obs[0].torques
        );
        let m = metrics_of(&ramped);
        assert!(
            m.peak_torque_run <= m.peak_torque * 1.015,
            "{form}: run peak {} > steady peak {}",
            m.peak_torque_run,
            m.peak_torque
        );
        let abrupt = metrics_of(&paper(&[
            &format!("gait.applied_to={form}"),
            "simulation.duration=30",
        ]));
        assert!(
            abrupt.peak_torque_run > 50.0 * abrupt.peak_torque,
            "{form}: {} vs {}",
            abrupt.peak_torque_run,
            abrupt.peak_torque
        );
        // The steady state is the same gait's.
        assert!((m.mean_forward_velocity / abrupt.mean_forward_velocity - 1.0).abs() < 0.02);
    }
}

/// The optimiser's fastest gait under a 1 N·m whole-run torque
/// constraint (docs/optimization.md), re-run with a real 1 N·m limit,
/// keeps its speed to 1 %.
#[test]
fn the_constrained_optimum_keeps_its_speed_under_a_real_limit() {
    let best = Scenario::from_toml_str(
        include_str!("../configs/optimize_speed_best.toml"),
        "optimize_speed_best.toml",
    )
    .unwrap();
    let free = metrics_of(&best);
    assert!(
        free.peak_torque_run <= 1.0 + 1e-6,
        "{}",
        free.peak_torque_run
    );
    let limited = metrics_of(
        &best
            .with_override_str("controller.max_torque=1", "test")
            .unwrap(),
    );
    let ratio = limited.mean_forward_velocity / free.mean_forward_velocity;
    assert!((ratio - 1.0).abs() < 0.01, "speed ratio {ratio}");
}

/// With no side force, ILOS converges to the straight path like LOS:
/// from 1 m off it, both are within 5 cm over the last 40 s of 120 s
/// (ILOS more slowly: its integral state winds up while far off).
#[test]
fn ilos_and_los_converge_alike_on_a_straight_path() {
    let run = |kind: &str| {
        let s = paper(&[
            "gait.applied_to=joints",
            &format!("guidance.kind={kind}"),
            "guidance.waypoints=[[0.0, 0.0], [100.0, 0.0]]",
            "initial.py=1.0",
            "simulation.duration=120",
            "simulation.output_interval=0.1",
            "metrics.periods=19",
        ]);
        (metrics_of(&s), samples_of(&s))
    };
    let (los, _) = run("path");
    let (ilos, obs) = run("integral_path");
    let (e_los, e_ilos) = (
        los.cross_track_error_final.unwrap(),
        ilos.cross_track_error_final.unwrap(),
    );
    assert!(
        e_los.abs() < 0.05 && e_ilos.abs() < 0.05,
        "{e_los} {e_ilos}"
    );
    let (r_los, r_ilos) = (
        los.cross_track_error_rms.unwrap(),
        ilos.cross_track_error_rms.unwrap(),
    );
    assert!(r_los < 0.05 && r_ilos < 0.05, "{r_los} {r_ilos}");
    // The integral state grew while the snake was left of the path.
    let y = obs
        .iter()
        .map(|o| o.integral_state.unwrap())
        .fold(0.0, f64::max);
    assert!(y > 0.1, "{y}");
    assert!(obs.iter().all(|o| o.integral_state.unwrap().is_finite()));
}

/// Every actuator option has the analytic Jacobian (tests/jacobian.rs
/// checks it against central differences), and Rodas5P with it agrees with
/// Dormand–Prince; a world is the documented fallback (finite
/// differences), and agrees too.
#[test]
fn the_stiff_method_agrees_with_dopri5_for_every_actuator_option() {
    for (set, analytic) in [
        (
            &["actuator.stall_torque=0.3", "actuator.no_load_speed=2"][..],
            true,
        ),
        (
            &["actuator.max_power=0.2", "controller.max_torque=0.4"][..],
            true,
        ),
        (&["actuator.time_constant=0.005"][..], true),
        (
            &["joints.max_angle_deg=20", "joints.stop_stiffness=1000"][..],
            true,
        ),
        (&["gait.ramp_time=3"][..], true),
        (
            &[
                "gait.applied_to=joints",
                "guidance.kind=integral_path",
                "guidance.waypoints=[[0.0, 0.0], [5.0, 1.0]]",
            ][..],
            true,
        ),
        (&["terrain.slope_deg=3"][..], false),
    ] {
        let mut sets = vec![
            "simulation.duration=5",
            "solver.rtol=1e-9",
            "solver.atol=1e-11",
        ];
        sets.extend(set);
        let s = paper(&sets);
        let valid = s.to_valid("test").unwrap();
        let mut model = valid.build_model();
        let y = valid.initial_state(&model);
        let dim = y.len();
        let mut dydt = vec![0.0; dim];
        model.rhs(0.5, &y, &mut dydt);
        let (mut jac, mut dfdt) = (vec![0.0; dim * dim], vec![0.0; dim]);
        assert_eq!(
            model.jacobian(0.5, &y, &dydt, dim, &mut jac, &mut dfdt),
            analytic,
            "{set:?}"
        );
        let end = |method: &str| {
            let s = s
                .with_override_str(&format!("solver.method={method}"), "t")
                .unwrap();
            let mut sim = Simulation::from_scenario(&s.to_valid("t").unwrap()).unwrap();
            sim.advance_to(5.0).unwrap();
            sim.state().to_vec()
        };
        let (a, b) = (end("dopri5"), end("stiff"));
        let diff = a
            .iter()
            .zip(&b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max);
        assert!(diff < 1e-5, "{set:?}: dopri5 and stiff differ by {diff}");
    }
}

/// The CSV's `stop_torque_*` columns (present only with `[joints]`) are
/// the stop law at each row's joint angle and rate, written here again,
/// and the stop power they give, Σ τ_s,i φ̇ᵢ from the CSV's own columns,
/// integrates over the window to −`stop_loss`.
#[test]
fn the_stop_torque_columns_integrate_to_the_stop_loss() {
    use snake_io::record::{ColumnSelection, CsvWriter, GuidanceColumns};
    let (max, k, c) = (20.0f64.to_radians(), 1e4, 0.5);
    let s = paper(&[
        "joints.max_angle_deg=20",
        "simulation.duration=12",
        "simulation.output_interval=1e-4",
        "solver.rtol=1e-10",
        "solver.atol=1e-12",
    ]);
    let m = metrics_of(&s);
    let columns = ColumnSelection::all(5, GuidanceColumns::None).with_stop_columns(5, true);
    let mut csv = CsvWriter::with_columns(Vec::new(), &columns).unwrap();
    for o in samples_of(&s) {
        csv.write(&o).unwrap();
    }
    let text = String::from_utf8(csv.finish().unwrap()).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let at = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let stop: Vec<usize> = (1..=4).map(|i| at(&format!("stop_torque_{i}"))).collect();
    assert_eq!(stop, (header.len() - 4..header.len()).collect::<Vec<_>>());
    let (phi, rate): (Vec<usize>, Vec<usize>) = (
        (1..=4).map(|i| at(&format!("phi_{i}"))).collect(),
        (1..=5).map(|i| at(&format!("dtheta_{i}"))).collect(),
    );
    let (w, mut loss, mut last, mut engaged) = (m.window, 0.0, None, 0);
    for line in lines {
        let v: Vec<f64> = line.split(',').map(|x| x.parse().unwrap()).collect();
        let mut power = 0.0;
        for i in 0..4 {
            let r = v[rate[i]] - v[rate[i + 1]];
            let tau = v[stop[i]];
            let expected = stop_torque(v[phi[i]], r, max, k, c);
            assert!(
                (tau - expected).abs() <= 1e-9 * (1.0 + expected.abs()),
                "t = {}: stop torque {tau} vs {expected}",
                v[0]
            );
            engaged += usize::from(tau != 0.0);
            power += tau * r;
        }
        let t = v[0];
        if t >= w.start && t <= w.end {
            if let Some((t0, p0)) = last {
                loss -= 0.5 * (t - t0) * (power + p0);
            }
            last = Some((t, power));
        }
    }
    assert!(engaged > 1000, "{engaged}");
    assert!(
        (loss - m.stop_loss).abs() < 2e-3 * m.stop_loss,
        "∫ stop power from the CSV {loss} J vs stop_loss {} J",
        m.stop_loss
    );
    // Without stops the table has no such column.
    let plain = ColumnSelection::all(5, GuidanceColumns::None);
    assert!(plain.names().iter().all(|n| !n.starts_with("stop_torque")));
}

/// Bad values of every new key are errors naming the key.
#[test]
fn bad_values_name_their_key() {
    for (set, key) in [
        ("actuator.stall_torque=-1", "actuator.stall_torque"),
        ("actuator.stall_torque=0", "actuator.stall_torque"),
        ("actuator.no_load_speed=3", "actuator.no_load_speed"),
        ("actuator.max_power=nan", "actuator.max_power"),
        ("actuator.time_constant=inf", "actuator.time_constant"),
        ("actuator.time_constant=1e9", "actuator.time_constant"),
        ("joints.max_angle_deg=0", "joints.max_angle_deg"),
        ("joints.max_angle_deg=180", "joints.max_angle_deg"),
        ("joints.stop_stiffness=-5", "joints.stop_stiffness"),
        ("joints.stop_stiffness=1e300", "joints.stop_stiffness"),
        ("joints.stop_damping=-1", "joints.stop_damping"),
        ("gait.ramp_time=-1", "gait.ramp_time"),
        ("gait.ramp_time=1e300", "gait.ramp_time"),
        ("guidance.integral_gain=0", "guidance.integral_gain"),
        ("guidance.integral_gain=-0.2", "guidance.integral_gain"),
    ] {
        let e = Scenario::paper()
            .with_override_str(set, "--set")
            .unwrap_err()
            .to_string();
        assert!(e.contains(key), "{set}: {e}");
    }
    let text = "[actuator]\nstall_torque = 1.0\nno_load_speed = -2.0\n";
    let e = Scenario::from_toml_str(text, "motor.toml")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("motor.toml:3") && e.contains("actuator.no_load_speed"),
        "{e}"
    );
    let e = Scenario::from_toml_str("[joints]\nmax_angel_deg = 10\n", "j.toml")
        .unwrap_err()
        .to_string();
    assert!(e.contains("max_angle_deg"), "{e}");
}
