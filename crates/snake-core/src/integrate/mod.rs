//! Time integration: one stepper interface ([`Stepper`]), its first
//! implementation, an adaptive, resumable Dormand–Prince 5(4) method (the
//! method of MATLAB's `ode45` and SciPy's `RK45`), the stiff method Rodas5P
//! ([`Rosenbrock`]), the two together with stiffness detection
//! ([`AutoSwitch`], `solver.method = "auto"`), the method-dispatching
//! [`Integrator`] ([`Method`]), and event location on the continuous
//! extension ([`WithEvents`], [`EventLocator`]), shared by every method.
//!
//! [`DormandPrince`]:
//! * error-per-step control with a relative and an absolute tolerance and a
//!   scaled RMS norm, `sk = atol + rtol·max(|y|, |y_new|)`;
//! * a PI step-size controller (Gustafsson; β = 0.04, safety 0.9, step ratio
//!   in [0.2, 10], as in Hairer's `dopri5`);
//! * an automatic initial step (Hairer's algorithm, RMS norms);
//! * optional maximum step (never exceeded) and step budget;
//! * FSAL: the last stage of a step is the first of the next, six
//!   right-hand-side evaluations per step;
//! * the fourth-order continuous extension, built when a step is accepted,
//!   so samples can be taken at any time inside the last step without
//!   shortening steps;
//! * statistics and typed errors; a step whose candidate state or
//!   end derivative is not finite is rejected (and shrunk), never accepted.
//!
//! The stepper does not own the system: every call takes it as
//! `&mut impl OdeSystem`, so the caller may change the system's inputs
//! between calls (and must then call [`Stepper::invalidate_derivative`]).
//! Nothing is allocated after construction.
//!
//! ```
//! use snake_core::integrate::{DormandPrince, OdeSystem, SolverOptions, Stepper};
//!
//! /// y' = −y, y(0) = 1.
//! struct Decay;
//! impl OdeSystem for Decay {
//!     fn dimension(&self) -> usize { 1 }
//!     fn rhs(&mut self, _t: f64, y: &[f64], dydt: &mut [f64]) { dydt[0] = -y[0]; }
//! }
//!
//! let options = SolverOptions { rtol: 1e-8, atol: 1e-10, ..SolverOptions::default() };
//! let mut stepper = DormandPrince::new(&Decay, 0.0, &[1.0], options).unwrap();
//! stepper.advance_to(&mut Decay, 2.0).unwrap();
//! assert_eq!(stepper.t(), 2.0);
//! assert!((stepper.y()[0] - (-2.0f64).exp()).abs() < 1e-8);
//! ```
//!
//! Events: a system announces event functions g_i(t, y) through
//! [`OdeSystem::event_count`] and [`OdeSystem::event_values`]; wrapped in
//! [`WithEvents`], any stepper stops each step at the earliest sign change
//! of a g_i, located on the continuous extension, and lets the system
//! change its state there ([`OdeSystem::handle_event`]). See [`events`].

mod auto;
pub(crate) mod dopri5;
pub mod events;
mod rosenbrock;
pub mod rosenbrock_tableau;
pub(crate) mod step_core;
pub mod tableau;

pub use auto::{
    stiff_step_cost, AutoSwitch, AUTO_MAX_STIFF_DIMENSION, AUTO_MIN_DWELL_STEPS,
    AUTO_STIFF_STEP_COST, AUTO_TRIAL_INTERVAL,
};
pub use dopri5::DormandPrince;
pub use events::{Event, EventLocator, WithEvents, EVENT_TIME_TOLERANCE};
pub use rosenbrock::{
    dopri5_stiffness_estimate, Rosenbrock, Stiffness, StiffnessDetector, AUTO_H_LAMBDA,
    NONSTIFF_STEPS, STIFF_H_LAMBDA, STIFF_STEPS,
};

use thiserror::Error;

use crate::display::Compact;

/// A first-order system y' = f(t, y) of fixed dimension, optionally with
/// event functions g_i(t, y) whose zeros the integrator locates.
pub trait OdeSystem {
    /// Length of the state vector.
    fn dimension(&self) -> usize;
    /// Writes f(t, y) into `dydt` (same length as `y`). Must not allocate if
    /// the integrator is to stay allocation-free.
    fn rhs(&mut self, t: f64, y: &[f64], dydt: &mut [f64]);

    /// Number of event functions (0 by default: no events). Read before
    /// each step of a [`WithEvents`] stepper; buffers are resized (the only
    /// allocation) when it changes.
    fn event_count(&self) -> usize {
        0
    }
    /// Writes g_i(t, y), i < [`event_count`](Self::event_count), into `g`.
    /// An event is a sign change of g_i along the solution. The values must
    /// be finite and should be continuous in (t, y); must not allocate.
    fn event_values(&mut self, t: f64, y: &[f64], g: &mut [f64]) {
        let _ = (t, y, g);
    }
    /// Which sign changes of g_`index` are events (default: both).
    fn event_direction(&self, index: usize) -> EventDirection {
        let _ = index;
        EventDirection::Both
    }
    /// Called once at each located event `index`, at time `t` (s), with
    /// the state there in `y`: the system may change its discrete state
    /// (parameters, a segment index …) and the state itself (e.g. a
    /// velocity reversed at an impact). The integrator restarts from the
    /// possibly changed state, re-evaluating f there. Default: nothing
    /// changes, [`EventAction::Continue`].
    fn handle_event(&mut self, index: usize, t: f64, y: &mut [f64]) -> EventAction {
        let _ = (index, t, y);
        EventAction::Continue
    }

    /// A second-order structure the stiff method exploits: `Some(m)` when
    /// the state is y = (q, v) with the m positions q first, the m
    /// velocities v after them (dimension 2m), and dq/dt = v exactly,
    /// i.e. f_i(t, y) = y_(m+i) for i < m. [`Rosenbrock`] then evaluates
    /// only the lower half of the Jacobian and solves its linear systems
    /// with an m×m matrix instead of a 2m×2m one (Hairer & Wanner,
    /// *Solving ODEs II*, §IV.8, "second order systems"). It checks the
    /// claim on every Jacobian (f's upper half must equal v bit for bit)
    /// and falls back to the dense solve if it fails. Default `None`.
    fn kinematic_split(&self) -> Option<usize> {
        None
    }

    /// Whether f(t, y) does not depend on the state component `index` at
    /// all (so its Jacobian column is zero): for the snake, the CM
    /// position by translation invariance, unless guidance makes the
    /// torques depend on it. Asked before every Jacobian; [`Rosenbrock`]
    /// skips those columns (one right-hand-side evaluation each).
    /// Declaring a component f does depend on makes the Jacobian wrong and
    /// the stiff method lose its order. Default `false`.
    fn is_independent_of(&self, index: usize) -> bool {
        let _ = index;
        false
    }

    /// An analytic Jacobian, if the system has one at (t, y): writes the
    /// last `rows` rows of ∂f/∂y into `jacobian` by columns (column j at
    /// `jacobian[j * rows..(j + 1) * rows]`, j < [`dimension`](Self::dimension)),
    /// and ∂f/∂t (all `dimension` entries, 1/s × the units of f) into
    /// `dfdt`, and returns true. `rows` is the dimension, or with a
    /// [`kinematic_split`](Self::kinematic_split) `Some(m)` only m (the
    /// velocity rows; the position rows are the identity on v). `dydt` is
    /// f(t, y), already evaluated by the caller.
    ///
    /// Returning false means "not available here" (the default): the
    /// integrator then builds J and ∂f/∂t by finite differences, one
    /// right-hand-side evaluation per column and one for t, as it would
    /// without the method. A system may decline case by case (a law it
    /// does not differentiate, a size where differences are cheaper); it
    /// must then leave nothing it relies on changed. Components declared
    /// independent ([`is_independent_of`](Self::is_independent_of)) must
    /// get zero columns. Must not allocate if the integrator is to stay
    /// allocation-free.
    fn jacobian(
        &mut self,
        t: f64,
        y: &[f64],
        dydt: &[f64],
        rows: usize,
        jacobian: &mut [f64],
        dfdt: &mut [f64],
    ) -> bool {
        let _ = (t, y, dydt, rows, jacobian, dfdt);
        false
    }
}

/// A system that wraps another and changes only how it is driven (inputs
/// set before each evaluation, a shifted clock): the model with a torque
/// law in front ([`crate::Simulation::advance_to_with`]), the Gymnasium
/// env's drive. Implementing this trait gives the wrapper its
/// [`OdeSystem`] by one blanket implementation that forwards **every**
/// hook of [`OdeSystem`] to the inner system, so none can be forgotten
/// when a hook is added (the test `every_hook_is_forwarded` reads the
/// trait's hooks from this file and fails if the blanket implementation
/// lacks one). A wrapper says which of the inner system's claims its
/// drive keeps: [`keeps_jacobian`](Self::keeps_jacobian) and
/// [`keeps_independence`](Self::keeps_independence).
pub trait SystemWrapper {
    /// The wrapped system.
    type Inner: OdeSystem + ?Sized;
    /// The wrapped system.
    fn inner(&self) -> &Self::Inner;
    /// The wrapped system, to evaluate it.
    fn inner_mut(&mut self) -> &mut Self::Inner;
    /// The inner system's time at the wrapper's time `t` (s): `t` by
    /// default; a clock offset for a drive that shifts the gait's phase.
    fn inner_time(&self, t: f64) -> f64 {
        t
    }
    /// Sets the inner system's inputs for an evaluation at (t, y), before
    /// [`OdeSystem::rhs`] and [`OdeSystem::jacobian`]; `false` aborts the
    /// evaluation (the derivative is NaN, so the step fails with
    /// [`SolverError::NonFiniteState`]). Must not allocate. Default: no
    /// inputs, `true`.
    fn prepare(&mut self, t: f64, y: &[f64]) -> bool {
        let _ = (t, y);
        true
    }
    /// Whether the inner system's analytic Jacobian is the wrapper's:
    /// false when [`prepare`](Self::prepare) makes the inputs depend on
    /// the state (a feedback law the inner Jacobian does not
    /// differentiate), so that finite differences are used. Default true.
    fn keeps_jacobian(&self) -> bool {
        true
    }
    /// Whether the inner system's independence claims
    /// ([`OdeSystem::is_independent_of`]) hold for the wrapper: false when
    /// the inputs may depend on any component of the state. Default true.
    fn keeps_independence(&self) -> bool {
        true
    }
}

/// Every hook forwarded (see [`SystemWrapper`]).
impl<W: SystemWrapper> OdeSystem for W {
    fn dimension(&self) -> usize {
        self.inner().dimension()
    }
    fn rhs(&mut self, t: f64, y: &[f64], dydt: &mut [f64]) {
        if !self.prepare(t, y) {
            dydt.fill(f64::NAN);
            return;
        }
        let ti = self.inner_time(t);
        self.inner_mut().rhs(ti, y, dydt);
    }
    fn event_count(&self) -> usize {
        self.inner().event_count()
    }
    fn event_values(&mut self, t: f64, y: &[f64], g: &mut [f64]) {
        let ti = self.inner_time(t);
        self.inner_mut().event_values(ti, y, g);
    }
    fn event_direction(&self, index: usize) -> EventDirection {
        self.inner().event_direction(index)
    }
    fn handle_event(&mut self, index: usize, t: f64, y: &mut [f64]) -> EventAction {
        let ti = self.inner_time(t);
        self.inner_mut().handle_event(index, ti, y)
    }
    fn kinematic_split(&self) -> Option<usize> {
        self.inner().kinematic_split()
    }
    fn is_independent_of(&self, index: usize) -> bool {
        self.keeps_independence() && self.inner().is_independent_of(index)
    }
    fn jacobian(
        &mut self,
        t: f64,
        y: &[f64],
        dydt: &[f64],
        rows: usize,
        jacobian: &mut [f64],
        dfdt: &mut [f64],
    ) -> bool {
        if !self.keeps_jacobian() || !self.prepare(t, y) {
            return false;
        }
        let ti = self.inner_time(t);
        self.inner_mut().jacobian(ti, y, dydt, rows, jacobian, dfdt)
    }
}

/// Which sign changes of an event function count as events.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum EventDirection {
    /// From negative to zero or positive (g increasing).
    Rising,
    /// From positive to zero or negative (g decreasing).
    Falling,
    /// Either.
    #[default]
    Both,
}

/// What the integration does after an event was handled.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum EventAction {
    /// Go on integrating (the caller's loop continues).
    #[default]
    Continue,
    /// The run should end at the event (e.g. the end of a course reached);
    /// [`WithEvents::advance_to`] returns there, and
    /// [`WithEvents::last_event`] reports it to callers that step.
    Stop,
}

/// The integration method of an [`Integrator`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Method {
    /// Explicit Dormand–Prince 5(4) ([`DormandPrince`]); the only method
    /// that [`SolverOptions::controller`] applies to.
    #[default]
    Dopri5,
    /// Rodas5P, an L-stable linearly implicit Rosenbrock–Wanner method of
    /// order 5(4) ([`Rosenbrock`]) for stiff runs.
    Rodas5p,
    /// Dormand–Prince with Hairer's stiffness test, switching to Rodas5P
    /// while the run is stiff and back when it no longer is
    /// ([`AutoSwitch`]).
    Auto,
}

impl Method {
    /// The method's name as `solver.method` spells it.
    pub fn name(self) -> &'static str {
        match self {
            Method::Dopri5 => "dopri5",
            Method::Rodas5p => "rodas5p",
            Method::Auto => "auto",
        }
    }
}

/// What one call of [`Stepper::step`] did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StepOutcome {
    /// An accepted step that ended before the stop time.
    Stepped,
    /// An accepted step that landed exactly on the stop time (or the
    /// stepper was already there and took no step).
    ReachedStop,
    /// The step was cut at a located event (see [`WithEvents`]): `index`
    /// is the event function, `time` (s) the time reached, now
    /// [`Stepper::t`]. The system's [`OdeSystem::handle_event`] has run.
    Event {
        /// Index of the event function whose sign changed.
        index: usize,
        /// Time of the event (s).
        time: f64,
    },
}

/// An adaptive one-step integrator with a continuous extension over its
/// last accepted step, resumable: the caller owns the system and may change
/// it between steps.
///
/// Implemented by [`DormandPrince`] and [`Integrator`] (dispatching by
/// `match`, without dynamic dispatch), and by [`WithEvents`] around any of
/// them, which adds event location.
pub trait Stepper {
    /// Current time (s).
    fn t(&self) -> f64;
    /// Start of the last accepted step (s): [`interpolate`](Self::interpolate)
    /// is valid on [`t_previous()`](Self::t_previous), [`t()`](Self::t)].
    fn t_previous(&self) -> f64;
    /// Current state.
    fn y(&self) -> &[f64];
    /// Takes one accepted step (retrying rejected ones), never past
    /// `t_stop` when given: a step that would pass it is shortened to land
    /// on it exactly. Never takes a step longer than
    /// [`SolverOptions::max_step`]. On an error, the stepper stays on its
    /// last accepted (finite) point and its dense output stays valid.
    fn step<S: OdeSystem + ?Sized>(
        &mut self,
        system: &mut S,
        t_stop: Option<f64>,
    ) -> Result<StepOutcome, SolverError>;
    /// Writes the continuous extension of the last accepted step at `t`
    /// into `out`. `t` must lie in [`t_previous()`](Self::t_previous),
    /// [`t()`](Self::t)] (a few ulps of slack), else
    /// [`SolverError::OutsideLastStep`]: nothing is extrapolated.
    fn interpolate(&self, t: f64, out: &mut [f64]) -> Result<(), SolverError>;
    /// Cuts the last accepted step at `t`, the one contract of every
    /// stepper (`tests/truncate.rs` checks each):
    ///
    /// * t ∈ (t_previous, t()): [`t()`](Self::t) becomes t and
    ///   [`y()`](Self::y) the value [`interpolate`](Self::interpolate)`(t)`
    ///   gave before, bit for bit; the dense output stays valid and
    ///   unchanged on [t_previous, t]; the stored derivative is
    ///   invalidated (FSAL); the step stays counted in the statistics
    ///   (`stiff_time` loses the part cut off);
    /// * t = t() (to the few ulps of slack `interpolate` allows): nothing
    ///   changes, the next step is the one that would have been taken;
    /// * any other t (at or before t_previous, after t(), NaN):
    ///   [`SolverError::OutsideLastStep`], and nothing changes.
    fn truncate_last_step(&mut self, t: f64) -> Result<(), SolverError>;
    /// Replaces the state: at the current time (a jump, e.g. at an event)
    /// the dense output of the last step stays valid on its span (it
    /// describes the path up to the jump, so `interpolate(t())` gives the
    /// state before it); at any other time it is discarded
    /// (`t_previous() == t()`). Statistics and the step size are kept; the
    /// derivative is re-evaluated before the next step.
    fn set_state(&mut self, t: f64, y: &[f64]) -> Result<(), SolverError>;
    /// The system's right-hand side changed (inputs, parameters,
    /// discrete state): re-evaluate f at the current point before the
    /// next step instead of reusing the FSAL stage.
    fn invalidate_derivative(&mut self);
    /// Work counters so far.
    fn stats(&self) -> SolverStats;
    /// The step the controller will try next (s), at most `max_step`; 0
    /// before the first step when the initial step is automatic.
    fn next_step_size(&self) -> f64;
    /// The options in force.
    fn options(&self) -> &SolverOptions;
    /// Replaces the tolerances and limits; the next step uses them.
    fn set_options(&mut self, options: SolverOptions) -> Result<(), SolverError>;
}

/// Advances `stepper` exactly to `t_end` (the last step is shortened to
/// land on it), by repeated [`Stepper::step`]; events (if the stepper
/// locates them) do not stop it.
pub fn advance<St: Stepper + ?Sized, S: OdeSystem + ?Sized>(
    stepper: &mut St,
    system: &mut S,
    t_end: f64,
) -> Result<(), SolverError> {
    check_stop_time(stepper.t(), t_end)?;
    while stepper.t() < t_end {
        stepper.step(system, Some(t_end))?;
    }
    Ok(())
}

/// Hairer's initial step selection (Hairer, Nørsett & Wanner, *Solving
/// ODEs I*, §II.4; `dopri5.f`'s HINIT) with RMS norms, as SciPy does, for
/// a method whose error estimate is of order 5 (Dormand–Prince and
/// Rodas5P): from the state `y` at `t` and f0 = f(t, y), one explicit
/// Euler trial step of size h₀ = 0.01‖y‖/‖f0‖ (written into `y_trial`,
/// its derivative into `f_trial`, both of the dimension) estimates the
/// second derivative; the step (s) is
/// min(100 h₀, (0.01 / max(‖f0‖, ‖f'‖))^(1/5)), at most `max_step` and
/// at most `t_stop − t` for h₀. Norms are scaled by atol + rtol·|y_i|.
/// Uses one right-hand-side evaluation (the caller counts it).
#[allow(clippy::too_many_arguments)]
pub(crate) fn initial_step<S: OdeSystem + ?Sized>(
    system: &mut S,
    t: f64,
    y: &[f64],
    f0: &[f64],
    options: &SolverOptions,
    t_stop: Option<f64>,
    y_trial: &mut [f64],
    f_trial: &mut [f64],
) -> f64 {
    let rtol = options.rtol;
    let atol = options.atol;
    let dim = y.len();
    let n = dim as f64;
    let (mut d0, mut d1) = (0.0, 0.0);
    for i in 0..dim {
        let sk = atol + rtol * y[i].abs();
        d0 += (y[i] / sk).powi(2);
        d1 += (f0[i] / sk).powi(2);
    }
    let (d0, d1) = ((d0 / n).sqrt(), (d1 / n).sqrt());
    let mut h0 = if d0 < 1e-5 || d1 < 1e-5 {
        1e-6
    } else {
        0.01 * d0 / d1
    };
    if let Some(h_max) = options.max_step {
        h0 = h0.min(h_max);
    }
    if let Some(limit) = t_stop {
        h0 = h0.min(limit - t);
    }
    for i in 0..dim {
        y_trial[i] = y[i] + h0 * f0[i];
    }
    system.rhs(t + h0, y_trial, f_trial);
    let mut d2 = 0.0;
    for i in 0..dim {
        let sk = atol + rtol * y[i].abs();
        d2 += ((f_trial[i] - f0[i]) / sk).powi(2);
    }
    let d2 = (d2 / n).sqrt() / h0;
    let h1 = if d1 <= 1e-15 && d2 <= 1e-15 {
        (h0 * 1e-3).max(1e-6)
    } else {
        (0.01 / d1.max(d2)).powf(1.0 / 5.0)
    };
    let mut h = (100.0 * h0).min(h1);
    if let Some(h_max) = options.max_step {
        h = h.min(h_max);
    }
    if !(h.is_finite() && h > 0.0) {
        h = 1e-6;
    }
    h
}

/// The error for a stop time that is NaN or before `t`.
pub(crate) fn check_stop_time(t: f64, t_stop: f64) -> Result<(), SolverError> {
    if t_stop.is_nan() || t_stop < t {
        return Err(SolverError::TimeInPast {
            time: t,
            requested: t_stop,
        });
    }
    Ok(())
}

/// The stepper of a chosen [`Method`], dispatching by `match` (no dynamic
/// dispatch, no cost in the hot loop). Holds what a simulation steps.
///
/// ```
/// use snake_core::integrate::{Integrator, Method, OdeSystem, SolverOptions, Stepper};
///
/// struct Decay;
/// impl OdeSystem for Decay {
///     fn dimension(&self) -> usize { 1 }
///     fn rhs(&mut self, _t: f64, y: &[f64], dydt: &mut [f64]) { dydt[0] = -y[0]; }
/// }
/// let mut stepper =
///     Integrator::new(Method::Dopri5, &Decay, 0.0, &[1.0], SolverOptions::default()).unwrap();
/// stepper.advance_to(&mut Decay, 1.0).unwrap();
/// assert_eq!(stepper.t(), 1.0);
/// ```
// One Integrator lives in each simulation, so the variants' sizes (the
// steppers' fixed arrays of buffers) do not matter; boxing would add an
// indirection to every step.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone)]
pub enum Integrator {
    /// Explicit Dormand–Prince 5(4).
    Dopri5(DormandPrince),
    /// Rodas5P (stiff).
    Rosenbrock(Rosenbrock),
    /// Dormand–Prince switching to Rodas5P and back (boxed: it holds
    /// both steppers).
    Auto(Box<AutoSwitch>),
}

impl Integrator {
    /// A stepper of `method` at `(t0, y0)` for `system`.
    pub fn new<S: OdeSystem + ?Sized>(
        method: Method,
        system: &S,
        t0: f64,
        y0: &[f64],
        options: SolverOptions,
    ) -> Result<Self, SolverError> {
        match method {
            Method::Dopri5 => Ok(Integrator::Dopri5(DormandPrince::new(
                system, t0, y0, options,
            )?)),
            Method::Rodas5p => Ok(Integrator::Rosenbrock(Rosenbrock::new(
                system, t0, y0, options,
            )?)),
            Method::Auto => Ok(Integrator::Auto(Box::new(AutoSwitch::new(
                system, t0, y0, options,
            )?))),
        }
    }

    /// The method of this stepper.
    pub fn method(&self) -> Method {
        match self {
            Integrator::Dopri5(_) => Method::Dopri5,
            Integrator::Rosenbrock(_) => Method::Rodas5p,
            Integrator::Auto(_) => Method::Auto,
        }
    }

    /// The method that took the last step (for [`Method::Auto`], the one
    /// currently running: [`Method::Dopri5`] or [`Method::Rodas5p`]).
    pub fn active_method(&self) -> Method {
        match self {
            Integrator::Dopri5(_) => Method::Dopri5,
            Integrator::Rosenbrock(_) => Method::Rodas5p,
            Integrator::Auto(s) => s.active_method(),
        }
    }

    /// Advances exactly to `t_end` (see [`advance`]).
    pub fn advance_to<S: OdeSystem + ?Sized>(
        &mut self,
        system: &mut S,
        t_end: f64,
    ) -> Result<(), SolverError> {
        advance(self, system, t_end)
    }
}

impl Stepper for Integrator {
    fn t(&self) -> f64 {
        match self {
            Integrator::Dopri5(s) => s.t(),
            Integrator::Rosenbrock(s) => s.t(),
            Integrator::Auto(s) => s.t(),
        }
    }
    fn t_previous(&self) -> f64 {
        match self {
            Integrator::Dopri5(s) => s.t_previous(),
            Integrator::Rosenbrock(s) => s.t_previous(),
            Integrator::Auto(s) => s.t_previous(),
        }
    }
    fn y(&self) -> &[f64] {
        match self {
            Integrator::Dopri5(s) => s.y(),
            Integrator::Rosenbrock(s) => s.y(),
            Integrator::Auto(s) => s.y(),
        }
    }
    #[inline]
    fn step<S: OdeSystem + ?Sized>(
        &mut self,
        system: &mut S,
        t_stop: Option<f64>,
    ) -> Result<StepOutcome, SolverError> {
        match self {
            Integrator::Dopri5(s) => s.step(system, t_stop),
            Integrator::Rosenbrock(s) => s.step(system, t_stop),
            Integrator::Auto(s) => s.step(system, t_stop),
        }
    }
    fn interpolate(&self, t: f64, out: &mut [f64]) -> Result<(), SolverError> {
        match self {
            Integrator::Dopri5(s) => s.interpolate(t, out),
            Integrator::Rosenbrock(s) => s.interpolate(t, out),
            Integrator::Auto(s) => s.interpolate(t, out),
        }
    }
    fn truncate_last_step(&mut self, t: f64) -> Result<(), SolverError> {
        match self {
            Integrator::Dopri5(s) => s.truncate_last_step(t),
            Integrator::Rosenbrock(s) => s.truncate_last_step(t),
            Integrator::Auto(s) => s.truncate_last_step(t),
        }
    }
    fn set_state(&mut self, t: f64, y: &[f64]) -> Result<(), SolverError> {
        match self {
            Integrator::Dopri5(s) => s.set_state(t, y),
            Integrator::Rosenbrock(s) => s.set_state(t, y),
            Integrator::Auto(s) => s.set_state(t, y),
        }
    }
    fn invalidate_derivative(&mut self) {
        match self {
            Integrator::Dopri5(s) => s.invalidate_derivative(),
            Integrator::Rosenbrock(s) => s.invalidate_derivative(),
            Integrator::Auto(s) => s.invalidate_derivative(),
        }
    }
    fn stats(&self) -> SolverStats {
        match self {
            Integrator::Dopri5(s) => s.stats(),
            Integrator::Rosenbrock(s) => s.stats(),
            Integrator::Auto(s) => s.stats(),
        }
    }
    fn next_step_size(&self) -> f64 {
        match self {
            Integrator::Dopri5(s) => s.next_step_size(),
            Integrator::Rosenbrock(s) => s.next_step_size(),
            Integrator::Auto(s) => s.next_step_size(),
        }
    }
    fn options(&self) -> &SolverOptions {
        match self {
            Integrator::Dopri5(s) => s.options(),
            Integrator::Rosenbrock(s) => s.options(),
            Integrator::Auto(s) => s.options(),
        }
    }
    fn set_options(&mut self, options: SolverOptions) -> Result<(), SolverError> {
        match self {
            Integrator::Dopri5(s) => s.set_options(options),
            Integrator::Rosenbrock(s) => s.set_options(options),
            Integrator::Auto(s) => s.set_options(options),
        }
    }
}

/// Tolerances and limits of the integrator, common to every method.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolverOptions {
    /// Relative tolerance (dimensionless), > 0. Default 1e-3 (ode45's).
    pub rtol: f64,
    /// Absolute tolerance (units of the state), > 0. Default 1e-6 (ode45's).
    pub atol: f64,
    /// Largest step allowed (s), never exceeded; `None` for no limit.
    pub max_step: Option<f64>,
    /// Initial step (s); `None` to choose it automatically.
    pub initial_step: Option<f64>,
    /// Most steps (accepted + rejected) one stepper may take over its life
    /// before [`SolverError::StepBudgetExhausted`].
    pub max_steps: u64,
    /// Step-size controller of the explicit method ([`Method::Dopri5`]).
    pub controller: StepController,
}

/// How the next step size follows from the error estimate (explicit
/// method).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum StepController {
    /// Gustafsson's PI controller as in Hairer's `dopri5`:
    /// h_new = h · clamp(err^−(0.2 − 0.75β) · err_prev^β · 0.9, 0.2, 10),
    /// β = 0.04; no growth right after a rejection.
    #[default]
    Pi,
    /// The integral (elementary) controller of SciPy's `RK45`:
    /// h_new = h · clamp(0.9 · err^−1/5, 0.2, 10); no growth right after a
    /// rejection.
    Integral,
}

impl Default for SolverOptions {
    fn default() -> Self {
        SolverOptions {
            rtol: 1e-3,
            atol: 1e-6,
            max_step: None,
            initial_step: None,
            max_steps: DEFAULT_MAX_STEPS,
            controller: StepController::Pi,
        }
    }
}

/// Default step budget: far above the ~10⁴ steps of the paper's 60 s run,
/// low enough that a hopelessly stiff scenario stops in seconds.
pub const DEFAULT_MAX_STEPS: u64 = 5_000_000;

/// Counters of the integrator's work.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SolverStats {
    /// Steps whose error estimate passed the tolerance test.
    pub accepted_steps: u64,
    /// Steps that were rejected and retried with a smaller step.
    pub rejected_steps: u64,
    /// Evaluations of the right-hand side, including those of the initial
    /// step selection and of every re-evaluation after an input change.
    pub rhs_evaluations: u64,
    /// Evaluations of the Jacobian ∂f/∂y (implicit and linearly implicit
    /// methods; 0 for Dormand–Prince).
    pub jacobian_evaluations: u64,
    /// LU factorisations of the iteration matrix (0 for Dormand–Prince).
    pub lu_decompositions: u64,
    /// Events located and handled ([`WithEvents`]).
    pub events: u64,
    /// Switches between Dormand–Prince and Rodas5P ([`Method::Auto`]; 0
    /// otherwise).
    pub method_switches: u64,
    /// Integrated time (s) spent on the stiff method: all of it for
    /// [`Method::Rodas5p`], the stiff stretches for [`Method::Auto`], 0 for
    /// [`Method::Dopri5`].
    pub stiff_time: f64,
}

/// The work of two steppers together (every counter and the stiff time
/// summed), e.g. the two methods of [`Method::Auto`].
impl std::ops::Add for SolverStats {
    type Output = SolverStats;
    fn add(self, b: SolverStats) -> SolverStats {
        SolverStats {
            accepted_steps: self.accepted_steps + b.accepted_steps,
            rejected_steps: self.rejected_steps + b.rejected_steps,
            rhs_evaluations: self.rhs_evaluations + b.rhs_evaluations,
            jacobian_evaluations: self.jacobian_evaluations + b.jacobian_evaluations,
            lu_decompositions: self.lu_decompositions + b.lu_decompositions,
            events: self.events + b.events,
            method_switches: self.method_switches + b.method_switches,
            stiff_time: self.stiff_time + b.stiff_time,
        }
    }
}

/// What to do when `method` exhausted its step budget.
fn budget_hint(method: Method) -> &'static str {
    match method {
        Method::Auto => {
            "with \"auto\" (Dormand–Prince and Rodas5P together): raise solver.max_steps, loosen solver.rtol, or set solver.method = \"stiff\""
        }
        Method::Dopri5 => {
            "with Dormand–Prince: the run is stiff (its steps are bound by stability, not accuracy); set solver.method = \"stiff\" (or \"auto\"), or raise solver.max_steps"
        }
        Method::Rodas5p => {
            "with the stiff method (Rodas5P): the tolerance is too tight or the solution too rough; loosen solver.rtol or raise solver.max_steps"
        }
    }
}

/// Why the integrator stopped before reaching the requested time, or
/// refused a request.
#[derive(Debug, Clone, Copy, PartialEq, Error)]
pub enum SolverError {
    /// The controller asked for a step too small to change `t` in floating
    /// point: the problem is too stiff for an explicit method at this
    /// tolerance, or the solution is blowing up.
    #[error("step size {step:e} s too small at t = {} s (problem too stiff for the tolerance, e.g. gains too high, or the solution blows up)", Compact(*.time))]
    StepSizeTooSmall {
        /// Time reached (s).
        time: f64,
        /// The step that was asked for (s).
        step: f64,
    },
    /// The state or its derivative became NaN or infinite, and no shorter
    /// step avoids it.
    #[error("non-finite state or derivative at t = {} s (the solution diverged)", Compact(*.time))]
    NonFiniteState {
        /// Time reached (s): the last finite state, where the stepper stays.
        time: f64,
    },
    /// More steps than [`SolverOptions::max_steps`] were taken.
    #[error("step budget of {max_steps} steps exhausted at t = {} s {}", Compact(*.time), budget_hint(*.method))]
    StepBudgetExhausted {
        /// Time reached (s).
        time: f64,
        /// The budget.
        max_steps: u64,
        /// The method that was running when the budget ran out.
        method: Method,
    },
    /// A requested time lies before the current time (or is NaN).
    #[error(
        "cannot go back in time: requested t = {} s but the integrator is at t = {} s",
        Compact(*.requested),
        Compact(*.time)
    )]
    TimeInPast {
        /// Time reached (s).
        time: f64,
        /// Time requested (s).
        requested: f64,
    },
    /// Dense output or a truncation asked for a time outside the last
    /// accepted step.
    #[error(
        "t = {} s lies outside the last step [{}, {}] s: the continuous extension does not extrapolate",
        Compact(*.requested),
        Compact(*.start),
        Compact(*.end)
    )]
    OutsideLastStep {
        /// Time requested (s).
        requested: f64,
        /// Start of the last accepted step (s).
        start: f64,
        /// End of the last accepted step (s).
        end: f64,
    },
    /// A state or output slice of the wrong length.
    #[error("state length {found} does not match the system dimension {expected}")]
    DimensionMismatch {
        /// The system's dimension.
        expected: usize,
        /// The length given.
        found: usize,
    },
    /// An event function returned NaN or an infinite value.
    #[error("event function {index} is not finite at t = {} s", Compact(*.time))]
    NonFiniteEvent {
        /// Index of the event function.
        index: usize,
        /// Time of the evaluation (s).
        time: f64,
    },
    /// Options out of range (tolerances ≤ 0, non-finite values …).
    #[error("invalid solver option: {0}")]
    InvalidOptions(&'static str),
    /// A requested time so far ahead that the step budget cannot reach it
    /// even if the steps grew 10⁹-fold (e.g. `advance_to(1e308)`):
    /// refused before the budget is spent.
    #[error("t = {} s cannot be reached from t = {} s: at the current step of {} s that takes about {} steps, more than 10⁹ × the {remaining} steps left in the budget (solver.max_steps); ask for an earlier time or raise solver.max_steps", Compact(*.requested), Compact(*.time), Compact(*.step), crate::display::Count(*.steps_needed))]
    Unreachable {
        /// Time reached (s).
        time: f64,
        /// Time requested (s).
        requested: f64,
        /// The current step size (s).
        step: f64,
        /// Steps needed at that size.
        steps_needed: f64,
        /// Steps left in the budget.
        remaining: u64,
    },
    /// The simulation ended at an event whose action is
    /// [`EventAction::Stop`] (e.g. the end of a course with
    /// `guidance.stop_at_end`) and was asked to go on: the stop is latched
    /// until the state or the guidance is replaced.
    #[error("the run has ended at t = {} s at an event that stops it (e.g. the end of the course with guidance.stop_at_end); replace the state or the guidance to go on", Compact(*.time))]
    Stopped {
        /// Time the run ended (s).
        time: f64,
    },
}

/// Checks the options common to every method: tolerances finite and
/// positive, step limits finite and positive, a budget of at least one
/// step.
pub(crate) fn validate_options(options: &SolverOptions) -> Result<(), SolverError> {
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

/// Checks a point a stepper starts from or is set to: `y` of the system's
/// dimension, `t` and every entry of `y` finite.
pub(crate) fn check_point(dim: usize, t: f64, y: &[f64]) -> Result<(), SolverError> {
    if y.len() != dim {
        return Err(SolverError::DimensionMismatch {
            expected: dim,
            found: y.len(),
        });
    }
    if !t.is_finite() || y.iter().any(|v| !v.is_finite()) {
        return Err(SolverError::NonFiniteState { time: t });
    }
    Ok(())
}

/// The next representable f64 above a non-negative finite `x`.
pub(crate) fn next_up(x: f64) -> f64 {
    if x == 0.0 {
        f64::from_bits(1)
    } else {
        f64::from_bits(x.to_bits() + 1)
    }
}

#[cfg(test)]
mod wrapper_tests {
    use super::*;

    /// The names of the `fn`s directly inside the block that starts at the
    /// first occurrence of `opening` in this file.
    fn functions_in(opening: &str) -> Vec<String> {
        let source = include_str!("mod.rs");
        let start = source.find(opening).expect("block") + opening.len();
        let mut depth = 1;
        let mut names = Vec::new();
        let mut rest = &source[start..];
        while depth > 0 {
            let next = rest.find(['{', '}', '\n']).expect("closed block");
            let line_part = &rest[..next];
            if depth == 1 {
                if let Some(i) = line_part.find("fn ") {
                    let name: String = line_part[i + 3..]
                        .chars()
                        .take_while(|c| c.is_alphanumeric() || *c == '_')
                        .collect();
                    if !line_part.trim_start().starts_with("//") {
                        names.push(name);
                    }
                }
            }
            match rest.as_bytes()[next] {
                b'{' => depth += 1,
                b'}' => depth -= 1,
                _ => {}
            }
            rest = &rest[next + 1..];
        }
        names.sort();
        names.dedup();
        names
    }

    /// Every hook of `OdeSystem` has its forwarding in the blanket
    /// implementation for `SystemWrapper`: adding a hook to the trait
    /// without forwarding it fails here.
    #[test]
    fn every_hook_is_forwarded() {
        let hooks = functions_in("pub trait OdeSystem {");
        let forwarded = functions_in("impl<W: SystemWrapper> OdeSystem for W {");
        assert!(hooks.len() >= 9, "{hooks:?}");
        assert!(hooks.contains(&"jacobian".to_string()));
        assert_eq!(hooks, forwarded);
    }

    /// Counts each hook it is asked, and answers recognisably.
    #[derive(Default)]
    struct Recorder {
        calls: std::collections::BTreeMap<&'static str, f64>,
    }

    impl Recorder {
        fn called(&mut self, hook: &'static str, t: f64) {
            self.calls.insert(hook, t);
        }
    }

    impl OdeSystem for Recorder {
        fn dimension(&self) -> usize {
            4
        }
        fn rhs(&mut self, t: f64, _: &[f64], dydt: &mut [f64]) {
            self.called("rhs", t);
            dydt.fill(1.0);
        }
        fn event_count(&self) -> usize {
            3
        }
        fn event_values(&mut self, t: f64, _: &[f64], g: &mut [f64]) {
            self.called("event_values", t);
            g.fill(2.0);
        }
        fn event_direction(&self, _: usize) -> EventDirection {
            EventDirection::Falling
        }
        fn handle_event(&mut self, _: usize, t: f64, _: &mut [f64]) -> EventAction {
            self.called("handle_event", t);
            EventAction::Stop
        }
        fn kinematic_split(&self) -> Option<usize> {
            Some(2)
        }
        fn is_independent_of(&self, index: usize) -> bool {
            index == 1
        }
        fn jacobian(
            &mut self,
            t: f64,
            _: &[f64],
            _: &[f64],
            _: usize,
            jacobian: &mut [f64],
            _: &mut [f64],
        ) -> bool {
            self.called("jacobian", t);
            jacobian.fill(3.0);
            true
        }
    }

    struct Shifted {
        inner: Recorder,
        prepared: u32,
    }

    impl SystemWrapper for Shifted {
        type Inner = Recorder;
        fn inner(&self) -> &Recorder {
            &self.inner
        }
        fn inner_mut(&mut self) -> &mut Recorder {
            &mut self.inner
        }
        fn inner_time(&self, t: f64) -> f64 {
            t + 100.0
        }
        fn prepare(&mut self, _: f64, _: &[f64]) -> bool {
            self.prepared += 1;
            true
        }
    }

    /// Each hook answered through the wrapper is the inner system's, at the
    /// inner system's time.
    #[test]
    fn a_wrapper_answers_every_hook_with_the_inner_systems_answer() {
        let mut w = Shifted {
            inner: Recorder::default(),
            prepared: 0,
        };
        let y = [0.0; 4];
        let mut out = [0.0; 4];
        let mut jac = [0.0; 8];
        let mut dfdt = [0.0; 4];
        assert_eq!(w.dimension(), 4);
        w.rhs(1.0, &y, &mut out);
        assert_eq!(out, [1.0; 4]);
        assert_eq!(w.event_count(), 3);
        let mut g = [0.0; 3];
        w.event_values(2.0, &y, &mut g);
        assert_eq!(g, [2.0; 3]);
        assert_eq!(w.event_direction(0), EventDirection::Falling);
        assert_eq!(w.handle_event(0, 3.0, &mut out), EventAction::Stop);
        assert_eq!(w.kinematic_split(), Some(2));
        assert!(w.is_independent_of(1) && !w.is_independent_of(0));
        assert!(w.jacobian(4.0, &y, &out, 2, &mut jac, &mut dfdt));
        assert_eq!(jac, [3.0; 8]);
        assert_eq!(w.prepared, 2, "prepared before rhs and jacobian");
        let times: Vec<(&str, f64)> = w.inner.calls.iter().map(|(k, v)| (*k, *v)).collect();
        assert_eq!(
            times,
            vec![
                ("event_values", 102.0),
                ("handle_event", 103.0),
                ("jacobian", 104.0),
                ("rhs", 101.0)
            ]
        );
    }
}
