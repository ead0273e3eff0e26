//! `solver.method` (issue 13): the scenario key, the stiff method through
//! `Simulation::from_scenario`, the `"auto"` switch (`AutoSwitch`) on a
//! problem that turns stiff and back and on the paper scenario, the
//! explicit stepper's built-in stiffness test against a recomputation, the
//! step-budget message, and no allocation per step.

mod common;

use common::{max_distance, recomputed_h_lambda};
use snake_core::integrate::{
    AutoSwitch, DormandPrince, Integrator, Method, OdeSystem, SolverError, SolverOptions,
    SolverStats, Stepper,
};
use snake_core::Simulation;
use snake_scenario::FromScenario;
use snake_scenario::Scenario;

// ---------------------------------------------------------------------------
// The scenario key.

fn with(scenario: &Scenario, assignments: &[&str]) -> Scenario {
    let mut s = scenario.clone();
    for a in assignments {
        s = s.with_override_str(a, "test").unwrap();
    }
    s
}

#[test]
fn the_scenario_key_chooses_the_method() {
    let paper = Scenario::paper();
    assert_eq!(paper.method(), Method::Dopri5, "the default");
    for (value, method) in [
        ("dopri5", Method::Dopri5),
        ("stiff", Method::Rodas5p),
        ("rodas5p", Method::Rodas5p),
        ("auto", Method::Auto),
    ] {
        let s = with(&paper, &[&format!("solver.method={value}")]);
        assert_eq!(s.method(), method, "{value}");
        let sim = Simulation::from_scenario(&s.to_valid("test").unwrap()).unwrap();
        assert_eq!(sim.stepper().inner().method(), method, "{value}");
        // The key survives a round trip through the file format.
        let text = s.to_toml_string();
        let back = Scenario::from_toml_str(&text, "round trip").unwrap();
        assert_eq!(back.method(), method, "{value} after a round trip");
    }
}

#[test]
fn a_bad_method_names_the_key_the_nearest_name_and_the_allowed_ones() {
    let paper = Scenario::paper();
    let e = paper
        .with_override_str("solver.method=stif", "cli")
        .unwrap_err()
        .to_string();
    for needle in ["solver.method", "stif", "`stiff`", "\"dopri5\"", "\"auto\""] {
        assert!(e.contains(needle), "{needle:?} missing from: {e}");
    }
    let e = paper
        .with_override_str("solver.method=3", "cli")
        .unwrap_err()
        .to_string();
    assert!(e.contains("solver.method"), "{e}");
    let e = Scenario::from_toml_str("[solver]\nmethod = \"radau\"\n", "case.toml")
        .unwrap_err()
        .to_string();
    assert!(e.contains("case.toml") && e.contains("radau"), "{e}");
}

// ---------------------------------------------------------------------------
// The snake.

/// The CM track of `scenario` sampled every `dt` up to `t_end` from the
/// dense output, and the work.
fn cm_track(scenario: &Scenario, t_end: f64, dt: f64) -> (Vec<(f64, f64)>, SolverStats, f64) {
    let mut sim = Simulation::from_scenario(&scenario.to_valid("test").unwrap()).unwrap();
    let layout = sim.model().layout();
    let mut out = vec![0.0; sim.state().len()];
    let samples = (t_end / dt).round() as usize;
    let mut track = Vec::with_capacity(samples + 1);
    let mut k = 0;
    while k <= samples {
        let tk = k as f64 * dt;
        if tk <= sim.time() {
            sim.stepper().interpolate(tk, &mut out).unwrap();
            track.push((out[layout.px()], out[layout.py()]));
            k += 1;
        } else {
            sim.step().unwrap();
        }
    }
    (track, sim.stats(), sim.time())
}

const TIGHT: &[&str] = &["solver.rtol=1e-11", "solver.atol=1e-13"];

#[test]
fn the_paper_at_tight_tolerance_is_the_same_with_stiff_and_dopri5() {
    let paper = Scenario::paper();
    let tight = with(&paper, TIGHT);
    let (dp, dp_stats, _) = cm_track(&tight, 20.0, 0.05);
    let (stiff, stiff_stats, stiff_end) =
        cm_track(&with(&tight, &["solver.method=stiff"]), 20.0, 0.05);
    let d = max_distance(&dp, &stiff);
    assert!(d < 1e-8, "CM tracks differ by {d:e} m");
    let end = stiff.last().unwrap();
    assert!(end.0.hypot(end.1) > 0.1, "the CM did not move");
    // Two different methods ran.
    assert_eq!(dp_stats.jacobian_evaluations, 0);
    assert!(stiff_stats.jacobian_evaluations > 0);
    assert!((stiff_stats.stiff_time - stiff_end).abs() < 1e-9 && stiff_end >= 20.0);
    assert_eq!(dp_stats.stiff_time, 0.0);
}

#[test]
fn auto_on_the_paper_is_as_accurate_as_dopri5_and_runs_stiff() {
    let paper = Scenario::paper();
    let (reference, _, _) = cm_track(&with(&paper, TIGHT), 60.0, 0.01);
    let (dp, dp_stats, _) = cm_track(&paper, 60.0, 0.01);
    let (auto, auto_stats, _) = cm_track(&with(&paper, &["solver.method=auto"]), 60.0, 0.01);
    let dp_err = max_distance(&reference, &dp);
    let auto_err = max_distance(&reference, &auto);

    eprintln!(
        "CM error vs tight: dopri5 {dp_err:.3e} m ({} steps), auto {auto_err:.3e} m ({} steps, {} switches, {:.2} s stiff)",
        dp_stats.accepted_steps,
        auto_stats.accepted_steps,
        auto_stats.method_switches,
        auto_stats.stiff_time
    );
    // The tolerance-level error of the default run (rtol 1e-3): the
    // step sequence after the switch sets the drift, which is not that of
    // Rodas5P from t = 0 (1.5e-4 m) but of the same order.
    assert!(
        auto_err <= 2.0 * dp_err,
        "auto {auto_err:e} m vs dopri5 {dp_err:e} m"
    );
    // And it is the tolerance's: two decades tighter, the error falls by
    // more than one.
    let (tighter, _, _) = cm_track(
        &with(
            &paper,
            &["solver.method=auto", "solver.rtol=1e-5", "solver.atol=1e-8"],
        ),
        60.0,
        0.01,
    );
    let tighter_err = max_distance(&reference, &tighter);
    assert!(
        tighter_err * 10.0 < auto_err,
        "rtol 1e-5: {tighter_err:e} m, rtol 1e-3: {auto_err:e} m"
    );
    // Dormand–Prince's steps on the paper are stability-bound: auto moves
    // to Rodas5P early and stays there for most of the run.
    assert!(auto_stats.method_switches >= 1);
    assert!(auto_stats.stiff_time > 40.0, "{auto_stats:?}");
    assert!(auto_stats.jacobian_evaluations > 0);
    assert!(auto_stats.accepted_steps * 2 < dp_stats.accepted_steps);
}

// ---------------------------------------------------------------------------
// A problem that turns stiff and back.

/// y' = −λ(t)(y − cos t) − sin t, y(0) = 1, so y = cos t whatever λ; λ
/// rises smoothly from 1 to 10⁴ over [3, 4] and falls back to 1 over
/// [7, 8]. A slow companion y₂' = −y₂/10.
struct Bump;

impl Bump {
    fn lambda(t: f64) -> f64 {
        let rise = 0.5 * (1.0 - ((t - 3.0).clamp(0.0, 1.0) * std::f64::consts::PI).cos());
        let fall = 0.5 * (1.0 - ((t - 7.0).clamp(0.0, 1.0) * std::f64::consts::PI).cos());
        1.0 + 1e4 * (rise - fall)
    }
}

impl OdeSystem for Bump {
    fn dimension(&self) -> usize {
        2
    }
    fn rhs(&mut self, t: f64, y: &[f64], dydt: &mut [f64]) {
        dydt[0] = -Self::lambda(t) * (y[0] - t.cos()) - t.sin();
        dydt[1] = -0.1 * y[1];
    }
}

/// The larger error of the two components against the exact solution.
fn bump_error(t: f64, y: &[f64]) -> f64 {
    (y[0] - t.cos()).abs().max((y[1] - (-0.1 * t).exp()).abs())
}

fn bump_options() -> SolverOptions {
    SolverOptions {
        rtol: 1e-6,
        atol: 1e-9,
        ..SolverOptions::default()
    }
}

#[test]
fn auto_switches_to_the_stiff_method_and_back_and_stays_accurate() {
    let t_end = 12.0;
    let mut s = Integrator::new(Method::Auto, &Bump, 0.0, &[1.0, 1.0], bump_options()).unwrap();
    assert_eq!(s.active_method(), Method::Dopri5);
    let mut switches = Vec::new();
    let mut active = s.active_method();
    let mut worst: f64 = 0.0;
    let mut worst_at_ends: f64 = 0.0;
    let mut out = [0.0; 2];
    while s.t() < t_end {
        s.step(&mut Bump, Some(t_end)).unwrap();
        worst_at_ends = worst_at_ends.max(bump_error(s.t(), s.y()));
        if s.active_method() != active {
            active = s.active_method();
            switches.push((s.t_previous(), active));
        }
        // The dense output of the last step, whichever method took it,
        // against the exact solution.
        for j in 0..=4 {
            let t = s.t_previous() + 0.25 * j as f64 * (s.t() - s.t_previous());
            s.interpolate(t, &mut out).unwrap();
            worst = worst.max(bump_error(t, &out));
        }
    }
    let stats = s.stats();
    eprintln!("switches {switches:?}, {stats:?}, worst error {worst:e}");
    assert_eq!(stats.method_switches, switches.len() as u64);
    assert_eq!(switches.len(), 2, "{switches:?}");
    let (to_stiff, back) = (switches[0], switches[1]);
    assert_eq!(to_stiff.1, Method::Rodas5p);
    assert_eq!(back.1, Method::Dopri5);
    // Into the stiff method once λ has grown (h·λ at the accuracy step is
    // far below the threshold before t = 3), back once it has fallen.
    assert!(
        (3.0..4.5).contains(&to_stiff.0),
        "to stiff at {}",
        to_stiff.0
    );
    assert!((7.0..9.5).contains(&back.0), "back at {}", back.0);
    let stiff_span = back.0 - to_stiff.0;
    assert!(
        (stats.stiff_time - stiff_span).abs() < 1e-9,
        "stiff time {} vs span {stiff_span}",
        stats.stiff_time
    );
    // Within the tolerance of the exact solution at the steps' ends (a
    // few rtol·|y|), and at the end of the run.
    assert!(
        worst_at_ends < 1e-5,
        "worst error at step ends {worst_at_ends:e}"
    );
    assert!(bump_error(t_end, s.y()) < 1e-5);
    // Inside the steps, Rodas5P's continuous extension on the stiff
    // stretch is the weaker part (order reduction at h·λ ≫ 1): auto's is
    // no worse than that of Rodas5P run alone over the same problem.
    let mut alone =
        Integrator::new(Method::Rodas5p, &Bump, 0.0, &[1.0, 1.0], bump_options()).unwrap();
    let mut worst_alone: f64 = 0.0;
    while alone.t() < t_end {
        alone.step(&mut Bump, Some(t_end)).unwrap();
        for j in 0..=4 {
            let t = alone.t_previous() + 0.25 * j as f64 * (alone.t() - alone.t_previous());
            alone.interpolate(t, &mut out).unwrap();
            worst_alone = worst_alone.max(bump_error(t, &out));
        }
    }
    eprintln!("dense output error: auto {worst:e}, rodas5p alone {worst_alone:e}");
    assert!(
        worst <= 1.5 * worst_alone,
        "auto {worst:e}, alone {worst_alone:e}"
    );
    // The work of both methods is summed, and is a fraction of what the
    // explicit method alone takes (its step ≤ 3.3/λ for 4 s).
    assert!(stats.jacobian_evaluations > 0);
    let mut dp = DormandPrince::new(&Bump, 0.0, &[1.0, 1.0], bump_options()).unwrap();
    dp.advance_to(&mut Bump, t_end).unwrap();
    assert!(
        stats.accepted_steps * 10 < dp.stats().accepted_steps,
        "auto {} steps, dopri5 {}",
        stats.accepted_steps,
        dp.stats().accepted_steps
    );
}

#[test]
fn auto_on_a_problem_never_stiff_is_dormand_prince_bit_for_bit() {
    // y' = −y/10 + sin t: accuracy-bound steps, h·λ ≪ 1.
    struct Mild;
    impl OdeSystem for Mild {
        fn dimension(&self) -> usize {
            1
        }
        fn rhs(&mut self, t: f64, y: &[f64], dydt: &mut [f64]) {
            dydt[0] = -0.1 * y[0] + t.sin();
        }
    }
    let mut auto = AutoSwitch::new(&Mild, 0.0, &[1.0], bump_options()).unwrap();
    let mut dp = DormandPrince::new(&Mild, 0.0, &[1.0], bump_options()).unwrap();
    auto.advance_to(&mut Mild, 30.0).unwrap();
    dp.advance_to(&mut Mild, 30.0).unwrap();
    assert_eq!(auto.y(), dp.y());
    assert_eq!(auto.stats(), dp.stats());
    assert_eq!(auto.stats().method_switches, 0);
}

#[test]
fn the_built_in_stiffness_test_matches_a_recomputation() {
    let mut dp = DormandPrince::new(&Bump, 0.0, &[1.0, 1.0], bump_options()).unwrap();
    dp.step(&mut Bump, None).unwrap();
    assert_eq!(dp.stiffness_estimate(), None, "off by default");
    dp.set_stiffness_tracking(true);
    let mut y0 = vec![0.0; 2];
    let mut seen_stiff = false;
    while dp.t() < 5.0 {
        let t0 = dp.t();
        y0.copy_from_slice(dp.y());
        dp.step(&mut Bump, Some(5.0)).unwrap();
        let h = dp.t() - t0;
        let want = recomputed_h_lambda(&mut Bump, t0, h, &y0).unwrap();
        let got = dp.stiffness_estimate().unwrap();
        assert!(
            (got - want).abs() <= 1e-9 * want.abs().max(1e-3),
            "t = {t0}: built in {got}, recomputed {want}"
        );
        seen_stiff |= got > 2.5;
    }
    assert!(
        seen_stiff,
        "the estimate never reached the stability boundary"
    );
}

// ---------------------------------------------------------------------------
// The step budget.

#[test]
fn the_budget_error_of_dormand_prince_points_at_the_stiff_method() {
    let options = SolverOptions {
        max_steps: 2000,
        ..bump_options()
    };
    let mut dp = Integrator::new(Method::Dopri5, &Bump, 0.0, &[1.0, 1.0], options).unwrap();
    let e = dp.advance_to(&mut Bump, 12.0).unwrap_err();
    assert!(matches!(
        e,
        SolverError::StepBudgetExhausted {
            method: Method::Dopri5,
            ..
        }
    ));
    let text = e.to_string();
    for needle in ["stiff", "solver.method = \"stiff\"", "\"auto\""] {
        assert!(text.contains(needle), "{needle:?} missing from: {text}");
    }
    // The same budget suffices for the stiff method, and for auto.
    for method in [Method::Rodas5p, Method::Auto] {
        let mut s = Integrator::new(method, &Bump, 0.0, &[1.0, 1.0], options).unwrap();
        s.advance_to(&mut Bump, 12.0).unwrap();
    }
    // Auto's budget holds for both methods together.
    let small = SolverOptions {
        max_steps: 150,
        ..bump_options()
    };
    let mut auto = Integrator::new(Method::Auto, &Bump, 0.0, &[1.0, 1.0], small).unwrap();
    let e = auto.advance_to(&mut Bump, 12.0).unwrap_err();
    assert!(
        matches!(
            e,
            SolverError::StepBudgetExhausted {
                method: Method::Auto,
                max_steps: 150,
                ..
            }
        ),
        "{e:?}"
    );
    let stats = auto.stats();
    assert_eq!(
        stats.accepted_steps + stats.rejected_steps,
        150,
        "{stats:?}"
    );
    assert!(!e.to_string().contains("with Dormand–Prince"), "{e}");
}

// ---------------------------------------------------------------------------
// No allocation per step.

#[global_allocator]
static GLOBAL: common::alloc::Counting = common::alloc::Counting;

#[test]
fn an_auto_step_does_not_allocate_even_when_it_switches() {
    let count = common::alloc::allocations;
    let before = count();
    drop(std::hint::black_box(Vec::<f64>::with_capacity(3)));
    assert_eq!(count() - before, 1, "the counter counts");

    let mut s = Integrator::new(Method::Auto, &Bump, 0.0, &[1.0, 1.0], bump_options()).unwrap();
    let mut out = [0.0; 2];
    let before = count();
    while s.t() < 12.0 {
        s.step(&mut Bump, Some(12.0)).unwrap();
        s.interpolate(0.5 * (s.t() + s.t_previous()), &mut out)
            .unwrap();
    }
    assert_eq!(count() - before, 0, "allocations over the run");
    assert_eq!(s.stats().method_switches, 2);
}
