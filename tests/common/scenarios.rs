//! Paper scenarios with overrides and their runs, shared by the tests of
//! the model's features (guidance, extensions, the driver, warnings).

use snake_core::{MetricsWindow, Observation, RunReport, Simulation};
use snake_scenario::FromScenario;
use snake_scenario::{Scenario, ScenarioError};

/// The paper scenario with `section.key=value` overrides, or the error.
pub fn try_paper_with(overrides: &[&str]) -> Result<Scenario, ScenarioError> {
    Scenario::paper().with_overrides_str(overrides, "test")
}

/// The paper scenario with `section.key=value` overrides (panics with the
/// message of a refused one).
pub fn paper_with(overrides: &[&str]) -> Scenario {
    try_paper_with(overrides).unwrap_or_else(|e| panic!("{e}"))
}

/// The paper robot in the joint form (`gait.applied_to = "joints"`, the
/// form the heading and path laws drive) with `overrides` after it.
pub fn try_joint_paper_with(overrides: &[&str]) -> Result<Scenario, ScenarioError> {
    let mut all = vec!["gait.applied_to=\"joints\""];
    all.extend_from_slice(overrides);
    try_paper_with(&all)
}

/// The paper scenario cut to `duration` seconds, with `overrides` after it.
pub fn short_paper_with(duration: &str, overrides: &[&str]) -> Scenario {
    let duration = format!("simulation.duration={duration}");
    let mut all = vec![duration.as_str()];
    all.extend_from_slice(overrides);
    paper_with(&all)
}

/// Runs `scenario` over its output grid (with `window`, or the
/// scenario's), keeping every sample.
pub fn run_report(
    scenario: &Scenario,
    window: Option<MetricsWindow>,
) -> (RunReport, Vec<Observation>) {
    let valid = scenario.to_valid("test").unwrap();
    let mut sim = Simulation::from_scenario(&valid).unwrap();
    let mut samples = Vec::new();
    let report = sim
        .run(&valid.output_times(), window, &mut samples)
        .unwrap();
    (report, samples)
}

/// Every observation of a run of `scenario` on its output grid.
pub fn observations(scenario: &Scenario) -> Vec<Observation> {
    run_report(scenario, None).1
}

/// (s, e, L) of the point (px, py) on the segment from `a` to `b`: the
/// distance along it from `a`, the signed cross-track distance (left of
/// the direction of travel positive) and the segment's length (m),
/// written out here independently of the crate's guidance.
pub fn along_cross(a: [f64; 2], b: [f64; 2], px: f64, py: f64) -> (f64, f64, f64) {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let len = dx.hypot(dy);
    let (ux, uy) = (dx / len, dy / len);
    let (rx, ry) = (px - a[0], py - a[1]);
    (rx * ux + ry * uy, -rx * uy + ry * ux, len)
}

/// A sink that keeps no sample.
pub struct Discard;

impl snake_core::SampleSink for Discard {
    type Error = std::convert::Infallible;
    fn sample(&mut self, _: &Observation) -> Result<(), Self::Error> {
        Ok(())
    }
}

/// The metrics of a whole run of `scenario` (`run::run_scenario` with the
/// default options, samples discarded); panics when the run fails or has
/// no metrics.
pub fn metrics_of(scenario: &Scenario) -> snake_core::Metrics {
    snake_scenario::run::run_scenario(
        &scenario.to_valid("test").unwrap(),
        &snake_scenario::run::RunOptions::default(),
        &mut Discard,
    )
    .unwrap()
    .report
    .metrics
    .unwrap()
}
