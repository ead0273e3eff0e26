//! `solver.method = "auto"`: Dormand–Prince with Hairer's stiffness test,
//! handing the run to Rodas5P while it is stiff. See [`AutoSwitch`].

use super::{
    check_stop_time, DormandPrince, Method, OdeSystem, Rosenbrock, SolverError, SolverOptions,
    SolverStats, StepOutcome, Stepper, Stiffness, StiffnessDetector, AUTO_H_LAMBDA, NONSTIFF_STEPS,
};

/// While on Rodas5P and not suspecting the end of stiffness, h·ρ(J) is
/// estimated every `CHECK_EVERY`-th step only: its ten power iterations
/// (about 0.5 µs for the 5-link snake, 7 % of a step) then cost a
/// quarter, and the switch back comes at most three steps later.
const CHECK_EVERY: u32 = 4;

/// The shortest stay on a method, in accepted steps, before the run may
/// switch again (the dwell), before any back-off: see [`AutoSwitch`].
pub const AUTO_MIN_DWELL_STEPS: u64 = 16;

/// A stay longer than this many dwells is not thrashing: it resets the
/// back-off of the dwell.
const DWELL_RESET_FACTOR: u64 = 8;

/// Largest doubling of the dwell (2^20 · 16 steps: beyond any run).
const MAX_BACKOFF: u32 = 20;

/// Largest state dimension for which `"auto"` hands a stiff run to
/// Rodas5P; above it the run stays on Dormand–Prince. A Rodas5P step
/// costs a Jacobian of one right-hand-side evaluation per column and an
/// LU of the (reduced) iteration matrix, O(d²) and O(d³) work for
/// dimension d, where a Dormand–Prince step costs six evaluations, and
/// on the snake Dormand–Prince's stability-bound step does not shrink as
/// links are added, so the stiff method's advantage falls with the size.
/// Measured on the paper scenario with n links (d = 2n + 4; `cargo bench
/// --bench stiff -- links`, 10 s at rtol 1e-3, see docs/performance.md):
/// Rodas5P 1.45× faster at n = 5, 1.29× at 6, 1.07× at 7, 1.02× at 8,
/// 0.85× at 10, 0.54× at 20, 0.31× at 40 (its step 8.6 µs at d = 14,
/// 206 µs at d = 84). The limit is d = 18 (n = 7), the last size where it
/// clearly pays on the paper's gains; stiffer runs gain more, and
/// `solver.method = "stiff"` remains available for them at any size.
pub const AUTO_MAX_STIFF_DIMENSION: usize = 18;

/// Dormand–Prince and Rodas5P behind one stepper, switching between them
/// by the rule of [`StiffnessDetector`]:
///
/// * it starts on Dormand–Prince with Hairer's stiffness test on
///   ([`DormandPrince::set_stiffness_tracking`]); every accepted step's
///   h·λ estimate goes to a detector with threshold [`AUTO_H_LAMBDA`];
///   when it reports [`Stiffness::Stiff`] ([`STIFF_STEPS`](super::STIFF_STEPS)
///   steps at the stability boundary) the run moves to Rodas5P;
/// * systems of dimension above [`AUTO_MAX_STIFF_DIMENSION`] stay on
///   Dormand–Prince (the stiff step's cost grows as the square and cube
///   of the dimension);
/// * on Rodas5P, after every fourth accepted step (every step once one
///   was below the threshold), h·ρ(J) for the next step
///   ([`Rosenbrock::stiffness_ratio`]) is compared with the same
///   threshold; after [`NONSTIFF_STEPS`] consecutive steps below it
///   (Dormand–Prince would be stable at the step accuracy allows) the run
///   moves back;
/// * hysteresis by dwell: after a switch, the run stays on the new method
///   for at least a dwell of accepted steps, [`AUTO_MIN_DWELL_STEPS`] at
///   first, doubled at every switch that follows a short stay (at most
///   8 dwells) and reset to the minimum after a long one. A run whose
///   stiffness comes and goes faster than the test can profit from (the
///   snake on Coulomb ground, where the smoothed friction stiffens the
///   system for part of every gait cycle) thus switches O(log N) times in
///   N steps instead of every few steps: 99 times in 20 s at rtol 1e-6
///   before, 9 with the dwell (docs/model.md, "Stiffness switching", has
///   the measurements);
/// * the test is tolerance-aware by construction: both h·λ on
///   Dormand–Prince and h·ρ(J) on Rodas5P are taken at the step the
///   tolerance allows, so at a tight tolerance, where Dormand–Prince's
///   accuracy-bound step is inside its stability region, it does not
///   fire;
/// * a switch happens at the start of the next [`step`](Stepper::step), at
///   the current point, so the dense output always belongs to the method
///   that took the last step ([`interpolate`](Stepper::interpolate) is
///   valid on it); the new method starts from the old one's next step
///   size, with a fresh controller memory (and, for Rodas5P, a fresh
///   Jacobian);
/// * [`stats`](Stepper::stats) are those of both methods summed, with
///   [`SolverStats::method_switches`] and [`SolverStats::stiff_time`] (s
///   on Rodas5P); the step budget [`SolverOptions::max_steps`] holds for
///   both together.
///
/// Both steppers are built up front: nothing is allocated per step or at
/// a switch.
#[derive(Debug, Clone)]
pub struct AutoSwitch {
    explicit: DormandPrince,
    stiff: Rosenbrock,
    options: SolverOptions,
    /// Which method took the last step.
    on_stiff: bool,
    /// Switch to the other method before the next step.
    pending: bool,
    detector: StiffnessDetector,
    /// Consecutive Rodas5P steps with h·ρ(J) below the threshold.
    nonstiff_steps: u32,
    /// Rodas5P steps since h·ρ(J) was last estimated.
    since_check: u32,
    /// Two state vectors for the power iteration.
    scratch: Vec<f64>,
    /// The dimension is at most [`AUTO_MAX_STIFF_DIMENSION`]: the run may
    /// move to Rodas5P.
    stiff_allowed: bool,
    switches: u64,
    /// Accepted steps since the last switch (or the start).
    steps_since_switch: u64,
    /// The dwell is [`AUTO_MIN_DWELL_STEPS`] · 2^backoff.
    backoff: u32,
}

impl AutoSwitch {
    /// A stepper at `(t0, y0)` for `system`, starting on Dormand–Prince.
    pub fn new<S: OdeSystem + ?Sized>(
        system: &S,
        t0: f64,
        y0: &[f64],
        options: SolverOptions,
    ) -> Result<Self, SolverError> {
        let mut explicit = DormandPrince::new(system, t0, y0, options)?;
        explicit.set_stiffness_tracking(true);
        let stiff = Rosenbrock::new(system, t0, y0, options)?;
        Ok(AutoSwitch {
            explicit,
            stiff,
            options,
            on_stiff: false,
            pending: false,
            detector: StiffnessDetector::new(AUTO_H_LAMBDA),
            nonstiff_steps: 0,
            since_check: 0,
            scratch: vec![0.0; 2 * y0.len()],
            stiff_allowed: y0.len() <= AUTO_MAX_STIFF_DIMENSION,
            switches: 0,
            steps_since_switch: 0,
            backoff: 0,
        })
    }

    /// The current dwell: the fewest accepted steps on a method before the
    /// next switch.
    pub fn dwell(&self) -> u64 {
        AUTO_MIN_DWELL_STEPS << self.backoff
    }

    /// The method that took the last step ([`Method::Dopri5`] or
    /// [`Method::Rodas5p`]).
    pub fn active_method(&self) -> Method {
        if self.on_stiff {
            Method::Rodas5p
        } else {
            Method::Dopri5
        }
    }

    /// The explicit stepper.
    pub fn explicit(&self) -> &DormandPrince {
        &self.explicit
    }

    /// The stiff stepper, e.g. to declare components the right-hand side
    /// does not depend on ([`Rosenbrock::set_independent_components`]).
    pub fn stiff_mut(&mut self) -> &mut Rosenbrock {
        &mut self.stiff
    }

    /// Advances exactly to `t_end` (see [`advance`](super::advance)).
    pub fn advance_to<S: OdeSystem + ?Sized>(
        &mut self,
        system: &mut S,
        t_end: f64,
    ) -> Result<(), SolverError> {
        super::advance(self, system, t_end)
    }

    fn steps_taken(stats: SolverStats) -> u64 {
        stats.accepted_steps + stats.rejected_steps
    }

    /// The budget error of the pair.
    fn budget_exhausted(&self) -> SolverError {
        SolverError::StepBudgetExhausted {
            time: self.t(),
            max_steps: self.options.max_steps,
            method: Method::Auto,
        }
    }

    /// Options for the method about to run: the pair's, with a budget
    /// that ends when both together took `max_steps`.
    fn options_for(&self, own: SolverStats) -> Result<SolverOptions, SolverError> {
        let total =
            Self::steps_taken(self.explicit.stats()) + Self::steps_taken(self.stiff.stats());
        let remaining = self.options.max_steps.saturating_sub(total);
        if remaining == 0 {
            return Err(self.budget_exhausted());
        }
        Ok(SolverOptions {
            max_steps: Self::steps_taken(own) + remaining,
            ..self.options
        })
    }

    /// Hands the run to the other method at the current point.
    fn switch(&mut self) -> Result<(), SolverError> {
        if self.on_stiff {
            let options = self.options_for(self.explicit.stats())?;
            self.explicit.set_options(options)?;
            self.explicit.set_state(self.stiff.t(), self.stiff.y())?;
            self.explicit.restart_with_step(self.stiff.next_step_size());
            self.detector.reset();
        } else {
            let options = self.options_for(self.stiff.stats())?;
            self.stiff.set_options(options)?;
            self.stiff.set_state(self.explicit.t(), self.explicit.y())?;
            self.stiff.restart_with_step(self.explicit.next_step_size());
            self.nonstiff_steps = 0;
            self.since_check = 0;
        }
        self.on_stiff = !self.on_stiff;
        self.pending = false;
        self.switches += 1;
        self.backoff = if self.steps_since_switch > DWELL_RESET_FACTOR * self.dwell() {
            0
        } else {
            (self.backoff + 1).min(MAX_BACKOFF)
        };
        self.steps_since_switch = 0;
        Ok(())
    }
}

impl Stepper for AutoSwitch {
    fn t(&self) -> f64 {
        if self.on_stiff {
            self.stiff.t()
        } else {
            self.explicit.t()
        }
    }
    fn t_previous(&self) -> f64 {
        if self.on_stiff {
            self.stiff.t_previous()
        } else {
            self.explicit.t_previous()
        }
    }
    fn y(&self) -> &[f64] {
        if self.on_stiff {
            self.stiff.y()
        } else {
            self.explicit.y()
        }
    }
    fn step<S: OdeSystem + ?Sized>(
        &mut self,
        system: &mut S,
        t_stop: Option<f64>,
    ) -> Result<StepOutcome, SolverError> {
        if let Some(limit) = t_stop {
            check_stop_time(self.t(), limit)?;
            if limit == self.t() {
                return Ok(StepOutcome::ReachedStop);
            }
        }
        if self.pending {
            self.switch()?;
        }
        let relabel = |e: SolverError| match e {
            SolverError::StepBudgetExhausted { time, .. } => SolverError::StepBudgetExhausted {
                time,
                max_steps: self.options.max_steps,
                method: Method::Auto,
            },
            other => other,
        };
        if self.on_stiff {
            let outcome = self.stiff.step(system, t_stop).map_err(relabel)?;
            self.steps_since_switch += 1;
            self.since_check += 1;
            if self.nonstiff_steps > 0 || self.since_check >= CHECK_EVERY {
                self.since_check = 0;
                let ratio = self.stiff.stiffness_ratio(&mut self.scratch);
                if ratio < AUTO_H_LAMBDA {
                    self.nonstiff_steps += 1;
                    if self.nonstiff_steps >= NONSTIFF_STEPS
                        && self.steps_since_switch >= self.dwell()
                    {
                        self.pending = true;
                    }
                } else {
                    self.nonstiff_steps = 0;
                }
            }
            Ok(outcome)
        } else {
            let outcome = self.explicit.step(system, t_stop).map_err(relabel)?;
            self.steps_since_switch += 1;
            if self.detector.observe(self.explicit.stiffness_estimate()) == Stiffness::Stiff
                && self.stiff_allowed
                && self.steps_since_switch >= self.dwell()
            {
                self.pending = true;
            }
            Ok(outcome)
        }
    }
    fn interpolate(&self, t: f64, out: &mut [f64]) -> Result<(), SolverError> {
        if self.on_stiff {
            self.stiff.interpolate(t, out)
        } else {
            self.explicit.interpolate(t, out)
        }
    }
    fn truncate_last_step(&mut self, t: f64) -> Result<(), SolverError> {
        if self.on_stiff {
            self.stiff.truncate_last_step(t)
        } else {
            self.explicit.truncate_last_step(t)
        }
    }
    fn set_state(&mut self, t: f64, y: &[f64]) -> Result<(), SolverError> {
        if self.on_stiff {
            self.stiff.set_state(t, y)
        } else {
            self.explicit.set_state(t, y)
        }
    }
    fn invalidate_derivative(&mut self) {
        self.explicit.invalidate_derivative();
        self.stiff.invalidate_derivative();
    }
    fn stats(&self) -> SolverStats {
        let (a, b) = (self.explicit.stats(), self.stiff.stats());
        SolverStats {
            accepted_steps: a.accepted_steps + b.accepted_steps,
            rejected_steps: a.rejected_steps + b.rejected_steps,
            rhs_evaluations: a.rhs_evaluations + b.rhs_evaluations,
            jacobian_evaluations: a.jacobian_evaluations + b.jacobian_evaluations,
            lu_decompositions: a.lu_decompositions + b.lu_decompositions,
            events: a.events + b.events,
            method_switches: self.switches,
            stiff_time: a.stiff_time + b.stiff_time,
        }
    }
    fn next_step_size(&self) -> f64 {
        if self.on_stiff {
            self.stiff.next_step_size()
        } else {
            self.explicit.next_step_size()
        }
    }
    fn options(&self) -> &SolverOptions {
        &self.options
    }
    fn set_options(&mut self, options: SolverOptions) -> Result<(), SolverError> {
        let previous = self.options;
        self.options = options;
        let result = (|| {
            let explicit = self.options_for(self.explicit.stats())?;
            let stiff = self.options_for(self.stiff.stats())?;
            self.explicit.set_options(explicit)?;
            self.stiff.set_options(stiff)
        })();
        if result.is_err() {
            self.options = previous;
        }
        result
    }
}
