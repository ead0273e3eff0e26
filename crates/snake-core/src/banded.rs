//! The banded O(n) form of the dynamics (docs/model.md, "The banded O(n)
//! form"): the same motion as the reduced form M(θ)θ̈ = …, computed
//! without any n×n matrix.
//!
//! Start from the constrained system with the joint forces h_x, h_y ∈
//! R^(n−1) as unknowns:
//!
//! ```text
//! m Ẍ = f_Rx + Dᵀh_x,        m Ÿ = f_Ry + Dᵀh_y,
//! J θ̈ = b − l S Aᵀh_x + l C Aᵀh_y,      b = Dᵀu − c_θ J θ̇,
//! D Ẍ = l A (C θ̇² + S θ̈),   D Ÿ = l A (S θ̇² − C θ̈).
//! ```
//!
//! Substituting Ẍ, Ÿ and θ̈ from the first three equations into the
//! twice-differentiated constraints eliminates every acceleration and leaves
//! the joint forces alone:
//!
//! ```text
//! [ DDᵀ/m + (l²/J) A S² Aᵀ     −(l²/J) A S C Aᵀ     ] [h_x]   [ l A C θ̇² + (l/J) A S b − D f_Rx / m ]
//! [ −(l²/J) A C S Aᵀ      DDᵀ/m + (l²/J) A C² Aᵀ    ] [h_y] = [ l A S θ̇² − (l/J) A C b − D f_Ry / m ]
//! ```
//!
//! that is (I₂ ⊗ DDᵀ)/m + (l²/J) G Gᵀ with G = [A S; −A C]: symmetric
//! positive definite. DDᵀ and A S² Aᵀ are tridiagonal, so with the unknowns
//! ordered joint by joint, (h_x,k, h_y,k), the matrix is block tridiagonal
//! with 2×2 blocks. It is solved by block LDLᵀ elimination (no pivoting is
//! needed for an SPD matrix) in O(n); θ̈ follows from the torque balance and
//! p̈ = Σ f_R / (n m) (the joint forces cancel in the sum, Σ Dᵀh = 0).
//!
//! That system is badly conditioned when the links' inertia ratio m·l²/J
//! is large (GGᵀ is rank-deficient, and θ̈ is then recovered by dividing by
//! a small J): its relative error grows as about 1e-16·(m·l²/J)². Above
//! [`JOINT_FORCE_MAX_INERTIA_RATIO`] (100; a uniform rod has 3) the
//! accelerations come instead from the augmented system in (θ̈, h) before
//! θ̈ is eliminated — symmetric quasi-definite, banded with the unknowns
//! ordered joint by joint, factored by LDLᵀ without division by J — accurate
//! at every ratio and still O(n), at 3–4× the cost.
//!
//! Link velocities come from the chain itself instead of the dense K
//! products: differentiating the joint constraints link by link,
//! ẋ_(i+1) = ẋ_i − l(sin θ_i θ̇_i + sin θ_(i+1) θ̇_(i+1)) and
//! ẏ_(i+1) = ẏ_i + l(cos θ_i θ̇_i + cos θ_(i+1) θ̇_(i+1)), then shifted so
//! that their mean is the CM velocity ṗ. That is exactly
//! Ẋ = l KᵀSθ̇ + e ṗx, Ẏ = −l KᵀCθ̇ + e ṗy (Kᵀ = Dᵀ(DDᵀ)⁻¹A solves the same
//! difference equation with zero mean), in O(n).
//!
//! The friction forces f_R and the link torque coefficient c_θ
//! (τ_R = −c_θ J θ̇) come from the one [`Friction`] model shared with the
//! reduced form.
//!
//! Partial feedback linearisation needs the inverse problem: the torques u
//! that give prescribed joint accelerations φ̈ = ū.
//! [`BandedWorkspace::feedback_linearizing_torques`] solves it in O(n)
//! along the chain, without any matrix (see its docs).
//!
//! All work space is allocated once, in [`BandedWorkspace::new`].

use crate::batch::lanes::Real;
use crate::friction::Friction;
use crate::robot::RobotParams;
use crate::world::LinkLoads;

/// Preallocated work space of the banded right-hand side: O(n) memory.
#[derive(Debug, Clone)]
pub struct BandedWorkspace {
    /// sin θ_i and cos θ_i of the angles whose bits are in `angle_bits`:
    /// kept between evaluations, so that a link whose angle did not change
    /// (a finite-difference Jacobian column of another component, the
    /// stages of a Rosenbrock step's time derivative) costs no libm call.
    sin: Vec<f64>,
    cos: Vec<f64>,
    angle_bits: Vec<u64>,
    link_vx: Vec<f64>,
    link_vy: Vec<f64>,
    force_x: Vec<f64>,
    force_y: Vec<f64>,
    /// b = Dᵀu − c_θ J θ̇, per link.
    torque: Vec<f64>,
    /// Inverse dynamics: the link accelerations (ẍ, ÿ) at the prescribed
    /// joint accelerations with θ̈_1 = 0, then the joint forces.
    inverse_fixed: Vec<[f64; 2]>,
    /// Inverse dynamics: the same for the unit common rotation θ̈ = e.
    inverse_unit: Vec<[f64; 2]>,
    /// Inverse of the pivot block D'_k of each joint, symmetric:
    /// [(0,0), (0,1), (1,1)].
    pivot_inv: Vec<[f64; 3]>,
    /// Off-diagonal block between joints k and k+1, symmetric.
    coupling: Vec<[f64; 3]>,
    /// Right-hand side after forward elimination, then the joint forces
    /// (h_x,k, h_y,k).
    forces: Vec<[f64; 2]>,
    /// The augmented system of [`augmented`](Self::augmented), lower band
    /// by rows: entry (i, i − d) at `aug_band[i][d]`; after the
    /// factorisation, L's entries below the diagonal.
    aug_band: Vec<[f64; AUG_BAND + 1]>,
    /// D of the augmented LDLᵀ.
    aug_pivot: Vec<f64>,
    /// Right-hand side, then solution, of the augmented system.
    aug_x: Vec<f64>,
    /// The first phase (sines, cosines, link velocities, friction forces)
    /// left by [`feedback_linearizing_torques`](Self::feedback_linearizing_torques),
    /// which the next [`accelerations`](Self::accelerations) at the same
    /// state reuses instead of recomputing (the right-hand side of a
    /// feedback-linearised model evaluates both at one state).
    phase: PhaseMemo,
}

/// What the first phase of an evaluation was computed from, and its
/// returned total friction force: valid for one reuse.
#[derive(Debug, Clone)]
struct PhaseMemo {
    valid: bool,
    /// θ, θ̇, then (ṗx, ṗy): 2n + 2 values, compared bit for bit.
    state: Vec<f64>,
    params: Option<RobotParams>,
    friction: Option<Friction>,
    sums: (f64, f64),
}

impl PhaseMemo {
    fn new(links: usize) -> PhaseMemo {
        PhaseMemo {
            valid: false,
            state: vec![0.0; 2 * links + 2],
            params: None,
            friction: None,
            sums: (0.0, 0.0),
        }
    }

    /// Remembers the inputs of a first phase and its result.
    fn store(
        &mut self,
        params: &RobotParams,
        friction: &Friction,
        theta: &[f64],
        rate: &[f64],
        cm_velocity: (f64, f64),
        sums: (f64, f64),
    ) {
        let n = theta.len();
        let state = &mut self.state[..2 * n + 2];
        state[..n].copy_from_slice(theta);
        state[n..2 * n].copy_from_slice(rate);
        state[2 * n] = cm_velocity.0;
        state[2 * n + 1] = cm_velocity.1;
        self.params = Some(*params);
        self.friction = Some(*friction);
        self.sums = sums;
        self.valid = true;
    }

    /// The stored sums if the stored phase was computed from exactly these
    /// inputs (then the work space holds its results); the memo is used up
    /// either way.
    fn take(
        &mut self,
        params: &RobotParams,
        friction: &Friction,
        theta: &[f64],
        rate: &[f64],
        cm_velocity: (f64, f64),
    ) -> Option<(f64, f64)> {
        if !std::mem::replace(&mut self.valid, false) {
            return None;
        }
        let n = theta.len();
        let state = &self.state[..2 * n + 2];
        let same = |a: &[f64], b: &[f64]| a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits());
        let matches = same(&state[..n], theta)
            && same(&state[n..2 * n], rate)
            && same(&state[2 * n..], &[cm_velocity.0, cm_velocity.1])
            && self.params.as_ref() == Some(params)
            && self.friction.as_ref() == Some(friction);
        matches.then_some(self.sums)
    }
}

/// Half-bandwidth of the augmented system with the unknowns ordered
/// (h_x,0, h_y,0, θ̈_0, h_x,1, h_y,1, θ̈_1, …, θ̈_(n−1)): θ̈_i couples to
/// h_(i−1), five places back.
const AUG_BAND: usize = 5;

impl BandedWorkspace {
    /// Work space for `links` links (at least 2: fewer are taken as 2, so
    /// that this never panics; [`crate::Robot::new`] refuses such robots).
    pub fn new(links: usize) -> BandedWorkspace {
        let links = links.max(2);
        let v = || vec![0.0; links];
        let joints = links - 1;
        // sin 0 = 0 and cos 0 = 1 exactly: the cache starts consistent.
        BandedWorkspace {
            sin: v(),
            cos: vec![1.0; links],
            angle_bits: vec![0.0f64.to_bits(); links],
            link_vx: v(),
            link_vy: v(),
            force_x: v(),
            force_y: v(),
            torque: v(),
            inverse_fixed: vec![[0.0; 2]; links],
            inverse_unit: vec![[0.0; 2]; links],
            pivot_inv: vec![[0.0; 3]; joints],
            coupling: vec![[0.0; 3]; joints],
            forces: vec![[0.0; 2]; joints],
            aug_band: vec![[0.0; AUG_BAND + 1]; 3 * links - 2],
            aug_pivot: vec![0.0; 3 * links - 2],
            aug_x: vec![0.0; 3 * links - 2],
            phase: PhaseMemo::new(links),
        }
    }

    /// Number of links this work space is sized for.
    pub fn links(&self) -> usize {
        self.sin.len()
    }

    /// The joint forces (h_x,k, h_y,k) (N) of the last
    /// [`accelerations`](Self::accelerations) call, one per joint.
    pub fn joint_forces(&self) -> &[[f64; 2]] {
        &self.forces
    }

    /// Link CM velocities of the last call (m/s).
    pub fn link_velocities(&self) -> (&[f64], &[f64]) {
        (&self.link_vx, &self.link_vy)
    }

    /// Accelerations of the snake at one state, in O(n): writes θ̈ into
    /// `theta_dd` and returns (p̈x, p̈y).
    ///
    /// `theta`, `rate` (θ, θ̇) and `theta_dd` have n entries, `torques`
    /// (u) n − 1; `cm_velocity` is (ṗx, ṗy).
    ///
    /// # Panics
    /// If a slice does not have that length (a programming error: the
    /// model sizes them from its robot).
    #[allow(clippy::too_many_arguments)]
    pub fn accelerations(
        &mut self,
        params: &RobotParams,
        friction: &Friction,
        theta: &[f64],
        rate: &[f64],
        cm_velocity: (f64, f64),
        torques: &[f64],
        theta_dd: &mut [f64],
    ) -> (f64, f64) {
        self.check_lengths(theta, rate, torques, theta_dd);
        let sums = self.velocities_and_friction(params, friction, theta, rate, cm_velocity);
        self.accelerations_after_phase(params, friction, rate, torques, theta_dd, sums, None)
    }

    /// [`accelerations`](Self::accelerations) in a world
    /// ([`crate::world`]): each link's ground friction is `loads.friction`
    /// (in place of `friction`, which is then unused), and the loads' extra
    /// force at its CM and torque about it are added to f_R and τ_R.
    ///
    /// # Panics
    /// As [`accelerations`](Self::accelerations), and if the loads do not
    /// have n entries.
    #[allow(clippy::too_many_arguments)]
    pub fn accelerations_with_loads(
        &mut self,
        params: &RobotParams,
        loads: &LinkLoads,
        theta: &[f64],
        rate: &[f64],
        cm_velocity: (f64, f64),
        torques: &[f64],
        theta_dd: &mut [f64],
    ) -> (f64, f64) {
        self.check_lengths(theta, rate, torques, theta_dd);
        self.phase.valid = false;
        let sums = self.velocities_and_loads(params, loads, theta, rate, cm_velocity);
        let friction = loads.friction[0];
        self.accelerations_after_phase(
            params,
            &friction,
            rate,
            torques,
            theta_dd,
            sums,
            Some(loads),
        )
    }

    /// [`accelerations`](Self::accelerations) right after
    /// [`feedback_linearizing_torques`](Self::feedback_linearizing_torques):
    /// the first phase that call left (sines, cosines, link velocities,
    /// friction forces) is reused when it was computed from exactly these
    /// inputs (bit for bit), instead of being computed again; the same
    /// result either way.
    ///
    /// # Panics
    /// As [`accelerations`](Self::accelerations).
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn accelerations_after_feedback_linearization(
        &mut self,
        params: &RobotParams,
        friction: &Friction,
        theta: &[f64],
        rate: &[f64],
        cm_velocity: (f64, f64),
        torques: &[f64],
        theta_dd: &mut [f64],
    ) -> (f64, f64) {
        self.check_lengths(theta, rate, torques, theta_dd);
        let sums = match self.phase.take(params, friction, theta, rate, cm_velocity) {
            Some(sums) => sums,
            None => self.velocities_and_friction(params, friction, theta, rate, cm_velocity),
        };
        self.accelerations_after_phase(params, friction, rate, torques, theta_dd, sums, None)
    }

    /// Panics unless `theta`, `rate` and `theta_dd` have n entries and
    /// `torques` n − 1 (the contract of both entry points).
    #[inline(always)]
    fn check_lengths(&self, theta: &[f64], rate: &[f64], torques: &[f64], theta_dd: &[f64]) {
        let n = self.sin.len();
        assert!(
            theta.len() == n && rate.len() == n && theta_dd.len() == n && torques.len() == n - 1,
            "slice lengths must match the number of links"
        );
    }

    /// The rest of an evaluation once the first phase is in the work space
    /// and returned the total friction force `sums`.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn accelerations_after_phase(
        &mut self,
        params: &RobotParams,
        friction: &Friction,
        rate: &[f64],
        torques: &[f64],
        theta_dd: &mut [f64],
        (sum_fx, sum_fy): (f64, f64),
        loads: Option<&LinkLoads>,
    ) -> (f64, f64) {
        let n = self.sin.len();
        let (m, j) = (params.mass, params.inertia);
        // b = Dᵀu − c_θ J θ̇ (Dᵀu = u_0 − 0, u_i − u_(i−1), 0 − u_(n−2)).
        let c_theta_j = friction.link_torque_coefficient() * j;
        let torque = &mut self.torque[..n];
        link_torques(c_theta_j, rate, torques, torque);
        if let Some(loads) = loads {
            // Each link's own friction torque, and the world's torques.
            for i in 0..n {
                let own = loads.friction[i].link_torque_coefficient() * j;
                torque[i] += (c_theta_j - own) * rate[i] + loads.torque[i];
            }
        }

        if params.inertia_ratio() > JOINT_FORCE_MAX_INERTIA_RATIO {
            self.augmented(params, rate, theta_dd);
        } else {
            self.joint_force_elimination(params, rate, theta_dd);
        }
        let total_mass = n as f64 * m;
        (sum_fx / total_mass, sum_fy / total_mass)
    }

    /// The first phase of every evaluation: sines and cosines, link
    /// velocities along the chain and the friction force on every link;
    /// returns the total friction force Σ f_R (N). The friction model is
    /// matched once, outside the per-link loop (one loop per model).
    #[inline(always)]
    fn velocities_and_friction(
        &mut self,
        params: &RobotParams,
        friction: &Friction,
        theta: &[f64],
        rate: &[f64],
        cm_velocity: (f64, f64),
    ) -> (f64, f64) {
        let m = params.mass;
        match friction {
            Friction::Viscous(v) => {
                self.velocities_and_forces(params, theta, rate, cm_velocity, |s, c, vx, vy| {
                    v.force(s, c, vx, vy)
                })
            }
            Friction::Coulomb(k) => {
                self.velocities_and_forces(params, theta, rate, cm_velocity, |s, c, vx, vy| {
                    k.force(m, s, c, vx, vy)
                })
            }
            Friction::ViscousCoulomb(..) => {
                self.velocities_and_forces(params, theta, rate, cm_velocity, |s, c, vx, vy| {
                    friction.force(m, s, c, vx, vy)
                })
            }
        }
    }

    /// The first phase in a world: each link's own friction model, plus
    /// the loads' extra forces; returns Σ f (N).
    fn velocities_and_loads(
        &mut self,
        params: &RobotParams,
        loads: &LinkLoads,
        theta: &[f64],
        rate: &[f64],
        cm_velocity: (f64, f64),
    ) -> (f64, f64) {
        let m = params.mass;
        let n = self.sin.len();
        let (friction, fx, fy) = (&loads.friction[..n], &loads.fx[..n], &loads.fy[..n]);
        // The world has computed sin θ_i and cos θ_i at its evaluation:
        // taken into the cache where its θ_i is this one (the same bits).
        for i in 0..n {
            let bits = theta[i].to_bits();
            if loads.theta[i].to_bits() == bits {
                self.sin[i] = loads.sin[i];
                self.cos[i] = loads.cos[i];
                self.angle_bits[i] = bits;
            }
        }
        let mut i = 0;
        self.velocities_and_forces(params, theta, rate, cm_velocity, |s, c, vx, vy| {
            let (a, b) = friction[i].force(m, s, c, vx, vy);
            let out = (a + fx[i], b + fy[i]);
            i += 1;
            out
        })
    }

    #[inline(always)]
    fn velocities_and_forces(
        &mut self,
        params: &RobotParams,
        theta: &[f64],
        rate: &[f64],
        cm_velocity: (f64, f64),
        force: impl FnMut(f64, f64, f64, f64) -> (f64, f64),
    ) -> (f64, f64) {
        let n = self.sin.len();
        let l = params.half_length;
        // Every slice resized to n once, so that the loops index within
        // known lengths (no bounds check per link).
        let (theta, rate) = (&theta[..n], &rate[..n]);
        let (sin, cos) = (&mut self.sin[..n], &mut self.cos[..n]);
        let angle_bits = &mut self.angle_bits[..n];
        let (link_vx, link_vy) = (&mut self.link_vx[..n], &mut self.link_vy[..n]);
        let (force_x, force_y) = (&mut self.force_x[..n], &mut self.force_y[..n]);
        // Sines and cosines for the rest of the evaluation, recomputed only
        // for the angles that changed since the last evaluation (the same
        // bits either way).
        for i in 0..n {
            let bits = theta[i].to_bits();
            if bits != angle_bits[i] {
                let (s, c) = theta[i].sin_cos();
                sin[i] = s;
                cos[i] = c;
                angle_bits[i] = bits;
            }
        }
        link_velocities_and_forces(
            l,
            sin,
            cos,
            rate,
            cm_velocity,
            [link_vx, link_vy, force_x, force_y],
            force,
        )
    }

    /// The torques u (N·m, n − 1) that give the joint accelerations
    /// φ̈ = `joint_accelerations` (ū, rad/s², n − 1) at one state, in O(n)
    /// with no matrix: the inverse dynamics of partial feedback
    /// linearisation.
    ///
    /// With φ̈ prescribed, θ̈ = a·e + c with c_1 = 0, c_(i+1) = c_i − ū_i and
    /// one unknown common angular acceleration a. Given θ̈, the link
    /// accelerations follow from the chain (ẍ_(i+1) = ẍ_i + l(α_i +
    /// α_(i+1)), α_i = −sin θ_i θ̈_i − cos θ_i θ̇_i², likewise ÿ with
    /// β_i = cos θ_i θ̈_i − sin θ_i θ̇_i², shifted so that their mean is
    /// p̈ = Σ f_R/(n m)), the joint forces from m Ẍ = f_Rx + Dᵀh_x as the
    /// running sums h_k = Σ_(i≤k)(m ẍ_i − f_x,i), and the torque balance
    /// leaves r = Dᵀu with r_i = J θ̈_i + c_θ J θ̇_i + l sin θ_i (Aᵀh_x)_i −
    /// l cos θ_i (Aᵀh_y)_i. Everything is affine in a, r = r⁰ + a r¹, and
    /// Dᵀu has zero sum, so a = −Σr⁰/Σr¹ (Σr¹ = eᵀMe > 0) and u_k =
    /// Σ_(i≤k) r_i. The same torques as (D M⁻¹ Dᵀ)⁻¹[ū + D M⁻¹(Wθ̇² −
    /// lSK f_Rx + lCK f_Ry − τ_R)] of the reduced form.
    ///
    /// # Panics
    /// If `theta` or `rate` does not have n entries, or
    /// `joint_accelerations` or `torques` not n − 1.
    #[allow(clippy::too_many_arguments)]
    pub fn feedback_linearizing_torques(
        &mut self,
        params: &RobotParams,
        friction: &Friction,
        theta: &[f64],
        rate: &[f64],
        cm_velocity: (f64, f64),
        joint_accelerations: &[f64],
        torques: &mut [f64],
    ) {
        self.feedback_linearizing_torques_in(
            params,
            friction,
            None,
            theta,
            rate,
            cm_velocity,
            joint_accelerations,
            torques,
        );
    }

    /// [`feedback_linearizing_torques`](Self::feedback_linearizing_torques)
    /// in a world: each link's friction and the extra loads as in
    /// [`accelerations_with_loads`](Self::accelerations_with_loads).
    ///
    /// # Panics
    /// As [`feedback_linearizing_torques`](Self::feedback_linearizing_torques).
    #[allow(clippy::too_many_arguments)]
    pub fn feedback_linearizing_torques_with_loads(
        &mut self,
        params: &RobotParams,
        loads: &LinkLoads,
        theta: &[f64],
        rate: &[f64],
        cm_velocity: (f64, f64),
        joint_accelerations: &[f64],
        torques: &mut [f64],
    ) {
        let friction = loads.friction[0];
        self.feedback_linearizing_torques_in(
            params,
            &friction,
            Some(loads),
            theta,
            rate,
            cm_velocity,
            joint_accelerations,
            torques,
        );
    }

    #[allow(clippy::too_many_arguments)]
    fn feedback_linearizing_torques_in(
        &mut self,
        params: &RobotParams,
        friction: &Friction,
        loads: Option<&LinkLoads>,
        theta: &[f64],
        rate: &[f64],
        cm_velocity: (f64, f64),
        joint_accelerations: &[f64],
        torques: &mut [f64],
    ) {
        let n = self.sin.len();
        assert!(
            theta.len() == n
                && rate.len() == n
                && joint_accelerations.len() == n - 1
                && torques.len() == n - 1,
            "slice lengths must match the number of links"
        );
        let (l, m, j) = (params.half_length, params.mass, params.inertia);
        let (sum_fx, sum_fy) = match loads {
            Some(loads) => {
                self.phase.valid = false;
                self.velocities_and_loads(params, loads, theta, rate, cm_velocity)
            }
            None => {
                let sums = self.velocities_and_friction(params, friction, theta, rate, cm_velocity);
                self.phase
                    .store(params, friction, theta, rate, cm_velocity, sums);
                sums
            }
        };
        let c_theta = friction.link_torque_coefficient();
        let total_mass = n as f64 * m;
        let (pxdd, pydd) = (sum_fx / total_mass, sum_fy / total_mass);

        // Every slice sized once (no bounds check per link).
        let (sin, cos) = (&self.sin[..n], &self.cos[..n]);
        let (force_x, force_y) = (&self.force_x[..n], &self.force_y[..n]);
        let inverse_fixed = &mut self.inverse_fixed[..n];
        let inverse_unit = &mut self.inverse_unit[..n];
        // Link accelerations along the chain, relative to link 1, for the
        // fixed part (θ̈ = c) and the unit rotation (θ̈ = e); their means.
        let (mut r0, mut r1) = ([0.0f64; 2], [0.0f64; 2]);
        let (mut sum0, mut sum1) = ([0.0f64; 2], [0.0f64; 2]);
        let (mut prev0, mut prev1) = ([0.0f64; 2], [0.0f64; 2]);
        let mut c = 0.0;
        for i in 0..n {
            let (s, co) = (sin[i], cos[i]);
            let w2 = rate[i] * rate[i];
            if i > 0 {
                c -= joint_accelerations[i - 1];
            }
            let a0 = [-s * c - co * w2, co * c - s * w2];
            let a1 = [-s, co];
            if i > 0 {
                for d in 0..2 {
                    r0[d] += l * (prev0[d] + a0[d]);
                    r1[d] += l * (prev1[d] + a1[d]);
                }
            }
            inverse_fixed[i] = r0;
            inverse_unit[i] = r1;
            for d in 0..2 {
                sum0[d] += r0[d];
                sum1[d] += r1[d];
            }
            prev0 = a0;
            prev1 = a1;
        }
        let nf = n as f64;
        let shift0 = [pxdd - sum0[0] / nf, pydd - sum0[1] / nf];
        let shift1 = [-sum1[0] / nf, -sum1[1] / nf];

        // Joint forces as running sums, and the torque-balance residuals
        // r_i = r⁰_i + a r¹_i with their sums. h_(i−1) is carried along.
        let (mut h0, mut h1) = ([0.0f64; 2], [0.0f64; 2]);
        let (mut total0, mut total1) = (0.0, 0.0);
        let mut c = 0.0;
        for i in 0..n {
            if i > 0 {
                c -= joint_accelerations[i - 1];
            }
            let acc0 = inverse_fixed[i];
            let acc1 = inverse_unit[i];
            let f = [force_x[i], force_y[i]];
            // h_i (zero past the last joint, by Σ m ẍ = Σ f).
            let (mut next0, mut next1) = ([0.0f64; 2], [0.0f64; 2]);
            if i + 1 < n {
                for d in 0..2 {
                    next0[d] = h0[d] + m * (acc0[d] + shift0[d]) - f[d];
                    next1[d] = h1[d] + m * (acc1[d] + shift1[d]);
                }
            }
            let (s, co) = (sin[i], cos[i]);
            let (c_theta, extra) = match loads {
                Some(loads) => (loads.friction[i].link_torque_coefficient(), loads.torque[i]),
                None => (c_theta, 0.0),
            };
            let mut res0 = j * c + c_theta * j * rate[i] + l * s * (h0[0] + next0[0])
                - l * co * (h0[1] + next0[1]);
            if loads.is_some() {
                res0 -= extra;
            }
            let res1 = j + l * s * (h1[0] + next1[0]) - l * co * (h1[1] + next1[1]);
            inverse_fixed[i] = [res0, 0.0];
            inverse_unit[i] = [res1, 0.0];
            total0 += res0;
            total1 += res1;
            h0 = next0;
            h1 = next1;
        }
        let a = -total0 / total1;
        let mut u = 0.0;
        for ((torque, fixed), unit) in torques.iter_mut().zip(&*inverse_fixed).zip(&*inverse_unit) {
            u += fixed[0] + a * unit[0];
            *torque = u;
        }
    }

    /// θ̈ through the joint forces alone: the block-tridiagonal SPD system
    /// of the module docs, eliminated joint by joint. The fastest form,
    /// accurate while m·l²/J is moderate (see
    /// [`JOINT_FORCE_MAX_INERTIA_RATIO`]).
    #[inline(always)]
    fn joint_force_elimination(
        &mut self,
        params: &RobotParams,
        rate: &[f64],
        theta_dd: &mut [f64],
    ) {
        let n = self.sin.len();
        eliminate_joint_forces(
            params.half_length,
            params.mass,
            params.inertia,
            [&self.sin[..n], &self.cos[..n], rate, &self.torque[..n]],
            [&self.force_x[..n], &self.force_y[..n]],
            [&mut self.coupling[..], &mut self.pivot_inv[..]],
            &mut self.forces[..],
            theta_dd,
        );
    }

    /// θ̈ and the joint forces together, from the augmented system in
    /// (θ̈, h) that the joint-force form eliminates θ̈ from:
    ///
    /// ```text
    /// J θ̈_i + l sin θ_i (h_x,(i−1) + h_x,i) − l cos θ_i (h_y,(i−1) + h_y,i) = b_i
    /// −(DDᵀh_x)_k/m + l (sin θ_k θ̈_k + sin θ_(k+1) θ̈_(k+1)) = (f_x,k − f_x,(k+1))/m − l (cos θ_k θ̇_k² + cos θ_(k+1) θ̇_(k+1)²)
    /// −(DDᵀh_y)_k/m − l (cos θ_k θ̈_k + cos θ_(k+1) θ̈_(k+1)) = (f_y,k − f_y,(k+1))/m − l (sin θ_k θ̇_k² + sin θ_(k+1) θ̇_(k+1)²)
    /// ```
    ///
    /// (the torque balance, and the twice-differentiated joint constraints
    /// with Ẍ, Ÿ substituted, negated). The matrix [[J·I, Bᵀ], [B, −(I₂⊗DDᵀ)/m]]
    /// is symmetric quasi-definite, so LDLᵀ exists in any order without
    /// pivoting; ordered joint by joint, each joint's forces before its
    /// link's θ̈, it is banded (half-bandwidth [`AUG_BAND`]) and every θ̈
    /// pivot is at least J + m·l²/2-sized rather than J: no quantity is
    /// divided by J, so nothing cancels when J is small. About 2× the cost
    /// of the joint-force form; O(n).
    fn augmented(&mut self, params: &RobotParams, rate: &[f64], theta_dd: &mut [f64]) {
        const W: usize = AUG_BAND;
        let n = self.sin.len();
        let size = 3 * n - 2;
        let (l, m, j) = (params.half_length, params.mass, params.inertia);
        let inv_m = 1.0 / m;
        let hx = |k: usize| 3 * k;
        let hy = |k: usize| 3 * k + 1;
        let th = |i: usize| if i + 1 < n { 3 * i + 2 } else { 3 * n - 3 };
        // Every slice of the system's size (no bounds check per entry);
        // rows of the band are arrays indexed by the distance d ≤ W from
        // the diagonal.
        let band = &mut self.aug_band[..size];
        let x = &mut self.aug_x[..size];
        band.fill([0.0; W + 1]);
        // Entry (r, c) of the symmetric matrix, r ≥ c, r − c ≤ W.
        fn at(band: &mut [[f64; W + 1]], r: usize, c: usize) -> &mut f64 {
            debug_assert!(r >= c && r - c <= W);
            &mut band[r][r - c]
        }
        for i in 0..n {
            *at(band, th(i), th(i)) = j;
            x[th(i)] = self.torque[i];
        }
        for k in 0..n - 1 {
            let (s0, c0, s1, c1) = (self.sin[k], self.cos[k], self.sin[k + 1], self.cos[k + 1]);
            let (w0, w1) = (rate[k] * rate[k], rate[k + 1] * rate[k + 1]);
            *at(band, hx(k), hx(k)) = -2.0 * inv_m;
            *at(band, hy(k), hy(k)) = -2.0 * inv_m;
            if k + 1 < n - 1 {
                *at(band, hx(k + 1), hx(k)) = inv_m;
                *at(band, hy(k + 1), hy(k)) = inv_m;
            }
            // h_k acts on links k (θ̈_k after it) and k + 1 (after it too).
            *at(band, th(k), hx(k)) = l * s0;
            *at(band, th(k), hy(k)) = -l * c0;
            *at(band, th(k + 1), hx(k)) = l * s1;
            *at(band, th(k + 1), hy(k)) = -l * c1;
            x[hx(k)] = inv_m * (self.force_x[k] - self.force_x[k + 1]) - l * (c0 * w0 + c1 * w1);
            x[hy(k)] = inv_m * (self.force_y[k] - self.force_y[k + 1]) - l * (s0 * w0 + s1 * w1);
        }
        // LDLᵀ in place: band holds L below the diagonal, aug_pivot D. The
        // sums run over the columns k in increasing order, as written with
        // k; here k = row − d with the distance d from the diagonal.
        let pivot = &mut self.aug_pivot[..size];
        for c in 0..size {
            let mut d = band[c][0];
            for dc in (1..c.min(W) + 1).rev() {
                let lck = band[c][dc];
                d -= lck * lck * pivot[c - dc];
            }
            pivot[c] = d;
            let inv_d = 1.0 / d;
            for r in c + 1..(c + W + 1).min(size) {
                let off = r - c;
                let mut v = band[r][off];
                // k = r − dr from max(r − W, 0) up to c − 1.
                for dr in (off + 1..r.min(W) + 1).rev() {
                    v -= band[r][dr] * band[c][dr - off] * pivot[r - dr];
                }
                band[r][off] = v * inv_d;
            }
        }
        // L z = rhs, then D, then Lᵀ x = z.
        for r in 0..size {
            let mut v = x[r];
            for dr in (1..r.min(W) + 1).rev() {
                v -= band[r][dr] * x[r - dr];
            }
            x[r] = v;
        }
        for r in 0..size {
            x[r] /= pivot[r];
        }
        for r in (0..size).rev() {
            let mut v = x[r];
            for off in 1..W.min(size - 1 - r) + 1 {
                v -= band[r + off][off] * x[r + off];
            }
            x[r] = v;
        }
        for i in 0..n {
            theta_dd[i] = x[th(i)];
        }
        for k in 0..n - 1 {
            self.forces[k] = [x[hx(k)], x[hy(k)]];
        }
    }
}

/// Largest inertia ratio m·l²/J ([`RobotParams::inertia_ratio`]) at which
/// the banded form eliminates θ̈ and solves for the joint forces alone;
/// above it, it solves the augmented system in (θ̈, h)
/// ([`BandedWorkspace::accelerations`]).
///
/// The joint-force system (I₂⊗DDᵀ)/m + (l²/J)GGᵀ has GGᵀ rank-deficient,
/// so its conditioning worsens with m·l²/J, and θ̈ then comes from a
/// division by J: the relative error grows as about 1e-16·(m·l²/J)²
/// (measured against the reduced form and an independent constrained
/// formulation: 1e-15 at a ratio of 3 — a uniform rod, the paper's links —
/// 2e-14 at 100, 2e-12 at 1e3, 4e-10 at 1e4, 1e-5 at 1e6). The augmented
/// system has no such loss (within 1e-10 of the constrained formulation at
/// every ratio tested, 1e-3 to 1e10, worst 7e-13:
/// `tests/second_formulation.rs`) but costs 2.5–3.7× as much.
pub const JOINT_FORCE_MAX_INERTIA_RATIO: f64 = 100.0;

/// b = Dᵀu − c_θ J θ̇ per link into `torque` (n entries) from the joint
/// torques u (n − 1) and the link rates θ̇, with `c_theta_j` = c_θ J
/// (Dᵀu = u_0 − 0, u_i − u_(i−1), 0 − u_(n−2)).
#[inline(always)]
pub(crate) fn link_torques<T: Real>(c_theta_j: T, rate: &[T], torques: &[T], torque: &mut [T]) {
    let n = torque.len();
    let (first, rest) = torque.split_at_mut(1);
    let (middle, last) = rest.split_at_mut(n - 2);
    first[0] = (torques[0] - T::splat(0.0)) - c_theta_j * rate[0];
    for ((b, w), u) in middle.iter_mut().zip(&rate[1..]).zip(torques.windows(2)) {
        *b = (u[1] - u[0]) - c_theta_j * *w;
    }
    last[0] = (T::splat(0.0) - torques[n - 2]) - c_theta_j * rate[n - 1];
}

/// The first phase once sin θ and cos θ are known: the link velocities
/// along the chain (relative to link 1, then shifted onto the CM velocity)
/// into `out[0]`, `out[1]`, and the friction force `force(sin, cos, vx,
/// vy)` on every link into `out[2]`, `out[3]`; returns Σ f_R (N).
#[inline(always)]
pub(crate) fn link_velocities_and_forces<T: Real>(
    l: T,
    sin: &[T],
    cos: &[T],
    rate: &[T],
    cm_velocity: (T, T),
    out: [&mut [T]; 4],
    mut force: impl FnMut(T, T, T, T) -> (T, T),
) -> (T, T) {
    let n = sin.len();
    let (cos, rate) = (&cos[..n], &rate[..n]);
    let [link_vx, link_vy, force_x, force_y] = out;
    let (link_vx, link_vy) = (&mut link_vx[..n], &mut link_vy[..n]);
    let (force_x, force_y) = (&mut force_x[..n], &mut force_y[..n]);
    let (mean_vx, mean_vy) = chain_walk(
        l,
        n,
        |i| (-sin[i] * rate[i], cos[i] * rate[i]),
        link_vx,
        link_vy,
    );
    let shift_x = cm_velocity.0 - mean_vx;
    let shift_y = cm_velocity.1 - mean_vy;
    let (mut sum_fx, mut sum_fy) = (T::splat(0.0), T::splat(0.0));
    for i in 0..n {
        let (s, c) = (sin[i], cos[i]);
        let vx = link_vx[i] + shift_x;
        let vy = link_vy[i] + shift_y;
        link_vx[i] = vx;
        link_vy[i] = vy;
        let (fx, fy) = force(s, c, vx, vy);
        force_x[i] = fx;
        force_y[i] = fy;
        sum_fx = sum_fx + fx;
        sum_fy = sum_fy + fy;
    }
    (sum_fx, sum_fy)
}

/// θ̈ (into `theta_dd`) through the joint forces alone (left in `forces`):
/// the block-tridiagonal SPD system of the module docs, eliminated joint by
/// joint, for links of half length `l`, mass `m` and inertia `j`, from
/// `[sin θ, cos θ, θ̇, b]` (n each) and the friction forces `[f_x, f_y]`;
/// `work` = [coupling, pivot inverses] (n − 1 each). Written once over
/// [`Real`]: the scalar model's instance is `f64`, the batched lanes'
/// [`Lanes`](crate::batch::lanes::Lanes).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(crate) fn eliminate_joint_forces<T: Real>(
    l: T,
    m: T,
    j: T,
    [sin, cos, rate, torque]: [&[T]; 4],
    [force_x, force_y]: [&[T]; 2],
    work: [&mut [[T; 3]]; 2],
    forces: &mut [[T; 2]],
    theta_dd: &mut [T],
) {
    let n = sin.len();
    let [coupling, pivot_inv] = work;
    // Assemble the block-tridiagonal system joint by joint and eliminate
    // forward (block LDLᵀ). Joint k joins links k and k+1.
    //
    // The pivots form a serial chain D'_k = B_k − P D'⁻¹_(k−1) P, with
    // the symmetric coupling P = block (k−1, k) = block (k, k−1). It is
    // written with the adjugate, D'⁻¹ = adj(D')/det, so that the
    // division by det runs alongside P adj P instead of before it: that
    // shortens the latency per joint, which is what bounds the cost at
    // small n (the paper run went from 11.3 to 9.9 ms).
    let zero = T::splat(0.0);
    let inv_m = T::splat(1.0) / m;
    let q = l * l / j;
    let l_over_j = l / j;
    let joints = n - 1;
    // Link k's and link k+1's values as slices of `joints` entries
    // (`*0[k]` = link k, `*1[k]` = link k+1), and the joints' own:
    // every index below is then within a known length.
    let (sin0, sin1) = (&sin[..joints], &sin[1..][..joints]);
    let (cos0, cos1) = (&cos[..joints], &cos[1..][..joints]);
    let (rate0, rate1) = (&rate[..joints], &rate[1..][..joints]);
    let (b0s, b1s) = (&torque[..joints], &torque[1..][..joints]);
    let (fx0, fx1) = (&force_x[..joints], &force_x[1..][..joints]);
    let (fy0, fy1) = (&force_y[..joints], &force_y[1..][..joints]);
    let coupling = &mut coupling[..joints];
    let pivot_inv = &mut pivot_inv[..joints];
    let forces = &mut forces[..joints];
    // Pivot of the previous joint, its 1/det, its eliminated rhs, and
    // its coupling to this joint.
    let mut prev = [zero; 3];
    let mut prev_rdet = zero;
    let mut prev_y = [zero; 2];
    let mut p = [zero; 3];
    let two_inv_m = T::splat(2.0) * inv_m;
    for k in 0..joints {
        let (s0, c0, s1, c1) = (sin0[k], cos0[k], sin1[k], cos1[k]);
        let (w0, w1) = (rate0[k] * rate0[k], rate1[k] * rate1[k]);
        let (b0, b1) = (b0s[k], b1s[k]);
        // Diagonal block B_k.
        let mut d00 = two_inv_m + q * (s0 * s0 + s1 * s1);
        let mut d01 = -q * (s0 * c0 + s1 * c1);
        let mut d11 = two_inv_m + q * (c0 * c0 + c1 * c1);
        // Right-hand side r_k.
        let mut rx =
            l * (c0 * w0 + c1 * w1) + l_over_j * (s0 * b0 + s1 * b1) - inv_m * (fx0[k] - fx1[k]);
        let mut ry =
            l * (s0 * w0 + s1 * w1) - l_over_j * (c0 * b0 + c1 * b1) - inv_m * (fy0[k] - fy1[k]);
        if k > 0 {
            // Q = P adj(D'_(k−1)); D'_k = B_k − (Q P)/det;
            // y_k = r_k − (Q y_(k−1))/det; P = coupling[k − 1].
            let q00 = p[0] * prev[2] - p[1] * prev[1];
            let q01 = p[1] * prev[0] - p[0] * prev[1];
            let q10 = p[1] * prev[2] - p[2] * prev[1];
            let q11 = p[2] * prev[0] - p[1] * prev[1];
            d00 = d00 - prev_rdet * (q00 * p[0] + q01 * p[1]);
            d01 = d01 - prev_rdet * (q00 * p[1] + q01 * p[2]);
            d11 = d11 - prev_rdet * (q10 * p[1] + q11 * p[2]);
            rx = rx - prev_rdet * (q00 * prev_y[0] + q01 * prev_y[1]);
            ry = ry - prev_rdet * (q10 * prev_y[0] + q11 * prev_y[1]);
        }
        // Coupling to the next joint: shares link k+1.
        if k + 1 < joints {
            p = [-inv_m + q * s1 * s1, -q * s1 * c1, -inv_m + q * c1 * c1];
            coupling[k] = p;
        }
        let rdet = T::splat(1.0) / (d00 * d11 - d01 * d01);
        pivot_inv[k] = [d11 * rdet, -d01 * rdet, d00 * rdet];
        prev = [d00, d01, d11];
        prev_rdet = rdet;
        prev_y = [rx, ry];
        forces[k] = prev_y;
    }

    // Back substitution, and θ̈ of link k+1 as soon as h_k and h_(k+1)
    // are known: J θ̈_i = b_i − l sin θ_i (h_x,(i−1) + h_x,i)
    //                              + l cos θ_i (h_y,(i−1) + h_y,i).
    let inv_j = T::splat(1.0) / j;
    let theta_dd1 = &mut theta_dd[1..][..joints];
    let mut next = [zero; 2]; // h_(k+1); zero past the last joint.
    for k in (0..joints).rev() {
        let mut y = forces[k];
        if k + 1 < joints {
            let p = coupling[k];
            y[0] = y[0] - (p[0] * next[0] + p[1] * next[1]);
            y[1] = y[1] - (p[1] * next[0] + p[2] * next[1]);
        }
        let inv = pivot_inv[k];
        let h = [inv[0] * y[0] + inv[1] * y[1], inv[1] * y[0] + inv[2] * y[1]];
        forces[k] = h;
        theta_dd1[k] =
            inv_j * (b1s[k] - l * sin1[k] * (h[0] + next[0]) + l * cos1[k] * (h[1] + next[1]));
        next = h;
    }
    theta_dd[0] = inv_j * (torque[0] - l * sin[0] * next[0] + l * cos[0] * next[1]);
}

/// The walk along the chain shared by link positions and link velocities:
/// r_0 = 0, r_(i+1) = r_i + l(a_i + a_(i+1)) with the per-link term
/// a_i = `term(i)` (called once per link, in order), written to `x`, `y`;
/// returns the mean of the r_i, so that callers can shift them onto the
/// CM's position or velocity.
#[inline(always)]
fn chain_walk<T: Real>(
    half_length: T,
    n: usize,
    mut term: impl FnMut(usize) -> (T, T),
    x: &mut [T],
    y: &mut [T],
) -> (T, T) {
    let (x, y) = (&mut x[..n], &mut y[..n]);
    let zero = T::splat(0.0);
    let (mut rx, mut ry) = (zero, zero);
    let (mut sum_x, mut sum_y) = (zero, zero);
    let (mut prev_x, mut prev_y) = (zero, zero);
    for i in 0..n {
        let (ax, ay) = term(i);
        if i > 0 {
            rx = rx + half_length * (prev_x + ax);
            ry = ry + half_length * (prev_y + ay);
        }
        x[i] = rx;
        y[i] = ry;
        sum_x = sum_x + rx;
        sum_y = sum_y + ry;
        prev_x = ax;
        prev_y = ay;
    }
    let count = T::splat(n as f64);
    (sum_x / count, sum_y / count)
}

/// Link CM positions from the chain in O(n):
/// x_(i+1) = x_i + l(cos θ_i + cos θ_(i+1)), y_(i+1) = y_i + l(sin θ_i +
/// sin θ_(i+1)), shifted so that their mean is the CM (px, py). Equal to
/// X = −lKᵀcos θ + e·px, Y = −lKᵀsin θ + e·py.
pub fn chain_link_positions(
    half_length: f64,
    theta: &[f64],
    cm: (f64, f64),
    x: &mut [f64],
    y: &mut [f64],
) {
    let n = theta.len();
    let (mean_x, mean_y) = chain_walk(
        half_length,
        n,
        |i| {
            let (s, c) = theta[i].sin_cos();
            (c, s)
        },
        x,
        y,
    );
    shift(x, y, cm.0 - mean_x, cm.1 - mean_y);
}

/// Link CM velocities from the chain in O(n) (see the module docs); equal
/// to Ẋ = lKᵀSθ̇ + e·ṗx, Ẏ = −lKᵀCθ̇ + e·ṗy.
pub fn chain_link_velocities(
    half_length: f64,
    theta: &[f64],
    rate: &[f64],
    cm_velocity: (f64, f64),
    vx: &mut [f64],
    vy: &mut [f64],
) {
    let n = theta.len();
    let (mean_x, mean_y) = chain_walk(
        half_length,
        n,
        |i| {
            let (s, c) = theta[i].sin_cos();
            (-s * rate[i], c * rate[i])
        },
        vx,
        vy,
    );
    shift(vx, vy, cm_velocity.0 - mean_x, cm_velocity.1 - mean_y);
}

fn shift(x: &mut [f64], y: &mut [f64], dx: f64, dy: f64) {
    for (x, y) in x.iter_mut().zip(y.iter_mut()) {
        *x += dx;
        *y += dy;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::friction::CoulombFriction;

    /// A state of a 6-link snake, varied by `k`.
    fn state(k: f64) -> (Vec<f64>, Vec<f64>, (f64, f64)) {
        let theta = (0..6).map(|i| 0.3 * (i as f64 + k).sin()).collect();
        let rate = (0..6).map(|i| 0.7 * (1.3 * i as f64 - k).cos()).collect();
        (theta, rate, (0.05 * k, -0.02))
    }

    /// `accelerations_after_feedback_linearization` reuses the first phase
    /// only when it was computed at the same inputs: at the same state it
    /// gives the bits of a fresh evaluation, and at another state (or with
    /// other friction) it does not reuse the stale phase.
    #[test]
    fn the_first_phase_is_reused_only_at_the_same_inputs() {
        let params = RobotParams {
            links: 6,
            ..RobotParams::PAPER
        };
        let coulomb = Friction::Coulomb(CoulombFriction::DEFAULT);
        let ubar = [0.4, -0.2, 0.1, 0.3, -0.5];
        let u = [0.2, -0.1, 0.05, 0.3, -0.2];
        let fresh = |friction: &Friction, (theta, rate, v): &(Vec<f64>, Vec<f64>, (f64, f64))| {
            let mut ws = BandedWorkspace::new(6);
            let mut dd = vec![0.0; 6];
            let p = ws.accelerations(&params, friction, theta, rate, *v, &u, &mut dd);
            (dd, p)
        };
        let bits = |(dd, p): &(Vec<f64>, (f64, f64))| {
            let mut b: Vec<u64> = dd.iter().map(|x| x.to_bits()).collect();
            b.extend([p.0.to_bits(), p.1.to_bits()]);
            b
        };
        for (first, second, f1, f2) in [
            (0.0, 0.0, Friction::PAPER, Friction::PAPER),
            (0.0, 1.0, Friction::PAPER, Friction::PAPER),
            (0.0, 0.0, Friction::PAPER, coulomb),
            (2.0, 2.0, coulomb, coulomb),
        ] {
            let (a, b) = (state(first), state(second));
            let mut ws = BandedWorkspace::new(6);
            let mut torques = [0.0; 5];
            ws.feedback_linearizing_torques(&params, &f1, &a.0, &a.1, a.2, &ubar, &mut torques);
            let mut dd = vec![0.0; 6];
            let p = ws.accelerations_after_feedback_linearization(
                &params, &f2, &b.0, &b.1, b.2, &u, &mut dd,
            );
            assert_eq!(
                bits(&(dd, p)),
                bits(&fresh(&f2, &b)),
                "{first} {second} {f1:?} {f2:?}"
            );
        }
    }
}
