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

/// Consecutive Dormand–Prince steps without a stiffness suspicion before
/// `"auto"` tries Rodas5P on cost (a trial), at first; doubled after each
/// trial that loses and each cost-chosen stay that ends. See
/// [`AutoSwitch`].
pub const AUTO_TRIAL_INTERVAL: u64 = 512;

/// Largest doubling of the trial interval.
const MAX_TRIAL_BACKOFF: u32 = 20;

/// Accepted steps over which a method's pace (time advanced per attempted
/// step) is measured: Dormand–Prince's last such block before a trial,
/// Rodas5P's after [`TRIAL_WARMUP`] steps of a trial, and Rodas5P's blocks
/// while it runs on cost.
const PACE_STEPS: u64 = 8;

/// Rodas5P steps of a trial before its pace is measured: its controller
/// starts from Dormand–Prince's step and needs a few steps to grow it.
const TRIAL_WARMUP: u64 = 8;

/// What one Rodas5P step costs in Dormand–Prince steps on the snake of 5
/// links (state dimension 14), with its analytic Jacobian: measured with
/// `snake-cli run configs/paper.toml --summary-only` at rtol 1e-6 (CPU
/// time of ten runs each, 2026-12-24): 1.5 µs per Dormand–Prince step and
/// 3.5 µs per Rodas5P step, at the paper's gains and at kp = 1000 alike.
/// The ratio grows with the dimension d (the Jacobian, the LU): it is
/// taken as this value × (d/14)^1.2 above d = 14, which matches the
/// speed-ups measured across link counts (docs/performance.md).
pub const AUTO_STIFF_STEP_COST: f64 = 2.5;

/// The cost of a Rodas5P step in Dormand–Prince steps at dimension `dim`
/// (see [`AUTO_STIFF_STEP_COST`]).
pub fn stiff_step_cost(dim: usize) -> f64 {
    AUTO_STIFF_STEP_COST * (dim as f64 / 14.0).max(1.0).powf(1.2)
}

/// The pace of a stepper over a block of steps: time advanced per
/// attempted (accepted or rejected) step, s.
#[derive(Debug, Clone, Copy, Default)]
struct Pace {
    /// Time and attempts at the block's start.
    t: f64,
    attempts: u64,
    /// Accepted steps in the block so far.
    steps: u64,
    /// The pace of the last complete block (s per attempt), 0 before one.
    last: f64,
}

impl Pace {
    /// Starts a block at the stepper's current point.
    fn start(t: f64, stats: SolverStats) -> Pace {
        Pace {
            t,
            attempts: stats.accepted_steps + stats.rejected_steps,
            steps: 0,
            last: 0.0,
        }
    }
    /// Counts an accepted step; at the end of a block of [`PACE_STEPS`]
    /// steps, records its pace, starts the next and returns true.
    fn step(&mut self, t: f64, stats: SolverStats) -> bool {
        self.steps += 1;
        if self.steps < PACE_STEPS {
            return false;
        }
        let attempts = stats.accepted_steps + stats.rejected_steps;
        let last = (t - self.t) / (attempts - self.attempts).max(1) as f64;
        *self = Pace {
            last,
            ..Pace::start(t, stats)
        };
        true
    }
}

/// Why the run is on Rodas5P.
#[derive(Debug, Clone, Copy, PartialEq)]
enum StiffReason {
    /// Hairer's test fired: Dormand–Prince's step was bound by stability.
    Stiffness,
    /// A trial: Rodas5P's pace is being measured against `explicit_pace`
    /// (s per attempt of Dormand–Prince before the trial).
    Trial { steps: u64, explicit_pace: f64 },
    /// A trial won: Rodas5P's pace beat Dormand–Prince's `explicit_pace`
    /// by more than the cost of its step.
    Cost { explicit_pace: f64 },
}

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
/// * cost, as LSODA compares its two methods' steps (Petzold 1983): at a
///   tight tolerance the stiffness test rightly stays silent, yet Rodas5P
///   may still be the cheaper method, its steps longer by more than its
///   cost per step (on the snake at rtol 1e-6, 2.9× longer for a step
///   that costs 2.3× as much, whatever the gains: Dormand–Prince resolves
///   the fast PD modes that Rodas5P damps). So after
///   [`AUTO_TRIAL_INTERVAL`] consecutive Dormand–Prince steps without a
///   stiffness suspicion the run tries Rodas5P for 16 steps (a trial) and
///   compares paces (time advanced per attempted step, over Rodas5P's
///   last 8 trial steps and Dormand–Prince's last 8 before the trial):
///   Rodas5P stays if its pace beats Dormand–Prince's by more than the
///   cost of its step ([`stiff_step_cost`]), else the run goes back and
///   waits twice as long before the next trial. A run on Rodas5P by cost
///   goes back only when the h·ρ(J) test above says Dormand–Prince would
///   be stable and Rodas5P's pace has fallen below that cost times
///   Dormand–Prince's pace before the trial (and the next trial then also
///   waits twice as long). The rule depends only on step counts, so a run
///   is reproducible bit for bit; a problem that never runs that many
///   quiet steps (the short, non-stiff ones) is Dormand–Prince's bit for
///   bit;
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
    /// Why the run is on Rodas5P (meaningless on Dormand–Prince).
    reason: StiffReason,
    /// Consecutive Dormand–Prince steps the detector did not suspect.
    quiet_steps: u64,
    /// The trial interval is [`AUTO_TRIAL_INTERVAL`] · 2^trial_backoff.
    trial_backoff: u32,
    /// The pace of the method running.
    pace: Pace,
    /// [`stiff_step_cost`] at the system's dimension.
    stiff_cost: f64,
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
            reason: StiffReason::Stiffness,
            quiet_steps: 0,
            trial_backoff: 0,
            pace: Pace::start(t0, SolverStats::default()),
            stiff_cost: stiff_step_cost(y0.len()),
        })
    }

    /// Quiet Dormand–Prince steps before the next trial of Rodas5P.
    fn trial_interval(&self) -> u64 {
        AUTO_TRIAL_INTERVAL << self.trial_backoff
    }

    /// Waits twice as long before the next trial.
    fn back_off_trials(&mut self) {
        self.trial_backoff = (self.trial_backoff + 1).min(MAX_TRIAL_BACKOFF);
    }

    /// After an accepted Rodas5P step: the end of a trial, or the test for
    /// going back.
    fn after_stiff_step(&mut self) {
        let stats = self.stiff.stats();
        let paced = self.pace.step(self.stiff.t(), stats);
        if let StiffReason::Trial {
            steps,
            explicit_pace,
        } = self.reason
        {
            let steps = steps + 1;
            self.reason = StiffReason::Trial {
                steps,
                explicit_pace,
            };
            if steps == TRIAL_WARMUP {
                self.pace = Pace::start(self.stiff.t(), stats);
            } else if steps == TRIAL_WARMUP + PACE_STEPS {
                if self.pace.last > self.stiff_cost * explicit_pace {
                    self.reason = StiffReason::Cost { explicit_pace };
                    self.trial_backoff = 0;
                } else {
                    self.pending = true;
                    self.back_off_trials();
                }
            }
            return;
        }
        self.since_check += 1;
        if self.nonstiff_steps > 0 || self.since_check >= CHECK_EVERY {
            self.since_check = 0;
            let ratio = self.stiff.stiffness_ratio(&mut self.scratch);
            if ratio < AUTO_H_LAMBDA {
                self.nonstiff_steps += 1;
            } else {
                self.nonstiff_steps = 0;
            }
        }
        let cheaper = match self.reason {
            StiffReason::Cost { explicit_pace } => {
                paced && self.pace.last < self.stiff_cost * explicit_pace
            }
            _ => true,
        };
        if self.nonstiff_steps >= NONSTIFF_STEPS
            && self.steps_since_switch >= self.dwell()
            && cheaper
        {
            self.pending = true;
            if matches!(self.reason, StiffReason::Cost { .. }) {
                self.back_off_trials();
            }
        }
    }

    /// After an accepted Dormand–Prince step: Hairer's test, or a trial.
    fn after_explicit_step(&mut self) {
        self.pace.step(self.explicit.t(), self.explicit.stats());
        let verdict = self.detector.observe(self.explicit.stiffness_estimate());
        if !self.stiff_allowed || self.steps_since_switch < self.dwell() {
            self.quiet_steps = 0;
            return;
        }
        if verdict == Stiffness::Stiff {
            self.pending = true;
            self.reason = StiffReason::Stiffness;
        } else if verdict == Stiffness::NonStiff {
            self.quiet_steps += 1;
            if self.quiet_steps >= self.trial_interval() && self.pace.last > 0.0 {
                self.pending = true;
                self.reason = StiffReason::Trial {
                    steps: 0,
                    explicit_pace: self.pace.last,
                };
            }
        } else {
            self.quiet_steps = 0;
        }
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
            self.quiet_steps = 0;
            self.pace = Pace::start(self.stiff.t(), self.explicit.stats());
        } else {
            let options = self.options_for(self.stiff.stats())?;
            self.stiff.set_options(options)?;
            self.stiff.set_state(self.explicit.t(), self.explicit.y())?;
            self.stiff.restart_with_step(self.explicit.next_step_size());
            self.nonstiff_steps = 0;
            self.since_check = 0;
            self.pace = Pace::start(self.explicit.t(), self.stiff.stats());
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
        let outcome = if self.on_stiff {
            self.stiff.step(system, t_stop).map_err(relabel)?
        } else {
            self.explicit.step(system, t_stop).map_err(relabel)?
        };
        self.steps_since_switch += 1;
        if self.on_stiff {
            self.after_stiff_step();
        } else {
            self.after_explicit_step();
        }
        Ok(outcome)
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
        SolverStats {
            method_switches: self.switches,
            ..self.explicit.stats() + self.stiff.stats()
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
