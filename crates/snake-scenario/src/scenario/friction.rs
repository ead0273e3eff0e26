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

impl FrictionSection {
    /// Checks the section's keys.
    pub(super) fn validate(&self, check: &Check) -> Result<(), ScenarioError> {
        check.non_negative("friction.ct", self.ct)?;
        check.non_negative("friction.cn", self.cn)?;
        check.non_negative("friction.mu_t", self.mu_t)?;
        check.non_negative("friction.mu_n", self.mu_n)?;
        check.positive("friction.gravity", self.gravity)?;
        check.positive("friction.smoothing_velocity", self.smoothing_velocity)
    }

    /// What each key accepts, in words.
    pub(super) fn allowed(field: &str) -> Option<&'static str> {
        Some(match field {
            "model" => "\"viscous\", \"coulomb\" or \"viscous_coulomb\"",
            "ct" | "cn" | "mu_t" | "mu_n" => "a finite number ≥ 0",
            "gravity" | "smoothing_velocity" => "a finite number > 0",
            "link_torque" => "true or false",
            _ => return None,
        })
    }
}
