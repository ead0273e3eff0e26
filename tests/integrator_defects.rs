//! Regression tests of the integrator defects of issue 17. Each failed on
//! the stepper before the fix (the measured old behaviour is quoted).

mod common;

use common::ExpSin;
use snake_core::integrate::{
    DormandPrince, Integrator, Method, OdeSystem, SolverError, SolverOptions, StepOutcome, Stepper,
};
use snake_scenario::Scenario;

fn stepper_after(steps: usize, options: SolverOptions) -> DormandPrince {
    let mut s = DormandPrince::new(&ExpSin, 0.0, &[1.0], options).unwrap();
    for _ in 0..steps {
        s.step(&mut ExpSin, None).unwrap();
    }
    s
}

#[test]
fn a_failed_step_leaves_the_dense_output_of_the_last_accepted_step() {
    // Old: a rejected attempt overwrote the stages the dense output was
    // formed from; after `StepBudgetExhausted` the interpolant at the
    // middle of the advertised step gave 1.4919 instead of 1.5024.
    let mut s = stepper_after(5, SolverOptions::default());
    let reference = s.clone();
    let (a, b) = (s.t_previous(), s.t());
    let probes = [a, a + 0.25 * (b - a), 0.5 * (a + b), a + 0.9 * (b - a), b];
    let mut expected = [[0.0]; 5];
    for (t, out) in probes.iter().zip(&mut expected) {
        reference.interpolate(*t, out).unwrap();
    }
    // The interpolant itself is right: close to exp(sin t) (independent).
    for (t, v) in probes.iter().zip(&expected) {
        assert!((v[0] - ExpSin::exact(*t)).abs() < 1e-2, "t = {t}: {v:?}");
    }
    // A tolerance no step can meet, and a budget of one more attempt: the
    // next call rejects once and fails.
    let used = s.stats().accepted_steps + s.stats().rejected_steps;
    let mut options = *s.options();
    options.rtol = 1e-15;
    options.atol = 1e-300;
    options.max_steps = used + 1;
    s.set_options(options).unwrap();
    assert!(matches!(
        s.step(&mut ExpSin, None),
        Err(SolverError::StepBudgetExhausted { .. })
    ));
    assert_eq!(
        s.stats().rejected_steps,
        reference.stats().rejected_steps + 1
    );
    assert_eq!((s.t_previous(), s.t()), (a, b));
    for (t, v) in probes.iter().zip(&expected) {
        let mut got = [0.0];
        s.interpolate(*t, &mut got).unwrap();
        assert_eq!(got, *v, "t = {t}");
    }
}

#[test]
fn interpolation_outside_the_last_step_is_an_error() {
    let s = stepper_after(3, SolverOptions::default());
    let (a, b) = (s.t_previous(), s.t());
    let mut out = [0.0];
    for t in [
        a - 1e-3 * (b - a),
        b + 1e-3 * (b - a),
        f64::NAN,
        f64::INFINITY,
    ] {
        match s.interpolate(t, &mut out) {
            Err(SolverError::OutsideLastStep {
                requested,
                start,
                end,
            }) => {
                assert!(requested == t || t.is_nan());
                assert_eq!((start, end), (a, b));
            }
            other => panic!("t = {t}: expected OutsideLastStep, got {other:?}"),
        }
    }
    // A few ulps of slack at the ends give the end values.
    let mut end = [0.0];
    s.interpolate(b + 2.0 * f64::EPSILON * b, &mut end).unwrap();
    assert_eq!(end[0], s.y()[0]);
    // A wrong output length is an error, not a panic.
    assert!(matches!(
        s.interpolate(b, &mut [0.0, 0.0]),
        Err(SolverError::DimensionMismatch {
            expected: 1,
            found: 2
        })
    ));
}

#[test]
fn no_step_exceeds_max_step_when_landing_on_a_stop_time() {
    // Old: the 1 % landing stretch ran after the clamp: a step of
    // 0.0502 for max_step 0.05. The end times are not multiples of the
    // step: after 60 steps of 0.05, 3.0502 is 0.0502 away (inside the old
    // 1 % stretch), 3.0004 leaves a sliver, 2.97 lands early.
    for controller in [
        snake_core::StepController::Pi,
        snake_core::StepController::Integral,
    ] {
        for t_end in [3.0502, 3.0004, 2.97] {
            let options = SolverOptions {
                max_step: Some(0.05),
                controller,
                ..SolverOptions::default()
            };
            let mut s = DormandPrince::new(&ExpSin, 0.0, &[1.0], options).unwrap();
            let mut largest: f64 = 0.0;
            while s.t() < t_end {
                let landed = s.step(&mut ExpSin, Some(t_end)).unwrap() == StepOutcome::ReachedStop;
                let step = s.t() - s.t_previous();
                // Exactly within max_step in f64; a landing within
                // rounding (1e-12 of the step + 4 ulps of t_end).
                let slack = if landed {
                    1e-12 * 0.05 + 4.0 * f64::EPSILON * t_end
                } else {
                    0.0
                };
                assert!(step <= 0.05 + slack, "a step of {step}");
                largest = largest.max(step);
                assert!(s.next_step_size() <= 0.05);
            }
            assert_eq!(s.t(), t_end);
            // max_step binds: the steps are (nearly) all 0.05.
            assert!(largest > 0.0499);
            assert!((s.y()[0] - ExpSin::exact(t_end)).abs() < 1e-5);
        }
    }
}

#[test]
fn free_steps_stay_within_max_step_exactly() {
    // `Simulator.step()` takes steps without a stop time: t − t_previous
    // never exceeds max_step in f64, even where t + h rounds up.
    for max_step in [0.05, 0.01, 0.1 / 3.0] {
        let options = SolverOptions {
            max_step: Some(max_step),
            ..SolverOptions::default()
        };
        let mut s = DormandPrince::new(&ExpSin, 0.0, &[1.0], options).unwrap();
        let mut exceeded_before_rounding = 0;
        while s.t() < 10.0 {
            let t0 = s.t();
            s.step(&mut ExpSin, None).unwrap();
            assert!(
                s.t() - t0 <= max_step,
                "a step of {} for {max_step}",
                s.t() - t0
            );
            if t0 + max_step - t0 > max_step {
                exceeded_before_rounding += 1;
            }
        }
        // The check above is not vacuous: t + max_step rounds up somewhere.
        assert!(exceeded_before_rounding > 0, "max_step {max_step}");
    }
}

#[test]
fn stops_on_a_grid_of_max_step_take_one_step_each() {
    // Landing every 0.01 s with max_step = 0.01: the grid's rounding must
    // not split a step in two.
    let options = SolverOptions {
        max_step: Some(0.01),
        ..SolverOptions::default()
    };
    let mut s = DormandPrince::new(&ExpSin, 0.0, &[1.0], options).unwrap();
    for k in 1..=1000 {
        s.advance_to(&mut ExpSin, k as f64 * 0.01).unwrap();
    }
    assert_eq!(s.stats().accepted_steps, 1000);
}

/// y' = S·clamp(1 − y/S, −1, 1), y(0) = 0: y = S(1 − e^−t), a saturating
/// right-hand side that stays finite at any state, near the top of the f64
/// range. A first step of 1000 s overflows the candidate state (its stages
/// saturate at ±S) while the error estimate, divided by an infinite scale,
/// looks perfect.
struct Saturating;
const S: f64 = 5e306;
impl OdeSystem for Saturating {
    fn dimension(&self) -> usize {
        1
    }
    fn rhs(&mut self, _t: f64, y: &[f64], dydt: &mut [f64]) {
        dydt[0] = S * (1.0 - y[0] / S).clamp(-1.0, 1.0);
    }
}

#[test]
fn a_non_finite_candidate_is_a_rejected_step_not_an_error() {
    // Old: accepted, committed t = 1000 and y = inf, then reported
    // NonFiniteState { time: 1000 }.
    let options = SolverOptions {
        initial_step: Some(1000.0),
        ..SolverOptions::default()
    };
    let mut s = DormandPrince::new(&Saturating, 0.0, &[0.0], options).unwrap();
    let outcome = s.step(&mut Saturating, None).unwrap();
    assert_eq!(outcome, StepOutcome::Stepped);
    assert!(s.y()[0].is_finite());
    assert!(s.stats().rejected_steps >= 1);
    s.advance_to(&mut Saturating, 50.0).unwrap();
    let exact = S * (1.0 - (-50.0f64).exp());
    assert!(((s.y()[0] - exact) / exact).abs() < 1e-3, "{}", s.y()[0]);
}

/// y' = 1 for t < 0.5, NaN after: no step past 0.5 can succeed.
struct NanAfterHalf;
impl OdeSystem for NanAfterHalf {
    fn dimension(&self) -> usize {
        1
    }
    fn rhs(&mut self, t: f64, _y: &[f64], dydt: &mut [f64]) {
        dydt[0] = if t > 0.5 { f64::NAN } else { 1.0 };
    }
}

#[test]
fn on_a_non_finite_error_the_stepper_stays_on_its_last_finite_point() {
    let mut s = DormandPrince::new(&NanAfterHalf, 0.0, &[0.0], SolverOptions::default()).unwrap();
    let err = s.advance_to(&mut NanAfterHalf, 2.0).unwrap_err();
    let SolverError::NonFiniteState { time } = err else {
        panic!("expected NonFiniteState, got {err:?}");
    };
    assert_eq!(time, s.t());
    assert!((0.4..=0.5).contains(&time));
    assert!(s.y().iter().all(|v| v.is_finite()));
    // y = t exactly (y' = 1): the state is the true one, not garbage.
    assert!((s.y()[0] - s.t()).abs() < 1e-12);
    let mut mid = [0.0];
    let t_mid = 0.5 * (s.t_previous() + s.t());
    s.interpolate(t_mid, &mut mid).unwrap();
    assert!((mid[0] - t_mid).abs() < 1e-12);
}

#[test]
fn after_a_step_cut_to_land_the_next_starts_from_the_proposal_before_the_cut() {
    // Old: the next step was the controller's growth of the short step,
    // 0.46 s after a cut to 5 % of a 0.92 s proposal.
    let mut s = stepper_after(5, SolverOptions::default());
    let proposal = s.next_step_size();
    let stop = s.t() + 0.05 * proposal;
    assert_eq!(
        s.step(&mut ExpSin, Some(stop)).unwrap(),
        StepOutcome::ReachedStop
    );
    assert_eq!(s.t(), stop);
    assert!(
        s.next_step_size() >= proposal,
        "{} < {proposal}",
        s.next_step_size()
    );
    // And the next step is taken at that size.
    let t0 = s.t();
    s.step(&mut ExpSin, None).unwrap();
    assert!(s.t() - t0 >= proposal);
}

/// Accepted steps and RHS evaluations of the paper scenario over 10 s,
/// advanced by `advance_to` every `dt` (None: without landing).
fn paper_work(dt: Option<f64>) -> (u64, u64, Vec<f64>) {
    let scenario = Scenario::paper();
    let mut model = scenario.to_valid("test").unwrap().build_model();
    let state = model.rest_state();
    let mut s = DormandPrince::new(&model, 0.0, &state, scenario.solver_options()).unwrap();
    match dt {
        Some(dt) => {
            let n = (10.0 / dt).round() as usize;
            for k in 1..=n {
                s.advance_to(&mut model, k as f64 * dt).unwrap();
            }
        }
        None => s.advance_to(&mut model, 10.0).unwrap(),
    }
    let st = s.stats();
    (st.accepted_steps, st.rhs_evaluations, s.y().to_vec())
}

#[test]
fn landing_often_costs_at_most_the_extra_steps_the_stops_force() {
    // Old (paper, 10 s): natural 1156 accepted steps; landing every 0.05 s:
    // 1294, every 0.1 s: 1225, every 0.25 s: 1184. A landing can only
    // cost the sliver step it forces: at most one step per stop beyond
    // natural, and far less when the stops are far apart.
    let (natural, _, y_natural) = paper_work(None);
    for (dt, most) in [
        (0.01, 2.0),
        (0.02, 2.0),
        (0.05, 1.12),
        (0.1, 1.06),
        (0.25, 1.03),
    ] {
        let (steps, rhs, y) = paper_work(Some(dt));
        let stops = (10.0 / dt).round() as u64;
        println!("landing every {dt} s: {steps} steps, {rhs} rhs (natural {natural})");
        assert!(steps <= natural + stops);
        assert!(
            (steps as f64) <= most * natural as f64,
            "every {dt} s: {steps} steps against {natural}"
        );
        // Same solution within the tolerance.
        let diff = y
            .iter()
            .zip(&y_natural)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(diff < 1e-2, "every {dt} s: differs by {diff}");
    }
}

#[test]
fn the_integrator_enum_steps_exactly_as_its_method() {
    let options = SolverOptions::default();
    let mut direct = DormandPrince::new(&ExpSin, 0.0, &[1.0], options).unwrap();
    let mut wrapped = Integrator::new(Method::Dopri5, &ExpSin, 0.0, &[1.0], options).unwrap();
    assert_eq!(wrapped.method(), Method::Dopri5);
    for stop in [0.3, 1.7, 5.0] {
        direct.advance_to(&mut ExpSin, stop).unwrap();
        wrapped.advance_to(&mut ExpSin, stop).unwrap();
        assert_eq!(direct.y(), wrapped.y());
        assert_eq!(direct.stats(), wrapped.stats());
        assert_eq!(direct.next_step_size(), wrapped.next_step_size());
    }
}

#[test]
fn truncating_the_last_step_keeps_its_dense_output() {
    let mut s = stepper_after(4, SolverOptions::default());
    let (a, b) = (s.t_previous(), s.t());
    let cut = a + 0.6 * (b - a);
    let inside = a + 0.3 * (b - a);
    let (mut at_cut, mut at_inside) = ([0.0], [0.0]);
    s.interpolate(cut, &mut at_cut).unwrap();
    s.interpolate(inside, &mut at_inside).unwrap();
    let before = s.stats();
    s.truncate_last_step(cut).unwrap();
    assert_eq!((s.t_previous(), s.t()), (a, cut));
    assert_eq!(s.y(), &at_cut);
    let mut again = [0.0];
    s.interpolate(inside, &mut again).unwrap();
    assert_eq!(again, at_inside);
    assert!(s.interpolate(b, &mut again).is_err());
    for bad in [a, a - 1.0, b + 1.0, f64::NAN] {
        assert!(matches!(
            s.truncate_last_step(bad),
            Err(SolverError::OutsideLastStep { .. })
        ));
    }
    // The derivative at the cut is re-evaluated (FSAL invalidated): one
    // extra evaluation, then six per attempt.
    s.step(&mut ExpSin, None).unwrap();
    let st = s.stats();
    let attempts =
        st.accepted_steps + st.rejected_steps - before.accepted_steps - before.rejected_steps;
    assert_eq!(
        st.rhs_evaluations,
        before.rhs_evaluations + 1 + 6 * attempts
    );
    assert!((s.y()[0] - ExpSin::exact(s.t())).abs() < 1e-2);
}

#[test]
fn a_jump_at_the_current_time_keeps_the_dense_output_and_a_reset_drops_it() {
    let mut s = stepper_after(4, SolverOptions::default());
    let (a, b) = (s.t_previous(), s.t());
    let mid = 0.5 * (a + b);
    let mut before = [0.0];
    s.interpolate(mid, &mut before).unwrap();
    let y_end = s.y()[0];
    s.set_state(b, &[7.0]).unwrap();
    assert_eq!(s.y(), &[7.0]);
    let mut out = [0.0];
    s.interpolate(mid, &mut out).unwrap();
    assert_eq!(out, before);
    s.interpolate(b, &mut out).unwrap();
    assert_eq!(out[0], y_end, "the path up to the jump");
    s.set_state(0.0, &[1.0]).unwrap();
    assert_eq!((s.t_previous(), s.t()), (0.0, 0.0));
    assert!(s.interpolate(mid, &mut out).is_err());
    assert!(matches!(
        s.set_state(0.0, &[1.0, 2.0]),
        Err(SolverError::DimensionMismatch { .. })
    ));
    assert!(matches!(
        DormandPrince::new(&ExpSin, 0.0, &[1.0, 2.0], SolverOptions::default()),
        Err(SolverError::DimensionMismatch { .. })
    ));
}

#[test]
fn a_stop_time_that_is_nan_or_past_is_refused() {
    let mut s = stepper_after(2, SolverOptions::default());
    let t = s.t();
    for bad in [f64::NAN, t - 1e-9] {
        assert!(matches!(
            s.step(&mut ExpSin, Some(bad)),
            Err(SolverError::TimeInPast { .. })
        ));
        assert!(s.advance_to(&mut ExpSin, bad).is_err());
    }
    assert_eq!(s.t(), t);
    assert_eq!(
        s.step(&mut ExpSin, Some(t)).unwrap(),
        StepOutcome::ReachedStop
    );
    assert_eq!(s.t(), t);
}
