//! `[robot]`: the links.

use super::*;

/// `[robot]`: the links.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RobotSection {
    /// Number of links n, 2 ≤ n ≤ [`MAX_LINKS`] (an integral float such
    /// as `10.0` is read as the integer).
    #[serde(deserialize_with = "integer")]
    pub links: i64,
    /// Half link length l (m), > 0.
    pub half_length: f64,
    /// Link mass m (kg), > 0.
    pub mass: f64,
    /// Link moment of inertia about its CM, J (kg·m²), > 0.
    pub inertia: f64,
    /// Link radius r for contact with obstacles and walls (m), > 0 and
    /// below the half length: links are capsules; 0.03.
    pub radius: f64,
}

impl Default for RobotSection {
    fn default() -> Self {
        let p = RobotParams::PAPER;
        RobotSection {
            links: p.links as i64,
            half_length: p.half_length,
            mass: p.mass,
            inertia: p.inertia,
            radius: DEFAULT_LINK_RADIUS,
        }
    }
}

impl RobotSection {
    /// Checks the section's keys.
    pub(super) fn validate(&self, check: &Check) -> Result<(), ScenarioError> {
        if !(2..=MAX_LINKS).contains(&self.links) {
            return Err(check.invalid(
                "robot.links",
                self.links.to_string(),
                format!("must be an integer from 2 to {MAX_LINKS}"),
            ));
        }
        check.positive("robot.half_length", self.half_length)?;
        check.positive("robot.mass", self.mass)?;
        check.positive("robot.inertia", self.inertia)?;
        let floor =
            self.mass * self.half_length * self.half_length / MAX_MASS_LENGTH_SQUARED_OVER_INERTIA;
        if self.inertia < floor {
            return Err(check.invalid(
                "robot.inertia",
                fmt_f64(self.inertia),
                format!(
                    "must be ≥ 1e-6·m·l² = {} kg·m² for robot.mass = {} and robot.half_length = {} (m·l²/J at most 1e6; a uniform rod has 3): a link so light in rotation gives time scales too short to integrate",
                    fmt_f64(floor),
                    fmt_f64(self.mass),
                    fmt_f64(self.half_length)
                ),
            ));
        }
        Ok(())
    }

    /// What each key accepts, in words.
    pub(super) fn allowed(field: &str) -> Option<&'static str> {
        Some(match field {
            "links" => "an integer from 2 to 10000",
            "half_length" | "mass" => "a finite number > 0",
            "inertia" => "a finite number > 0 and ≥ 1e-6·mass·half_length²",
            _ => return None,
        })
    }
}
