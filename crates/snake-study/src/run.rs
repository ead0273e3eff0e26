//! Running cases: one case exactly as `snake-cli run` runs a scenario, and
//! many on an explicit rayon pool, in case order, with a cancellation flag
//! and a progress callback.

use std::cell::RefCell;
use std::collections::HashMap;
use std::io::{self, BufWriter, Write};
use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

use rayon::prelude::*;
use snake_core::batch::{BatchCase, LaneResult};
use snake_core::{
    MetricsWindow, Observation, RunError, RunReport, SampleSink, Simulation, SolverStats,
};
use snake_io::output::OutputFile;
use snake_io::record::CsvWriter;
use snake_scenario::Scenario;

use crate::sweep::{case_file_name, value_text, Case, Chunk, Sweep};
use crate::Error;
use snake_scenario::{BatchFromScenario, FromScenario};

/// How one case ended.
#[derive(Debug, Clone, PartialEq)]
pub struct CaseResult {
    /// The run's report, or why it failed.
    pub outcome: Result<RunReport, String>,
    /// Integrator work (also for a failed case, up to the failure).
    pub stats: SolverStats,
    /// Wall time of the case (s); for a case run in batched lanes, its
    /// time in its lane (shared with the lanes beside it).
    pub wall: f64,
    /// Whether the case ran in the batched lanes of
    /// [`snake_core::batch`] (the same results as the scalar path, bit for
    /// bit) rather than on its own.
    pub batched: bool,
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
/// ([`snake_scenario::run::metrics_window`]): a sweep's `periods` (K) overrides
/// the scenario's `metrics.periods`; more periods than fit is an error.
pub fn metrics_window(scenario: &Scenario, periods: Option<u32>) -> Result<MetricsWindow, String> {
    snake_scenario::run::metrics_window(scenario, 0.0, periods).map_err(|e| e.to_string())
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
            batched: false,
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
                batched: false,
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
                batched: false,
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
        batched: false,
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
    // The table of `snake-cli run` for this scenario (guidance, contact
    // and stop columns included).
    let columns = crate::trajectory_columns(scenario, None).map_err(|e| e.to_string())?;
    let writer = CsvWriter::with_columns(out, &columns).map_err(writing)?;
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

/// Counts finished cases for a progress callback (from any thread).
struct ProgressCounter<'a> {
    done: AtomicUsize,
    total: usize,
    progress: &'a (dyn Fn(&Progress) + Sync),
}

impl<'a> ProgressCounter<'a> {
    fn new(total: usize, progress: &'a (dyn Fn(&Progress) + Sync)) -> Self {
        ProgressCounter {
            done: AtomicUsize::new(0),
            total,
            progress,
        }
    }

    /// One more case finished: the callback sees it with the count.
    fn report(&self, case: &Case, result: &CaseResult) {
        let done = self.done.fetch_add(1, Ordering::Relaxed) + 1;
        (self.progress)(&Progress {
            done,
            total: self.total,
            case,
            result,
        });
    }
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
    let counter = ProgressCounter::new(indices.len(), progress);
    let report = |i: usize, result: &CaseResult| counter.report(&sweep.cases[i], result);
    if keep.is_none() {
        let items: Vec<(&Scenario, Option<u32>)> = indices
            .iter()
            .map(|&i| (&sweep.cases[i].scenario, sweep.periods))
            .collect();
        return run_summary_only(pool, &items, cancel, &|k, r| report(indices[k], r));
    }
    pool.install(|| {
        indices
            .par_iter()
            .map(|&i| {
                let case = &sweep.cases[i];
                let keep = keep.map(|dir| dir.join(case_file_name(&sweep.parameters, case)));
                let result = run_case(&case.scenario, sweep.periods, keep.as_deref(), cancel);
                report(i, &result);
                result
            })
            .collect()
    })
}

/// Runs summary-only cases (`(scenario, periods)`, each as [`run_case`]
/// without a trajectory) on `pool`; the results in input order, each
/// handed to `finished` with its position as it ends (from the worker
/// threads).
///
/// On [`CasePath::Batched`], each worker thread runs the cases the batched path covers in lock-step
/// lanes ([`snake_core::batch`], one batch per thread, cases pulled from a
/// shared queue as lanes free up) and the others
/// ([`BatchCase::from_scenario`] refuses them: another method, event
/// functions, an invalid case) on the scalar path, one after the other; a
/// case's result is the same either way, bit for bit
/// ([`CaseResult::batched`] says which path ran).
pub fn run_summary_only(
    pool: &rayon::ThreadPool,
    items: &[(&Scenario, Option<u32>)],
    cancel: &AtomicBool,
    finished: &(dyn Fn(usize, &CaseResult) + Sync),
) -> Vec<CaseResult> {
    run_summary_only_on(CasePath::from_env(), pool, items, cancel, finished)
}

/// Which path runs the summary-only cases of a study.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CasePath {
    /// Every case on its own ([`run_case`]).
    Scalar,
    /// The cases the batched path covers in lock-step lanes, the others
    /// on their own.
    Batched,
}

impl CasePath {
    /// The path of [`run_summary_only`]: [`CasePath::Batched`] by
    /// default, [`CasePath::Scalar`] when the environment variable
    /// `SNAKE_RS_BATCH` is `0`. The results are the same bit for bit; the
    /// lanes are the default because, with the right-hand side in the
    /// lanes, they run the paper's gaits 1.3× as fast per CPU second
    /// (docs/performance.md, "Batched lanes").
    pub fn from_env() -> CasePath {
        match std::env::var_os("SNAKE_RS_BATCH") {
            Some(v) if v == "0" => CasePath::Scalar,
            _ => CasePath::Batched,
        }
    }
}

/// [`run_summary_only`] on the given path.
pub fn run_summary_only_on(
    path: CasePath,
    pool: &rayon::ThreadPool,
    items: &[(&Scenario, Option<u32>)],
    cancel: &AtomicBool,
    finished: &(dyn Fn(usize, &CaseResult) + Sync),
) -> Vec<CaseResult> {
    let n = items.len();
    let results: Mutex<Vec<Option<CaseResult>>> = Mutex::new(vec![None; n]);
    let store = |k: usize, result: CaseResult| {
        finished(k, &result);
        results.lock().unwrap_or_else(|e| e.into_inner())[k] = Some(result);
    };
    // Lanes hold the largest state of the cases (smaller ones padded).
    let max_dim = items
        .iter()
        .map(|(s, _)| lane_dimension(s))
        .max()
        .unwrap_or(0);
    let cursor = AtomicUsize::new(0);
    let workers = pool.current_num_threads().clamp(1, n.max(1));
    let lanes = path == CasePath::Batched;
    let width = snake_core::batch::lane_width();
    pool.scope(|scope| {
        for _ in 0..workers {
            scope.spawn(|_| {
                let started: RefCell<HashMap<usize, Instant>> = RefCell::new(HashMap::new());
                let mut next = || loop {
                    let k = cursor.fetch_add(1, Ordering::Relaxed);
                    if k >= n {
                        return None;
                    }
                    let (scenario, periods) = items[k];
                    let t0 = Instant::now();
                    let case = lanes
                        .then(|| batch_case(scenario, periods, max_dim, cancel))
                        .flatten();
                    match case {
                        Some(case) => {
                            started.borrow_mut().insert(k, t0);
                            return Some((k, case));
                        }
                        None => store(k, run_case(scenario, periods, None, cancel)),
                    }
                };
                let mut done = |k: usize, lane: LaneResult| {
                    let t0 = started.borrow_mut().remove(&k);
                    store(k, lane_case_result(lane, t0, width));
                };
                crate::lanes::run_batch(max_dim, &mut next, &mut done, Some(cancel));
                // A cancelled batch takes no more cases: the rest are
                // reported as not run, as the scalar path reports them.
                loop {
                    let k = cursor.fetch_add(1, Ordering::Relaxed);
                    if k >= n {
                        break;
                    }
                    let (scenario, periods) = items[k];
                    store(k, run_case(scenario, periods, None, cancel));
                }
            });
        }
    });
    results
        .into_inner()
        .unwrap_or_else(|e| e.into_inner())
        .into_iter()
        .map(|r| r.expect("every case ran"))
        .collect()
}

/// The state length of a case in the batched lanes: 2n + 4, plus the
/// n − 1 lagged torques of an actuator with a time constant. (A case whose
/// model has more states runs on the scalar path.)
fn lane_dimension(scenario: &Scenario) -> usize {
    let n = scenario.robot.links as usize;
    let lag = if scenario.actuator.time_constant.is_some() {
        n.saturating_sub(1)
    } else {
        0
    };
    2 * n + 4 + lag
}

/// The case in the batched lanes, or `None` for the scalar path (not
/// covered, invalid, larger than the lanes, or cancelled).
fn batch_case(
    scenario: &Scenario,
    periods: Option<u32>,
    max_dim: usize,
    cancel: &AtomicBool,
) -> Option<BatchCase> {
    if cancel.load(Ordering::Relaxed) {
        return None;
    }
    let valid = scenario.to_valid("case").ok()?;
    let window = metrics_window(scenario, periods).ok()?;
    let case = BatchCase::from_scenario(&valid, Some(window)).ok()?;
    (case.dimension() <= max_dim).then_some(case)
}

/// A lane's result as a case's, in the words of [`run_case`].
/// Its wall time is its time in the lane divided by the lane width (the
/// lanes share the thread).
fn lane_case_result(lane: LaneResult, started: Option<Instant>, lane_width: usize) -> CaseResult {
    let outcome = lane.outcome.map_err(|e| match e {
        RunError::Solver(e) => format!("simulation failed: {e}"),
        RunError::Cancelled { .. } => format!("stopped: {}", cancelled()),
        other => other.to_string(),
    });
    CaseResult {
        outcome,
        stats: lane.stats,
        wall: started.map_or(0.0, |t| t.elapsed().as_secs_f64()) / lane_width as f64,
        batched: true,
    }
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
    let items: Vec<(&Scenario, Option<u32>)> = scenarios.iter().map(|s| (s, None)).collect();
    run_summary_only(pool, &items, cancel, &|_, _| {})
}

/// Runs a [`Chunk`] on `pool` and returns its summary rows, in order:
/// exactly the rows the whole sweep's table has for those cases.
pub fn run_chunk(
    pool: &rayon::ThreadPool,
    chunk: &Chunk,
    cancel: &AtomicBool,
    progress: &(dyn Fn(&Progress) + Sync),
) -> Vec<Vec<String>> {
    let counter = ProgressCounter::new(chunk.case.len(), progress);
    let items: Vec<(&Scenario, Option<u32>)> = chunk
        .case
        .iter()
        .map(|case| (&case.scenario, chunk.periods))
        .collect();
    let results = run_summary_only(pool, &items, cancel, &|k, result| {
        counter.report(&chunk.case[k], result)
    });
    chunk
        .case
        .iter()
        .zip(&results)
        .map(|(case, result)| {
            let values: Vec<String> = case.values.iter().map(value_text).collect();
            crate::summary::row_cells(case.index, &values, chunk.joints, result)
        })
        .collect()
}
