//! The batched (lock-step lane) Dormand–Prince of `snake_core::batch`
//! against the scalar path. With each lane on its own scalar right-hand
//! side (`BatchCase::with_scalar_rhs`), every lane's statistics, final
//! state, metrics and errors are those of `Simulation::run` of the same
//! case, bit for bit, over random scenarios (2–12 links, gains, tolerances, friction models,
//! formulations, controllers, torque limits, ramps, step controllers), with
//! lanes of different sizes and durations finishing at different times,
//! lanes failing beside lanes that finish, every lane width, and a batch
//! of one. With the right-hand side in the lanes (the default where it
//! covers the case: its sin and cos are a polynomial, not libm's bits),
//! the same comparison holds to a measured relative tolerance, and the
//! lanes it does not cover stay bit for bit beside it.

use std::collections::BTreeMap;
use std::sync::atomic::AtomicBool;

use snake_core::batch::{BatchCase, BatchStats, LaneResult, NotBatched};
use snake_core::integrate::SolverError;
use snake_core::{Controller, RunError, RunReport, Simulation};
use snake_scenario::Scenario;
use snake_study::lanes::run_batch_with_width;

use snake_core::DiscardSamples as Discard;
use snake_scenario::{BatchFromScenario, FromScenario};

/// A small deterministic generator (SplitMix64).
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
    fn pick<'a>(&mut self, options: &[&'a str]) -> &'a str {
        options[(self.next() % options.len() as u64) as usize]
    }
}

/// A random covered scenario: 2–12 links, random gait, gains, tolerances,
/// friction, formulation, controller and options; 1.5–4 s.
fn random_scenario(rng: &mut Rng) -> Scenario {
    let links = 2 + rng.next() % 11;
    let mut sets = vec![
        format!("robot.links={links}"),
        format!("gait.amplitude_deg={}", rng.uniform(10.0, 60.0)),
        format!("gait.phase_shift_deg={}", rng.uniform(20.0, 120.0)),
        format!("gait.angular_frequency={}", rng.uniform(1.0, 5.0)),
        format!("gait.applied_to={}", rng.pick(&["links", "joints"])),
        format!("controller.kp={}", rng.uniform(5.0, 150.0)),
        format!("controller.kd={}", rng.uniform(0.5, 5.0)),
        format!("solver.rtol={}", 10f64.powf(rng.uniform(-7.0, -3.0))),
        format!("solver.atol={}", 10f64.powf(rng.uniform(-9.0, -5.0))),
        format!(
            "solver.step_controller={}",
            rng.pick(&["\"pi\"", "\"integral\""])
        ),
        format!(
            "solver.dynamics={}",
            rng.pick(&["\"reduced\"", "\"banded\"", "\"auto\""])
        ),
        format!(
            "friction.model={}",
            rng.pick(&["\"viscous\"", "\"coulomb\"", "\"viscous_coulomb\""])
        ),
        format!("friction.smoothing_velocity={}", rng.uniform(0.01, 0.1)),
        format!("simulation.duration={}", rng.uniform(1.5, 4.0)),
    ];
    let controller = rng.pick(&["pd", "pd", "pd_reference_rate", "feedback_linearizing"]);
    sets.push(format!("controller.kind=\"{controller}\""));
    if controller == "feedback_linearizing" {
        sets.push(format!("controller.kp={}", rng.uniform(5.0, 30.0)));
        sets.push(format!("controller.kd={}", rng.uniform(2.0, 8.0)));
    }
    if rng.next().is_multiple_of(3) {
        sets.push(format!("controller.max_torque={}", rng.uniform(0.1, 2.0)));
    }
    if rng.next().is_multiple_of(3) {
        sets.push(format!("gait.ramp_time={}", rng.uniform(0.1, 1.0)));
    }
    if rng.next().is_multiple_of(4) {
        sets.push(format!("solver.max_step={}", rng.uniform(0.005, 0.05)));
    }
    let refs: Vec<&str> = sets.iter().map(String::as_str).collect();
    Scenario::paper()
        .with_overrides_str(&refs, "random")
        .unwrap_or_else(|e| panic!("{e}: {sets:?}"))
}

/// What the scalar path gives: the report (or error), statistics, time and
/// final state of `Simulation::run` with the scenario's own window.
struct Scalar {
    outcome: Result<RunReport, String>,
    stats: snake_core::SolverStats,
    time: f64,
    state: Vec<f64>,
}

fn scalar(scenario: &Scenario) -> Scalar {
    let valid = scenario.to_valid("scalar").unwrap();
    scalar_run(Simulation::from_scenario(&valid).unwrap(), &valid)
}

/// The scalar run of `sim` over the output grid and window of `valid`.
fn scalar_run(mut sim: Simulation, valid: &snake_scenario::ValidScenario) -> Scalar {
    let window = snake_scenario::run::metrics_window(valid, 0.0, None).unwrap();
    let outcome = sim
        .run(&valid.output_times(), Some(window), &mut Discard)
        .map_err(|e| match e {
            RunError::Solver(e) => format!("{e:?}"),
            other => other.to_string(),
        });
    Scalar {
        outcome,
        stats: sim.stats(),
        time: sim.time(),
        state: sim.state().to_vec(),
    }
}

/// The case of `scenario` on the batched path, each lane on its own
/// scalar right-hand side (bit for bit with the scalar path).
fn batch_case(scenario: &Scenario) -> BatchCase {
    lane_case(scenario).with_scalar_rhs()
}

/// The case of `scenario` on the batched path with the right-hand side in
/// the lanes where it covers the case.
fn lane_case(scenario: &Scenario) -> BatchCase {
    let valid = scenario.to_valid("batch").unwrap();
    let window = snake_scenario::run::metrics_window(&valid, 0.0, None).unwrap();
    BatchCase::from_scenario(&valid, Some(window)).unwrap()
}

/// Runs `cases` in lanes of `width`; the results by case index, each
/// reported exactly once.
fn run_lanes(width: usize, cases: Vec<BatchCase>) -> BTreeMap<usize, LaneResult> {
    run_lanes_with_stats(width, cases).0
}

/// [`run_lanes`] and the batch's statistics.
fn run_lanes_with_stats(
    width: usize,
    cases: Vec<BatchCase>,
) -> (BTreeMap<usize, LaneResult>, BatchStats) {
    let max_dim = cases.iter().map(BatchCase::dimension).max().unwrap_or(0);
    let total = cases.len();
    let mut queue = cases.into_iter().enumerate();
    let mut results = BTreeMap::new();
    let stats = run_batch_with_width(
        width,
        max_dim,
        &mut || queue.next(),
        &mut |id, result| {
            assert!(results.insert(id, result).is_none(), "case {id} twice");
        },
        None,
    );
    assert_eq!(results.len(), total);
    assert_eq!(stats.cases, total as u64);
    (results, stats)
}

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

/// A lane's result is the scalar run's, bit for bit (reports compared by
/// their Debug text, which prints every f64 exactly).
fn assert_same(what: &str, lane: &LaneResult, scalar: &Scalar) {
    let lane_outcome = match &lane.outcome {
        Ok(report) => Ok(report.clone()),
        Err(RunError::Solver(e)) => Err(format!("{e:?}")),
        Err(other) => Err(other.to_string()),
    };
    assert_eq!(
        format!("{lane_outcome:?}"),
        format!("{:?}", scalar.outcome),
        "{what}"
    );
    assert_eq!(lane.stats, scalar.stats, "{what}");
    assert_eq!(lane.time.to_bits(), scalar.time.to_bits(), "{what}");
    assert_eq!(bits(&lane.state), bits(&scalar.state), "{what}");
}

#[test]
fn random_lanes_equal_the_scalar_path_bit_for_bit() {
    let mut rng = Rng(28);
    let scenarios: Vec<Scenario> = (0..24).map(|_| random_scenario(&mut rng)).collect();
    let expected: Vec<Scalar> = scenarios.iter().map(scalar).collect();
    // Every lane width: 1 (a batch of one at a time) to 8; each lane on
    // its scalar right-hand side, and with the right-hand side in the
    // lanes where it covers the case (libm's sin and cos).
    for width in [1, 2, 4, 8] {
        for (how, make) in [
            ("scalar rhs", batch_case as fn(&Scenario) -> BatchCase),
            ("lane rhs", lane_case),
        ] {
            let results = run_lanes(width, scenarios.iter().map(make).collect());
            for (i, s) in scenarios.iter().enumerate() {
                assert_same(
                    &format!("{how}, width {width}, case {i}: {:?}", s.robot.links),
                    &results[&i],
                    &expected[i],
                );
            }
        }
    }
    // The test can fail: the cases differ from each other.
    assert_ne!(bits(&expected[0].state), bits(&expected[1].state));
    assert!(expected.iter().all(|e| e.outcome.is_ok()));
}

/// The paper scenario in a full batch: every lane's 60-s run is the
/// scalar one's, and one case alone gives what it gives among seven
/// others.
#[test]
fn the_paper_gait_in_a_batch_of_one_and_of_many() {
    let paper = Scenario::paper();
    let expected = scalar(&paper);
    assert!(expected.stats.accepted_steps > 1000);
    let alone = run_lanes(8, vec![batch_case(&paper)]);
    assert_same("alone", &alone[&0], &expected);
    let mut rng = Rng(7);
    let mut cases = vec![batch_case(&paper)];
    cases.extend((0..7).map(|_| batch_case(&random_scenario(&mut rng))));
    let many = run_lanes(8, cases);
    assert_same("among others", &many[&0], &expected);
}

/// A lane that exhausts its step budget, one whose accelerations overflow
/// (its step shrinks below the smallest allowed) and one that is not
/// finite at its start fail with the scalar path's error
/// at its time, with its statistics and last state, while the lanes beside
/// them finish with their own correct results; the failed lanes are
/// refilled.
#[test]
fn failing_lanes_leave_the_others_alone() {
    let mut rng = Rng(99);
    let good: Vec<Scenario> = (0..9).map(|_| random_scenario(&mut rng)).collect();
    let budget = Scenario::paper()
        .with_overrides_str(&["solver.max_steps=120", "robot.links=7"], "budget")
        .unwrap();
    // External torques of 1e300 N·m: the accelerations overflow.
    let overflow = |torque: f64| {
        let s = Scenario::paper()
            .with_overrides_str(&["controller.kind=\"external\""], "overflow")
            .unwrap()
            .to_valid("overflow")
            .unwrap();
        let mut model = s.build_model();
        model.set_controller(Controller::External);
        model.set_external_torques(&[torque; 4]).unwrap();
        (s, model)
    };
    let scalar_of = |torque: f64| {
        let (s, model) = overflow(torque);
        let state = s.initial_state(&model);
        scalar_run(
            Simulation::new(model, 0.0, &state, s.solver_options()).unwrap(),
            &s,
        )
    };
    let case_of = |torque: f64| {
        let (s, model) = overflow(torque);
        let window = snake_scenario::run::metrics_window(&s, 0.0, None).unwrap();
        let state = s.initial_state(&model);
        BatchCase::new(
            model,
            0.0,
            &state,
            s.solver_options(),
            &s.output_times(),
            Some(window),
            9.81,
        )
        .unwrap()
    };
    let mut cases: Vec<BatchCase> = Vec::new();
    let mut expected: Vec<Scalar> = Vec::new();
    for (i, g) in good.iter().enumerate() {
        cases.push(batch_case(g));
        expected.push(scalar(g));
        match i {
            1 => {
                cases.push(batch_case(&budget));
                expected.push(scalar(&budget));
            }
            3 => {
                cases.push(case_of(1e300));
                expected.push(scalar_of(1e300));
            }
            5 => {
                cases.push(case_of(f64::NAN));
                expected.push(scalar_of(f64::NAN));
            }
            _ => {}
        }
    }
    let results = run_lanes(4, cases);
    for (i, e) in expected.iter().enumerate() {
        assert_same(&format!("case {i}"), &results[&i], e);
    }
    // The three failures are what they claim to be.
    let failed: Vec<String> = expected
        .iter()
        .filter_map(|e| e.outcome.as_ref().err().cloned())
        .collect();
    assert_eq!(failed.len(), 3, "{failed:?}");
    assert!(failed[0].starts_with("StepBudgetExhausted"), "{failed:?}");
    assert!(failed[1].starts_with("StepSizeTooSmall"), "{failed:?}");
    assert!(failed[2].starts_with("NonFiniteState"), "{failed:?}");
    assert!(matches!(
        results[&2].outcome,
        Err(RunError::Solver(SolverError::StepBudgetExhausted { .. }))
    ));
}

/// What the batched path does not cover is refused with the reason, and a
/// set cancellation flag ends every lane as cancelled.
#[test]
fn uncovered_cases_are_refused_and_cancellation_ends_every_lane() {
    for sets in [
        &["solver.method=\"stiff\""][..],
        &[
            "gait.applied_to=joints",
            "guidance.kind=path",
            "guidance.waypoints=[[0,0],[1,0]]",
        ][..],
    ] {
        let s = Scenario::paper()
            .with_overrides_str(sets, "t")
            .unwrap()
            .to_valid("t")
            .unwrap();
        assert!(matches!(
            BatchCase::from_scenario(&s, None),
            Err(NotBatched::Uncovered(_))
        ));
    }
    let cancel = AtomicBool::new(true);
    let mut queue = (0..3).map(|i| (i, batch_case(&Scenario::paper())));
    let mut ended = Vec::new();
    run_batch_with_width(
        2,
        14,
        &mut || queue.next(),
        &mut |id, r| ended.push((id, r)),
        Some(&cancel),
    );
    // Nothing was loaded before the flag was seen.
    assert!(ended.is_empty());
}

/// A random scenario the lane right-hand side covers: 2–12 links, random
/// gait (both forms, both envelopes), PD gains (both PD laws), viscous
/// friction with and without the link torque, tolerances, torque limits,
/// step controllers and `max_step`, the banded form; `duration` s.
fn random_covered(rng: &mut Rng, duration: f64) -> Scenario {
    let links = 2 + rng.next() % 11;
    let mut sets = vec![
        format!("robot.links={links}"),
        format!("gait.amplitude_deg={}", rng.uniform(10.0, 60.0)),
        format!("gait.phase_shift_deg={}", rng.uniform(20.0, 120.0)),
        format!("gait.angular_frequency={}", rng.uniform(1.0, 5.0)),
        format!("gait.applied_to={}", rng.pick(&["links", "joints"])),
        format!(
            "gait.kind={}",
            rng.pick(&["\"lateral_undulation\"", "\"eel_like\""])
        ),
        format!("gait.offset_deg={}", rng.uniform(-10.0, 10.0)),
        format!(
            "controller.kind={}",
            rng.pick(&["\"pd\"", "\"pd_reference_rate\""])
        ),
        format!("controller.kp={}", rng.uniform(5.0, 150.0)),
        format!("controller.kd={}", rng.uniform(0.5, 5.0)),
        format!("friction.ct={}", rng.uniform(0.2, 1.0)),
        format!("friction.cn={}", rng.uniform(2.0, 10.0)),
        format!("friction.link_torque={}", rng.pick(&["true", "false"])),
        format!("solver.rtol={}", 10f64.powf(rng.uniform(-8.0, -3.0))),
        format!("solver.atol={}", 10f64.powf(rng.uniform(-10.0, -6.0))),
        format!(
            "solver.step_controller={}",
            rng.pick(&["\"pi\"", "\"integral\""])
        ),
        format!("solver.dynamics={}", rng.pick(&["\"banded\"", "\"auto\""])),
        format!("simulation.duration={duration}"),
    ];
    if rng.next().is_multiple_of(3) {
        sets.push(format!("controller.max_torque={}", rng.uniform(0.1, 2.0)));
    }
    if rng.next().is_multiple_of(4) {
        sets.push(format!("solver.max_step={}", rng.uniform(0.005, 0.05)));
    }
    let refs: Vec<&str> = sets.iter().map(String::as_str).collect();
    Scenario::paper()
        .with_overrides_str(&refs, "covered")
        .unwrap_or_else(|e| panic!("{e}: {sets:?}"))
}

/// The numeric metrics of a report, by name.
fn metric_values(report: &RunReport) -> Vec<(&'static str, f64)> {
    let m = report.metrics.as_ref().expect("metrics");
    let mut v = vec![
        ("mean_forward_velocity", m.mean_forward_velocity),
        ("distance", m.distance),
        ("displacement_x", m.displacement_x),
        ("final_heading", m.final_heading),
        ("max_abs_py", m.max_abs_py),
        ("mean_power", m.mean_power),
        ("mean_absolute_power", m.mean_absolute_power),
        ("energy", m.energy),
        ("rms_torque", m.rms_torque),
        ("peak_torque", m.peak_torque),
        ("peak_torque_run", m.peak_torque_run),
        ("peak_power_run", m.peak_power_run),
        ("max_joint_angle_run", m.max_joint_angle_run),
    ];
    v.extend(
        m.rms_tracking_error
            .iter()
            .map(|e| ("rms_tracking_error", *e)),
    );
    v.extend(m.cost_of_transport.map(|c| ("cost_of_transport", c)));
    v
}

/// The largest relative difference of a lane's result from the scalar
/// run's: the final state (max-norm, relative to the state's max-norm)
/// and every metric (relative to its magnitude, floored at 1e-9 of the
/// largest metric so that a metric that is zero in exact arithmetic does
/// not divide by its rounding). The statistics must be equal.
fn relative_divergence(what: &str, lane: &LaneResult, scalar: &Scalar) -> f64 {
    let report = lane.outcome.as_ref().expect("lane finished");
    let expected = scalar.outcome.as_ref().expect("scalar finished");
    assert_eq!(lane.stats, scalar.stats, "{what}: steps differ");
    assert_eq!(lane.time.to_bits(), scalar.time.to_bits(), "{what}");
    let norm = scalar.state.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    let diff = lane
        .state
        .iter()
        .zip(&scalar.state)
        .fold(0.0f64, |a, (x, y)| a.max((x - y).abs()));
    let mut worst = diff / norm;
    let mut at = "state";
    let (a, b) = (metric_values(report), metric_values(expected));
    assert_eq!(a.len(), b.len(), "{what}");
    let scale = b.iter().fold(0.0f64, |s, (_, v)| s.max(v.abs()));
    for ((name, x), (_, y)) in a.iter().zip(&b) {
        let rel = (x - y).abs() / y.abs().max(1e-9 * scale);
        assert!(rel.is_finite(), "{what}: {name} {x} {y}");
        if rel > worst {
            (worst, at) = (rel, name);
        }
    }
    eprintln!("{what}: {worst:e} ({at}; state {:e})", diff / norm);
    worst
}

/// The right-hand side in the lanes (libm's sin and cos) against the
/// scalar path: random covered scenarios (2–12 links mixed in one batch,
/// both gait forms and envelopes, both PD laws, viscous friction with and
/// without the link torque, torque limits, tolerances 1e-8–1e-3), at
/// widths 2, 4 and 8, every lane bit for bit the scalar run, with every
/// stage of every lane evaluated in the lanes; uncovered cases beside
/// them (the reduced form, Coulomb friction, feedback linearisation, a
/// ramp) on their own scalar right-hand side, also bit for bit.
#[test]
fn the_lane_rhs_equals_the_scalar_path_bit_for_bit() {
    let mut rng = Rng(2028);
    let covered: Vec<Scenario> = (0..20).map(|_| random_covered(&mut rng, 3.0)).collect();
    let expected: Vec<Scalar> = covered.iter().map(scalar).collect();
    for s in &covered {
        assert_eq!(lane_case(s).lane_rhs(), Ok(()), "{s:?}");
    }
    for width in [2, 4, 8] {
        let (results, stats) = run_lanes_with_stats(width, covered.iter().map(lane_case).collect());
        // Every stage of every lane in the lanes (one pass per size).
        assert_eq!(stats.lane_rhs_evaluations, 6 * stats.lane_attempts);
        for (i, e) in expected.iter().enumerate() {
            assert_same(&format!("width {width}, case {i}"), &results[&i], e);
        }
    }
    let mut rng = Rng(5);
    let mut cases = Vec::new();
    let mut uncovered = Vec::new();
    for (i, s) in covered.iter().take(8).enumerate() {
        cases.push(lane_case(s));
        let extra: &[&str] = if i % 2 == 0 {
            &["solver.dynamics=\"reduced\"", "gait.ramp_time=0.5"]
        } else {
            &["solver.dynamics=\"reduced\""]
        };
        let u = random_scenario(&mut rng)
            .with_overrides_str(extra, "uncovered")
            .unwrap();
        assert!(lane_case(&u).lane_rhs().is_err());
        uncovered.push(scalar(&u));
        cases.push(lane_case(&u));
    }
    let (results, stats) = run_lanes_with_stats(4, cases);
    assert!(stats.lane_rhs_evaluations > 0);
    for (i, e) in uncovered.iter().enumerate() {
        assert_same(&format!("uncovered {i}"), &results[&(2 * i + 1)], e);
        assert_same(&format!("covered {i}"), &results[&(2 * i)], &expected[i]);
    }
}

/// Relative divergence from the scalar run of a run with the polynomial
/// sin and cos (`LaneTrig::Polynomial`) whose step decisions agree with
/// the scalar run's: set from the largest measured here (2.9e-12 on the
/// paper gait, 2.0e-11 on the random cases: peak torques, maxima of
/// kp·(φ_ref − φ) − kd·φ̇ whose cancellation magnifies the ~1e-16
/// differences of sin and cos; final states 4e-13) with a margin of 2.5.
const POLYNOMIAL_TOLERANCE: f64 = 5e-11;

/// The right-hand side in the lanes with the polynomial sin and cos: the
/// paper gait's 60-s run takes the scalar run's steps and is within
/// [`POLYNOMIAL_TOLERANCE`] of it, as is every random run that took the
/// same steps. An accept/reject decision can flip (an error norm within
/// rounding of 1; 10 of 40 random runs here, at rtol down to 1e-8), after
/// which the two runs are different solutions of the same accuracy: their
/// final states are then bounded by the solver's tolerance (measured at
/// most 29·rtol; bound 100·rtol), not by rounding.
#[test]
fn the_polynomial_trig_agrees_to_rounding_until_a_step_decision_flips() {
    use snake_core::batch::LaneTrig;
    let mut rng = Rng(2028);
    let covered: Vec<Scenario> = (0..20).map(|_| random_covered(&mut rng, 3.0)).collect();
    let expected: Vec<Scalar> = covered.iter().map(scalar).collect();
    let poly = |s: &Scenario| lane_case(s).with_trig(LaneTrig::Polynomial);
    let (mut worst, mut same_steps, mut worst_tol) = (0.0f64, 0, 0.0f64);
    for width in [2, 8] {
        let results = run_lanes(width, covered.iter().map(poly).collect());
        for (i, e) in expected.iter().enumerate() {
            let what = format!("width {width}, case {i}");
            let r = &results[&i];
            let norm = e.state.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            let diff = r
                .state
                .iter()
                .zip(&e.state)
                .fold(0.0f64, |a, (x, y)| a.max((x - y).abs()));
            let in_rtol = diff / norm / covered[i].solver.rtol;
            worst_tol = worst_tol.max(in_rtol);
            assert!(in_rtol <= 100.0, "{what}: {in_rtol}·rtol");
            // The two groups are far apart: rounding (≤ 2e-11) or a
            // flipped decision (≥ 2e-8; equal counts of accepted and
            // rejected steps do not exclude a rejection at another step).
            if r.stats == e.stats && diff / norm < 1e-9 {
                same_steps += 1;
                worst = worst.max(relative_divergence(&what, r, e));
            }
        }
    }
    let paper = Scenario::paper();
    let e = scalar(&paper);
    let alone = run_lanes(8, vec![poly(&paper)]);
    let d = relative_divergence("paper", &alone[&0], &e);
    eprintln!(
        "polynomial trig: paper {d:e}; {same_steps} of 40 random runs took the scalar steps, \
         largest divergence {worst:e}; the others within {worst_tol:.1}·rtol"
    );
    assert!(worst.max(d) <= POLYNOMIAL_TOLERANCE, "{worst:e} {d:e}");
    assert!(
        d > 0.0,
        "the polynomial is not libm: the runs cannot be equal"
    );
    assert!(same_steps >= 25, "{same_steps}");
}

/// The paper's 60-s gait with the lane right-hand side, alone and among
/// seven other gaits of 60 s: the scalar run bit for bit.
#[test]
fn the_paper_gait_with_the_lane_rhs() {
    let paper = Scenario::paper();
    let expected = scalar(&paper);
    let alone = run_lanes(8, vec![lane_case(&paper)]);
    assert_same("alone", &alone[&0], &expected);
    let mut rng = Rng(11);
    let mut cases = vec![lane_case(&paper)];
    cases.extend((0..7).map(|_| lane_case(&random_covered(&mut rng, 60.0))));
    let many = run_lanes(8, cases);
    assert_same("among others", &many[&0], &expected);
}
