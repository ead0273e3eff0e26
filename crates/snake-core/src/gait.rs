//! Reference joint trajectories: the serpenoid curve in the two forms of
//! docs/model.md ("Gaits"), lateral undulation or eel-like, with exact
//! reference rates and accelerations.

use crate::batch::lanes::Real;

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

/// The gait: how the serpenoid amplitude varies along the body.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum GaitKind {
    /// Lateral undulation: the same amplitude α everywhere, g(i, n) = 1.
    #[default]
    LateralUndulation,
    /// Eel-like motion: the amplitude scaled by g(i, n) = (n − i)/(n + 1),
    /// largest at the tail (index 1), smallest at the head.
    EelLike,
}

impl GaitKind {
    /// The amplitude envelope g(i, n) at the 0-based index `index` (link or
    /// joint; the 1-based i of the formula is `index + 1`) of an `links`-link
    /// snake.
    #[inline]
    pub fn envelope(self, index: usize, links: usize) -> f64 {
        match self {
            GaitKind::LateralUndulation => 1.0,
            GaitKind::EelLike => (links as f64 - (index + 1) as f64) / (links as f64 + 1.0),
        }
    }
}

/// The serpenoid curve: lateral undulation or eel-like motion.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Serpenoid {
    /// The amplitude envelope along the body.
    pub kind: GaitKind,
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
        kind: GaitKind::LateralUndulation,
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
    /// form with the lateral-undulation envelope (g = 1), and its rate:
    /// (α sin(ωt + iβ) + γ, αω cos(ωt + iβ)) (rad, rad/s). For the eel-like
    /// envelope use [`link_reference_in`](Self::link_reference_in).
    pub fn link_reference(&self, t: f64, i: usize) -> (f64, f64) {
        let (s, c) = (self.angular_frequency * t + i as f64 * self.phase_shift).sin_cos();
        (
            self.amplitude * s + self.offset,
            self.amplitude * self.angular_frequency * c,
        )
    }

    /// Reference link angle θ_i,ref(t) of link `i` (0-based) of a
    /// `links`-link snake in the link form, and its rate:
    /// (α g(i,n) sin(ωt + iβ) + γ, α g(i,n) ω cos(ωt + iβ)) (rad, rad/s).
    pub fn link_reference_in(&self, t: f64, i: usize, links: usize) -> (f64, f64) {
        let (s, c) = (self.angular_frequency * t + i as f64 * self.phase_shift).sin_cos();
        let a = self.amplitude * self.kind.envelope(i, links);
        (a * s + self.offset, a * self.angular_frequency * c)
    }

    /// Fills the joint references φ_ref(t) and their rates φ̇_ref(t)
    /// (rad, rad/s), one per joint (length n − 1).
    pub fn joint_references(&self, t: f64, phi_ref: &mut [f64], phi_ref_rate: &mut [f64]) {
        self.references(t, phi_ref, phi_ref_rate, None);
    }

    /// Fills the joint references φ_ref(t), their rates φ̇_ref(t) and their
    /// accelerations φ̈_ref(t) (rad, rad/s, rad/s²), one per joint (length
    /// n − 1): the exact time derivatives, γ held constant.
    pub fn joint_references_with_acceleration(
        &self,
        t: f64,
        phi_ref: &mut [f64],
        phi_ref_rate: &mut [f64],
        phi_ref_acceleration: &mut [f64],
    ) {
        self.references(t, phi_ref, phi_ref_rate, Some(phi_ref_acceleration));
    }

    fn references(
        &self,
        t: f64,
        phi_ref: &mut [f64],
        phi_ref_rate: &mut [f64],
        acceleration: Option<&mut [f64]>,
    ) {
        self.references_rotated(
            t,
            self.phase_rotation(),
            phi_ref,
            phi_ref_rate,
            acceleration,
        );
    }

    /// (sin β, cos β) of the phase shift β: the rotation from one link's
    /// (or joint's) phase to the next, which a caller evaluating the
    /// references many times with one gait may keep for
    /// [`references_rotated`](Self::references_rotated).
    pub(crate) fn phase_rotation(&self) -> (f64, f64) {
        self.phase_shift.sin_cos()
    }

    /// The references of [`joint_references`](Self::joint_references) (and
    /// the accelerations when `acceleration` is given) with
    /// `rotation` = [`phase_rotation`](Self::phase_rotation) given.
    pub(crate) fn references_rotated(
        &self,
        t: f64,
        rotation: (f64, f64),
        phi_ref: &mut [f64],
        phi_ref_rate: &mut [f64],
        acceleration: Option<&mut [f64]>,
    ) {
        let joints = phi_ref.len();
        let links = joints + 1;
        debug_assert_eq!(phi_ref_rate.len(), joints);
        // One loop per envelope, so that g = 1 of lateral undulation
        // folds away (1·x is x exactly: the same values as the general
        // loop).
        match self.kind {
            GaitKind::LateralUndulation => {
                self.fill(t, rotation, |_| 1.0, phi_ref, phi_ref_rate, acceleration)
            }
            GaitKind::EelLike => {
                let kind = self.kind;
                self.fill(
                    t,
                    rotation,
                    |i| kind.envelope(i, links),
                    phi_ref,
                    phi_ref_rate,
                    acceleration,
                )
            }
        }
    }

    #[inline(always)]
    fn fill(
        &self,
        t: f64,
        rotation: (f64, f64),
        envelope: impl Fn(usize) -> f64,
        phi_ref: &mut [f64],
        phi_ref_rate: &mut [f64],
        acceleration: Option<&mut [f64]>,
    ) {
        serpenoid_references(
            self.form,
            [
                self.amplitude,
                self.angular_frequency,
                self.phase_shift,
                self.offset,
            ],
            t,
            rotation,
            envelope,
            f64::sin_cos,
            phi_ref,
            phi_ref_rate,
            acceleration,
        );
    }
}

/// The serpenoid references of the gait `[α, ω, β, γ]` in `form` at `t`
/// with the envelope g(i) and (sin β, cos β) = `(sb, cb)`: φ_ref, φ̇_ref
/// and (when given) φ̈_ref, one per joint. Written once over [`Real`]
/// with its `sin_cos` (libm's for the scalar model, a vectorised one for
/// the batched lanes).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(crate) fn serpenoid_references<T: Real>(
    form: GaitForm,
    [alpha, omega, phase_shift, offset]: [T; 4],
    t: T,
    (sb, cb): (T, T),
    envelope: impl Fn(usize) -> T,
    sin_cos: impl Fn(T) -> (T, T),
    phi_ref: &mut [T],
    phi_ref_rate: &mut [T],
    acceleration: Option<&mut [T]>,
) {
    // Every slice sized once (no bounds check per joint).
    let joints = phi_ref.len();
    let phi_ref_rate = &mut phi_ref_rate[..joints];
    let mut acceleration = acceleration.map(|acc| &mut acc[..joints]);
    let omega2 = omega * omega;
    // sin and cos of ωt + iβ for i = 0, 1, …, by rotating by β (angle
    // addition) instead of one libm call per link: the gait's trig was
    // a fifth of the paper run's time. Re-seeded exactly every
    // `RESEED` angles so the rounding error stays within a few ulps.
    const RESEED: usize = 32;
    let phase = |i: usize| omega * t + T::splat(i as f64) * phase_shift;
    let (mut s, mut c) = sin_cos(phase(0));
    let advance = |i: usize, s: &mut T, c: &mut T| {
        if i.is_multiple_of(RESEED) {
            (*s, *c) = sin_cos(phase(i));
        } else {
            (*s, *c) = (*s * cb + *c * sb, *c * cb - *s * sb);
        }
    };
    match form {
        GaitForm::Joints => {
            for i in 0..joints {
                if i > 0 {
                    advance(i, &mut s, &mut c);
                }
                let a = alpha * envelope(i);
                phi_ref[i] = a * s + offset;
                phi_ref_rate[i] = a * omega * c;
                if let Some(acc) = acceleration.as_deref_mut() {
                    acc[i] = -a * omega2 * s;
                }
            }
        }
        GaitForm::Links => {
            // φ_i,ref = θ_i,ref − θ_(i+1),ref: the offset cancels exactly.
            let mut g_prev = envelope(0);
            for i in 0..joints {
                let (s_prev, c_prev) = (s, c);
                advance(i + 1, &mut s, &mut c);
                let g = envelope(i + 1);
                let (ds, dc) = (g_prev * s_prev - g * s, g_prev * c_prev - g * c);
                phi_ref[i] = alpha * ds;
                phi_ref_rate[i] = alpha * omega * dc;
                if let Some(acc) = acceleration.as_deref_mut() {
                    acc[i] = -alpha * omega2 * ds;
                }
                g_prev = g;
            }
        }
    }
}

/// The gait's start-up ramp (`gait.ramp_time`): the references are scaled
/// by the raised cosine r(t) = ½(1 − cos(πt/T)) for 0 ≤ t < T and 1 from T
/// on, C¹ (r(0) = r′(0) = r′(T) = 0, r(T) = 1), so that the amplitude and
/// the offset grow smoothly from a straight body. The ramped references
/// are r·φ_ref, their rates r′·φ_ref + r·φ̇_ref and accelerations
/// r″·φ_ref + 2r′·φ̇_ref + r·φ̈_ref: exact time derivatives (r″ jumps at 0
/// and T, where r is only C¹). T = 0 is no ramp.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Ramp {
    /// Ramp time T (s), ≥ 0; 0: no ramp.
    pub time: f64,
}

impl Ramp {
    /// No ramp.
    pub const NONE: Ramp = Ramp { time: 0.0 };

    /// Whether the ramp is still running at `t` (s): 0 ≤ t < T, T > 0 (the
    /// references then differ from the unramped ones).
    #[inline]
    pub fn is_active(&self, t: f64) -> bool {
        self.time > 0.0 && t < self.time
    }

    /// (r, r′, r″) at `t` (s): (1, 0, 0) from T on; for t < 0, (0, 0, 0).
    #[inline]
    pub fn factor(&self, t: f64) -> (f64, f64, f64) {
        if !self.is_active(t) {
            return (1.0, 0.0, 0.0);
        }
        if t <= 0.0 {
            return (0.0, 0.0, 0.0);
        }
        let k = std::f64::consts::PI / self.time;
        let (s, c) = (k * t).sin_cos();
        (0.5 * (1.0 - c), 0.5 * k * s, 0.5 * k * k * c)
    }

    /// Ramps references computed without the ramp, in place: `phi_ref`,
    /// `phi_ref_rate` and (if given) `acceleration` become those of r(t)
    /// times the unramped curve. Nothing changes from T on.
    pub fn apply(
        &self,
        t: f64,
        phi_ref: &mut [f64],
        phi_ref_rate: &mut [f64],
        acceleration: Option<&mut [f64]>,
    ) {
        if !self.is_active(t) {
            return;
        }
        let (r, dr, ddr) = self.factor(t);
        if let Some(acc) = acceleration {
            for ((a, &p), &v) in acc.iter_mut().zip(phi_ref.iter()).zip(phi_ref_rate.iter()) {
                *a = ddr * p + 2.0 * dr * v + r * *a;
            }
        }
        for (p, v) in phi_ref.iter_mut().zip(phi_ref_rate.iter_mut()) {
            *v = dr * *p + r * *v;
            *p *= r;
        }
    }
}

#[cfg(test)]
mod ramp_tests {
    use super::*;

    /// The ramped rate and acceleration are the time derivatives of the
    /// ramped reference (central differences of the reference itself),
    /// r(0) = 0 and r = 1 from T on.
    #[test]
    fn ramped_references_have_exact_derivatives() {
        let ramp = Ramp { time: 2.0 };
        let gait = Serpenoid {
            form: GaitForm::Joints,
            offset: 0.1,
            ..Serpenoid::PAPER
        };
        let refs = |t: f64| {
            let (mut p, mut v, mut a) = (vec![0.0; 4], vec![0.0; 4], vec![0.0; 4]);
            gait.joint_references_with_acceleration(t, &mut p, &mut v, &mut a);
            ramp.apply(t, &mut p, &mut v, Some(&mut a));
            (p, v, a)
        };
        let (p0, v0, _) = refs(0.0);
        assert!(p0.iter().chain(&v0).all(|&x| x == 0.0));
        let h = 1e-5;
        for t in [0.3, 1.0, 1.7] {
            let (_, v, a) = refs(t);
            let (pm, vm, _) = refs(t - h);
            let (pp, vp, _) = refs(t + h);
            for i in 0..4 {
                let dp = (pp[i] - pm[i]) / (2.0 * h);
                let dv = (vp[i] - vm[i]) / (2.0 * h);
                assert!((dp - v[i]).abs() < 1e-8, "t = {t}: {dp} vs {}", v[i]);
                assert!((dv - a[i]).abs() < 1e-6, "t = {t}: {dv} vs {}", a[i]);
            }
        }
        let (p, _, _) = refs(2.5);
        let (mut q, mut w) = (vec![0.0; 4], vec![0.0; 4]);
        gait.joint_references(2.5, &mut q, &mut w);
        assert_eq!(p, q);
        // r is C¹ at T: the rate just before T is the unramped rate.
        let (_, v, _) = refs(2.0 - 1e-9);
        gait.joint_references(2.0 - 1e-9, &mut q, &mut w);
        for i in 0..4 {
            assert!((v[i] - w[i]).abs() < 1e-7);
        }
    }
}
