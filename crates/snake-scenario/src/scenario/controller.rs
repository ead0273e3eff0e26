//! `[controller]`: the joint controller and its torque limit.

use super::*;

/// Controller names.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum ControllerKind {
    /// u = kp(φ_ref − φ) − kd φ̇ (paper eq. 22).
    #[default]
    Pd,
    /// u = kp(φ_ref − φ) + kd(φ̇_ref − φ̇).
    PdReferenceRate,
    /// Torques set by the caller (Python, JS); zero in the CLI.
    External,
    /// Partial feedback linearisation: ū = φ̈_ref + kd(φ̇_ref − φ̇) +
    /// kp(φ_ref − φ) realised exactly through the model.
    FeedbackLinearizing,
}

/// `[controller]`: the joint controller.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ControllerSection {
    /// `"pd"`, `"pd_reference_rate"`, `"external"` or
    /// `"feedback_linearizing"`.
    pub kind: ControllerKind,
    /// Proportional gain kp (N·m/rad; 1/s² for feedback linearisation), ≥ 0.
    pub kp: f64,
    /// Derivative gain kd (N·m·s/rad; 1/s for feedback linearisation), ≥ 0.
    pub kd: f64,
    /// Torque limit (N·m), > 0: every u_i is clamped to [−max, max] after
    /// the controller. Absent: unlimited.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_torque: Option<f64>,
}

impl Default for ControllerSection {
    fn default() -> Self {
        ControllerSection {
            kind: ControllerKind::Pd,
            kp: 100.0,
            kd: 1.0,
            max_torque: None,
        }
    }
}

impl ControllerSection {
    /// Checks the section's keys.
    pub(super) fn validate(&self, check: &Check) -> Result<(), ScenarioError> {
        check.non_negative("controller.kp", self.kp)?;
        check.non_negative("controller.kd", self.kd)?;
        if let Some(limit) = self.max_torque {
            check.positive("controller.max_torque", limit)?;
        }
        Ok(())
    }

    /// What each key accepts, in words.
    pub(super) fn allowed(field: &str) -> Option<&'static str> {
        Some(match field {
            "kind" => "\"pd\", \"pd_reference_rate\", \"external\" or \"feedback_linearizing\"",
            "kp" | "kd" => "a finite number ≥ 0",
            "max_torque" => "a finite number > 0 (absent: unlimited)",
            _ => return None,
        })
    }
}
