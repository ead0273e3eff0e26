//! The grid of output times of a run.

use super::*;

/// The grid of output times of a run; see [`Scenario::output_times`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OutputTimes {
    duration: f64,
    interval: f64,
    /// Number of multiples of the interval in [0, T].
    multiples: u64,
    /// Whether T itself is appended after the multiples.
    append_end: bool,
}

/// Why [`OutputTimes::new`] refused a grid.
#[derive(Debug, Clone, Copy, PartialEq, Error)]
pub enum OutputTimesError {
    /// The duration is not a finite number > 0 (s).
    #[error("duration {} s: must be a finite number > 0", Compact(*.0))]
    Duration(f64),
    /// The interval is not a finite number > 0 and ≤ the duration (s).
    #[error("output interval {} s: must be a finite number > 0 and at most the duration {} s", Compact(*.interval), Compact(*.duration))]
    Interval {
        /// The interval given (s).
        interval: f64,
        /// The duration (s).
        duration: f64,
    },
    /// More samples than [`MAX_GRID_SAMPLES`].
    #[error("{} samples: at most {MAX_GRID_SAMPLES} can be counted", Count(*.0))]
    TooMany(f64),
}

impl OutputTimes {
    /// The grid of the single time 0.
    pub const START_ONLY: OutputTimes = OutputTimes {
        duration: 0.0,
        interval: 1.0,
        multiples: 1,
        append_end: false,
    };

    /// Times 0, Δt, 2Δt, … up to and including `duration` (s): an error
    /// unless 0 < Δt ≤ duration, both finite, with at most
    /// [`MAX_GRID_SAMPLES`] samples. The grid is not stored, so its size
    /// costs no memory; what is written of it is limited separately
    /// ([`Scenario::check_output_size`]).
    pub fn new(duration: f64, interval: f64) -> Result<OutputTimes, OutputTimesError> {
        if !(duration.is_finite() && duration > 0.0) {
            return Err(OutputTimesError::Duration(duration));
        }
        if !(interval.is_finite() && interval > 0.0 && interval <= duration) {
            return Err(OutputTimesError::Interval { interval, duration });
        }
        let ratio = duration / interval;
        let last = (ratio * (1.0 + 1e-9)).floor();
        if last + 2.0 > MAX_GRID_SAMPLES as f64 {
            return Err(OutputTimesError::TooMany(last + 2.0));
        }
        let last_time = last * interval;
        let append_end = (duration - last_time) > 1e-9 * duration;
        Ok(OutputTimes {
            duration,
            interval,
            multiples: last as u64 + 1,
            append_end,
        })
    }

    /// Number of samples.
    pub fn len(&self) -> u64 {
        self.multiples + u64::from(self.append_end)
    }

    /// Never empty (t = 0 is always a sample).
    pub fn is_empty(&self) -> bool {
        false
    }

    /// The `index`-th time (s).
    pub fn time(&self, index: u64) -> f64 {
        if index + 1 >= self.len() {
            return self.duration;
        }
        (index as f64 * self.interval).min(self.duration)
    }

    /// All times in order.
    pub fn iter(&self) -> impl Iterator<Item = f64> + '_ {
        (0..self.len()).map(|i| self.time(i))
    }
}
