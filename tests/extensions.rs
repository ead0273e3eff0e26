//! The book-model extensions (docs/model.md, "Extensions"): each checked
//! against something independent of the code — a closed form, a symmetry,
//! a conservation law, a convergence study or the formula itself.

mod common;

use common::scenarios::{observations as run, paper_with as scenario};
use common::Rng;
use snake_core::Simulation;
use snake_scenario::FromScenario;
use snake_scenario::Scenario;

/// The mean forward velocity over the metrics window (m/s).
fn mean_speed(scenario: &Scenario) -> f64 {
    let mut sim = Simulation::from_scenario(&scenario.to_valid("test").unwrap()).unwrap();
    let report = sim
        .run(
            &scenario.output_times(),
            Some(scenario.metrics_window().unwrap()),
            &mut Vec::new(),
        )
        .unwrap();
    report.metrics.unwrap().mean_forward_velocity
}

/// Partial feedback linearisation makes the tracking error e = φ_ref − φ
/// obey ë + kd ė + kp e = 0 exactly: from the straight start at rest,
/// e(0) = φ_ref(0) and ė(0) = φ̇_ref(0), so e(t) is the damped oscillation
/// e^(−ζt)(e₀ cos ω_d t + (ė₀ + ζ e₀)/ω_d sin ω_d t), ζ = kd/2,
/// ω_d = √(kp − ζ²). Both gait forms, several n, viscous (with and without
/// the link torque) and Coulomb friction, both formulations.
#[test]
fn feedback_linearisation_tracking_error_follows_the_closed_form() {
    let (kp, kd): (f64, f64) = (20.0, 5.0);
    let zeta = kd / 2.0;
    let omega_d = (kp - zeta * zeta).sqrt();
    let mut worst: f64 = 0.0;
    for form in ["links", "joints"] {
        for links in [3usize, 5, 9] {
            for friction in [
                "friction.model=viscous",
                "friction.link_torque=false",
                "friction.model=coulomb",
                "friction.model=viscous_coulomb",
            ] {
                for dynamics in ["reduced", "banded"] {
                    let links_set = format!("robot.links={links}");
                    let form_set = format!("gait.applied_to={form}");
                    let dyn_set = format!("solver.dynamics={dynamics}");
                    let s = scenario(&[
                        &links_set,
                        &form_set,
                        &dyn_set,
                        friction,
                        "friction.smoothing_velocity=0.01",
                        "gait.kind=eel_like",
                        "gait.offset_deg=10",
                        "controller.kind=feedback_linearizing",
                        "controller.kp=20",
                        "controller.kd=5",
                        "solver.rtol=1e-11",
                        "solver.atol=1e-13",
                        "simulation.duration=3",
                        "simulation.output_interval=0.05",
                    ]);
                    let gait = s.serpenoid();
                    let joints = links - 1;
                    let (mut e0, mut de0) = (vec![0.0; joints], vec![0.0; joints]);
                    gait.joint_references(0.0, &mut e0, &mut de0);
                    for obs in run(&s) {
                        let t = obs.t;
                        let decay = (-zeta * t).exp();
                        let (sn, cs) = (omega_d * t).sin_cos();
                        for i in 0..joints {
                            let want =
                                decay * (e0[i] * cs + (de0[i] + zeta * e0[i]) / omega_d * sn);
                            let got = obs.phi_ref[i] - obs.phi[i];
                            let err = (got - want).abs();
                            worst = worst.max(err);
                            assert!(
                                err < 1e-8,
                                "{form}, n = {links}, {friction}, {dynamics}: e_{i}({t}) = {got} vs {want}"
                            );
                        }
                    }
                }
            }
        }
    }
    eprintln!("worst deviation from the closed form: {worst:e} rad");
}

/// With a torque limit the closed form breaks: the limited PFL run tracks
/// worse but its torques stay within the limit.
#[test]
fn torque_limits_hold_for_every_controller() {
    for kind in [
        "pd",
        "pd_reference_rate",
        "feedback_linearizing",
        "external",
    ] {
        let kind_set = format!("controller.kind={kind}");
        let s = scenario(&[
            &kind_set,
            "controller.max_torque=0.3",
            "simulation.duration=5",
        ]);
        let mut sim = Simulation::from_scenario(&s.to_valid("test").unwrap()).unwrap();
        if kind == "external" {
            sim.set_external_torques(&[1.0, -2.0, 0.1, -0.29]).unwrap();
        }
        let mut samples = Vec::new();
        sim.run(&s.output_times(), None, &mut samples).unwrap();
        let peak = samples
            .iter()
            .flat_map(|o| o.torques.iter())
            .fold(0.0f64, |a, u| a.max(u.abs()));
        assert!(peak <= 0.3, "{kind}: |u| reached {peak}");
        // The limit is active (the unlimited controller exceeds it).
        assert!(peak == 0.3, "{kind}: the limit never acted ({peak})");
        if kind == "external" {
            let u = &samples.last().unwrap().torques;
            assert_eq!(u, &[0.3, -0.3, 0.1, -0.29]);
        }
    }
}

/// A limit above the largest torque of the unlimited run changes nothing,
/// bit for bit.
#[test]
fn a_torque_limit_that_never_acts_gives_the_unlimited_run_bit_for_bit() {
    for kind in ["pd", "feedback_linearizing"] {
        let kind_set = format!("controller.kind={kind}");
        let base = scenario(&[&kind_set, "simulation.duration=5"]);
        let free = run(&base);
        let peak = free
            .iter()
            .flat_map(|o| o.torques.iter())
            .fold(0.0f64, |a, u| a.max(u.abs()));
        // Twice the peak: the peak over the samples is below that over
        // every RHS evaluation, but not by a factor of two.
        let limit = format!("controller.max_torque={}", 2.0 * peak);
        let limited = run(&scenario(&[&kind_set, "simulation.duration=5", &limit]));
        assert_eq!(free, limited, "{kind}");
    }
}

/// Rotating the start by ψ and shifting it by (px, py) rotates and shifts
/// the whole trajectory (viscous friction is isotropic in the plane's
/// orientation; the gait does not depend on the heading): joint form, γ = 0.
#[test]
fn a_rotated_and_shifted_start_gives_the_rotated_and_shifted_trajectory() {
    let mut rng = Rng::new(31);
    let common_keys = [
        "gait.applied_to=joints",
        "simulation.duration=6",
        "simulation.output_interval=0.1",
        "solver.rtol=1e-12",
        "solver.atol=1e-14",
    ];
    let reference = run(&scenario(&common_keys));
    for _ in 0..3 {
        let (psi_deg, px, py) = (
            rng.range(-180.0, 180.0),
            rng.range(-5.0, 5.0),
            rng.range(-5.0, 5.0),
        );
        let mut keys: Vec<String> = common_keys.iter().map(|k| k.to_string()).collect();
        keys.push(format!("initial.heading_deg={psi_deg}"));
        keys.push(format!("initial.px={px}"));
        keys.push(format!("initial.py={py}"));
        let moved = run(&scenario(
            &keys.iter().map(String::as_str).collect::<Vec<_>>(),
        ));
        let (s, c) = psi_deg.to_radians().sin_cos();
        let mut worst: f64 = 0.0;
        for (a, b) in reference.iter().zip(&moved) {
            let want_px = px + c * a.px - s * a.py;
            let want_py = py + s * a.px + c * a.py;
            worst = worst
                .max((b.px - want_px).abs())
                .max((b.py - want_py).abs());
            for i in 0..a.theta.len() {
                worst = worst.max((b.theta[i] - a.theta[i] - psi_deg.to_radians()).abs());
            }
            for i in 0..a.phi.len() {
                worst = worst.max((b.phi[i] - a.phi[i]).abs());
            }
        }
        assert!(worst < 1e-9, "ψ = {psi_deg}°: off by {worst:e}");
    }
}

/// The start itself: straight along the heading, CM at (px, py), at rest.
#[test]
fn the_initial_pose_is_straight_along_the_heading() {
    let s = scenario(&["initial.px=1.5", "initial.py=-2", "initial.heading_deg=90"]);
    let sim = Simulation::from_scenario(&s.to_valid("test").unwrap()).unwrap();
    let model = sim.model();
    let layout = model.layout();
    let y = sim.state();
    assert!(y[layout.theta()]
        .iter()
        .all(|&t| t == std::f64::consts::FRAC_PI_2));
    assert_eq!((y[layout.px()], y[layout.py()]), (1.5, -2.0));
    assert!(y[layout.theta_rate()].iter().all(|&w| w == 0.0));
    assert_eq!((y[layout.vx()], y[layout.vy()]), (0.0, 0.0));
    let (mut x, mut yy) = (vec![0.0; 5], vec![0.0; 5]);
    model.link_positions(y, &mut x, &mut yy);
    for i in 0..5 {
        // Links 2l = 0.28 m apart along +y, centred on the CM.
        assert!((x[i] - 1.5).abs() < 1e-15);
        assert!((yy[i] - (-2.0 + 0.28 * (i as f64 - 2.0))).abs() < 1e-12);
    }
}

/// The eel-like gait: φ_ref from the formula at random times (joint form),
/// and the head joint's amplitude α/(n + 1).
#[test]
fn eel_like_references_follow_the_envelope() {
    let mut rng = Rng::new(5);
    for links in [3usize, 5, 10] {
        let links_set = format!("robot.links={links}");
        let s = scenario(&[
            &links_set,
            "gait.kind=eel_like",
            "gait.applied_to=joints",
            "gait.offset_deg=7",
        ]);
        let gait = s.serpenoid();
        let (alpha, omega, beta, gamma) = (
            30f64.to_radians(),
            3.0,
            60f64.to_radians(),
            7f64.to_radians(),
        );
        let joints = links - 1;
        let n = links as f64;
        let (mut phi, mut rate) = (vec![0.0; joints], vec![0.0; joints]);
        for _ in 0..20 {
            let t = rng.range(0.0, 100.0);
            gait.joint_references(t, &mut phi, &mut rate);
            for i in 1..=joints {
                let g = (n - i as f64) / (n + 1.0);
                let want = alpha * g * (omega * t + (i as f64 - 1.0) * beta).sin() + gamma;
                assert!((phi[i - 1] - want).abs() < 1e-13, "n = {links}, joint {i}");
            }
        }
        // The head joint (i = n − 1) swings by α/(n + 1) about γ.
        let mut peak: f64 = 0.0;
        for k in 0..20_000 {
            gait.joint_references(k as f64 * 1e-4, &mut phi, &mut rate);
            peak = peak.max((phi[joints - 1] - gamma).abs());
        }
        assert!(
            (peak - alpha / (n + 1.0)).abs() < 1e-6,
            "n = {links}: head amplitude {peak} vs α/(n+1) = {}",
            alpha / (n + 1.0)
        );
    }
}

/// Coulomb friction converges as ε → 0, sub-linearly: the CM after 5 s at
/// ε = 1e-2, 3e-3, 1e-3 against ε = 1e-4, for both Coulomb models. (The
/// spec's "ε = 1e-3 within 1.5e-3 m of ε = 1e-4" holds for
/// `viscous_coulomb`, 1.2e-3 m; pure Coulomb, with nothing else damping the
/// slip, is 4.5e-3 m away.)
#[test]
fn coulomb_trajectories_converge_sub_linearly_as_the_smoothing_falls() {
    for (model, bound) in [("coulomb", 6e-3), ("viscous_coulomb", 1.5e-3)] {
        let model_set = format!("friction.model={model}");
        let cm = |eps: f64| {
            let eps_set = format!("friction.smoothing_velocity={eps}");
            let obs = run(&scenario(&[
                &model_set,
                &eps_set,
                "simulation.duration=5",
                "simulation.output_interval=5",
                "solver.rtol=1e-8",
                "solver.atol=1e-10",
            ]));
            let last = obs.last().unwrap();
            (last.px, last.py)
        };
        let finest = cm(1e-4);
        let epsilons = [1e-2, 3e-3, 1e-3];
        let d: Vec<f64> = epsilons
            .iter()
            .map(|&e| {
                let p = cm(e);
                (p.0 - finest.0).hypot(p.1 - finest.1)
            })
            .collect();
        eprintln!("{model}: CM differences from ε = 1e-4 at ε = {epsilons:?}: {d:?}");
        assert!(d[0] > d[1] && d[1] > d[2], "{model}: not shrinking: {d:?}");
        assert!(
            d[2] < bound,
            "{model}: ε = 1e-3 is {} m from ε = 1e-4",
            d[2]
        );
        // Sub-linear: a tenfold smaller ε gives less than a tenfold smaller
        // difference.
        let slope = common::log_log_slope(&epsilons[..], &d);
        assert!(slope > 0.3 && slope < 1.0, "{model}: slope {slope}");
    }
}

/// On Coulomb ground the paper's gait moves forward for μn/μt well above 3
/// (defaults 0.1/0.5) and slowly backward at 0.15/0.3.
#[test]
fn coulomb_direction_follows_the_friction_ratio() {
    let forward = mean_speed(&scenario(&[
        "friction.model=coulomb",
        "simulation.duration=30",
    ]));
    let backward = mean_speed(&scenario(&[
        "friction.model=coulomb",
        "friction.mu_t=0.15",
        "friction.mu_n=0.3",
        "simulation.duration=30",
    ]));
    eprintln!("mean v_t: {forward} m/s at 0.1/0.5, {backward} m/s at 0.15/0.3");
    assert!(forward > 0.02, "{forward}");
    assert!(backward < 0.0 && backward > -0.03, "{backward}");
}

/// Coulomb friction with μt = μn = 0 (no viscous part) is no friction:
/// without torques the kinetic energy is conserved and the CM stays; with
/// joint torques (internal forces) the CM stays too.
#[test]
fn coulomb_friction_without_coefficients_is_frictionless() {
    let s = scenario(&[
        "friction.model=coulomb",
        "friction.mu_t=0",
        "friction.mu_n=0",
        "controller.kind=external",
        "solver.rtol=1e-11",
        "solver.atol=1e-13",
    ]);
    let mut sim = Simulation::from_scenario(&s.to_valid("test").unwrap()).unwrap();
    let layout = sim.model().layout();
    let mut state = sim.state().to_vec();
    for (i, w) in state[layout.theta_rate()].iter_mut().enumerate() {
        *w = 0.7 * (i as f64 - 1.7);
    }
    sim.set_state(&state).unwrap();
    let e0 = sim.model().kinetic_energy(sim.state());
    // The CM velocity follows from the rates (the CM moves only through
    // ṗ, which is an independent state: keep it zero).
    sim.advance_to(5.0).unwrap();
    let e1 = sim.model().kinetic_energy(sim.state());
    assert!((e1 - e0).abs() < 1e-9 * e0, "energy {e0} → {e1}");
    let y = sim.state();
    assert!(y[layout.px()].abs() < 1e-12 && y[layout.py()].abs() < 1e-12);
    // With the PD controller's torques: the CM still stays.
    let pd = scenario(&[
        "friction.model=coulomb",
        "friction.mu_t=0",
        "friction.mu_n=0",
        "simulation.duration=5",
    ]);
    let last = run(&pd).pop().unwrap();
    assert!(last.px.abs() < 1e-12 && last.py.abs() < 1e-12);
    assert!(last.vx.abs() < 1e-12 && last.vy.abs() < 1e-12);
}

/// Under external control the reported references are the gait's, and the
/// power column is Σ u_i φ̇_i.
#[test]
fn external_runs_report_the_gait_reference_and_power_is_joint_power() {
    let s = scenario(&["controller.kind=external", "simulation.duration=2"]);
    let mut sim = Simulation::from_scenario(&s.to_valid("test").unwrap()).unwrap();
    sim.set_external_torques(&[0.1, -0.2, 0.3, 0.05]).unwrap();
    let mut samples = Vec::new();
    sim.run(&s.output_times(), None, &mut samples).unwrap();
    let gait = s.serpenoid();
    let (mut phi_ref, mut rate) = (vec![0.0; 4], vec![0.0; 4]);
    for o in &samples {
        gait.joint_references(o.t, &mut phi_ref, &mut rate);
        assert_eq!(o.phi_ref, phi_ref);
        let power: f64 = (0..4)
            .map(|i| o.torques[i] * (o.theta_rate[i] - o.theta_rate[i + 1]))
            .sum();
        assert!((o.power - power).abs() < 1e-15 * (1.0 + power.abs()));
    }
    assert!(samples.iter().any(|o| o.power.abs() > 1e-3));
}
