//! The one way to run a scenario, shared by every front end (the CLI's
//! `run`, `sweep` and `plot`, Python, the browser): build the simulation,
//! choose the metrics window, run over the output grid, report.
//!
//! ```
//! use snake_scenario::run::{run_scenario, RunOptions};
//! use snake_scenario::Scenario;
//!
//! let mut scenario = Scenario::paper();
//! scenario.simulation.duration = 6.0;
//! scenario.simulation.output_interval = 0.5;
//! let mut samples = Vec::new();
//! let scenario = scenario.into_valid("example").unwrap();
//! let done = run_scenario(&scenario, &RunOptions::default(), &mut samples).unwrap();
//! assert_eq!(samples.len(), 13);
//! let metrics = done.report.metrics.unwrap();
//! assert!(metrics.mean_forward_velocity > 0.0);
//! assert!(metrics.energy > 0.0);
//! ```

use std::sync::atomic::AtomicBool;

use snake_core::metrics::{MetricsWindow, MetricsWindowError};
use snake_core::simulation::{RunError, RunReport, SampleSink, Simulation};

use crate::scenario::{Scenario, ValidScenario};
use crate::FromScenario;

/// What a scenario run may be asked beyond the scenario itself.
#[derive(Debug, Clone, Copy, Default)]
pub struct RunOptions<'a> {
    /// Average the metrics over the last K whole gait periods, overriding
    /// the scenario's `metrics.periods` (a sweep's or a figure's K).
    pub metrics_periods: Option<u32>,
    /// Checked after every accepted step: once it is set, the run stops
    /// with [`RunError::Cancelled`] (a Ctrl-C handler, another thread).
    pub cancel: Option<&'a AtomicBool>,
}

/// A finished scenario run: the simulation at its end and its report.
#[derive(Debug, Clone)]
pub struct ScenarioRun {
    /// The simulation at the end of the run (final state, model, stats).
    pub simulation: Simulation,
    /// Statistics, metrics and sample count.
    pub report: RunReport,
}

/// The metrics window of a run of `scenario` that starts at `start_time`
/// (s) and lasts `simulation.duration`: the last K whole gait periods, K
/// from `periods` or else the scenario's `metrics.periods`, or by default
/// the whole periods in the last third of the run. Asking for more periods
/// than fit is an error naming how many fit.
pub fn metrics_window(
    scenario: &Scenario,
    start_time: f64,
    periods: Option<u32>,
) -> Result<MetricsWindow, MetricsWindowError> {
    let requested = periods.or(scenario
        .metrics
        .periods
        .map(|k| k.clamp(1, u32::MAX as i64) as u32));
    MetricsWindow::try_last_periods(
        start_time,
        scenario.simulation.duration,
        scenario.serpenoid().period(),
        requested,
    )
}

/// Runs `scenario` from its initial state over its output grid, delivering
/// every sample to `sink`, with the metrics over [`metrics_window`].
pub fn run_scenario<S: SampleSink>(
    scenario: &ValidScenario,
    options: &RunOptions<'_>,
    sink: &mut S,
) -> Result<ScenarioRun, RunError<S::Error>> {
    let mut simulation = Simulation::from_scenario(scenario)?;
    let report = run_prepared(&mut simulation, scenario, options, sink)?;
    Ok(ScenarioRun { simulation, report })
}

/// [`run_scenario`] on a simulation the caller built from `scenario` with
/// [`FromScenario::from_scenario`] (e.g. to give a sink a copy of its model
/// first): the same window, output grid and cancellation.
pub fn run_prepared<S: SampleSink>(
    simulation: &mut Simulation,
    scenario: &ValidScenario,
    options: &RunOptions<'_>,
    sink: &mut S,
) -> Result<RunReport, RunError<S::Error>> {
    let window = metrics_window(scenario, simulation.time(), options.metrics_periods)?;
    simulation.run_cancellable(&scenario.output_times(), Some(window), sink, options.cancel)
}
