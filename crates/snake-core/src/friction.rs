//! Ground friction (docs/model.md, "Ground friction"): one [`Friction`]
//! type used by both formulations of the dynamics, with one arm per model.
//!
//! Every model answers two questions about a link: the force on it in the
//! global frame, given its angle and CM velocity ([`Friction::force`]),
//! and the coefficient c_θ of the friction torque τ_R = −c_θ·J·θ̇ it feels
//! from its own rotation ([`Friction::link_torque_coefficient`]); and, for
//! the stiff integrator's analytic Jacobian, the force's derivatives
//! ([`Friction::force_derivative`]). Adding a model (say Stribeck) is one
//! new type and one new arm here.

use crate::batch::lanes::Real;

/// One link's friction force f = (fx, fy) (N) and its partial
/// derivatives with respect to the link's CM velocity (ẋ, ẏ) (N·s/m) and
/// its angle θ (N/rad), all in the global frame: what the analytic
/// Jacobian of the dynamics ([`crate::jacobian`]) needs per link.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ForceDerivative {
    /// fx (N).
    pub fx: f64,
    /// fy (N).
    pub fy: f64,
    /// ∂fx/∂ẋ (N·s/m).
    pub fx_vx: f64,
    /// ∂fx/∂ẏ (N·s/m).
    pub fx_vy: f64,
    /// ∂fx/∂θ (N/rad).
    pub fx_theta: f64,
    /// ∂fy/∂ẋ (N·s/m).
    pub fy_vx: f64,
    /// ∂fy/∂ẏ (N·s/m).
    pub fy_vy: f64,
    /// ∂fy/∂θ (N/rad).
    pub fy_theta: f64,
}

impl ForceDerivative {
    /// The sum of two forces and their derivatives.
    fn plus(self, o: ForceDerivative) -> ForceDerivative {
        ForceDerivative {
            fx: self.fx + o.fx,
            fy: self.fy + o.fy,
            fx_vx: self.fx_vx + o.fx_vx,
            fx_vy: self.fx_vy + o.fx_vy,
            fx_theta: self.fx_theta + o.fx_theta,
            fy_vx: self.fy_vx + o.fy_vx,
            fy_vy: self.fy_vy + o.fy_vy,
            fy_theta: self.fy_theta + o.fy_theta,
        }
    }
}

/// Anisotropic viscous friction: in the frame of a link, the force on it is
/// −diag(ct, cn)·v at its CM, ct along the link and cn across it; each link
/// also feels the torque τ_R = −cn·J·θ̇ from its own rotation (paper eq. 11)
/// unless `link_torque` is false.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ViscousFriction {
    /// Tangential coefficient ct (N·s/m), along the link.
    pub tangential: f64,
    /// Normal coefficient cn (N·s/m), across the link.
    pub normal: f64,
    /// Whether each link feels the friction torque τ_R = −cn·J·θ̇ (the
    /// paper's eq. 11; true by default; the book's model has none).
    pub link_torque: bool,
}

impl ViscousFriction {
    /// The paper's values (Table I): ct = 0.5, cn = 3, with the link torque.
    pub const PAPER: ViscousFriction = ViscousFriction {
        tangential: 0.5,
        normal: 3.0,
        link_torque: true,
    };

    /// Global-frame friction force (N) on a link at angle θ with
    /// sin θ = `s`, cos θ = `c` moving with CM velocity (`vx`, `vy`) (m/s).
    #[inline]
    pub fn force(&self, s: f64, c: f64, vx: f64, vy: f64) -> (f64, f64) {
        viscous_force(self.tangential, self.normal, s, c, vx, vy)
    }

    /// [`force`](Self::force) and its derivatives with respect to
    /// (ẋ, ẏ, θ): linear in the velocity, with the matrix
    /// −R diag(ct, cn) Rᵀ and its θ-derivative (cn − ct)·[[−2sc, c² − s²],
    /// [c² − s², 2sc]] applied to the velocity.
    #[inline]
    pub fn force_derivative(&self, s: f64, c: f64, vx: f64, vy: f64) -> ForceDerivative {
        let (ct, cn) = (self.tangential, self.normal);
        let cross = (ct - cn) * s * c;
        let (xx, yy) = (ct * c * c + cn * s * s, ct * s * s + cn * c * c);
        // d(sc)/dθ = c² − s², d(c²)/dθ = −2sc = −d(s²)/dθ.
        let (two_sc, c2_s2) = (2.0 * s * c, c * c - s * s);
        ForceDerivative {
            fx: -(xx * vx + cross * vy),
            fy: -(cross * vx + yy * vy),
            fx_vx: -xx,
            fx_vy: -cross,
            fx_theta: -(cn - ct) * (two_sc * vx - c2_s2 * vy),
            fy_vx: -cross,
            fy_vy: -yy,
            fy_theta: -(ct - cn) * (c2_s2 * vx + two_sc * vy),
        }
    }

    /// The link torque coefficient c_θ of τ_R = −c_θ·J·θ̇ (1/s): cn, or 0
    /// without the link torque.
    #[inline]
    pub fn link_torque_coefficient(&self) -> f64 {
        if self.link_torque {
            self.normal
        } else {
            0.0
        }
    }
}

/// [`ViscousFriction::force`] with ct = `ct`, cn = `cn`, written once over
/// [`Real`] (f64 for the scalar model, lanes for the batched one).
#[inline(always)]
pub(crate) fn viscous_force<T: Real>(ct: T, cn: T, s: T, c: T, vx: T, vy: T) -> (T, T) {
    let cross = (ct - cn) * s * c;
    (
        -((ct * c * c + cn * s * s) * vx + cross * vy),
        -(cross * vx + (ct * s * s + cn * c * c) * vy),
    )
}

/// Coulomb (dry) friction, the book's f_R,i = −m g R_i diag(μt, μn)
/// sgn(R_iᵀ v_i) with the sign smoothed component-wise in the link frame,
/// σ(v) = tanh(v/ε). It acts at the link CM and gives no friction torque.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CoulombFriction {
    /// Tangential coefficient μt (dimensionless), along the link.
    pub mu_t: f64,
    /// Normal coefficient μn (dimensionless), across the link.
    pub mu_n: f64,
    /// Gravitational acceleration g (m/s²).
    pub gravity: f64,
    /// Smoothing velocity ε of the sign, σ(v) = tanh(v/ε) (m/s).
    pub smoothing_velocity: f64,
}

impl CoulombFriction {
    /// The defaults: μt = 0.1, μn = 0.5, g = 9.81 m/s², ε = 1e-3 m/s.
    pub const DEFAULT: CoulombFriction = CoulombFriction {
        mu_t: 0.1,
        mu_n: 0.5,
        gravity: 9.81,
        smoothing_velocity: 1e-3,
    };

    /// Global-frame friction force (N) on a link of mass `mass` (kg) at
    /// angle θ with sin θ = `s`, cos θ = `c` moving with CM velocity
    /// (`vx`, `vy`) (m/s):
    /// v_t = ẋ cos θ + ẏ sin θ, v_n = −ẋ sin θ + ẏ cos θ,
    /// f_t = −m g μt tanh(v_t/ε), f_n = −m g μn tanh(v_n/ε),
    /// f = (f_t cos θ − f_n sin θ, f_t sin θ + f_n cos θ).
    #[inline]
    pub fn force(&self, mass: f64, s: f64, c: f64, vx: f64, vy: f64) -> (f64, f64) {
        let v_t = vx * c + vy * s;
        let v_n = -vx * s + vy * c;
        let weight = mass * self.gravity;
        let eps = self.smoothing_velocity;
        let f_t = -weight * self.mu_t * (v_t / eps).tanh();
        let f_n = -weight * self.mu_n * (v_n / eps).tanh();
        (f_t * c - f_n * s, f_t * s + f_n * c)
    }

    /// [`force`](Self::force) and its derivatives with respect to
    /// (ẋ, ẏ, θ): with a_t = ∂f_t/∂v_t = −m g μt (1 − tanh²(v_t/ε))/ε
    /// (a_n likewise), ∂v_t/∂θ = v_n and ∂v_n/∂θ = −v_t,
    /// ∂f/∂(ẋ, ẏ) = R diag(a_t, a_n) Rᵀ and
    /// ∂fx/∂θ = a_t v_n c + a_n v_t s − f_t s − f_n c,
    /// ∂fy/∂θ = a_t v_n s − a_n v_t c + f_t c − f_n s.
    #[inline]
    pub fn force_derivative(&self, mass: f64, s: f64, c: f64, vx: f64, vy: f64) -> ForceDerivative {
        let v_t = vx * c + vy * s;
        let v_n = -vx * s + vy * c;
        let weight = mass * self.gravity;
        let eps = self.smoothing_velocity;
        let (tanh_t, tanh_n) = ((v_t / eps).tanh(), (v_n / eps).tanh());
        let (w_t, w_n) = (weight * self.mu_t, weight * self.mu_n);
        let (f_t, f_n) = (-w_t * tanh_t, -w_n * tanh_n);
        let a_t = -w_t * (1.0 - tanh_t * tanh_t) / eps;
        let a_n = -w_n * (1.0 - tanh_n * tanh_n) / eps;
        let cross = (a_t - a_n) * s * c;
        ForceDerivative {
            fx: f_t * c - f_n * s,
            fy: f_t * s + f_n * c,
            fx_vx: a_t * c * c + a_n * s * s,
            fx_vy: cross,
            fx_theta: a_t * v_n * c + a_n * v_t * s - f_t * s - f_n * c,
            fy_vx: cross,
            fy_vy: a_t * s * s + a_n * c * c,
            fy_theta: a_t * v_n * s - a_n * v_t * c + f_t * c - f_n * s,
        }
    }
}

impl Default for CoulombFriction {
    fn default() -> Self {
        CoulombFriction::DEFAULT
    }
}

/// The ground friction model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Friction {
    /// Anisotropic viscous friction (the paper's).
    Viscous(ViscousFriction),
    /// Coulomb friction with a smoothed sign (the book's); no link torque.
    Coulomb(CoulombFriction),
    /// The sum of both forces, with the viscous link torque (if enabled).
    ViscousCoulomb(ViscousFriction, CoulombFriction),
}

impl Friction {
    /// The paper's ground: [`ViscousFriction::PAPER`].
    pub const PAPER: Friction = Friction::Viscous(ViscousFriction::PAPER);

    /// Global-frame friction force (N) on a link of mass `mass` (kg) at
    /// angle θ with sin θ = `s`, cos θ = `c`, CM velocity (`vx`, `vy`) (m/s).
    #[inline]
    pub fn force(&self, mass: f64, s: f64, c: f64, vx: f64, vy: f64) -> (f64, f64) {
        match self {
            Friction::Viscous(v) => v.force(s, c, vx, vy),
            Friction::Coulomb(k) => k.force(mass, s, c, vx, vy),
            Friction::ViscousCoulomb(v, k) => {
                let (ax, ay) = v.force(s, c, vx, vy);
                let (bx, by) = k.force(mass, s, c, vx, vy);
                (ax + bx, ay + by)
            }
        }
    }

    /// [`force`](Self::force) and its derivatives with respect to the
    /// link's CM velocity and angle (each model's `force_derivative`; the
    /// sum of both for [`Friction::ViscousCoulomb`]).
    #[inline]
    pub fn force_derivative(&self, mass: f64, s: f64, c: f64, vx: f64, vy: f64) -> ForceDerivative {
        match self {
            Friction::Viscous(v) => v.force_derivative(s, c, vx, vy),
            Friction::Coulomb(k) => k.force_derivative(mass, s, c, vx, vy),
            Friction::ViscousCoulomb(v, k) => v
                .force_derivative(s, c, vx, vy)
                .plus(k.force_derivative(mass, s, c, vx, vy)),
        }
    }

    /// The coefficient c_θ (1/s) of the friction torque τ_R = −c_θ·J·θ̇ on
    /// each link: cn where viscous friction is active and its link torque
    /// is on, else 0.
    #[inline]
    pub fn link_torque_coefficient(&self) -> f64 {
        match self {
            Friction::Viscous(v) | Friction::ViscousCoulomb(v, _) => v.link_torque_coefficient(),
            Friction::Coulomb(_) => 0.0,
        }
    }

    /// The viscous part, if any.
    pub fn viscous(&self) -> Option<&ViscousFriction> {
        match self {
            Friction::Viscous(v) | Friction::ViscousCoulomb(v, _) => Some(v),
            Friction::Coulomb(_) => None,
        }
    }

    /// The Coulomb part, if any.
    pub fn coulomb(&self) -> Option<&CoulombFriction> {
        match self {
            Friction::Coulomb(k) | Friction::ViscousCoulomb(_, k) => Some(k),
            Friction::Viscous(_) => None,
        }
    }
}

impl From<ViscousFriction> for Friction {
    fn from(v: ViscousFriction) -> Self {
        Friction::Viscous(v)
    }
}

impl From<CoulombFriction> for Friction {
    fn from(k: CoulombFriction) -> Self {
        Friction::Coulomb(k)
    }
}
