//! `[simulation]`: the time span and the output grid.

use super::*;

/// `[simulation]`: the time span and the output grid.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SimulationSection {
    /// Simulated time T (s), > 0.
    pub duration: f64,
    /// Time between output samples (s), 0 < Δt ≤ T.
    pub output_interval: f64,
}

impl Default for SimulationSection {
    fn default() -> Self {
        SimulationSection {
            duration: 60.0,
            output_interval: 0.01,
        }
    }
}
