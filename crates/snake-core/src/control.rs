//! Joint controllers (docs/model.md, "Joint control"): torques u ∈ R^(n−1)
//! from the joint references and the measured joint angles and rates, or,
//! for the model-based partial feedback linearisation, the commanded joint
//! accelerations ū that the model turns into torques.

use crate::batch::lanes::Real;

/// The joint controller.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Controller {
    /// Paper eq. 22: u_i = kp (φ_i,ref − φ_i) − kd φ̇_i.
    Pd {
        /// Proportional gain kp (N·m/rad).
        kp: f64,
        /// Derivative gain kd (N·m·s/rad).
        kd: f64,
    },
    /// Liljebäck's form with the reference rate:
    /// u_i = kp (φ_i,ref − φ_i) + kd (φ̇_i,ref − φ̇_i).
    PdReferenceRate {
        /// Proportional gain kp (N·m/rad).
        kp: f64,
        /// Derivative gain kd (N·m·s/rad).
        kd: f64,
    },
    /// Torques set from outside (e.g. a Python controller) and held constant
    /// until changed; zero until set.
    External,
    /// Partial feedback linearisation (Liljebäck et al., eqs. 2.45–2.47):
    /// the torques that make the joint accelerations equal
    /// ū = φ̈_ref + kd (φ̇_ref − φ̇) + kp (φ_ref − φ) exactly, computed by the
    /// model from its state-dependent terms (so the tracking error obeys
    /// ë + kd ė + kp e = 0).
    FeedbackLinearizing {
        /// Proportional gain kp (1/s²).
        kp: f64,
        /// Derivative gain kd (1/s).
        kd: f64,
    },
}

impl Controller {
    /// The paper's controller (Table II): PD with kp = 100, kd = 1.
    pub const PAPER: Controller = Controller::Pd { kp: 100.0, kd: 1.0 };

    /// Whether the controller needs the model to turn its command into
    /// torques ([`Controller::FeedbackLinearizing`]).
    pub fn is_model_based(&self) -> bool {
        matches!(self, Controller::FeedbackLinearizing { .. })
    }

    /// Writes the controller's command into `out`: the torques u (N·m) for
    /// every kind but [`Controller::FeedbackLinearizing`], for which it is
    /// the commanded joint accelerations ū (rad/s²) that
    /// [`crate::SnakeModel`] turns into torques. `external` is used by
    /// [`Controller::External`] only, `phi_ref_acceleration` (φ̈_ref) by
    /// [`Controller::FeedbackLinearizing`] only.
    #[allow(clippy::too_many_arguments)]
    pub fn command(
        &self,
        phi: &[f64],
        phi_rate: &[f64],
        phi_ref: &[f64],
        phi_ref_rate: &[f64],
        phi_ref_acceleration: &[f64],
        external: &[f64],
        out: &mut [f64],
    ) {
        match *self {
            Controller::Pd { kp, kd } => {
                for i in 0..out.len() {
                    out[i] = pd_torque(kp, kd, phi_ref[i], phi[i], phi_rate[i]);
                }
            }
            Controller::PdReferenceRate { kp, kd } => {
                for i in 0..out.len() {
                    out[i] = pd_reference_rate_torque(
                        kp,
                        kd,
                        [phi_ref[i], phi_ref_rate[i]],
                        [phi[i], phi_rate[i]],
                    );
                }
            }
            Controller::External => out.copy_from_slice(external),
            Controller::FeedbackLinearizing { kp, kd } => {
                for i in 0..out.len() {
                    out[i] = phi_ref_acceleration[i]
                        + kd * (phi_ref_rate[i] - phi_rate[i])
                        + kp * (phi_ref[i] - phi[i]);
                }
            }
        }
    }
}

/// [`Controller::Pd`]'s torque kp (φ_ref − φ) − kd φ̇ (N·m), written once
/// over [`Real`] (f64 for the scalar model, lanes for the batched one).
#[inline(always)]
pub(crate) fn pd_torque<T: Real>(kp: T, kd: T, phi_ref: T, phi: T, phi_rate: T) -> T {
    kp * (phi_ref - phi) - kd * phi_rate
}

/// [`Controller::PdReferenceRate`]'s torque kp (φ_ref − φ) + kd (φ̇_ref −
/// φ̇) (N·m) from [φ_ref, φ̇_ref] and [φ, φ̇], written once over [`Real`].
#[inline(always)]
pub(crate) fn pd_reference_rate_torque<T: Real>(
    kp: T,
    kd: T,
    [phi_ref, phi_ref_rate]: [T; 2],
    [phi, phi_rate]: [T; 2],
) -> T {
    kp * (phi_ref - phi) + kd * (phi_ref_rate - phi_rate)
}

/// The derivatives of a controller's torque u_i with respect to its own
/// joint's φ_i, φ̇_i, φ_i,ref and φ̇_i,ref: constant and the same for every
/// joint (u_i depends on no other joint's values). From
/// [`Controller::command_derivative`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CommandDerivative {
    /// ∂u_i/∂φ_i (N·m/rad).
    pub phi: f64,
    /// ∂u_i/∂φ̇_i (N·m·s/rad).
    pub phi_rate: f64,
    /// ∂u_i/∂φ_i,ref (N·m/rad).
    pub phi_ref: f64,
    /// ∂u_i/∂φ̇_i,ref (N·m·s/rad).
    pub phi_ref_rate: f64,
}

impl Controller {
    /// The derivatives of the torques of [`command`](Self::command) with
    /// respect to φ, φ̇ and the references (before any torque limit):
    /// (−kp, −kd, kp, 0) for [`Controller::Pd`], (−kp, −kd, kp, kd) for
    /// [`Controller::PdReferenceRate`], zero for [`Controller::External`]
    /// (held torques). `None` for [`Controller::FeedbackLinearizing`],
    /// whose command is an acceleration that the model turns into torques
    /// through its state-dependent terms.
    pub fn command_derivative(&self) -> Option<CommandDerivative> {
        match *self {
            Controller::Pd { kp, kd } => Some(CommandDerivative {
                phi: -kp,
                phi_rate: -kd,
                phi_ref: kp,
                phi_ref_rate: 0.0,
            }),
            Controller::PdReferenceRate { kp, kd } => Some(CommandDerivative {
                phi: -kp,
                phi_rate: -kd,
                phi_ref: kp,
                phi_ref_rate: kd,
            }),
            Controller::External => Some(CommandDerivative {
                phi: 0.0,
                phi_rate: 0.0,
                phi_ref: 0.0,
                phi_ref_rate: 0.0,
            }),
            Controller::FeedbackLinearizing { .. } => None,
        }
    }
}

/// Clamps every torque to [−`limit`, `limit`] (N·m) when a limit is given
/// (a limit that is not a number > 0 clamps to it as given, without panic;
/// scenario validation only lets finite limits > 0 through).
#[inline]
pub fn clamp_torques(u: &mut [f64], limit: Option<f64>) {
    if let Some(limit) = limit {
        for v in u {
            *v = v.min(limit).max(-limit);
        }
    }
}
