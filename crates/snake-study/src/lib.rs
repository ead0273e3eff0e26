//! # snake-study: studies of snake-rs as a library
//!
//! The study engine behind `snake-cli sweep` and `snake_rs.Sweep`:
//!
//! * [`Sweep`]: a sweep file (or parameters given in code) parsed,
//!   validated and expanded into [`Case`]s, by a [`Design`]: a full grid
//!   of any number of parameters, a zip, or a sampled design (Latin
//!   hypercube or random, deterministic for a seed through the
//!   self-contained [`rng::SplitMix64`]);
//! * [`run_cases`] / [`run_all`]: cases run on an explicit rayon pool
//!   ([`thread_pool`]), results in case order, a cancellation flag and a
//!   progress callback passed in (no global state);
//! * [`Summary`]: the table of one row per case, its CSV (the bytes of
//!   `snake-cli sweep`), failures per case in their rows;
//! * [`evaluate_points`]: N points of k numeric keys (an N × k matrix) run
//!   as sweep cases in parallel, one metrics row per point, in order (for
//!   external optimisers);
//! * [`OptimizeSpec`] / [`run_optimization`]: gait optimisation by CMA-ES
//!   (`snake-cmaes`) over a box of parameters, an objective of metrics and
//!   constraints on metrics, each population run by [`evaluate_points`];
//!   the [`History`] of every evaluation and its CSV, the best scenario as
//!   a TOML file ([`best_scenario_toml`]).
//!
//! No physics lives here: every number comes from `snake-core`; front ends
//! (CLI, Python) hold argument parsing, files and progress display only.
//!
//! ```no_run
//! use std::sync::atomic::AtomicBool;
//! let sweep = snake_study::Sweep::from_file("configs/fig9_cn_sweep.toml".as_ref(), None)?;
//! let pool = snake_study::thread_pool(Some(2))?;
//! let results = snake_study::run_all(&pool, &sweep, None, &AtomicBool::new(false), &|_| {});
//! let table = snake_study::summary(&sweep, &results);
//! table.write_csv(std::io::stdout()).unwrap();
//! # Ok::<(), snake_study::Error>(())
//! ```

mod columns;
pub mod design;
mod error;
mod evaluate;
pub mod fit;
pub mod fit_solve;
pub mod lanes;
mod optimize;
mod optimize_history;
pub mod rng;
mod run;
mod summary;
mod sweep;

pub use columns::trajectory_columns;
pub use design::Design;
pub use error::{Error, ErrorKind};
pub use evaluate::{evaluate_points, PointKeys, PointResult, PointStatus};
pub use fit::{FitSpec, TIME_OFFSET_KEY};
pub use fit_solve::{fitted_scenario_toml, run_fit, simulate_columns, FitProgress, FitResult};
pub use optimize::{
    best_scenario_toml, run_optimization, CmaesSettings, Constraint, Evaluation, Generation,
    History, Judgement, Objective, OptParameter, OptimizeSpec, Relation, Sense,
    DEFAULT_MAX_EVALUATIONS, DEFAULT_SIGMA0, DEFAULT_TOLERANCE, HISTORY_LEADING, HISTORY_STATUS,
    MAX_EVALUATIONS, MAX_OPT_POPULATION,
};
pub use optimize_history::{spearman, HistoryTable};
/// The worker pool [`thread_pool`] builds (rayon's), for callers that hold one.
pub use rayon::ThreadPool;
pub use run::{
    metrics_window, run_all, run_case, run_cases, run_chunk, run_scenarios, run_summary_only,
    run_summary_only_on, thread_pool, CasePath, CaseResult, Progress,
};
pub use snake_cmaes::Fitness;
pub use summary::{
    header, header_for, metric_goal, row, row_cells, scenarios_summary, summary, Best, Goal,
    Summary, METRIC_COLUMNS, TRAILING_COLUMNS,
};
pub use sweep::{
    apply_set, apply_set_table, case_file_name, describe, key_kind, spaced, typed_values,
    value_text, Case, Chunk, KeyKind, Parameter, Spacing, Sweep, MAX_CASES,
};

/// Shortest text that reads back to the same f64 (as in the trajectory
/// CSV); `NaN`, `inf` and `-inf` for non-finite values.
pub fn format_number(v: f64) -> String {
    if v.is_finite() {
        zmij::Buffer::new().format_finite(v).to_string()
    } else if v.is_nan() {
        "NaN".to_string()
    } else if v > 0.0 {
        "inf".to_string()
    } else {
        "-inf".to_string()
    }
}
