//! `[solver]`: integrator tolerances, limits and the formulation.

use super::*;
use snake_core::integrate::Method;

/// `[solver]`: integrator tolerances and limits.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SolverSection {
    /// Relative tolerance, [`MIN_RTOL`] ≤ rtol ≤ 1 (default 1e-3).
    pub rtol: f64,
    /// Absolute tolerance, > 0 (default 1e-6).
    pub atol: f64,
    /// Largest step (s), > 0; absent for no limit.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_step: Option<f64>,
    /// Step budget (accepted + rejected), ≥ 1 (an integral float reads as
    /// the integer).
    #[serde(deserialize_with = "integer")]
    pub max_steps: i64,
    /// Step-size controller: `"pi"` (default, Hairer's dopri5) or
    /// `"integral"` (SciPy's RK45).
    pub step_controller: StepControllerName,
    /// Formulation of the dynamics: `"reduced"` (dense n×n), `"banded"`
    /// (O(n)) or `"auto"` (default: banded from
    /// [`snake_core::dynamics::AUTO_BANDED_FROM_LINKS`] links on).
    pub dynamics: DynamicsName,
    /// Integration method: `"dopri5"` (default, explicit Dormand–Prince
    /// 5(4)), `"stiff"` (the L-stable Rosenbrock method Rodas5P, also
    /// accepted by its name `"rodas5p"`) or `"auto"` (Dormand–Prince,
    /// switching to Rodas5P while the run is stiff; see
    /// [`snake_core::integrate::Method::Auto`]).
    pub method: MethodName,
}

/// Method names of `solver.method`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum MethodName {
    /// Dormand–Prince 5(4), explicit ([`Method::Dopri5`]).
    #[default]
    Dopri5,
    /// The stiff method, Rodas5P ([`Method::Rodas5p`]).
    Stiff,
    /// Rodas5P by its name: the same as [`MethodName::Stiff`].
    Rodas5p,
    /// Dormand–Prince with stiffness detection, switching to Rodas5P and
    /// back ([`Method::Auto`]).
    Auto,
}

impl MethodName {
    /// The integrator's method.
    pub fn method(self) -> Method {
        match self {
            MethodName::Dopri5 => Method::Dopri5,
            MethodName::Stiff | MethodName::Rodas5p => Method::Rodas5p,
            MethodName::Auto => Method::Auto,
        }
    }
}

/// Formulation names of `solver.dynamics`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum DynamicsName {
    /// Chosen by the robot ([`Formulation::resolve`]).
    #[default]
    Auto,
    /// The reduced form M(θ)θ̈ = … (dense).
    Reduced,
    /// The banded O(n) constrained form.
    Banded,
}

/// Step-size controller names.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum StepControllerName {
    /// PI controller (Gustafsson; Hairer's dopri5).
    #[default]
    Pi,
    /// Integral controller (SciPy's RK45).
    Integral,
}

impl Default for SolverSection {
    fn default() -> Self {
        SolverSection {
            rtol: 1e-3,
            atol: 1e-6,
            max_step: None,
            max_steps: DEFAULT_MAX_STEPS as i64,
            step_controller: StepControllerName::Pi,
            dynamics: DynamicsName::Auto,
            method: MethodName::Dopri5,
        }
    }
}
