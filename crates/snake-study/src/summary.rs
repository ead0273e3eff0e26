//! The summary table of a sweep (one row per case, text cells exactly as
//! the CSV holds them) and its CSV.

use std::io::Write;
use std::path::Path;

use crate::run::CaseResult;
use crate::sweep::{value_text, Sweep};
use crate::{format_number, Error};

/// The summary table: header and rows of text cells.
#[derive(Debug, Clone, PartialEq)]
pub struct Summary {
    /// Column names.
    pub header: Vec<String>,
    /// One row per case, in case order.
    pub rows: Vec<Vec<String>>,
}

/// Summary columns after the parameters and `status`, before the
/// per-joint errors.
pub const METRIC_COLUMNS: &[&str] = &[
    "mean_forward_velocity",
    "distance",
    "displacement_x",
    "final_heading",
    "max_abs_py",
    "rms_tracking_error_max",
    "mean_power",
    "mean_absolute_power",
    "energy",
    "cost_of_transport",
    "rms_torque",
    "peak_torque",
    "cross_track_error_rms",
    "cross_track_error_final",
    "contact_impulse",
    "contact_time_fraction",
    "max_penetration",
    "work_against_gravity",
    "peak_torque_run",
    "peak_power_run",
    "max_joint_angle_run",
    "time_at_torque_limit",
    "stop_loss",
];

/// Which way a metric is better, for [`Summary::best`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Goal {
    /// Larger is better (speed, distance).
    Highest,
    /// Smaller is better (lateral drift, tracking error).
    Lowest,
}

/// Which way `metric` (a [`METRIC_COLUMNS`] name) is better, and its unit;
/// None for a metric with no better direction (`final_heading`) or an
/// unknown name.
pub fn metric_goal(metric: &str) -> Option<(Goal, &'static str)> {
    match metric {
        "mean_forward_velocity" => Some((Goal::Highest, "m/s")),
        "distance" | "displacement_x" => Some((Goal::Highest, "m")),
        "max_abs_py" => Some((Goal::Lowest, "m")),
        "rms_tracking_error_max" => Some((Goal::Lowest, "rad")),
        _ => None,
    }
}

/// The best case of one metric (see [`Summary::best`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Best {
    /// The metric's column name.
    pub metric: String,
    /// Row of the best case (its position in [`Summary::rows`]).
    pub row: usize,
    /// Its value.
    pub value: f64,
    /// Its unit (`m/s`, `m`, `rad`).
    pub unit: &'static str,
    /// `friction.cn = 20, robot.links = 10`: its parameter values.
    pub at: String,
}

/// Columns after the per-joint errors.
pub const TRAILING_COLUMNS: &[&str] = &[
    "window_start",
    "window_end",
    "window_periods",
    "accepted_steps",
    "rejected_steps",
    "rhs_evaluations",
    "message",
];

/// The summary header: `case`, the parameters, `status`, the metrics, the
/// per-joint RMS tracking errors (as many columns as the case with the
/// most joints), the window, the solver statistics, `message`.
pub fn header(sweep: &Sweep) -> Vec<String> {
    let names: Vec<String> = sweep.parameters.iter().map(|p| p.key.clone()).collect();
    header_for(&names, sweep.max_joints())
}

/// The summary row of case `index` of `sweep` (the per-joint columns are
/// as many as the sweep's case with the most joints; empty where a case
/// has fewer or failed).
pub fn row(sweep: &Sweep, index: usize, result: &CaseResult) -> Vec<String> {
    let case = &sweep.cases[index];
    let values: Vec<String> = case.values.iter().map(value_text).collect();
    row_cells(case.index, &values, sweep.max_joints(), result)
}

/// The values of the [`METRIC_COLUMNS`] of `m`, in that order (units as
/// in the summary: m/s, m, rad, W, J, N·m); `None` where the metric has
/// no value (the cost of transport when the CM did not move, the
/// cross-track errors without path following). The one place a metric
/// column is read from [`Metrics`](snake_core::Metrics): the summary
/// formats these, the optimiser compares them.
pub fn metric_values(m: &snake_core::Metrics) -> [Option<f64>; METRIC_COUNT] {
    let max_err = m.rms_tracking_error.iter().cloned().fold(0.0, f64::max);
    [
        Some(m.mean_forward_velocity),
        Some(m.distance),
        Some(m.displacement_x),
        Some(m.final_heading),
        Some(m.max_abs_py),
        Some(max_err),
        Some(m.mean_power),
        Some(m.mean_absolute_power),
        Some(m.energy),
        m.cost_of_transport,
        Some(m.rms_torque),
        Some(m.peak_torque),
        m.cross_track_error_rms,
        m.cross_track_error_final,
        // The world's, empty without one.
        m.world.map(|w| w.contact_impulse),
        m.world.map(|w| w.contact_time_fraction),
        m.world.map(|w| w.max_penetration),
        m.world.map(|w| w.work_against_gravity),
        // Over the whole run (start-up included), then the joint stops'
        // loss over the window.
        Some(m.peak_torque_run),
        Some(m.peak_power_run),
        Some(m.max_joint_angle_run),
        Some(m.time_at_torque_limit),
        Some(m.stop_loss),
    ]
}

/// Number of [`METRIC_COLUMNS`].
pub const METRIC_COUNT: usize = 23;

const _: () = assert!(METRIC_COLUMNS.len() == METRIC_COUNT);

/// A summary row: `case`, the parameter cells, then the status, metrics
/// (`joints` per-joint columns), window, statistics and message.
pub fn row_cells(
    index: usize,
    values: &[String],
    joints: usize,
    result: &CaseResult,
) -> Vec<String> {
    let mut row = vec![index.to_string()];
    row.extend(values.iter().cloned());
    let blank = |row: &mut Vec<String>, n: usize| row.extend(std::iter::repeat_n(String::new(), n));
    let message = match &result.outcome {
        Ok(report) => {
            row.push("ok".into());
            match &report.metrics {
                Some(m) => {
                    // Empty cells where a metric has no value (no CoT when
                    // the CM did not move, no cross-track error without
                    // path following): never inf or NaN.
                    row.extend(
                        metric_values(m)
                            .iter()
                            .map(|v| v.map(format_number).unwrap_or_default()),
                    );
                    row.extend(m.rms_tracking_error.iter().map(|&v| format_number(v)));
                    blank(&mut row, joints.saturating_sub(m.rms_tracking_error.len()));
                    row.push(format_number(m.window.start));
                    row.push(format_number(m.window.end));
                    row.push(m.window.periods.to_string());
                }
                None => blank(&mut row, METRIC_COLUMNS.len() + joints + 3),
            }
            String::new()
        }
        Err(message) => {
            row.push("failed".into());
            blank(&mut row, METRIC_COLUMNS.len() + joints + 3);
            message.clone()
        }
    };
    row.push(result.stats.accepted_steps.to_string());
    row.push(result.stats.rejected_steps.to_string());
    row.push(result.stats.rhs_evaluations.to_string());
    row.push(message);
    row
}

/// The header of a table with the given parameter columns and `joints`
/// per-joint columns.
pub fn header_for(parameters: &[String], joints: usize) -> Vec<String> {
    let mut header: Vec<String> = vec!["case".into()];
    header.extend(parameters.iter().cloned());
    header.push("status".into());
    header.extend(METRIC_COLUMNS.iter().map(|s| s.to_string()));
    header.extend((1..=joints).map(|i| format!("rms_tracking_error_{i}")));
    header.extend(TRAILING_COLUMNS.iter().map(|s| s.to_string()));
    header
}

/// The table of arbitrary scenarios run one per row (no parameter
/// columns), results in input order.
pub fn scenarios_summary(
    scenarios: &[snake_scenario::Scenario],
    results: &[CaseResult],
) -> Summary {
    let joints = scenarios
        .iter()
        .map(|s| s.robot.links as usize - 1)
        .max()
        .unwrap_or(0);
    Summary {
        header: header_for(&[], joints),
        rows: results
            .iter()
            .enumerate()
            .map(|(i, r)| row_cells(i, &[], joints, r))
            .collect(),
    }
}

/// Builds the summary table of a whole sweep from its results (in case
/// order).
pub fn summary(sweep: &Sweep, results: &[CaseResult]) -> Summary {
    let joints = sweep.max_joints();
    Summary {
        header: header(sweep),
        rows: sweep
            .cases
            .iter()
            .zip(results)
            .map(|(case, r)| {
                let values: Vec<String> = case.values.iter().map(value_text).collect();
                row_cells(case.index, &values, joints, r)
            })
            .collect(),
    }
}

impl Summary {
    /// Writes the table as CSV (the bytes of `snake-cli sweep`).
    pub fn write_csv(&self, out: impl Write) -> Result<(), csv::Error> {
        let mut w = csv::Writer::from_writer(out);
        w.write_record(&self.header)?;
        for row in &self.rows {
            w.write_record(row)?;
        }
        w.flush()?;
        Ok(())
    }

    /// The CSV as bytes.
    pub fn to_csv_bytes(&self) -> Vec<u8> {
        let mut out = Vec::new();
        self.write_csv(&mut out)
            .expect("writing to memory cannot fail");
        out
    }

    /// Reads a summary CSV written by [`Summary::write_csv`].
    pub fn read_csv(path: &Path) -> Result<Summary, Error> {
        let bad = |e: &dyn std::fmt::Display| Error::input(format!("{}: {e}", path.display()));
        let mut r = csv::ReaderBuilder::new()
            .flexible(false)
            .from_path(path)
            .map_err(|e| bad(&e))?;
        let header: Vec<String> = r
            .headers()
            .map_err(|e| bad(&e))?
            .iter()
            .map(str::to_string)
            .collect();
        if header.first().map(String::as_str) != Some("case")
            || !header.iter().any(|h| h == "status")
        {
            return Err(bad(
                &"not a sweep summary (expected the columns `case`, …, `status`, …)",
            ));
        }
        let mut rows = Vec::new();
        for record in r.records() {
            let record = record.map_err(|e| bad(&e))?;
            rows.push(record.iter().map(str::to_string).collect());
        }
        Ok(Summary { header, rows })
    }

    /// The parameter columns (between `case` and `status`).
    pub fn parameter_names(&self) -> &[String] {
        let status = self.header.iter().position(|h| h == "status").unwrap_or(1);
        &self.header[1..status]
    }

    /// The best successful case of `metric` (highest or lowest as
    /// [`metric_goal`] says; the first on a tie), or None if no case has
    /// a finite value or the metric has no better direction.
    pub fn best(&self, metric: &str) -> Option<Best> {
        let (goal, unit) = metric_goal(metric)?;
        let col = self.column(metric)?;
        let status = self.column("status")?;
        let mut best: Option<(usize, f64)> = None;
        for (i, row) in self.rows.iter().enumerate() {
            if row.get(status).map(String::as_str) != Some("ok") {
                continue;
            }
            let Some(v) = row.get(col).and_then(|c| c.parse::<f64>().ok()) else {
                continue;
            };
            if !v.is_finite() {
                continue;
            }
            let better = match (best, goal) {
                (None, _) => true,
                (Some((_, b)), Goal::Highest) => v > b,
                (Some((_, b)), Goal::Lowest) => v < b,
            };
            if better {
                best = Some((i, v));
            }
        }
        let (row, value) = best?;
        let at = self
            .parameter_names()
            .iter()
            .enumerate()
            .map(|(j, name)| format!("{name} = {}", self.rows[row][j + 1]))
            .collect::<Vec<_>>()
            .join(", ");
        Some(Best {
            metric: metric.to_string(),
            row,
            value,
            unit,
            at,
        })
    }

    /// The best case of every metric that has a better direction, in
    /// [`METRIC_COLUMNS`] order.
    pub fn best_all(&self) -> Vec<Best> {
        METRIC_COLUMNS.iter().filter_map(|m| self.best(m)).collect()
    }

    /// Index of a column.
    pub fn column(&self, name: &str) -> Option<usize> {
        self.header.iter().position(|h| h == name)
    }
}
