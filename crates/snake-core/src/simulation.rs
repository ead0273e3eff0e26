//! A model and its stepper together: advance, sample on an output grid,
//! accumulate metrics.

use std::sync::atomic::{AtomicBool, Ordering};

use crate::dynamics::{LengthError, Observation, SnakeModel};
use crate::integrate::{
    Event, EventAction, Integrator, Method, OdeSystem, SolverError, SolverOptions, SolverStats,
    StepOutcome, Stepper, SystemWrapper, WithEvents,
};
use crate::metrics::{
    Metrics, MetricsAccumulator, MetricsWindow, MetricsWindowError, STANDARD_GRAVITY,
};

/// The times at which [`Simulation::run`] delivers samples: increasing,
/// none before the simulation's current time. Any slice of times is a
/// grid, and so is a scenario's regular output grid (`OutputTimes` in
/// `snake-scenario`).
pub trait TimeGrid {
    /// Number of times (≥ 1).
    fn count(&self) -> u64;
    /// The `index`-th time (s).
    fn at(&self, index: u64) -> f64;
}

impl TimeGrid for [f64] {
    fn count(&self) -> u64 {
        self.len() as u64
    }
    fn at(&self, index: u64) -> f64 {
        self[index as usize]
    }
}

/// A joint-torque law evaluated at every right-hand-side evaluation (a
/// controller written outside the core, e.g. in Python), for
/// [`Simulation::advance_to_with`].
pub trait TorqueLaw {
    /// Writes the joint torques u (N·m, n − 1 values) at time `t` (s) and
    /// state `state` (laid out as [`crate::StateLayout`]). Returns `false`
    /// to abort the integration (e.g. the law raised an error); the
    /// advance then fails with [`SolverError::NonFiniteState`] and the
    /// caller reports the law's own error.
    fn torques(&mut self, t: f64, state: &[f64], u: &mut [f64]) -> bool;
}

/// The model with a torque law in front: what the stepper integrates in
/// [`Simulation::advance_to_with`].
struct Governed<'a, L: TorqueLaw + ?Sized> {
    model: &'a mut SnakeModel,
    law: &'a mut L,
    torques: &'a mut [f64],
    failed: bool,
}

/// Every hook of the model is forwarded by [`SystemWrapper`]'s one
/// implementation; the law's torques are set before each evaluation. The
/// model's analytic Jacobian treats the torques as constant and the law
/// sees the whole state, so neither the Jacobian nor the independence of
/// the CM position hold through a law (finite differences are used);
/// q' = v does.
impl<L: TorqueLaw + ?Sized> SystemWrapper for Governed<'_, L> {
    type Inner = SnakeModel;
    fn inner(&self) -> &SnakeModel {
        self.model
    }
    fn inner_mut(&mut self) -> &mut SnakeModel {
        self.model
    }
    fn prepare(&mut self, t: f64, y: &[f64]) -> bool {
        if self.failed || !self.law.torques(t, y, self.torques) {
            self.failed = true;
            return false;
        }
        if self.model.set_external_torques(self.torques).is_err() {
            // The law's torques have n − 1 values by construction.
            self.failed = true;
            return false;
        }
        true
    }
    fn keeps_jacobian(&self) -> bool {
        false
    }
    fn keeps_independence(&self) -> bool {
        false
    }
}

/// How a caller drives the model between its own updates, for
/// [`Simulation::advance_driven`]: inputs set before every evaluation (a
/// feedback law on held references) and the model's clock (a gait whose
/// phase is kept continuous across a change of ω). The Gymnasium env's
/// action modes are drives.
pub trait Drive {
    /// Sets the model's inputs for an evaluation at (t, state); `false`
    /// aborts the step (as a non-finite state). Must not allocate.
    fn prepare(&mut self, model: &mut SnakeModel, t: f64, state: &[f64]) -> bool {
        let _ = (model, t, state);
        true
    }
    /// The model's time at the simulation's time `t` (s); `t` by default.
    fn model_time(&self, t: f64) -> f64 {
        t
    }
    /// Whether the model's analytic Jacobian is the driven system's (false
    /// when [`prepare`](Self::prepare) sets inputs that depend on the
    /// state). Default true.
    fn keeps_jacobian(&self) -> bool {
        true
    }
    /// Whether the model's independence of the CM position holds (false
    /// when the inputs may depend on it). Default true.
    fn keeps_independence(&self) -> bool {
        true
    }
}

/// The model under a [`Drive`]: every hook forwarded by [`SystemWrapper`].
struct Driven<'a, D: Drive + ?Sized> {
    model: &'a mut SnakeModel,
    drive: &'a mut D,
}

impl<D: Drive + ?Sized> SystemWrapper for Driven<'_, D> {
    type Inner = SnakeModel;
    fn inner(&self) -> &SnakeModel {
        self.model
    }
    fn inner_mut(&mut self) -> &mut SnakeModel {
        self.model
    }
    fn inner_time(&self, t: f64) -> f64 {
        self.drive.model_time(t)
    }
    fn prepare(&mut self, t: f64, y: &[f64]) -> bool {
        self.drive.prepare(self.model, t, y)
    }
    fn keeps_jacobian(&self) -> bool {
        self.drive.keeps_jacobian()
    }
    fn keeps_independence(&self) -> bool {
        self.drive.keeps_independence()
    }
}

/// Receives the samples of [`Simulation::run`].
pub trait SampleSink {
    /// Error type of the sink (I/O, cancellation …).
    type Error;
    /// Called once per output time, in order.
    fn sample(&mut self, observation: &Observation) -> Result<(), Self::Error>;
    /// Called once per output time with the raw state; by default it
    /// builds the observation with `model` into `scratch` and calls
    /// [`sample`](Self::sample). A sink that builds observations elsewhere
    /// (e.g. on another thread, with its own copy of the model) overrides
    /// it and keeps `(t, state)`.
    fn sample_state(
        &mut self,
        model: &mut SnakeModel,
        t: f64,
        state: &[f64],
        scratch: &mut Observation,
    ) -> Result<(), Self::Error> {
        model.observe(t, state, scratch);
        self.sample(scratch)
    }
    /// Called after every accepted step with the time reached; an error
    /// stops the run (e.g. on Ctrl-C).
    fn step_done(&mut self, _t: f64) -> Result<(), Self::Error> {
        Ok(())
    }
    /// Whether the sink ignores every sample (a run kept for its metrics
    /// alone): then [`Simulation::run`] neither interpolates the state at
    /// the output times nor builds observations, and calls neither
    /// [`sample`](Self::sample) nor [`sample_state`](Self::sample_state);
    /// the report (metrics, statistics, sample count) is the same. Runs
    /// with a [`TorqueLaw`] deliver their samples anyway (the law is
    /// called at the output times). `false` by default; a wrapper sink
    /// should forward it.
    fn discards_samples(&self) -> bool {
        false
    }
}

/// Collects every sample in memory.
impl SampleSink for Vec<Observation> {
    type Error = std::convert::Infallible;
    fn sample(&mut self, observation: &Observation) -> Result<(), Self::Error> {
        self.push(observation.clone());
        Ok(())
    }
}

/// A sink that keeps no sample and says so
/// ([`SampleSink::discards_samples`]): a run kept for its metrics and
/// statistics alone, as a summary-only sweep case is.
#[derive(Debug, Clone, Copy, Default)]
pub struct DiscardSamples;

impl SampleSink for DiscardSamples {
    type Error = std::convert::Infallible;
    fn sample(&mut self, _: &Observation) -> Result<(), Self::Error> {
        Ok(())
    }
    fn discards_samples(&self) -> bool {
        true
    }
}

/// Why a run stopped early.
#[derive(Debug, thiserror::Error)]
pub enum RunError<E> {
    /// The integrator failed.
    #[error(transparent)]
    Solver(#[from] SolverError),
    /// The sink refused a sample.
    #[error("output: {0}")]
    Sink(E),
    /// The metrics window cannot be used for this run (checked before any
    /// step is taken).
    #[error(transparent)]
    Window(#[from] MetricsWindowError),
    /// The caller's cancellation flag was raised (e.g. Ctrl-C).
    #[error("cancelled at t = {} s", crate::display::Compact(*.time))]
    Cancelled {
        /// Time reached (s).
        time: f64,
    },
}

/// What a finished run reports.
#[derive(Debug, Clone, PartialEq)]
pub struct RunReport {
    /// Integrator work.
    pub stats: SolverStats,
    /// Steady-state metrics, when a window was given.
    pub metrics: Option<Metrics>,
    /// Samples delivered.
    pub samples: u64,
    /// Set when an event ended the run before the last output time (e.g.
    /// the end of a course reached with `guidance.stop_at_end`): the time
    /// (s) it ended at. The last sample is at that time.
    pub stopped_at: Option<f64>,
}

/// A snake model with its stepper (an [`Integrator`] of the chosen
/// [`Method`], with event location for the model's discrete state): the
/// resumable simulator.
///
/// ```
/// use snake_core::{Robot, RobotParams, Serpenoid, SnakeModel, Simulation, SolverOptions};
/// use snake_core::{Controller, Friction};
///
/// let robot = Robot::new(RobotParams::PAPER).unwrap();
/// let model = SnakeModel::new(robot, Friction::PAPER, Serpenoid::PAPER, Controller::PAPER);
/// let state = vec![0.0; model.layout().dimension()];
/// let mut sim = Simulation::new(model, 0.0, &state, SolverOptions::default()).unwrap();
/// sim.advance_to(1.0).unwrap();
/// assert_eq!(sim.time(), 1.0);
/// // Change an input and go on.
/// let friction = snake_core::ViscousFriction { normal: 10.0, ..snake_core::ViscousFriction::PAPER };
/// sim.model_mut().set_friction(friction);
/// sim.advance_to(2.0).unwrap();
/// assert!(sim.stats().accepted_steps > 0);
/// ```
#[derive(Debug, Clone)]
pub struct Simulation {
    model: SnakeModel,
    stepper: WithEvents<Integrator>,
    interpolated: Vec<f64>,
    observation: Observation,
    /// g used by the cost of transport (m/s²).
    gravity: f64,
    /// Torques of a [`TorqueLaw`] (n − 1).
    law_torques: Vec<f64>,
    /// Set when an event with [`EventAction::Stop`] ended the run: the
    /// time (s). Latched: stepping again is [`SolverError::Stopped`] until
    /// the state or the guidance is replaced.
    stopped: Option<f64>,
    /// The work of steppers replaced by [`apply_scenario`](Self::apply_scenario)
    /// with another `solver.method` (added into [`stats`](Self::stats)).
    earlier_stats: SolverStats,
}

impl Simulation {
    /// A simulation of `model` from `state` at time `t0` (s).
    pub fn new(
        model: SnakeModel,
        t0: f64,
        state: &[f64],
        options: SolverOptions,
    ) -> Result<Self, SolverError> {
        Self::with_method(model, t0, state, options, Method::Dopri5)
    }

    /// A simulation of `model` from `state` at time `t0` (s), integrated by
    /// `method`.
    pub fn with_method(
        model: SnakeModel,
        t0: f64,
        state: &[f64],
        options: SolverOptions,
        method: Method,
    ) -> Result<Self, SolverError> {
        if state.len() != model.layout().dimension() {
            return Err(SolverError::InvalidOptions(
                "the state's length must be the model's StateLayout::dimension (2n + 4 for n links without auxiliary states)",
            ));
        }
        let mut model = model;
        model.reset_guidance(state);
        let stepper = WithEvents::new(Integrator::new(method, &model, t0, state, options)?, &model);
        let n = model.links();
        Ok(Simulation {
            interpolated: vec![0.0; state.len()],
            observation: Observation::new(n),
            gravity: STANDARD_GRAVITY,
            law_torques: vec![0.0; n - 1],
            stopped: None,
            earlier_stats: SolverStats::default(),
            model,
            stepper,
        })
    }

    /// The gravity g (m/s²) the cost of transport divides by (the
    /// scenario's `friction.gravity`; 9.81 by default).
    pub fn gravity(&self) -> f64 {
        self.gravity
    }

    /// Sets the gravity g (m/s², finite and > 0) used by the cost of
    /// transport; other values are ignored.
    pub fn set_gravity(&mut self, gravity: f64) {
        if gravity.is_finite() && gravity > 0.0 {
            self.gravity = gravity;
        }
    }

    /// Current time (s).
    pub fn time(&self) -> f64 {
        self.stepper.t()
    }

    /// Current state, laid out as [`crate::StateLayout`].
    pub fn state(&self) -> &[f64] {
        self.stepper.y()
    }

    /// The model.
    pub fn model(&self) -> &SnakeModel {
        &self.model
    }

    /// The model, to change its inputs (gait, friction, controller,
    /// external torques). The integrator re-evaluates the derivative before
    /// the next step.
    pub fn model_mut(&mut self) -> &mut SnakeModel {
        self.stepper.invalidate_derivative();
        &mut self.model
    }

    /// The stepper (step size, last step's span, dense output: see
    /// [`Stepper`]).
    pub fn stepper(&self) -> &WithEvents<Integrator> {
        &self.stepper
    }

    /// The last event located and handled (a segment switch, the end of a
    /// course), if any.
    pub fn last_event(&self) -> Option<Event> {
        self.stepper.last_event()
    }

    /// Integrator work so far.
    pub fn stats(&self) -> SolverStats {
        self.earlier_stats + self.stepper.stats()
    }

    /// Replaces the solver options.
    pub fn set_solver_options(&mut self, options: SolverOptions) -> Result<(), SolverError> {
        self.stepper.set_options(options)
    }

    /// Replaces the state at the current time. Clears a latched stop
    /// ([`stopped_at`](Self::stopped_at)).
    pub fn set_state(&mut self, state: &[f64]) -> Result<(), SolverError> {
        let t = self.time();
        self.stepper.set_state(t, state)?;
        self.stopped = None;
        Ok(())
    }

    /// The time (s) at which an event whose action is
    /// [`EventAction::Stop`] ended the run (the end of a course with
    /// `guidance.stop_at_end`), if one did. The stop is latched: every
    /// later [`step`](Self::step), [`advance_to`](Self::advance_to) (and
    /// their variants) and [`run`](Self::run) is the error
    /// [`SolverError::Stopped`] and changes nothing, until
    /// [`set_state`](Self::set_state) or
    /// [`set_guidance`](Self::set_guidance) (also through
    /// `apply_scenario` of `snake-scenario` with a changed guidance)
    /// replaces what ended it.
    pub fn stopped_at(&self) -> Option<f64> {
        self.stopped
    }

    /// [`SolverError::Stopped`] once the run has stopped.
    fn check_running(&self) -> Result<(), SolverError> {
        match self.stopped {
            Some(time) => Err(SolverError::Stopped { time }),
            None => Ok(()),
        }
    }

    /// Latches the stop if the step just taken ended at a stopping event.
    fn latch(&mut self, outcome: StepOutcome) -> StepOutcome {
        if let StepOutcome::Event { time, .. } = outcome {
            if self
                .stepper
                .last_event()
                .is_some_and(|e| e.action == EventAction::Stop)
            {
                self.stopped = Some(time);
            }
        }
        outcome
    }

    /// Switches to another integration method from the current time and
    /// state, as a fresh simulation of the same model would start there; the
    /// work of the steppers before is kept in [`stats`](Self::stats). The
    /// same method is a no-op (its options are set as by
    /// [`set_solver_options`](Self::set_solver_options)).
    pub fn set_method(
        &mut self,
        method: Method,
        options: SolverOptions,
    ) -> Result<(), SolverError> {
        if method == self.stepper.inner().method() {
            return self.set_solver_options(options);
        }
        let (t, y) = (self.time(), self.state().to_vec());
        let stepper = WithEvents::new(
            Integrator::new(method, &self.model, t, &y, options)?,
            &self.model,
        );
        self.earlier_stats = self.stats();
        self.stepper = stepper;
        Ok(())
    }

    /// Sets the guidance (heading control or path following; `None` turns
    /// it off) from the current time on, its path started from the current
    /// state (the first segment, moved past any whose end the CM is beyond).
    pub fn set_guidance(&mut self, guidance: Option<crate::guidance::Guidance>) {
        self.stepper.invalidate_derivative();
        self.stopped = None;
        self.model.set_guidance(guidance);
        self.model.reset_guidance(self.stepper.y());
    }

    /// Sets the joint torques held under external control (N·m); an error
    /// (and no change) unless `torques.len()` is n − 1.
    pub fn set_external_torques(&mut self, torques: &[f64]) -> Result<(), LengthError> {
        self.model_mut().set_external_torques(torques)
    }

    /// Takes one accepted adaptive step; returns the new time. After a
    /// stop, [`SolverError::Stopped`] (see [`stopped_at`](Self::stopped_at)).
    pub fn step(&mut self) -> Result<f64, SolverError> {
        self.check_running()?;
        let outcome = self.stepper.step(&mut self.model, None)?;
        self.latch(outcome);
        Ok(self.stepper.t())
    }

    /// Advances exactly to `t` (s), or to an earlier event whose handler
    /// ends the run (see [`last_event`](Self::last_event) and
    /// [`stopped_at`](Self::stopped_at)); after such a stop, any further
    /// advance is [`SolverError::Stopped`].
    ///
    /// A time the step budget cannot reach even if the steps grew a
    /// thousandfold is refused, once the step size is known (after the
    /// first step), with [`SolverError::Unreachable`], before the budget is
    /// spent.
    pub fn advance_to(&mut self, t: f64) -> Result<(), SolverError> {
        self.check_running()?;
        crate::integrate::check_stop_time(self.time(), t)?;
        while self.time() < t || self.stepper.locator().has_pending() {
            self.check_reachable(t)?;
            let outcome = self.stepper.step(&mut self.model, Some(t))?;
            if let StepOutcome::Event { .. } = self.latch(outcome) {
                if self.stopped.is_some() {
                    break;
                }
            }
        }
        Ok(())
    }

    /// [`SolverError::Unreachable`] if `t` (s) lies beyond 10⁹ × the
    /// remaining step budget at the current step size (the first steps
    /// may be 10⁻¹⁰ s and grow fast, so only absurd times are refused).
    fn check_reachable(&self, t: f64) -> Result<(), SolverError> {
        let h = self.stepper.next_step_size();
        if h.is_nan() || h <= 0.0 {
            return Ok(());
        }
        let s = self.stats();
        let remaining = self
            .stepper
            .options()
            .max_steps
            .saturating_sub(s.accepted_steps + s.rejected_steps);
        let needed = (t - self.time()) / h;
        if needed > REACH_FACTOR * remaining as f64 {
            return Err(SolverError::Unreachable {
                time: self.time(),
                requested: t,
                step: h,
                steps_needed: needed,
                remaining,
            });
        }
        Ok(())
    }

    /// Like [`advance_to`](Self::advance_to), but takes at most
    /// `max_steps` accepted steps, so that one call's work stays bounded
    /// (e.g. one animation frame when the parameters make the problem
    /// stiff). Returns whether `t` was reached; the steps taken are exactly
    /// those `advance_to(t)` would take, so calling again continues the
    /// same sequence.
    pub fn advance_to_within(&mut self, t: f64, max_steps: u64) -> Result<bool, SolverError> {
        self.check_running()?;
        if t.is_nan() || t < self.time() {
            return Err(SolverError::TimeInPast {
                time: self.time(),
                requested: t,
            });
        }
        let mut taken = 0;
        while self.time() < t {
            if taken >= max_steps {
                return Ok(false);
            }
            let outcome = self.stepper.step(&mut self.model, Some(t))?;
            taken += 1;
            if let StepOutcome::Event { .. } = self.latch(outcome) {
                if self.stopped.is_some() {
                    return Ok(false);
                }
            }
        }
        Ok(true)
    }

    /// Advances exactly to `t` (s) with the joint torques given by `law` at
    /// every right-hand-side evaluation, so that a controller written
    /// outside the core is integrated like a built-in one (holding torques
    /// between calls instead samples the control loop, which can be
    /// unstable at high gains). The model's controller must be
    /// [`Controller::External`](crate::Controller::External); the torque
    /// limit, if any, still applies. The stored derivative is re-evaluated
    /// at the start (the law may have changed since the last call), and
    /// the torques of the last evaluation stay set afterwards.
    pub fn advance_to_with<L: TorqueLaw + ?Sized>(
        &mut self,
        t: f64,
        law: &mut L,
    ) -> Result<(), SolverError> {
        self.check_law()?;
        self.check_running()?;
        self.stepper.invalidate_derivative();
        let mut governed = Governed {
            model: &mut self.model,
            law,
            torques: &mut self.law_torques,
            failed: false,
        };
        let result = self.stepper.advance_to(&mut governed, t);
        // The derivative stored by the last step includes the law.
        self.stepper.invalidate_derivative();
        if let Some(event) = result? {
            self.stopped = Some(event.time);
        }
        Ok(())
    }

    /// Takes one accepted adaptive step with the torques of `law` (see
    /// [`advance_to_with`](Self::advance_to_with)); returns the new time.
    pub fn step_with<L: TorqueLaw + ?Sized>(&mut self, law: &mut L) -> Result<f64, SolverError> {
        self.check_law()?;
        self.check_running()?;
        self.stepper.invalidate_derivative();
        let mut governed = Governed {
            model: &mut self.model,
            law,
            torques: &mut self.law_torques,
            failed: false,
        };
        let result = self.stepper.step(&mut governed, None);
        self.stepper.invalidate_derivative();
        self.latch(result?);
        Ok(self.stepper.t())
    }

    /// Advances to exactly `t` (s) under `drive` (see [`Drive`]), taking at
    /// most `max_steps` accepted steps. Returns whether `t` was reached:
    /// `false` when the step limit was hit first, or when an event ended
    /// the run ([`stopped_at`](Self::stopped_at) then says when; the stop
    /// is latched as for [`advance_to`](Self::advance_to)). The stored
    /// derivative is re-evaluated at the start and after the last step
    /// (the drive may change between calls).
    pub fn advance_driven<D: Drive + ?Sized>(
        &mut self,
        t: f64,
        max_steps: u64,
        drive: &mut D,
    ) -> Result<bool, SolverError> {
        self.check_running()?;
        if t.is_nan() || t < self.time() {
            return Err(SolverError::TimeInPast {
                time: self.time(),
                requested: t,
            });
        }
        self.stepper.invalidate_derivative();
        let mut taken = 0;
        let mut result = Ok(true);
        while self.time() < t {
            if taken >= max_steps {
                result = Ok(false);
                break;
            }
            let mut driven = Driven {
                model: &mut self.model,
                drive: &mut *drive,
            };
            match self.stepper.step(&mut driven, Some(t)) {
                Ok(outcome) => {
                    taken += 1;
                    self.latch(outcome);
                    if self.stopped.is_some() {
                        result = Ok(false);
                        break;
                    }
                }
                Err(e) => {
                    result = Err(e);
                    break;
                }
            }
        }
        self.stepper.invalidate_derivative();
        result
    }

    fn check_law(&self) -> Result<(), SolverError> {
        if matches!(self.model.controller(), crate::Controller::External) {
            Ok(())
        } else {
            Err(SolverError::InvalidOptions(
                "a torque law needs controller.kind = \"external\"",
            ))
        }
    }

    /// Takes whole adaptive steps, never shortened, until the time is at
    /// or past `t` (s), so that [`observe_at`](Self::observe_at)`(t)` can
    /// read the state at `t` from the continuous extension. For callers
    /// that only observe (animation frames, plots, loops between unchanged
    /// inputs): landing on every frame time with
    /// [`advance_to`](Self::advance_to) takes more steps (driving the paper
    /// run every 0.01 s by landing costs about 1.7× the steps). At most
    /// `max_steps` steps are taken per call; returns whether `t` was
    /// passed.
    pub fn step_past(&mut self, t: f64, max_steps: u64) -> Result<bool, SolverError> {
        self.check_running()?;
        let mut taken = 0;
        while self.time() < t {
            if taken >= max_steps {
                return Ok(false);
            }
            let outcome = self.stepper.step(&mut self.model, None)?;
            self.latch(outcome);
            taken += 1;
            if self.stopped.is_some() {
                return Ok(false);
            }
        }
        Ok(true)
    }

    /// The observation (CSV row) at time `t` (s) inside the last step,
    /// `stepper().t_previous()` ≤ t ≤
    /// [`time()`](Self::time), read from the continuous extension (no step
    /// is taken). A time outside the last step is an error.
    pub fn observe_at(&mut self, t: f64) -> Result<&Observation, SolverError> {
        self.stepper.interpolate(t, &mut self.interpolated)?;
        self.model
            .observe(t, &self.interpolated, &mut self.observation);
        Ok(&self.observation)
    }

    /// The observation (CSV row) of the current state.
    pub fn observe(&mut self) -> &Observation {
        let t = self.stepper.t();
        self.model
            .observe(t, self.stepper.y(), &mut self.observation);
        &self.observation
    }

    /// Runs to the last of `times`, delivering an observation at each of
    /// them (taken from the continuous extension: steps are never shortened
    /// for samples, only the last one to end on the final time), and the
    /// metrics over `window` if given. Times must not lie before the
    /// current time; the window must lie inside [current time, last time]
    /// (checked before any step, [`RunError::Window`]).
    pub fn run<S: SampleSink, G: TimeGrid + ?Sized>(
        &mut self,
        times: &G,
        window: Option<MetricsWindow>,
        sink: &mut S,
    ) -> Result<RunReport, RunError<S::Error>> {
        self.run_cancellable(times, window, sink, None)
    }

    /// [`run`](Self::run) that also stops with [`RunError::Cancelled`]
    /// after the first step at which `cancel` is set (checked after every
    /// accepted step; set it from another thread or a signal handler).
    pub fn run_cancellable<S: SampleSink, G: TimeGrid + ?Sized>(
        &mut self,
        times: &G,
        window: Option<MetricsWindow>,
        sink: &mut S,
        cancel: Option<&AtomicBool>,
    ) -> Result<RunReport, RunError<S::Error>> {
        self.run_inner::<S, G, NoLaw>(times, window, sink, cancel, None)
    }

    /// [`run_cancellable`](Self::run_cancellable) with the joint torques of
    /// `law` at every evaluation (see
    /// [`advance_to_with`](Self::advance_to_with)): the samples' torques,
    /// the power and every torque metric are the law's.
    pub fn run_with<S: SampleSink, G: TimeGrid + ?Sized, L: TorqueLaw + ?Sized>(
        &mut self,
        times: &G,
        window: Option<MetricsWindow>,
        sink: &mut S,
        cancel: Option<&AtomicBool>,
        law: &mut L,
    ) -> Result<RunReport, RunError<S::Error>> {
        self.check_law()?;
        self.run_inner(times, window, sink, cancel, Some(law))
    }

    /// Delivers the sample at `t` inside the last step: the state from the
    /// continuous extension (exactly the stepper's state at its end), the
    /// guidance segment in force at `t`, the law's torques, then the sink.
    fn deliver_sample<S: SampleSink, L: TorqueLaw + ?Sized>(
        &mut self,
        t: f64,
        cut: Option<SegmentCut>,
        law: &mut Option<&mut L>,
        sink: &mut S,
    ) -> Result<(), RunError<S::Error>> {
        if sink.discards_samples() && law.is_none() {
            return Ok(());
        }
        if t == self.stepper.t() {
            self.interpolated.copy_from_slice(self.stepper.y());
        } else {
            self.stepper.interpolate(t, &mut self.interpolated)?;
        }
        SegmentCut::select(cut, &mut self.model, t);
        apply_law(
            law,
            &mut self.law_torques,
            &mut self.model,
            t,
            &self.interpolated,
        );
        sink.sample_state(
            &mut self.model,
            t,
            &self.interpolated,
            &mut self.observation,
        )
        .map_err(RunError::Sink)
    }

    fn run_inner<S: SampleSink, G: TimeGrid + ?Sized, L: TorqueLaw + ?Sized>(
        &mut self,
        times: &G,
        window: Option<MetricsWindow>,
        sink: &mut S,
        cancel: Option<&AtomicBool>,
        mut law: Option<&mut L>,
    ) -> Result<RunReport, RunError<S::Error>> {
        self.check_running()?;
        let t_start = self.time();
        if times.count() == 0 {
            return Err(SolverError::InvalidOptions("no output times given").into());
        }
        let first = times.at(0);
        let mut previous = first;
        for i in 1..times.count() {
            let t = times.at(i);
            if !(t >= previous && t.is_finite()) {
                return Err(SolverError::InvalidOptions(
                    "output times must be finite and non-decreasing",
                )
                .into());
            }
            previous = t;
        }
        if !first.is_finite() || first < t_start {
            return Err(SolverError::TimeInPast {
                time: t_start,
                requested: first,
            }
            .into());
        }
        let t_end = times.at(times.count() - 1);
        if let Some(w) = window {
            w.check_inside(t_start, t_end)?;
        }
        let layout = self.model.layout();
        let start = (self.state()[layout.px()], self.state()[layout.py()]);
        let mut max_abs_py = start.1.abs();
        let may_end_early = self.model.event_count() > 0;
        let period = self.model.gait().period();
        let mut metrics =
            window.map(|w| MetricsAccumulator::new(w, self.model.links(), may_end_early, period));
        if law.is_some() {
            self.stepper.invalidate_derivative();
        }
        if let Some(acc) = metrics.as_mut() {
            self.interpolated.copy_from_slice(self.stepper.y());
            let torques = &mut self.law_torques;
            acc.start(
                &mut self.model,
                t_start,
                &self.interpolated,
                &mut |m: &mut SnakeModel, t: f64, y: &[f64]| apply_law(&mut law, torques, m, t, y),
            );
        }
        let mut next = 0u64;
        let mut samples = 0u64;
        let mut stopped_at = None;
        if self
            .model
            .guidance()
            .is_some_and(|g| g.stops_at(start.0, start.1))
        {
            // Already at or past the end of the path with stop_at_end (the
            // end event could never fire): the run ends where it begins,
            // with its one sample there.
            self.deliver_sample(t_start, None, &mut law, sink)?;
            samples += 1;
            stopped_at = Some(t_start);
        }
        // The active path segment before the last step and, if the step
        // was cut at an event, the event's time: points of the cut step
        // before it are observed with the segment the step was taken with.
        let mut cut: Option<SegmentCut> = None;

        while stopped_at.is_none() {
            // Deliver every sample inside the last step.
            while next < times.count() {
                let t = times.at(next);
                if t > self.stepper.t() {
                    break;
                }
                self.deliver_sample(t, cut, &mut law, sink)?;
                samples += 1;
                next += 1;
            }
            // The next step starts with the segment the event chose.
            SegmentCut::select(cut, &mut self.model, self.stepper.t());
            if next >= times.count() {
                break;
            }
            if cancel.is_some_and(|c| c.load(Ordering::Relaxed)) {
                return Err(RunError::Cancelled { time: self.time() });
            }
            let segment_before = self.model.guidance_segment();
            let outcome = match law.as_deref_mut() {
                None => self.stepper.step(&mut self.model, Some(t_end))?,
                Some(l) => {
                    let mut governed = Governed {
                        model: &mut self.model,
                        law: l,
                        torques: &mut self.law_torques,
                        failed: false,
                    };
                    self.stepper.step(&mut governed, Some(t_end))?
                }
            };
            cut = None;
            if let StepOutcome::Event { time, .. } = outcome {
                if let (Some(before), Some(after)) = (segment_before, self.model.guidance_segment())
                {
                    cut = Some(SegmentCut {
                        before,
                        after,
                        time,
                    });
                }
                if self
                    .stepper
                    .last_event()
                    .is_some_and(|e| e.action == EventAction::Stop)
                {
                    stopped_at = Some(time);
                }
            }
            max_abs_py = max_abs_py.max(self.state()[layout.py()].abs());
            if let Some(acc) = metrics.as_mut() {
                let stepper = &self.stepper;
                let torques = &mut self.law_torques;
                let (t0, t1) = (stepper.t_previous(), stepper.t());
                acc.add_step(
                    &mut self.model,
                    t0,
                    t1,
                    |t, out| stepper.interpolate(t, out),
                    stepper.y(),
                    &mut self.interpolated,
                    &mut |m: &mut SnakeModel, t: f64, y: &[f64]| {
                        SegmentCut::select(cut, m, t);
                        apply_law(&mut law, torques, m, t, y)
                    },
                )?;
                SegmentCut::select(cut, &mut self.model, t1);
            }
            sink.step_done(self.stepper.t()).map_err(RunError::Sink)?;
            if let Some(t_stop) = stopped_at {
                // The samples up to the stop, then one at the stop itself.
                while next < times.count() && times.at(next) < t_stop {
                    self.deliver_sample(times.at(next), cut, &mut law, sink)?;
                    samples += 1;
                    next += 1;
                }
                self.deliver_sample(t_stop, cut, &mut law, sink)?;
                samples += 1;
                break;
            }
        }

        if law.is_some() {
            // The last stored derivative includes the law.
            self.stepper.invalidate_derivative();
        }
        // A run that stopped before its metrics window ended is averaged
        // by the rule of `EarlyEnd` (the accumulator's).
        let t_reached = self.stepper.t();
        self.stopped = stopped_at;
        let metrics = metrics.and_then(|acc| {
            acc.metrics(
                &self.model,
                start,
                t_reached,
                self.stepper.y(),
                max_abs_py,
                self.gravity,
            )
        });
        Ok(RunReport {
            stats: self.stats(),
            metrics,
            samples,
            stopped_at,
        })
    }
}

/// A step cut at an event that changed the active path segment: its
/// points before the event belong to the old segment.
#[derive(Debug, Clone, Copy)]
struct SegmentCut {
    before: usize,
    after: usize,
    time: f64,
}

impl SegmentCut {
    /// Makes the segment in force at `t` inside the last step the model's
    /// active one: the old one before the event, the new one from it on.
    fn select(cut: Option<SegmentCut>, model: &mut SnakeModel, t: f64) {
        if let Some(c) = cut {
            model.set_guidance_segment(if t < c.time { c.before } else { c.after });
        }
    }
}

/// How far beyond the remaining step budget × the current step a time
/// must lie to be refused as unreachable.
const REACH_FACTOR: f64 = 1e9;

/// The type of "no torque law" in [`Simulation::run_cancellable`].
enum NoLaw {}

impl TorqueLaw for NoLaw {
    fn torques(&mut self, _: f64, _: &[f64], _: &mut [f64]) -> bool {
        match *self {}
    }
}

/// Sets the external torques of `model` to those of `law` at (t, state),
/// when there is a law: before the model's torques are evaluated outside
/// the integrator (samples, metrics). A law that fails here leaves the
/// torques it wrote; the integrator's next evaluation reports the failure.
fn apply_law<L: TorqueLaw + ?Sized>(
    law: &mut Option<&mut L>,
    torques: &mut [f64],
    model: &mut SnakeModel,
    t: f64,
    state: &[f64],
) {
    if let Some(law) = law.as_deref_mut() {
        law.torques(t, state, torques);
        // n − 1 torques by construction (the simulation's own buffer).
        let _ = model.set_external_torques(torques);
    }
}
