//! `[friction]`: the ground and its friction model.

use super::*;

/// Friction model names.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum FrictionModel {
    /// Anisotropic viscous friction (ct, cn).
    #[default]
    Viscous,
    /// Coulomb friction with a smoothed sign (μt, μn, g, ε).
    Coulomb,
    /// Both, added.
    ViscousCoulomb,
}

/// `[friction]`: the ground.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FrictionSection {
    /// Friction model: `"viscous"` (default), `"coulomb"` or
    /// `"viscous_coulomb"`.
    pub model: FrictionModel,
    /// Tangential viscous coefficient ct (N·s/m), ≥ 0.
    pub ct: f64,
    /// Normal viscous coefficient cn (N·s/m), ≥ 0.
    pub cn: f64,
    /// Tangential Coulomb coefficient μt (dimensionless), ≥ 0.
    pub mu_t: f64,
    /// Normal Coulomb coefficient μn (dimensionless), ≥ 0.
    pub mu_n: f64,
    /// Gravitational acceleration g (m/s²), > 0.
    pub gravity: f64,
    /// Smoothing velocity ε of the Coulomb sign tanh(v/ε) (m/s), > 0.
    pub smoothing_velocity: f64,
    /// Whether viscous friction also applies the link torque −cn J θ̇.
    pub link_torque: bool,
}

impl Default for FrictionSection {
    fn default() -> Self {
        let k = CoulombFriction::DEFAULT;
        FrictionSection {
            model: FrictionModel::Viscous,
            ct: ViscousFriction::PAPER.tangential,
            cn: ViscousFriction::PAPER.normal,
            mu_t: k.mu_t,
            mu_n: k.mu_n,
            gravity: k.gravity,
            smoothing_velocity: k.smoothing_velocity,
            link_torque: true,
        }
    }
}

/// The largest Coulomb coefficient μ accepted (ground, friction patches,
/// obstacles): measured dry-friction coefficients stay below about 2, and
/// a larger one only makes the smoothed law μ m g tanh(v/ε) stiffer (the
/// run slows to a crawl rather than fail).
pub const MAX_FRICTION_COEFFICIENT: f64 = 10.0;

impl FrictionSection {
    /// Checks the section's keys.
    pub(super) fn validate(&self, check: &Check) -> Result<(), ScenarioError> {
        check.non_negative("friction.ct", self.ct)?;
        check.non_negative("friction.cn", self.cn)?;
        check.at_most("friction.mu_t", self.mu_t, MAX_FRICTION_COEFFICIENT, "")?;
        check.at_most("friction.mu_n", self.mu_n, MAX_FRICTION_COEFFICIENT, "")?;
        check.positive("friction.gravity", self.gravity)?;
        check.positive("friction.smoothing_velocity", self.smoothing_velocity)
    }

    /// What each key accepts, in words.
    pub(super) fn allowed(field: &str) -> Option<&'static str> {
        Some(match field {
            "model" => "\"viscous\", \"coulomb\" or \"viscous_coulomb\"",
            "ct" | "cn" => "a finite number ≥ 0",
            "mu_t" | "mu_n" => "a number ≥ 0 and at most 10",
            "gravity" | "smoothing_velocity" => "a finite number > 0",
            "link_torque" => "true or false",
            _ => return None,
        })
    }
}
