//! Ground friction: anisotropic viscous friction (MODEL.md, "Ground friction").

/// Anisotropic viscous friction: in the frame of a link, the force on it is
/// −diag(ct, cn)·v at its CM, ct along the link and cn across it; each link
/// also feels the torque τ = −cn·J·θ̇ from its own rotation (paper eq. 11).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ViscousFriction {
    /// Tangential coefficient ct (N·s/m), along the link.
    pub tangential: f64,
    /// Normal coefficient cn (N·s/m), across the link.
    pub normal: f64,
}

impl ViscousFriction {
    /// The paper's values (Table I): ct = 0.5, cn = 3.
    pub const PAPER: ViscousFriction = ViscousFriction {
        tangential: 0.5,
        normal: 3.0,
    };

    /// Global-frame friction force (N) on a link at angle θ with
    /// sin θ = `s`, cos θ = `c` moving with CM velocity (`vx`, `vy`) (m/s).
    #[inline]
    pub fn force(&self, s: f64, c: f64, vx: f64, vy: f64) -> (f64, f64) {
        let (ct, cn) = (self.tangential, self.normal);
        let cross = (ct - cn) * s * c;
        (
            -((ct * c * c + cn * s * s) * vx + cross * vy),
            -(cross * vx + (ct * s * s + cn * c * c) * vy),
        )
    }
}
