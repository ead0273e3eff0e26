//! The one driver (`Simulation`) and the one metrics accumulator, checked
//! against their documented definitions computed independently from the
//! samples a run delivers (the CSV's rows): the cost of transport's g and
//! window end points, the metrics of a run that ends early at the end of
//! its course, the latched stop, and absurd but finite inputs.

mod common;

use common::scenarios::{paper_with as scenario, run_report};
use snake_core::integrate::SolverError;
use snake_core::{MetricsWindow, Observation, Simulation};
use snake_scenario::Scenario;
use snake_scenario::{ApplyScenario, FromScenario};

/// Runs `s` over its output grid with `window`, keeping every sample.
fn run(s: &Scenario, window: MetricsWindow) -> (snake_core::RunReport, Vec<Observation>) {
    run_report(s, Some(window))
}

/// ∫ f dt over [a, b] by the trapezoid rule on the samples (a, b on the
/// sample grid).
fn integrate(samples: &[Observation], a: f64, b: f64, f: impl Fn(&Observation) -> f64) -> f64 {
    samples
        .windows(2)
        .filter(|w| w[0].t >= a - 1e-9 && w[1].t <= b + 1e-9)
        .map(|w| 0.5 * (w[1].t - w[0].t) * (f(&w[0]) + f(&w[1])))
        .sum()
}

/// Σ |u_i φ̇_i| of a sample (W), from its torques and link rates.
fn absolute_power(o: &Observation) -> f64 {
    o.torques
        .iter()
        .enumerate()
        .map(|(i, u)| (u * (o.theta_rate[i] - o.theta_rate[i + 1])).abs())
        .sum()
}

fn at(samples: &[Observation], t: f64) -> &Observation {
    samples
        .iter()
        .min_by(|a, b| (a.t - t).abs().total_cmp(&(b.t - t).abs()))
        .unwrap()
}

/// The documented definition: CoT = ∫_{t_a}^{t_b} Σ|P_i| dt / (n m g
/// |p(t_b) − p(t_a)|), from the samples.
fn cot_from_samples(samples: &[Observation], a: f64, b: f64, g: f64) -> f64 {
    let energy = integrate(samples, a, b, absolute_power);
    let (pa, pb) = (at(samples, a), at(samples, b));
    let p = snake_core::RobotParams::PAPER;
    energy / (p.links as f64 * p.mass * g * (pb.px - pa.px).hypot(pb.py - pa.py))
}

#[test]
fn the_cost_of_transport_of_an_inner_window_uses_the_windows_own_end_points() {
    let s = scenario(&["simulation.duration=40", "simulation.output_interval=0.001"]);
    let window = MetricsWindow {
        start: 10.0,
        end: 20.0,
        periods: 0,
    };
    let (report, samples) = run(&s, window);
    let m = report.metrics.unwrap();
    let expected = cot_from_samples(&samples, 10.0, 20.0, 9.81);
    let cot = m.cost_of_transport.unwrap();
    assert!(
        (cot / expected - 1.0).abs() < 1e-4,
        "CoT {cot} against {expected} from the samples"
    );
    // And the energy alone.
    let energy = integrate(&samples, 10.0, 20.0, absolute_power);
    assert!((m.energy / energy - 1.0).abs() < 1e-4);
}

#[test]
fn apply_scenario_changes_the_g_of_the_cost_of_transport() {
    let mars = scenario(&["simulation.duration=30", "friction.gravity=3.71"]);
    let earth = scenario(&["simulation.duration=30"]);
    let window = MetricsWindow::last_periods(0.0, 30.0, earth.serpenoid().period(), None);
    let (fresh, _) = run(&mars, window);
    let valid_mars = mars.to_valid("test").unwrap();
    let mut sim = Simulation::from_scenario(&earth.to_valid("test").unwrap()).unwrap();
    assert!(sim.apply_scenario(&valid_mars).unwrap());
    assert_eq!(sim.gravity(), 3.71);
    let mut samples = Vec::new();
    let applied = sim
        .run(&valid_mars.output_times(), Some(window), &mut samples)
        .unwrap();
    let (a, b) = (
        fresh.metrics.unwrap().cost_of_transport.unwrap(),
        applied.metrics.unwrap().cost_of_transport.unwrap(),
    );
    // Viscous friction does not use g: the same trajectory, so the same CoT.
    assert!((a / b - 1.0).abs() < 1e-12, "{a} against {b}");
    // And it is 9.81/3.71 times the CoT at g = 9.81.
    let (at_earth, _) = run(&earth, window);
    let c = at_earth.metrics.unwrap().cost_of_transport.unwrap();
    assert!((a / c - 9.81 / 3.71).abs() < 1e-9, "{a} {c}");
}

fn los_course() -> Scenario {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/los_course.toml");
    Scenario::from_file(&path).unwrap()
}

#[test]
fn a_course_that_stops_at_its_end_has_metrics_over_whole_periods_before_the_end() {
    // Samples fine enough for the trapezoid rule through the torque
    // transients at the corners.
    let mut s = los_course();
    s.simulation.output_interval = 0.001;
    let valid = s.to_valid("los").unwrap();
    let period = valid.serpenoid().period();
    let scheduled = snake_scenario::run::metrics_window(&s, 0.0, None).unwrap();
    let mut sim = Simulation::from_scenario(&valid).unwrap();
    let mut samples = Vec::new();
    let report = sim
        .run(&valid.output_times(), Some(scheduled), &mut samples)
        .unwrap();
    let stop = report.stopped_at.expect("the course ends before 150 s");
    let m = report.metrics.expect("metrics of the course");
    let early = m.early_end.expect("the run ended early");
    assert_eq!(early.ended_at, stop);
    assert_eq!(early.scheduled, scheduled);
    // The rule: the scheduled K whole periods of the grid t_E − jT, the
    // last that end by the stop.
    assert_eq!(m.window.periods, scheduled.periods);
    assert!(m.window.end <= stop && m.window.end > stop - period);
    let j = (scheduled.end - m.window.end) / period;
    assert!((j - j.round()).abs() < 1e-9, "on the grid: {j}");
    assert!(((m.window.end - m.window.start) / period - m.window.periods as f64).abs() < 1e-9);
    // Cross-track RMS and CoT from the samples over that window.
    let (a, b) = (m.window.start, m.window.end);
    let rms = (integrate(&samples, a, b, |o| {
        o.guidance
            .as_ref()
            .map_or(f64::NAN, |g| g.cross_track_error)
            .powi(2)
    }) / (b - a))
        .sqrt();
    let got = m.cross_track_error_rms.expect("cross-track RMS");
    assert!((got / rms - 1.0).abs() < 2e-3, "{got} against {rms}");
    let cot = m.cost_of_transport.expect("cost of transport");
    let expected = cot_from_samples(&samples, a, b, 9.81);
    assert!(
        (cot / expected - 1.0).abs() < 2e-3,
        "{cot} against {expected}"
    );
    let v = integrate(&samples, a, b, |o| o.forward_velocity) / (b - a);
    assert!((m.mean_forward_velocity / v - 1.0).abs() < 2e-3);
    // The stop is latched: going on is an error that changes nothing.
    let before = sim.state().to_vec();
    assert_eq!(sim.stopped_at(), Some(stop));
    for attempt in [sim.advance_to(stop + 10.0), sim.step().map(|_| ())] {
        assert!(
            matches!(attempt, Err(SolverError::Stopped { time }) if time == stop),
            "{attempt:?}"
        );
    }
    assert_eq!(sim.state(), &before[..]);
    assert_eq!(sim.time(), stop);
}

#[test]
fn advance_to_stops_at_the_end_of_the_course_and_stays_there() {
    let s = los_course();
    let valid = s.to_valid("los").unwrap();
    let mut sim = Simulation::from_scenario(&valid).unwrap();
    sim.advance_to(150.0).unwrap();
    let stop = sim.time();
    assert!(stop < 150.0);
    assert_eq!(sim.stopped_at(), Some(stop));
    let cm = (sim.observe().px, sim.observe().py);
    let err = sim.advance_to(160.0).unwrap_err();
    assert!(matches!(err, SolverError::Stopped { .. }));
    assert!(err.to_string().contains("stop_at_end"), "{err}");
    assert_eq!((sim.observe().px, sim.observe().py), cm);
    // A new guidance (here none) lifts the latch.
    sim.set_guidance(None);
    sim.advance_to(stop + 1.0).unwrap();
    assert_eq!(sim.time(), stop + 1.0);
}

#[test]
fn a_run_shorter_than_one_period_says_so_in_its_metrics() {
    // The course ends after ≈ 0.05 m, long before one period of 2.09 s.
    let s = scenario(&[
        "gait.applied_to=joints",
        "guidance.kind=path",
        "guidance.waypoints=[[0,0],[0.02,0]]",
        "guidance.stop_at_end=true",
        "simulation.duration=20",
    ]);
    let valid = s.to_valid("test").unwrap();
    let window = snake_scenario::run::metrics_window(&s, 0.0, None).unwrap();
    let mut sim = Simulation::from_scenario(&valid).unwrap();
    let mut samples = Vec::new();
    let report = sim
        .run(&valid.output_times(), Some(window), &mut samples)
        .unwrap();
    let stop = report.stopped_at.expect("stopped");
    assert!(stop < valid.serpenoid().period(), "{stop}");
    let m = report.metrics.expect("metrics even so");
    let early = m.early_end.unwrap();
    assert!(early.shorter_than_one_period(&m.window));
    assert_eq!(
        (m.window.start, m.window.end, m.window.periods),
        (0.0, stop, 0)
    );
    assert!(early.describe(&m.window).contains("no whole gait period"));
    assert!(m.mean_forward_velocity.is_finite() && m.energy > 0.0);
}

#[test]
fn a_heading_of_1e300_degrees_is_wrapped_not_frozen() {
    let huge = scenario(&["initial.heading_deg=1e300", "simulation.duration=2"]);
    let wrapped = scenario(&[
        &format!("initial.heading_deg={:e}", 1e300f64 % 360.0),
        "simulation.duration=2",
    ]);
    let end = |s: &Scenario| {
        let mut sim = Simulation::from_scenario(&s.to_valid("t").unwrap()).unwrap();
        sim.advance_to(2.0).unwrap();
        sim.state().to_vec()
    };
    let (a, b) = (end(&huge), end(&wrapped));
    assert_eq!(a, b);
    // It moved: the joints follow the gait.
    let start = Simulation::from_scenario(&huge.to_valid("t").unwrap()).unwrap();
    let moved = a
        .iter()
        .zip(start.state())
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max);
    assert!(moved > 0.01, "{moved}");
}

#[test]
fn absurd_inertia_and_frequency_fail_at_validation_naming_the_key() {
    let t = std::time::Instant::now();
    for (set, key, words) in [
        ("robot.inertia=1e-300", "robot.inertia", "1e-6"),
        (
            "gait.angular_frequency=1e300",
            "gait.angular_frequency",
            "1e4",
        ),
        (
            "gait.angular_frequency=-1e5",
            "gait.angular_frequency",
            "1e4",
        ),
    ] {
        let e = Scenario::paper()
            .with_overrides_str(&[set], "test.toml")
            .and_then(|s| s.to_valid("test.toml"))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains(key) && e.contains(words) && e.contains("test.toml"),
            "{e}"
        );
        assert!(!e.contains("window"), "{e}");
    }
    assert!(t.elapsed().as_secs_f64() < 5.0);
    // The bound's edge is a run that works.
    let p = snake_core::RobotParams::PAPER;
    let edge = p.mass * p.half_length * p.half_length * 1e-6;
    scenario(&[&format!("robot.inertia={edge:e}")])
        .to_valid("t")
        .unwrap();
    scenario(&["gait.angular_frequency=1e4"])
        .to_valid("t")
        .unwrap();
}

/// `advance_to(1e308)` is refused after one step (its size tells that the
/// budget cannot get there) instead of spending the whole step budget;
/// the simulation then steps on normally.
#[test]
fn advance_to_a_huge_time_is_refused_without_spending_the_budget() {
    let valid = scenario(&[]).to_valid("t").unwrap();
    let mut sim = Simulation::from_scenario(&valid).unwrap();
    let err = sim.advance_to(1e308).unwrap_err();
    assert!(matches!(err, SolverError::Unreachable { .. }), "{err:?}");
    assert!(err.to_string().contains("solver.max_steps"), "{err}");
    assert!(sim.stats().accepted_steps <= 1, "{:?}", sim.stats());
    let t = sim.step().unwrap();
    assert!(t > 0.0 && sim.stats().accepted_steps <= 2);
    sim.advance_to(2.0).unwrap();
    assert_eq!(sim.time(), 2.0);
}

/// Ignores every sample, and says so.
struct Discarding;

impl snake_core::SampleSink for Discarding {
    type Error = std::convert::Infallible;
    fn sample(&mut self, _: &Observation) -> Result<(), Self::Error> {
        unreachable!("a discarding sink gets no samples")
    }
    fn sample_state(
        &mut self,
        _: &mut snake_core::SnakeModel,
        _: f64,
        _: &[f64],
        _: &mut Observation,
    ) -> Result<(), Self::Error> {
        unreachable!("a discarding sink gets no samples")
    }
    fn discards_samples(&self) -> bool {
        true
    }
}

/// A sink that discards its samples gets none, and the run's report
/// (metrics, statistics, samples counted) and final state are those of
/// a run whose samples are built and kept, bit for bit: for the paper
/// scenario and for path following (events, segment switches).
#[test]
fn discarding_the_samples_changes_no_result() {
    let mut los = Scenario::paper()
        .with_overrides_str(
            &[
                "gait.applied_to=joints",
                "guidance.kind=path",
                "guidance.waypoints=[[0.0, 0.0], [0.5, 0.0], [0.5, 0.5]]",
                "simulation.duration=12",
            ],
            "test",
        )
        .unwrap();
    los.simulation.output_interval = 0.05;
    let mut paper = Scenario::paper();
    paper.simulation.duration = 12.0;
    for scenario in [paper, los] {
        let valid = scenario.into_valid("test").unwrap();
        let window = MetricsWindow::last_periods(0.0, 12.0, valid.serpenoid().period(), None);
        let times = valid.output_times();
        let mut kept = Vec::new();
        let mut a = Simulation::from_scenario(&valid).unwrap();
        let report_a = a.run(&times, Some(window), &mut kept).unwrap();
        let mut b = Simulation::from_scenario(&valid).unwrap();
        let report_b = b.run(&times, Some(window), &mut Discarding).unwrap();
        assert_eq!(report_a.samples, kept.len() as u64);
        assert_eq!(format!("{report_a:?}"), format!("{report_b:?}"));
        let bits = |s: &Simulation| s.state().iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&a), bits(&b));
    }
}
