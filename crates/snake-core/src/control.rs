//! Joint controllers: torques u ∈ R^(n−1) from the joint references and the
//! measured joint angles and rates.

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
}

impl Controller {
    /// The paper's controller (Table II): PD with kp = 100, kd = 1.
    pub const PAPER: Controller = Controller::Pd { kp: 100.0, kd: 1.0 };

    /// Writes the torques u (N·m). `external` is used by
    /// [`Controller::External`] only.
    pub fn torques(
        &self,
        phi: &[f64],
        phi_rate: &[f64],
        phi_ref: &[f64],
        phi_ref_rate: &[f64],
        external: &[f64],
        u: &mut [f64],
    ) {
        match *self {
            Controller::Pd { kp, kd } => {
                for i in 0..u.len() {
                    u[i] = kp * (phi_ref[i] - phi[i]) - kd * phi_rate[i];
                }
            }
            Controller::PdReferenceRate { kp, kd } => {
                for i in 0..u.len() {
                    u[i] = kp * (phi_ref[i] - phi[i]) + kd * (phi_ref_rate[i] - phi_rate[i]);
                }
            }
            Controller::External => u.copy_from_slice(external),
        }
    }
}
