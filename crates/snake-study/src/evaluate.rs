//! Evaluating points: a base scenario, k numeric keys and N points
//! (an N × k matrix, row-major) run in parallel, one result per point in
//! input order, each with the metrics row of the sweep summary.
//!
//! This is what an optimiser needs (CMA-ES here, pycma or Optuna from
//! Python): the keys and their types are checked once, before anything
//! runs; a point whose values make an invalid scenario (a negative mass)
//! or whose run fails is a failed result in its place, not an error of the
//! whole call. Each point runs exactly as a sweep case does
//! ([`run_case`](crate::run_case)) and its metrics are read from the sweep summary's row
//! ([`row_cells`]), so the numbers are those a sweep over the same values
//! would report, bit for bit.
//!
//! ```no_run
//! use std::sync::atomic::AtomicBool;
//! use snake_scenario::Scenario;
//! let keys = vec!["gait.amplitude_deg".to_string(), "gait.phase_shift_deg".to_string()];
//! let points = [30.0, 60.0, 45.0, 40.0]; // two points (α, β)
//! let pool = snake_study::thread_pool(Some(2))?;
//! let plan = snake_study::PointKeys::new(&Scenario::paper(), &keys, "example")?;
//! let results = snake_study::evaluate_points(&pool, &plan, &points, &AtomicBool::new(false))?;
//! for r in &results {
//!     println!("{:?} {:?}", r.status, r.metric("mean_forward_velocity"));
//! }
//! # Ok::<(), snake_study::Error>(())
//! ```

use std::sync::atomic::AtomicBool;

use snake_core::SolverStats;
use snake_scenario::Scenario;

use crate::run::{run_summary_only, CaseResult};
use crate::summary::{header_for, metric_values, row_cells, METRIC_COLUMNS};
use crate::sweep::{apply_set, key_kind, value_text, KeyKind};
use crate::{format_number, Error};

/// How one point ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PointStatus {
    /// The run completed (its metrics may still be missing: a run that
    /// ended where it began has none).
    Ok,
    /// The point's scenario was invalid, or its run failed or was
    /// interrupted; see [`PointResult::message`].
    Failed,
}

impl PointStatus {
    /// `ok` or `failed`, as the summary's `status` column.
    pub fn name(self) -> &'static str {
        match self {
            PointStatus::Ok => "ok",
            PointStatus::Failed => "failed",
        }
    }
}

/// The result of one point.
#[derive(Debug, Clone, PartialEq)]
pub struct PointResult {
    /// Ok or failed.
    pub status: PointStatus,
    /// Why it failed (empty when ok).
    pub message: String,
    /// The metrics, one per [`METRIC_COLUMNS`] name, in that order (units
    /// as in the sweep summary: m/s, m, rad, W, J, N·m); `None` where the
    /// summary cell is empty (a failed point, no metrics window, no cost of
    /// transport when the CM did not move, no cross-track error without
    /// path following). Never NaN.
    pub metrics: Vec<Option<f64>>,
    /// The point's full sweep-summary row ([`PointKeys::header`] names the
    /// columns): case index, values, status, metrics, per-joint errors,
    /// window, solver statistics, message.
    pub row: Vec<String>,
}

impl PointResult {
    /// The value of metric `name` (a [`METRIC_COLUMNS`] name), if present.
    pub fn metric(&self, name: &str) -> Option<f64> {
        let i = METRIC_COLUMNS.iter().position(|m| *m == name)?;
        self.metrics[i]
    }
}

/// The keys of a point evaluation, checked against a base scenario: every
/// key is a known scenario key holding a number (a float or an integer),
/// none is given twice.
#[derive(Debug, Clone, PartialEq)]
pub struct PointKeys {
    base: Scenario,
    keys: Vec<String>,
    integer: Vec<bool>,
    source: String,
}

impl PointKeys {
    /// Checks `keys` against `base`; `source` names the caller in messages
    /// (a file, `evaluate_many`). Errors (kind `Input`): no keys, an
    /// unknown key (with the nearest valid one), a text key
    /// (`controller.kind`), a key given twice.
    pub fn new(base: &Scenario, keys: &[String], source: &str) -> Result<PointKeys, Error> {
        if keys.is_empty() {
            return Err(Error::input(format!(
                "{source}: no keys: give at least one numeric scenario key"
            )));
        }
        let mut integer = Vec::with_capacity(keys.len());
        for (i, key) in keys.iter().enumerate() {
            if keys[..i].contains(key) {
                return Err(Error::input(format!(
                    "{source}: key `{key}` is given twice"
                )));
            }
            match key_kind(base, key) {
                None => {
                    return Err(Error::input(format!(
                        "{source}: {}",
                        crate::sweep::unknown_key(key)
                    )))
                }
                Some(KeyKind::String) => {
                    return Err(Error::input(format!(
                        "{source}: key `{key}` holds text, not a number; only numeric keys can be evaluated at points (set text keys in the base scenario)"
                    )))
                }
                Some(kind) => integer.push(kind == KeyKind::Integer),
            }
        }
        Ok(PointKeys {
            base: base.clone(),
            keys: keys.to_vec(),
            integer,
            source: source.to_string(),
        })
    }

    /// The keys, in column order.
    pub fn keys(&self) -> &[String] {
        &self.keys
    }

    /// Whether key `i` holds an integer (`robot.links`): its values must
    /// be whole numbers.
    pub fn is_integer(&self, i: usize) -> bool {
        self.integer[i]
    }

    /// The base scenario.
    pub fn base(&self) -> &Scenario {
        &self.base
    }

    /// The point's values as typed TOML values, or why they cannot be.
    fn typed(&self, point: &[f64], index: usize) -> Result<Vec<toml::Value>, String> {
        let mut values = Vec::with_capacity(point.len());
        for ((key, &x), &integer) in self.keys.iter().zip(point).zip(&self.integer) {
            if !x.is_finite() {
                return Err(format!(
                    "point {index}: `{key}` = {}: must be a finite number",
                    format_number(x)
                ));
            }
            if integer {
                if x.fract() != 0.0 || x.abs() >= 9.0e15 {
                    return Err(format!(
                        "point {index}: `{key}` = {}: takes whole numbers",
                        format_number(x)
                    ));
                }
                values.push(toml::Value::Integer(x as i64));
            } else {
                values.push(toml::Value::Float(x));
            }
        }
        Ok(values)
    }

    /// The scenario of one point: the base with the point's values applied
    /// (all of them, then one validation), or why it is invalid.
    pub fn scenario(&self, point: &[f64], index: usize) -> Result<Scenario, String> {
        let values = self.typed(point, index)?;
        let assignments: Vec<(String, toml::Value)> =
            self.keys.iter().cloned().zip(values).collect();
        apply_set(
            self.base.clone(),
            &assignments,
            &format!("{} point {index}", self.source),
        )
        .map_err(|e| e.message)
    }

    /// The header of the rows of [`evaluate_points`] for points whose
    /// scenarios have at most `joints` joints: the sweep summary's header
    /// with the keys as parameter columns.
    pub fn header(&self, joints: usize) -> Vec<String> {
        header_for(&self.keys, joints)
    }

    /// The number of joints of the base scenario (links − 1): the per-joint
    /// columns of the rows unless `robot.links` is a key.
    pub fn base_joints(&self) -> usize {
        self.base.robot.links as usize - 1
    }
}

/// Evaluates N points (`points` is N × k, row-major, k = the number of
/// keys) on `pool`: each point's scenario is the base with the point's
/// values applied, run as a sweep case ([`run_case`](crate::run_case), metrics over the
/// scenario's own window). Returns one result per point, in input order,
/// identical whatever the number of threads. The per-joint columns of the
/// rows are as many as the base scenario has joints (or, with
/// `robot.links` among the keys, as the point with the most).
///
/// Errors (kind `Input`, before anything runs): `points.len()` not a
/// multiple of k. A point with a non-finite value, a fractional value of
/// an integer key or values that make an invalid scenario, and a point
/// whose run fails, is a [`PointStatus::Failed`] result with the reason.
/// A set `cancel` stops the running points after their current step; they
/// and the points not started are failed ("interrupted").
pub fn evaluate_points(
    pool: &rayon::ThreadPool,
    keys: &PointKeys,
    points: &[f64],
    cancel: &AtomicBool,
) -> Result<Vec<PointResult>, Error> {
    let k = keys.keys.len();
    if !points.len().is_multiple_of(k) {
        return Err(Error::input(format!(
            "{}: {} values do not make whole points of {k} keys ({}): give an N × {k} matrix",
            keys.source,
            points.len(),
            keys.keys.join(", ")
        )));
    }
    let n = points.len() / k;
    let scenarios: Vec<Result<Scenario, String>> = (0..n)
        .map(|i| keys.scenario(&points[i * k..(i + 1) * k], i))
        .collect();
    let joints = scenarios
        .iter()
        .filter_map(|s| s.as_ref().ok())
        .map(|s| s.robot.links as usize - 1)
        .chain(std::iter::once(keys.base_joints()))
        .max()
        .unwrap_or(0);
    // The valid points run as sweep cases (batched where covered); the
    // others are failed with their reason.
    let items: Vec<(&Scenario, Option<u32>)> = scenarios
        .iter()
        .filter_map(|s| s.as_ref().ok().map(|s| (s, None)))
        .collect();
    let mut ran = run_summary_only(pool, &items, cancel, &|_, _| {}).into_iter();
    let results: Vec<CaseResult> = scenarios
        .iter()
        .map(|s| match s {
            Ok(_) => ran.next().expect("one result per valid point"),
            Err(message) => CaseResult {
                outcome: Err(message.clone()),
                stats: SolverStats::default(),
                wall: 0.0,
                batched: false,
            },
        })
        .collect();
    Ok(results
        .iter()
        .enumerate()
        .map(|(i, result)| {
            let cells: Vec<String> = match keys.typed(&points[i * k..(i + 1) * k], i) {
                Ok(values) => values.iter().map(value_text).collect(),
                Err(_) => points[i * k..(i + 1) * k]
                    .iter()
                    .map(|&x| format_number(x))
                    .collect(),
            };
            point_result(i, &cells, joints, result)
        })
        .collect())
}

/// A point's result from its case result: its summary row, and its
/// metrics from the typed [`snake_core::Metrics`].
fn point_result(
    index: usize,
    values: &[String],
    joints: usize,
    result: &CaseResult,
) -> PointResult {
    let row = row_cells(index, values, joints, result);
    // Row layout (see `header_for`): case, values, status, metrics, ….
    let status_col = 1 + values.len();
    let status = if row[status_col] == "ok" {
        PointStatus::Ok
    } else {
        PointStatus::Failed
    };
    // The typed metrics, not the row's text read back.
    let metrics = match &result.outcome {
        Ok(report) => match &report.metrics {
            Some(m) => metric_values(m)
                .iter()
                .map(|v| v.filter(|x| x.is_finite()))
                .collect(),
            None => vec![None; METRIC_COLUMNS.len()],
        },
        Err(_) => vec![None; METRIC_COLUMNS.len()],
    };
    let message = match &result.outcome {
        Ok(_) => String::new(),
        Err(m) => m.clone(),
    };
    PointResult {
        status,
        message,
        metrics,
        row,
    }
}
