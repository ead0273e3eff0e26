//! `[metrics]`: how the steady-state metrics are averaged.

use super::*;

/// `[metrics]`: how the steady-state metrics are averaged.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct MetricsSection {
    /// K: average over the last K whole gait periods of the run, 1 ≤ K ≤
    /// [`MAX_PERIODS`] (more than fit in the run is an error when it runs).
    /// Absent: the whole periods in the last third of the run (see
    /// [`MetricsWindow::last_periods`]).
    #[serde(
        skip_serializing_if = "Option::is_none",
        deserialize_with = "optional_integer"
    )]
    pub periods: Option<i64>,
}

/// Most gait periods the metrics may average over: the one range of
/// `metrics.periods`, a sweep's `--periods` and Python's `periods`.
pub const MAX_PERIODS: i64 = 1_000_000;

/// K as a count of periods if 1 ≤ K ≤ [`MAX_PERIODS`], else the reason in
/// words ("must be an integer from 1 to 1000000"), the same wherever K is
/// given.
pub fn check_periods(k: i64) -> Result<u32, String> {
    if (1..=MAX_PERIODS).contains(&k) {
        Ok(k as u32)
    } else {
        Err(format!("must be an integer from 1 to {MAX_PERIODS}"))
    }
}
