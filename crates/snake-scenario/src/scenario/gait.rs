//! `[gait]`: the reference joint motion.

use super::*;

/// What the serpenoid curve is applied to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum AppliedTo {
    /// Link angles (paper eqs. 20-21).
    #[default]
    Links,
    /// Joint angles (Liljebäck; γ steers).
    Joints,
}

/// [`GaitKind`]'s names in a scenario (the core has no serde).
#[derive(Serialize, Deserialize)]
#[serde(remote = "GaitKind", rename_all = "snake_case")]
enum GaitKindName {
    LateralUndulation,
    EelLike,
}

/// `[gait]`: the reference joint motion.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GaitSection {
    /// Gait: `"lateral_undulation"` (default) or `"eel_like"`.
    #[serde(with = "GaitKindName")]
    pub kind: GaitKind,
    /// `"links"` (paper) or `"joints"` (Liljebäck).
    pub applied_to: AppliedTo,
    /// Amplitude α (degrees).
    pub amplitude_deg: f64,
    /// Angular frequency ω (rad/s).
    pub angular_frequency: f64,
    /// Phase shift β (degrees).
    pub phase_shift_deg: f64,
    /// Offset γ (degrees).
    pub offset_deg: f64,
    /// Start-up ramp T (s), ≥ 0: the amplitude and the offset (γ or the
    /// guidance's φ0) grow as ½(1 − cos(πt/T)) over the first T seconds;
    /// 0 (default): no ramp.
    #[serde(skip_serializing_if = "is_zero")]
    pub ramp_time: f64,
}

fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

impl Default for GaitSection {
    fn default() -> Self {
        GaitSection {
            kind: GaitKind::LateralUndulation,
            applied_to: AppliedTo::Links,
            amplitude_deg: 30.0,
            angular_frequency: 3.0,
            phase_shift_deg: 60.0,
            offset_deg: 0.0,
            ramp_time: 0.0,
        }
    }
}

impl GaitSection {
    /// Checks the section's keys.
    pub(super) fn validate(&self, check: &Check) -> Result<(), ScenarioError> {
        check.finite("gait.amplitude_deg", self.amplitude_deg)?;
        check.finite("gait.angular_frequency", self.angular_frequency)?;
        if self.angular_frequency.abs() > MAX_ANGULAR_FREQUENCY {
            return Err(check.invalid(
                "gait.angular_frequency",
                fmt_f64(self.angular_frequency),
                format!(
                    "must be a number from -{MAX_ANGULAR_FREQUENCY:e} to {MAX_ANGULAR_FREQUENCY:e} rad/s (a gait period of at least 2π/{MAX_ANGULAR_FREQUENCY:e} s)"
                ),
            ));
        }
        check.finite("gait.phase_shift_deg", self.phase_shift_deg)?;
        check.finite("gait.offset_deg", self.offset_deg)?;
        let r = self.ramp_time;
        if !(r.is_finite() && (0.0..=MAX_TIME_SECONDS).contains(&r)) {
            return Err(check.invalid(
                "gait.ramp_time",
                fmt_f64(r),
                format!("must be a number ≥ 0 and at most {MAX_TIME_SECONDS} (s; 0: no ramp)"),
            ));
        }
        Ok(())
    }

    /// What each key accepts, in words.
    pub(super) fn allowed(field: &str) -> Option<&'static str> {
        Some(match field {
            "kind" => "\"lateral_undulation\" or \"eel_like\"",
            "applied_to" => "\"links\" or \"joints\"",
            "amplitude_deg" | "phase_shift_deg" | "offset_deg" => "a finite number",
            "angular_frequency" => "a number from -1e4 to 1e4",
            "ramp_time" => "a number ≥ 0 and at most 86400 (s; 0: no ramp)",
            _ => return None,
        })
    }
}
