//! `[initial]`: the start, straight and at rest.

use super::*;

/// `[initial]`: the start, straight and at rest.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct InitialSection {
    /// CM x position at the start (m), finite.
    pub px: f64,
    /// CM y position at the start (m), finite.
    pub py: f64,
    /// Heading at the start (degrees), finite: every link at this angle.
    pub heading_deg: f64,
}

impl InitialSection {
    /// Checks the section's keys.
    pub(super) fn validate(&self, check: &Check) -> Result<(), ScenarioError> {
        check.finite("initial.px", self.px)?;
        check.finite("initial.py", self.py)?;
        check.finite("initial.heading_deg", self.heading_deg)
    }

    /// What each key accepts, in words.
    pub(super) fn allowed(field: &str) -> Option<&'static str> {
        Some(match field {
            "px" | "py" | "heading_deg" => "a finite number",
            _ => return None,
        })
    }
}
