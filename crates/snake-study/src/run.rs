//! Running cases: one case exactly as `snake-cli run` runs a scenario, and
//! many on an explicit rayon pool, in case order, with a cancellation flag
//! and a progress callback.

use std::io::{self, BufWriter, Write};
use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::Instant;

use rayon::prelude::*;
use snake_core::output::OutputFile;
use snake_core::record::CsvWriter;
use snake_core::{
    MetricsWindow, Observation, RunError, RunReport, SampleSink, Scenario, Simulation, SolverStats,
};

use crate::sweep::{case_file_name, value_text, Case, Chunk, Sweep};
use crate::Error;

/// How one case ended.
#[derive(Debug, Clone, PartialEq)]
pub struct CaseResult {
    /// The run's report, or why it failed.
    pub outcome: Result<RunReport, String>,
    /// Integrator work (also for a failed case, up to the failure).
    pub stats: SolverStats,
    /// Wall time of the case (s).
    pub wall: f64,
}

/// The error a sink returns when cancelled.
fn cancelled() -> io::Error {
    io::Error::new(io::ErrorKind::Interrupted, "interrupted")
}

/// Drops the samples (the metrics are accumulated by the simulation);
/// stops the run once `cancel` is set.
struct NullSink<'a> {
    cancel: &'a AtomicBool,
}

impl SampleSink for NullSink<'_> {
    type Error = io::Error;
    fn sample(&mut self, _observation: &Observation) -> Result<(), Self::Error> {
        Ok(())
    }
    fn step_done(&mut self, _t: f64) -> Result<(), Self::Error> {
        if self.cancel.load(Ordering::Relaxed) {
            return Err(cancelled());
        }
        Ok(())
    }
    fn discards_samples(&self) -> bool {
        true
    }
}

/// Streams samples to a CSV writer; stops once `cancel` is set.
struct CsvSink<'a, W: Write> {
    writer: CsvWriter<W>,
    cancel: &'a AtomicBool,
}

impl<W: Write> SampleSink for CsvSink<'_, W> {
    type Error = io::Error;
    fn sample(&mut self, observation: &Observation) -> Result<(), io::Error> {
        self.writer.write(observation)
    }
    fn step_done(&mut self, _t: f64) -> Result<(), Self::Error> {
        if self.cancel.load(Ordering::Relaxed) {
            return Err(cancelled());
        }
        Ok(())
    }
}

/// The metrics window of a case, by the core's one rule
/// ([`snake_core::run::metrics_window`]): a sweep's `periods` (K) overrides
/// the scenario's `metrics.periods`; more periods than fit is an error.
pub fn metrics_window(scenario: &Scenario, periods: Option<u32>) -> Result<MetricsWindow, String> {
    snake_core::run::metrics_window(scenario, 0.0, periods).map_err(|e| e.to_string())
}

/// Runs one case exactly as `snake-cli run` runs a scenario; with `keep`,
/// writes its trajectory CSV there (an [`OutputFile`]: it appears only when
/// complete). A set `cancel` stops it after the current step.
pub fn run_case(
    scenario: &Scenario,
    periods: Option<u32>,
    keep: Option<&Path>,
    cancel: &AtomicBool,
) -> CaseResult {
    let started = Instant::now();
    if cancel.load(Ordering::Relaxed) {
        return CaseResult {
            outcome: Err("not run: interrupted".to_string()),
            stats: SolverStats::default(),
            wall: 0.0,
        };
    }
    let started_simulation = match scenario.to_valid("case") {
        Ok(valid) => Simulation::from_scenario(&valid).map_err(|e| e.to_string()),
        Err(e) => Err(e.to_string()),
    };
    let mut sim = match started_simulation {
        Ok(sim) => sim,
        Err(e) => {
            return CaseResult {
                outcome: Err(format!("cannot start the simulation: {e}")),
                stats: SolverStats::default(),
                wall: started.elapsed().as_secs_f64(),
            }
        }
    };
    let window = match metrics_window(scenario, periods) {
        Ok(w) => w,
        Err(e) => {
            return CaseResult {
                outcome: Err(e),
                stats: SolverStats::default(),
                wall: started.elapsed().as_secs_f64(),
            }
        }
    };
    let times = scenario.output_times();
    let outcome = match keep {
        None => sim
            .run(&times, Some(window), &mut NullSink { cancel })
            .map_err(|e| match e {
                RunError::Solver(e) => format!("simulation failed: {e}"),
                RunError::Sink(e) => format!("stopped: {e}"),
                other => other.to_string(),
            }),
        Some(path) => run_keeping(&mut sim, scenario, window, path, cancel),
    };
    CaseResult {
        outcome,
        stats: sim.stats(),
        wall: started.elapsed().as_secs_f64(),
    }
}

fn run_keeping(
    sim: &mut Simulation,
    scenario: &Scenario,
    window: MetricsWindow,
    path: &Path,
    cancel: &AtomicBool,
) -> Result<RunReport, String> {
    // Only a written trajectory is limited in size (not a summary-only run).
    scenario
        .check_output_size(&path.display().to_string())
        .map_err(|e| e.to_string())?;
    let (output, file) = OutputFile::create(path).map_err(|e| e.to_string())?;
    let out = BufWriter::with_capacity(1 << 16, file);
    let writing = |e: io::Error| format!("{}: writing output: {e}", path.display());
    let writer = CsvWriter::new(out, scenario.robot.links as usize).map_err(writing)?;
    let mut sink = CsvSink { writer, cancel };
    let report = sim
        .run(&scenario.output_times(), Some(window), &mut sink)
        .map_err(|e| match e {
            RunError::Solver(e) => format!("simulation failed: {e}"),
            RunError::Sink(e) => writing(e),
            other => other.to_string(),
        })?;
    sink.writer
        .finish()
        .and_then(|w| w.into_inner().map_err(|e| e.into_error()))
        .map_err(writing)?;
    // A warning of the commit (an old file left under a temporary name)
    // does not fail the case.
    output.commit().map_err(|e| e.to_string())?;
    Ok(report)
}

/// A pool of `threads` worker threads (None: one per core).
pub fn thread_pool(threads: Option<usize>) -> Result<rayon::ThreadPool, Error> {
    let mut builder = rayon::ThreadPoolBuilder::new();
    if let Some(n) = threads {
        builder = builder.num_threads(n);
    }
    builder
        .build()
        .map_err(|e| Error::runtime(format!("cannot start the worker threads: {e}")))
}

/// One finished case, as the progress callback sees it.
pub struct Progress<'a> {
    /// Cases finished so far (this one included).
    pub done: usize,
    /// Cases in this run.
    pub total: usize,
    /// The case.
    pub case: &'a Case,
    /// How it ended.
    pub result: &'a CaseResult,
}

/// Runs the cases `indices` of `sweep` on `pool` and returns their results
/// in the order of `indices` (whatever order they finish in). With `keep`,
/// each case's trajectory is written there. `progress` is called once per
/// finished case, from the worker threads. A set `cancel` stops the running
/// cases after their current step; the cases not started are reported as
/// not run. Panics if an index is out of range.
pub fn run_cases(
    pool: &rayon::ThreadPool,
    sweep: &Sweep,
    indices: &[usize],
    keep: Option<&Path>,
    cancel: &AtomicBool,
    progress: &(dyn Fn(&Progress) + Sync),
) -> Vec<CaseResult> {
    let done = AtomicUsize::new(0);
    let total = indices.len();
    pool.install(|| {
        indices
            .par_iter()
            .map(|&i| {
                let case = &sweep.cases[i];
                let keep = keep.map(|dir| dir.join(case_file_name(&sweep.parameters, case)));
                let result = run_case(&case.scenario, sweep.periods, keep.as_deref(), cancel);
                let n = done.fetch_add(1, Ordering::Relaxed) + 1;
                progress(&Progress {
                    done: n,
                    total,
                    case,
                    result: &result,
                });
                result
            })
            .collect()
    })
}

/// Runs every case of `sweep` (see [`run_cases`]).
pub fn run_all(
    pool: &rayon::ThreadPool,
    sweep: &Sweep,
    keep: Option<&Path>,
    cancel: &AtomicBool,
    progress: &(dyn Fn(&Progress) + Sync),
) -> Vec<CaseResult> {
    let indices: Vec<usize> = (0..sweep.cases.len()).collect();
    run_cases(pool, sweep, &indices, keep, cancel, progress)
}

/// Runs arbitrary scenarios (each as `snake-cli run` would, metrics over
/// the scenario's own window) on `pool`, results in input order.
pub fn run_scenarios(
    pool: &rayon::ThreadPool,
    scenarios: &[Scenario],
    cancel: &AtomicBool,
) -> Vec<CaseResult> {
    pool.install(|| {
        scenarios
            .par_iter()
            .map(|s| run_case(s, None, None, cancel))
            .collect()
    })
}

/// Runs a [`Chunk`] on `pool` and returns its summary rows, in order:
/// exactly the rows the whole sweep's table has for those cases.
pub fn run_chunk(
    pool: &rayon::ThreadPool,
    chunk: &Chunk,
    cancel: &AtomicBool,
    progress: &(dyn Fn(&Progress) + Sync),
) -> Vec<Vec<String>> {
    let done = AtomicUsize::new(0);
    let total = chunk.case.len();
    pool.install(|| {
        chunk
            .case
            .par_iter()
            .map(|case| {
                let result = run_case(&case.scenario, chunk.periods, None, cancel);
                let n = done.fetch_add(1, Ordering::Relaxed) + 1;
                progress(&Progress {
                    done: n,
                    total,
                    case,
                    result: &result,
                });
                let values: Vec<String> = case.values.iter().map(value_text).collect();
                crate::summary::row_cells(case.index, &values, chunk.joints, &result)
            })
            .collect()
    })
}
