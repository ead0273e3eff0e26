//! The right-hand side of L lanes at once, in the lanes: the paper's
//! serpenoid gait, the PD controllers, the torque limit, anisotropic
//! viscous friction and the banded joint-force elimination, each the same
//! generic code the scalar model runs ([`Real`]), instantiated on
//! [`Lanes`], with libm's or a vectorised sin and cos ([`LaneTrig`]).
//!
//! Lane by lane, every operation is the scalar model's, in its order. The
//! sines and cosines are libm's, one call per lane ([`LaneTrig::Libm`],
//! the default): a lane's derivative is then [`SnakeModel::rhs`]'s bit for
//! bit, and so is its whole run. With [`LaneTrig::Polynomial`] they come
//! from the vectorised polynomial of [`super::simd_math`], within one unit
//! of 2⁻⁵³ of libm but not its bits: the derivative agrees to rounding,
//! and a run agrees to rounding only while its accept/reject decisions do
//! (`tests/batch.rs` measures both; docs/performance.md, "Batched lanes").
//!
//! Coverage ([`LaneModel::of`]): the banded formulation through the joint
//! forces (inertia ratio up to
//! [`JOINT_FORCE_MAX_INERTIA_RATIO`](crate::banded::JOINT_FORCE_MAX_INERTIA_RATIO)),
//! viscous friction (with or without the link torque), [`Controller::Pd`]
//! and [`Controller::PdReferenceRate`], any serpenoid (both kinds and
//! forms), a flat torque limit or none; no ramp, actuator limits or lag,
//! joint stops, guidance or world; every other lane keeps its own scalar
//! [`SnakeModel::rhs`]. The covered lanes that share the number of links,
//! the gait's form and the PD law are one group, one pass over all L
//! lanes (masked): a batch of mixed sizes takes one pass per size.

use super::lanes::{Lanes, Real};
use super::simd_math;
use super::V;
use crate::banded::{
    eliminate_joint_forces, link_torques, link_velocities_and_forces, JOINT_FORCE_MAX_INERTIA_RATIO,
};
use crate::control::{pd_reference_rate_torque, pd_torque, Controller};
use crate::dynamics::{Formulation, SnakeModel};
use crate::friction::{viscous_force, Friction};
use crate::gait::{serpenoid_references, GaitForm};

/// What the lanes of one group share: the number of links, the gait's
/// form and whether the controller feeds the reference rate forward.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct LaneKey {
    links: usize,
    form: GaitForm,
    reference_rate: bool,
    trig: LaneTrig,
}

/// Where the lane right-hand side takes sin and cos from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LaneTrig {
    /// libm, one call per lane: every lane is the scalar run bit for bit.
    #[default]
    Libm,
    /// The vectorised polynomial (within one unit of 2⁻⁵³ of libm): faster,
    /// and the runs agree with the scalar ones to rounding while their
    /// step decisions agree.
    Polynomial,
}

/// One lane's constants for the lane right-hand side.
#[derive(Debug, Clone)]
pub(crate) struct LaneModel {
    key: LaneKey,
    /// l, m, J, c_t, c_n, c_θ J, kp, kd, α, ω, β, γ, sin β, cos β.
    constants: [f64; CONSTANTS],
    limit: Option<f64>,
    /// The gait's envelope g(i), i = 0 … n − 1.
    envelope: Vec<f64>,
}

const CONSTANTS: usize = 14;

impl LaneModel {
    /// The lane constants of `model`, or why the lane right-hand side does
    /// not cover it (the lane then runs the model's own right-hand side).
    pub(crate) fn of(model: &SnakeModel, trig: LaneTrig) -> Result<LaneModel, &'static str> {
        let params = model.robot().params();
        if model.formulation() != Formulation::Banded
            || params.inertia_ratio() > JOINT_FORCE_MAX_INERTIA_RATIO
        {
            return Err("the reduced form or the augmented banded system");
        }
        if model.world().is_some() || model.guidance().is_some() || model.joint_stops().is_some() {
            return Err("a world, guidance or joint stops");
        }
        if model.layout().auxiliary_count() > 0 || model.actuator().limits() {
            return Err("an actuator lag or limits");
        }
        if model.ramp().time != 0.0 {
            return Err("a gait ramp");
        }
        let (kp, kd, reference_rate) = match *model.controller() {
            Controller::Pd { kp, kd } => (kp, kd, false),
            Controller::PdReferenceRate { kp, kd } => (kp, kd, true),
            _ => return Err("a controller other than pd or pd_reference_rate"),
        };
        let Friction::Viscous(v) = *model.friction() else {
            return Err("friction other than viscous");
        };
        let n = model.links();
        if n < 2 {
            return Err("fewer than two links");
        }
        let gait = model.gait();
        let (sb, cb) = gait.phase_rotation();
        Ok(LaneModel {
            key: LaneKey {
                links: n,
                form: gait.form,
                reference_rate,
                trig,
            },
            constants: [
                params.half_length,
                params.mass,
                params.inertia,
                v.tangential,
                v.normal,
                v.link_torque_coefficient() * params.inertia,
                kp,
                kd,
                gait.amplitude,
                gait.angular_frequency,
                gait.phase_shift,
                gait.offset,
                sb,
                cb,
            ],
            limit: model.torque_limit(),
            envelope: (0..n).map(|i| gait.kind.envelope(i, n)).collect(),
        })
    }
}

/// The lane right-hand side's work space and the group's constants, one
/// lane each; sized once for the batch's largest state.
pub(crate) struct LaneRhs<const L: usize> {
    /// Each lane's group, if covered.
    keys: [Option<LaneKey>; L],
    constants: [Lanes<L>; CONSTANTS],
    limit: Lanes<L>,
    limited: [bool; L],
    any_limited: bool,
    envelope: Vec<Lanes<L>>,
    /// θ, θ̇, sin θ, cos θ, b, link ẋ, ẏ, f_x, f_y, θ̈ (n each).
    links: [Vec<Lanes<L>>; 10],
    /// φ, φ̇, φ_ref, φ̇_ref, u (n − 1 each).
    joints: [Vec<Lanes<L>>; 5],
    coupling: Vec<[Lanes<L>; 3]>,
    pivot_inv: Vec<[Lanes<L>; 3]>,
    forces: Vec<[Lanes<L>; 2]>,
}

impl<const L: usize> LaneRhs<L> {
    /// Work space for states of up to `max_dim` components (2n + 4).
    pub(crate) fn new(max_dim: usize) -> Self {
        let n = (max_dim.saturating_sub(4) / 2).max(2);
        let zero = Lanes::splat(0.0);
        // Until a lane is set: the paper's robot (finite, positive), so
        // that lanes outside the group compute harmless finite values.
        let paper = [
            0.14, 1.0, 0.0065, 0.5, 3.0, 0.0195, 100.0, 1.0, 0.5, 3.0, 1.0, 0.0, 0.8, 0.5,
        ];
        LaneRhs {
            keys: [None; L],
            constants: paper.map(Lanes::splat),
            limit: Lanes::splat(f64::INFINITY),
            limited: [false; L],
            any_limited: false,
            envelope: vec![Lanes::splat(1.0); n],
            links: std::array::from_fn(|_| vec![zero; n]),
            joints: std::array::from_fn(|_| vec![zero; n - 1]),
            coupling: vec![[zero; 3]; n - 1],
            pivot_inv: vec![[zero; 3]; n - 1],
            forces: vec![[zero; 2]; n - 1],
        }
    }

    /// Lane `l` now runs `model` (`None`: its own scalar right-hand side,
    /// or an empty lane).
    pub(crate) fn set_lane(&mut self, l: usize, model: Option<LaneModel>) {
        let model = model.filter(|m| m.key.links <= self.envelope.len());
        self.keys[l] = model.as_ref().map(|m| m.key);
        let Some(m) = model else {
            self.limited[l] = false;
            self.any_limited = self.limited.iter().any(|&x| x);
            return;
        };
        for (c, v) in self.constants.iter_mut().zip(m.constants) {
            c.0[l] = v;
        }
        self.limited[l] = m.limit.is_some();
        self.any_limited = self.limited.iter().any(|&x| x);
        self.limit.0[l] = m.limit.unwrap_or(f64::INFINITY);
        for (e, v) in self.envelope.iter_mut().zip(&m.envelope) {
            e.0[l] = *v;
        }
    }

    /// Whether lane `l` is evaluated here.
    #[inline(always)]
    pub(crate) fn covers(&self, l: usize) -> bool {
        self.keys[l].is_some()
    }

    /// How many lanes are evaluated here.
    pub(crate) fn count(&self) -> u64 {
        self.keys.iter().flatten().count() as u64
    }

    /// The derivative at the lanes' times `t` (s) and states `y` (one
    /// `[f64; L]` per component) into `out`, for the covered lanes only
    /// (the other lanes' entries are left as they are): one pass per
    /// group.
    #[inline(always)]
    pub(crate) fn evaluate(&mut self, t: &V<L>, y: &[V<L>], out: &mut [V<L>]) {
        let mut done = [false; L];
        for first in 0..L {
            let Some(key) = self.keys[first].filter(|_| !done[first]) else {
                continue;
            };
            let mut mask = [false; L];
            for l in first..L {
                mask[l] = self.keys[l] == Some(key);
                done[l] |= mask[l];
            }
            match key.trig {
                LaneTrig::Libm => self.evaluate_group(key, &mask, t, y, out, libm_sin_cos),
                LaneTrig::Polynomial => {
                    self.evaluate_group(key, &mask, t, y, out, simd_math::sin_cos)
                }
            }
        }
    }

    /// [`evaluate`](Self::evaluate) for the lanes of `mask`, which share
    /// `key`.
    #[inline(always)]
    fn evaluate_group(
        &mut self,
        key: LaneKey,
        mask: &[bool; L],
        t: &V<L>,
        y: &[V<L>],
        out: &mut [V<L>],
        sin_cos: impl Fn(Lanes<L>) -> (Lanes<L>, Lanes<L>) + Copy,
    ) {
        let n = key.links;
        let joints = n - 1;
        let zero = Lanes::splat(0.0);
        let [l, m, j, ct, cn, c_theta_j, kp, kd, alpha, omega, beta, gamma, sb, cb] =
            self.constants;
        let [theta, rate, sin, cos, b, vx, vy, fx, fy, theta_dd] = &mut self.links;
        let [phi, phi_rate, phi_ref, phi_ref_rate, u] = &mut self.joints;
        let (theta, rate) = (&mut theta[..n], &mut rate[..n]);
        let (sin, cos) = (&mut sin[..n], &mut cos[..n]);
        // The group's states; the other lanes compute from zeros.
        for i in 0..n {
            theta[i] = Lanes(y[i]).select(mask, zero);
            rate[i] = Lanes(y[n + 2 + i]).select(mask, zero);
            (sin[i], cos[i]) = sin_cos(theta[i]);
        }
        let cm_velocity = (
            Lanes(y[2 * n + 2]).select(mask, zero),
            Lanes(y[2 * n + 3]).select(mask, zero),
        );
        let (phi, phi_rate) = (&mut phi[..joints], &mut phi_rate[..joints]);
        for k in 0..joints {
            phi[k] = theta[k] - theta[k + 1];
            phi_rate[k] = rate[k] - rate[k + 1];
        }
        let envelope = &self.envelope[..n];
        serpenoid_references(
            key.form,
            [alpha, omega, beta, gamma],
            Lanes(*t),
            (sb, cb),
            |i| envelope[i],
            sin_cos,
            &mut phi_ref[..joints],
            &mut phi_ref_rate[..joints],
            None,
        );
        let u = &mut u[..joints];
        for k in 0..joints {
            let torque = if key.reference_rate {
                pd_reference_rate_torque(
                    kp,
                    kd,
                    [phi_ref[k], phi_ref_rate[k]],
                    [phi[k], phi_rate[k]],
                )
            } else {
                pd_torque(kp, kd, phi_ref[k], phi[k], phi_rate[k])
            };
            u[k] = if self.any_limited {
                // The scalar clamp, v.min(limit).max(−limit), where set.
                let clamped =
                    Lanes::from_fn(|q| torque.0[q].min(self.limit.0[q]).max(-self.limit.0[q]));
                clamped.select(&self.limited, torque)
            } else {
                torque
            };
        }
        let b = &mut b[..n];
        link_torques(c_theta_j, rate, u, b);
        let (sum_fx, sum_fy) = link_velocities_and_forces(
            l,
            sin,
            cos,
            rate,
            cm_velocity,
            [&mut vx[..n], &mut vy[..n], &mut fx[..n], &mut fy[..n]],
            |s, c, vx, vy| viscous_force(ct, cn, s, c, vx, vy),
        );
        let theta_dd = &mut theta_dd[..n];
        eliminate_joint_forces(
            l,
            m,
            j,
            [sin, cos, rate, b],
            [&fx[..n], &fy[..n]],
            [&mut self.coupling[..joints], &mut self.pivot_inv[..joints]],
            &mut self.forces[..joints],
            theta_dd,
        );
        let total_mass = Lanes::splat(n as f64) * m;
        let (pxdd, pydd) = (sum_fx / total_mass, sum_fy / total_mass);
        let mut put = |i: usize, v: Lanes<L>| out[i] = v.select(mask, Lanes(out[i])).0;
        for i in 0..n {
            put(i, rate[i]);
            put(n + 2 + i, theta_dd[i]);
        }
        put(n, cm_velocity.0);
        put(n + 1, cm_velocity.1);
        put(2 * n + 2, pxdd);
        put(2 * n + 3, pydd);
    }
}

/// libm's sin and cos of every lane (one call each, as the scalar model).
#[inline(always)]
fn libm_sin_cos<const L: usize>(x: Lanes<L>) -> (Lanes<L>, Lanes<L>) {
    let (mut s, mut c) = ([0.0; L], [0.0; L]);
    for l in 0..L {
        (s[l], c[l]) = x.0[l].sin_cos();
    }
    (Lanes(s), Lanes(c))
}
