//! Reference joint trajectories: the serpenoid lateral undulation in the
//! two forms of MODEL.md.

/// Where the serpenoid curve is applied.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GaitForm {
    /// Paper eqs. 20-21: θ_i,ref = α sin(ωt + (i−1)β) + γ for the LINK
    /// angles, φ_ref = D θ_ref (γ cancels). The paper's default.
    Links,
    /// Liljebäck: φ_i,ref = α sin(ωt + (i−1)β) + γ for the JOINT angles;
    /// γ ≠ 0 steers.
    Joints,
}

/// Lateral undulation (serpenoid curve).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Serpenoid {
    /// Which angles the curve is applied to.
    pub form: GaitForm,
    /// Amplitude α (rad).
    pub amplitude: f64,
    /// Angular frequency ω (rad/s).
    pub angular_frequency: f64,
    /// Phase shift between consecutive links or joints β (rad).
    pub phase_shift: f64,
    /// Offset γ (rad).
    pub offset: f64,
}

impl Serpenoid {
    /// The paper's gait (Table II): link form, α = 30°, ω = 3 rad/s,
    /// β = 60°, γ = 0.
    pub const PAPER: Serpenoid = Serpenoid {
        form: GaitForm::Links,
        amplitude: 30.0 * std::f64::consts::PI / 180.0,
        angular_frequency: 3.0,
        phase_shift: 60.0 * std::f64::consts::PI / 180.0,
        offset: 0.0,
    };

    /// Gait period 2π/ω (s); infinite when ω = 0.
    pub fn period(&self) -> f64 {
        2.0 * std::f64::consts::PI / self.angular_frequency
    }

    /// Reference link angle θ_i,ref(t) of link `i` (0-based) in the link
    /// form, and its rate: (α sin(ωt + iβ) + γ, αω cos(ωt + iβ)) (rad, rad/s).
    pub fn link_reference(&self, t: f64, i: usize) -> (f64, f64) {
        let (s, c) = (self.angular_frequency * t + i as f64 * self.phase_shift).sin_cos();
        (
            self.amplitude * s + self.offset,
            self.amplitude * self.angular_frequency * c,
        )
    }

    /// Fills the joint references φ_ref(t) and their rates φ̇_ref(t)
    /// (rad, rad/s), one per joint (length n − 1).
    pub fn joint_references(&self, t: f64, phi_ref: &mut [f64], phi_ref_rate: &mut [f64]) {
        let joints = phi_ref.len();
        debug_assert_eq!(phi_ref_rate.len(), joints);
        let (alpha, omega) = (self.amplitude, self.angular_frequency);
        // sin and cos of ωt + iβ for i = 0, 1, …, by rotating by β (angle
        // addition) instead of one libm call per link: the gait's trig was
        // a fifth of the paper run's time. Re-seeded exactly every
        // `RESEED` angles so the rounding error stays within a few ulps.
        const RESEED: usize = 32;
        let (sb, cb) = self.phase_shift.sin_cos();
        let phase = |i: usize| omega * t + i as f64 * self.phase_shift;
        let (mut s, mut c) = phase(0).sin_cos();
        let advance = |i: usize, s: &mut f64, c: &mut f64| {
            if i.is_multiple_of(RESEED) {
                (*s, *c) = phase(i).sin_cos();
            } else {
                (*s, *c) = (*s * cb + *c * sb, *c * cb - *s * sb);
            }
        };
        match self.form {
            GaitForm::Joints => {
                for i in 0..joints {
                    if i > 0 {
                        advance(i, &mut s, &mut c);
                    }
                    phi_ref[i] = alpha * s + self.offset;
                    phi_ref_rate[i] = alpha * omega * c;
                }
            }
            GaitForm::Links => {
                // φ_i,ref = θ_i,ref − θ_(i+1),ref: the offset cancels exactly.
                for i in 0..joints {
                    let (s_prev, c_prev) = (s, c);
                    advance(i + 1, &mut s, &mut c);
                    phi_ref[i] = alpha * (s_prev - s);
                    phi_ref_rate[i] = alpha * omega * (c_prev - c);
                }
            }
        }
    }
}
