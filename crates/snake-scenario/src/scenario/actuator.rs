//! `[actuator]`: the joint motors' torque–speed envelope, power limit and
//! torque lag (docs/model.md, "Actuators and joint limits"), and
//! `[joints]`: the joints' mechanical stops.

use super::*;

use snake_core::actuator::{
    Actuator, ActuatorError, JointStops, DEFAULT_STOP_DAMPING, DEFAULT_STOP_STIFFNESS,
};

/// `[actuator]`: one DC motor per joint, after the controller (every
/// kind). Every key is optional; absent keys limit nothing (the paper's
/// unlimited actuator).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct ActuatorSection {
    /// Stall torque τ_stall (N·m), > 0: |u| ≤ τ_stall (and the
    /// torque–speed line with `no_load_speed`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stall_torque: Option<f64>,
    /// No-load speed ω_0 (rad/s), > 0: a driving torque is bounded by
    /// τ_stall·(1 − |φ̇|/ω_0). Needs `stall_torque`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub no_load_speed: Option<f64>,
    /// Power limit P_max (W), > 0: |u φ̇| ≤ P_max per joint.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_power: Option<f64>,
    /// Torque time constant τ_m (s), > 0: the torque follows the
    /// controller's as a first-order lag (n − 1 extra ODE states).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub time_constant: Option<f64>,
}

/// Largest accepted time constant and ramp time (s): beyond a day a lag
/// or ramp is a typo, not a motor.
pub const MAX_TIME_SECONDS: f64 = 86_400.0;

/// The shortest torque lag τ_m accepted (s): 0.1 ms, below the electrical
/// time constant of any servo motor. The explicit method's steps are
/// about τ_m long, so a shorter lag (1e-8 s, 1e-300 s) would spend the
/// step budget over hours instead of failing.
pub const MIN_TIME_CONSTANT: f64 = 1e-4;

impl ActuatorSection {
    /// The actuator ([`Actuator::UNLIMITED`] for an empty section; a
    /// section that does not validate also gives that).
    pub fn build(&self) -> Result<Actuator, ActuatorError> {
        Actuator::new(
            self.stall_torque,
            self.no_load_speed,
            self.max_power,
            self.time_constant,
        )
    }

    /// Checks the section's keys.
    pub(super) fn validate(&self, check: &Check) -> Result<(), ScenarioError> {
        if let Some(tau) = self.time_constant {
            if !(MIN_TIME_CONSTANT..=MAX_TIME_SECONDS).contains(&tau) {
                return Err(check.invalid(
                    "actuator.time_constant",
                    fmt_f64(tau),
                    format!(
                        "must be a number ≥ {MIN_TIME_CONSTANT:e} and at most {MAX_TIME_SECONDS} (s){}",
                        if tau < MIN_TIME_CONSTANT {
                            ": a shorter lag than any motor's only forces steps that short"
                        } else {
                            ""
                        }
                    ),
                ));
            }
        }
        self.build().map_err(|e| {
            check.invalid(
                &format!("actuator.{}", e.name),
                fmt_f64(e.value),
                e.rule.to_string(),
            )
        })?;
        Ok(())
    }

    /// What each key accepts, in words.
    pub(super) fn allowed(field: &str) -> Option<&'static str> {
        Some(match field {
            "stall_torque" => "a finite number > 0 (N·m; absent: unlimited)",
            "no_load_speed" => "a finite number > 0 (rad/s; needs actuator.stall_torque)",
            "max_power" => "a finite number > 0 (W; absent: unlimited)",
            "time_constant" => "a number ≥ 1e-4 and at most 86400 (s; absent: no lag)",
            _ => return None,
        })
    }
}

/// `[joints]`: mechanical joint limits |φ_i| ≤ φ_max as stiff one-sided
/// Hunt–Crossley stops. Without `max_angle_deg` the joints are free.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct JointsSection {
    /// Joint limit φ_max (degrees), in (0, 180); absent: no limit.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_angle_deg: Option<f64>,
    /// Stop stiffness k (N·m/rad), > 0; absent: 1e4.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stop_stiffness: Option<f64>,
    /// Stop damping c (s/rad), ≥ 0; absent: 0.5.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stop_damping: Option<f64>,
}

impl JointsSection {
    /// The stops, or `None` without `max_angle_deg`.
    pub fn build(&self) -> Result<Option<JointStops>, ActuatorError> {
        self.max_angle_deg
            .map(|max| {
                JointStops::new(
                    max.to_radians(),
                    self.stop_stiffness.unwrap_or(DEFAULT_STOP_STIFFNESS),
                    self.stop_damping.unwrap_or(DEFAULT_STOP_DAMPING),
                )
            })
            .transpose()
    }

    /// Checks the section's keys (also those that only count with
    /// `max_angle_deg`).
    pub(super) fn validate(&self, check: &Check) -> Result<(), ScenarioError> {
        if let Some(m) = self.max_angle_deg {
            if !(m.is_finite() && m > 0.0 && m < 180.0) {
                return Err(check.invalid(
                    "joints.max_angle_deg",
                    fmt_f64(m),
                    "must be a number > 0 and < 180 (degrees)".into(),
                ));
            }
        }
        if let Some(k) = self.stop_stiffness {
            if !(k.is_finite() && k > 0.0 && k <= 1e9) {
                return Err(check.invalid(
                    "joints.stop_stiffness",
                    fmt_f64(k),
                    "must be a number > 0 and at most 1e9 (N·m/rad)".into(),
                ));
            }
        }
        if let Some(c) = self.stop_damping {
            if !(c.is_finite() && (0.0..=1e3).contains(&c)) {
                return Err(check.invalid(
                    "joints.stop_damping",
                    fmt_f64(c),
                    "must be a number ≥ 0 and at most 1000 (s/rad)".into(),
                ));
            }
        }
        Ok(())
    }

    /// What each key accepts, in words.
    pub(super) fn allowed(field: &str) -> Option<&'static str> {
        Some(match field {
            "max_angle_deg" => "a number > 0 and < 180 (degrees; absent: no joint limit)",
            "stop_stiffness" => "a number > 0 and at most 1e9 (N·m/rad; absent: 1e4)",
            "stop_damping" => "a number ≥ 0 and at most 1000 (s/rad; absent: 0.5)",
            _ => return None,
        })
    }
}
