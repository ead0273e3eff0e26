//! The banded O(n) formulation against the reduced dense one (issue 6):
//! the same derivative on random states for many n, the same link
//! kinematics, and the same trajectories.

mod common;

use common::{random_state, Rng};
use snake_core::integrate::OdeSystem;
use snake_core::{Formulation, GaitForm, Robot, Simulation, SnakeModel};
use snake_scenario::FromScenario;
use snake_scenario::Scenario;

/// A random robot, ground, gait and controller for `n` links, in both forms.
fn random_models(rng: &mut Rng, n: usize) -> (SnakeModel, SnakeModel) {
    let (params, friction, gait, controller) = common::random_model_parts(rng, n);
    let make = |f| {
        SnakeModel::with_formulation(Robot::new(params).unwrap(), friction, gait, controller, f)
    };
    (make(Formulation::Reduced), make(Formulation::Banded))
}

#[test]
fn both_forms_give_the_same_derivative_on_random_states() {
    let mut rng = Rng::new(6);
    let mut worst: f64 = 0.0;
    for &(n, cases) in &[
        (2usize, 40),
        (3, 40),
        (4, 30),
        (5, 30),
        (7, 20),
        (10, 20),
        (16, 10),
        (50, 5),
        (101, 3),
        (500, 2),
    ] {
        for _ in 0..cases {
            let (mut reduced, mut banded) = random_models(&mut rng, n);
            assert_eq!(reduced.formulation(), Formulation::Reduced);
            assert_eq!(banded.formulation(), Formulation::Banded);
            let state = random_state(&mut rng, n);
            let t = rng.range(0.0, 50.0);
            let (mut want, mut got) = (vec![0.0; 2 * n + 4], vec![0.0; 2 * n + 4]);
            reduced.rhs(t, &state, &mut want);
            banded.rhs(t, &state, &mut got);
            // The kinematic half is the rates themselves, exactly.
            assert_eq!(&got[..n + 2], &want[..n + 2]);
            let scale = 1.0 + want[n + 2..].iter().fold(0.0f64, |a, v| a.max(v.abs()));
            for i in n + 2..2 * n + 4 {
                let e = (got[i] - want[i]).abs() / scale;
                worst = worst.max(e);
                // Worst seen 1.1e-12 (inertia ratios up to ~750 here, where
                // the joint-force system loses ~1e-16·ratio²); 1e-15-level at
                // ordinary ratios. A tenfold margin.
                assert!(
                    e < 1e-11,
                    "n = {n}, component {i}: banded {} vs reduced {} (relative {e:e})",
                    got[i],
                    want[i]
                );
            }
        }
    }
    eprintln!("worst relative disagreement: {worst:e}");
}

#[test]
fn chain_kinematics_equal_the_dense_k_products() {
    let mut rng = Rng::new(66);
    for n in [2usize, 3, 6, 40, 300] {
        let (reduced, banded) = random_models(&mut rng, n);
        let state = random_state(&mut rng, n);
        let scale = 1.0 + n as f64; // positions and velocities grow with n
        for positions in [true, false] {
            let (mut xr, mut yr) = (vec![0.0; n], vec![0.0; n]);
            let (mut xb, mut yb) = (vec![0.0; n], vec![0.0; n]);
            if positions {
                reduced.link_positions(&state, &mut xr, &mut yr);
                banded.link_positions(&state, &mut xb, &mut yb);
            } else {
                reduced.link_velocities(&state, &mut xr, &mut yr);
                banded.link_velocities(&state, &mut xb, &mut yb);
            }
            for i in 0..n {
                assert!((xr[i] - xb[i]).abs() < 1e-12 * scale, "n = {n}, x_{i}");
                assert!((yr[i] - yb[i]).abs() < 1e-12 * scale, "n = {n}, y_{i}");
            }
        }
        let e = reduced.kinetic_energy(&state);
        assert!((e - banded.kinetic_energy(&state)).abs() < 1e-10 * (1.0 + e));
    }
}

/// Runs `scenario` in the given form to its end; returns the final state
/// and the solver statistics.
fn run(scenario: &Scenario, form: &str) -> (Vec<f64>, snake_core::SolverStats) {
    let s = scenario
        .with_override_str(&format!("solver.dynamics={form}"), "test")
        .unwrap();
    let mut sim = Simulation::from_scenario(&s.to_valid("test").unwrap()).unwrap();
    let expected = if form == "banded" {
        Formulation::Banded
    } else {
        Formulation::Reduced
    };
    assert_eq!(sim.model().formulation(), expected);
    sim.advance_to(s.simulation.duration).unwrap();
    (sim.state().to_vec(), sim.stats())
}

#[test]
fn both_forms_give_the_same_trajectories() {
    // The paper's scenario at its tolerances, longer snakes tightly, and
    // links of tiny inertia (J = 0.0196 kg·m² / ratio: the banded form
    // then solves the augmented system).
    for (links, inertia_ratio, seconds, rtol, atol, tol) in [
        (5, None, 20.0, 1e-3, 1e-6, 1e-8),
        (5, None, 5.0, 1e-10, 1e-12, 1e-9),
        (12, None, 5.0, 1e-8, 1e-10, 1e-8),
        (40, None, 2.0, 1e-6, 1e-8, 1e-7),
        (5, Some(1e4), 5.0, 1e-10, 1e-12, 1e-9),
        (12, Some(1e6), 2.0, 1e-8, 1e-10, 1e-8),
    ] {
        let inertia = inertia_ratio.map_or(0.0065, |r: f64| 0.14 * 0.14 / r);
        let scenario = Scenario::paper()
            .with_override_str(&format!("robot.inertia={inertia}"), "test")
            .unwrap()
            .with_override_str(&format!("robot.links={links}"), "test")
            .unwrap()
            .with_override_str(&format!("simulation.duration={seconds}"), "test")
            .unwrap()
            .with_override_str(&format!("solver.rtol={rtol}"), "test")
            .unwrap()
            .with_override_str(&format!("solver.atol={atol}"), "test")
            .unwrap();
        let (yr, sr) = run(&scenario, "reduced");
        let (yb, sb) = run(&scenario, "banded");
        let diff = yr
            .iter()
            .zip(&yb)
            .fold(0.0f64, |a, (r, b)| a.max((r - b).abs()));
        eprintln!(
            "n = {links}, ratio {inertia_ratio:?}, {seconds} s, rtol {rtol:e}: max |Δy| = {diff:e}, steps {} vs {}",
            sr.accepted_steps, sb.accepted_steps
        );
        assert!(
            diff < tol,
            "n = {links}, ratio {inertia_ratio:?}: trajectories differ by {diff:e}"
        );
        let (a, b) = (sr.accepted_steps as f64, sb.accepted_steps as f64);
        assert!((a - b).abs() <= 0.01 * a + 2.0, "step counts {a} vs {b}");
    }
}

#[test]
fn auto_chooses_the_faster_form_and_banded_builds_no_dense_matrix() {
    let links = |n: usize| {
        Scenario::paper()
            .with_override_str("simulation.output_interval=1", "t")
            .unwrap()
            .with_override_str(&format!("robot.links={n}"), "t")
    };
    for n in [2usize, 5, 100, 5000] {
        let model = links(n).unwrap().to_valid("test").unwrap().build_model();
        // The paper's links (inertia ratio 3.02): banded at every n.
        assert_eq!(model.formulation(), Formulation::Banded, "n = {n}");
        assert_eq!(
            model.robot().has_dense_matrices(),
            model.formulation() == Formulation::Reduced
        );
    }
    // Links of inertia ratio 1e4: the banded form's augmented path is the
    // slower one below AUTO_AUGMENTED_FROM_LINKS links.
    use snake_core::dynamics::AUTO_AUGMENTED_FROM_LINKS;
    let m = AUTO_AUGMENTED_FROM_LINKS;
    for (n, expected) in [
        (2, Formulation::Reduced),
        (m - 1, Formulation::Reduced),
        (m, Formulation::Banded),
        (5000, Formulation::Banded),
    ] {
        let model = links(n)
            .unwrap()
            .with_override_str("robot.inertia=1.96e-6", "t")
            .unwrap()
            .to_valid("test")
            .unwrap()
            .build_model();
        assert_eq!(model.formulation(), expected, "tiny J, n = {n}");
    }
    // A 5000-link snake in the banded form: one derivative, O(n) memory.
    let scenario = links(5000)
        .unwrap()
        .with_override_str("solver.dynamics=banded", "t")
        .unwrap();
    let mut model = scenario.to_valid("test").unwrap().build_model();
    let n = 5000;
    let mut state = vec![0.0; 2 * n + 4];
    for i in 0..n {
        state[i] = 0.3 * (i as f64 * 0.1).sin();
        state[n + 2 + i] = 0.5 * (i as f64 * 0.07).cos();
    }
    let mut dydt = vec![0.0; 2 * n + 4];
    model.rhs(0.3, &state, &mut dydt);
    assert!(dydt.iter().all(|v| v.is_finite()));
    assert!(!model.robot().has_dense_matrices());
    // An unknown name is refused with the allowed values.
    let err = Scenario::paper()
        .with_override_str("solver.dynamics=sparse", "--set")
        .unwrap_err()
        .to_string();
    assert!(err.contains("solver.dynamics"), "{err}");
}

#[test]
fn switching_forms_keeps_the_derivative() {
    let mut rng = Rng::new(3);
    let (mut model, _) = random_models(&mut rng, 9);
    let state = random_state(&mut rng, 9);
    let (mut a, mut b) = (vec![0.0; 22], vec![0.0; 22]);
    model.rhs(1.0, &state, &mut a);
    model.set_formulation(Formulation::Banded);
    assert_eq!(model.formulation(), Formulation::Banded);
    model.rhs(1.0, &state, &mut b);
    for i in 0..22 {
        assert!((a[i] - b[i]).abs() < 1e-9 * (1.0 + a[i].abs()));
    }
    model.set_formulation(Formulation::Reduced);
    model.rhs(1.0, &state, &mut b);
    assert_eq!(a, b);
}

#[test]
fn gait_references_by_angle_addition_match_direct_evaluation_for_long_snakes() {
    // The serpenoid's sin/cos of ωt + iβ are advanced by rotation (a speed-up
    // that came with the banded form); they must equal the direct values.
    let mut rng = Rng::new(17);
    for _ in 0..20 {
        let gait = common::random_serpenoid(&mut rng);
        let t = rng.range(0.0, 100.0);
        let joints = 1000;
        let (mut phi, mut rate) = (vec![0.0; joints], vec![0.0; joints]);
        gait.joint_references(t, &mut phi, &mut rate);
        let (a, w, b) = (gait.amplitude, gait.angular_frequency, gait.phase_shift);
        let links = joints + 1;
        // Envelope g(i, n) = (n − i)/(n + 1) (1-based i) for eel-like, else 1.
        let g = |i: usize| match gait.kind {
            snake_core::GaitKind::LateralUndulation => 1.0,
            snake_core::GaitKind::EelLike => (links - i - 1) as f64 / (links + 1) as f64,
        };
        for i in 0..joints {
            let arg = w * t + i as f64 * b;
            let (want, want_rate) = match gait.form {
                GaitForm::Joints => (a * g(i) * arg.sin() + gait.offset, a * g(i) * w * arg.cos()),
                GaitForm::Links => (
                    a * (g(i) * arg.sin() - g(i + 1) * (arg + b).sin()),
                    a * w * (g(i) * arg.cos() - g(i + 1) * (arg + b).cos()),
                ),
            };
            // The direct value is itself only as exact as the rounded
            // argument ωt + iβ (one ulp of up to ~3000 rad is 4.5e-13).
            let tol = 1e-14 + 8.0 * f64::EPSILON * ((w * t).abs() + (i as f64 * b).abs());
            assert!(
                (phi[i] - want).abs() < tol,
                "joint {i}: {} vs {want}",
                phi[i]
            );
            assert!((rate[i] - want_rate).abs() < tol * w);
        }
    }
}
