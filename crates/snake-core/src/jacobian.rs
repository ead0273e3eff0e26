//! The analytic Jacobian of the snake model (docs/model.md, "Analytic
//! Jacobian"), for the stiff integrator: ∂f/∂y and ∂f/∂t of the state
//! derivative f = (θ̇, ṗ, θ̈, p̈) of [`crate::SnakeModel`], through
//! [`crate::integrate::OdeSystem::jacobian`].
//!
//! Derived from the reduced equations M(θ)θ̈ = r and n·m·p̈ = Σ f_i, with
//! r_i = (Dᵀu)_i − c_θ J θ̇_i + l (sin θ_i (K f_x)_i − cos θ_i (K f_y)_i)
//! − ml² (sin θ_i (V Cθ̇²)_i − cos θ_i (V Sθ̇²)_i):
//!
//! * ∂θ̈/∂v = M⁻¹ (∂r/∂v − (∂M/∂v) θ̈), where only the angles move M
//!   (∂M/∂θ_k has only row and column k) and θ̈ is the derivative the
//!   integrator has already evaluated; p̈ directly from the friction
//!   forces;
//! * the friction forces through the link velocities
//!   Ẋ = l KᵀSθ̇ + e ṗx, Ẏ = −l KᵀCθ̇ + e ṗy and each link's angle, with
//!   the per-link derivatives of [`crate::friction::Friction::force_derivative`];
//!   the products K diag(g) Kᵀ of the four velocity derivatives g give
//!   every θ and θ̇ column at once;
//! * the torques u through the controller's constant gains
//!   ([`crate::Controller::command_derivative`]) on φ = Dθ, φ̇ = Dθ̇ and the
//!   references, zero where a torque limit binds; the guidance's joint
//!   offset φ0(θ̄, px, py) by central differences of the guidance law
//!   alone (three scalar inputs, six evaluations of a few operations);
//! * ∂f/∂t through the references φ_ref(t), φ̇_ref(t) only.
//!
//! The banded formulation computes the same accelerations, so the same
//! Jacobian serves it (a test checks both against central differences of
//! the right-hand side). The cost is O(n³) (the four n×n products, the
//! Cholesky factorisation of M and 2n + 2 solves), against the O(n²) of
//! the 2n + 3 right-hand-side evaluations of the finite differences in the
//! banded form; it is used up to [`ANALYTIC_JACOBIAN_MAX_LINKS`] links.
//! [`crate::Controller::FeedbackLinearizing`] is not covered (its torques
//! depend on the whole model through M⁻¹): the integrator then uses
//! finite differences.

use nalgebra::DMatrix;

use crate::control::{CommandDerivative, Controller};
use crate::dynamics::cholesky_factor_lower;
use crate::friction::{ForceDerivative, Friction};
use crate::gait::{GaitForm, Serpenoid};
use crate::guidance::Guidance;
use crate::robot::Robot;

/// Largest number of links for which the model provides its analytic
/// Jacobian; above it [`crate::integrate::OdeSystem::jacobian`] declines
/// and the stiff integrator takes finite differences. Measured with
/// `cargo bench --bench stiff -- links 3` (the Jacobian alone, analytic
/// against 2n + 3 banded right-hand sides, quiet machine, 2026-12-18):
/// 1.2 against 2.5 µs at n = 5, 4.0 against 7.3 at 10, 20.8 against 25.8
/// at 20, 62 against 55 at 30, 142 against 98 at 40; the whole 10-s run
/// with the analytic Jacobian is faster up to 20 links (10.0 against
/// 11.0 ms) and slower from 30 (24.4 against 21.7 ms): the O(n³) analytic
/// cost overtakes the O(n²) differences between 20 and 30 links.
pub const ANALYTIC_JACOBIAN_MAX_LINKS: usize = 25;

/// What the torque law of the model is at the point of the Jacobian.
#[derive(Debug, Clone, Copy)]
pub(crate) struct TorqueLaw<'a> {
    /// The joint controller.
    pub controller: &'a Controller,
    /// The gait in force (with the guidance's offset, if on).
    pub gait: &'a Serpenoid,
    /// The guidance, if on.
    pub guidance: Option<&'a Guidance>,
    /// The torque limit (N·m), if any.
    pub torque_limit: Option<f64>,
    /// The torques u at the point (after the limit), n − 1 (N·m); read
    /// only with a torque limit.
    pub torques: &'a [f64],
}

/// Preallocated work space of the analytic Jacobian, made with the model
/// (nothing is allocated when it is evaluated).
#[derive(Debug, Clone)]
pub struct JacobianWorkspace {
    inner: Option<Box<Inner>>,
}

#[derive(Debug, Clone)]
struct Inner {
    /// A copy of the robot with its dense matrices K, Kᵀ, V built (the
    /// model's own robot builds them only in the reduced form).
    robot: Robot,
    sin: Vec<f64>,
    cos: Vec<f64>,
    link_vx: Vec<f64>,
    link_vy: Vec<f64>,
    /// Per-link friction force and derivatives.
    force: Vec<ForceDerivative>,
    /// K f_x, K f_y.
    k_fx: Vec<f64>,
    k_fy: Vec<f64>,
    /// K g for g = ∂f_x/∂ẋ, ∂f_x/∂ẏ, ∂f_y/∂ẋ, ∂f_y/∂ẏ (per link).
    k_g: [Vec<f64>; 4],
    /// K diag(g) Kᵀ for the same four g (symmetric, both triangles; n×n
    /// by columns).
    q: [Vec<f64>; 4],
    /// V Cθ̇², V Sθ̇².
    v_cos_rate_sq: Vec<f64>,
    v_sin_rate_sq: Vec<f64>,
    /// M(θ), then its Cholesky factor L (lower triangle).
    mass: DMatrix<f64>,
    /// L⁻¹ (lower triangle), then M⁻¹ = L⁻ᵀL⁻¹ (n×n by columns): one
    /// matrix-vector product per column instead of two triangular solves.
    l_inv: Vec<f64>,
    m_inv: Vec<f64>,
    /// One column of ∂r/∂y before M⁻¹ (two: θ_k and θ̇_k).
    column: Vec<f64>,
    column_rate: Vec<f64>,
    /// Joint-sized buffers: references, their rates and accelerations,
    /// the torque-limit mask (1 where the torque is free, 0 where the limit
    /// binds), and one torque derivative ∂u/∂y_j.
    phi_ref: Vec<f64>,
    phi_ref_rate: Vec<f64>,
    phi_ref_acceleration: Vec<f64>,
    free: Vec<f64>,
    du: Vec<f64>,
    /// Dᵀ·free and the diagonal of Dᵀ diag(free) D (n each).
    dt_free: Vec<f64>,
    dtd_diag: Vec<f64>,
}

impl JacobianWorkspace {
    /// The work space for `robot` (allocates its dense matrices in a copy
    /// of it), or an empty one above [`ANALYTIC_JACOBIAN_MAX_LINKS`] links.
    pub fn new(robot: &Robot) -> JacobianWorkspace {
        let n = robot.links();
        if n > ANALYTIC_JACOBIAN_MAX_LINKS {
            return JacobianWorkspace { inner: None };
        }
        let robot = robot.clone();
        robot.build_dense_matrices();
        let v = || vec![0.0; n];
        let j = || vec![0.0; n - 1];
        let sq = || vec![0.0; n * n];
        JacobianWorkspace {
            inner: Some(Box::new(Inner {
                robot,
                sin: v(),
                cos: v(),
                link_vx: v(),
                link_vy: v(),
                force: vec![ForceDerivative::default(); n],
                k_fx: v(),
                k_fy: v(),
                k_g: [v(), v(), v(), v()],
                q: [sq(), sq(), sq(), sq()],
                v_cos_rate_sq: v(),
                v_sin_rate_sq: v(),
                mass: DMatrix::zeros(n, n),
                l_inv: sq(),
                m_inv: sq(),
                column: v(),
                column_rate: v(),
                phi_ref: j(),
                phi_ref_rate: j(),
                phi_ref_acceleration: j(),
                free: j(),
                du: j(),
                dt_free: v(),
                dtd_diag: v(),
            })),
        }
    }

    /// Whether the analytic Jacobian is available for this robot's size.
    pub fn is_available(&self) -> bool {
        self.inner.is_some()
    }

    /// Fills the Jacobian as [`crate::integrate::OdeSystem::jacobian`]
    /// describes (the last `rows` rows by columns, and ∂f/∂t) at (t, y),
    /// `dydt` = f(t, y); false (nothing written) when the torque law is
    /// not covered, the robot is too long or the sizes do not fit.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn evaluate(
        &mut self,
        friction: &Friction,
        law: TorqueLaw<'_>,
        t: f64,
        y: &[f64],
        dydt: &[f64],
        rows: usize,
        jacobian: &mut [f64],
        dfdt: &mut [f64],
    ) -> bool {
        let Some(ws) = self.inner.as_deref_mut() else {
            return false;
        };
        let Some(gains) = law.controller.command_derivative() else {
            return false;
        };
        let n = ws.sin.len();
        let m = n + 2;
        let dim = 2 * m;
        if y.len() != dim
            || dydt.len() != dim
            || dfdt.len() != dim
            || !(rows == m || rows == dim)
            || jacobian.len() != dim * rows
            || law.torques.len() != n - 1
        {
            return false;
        }
        ws.fill(friction, law, gains, t, y, dydt, rows, jacobian, dfdt);
        true
    }
}

impl Inner {
    /// The work of [`JacobianWorkspace::evaluate`], sizes checked.
    #[allow(clippy::too_many_arguments)]
    fn fill(
        &mut self,
        friction: &Friction,
        law: TorqueLaw<'_>,
        gains: CommandDerivative,
        t: f64,
        y: &[f64],
        dydt: &[f64],
        rows: usize,
        jacobian: &mut [f64],
        dfdt: &mut [f64],
    ) {
        let n = self.sin.len();
        let m = n + 2;
        let dim = 2 * m;
        let p = *self.robot.params();
        let (l, mass, inertia) = (p.half_length, p.mass, p.inertia);
        let ml2 = mass * l * l;
        let inv_total_mass = 1.0 / (n as f64 * mass);
        let theta = &y[..n];
        let rate = &y[m..m + n];
        let accel = &dydt[m..m + n];
        let c_theta = friction.link_torque_coefficient();

        // Per-link terms: sines, link velocities, friction and derivatives.
        for i in 0..n {
            let (s, c) = theta[i].sin_cos();
            self.sin[i] = s;
            self.cos[i] = c;
        }
        // Link velocities Ẋ = l KᵀSθ̇ + e ṗx, Ẏ = −l KᵀCθ̇ + e ṗy, with the
        // sines at hand (column b of Kᵀ is contiguous).
        let kt = self.robot.k_transpose().as_slice();
        self.link_vx.fill(y[m + n]);
        self.link_vy.fill(y[m + n + 1]);
        for b in 0..n {
            let (sw, cw) = (l * self.sin[b] * rate[b], l * self.cos[b] * rate[b]);
            let kt_b = &kt[b * n..(b + 1) * n];
            for a in 0..n {
                self.link_vx[a] += kt_b[a] * sw;
                self.link_vy[a] -= kt_b[a] * cw;
            }
        }
        let (mut sum_xx, mut sum_xy, mut sum_yx, mut sum_yy) = (0.0, 0.0, 0.0, 0.0);
        for i in 0..n {
            let d = friction.force_derivative(
                mass,
                self.sin[i],
                self.cos[i],
                self.link_vx[i],
                self.link_vy[i],
            );
            sum_xx += d.fx_vx;
            sum_xy += d.fx_vy;
            sum_yx += d.fy_vx;
            sum_yy += d.fy_vy;
            self.force[i] = d;
        }

        // The products with K (rows of K are the columns of Kᵀ, contiguous)
        // and V, and M(θ).
        // V by columns (symmetric: V_ik = v[k·n + i] = v[i·n + k]).
        let v = self.robot.v().as_slice();
        let k_row = |i: usize| &kt[i * n..(i + 1) * n];
        for i in 0..n {
            let ki = k_row(i);
            let (mut fx, mut fy) = (0.0, 0.0);
            let mut g = [0.0; 4];
            for (d, &kia) in self.force.iter().zip(ki) {
                fx += kia * d.fx;
                fy += kia * d.fy;
                g[0] += kia * d.fx_vx;
                g[1] += kia * d.fx_vy;
                g[2] += kia * d.fy_vx;
                g[3] += kia * d.fy_vy;
            }
            self.k_fx[i] = fx;
            self.k_fy[i] = fy;
            for (kg, g) in self.k_g.iter_mut().zip(g) {
                kg[i] = g;
            }
            for k in 0..=i {
                let kk = k_row(k);
                let mut q = [0.0; 4];
                for (d, (&kia, &kka)) in self.force.iter().zip(ki.iter().zip(kk)) {
                    let w = kia * kka;
                    q[0] += w * d.fx_vx;
                    q[1] += w * d.fx_vy;
                    q[2] += w * d.fy_vx;
                    q[3] += w * d.fy_vy;
                }
                for (qm, q) in self.q.iter_mut().zip(q) {
                    qm[k * n + i] = q;
                    qm[i * n + k] = q;
                }
            }
            let (mut vc, mut vs) = (0.0, 0.0);
            for b in 0..n {
                let w2 = rate[b] * rate[b];
                vc += v[b * n + i] * self.cos[b] * w2;
                vs += v[b * n + i] * self.sin[b] * w2;
            }
            self.v_cos_rate_sq[i] = vc;
            self.v_sin_rate_sq[i] = vs;
        }
        for col in 0..n {
            for row in col..n {
                let cos_diff = self.cos[row] * self.cos[col] + self.sin[row] * self.sin[col];
                self.mass[(row, col)] = ml2 * v[col * n + row] * cos_diff;
            }
            self.mass[(col, col)] += inertia;
        }
        cholesky_factor_lower(&mut self.mass);
        inverse_from_cholesky(
            self.mass.as_slice(),
            n,
            &mut self.column,
            &mut self.l_inv,
            &mut self.m_inv,
        );

        // The torque law: which torques are free of the limit, the
        // references' time derivatives, and the guidance's gradient.
        let joints = n - 1;
        for q in 0..joints {
            self.free[q] = match law.torque_limit {
                Some(limit) if law.torques[q].abs() >= limit => 0.0,
                _ => 1.0,
            };
        }
        // Dᵀ·free (n) and the diagonal of Dᵀ diag(free) D (n).
        for i in 0..n {
            let (this, before) = (
                if i < joints { self.free[i] } else { 0.0 },
                if i > 0 { self.free[i - 1] } else { 0.0 },
            );
            self.dt_free[i] = this - before;
            self.dtd_diag[i] = this + before;
        }
        law.gait.joint_references_with_acceleration(
            t,
            &mut self.phi_ref,
            &mut self.phi_ref_rate,
            &mut self.phi_ref_acceleration,
        );
        // ∂φ_ref,i/∂φ0: 1 in the joint form (the offset is added to each
        // joint), 0 in the link form (it cancels).
        let offset_gain = match law.gait.form {
            GaitForm::Joints => gains.phi_ref,
            GaitForm::Links => 0.0,
        };
        let (g_heading, g_px, g_py) = match law.guidance {
            Some(guidance) if offset_gain != 0.0 => {
                let heading = theta.iter().sum::<f64>() / n as f64;
                let (dh, dx, dy) = offset_gradient(guidance, heading, y[n], y[n + 1]);
                (
                    offset_gain * dh / n as f64,
                    offset_gain * dx,
                    offset_gain * dy,
                )
            }
            _ => (0.0, 0.0, 0.0),
        };

        // Column j of the Jacobian; rows [off, off + n) are θ̈, then p̈.
        let off = rows - m;
        if off > 0 {
            // The position rows: d(θ̇, ṗ)/dy is the identity on v.
            for j in 0..dim {
                let col = &mut jacobian[j * rows..j * rows + m];
                col.fill(0.0);
                if j >= m {
                    col[j - m] = 1.0;
                }
            }
        }
        // The tridiagonal Dᵀ diag(free) D (times a gain) added to column k.
        let band = |acc: &mut [f64], k: usize, gain: f64, diag: &[f64], free: &[f64]| {
            acc[k] += gain * diag[k];
            if k > 0 {
                acc[k - 1] -= gain * free[k - 1];
            }
            if k + 1 < n {
                acc[k + 1] -= gain * free[k];
            }
        };
        let (s, c) = (&self.sin[..n], &self.cos[..n]);
        let accel = &accel[..n];
        let k_matrix = self.robot.k().as_slice();
        let [kgxx, kgxy, kgyx, kgyy] = &self.k_g;
        let l2 = l * l;
        // Columns θ_k and θ̇_k together: they share
        // A_ik = s_i Qxx_ik − c_i Qyx_ik and B_ik = s_i Qxy_ik − c_i Qyy_ik.
        for k in 0..n {
            let (at, aw) = (&mut self.column, &mut self.column_rate);
            // Dᵀ ∂u/∂θ_k (with the guidance's Dᵀ·free·∂φ0/∂θ_k) and Dᵀ ∂u/∂θ̇_k.
            for i in 0..n {
                at[i] = g_heading * self.dt_free[i];
            }
            aw.fill(0.0);
            band(at, k, gains.phi, &self.dtd_diag, &self.free);
            band(aw, k, gains.phi_rate, &self.dtd_diag, &self.free);
            let (sk, ck, wk) = (s[k], c[k], rate[k]);
            let dk = self.force[k];
            let [qxx, qxy, qyx, qyy] = &self.q;
            let (qxx, qxy) = (column(qxx, k, n), column(qxy, k, n));
            let (qyx, qyy) = (column(qyx, k, n), column(qyy, k, n));
            // Column k of V and of K (K_ik, i = 0 … n − 1).
            let (vk, kk) = (column(v, k, n), column(k_matrix, k, n));
            let (at, aw) = (&mut at[..n], &mut aw[..n]);
            let mut diag_mass = 0.0;
            for i in 0..n {
                let cos_diff = c[i] * ck + s[i] * sk;
                let sin_diff = s[i] * ck - c[i] * sk;
                let a_ik = s[i] * qxx[i] - c[i] * qyx[i];
                let b_ik = s[i] * qxy[i] - c[i] * qyy[i];
                let kik = kk[i];
                let vik = vk[i];
                at[i] += l2 * wk * (ck * a_ik + sk * b_ik)
                    + l * kik * (s[i] * dk.fx_theta - c[i] * dk.fy_theta)
                    + ml2 * vik * (wk * wk * cos_diff - sin_diff * accel[k]);
                aw[i] += l2 * (sk * a_ik - ck * b_ik) - 2.0 * ml2 * wk * vik * sin_diff;
                // ∂M/∂θ_k's row k: ml² V_ki sin(θ_k − θ_i) θ̈_i.
                diag_mass -= vik * sin_diff * accel[i];
            }
            at[k] += l * (ck * self.k_fx[k] + sk * self.k_fy[k])
                - ml2 * (ck * self.v_cos_rate_sq[k] + sk * self.v_sin_rate_sq[k])
                + ml2 * diag_mass;
            aw[k] -= c_theta * inertia;
            let col = &mut jacobian[k * rows + off..(k + 1) * rows];
            mat_vec(&self.m_inv, at, &mut col[..n]);
            col[n] = (l * wk * (ck * kgxx[k] + sk * kgxy[k]) + dk.fx_theta) * inv_total_mass;
            col[n + 1] = (l * wk * (ck * kgyx[k] + sk * kgyy[k]) + dk.fy_theta) * inv_total_mass;
            let col = &mut jacobian[(m + k) * rows + off..(m + k + 1) * rows];
            mat_vec(&self.m_inv, aw, &mut col[..n]);
            col[n] = l * (sk * kgxx[k] - ck * kgxy[k]) * inv_total_mass;
            col[n + 1] = l * (sk * kgyx[k] - ck * kgyy[k]) * inv_total_mass;
        }
        // Columns px, py: the torques only (through the guidance).
        for (j, g) in [(n, g_px), (n + 1, g_py)] {
            let col = &mut jacobian[j * rows + off..(j + 1) * rows];
            if g == 0.0 {
                col.fill(0.0);
            } else {
                let at = &mut self.column;
                for i in 0..n {
                    at[i] = g * self.dt_free[i];
                }
                mat_vec(&self.m_inv, at, &mut col[..n]);
                col[n] = 0.0;
                col[n + 1] = 0.0;
            }
        }
        // Columns ṗx (g = ∂f/∂ẋ) and ṗy (∂f/∂ẏ).
        for (j, kgx, kgy, sx, sy) in [
            (m + n, kgxx, kgyx, sum_xx, sum_yx),
            (m + n + 1, kgxy, kgyy, sum_xy, sum_yy),
        ] {
            let at = &mut self.column;
            for i in 0..n {
                at[i] = l * (s[i] * kgx[i] - c[i] * kgy[i]);
            }
            let col = &mut jacobian[j * rows + off..(j + 1) * rows];
            mat_vec(&self.m_inv, at, &mut col[..n]);
            col[n] = sx * inv_total_mass;
            col[n + 1] = sy * inv_total_mass;
        }

        // ∂f/∂t = (0, 0, M⁻¹ Dᵀ ∂u/∂t, 0): the references only.
        for q in 0..joints {
            self.du[q] = self.free[q]
                * (gains.phi_ref * self.phi_ref_rate[q]
                    + gains.phi_ref_rate * self.phi_ref_acceleration[q]);
        }
        dfdt.fill(0.0);
        let acc = &mut self.column;
        for i in 0..n {
            acc[i] = if i < joints { self.du[i] } else { 0.0 }
                - if i > 0 { self.du[i - 1] } else { 0.0 };
        }
        mat_vec(&self.m_inv, acc, &mut dfdt[m..m + n]);
    }
}

/// ∂φ0/∂(θ̄, px, py) of the guidance's joint offset at (θ̄, px, py), by
/// central differences of the guidance law alone (increments 1e-6 rad and
/// 1e-6·max(1, |p|) m: truncation ~1e-12, rounding ~1e-10 relative).
/// Where the offset saturates at ±φ0_max the law is flat and the
/// difference zero (within an increment of the corner).
fn offset_gradient(guidance: &Guidance, heading: f64, px: f64, py: f64) -> (f64, f64, f64) {
    let offset = |h: f64, x: f64, y: f64| guidance.evaluate(h, x, y).offset;
    let central = |x: f64, f: &dyn Fn(f64) -> f64| {
        let d = 1e-6 * x.abs().max(1.0);
        let (lo, hi) = (x - d, x + d);
        (f(hi) - f(lo)) / (hi - lo)
    };
    (
        central(heading, &|h| offset(h, px, py)),
        central(px, &|x| offset(heading, x, py)),
        central(py, &|y| offset(heading, px, y)),
    )
}

/// M⁻¹ = L⁻ᵀL⁻¹ from the Cholesky factor L (the lower triangle of the
/// n×n `factor`, by columns, from [`cholesky_factor_lower`]): L⁻¹ by
/// forward substitution into `l_inv`, then the symmetric product into
/// `m_inv` (both n×n by columns), with 1/L_ii in `inv_diag`. n³/3 + n³/6
/// multiplications.
fn inverse_from_cholesky(
    factor: &[f64],
    n: usize,
    inv_diag: &mut [f64],
    l_inv: &mut [f64],
    m_inv: &mut [f64],
) {
    // Column j of X = L⁻¹: X_jj = 1/L_jj, X_ij = −(Σ_{j≤k<i} L_ik X_kj)/L_ii.
    // (Only the lower triangle of X is written and read.)
    for i in 0..n {
        inv_diag[i] = 1.0 / factor[i * n + i];
    }
    for j in 0..n {
        let x = &mut l_inv[j * n..(j + 1) * n];
        x[j] = inv_diag[j];
        for i in j + 1..n {
            let mut sum = 0.0;
            for k in j..i {
                sum += factor[k * n + i] * x[k];
            }
            x[i] = -sum * inv_diag[i];
        }
    }
    // (M⁻¹)_ij = Σ_{k ≥ max(i, j)} X_ki X_kj.
    for j in 0..n {
        let xj = &l_inv[j * n..(j + 1) * n];
        for i in j..n {
            let xi = &l_inv[i * n..(i + 1) * n];
            let mut sum = 0.0;
            for k in i..n {
                sum += xi[k] * xj[k];
            }
            m_inv[j * n + i] = sum;
            m_inv[i * n + j] = sum;
        }
    }
}

/// out = A x for the symmetric n×n `a` (row i = column i, contiguous):
/// n independent dot products.
#[inline]
fn mat_vec(a: &[f64], x: &[f64], out: &mut [f64]) {
    let n = x.len();
    for (o, row) in out.iter_mut().zip(a.chunks_exact(n)) {
        *o = row.iter().zip(x).map(|(r, x)| r * x).sum();
    }
}

/// Column `k` of the n×n matrix `a` stored by columns.
#[inline]
fn column(a: &[f64], k: usize, n: usize) -> &[f64] {
    &a[k * n..(k + 1) * n]
}
