//! Steady-state metrics of a run, one definition for every front end.
//!
//! The averages are integrals over a window [t_a, t_b] of whole gait
//! periods ending at the end of the run, computed step by step from the
//! integrator's continuous extension with three-point Gauss–Legendre
//! quadrature, so they do not depend on the output interval.

/// The averaging window.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MetricsWindow {
    /// Start t_a (s).
    pub start: f64,
    /// End t_b (s).
    pub end: f64,
    /// Whole gait periods in the window; 0 when the window is not made of
    /// periods (see [`MetricsWindow::last_periods`]).
    pub periods: u32,
}

impl MetricsWindow {
    /// The last `periods` whole gait periods of a run of `duration` seconds
    /// starting at `start_time`, or by default (`None`) the whole periods
    /// that fit in its last third, at least one if one fits in the run.
    /// When no whole period fits (or the gait is static, period = ∞), the
    /// window is the last third of the run and `periods` is 0. A requested
    /// count larger than fits is reduced to what fits.
    pub fn last_periods(start_time: f64, duration: f64, period: f64, periods: Option<u32>) -> Self {
        let end = start_time + duration;
        let fit = if period.is_finite() && period > 0.0 {
            (duration / period * (1.0 + 1e-12))
                .floor()
                .min(u32::MAX as f64) as u32
        } else {
            0
        };
        let k = match periods {
            Some(k) => k.min(fit),
            None => {
                let in_last_third = (duration / 3.0 / period * (1.0 + 1e-12)).floor();
                let in_last_third = if in_last_third.is_finite() {
                    in_last_third as u32
                } else {
                    0
                };
                in_last_third.max(fit.min(1))
            }
        };
        if k == 0 {
            MetricsWindow {
                start: end - duration / 3.0,
                end,
                periods: 0,
            }
        } else {
            MetricsWindow {
                start: (end - k as f64 * period).max(start_time),
                end,
                periods: k,
            }
        }
    }
}

/// Metrics of one run.
///
/// * `mean_forward_velocity` = (1/(t_b − t_a)) ∫ v_t dt over the window (m/s);
/// * `rms_tracking_error[i]` = √((1/(t_b − t_a)) ∫ (φ_i,ref − φ_i)² dt) (rad);
/// * `distance` = |p(T) − p(0)|, `displacement_x` = px(T) − px(0) (m);
/// * `final_heading` = θ̄(T) (rad);
/// * `max_abs_py` = max |py| over the run's steps (m).
#[derive(Debug, Clone, PartialEq)]
pub struct Metrics {
    /// The window averaged over.
    pub window: MetricsWindow,
    /// Mean forward velocity over the window (m/s).
    pub mean_forward_velocity: f64,
    /// RMS joint tracking error per joint over the window (rad).
    pub rms_tracking_error: Vec<f64>,
    /// Straight-line distance of the CM from start to end (m).
    pub distance: f64,
    /// CM displacement along x from start to end (m).
    pub displacement_x: f64,
    /// Heading at the end (rad).
    pub final_heading: f64,
    /// Largest |py| at any step end (m).
    pub max_abs_py: f64,
}

/// Gauss–Legendre nodes on [0, 1] and weights (summing to 1).
pub(crate) const GAUSS3: [(f64, f64); 3] = [
    (0.5 - 0.387_298_334_620_741_7, 5.0 / 18.0),
    (0.5, 8.0 / 18.0),
    (0.5 + 0.387_298_334_620_741_7, 5.0 / 18.0),
];
