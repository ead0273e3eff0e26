use super::tableau::{A, C, DENSE, E};
use super::{OdeSystem, SolverError, SolverOptions, SolverStats, StepController};

/// PI controller constants (Hairer's `dopri5` defaults).
const SAFETY: f64 = 0.9;
const BETA: f64 = 0.04;
/// Smallest and largest ratio new step / old step.
const FAC_MIN: f64 = 0.2;
const FAC_MAX: f64 = 10.0;
/// Exponent of the error in the PI controller: 1/5 − 0.75 β.
const EXPO: f64 = 0.2 - 0.75 * BETA;

/// The Dormand–Prince 5(4) stepper. See the [module docs](super).
#[derive(Debug, Clone)]
pub struct DormandPrince {
    options: SolverOptions,
    stats: SolverStats,
    dim: usize,
    /// Time and state at the end of the last accepted step.
    t: f64,
    y: Vec<f64>,
    /// Time and state at the start of the last accepted step.
    t_old: f64,
    y_old: Vec<f64>,
    /// Stage derivatives; `k[0]` is f(t, y) at the current point once
    /// `derivative_valid` is set, `k[6]` that of the last step's end.
    k: [Vec<f64>; 7],
    /// Stage state and error scratch.
    y_stage: Vec<f64>,
    /// Coefficients of the continuous extension of the last step.
    dense: [Vec<f64>; 5],
    dense_valid: bool,
    derivative_valid: bool,
    /// Step to try next (s), positive.
    h: f64,
    /// Error of the last accepted step (PI controller memory).
    err_old: f64,
    last_rejected: bool,
}

impl DormandPrince {
    /// Creates a stepper at `(t0, y0)` for `system`. Evaluates nothing yet;
    /// the first call to [`step`](Self::step) or
    /// [`advance_to`](Self::advance_to) evaluates f(t0, y0) and chooses the
    /// initial step.
    pub fn new<S: OdeSystem + ?Sized>(
        system: &S,
        t0: f64,
        y0: &[f64],
        options: SolverOptions,
    ) -> Result<Self, SolverError> {
        validate_options(&options)?;
        let dim = system.dimension();
        assert_eq!(
            y0.len(),
            dim,
            "initial state length must equal the system dimension"
        );
        if !t0.is_finite() || y0.iter().any(|v| !v.is_finite()) {
            return Err(SolverError::NonFiniteState { time: t0 });
        }
        let zeros = || vec![0.0; dim];
        Ok(DormandPrince {
            options,
            stats: SolverStats::default(),
            dim,
            t: t0,
            y: y0.to_vec(),
            t_old: t0,
            y_old: y0.to_vec(),
            k: [
                zeros(),
                zeros(),
                zeros(),
                zeros(),
                zeros(),
                zeros(),
                zeros(),
            ],
            y_stage: zeros(),
            dense: [zeros(), zeros(), zeros(), zeros(), zeros()],
            dense_valid: false,
            derivative_valid: false,
            h: options.initial_step.unwrap_or(0.0),
            err_old: 1e-4,
            last_rejected: false,
        })
    }

    /// Current time (s).
    pub fn t(&self) -> f64 {
        self.t
    }

    /// Current state.
    pub fn y(&self) -> &[f64] {
        &self.y
    }

    /// Start of the last accepted step: [`interpolate`](Self::interpolate)
    /// is valid on `[t_previous(), t()]`.
    pub fn t_previous(&self) -> f64 {
        self.t_old
    }

    /// The step the controller will try next (s); 0 before the first step
    /// when the initial step is automatic.
    pub fn next_step_size(&self) -> f64 {
        self.h
    }

    /// Work counters so far.
    pub fn stats(&self) -> SolverStats {
        self.stats
    }

    /// The options in force.
    pub fn options(&self) -> &SolverOptions {
        &self.options
    }

    /// Replaces the tolerances and limits; the next step uses them.
    pub fn set_options(&mut self, options: SolverOptions) -> Result<(), SolverError> {
        validate_options(&options)?;
        self.options = options;
        if let Some(h_max) = options.max_step {
            self.h = self.h.min(h_max);
        }
        Ok(())
    }

    /// Declares that the system's right-hand side changed (new inputs,
    /// parameters or torques): the stored derivative at the current point is
    /// re-evaluated before the next step instead of being reused (FSAL).
    pub fn invalidate_derivative(&mut self) {
        self.derivative_valid = false;
    }

    /// Replaces the current state (e.g. a reset or an impulse) at the current
    /// time, keeping statistics and step size.
    pub fn set_state(&mut self, t: f64, y: &[f64]) -> Result<(), SolverError> {
        assert_eq!(
            y.len(),
            self.dim,
            "state length must equal the system dimension"
        );
        if !t.is_finite() || y.iter().any(|v| !v.is_finite()) {
            return Err(SolverError::NonFiniteState { time: t });
        }
        self.t = t;
        self.t_old = t;
        self.y.copy_from_slice(y);
        self.y_old.copy_from_slice(y);
        self.derivative_valid = false;
        self.dense_valid = false;
        Ok(())
    }

    /// Advances exactly to `t_end` (the last step is shortened to land on
    /// it), so that inputs may be changed there.
    pub fn advance_to<S: OdeSystem + ?Sized>(
        &mut self,
        system: &mut S,
        t_end: f64,
    ) -> Result<(), SolverError> {
        if t_end < self.t {
            return Err(SolverError::TimeInPast {
                time: self.t,
                requested: t_end,
            });
        }
        while self.t < t_end {
            self.step(system, Some(t_end))?;
        }
        Ok(())
    }

    /// Takes one accepted step (retrying rejected ones), never going past
    /// `t_limit` when given: the step is shortened to land on it exactly.
    /// Returns the new time.
    pub fn step<S: OdeSystem + ?Sized>(
        &mut self,
        system: &mut S,
        t_limit: Option<f64>,
    ) -> Result<f64, SolverError> {
        if let Some(limit) = t_limit {
            if limit < self.t {
                return Err(SolverError::TimeInPast {
                    time: self.t,
                    requested: limit,
                });
            }
            if limit == self.t {
                return Ok(self.t);
            }
        }
        if !self.derivative_valid {
            self.stats.rhs_evaluations += 1;
            system.rhs(self.t, &self.y, &mut self.k[0]);
            if self.k[0].iter().any(|v| !v.is_finite()) {
                return Err(SolverError::NonFiniteState { time: self.t });
            }
            self.derivative_valid = true;
        }
        if self.h <= 0.0 {
            self.h = self.initial_step(system, t_limit);
        }
        loop {
            if self.stats.accepted_steps + self.stats.rejected_steps >= self.options.max_steps {
                return Err(SolverError::StepBudgetExhausted {
                    time: self.t,
                    max_steps: self.options.max_steps,
                });
            }
            let min_step = 10.0 * (next_up(self.t.abs()) - self.t.abs());
            let mut h = self.h;
            if let Some(h_max) = self.options.max_step {
                h = h.min(h_max);
            }
            // Land on the limit; stretch by up to 1% rather than leave a
            // sliver of a step behind (Hairer).
            let mut lands_on_limit = false;
            if let Some(limit) = t_limit {
                if self.t + 1.01 * h >= limit {
                    h = limit - self.t;
                    lands_on_limit = true;
                }
            }
            if h < min_step && !lands_on_limit {
                return Err(SolverError::StepSizeTooSmall {
                    time: self.t,
                    step: h,
                });
            }

            let err = self.attempt(system, h);
            if err.is_finite() && err <= 1.0 {
                // Accept. PI controller for the next step.
                let mut h_new = match self.options.controller {
                    StepController::Pi => {
                        let fac = (err.powf(EXPO) / self.err_old.powf(BETA) / SAFETY)
                            .clamp(1.0 / FAC_MAX, 1.0 / FAC_MIN);
                        h / fac
                    }
                    StepController::Integral => {
                        let fac = if err == 0.0 {
                            FAC_MAX
                        } else {
                            (SAFETY * err.powf(-0.2)).min(FAC_MAX)
                        };
                        h * fac
                    }
                };
                if self.last_rejected {
                    h_new = h_new.min(h);
                }
                self.err_old = err.max(1e-4);
                self.last_rejected = false;
                self.stats.accepted_steps += 1;

                self.t_old = self.t;
                self.t = if lands_on_limit {
                    t_limit.unwrap_or(self.t + h)
                } else {
                    self.t + h
                };
                std::mem::swap(&mut self.y_old, &mut self.y);
                std::mem::swap(&mut self.y, &mut self.y_stage);
                // FSAL: k7 = f(t_new, y_new) becomes k1 of the next step.
                // The old k1 moves to slot 6 so the dense output of this step
                // can still be formed from (k1_old, k3..k6, k7) = (k[6], …, k[0]).
                self.k.swap(0, 6);
                self.dense_valid = false;
                self.h = h_new;
                if self.y.iter().any(|v| !v.is_finite()) {
                    return Err(SolverError::NonFiniteState { time: self.t });
                }
                return Ok(self.t);
            }
            // Reject.
            self.stats.rejected_steps += 1;
            self.last_rejected = true;
            if !err.is_finite() {
                // Overflow or NaN inside the stages: shrink hard; if the step
                // cannot shrink further the state itself is non-finite.
                self.h = h * FAC_MIN;
                if self.h < min_step {
                    return Err(SolverError::NonFiniteState { time: self.t });
                }
            } else {
                self.h = match self.options.controller {
                    StepController::Pi => h / (err.powf(EXPO) / SAFETY).min(1.0 / FAC_MIN),
                    StepController::Integral => h * (SAFETY * err.powf(-0.2)).max(FAC_MIN),
                };
            }
        }
    }

    /// One trial step of size `h` from `(t, y)` with `k[0] = f(t, y)`.
    /// Leaves the candidate state in `y_stage`, f at it in `k[6]`, and
    /// returns the scaled RMS error norm.
    fn attempt<S: OdeSystem + ?Sized>(&mut self, system: &mut S, h: f64) -> f64 {
        let t = self.t;
        for stage in 1..7 {
            let row = &A[stage];
            let (done, rest) = self.k.split_at_mut(stage);
            for i in 0..self.dim {
                let mut acc = 0.0;
                for (j, kj) in done.iter().enumerate() {
                    acc += row[j] * kj[i];
                }
                self.y_stage[i] = self.y[i] + h * acc;
            }
            // Stage 7 evaluates at t + h exactly (c7 = 1).
            let t_stage = if stage == 6 { t + h } else { t + C[stage] * h };
            system.rhs(t_stage, &self.y_stage, &mut rest[0]);
        }
        self.stats.rhs_evaluations += 6;
        // y_stage now holds the 5th-order solution (row 7 of A is b).
        let rtol = self.options.rtol;
        let atol = self.options.atol;
        let mut sum = 0.0;
        for i in 0..self.dim {
            let mut e = 0.0;
            for (j, kj) in self.k.iter().enumerate() {
                e += E[j] * kj[i];
            }
            let scale = atol + rtol * self.y[i].abs().max(self.y_stage[i].abs());
            let r = h * e / scale;
            sum += r * r;
        }
        (sum / self.dim as f64).sqrt()
    }

    /// Hairer's initial step selection with RMS norms (as SciPy does).
    /// Uses one extra right-hand-side evaluation.
    fn initial_step<S: OdeSystem + ?Sized>(&mut self, system: &mut S, t_limit: Option<f64>) -> f64 {
        let rtol = self.options.rtol;
        let atol = self.options.atol;
        let n = self.dim as f64;
        let (mut d0, mut d1) = (0.0, 0.0);
        for i in 0..self.dim {
            let sk = atol + rtol * self.y[i].abs();
            d0 += (self.y[i] / sk).powi(2);
            d1 += (self.k[0][i] / sk).powi(2);
        }
        let (d0, d1) = ((d0 / n).sqrt(), (d1 / n).sqrt());
        let mut h0 = if d0 < 1e-5 || d1 < 1e-5 {
            1e-6
        } else {
            0.01 * d0 / d1
        };
        if let Some(h_max) = self.options.max_step {
            h0 = h0.min(h_max);
        }
        if let Some(limit) = t_limit {
            h0 = h0.min(limit - self.t);
        }
        for i in 0..self.dim {
            self.y_stage[i] = self.y[i] + h0 * self.k[0][i];
        }
        system.rhs(self.t + h0, &self.y_stage, &mut self.k[1]);
        self.stats.rhs_evaluations += 1;
        let mut d2 = 0.0;
        for i in 0..self.dim {
            let sk = atol + rtol * self.y[i].abs();
            d2 += ((self.k[1][i] - self.k[0][i]) / sk).powi(2);
        }
        let d2 = (d2 / n).sqrt() / h0;
        let h1 = if d1 <= 1e-15 && d2 <= 1e-15 {
            (h0 * 1e-3).max(1e-6)
        } else {
            (0.01 / d1.max(d2)).powf(1.0 / 5.0)
        };
        let mut h = (100.0 * h0).min(h1);
        if let Some(h_max) = self.options.max_step {
            h = h.min(h_max);
        }
        if !(h.is_finite() && h > 0.0) {
            h = 1e-6;
        }
        h
    }

    /// Writes the continuous extension of the last accepted step at time
    /// `t` ∈ [`t_previous()`](Self::t_previous), [`t()`](Self::t)] into `out`
    /// (fourth order; exact at both ends). Times outside are extrapolated,
    /// which is rarely what you want.
    pub fn interpolate(&mut self, t: f64, out: &mut [f64]) {
        assert_eq!(
            out.len(),
            self.dim,
            "output length must equal the system dimension"
        );
        if t == self.t {
            out.copy_from_slice(&self.y);
            return;
        }
        if t == self.t_old {
            out.copy_from_slice(&self.y_old);
            return;
        }
        self.build_dense();
        let h = self.t - self.t_old;
        let theta = (t - self.t_old) / h;
        let theta1 = 1.0 - theta;
        let [r1, r2, r3, r4, r5] = &self.dense;
        for i in 0..self.dim {
            out[i] = r1[i] + theta * (r2[i] + theta1 * (r3[i] + theta * (r4[i] + theta1 * r5[i])));
        }
    }

    /// Forms the dense-output coefficients of the last step once.
    fn build_dense(&mut self) {
        if self.dense_valid {
            return;
        }
        let h = self.t - self.t_old;
        // After the swap in `step`: k[6] = f at the step's start, k[0] = f at
        // its end, k[2..6] the inner stages.
        let k_start = &self.k[6];
        let k_end = &self.k[0];
        let [r1, r2, r3, r4, r5] = &mut self.dense;
        for i in 0..self.dim {
            let dy = self.y[i] - self.y_old[i];
            let bspl = h * k_start[i] - dy;
            r1[i] = self.y_old[i];
            r2[i] = dy;
            r3[i] = bspl;
            r4[i] = dy - h * k_end[i] - bspl;
            r5[i] = h
                * (DENSE[0] * k_start[i]
                    + DENSE[2] * self.k[2][i]
                    + DENSE[3] * self.k[3][i]
                    + DENSE[4] * self.k[4][i]
                    + DENSE[5] * self.k[5][i]
                    + DENSE[6] * k_end[i]);
        }
        self.dense_valid = true;
    }
}

fn validate_options(options: &SolverOptions) -> Result<(), SolverError> {
    if !(options.rtol.is_finite() && options.rtol > 0.0) {
        return Err(SolverError::InvalidOptions("rtol must be finite and > 0"));
    }
    if !(options.atol.is_finite() && options.atol > 0.0) {
        return Err(SolverError::InvalidOptions("atol must be finite and > 0"));
    }
    if let Some(h) = options.max_step {
        if !(h.is_finite() && h > 0.0) {
            return Err(SolverError::InvalidOptions(
                "max_step must be finite and > 0",
            ));
        }
    }
    if let Some(h) = options.initial_step {
        if !(h.is_finite() && h > 0.0) {
            return Err(SolverError::InvalidOptions(
                "initial_step must be finite and > 0",
            ));
        }
    }
    if options.max_steps == 0 {
        return Err(SolverError::InvalidOptions("max_steps must be ≥ 1"));
    }
    Ok(())
}

/// The next representable f64 above a non-negative finite `x`.
fn next_up(x: f64) -> f64 {
    if x == 0.0 {
        f64::from_bits(1)
    } else {
        f64::from_bits(x.to_bits() + 1)
    }
}
