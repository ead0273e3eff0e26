//! Core objects built from a validated scenario: a [`Simulation`] from its
//! start ([`FromScenario`]), a changed scenario applied to a running one
//! ([`ApplyScenario`]), a batched-lanes case ([`BatchFromScenario`]).
//!
//! These are traits implemented here, not inherent methods of the core's
//! types, because the core knows nothing of scenarios; with the trait in
//! scope a call reads as before:
//!
//! ```
//! use snake_core::Simulation;
//! use snake_scenario::{FromScenario, Scenario};
//!
//! let paper = Scenario::paper().into_valid("paper").unwrap();
//! let mut sim = Simulation::from_scenario(&paper).unwrap();
//! sim.advance_to(1.0).unwrap();
//! assert_eq!(sim.time(), 1.0);
//! ```

use snake_core::batch::{BatchCase, NotBatched};
use snake_core::{Method, MetricsWindow, Simulation, SolverError, TimeGrid};

use crate::scenario::{OutputTimes, ValidScenario};

impl TimeGrid for OutputTimes {
    fn count(&self) -> u64 {
        self.len()
    }
    fn at(&self, index: u64) -> f64 {
        self.time(index)
    }
}

/// A core object built from a validated scenario.
pub trait FromScenario: Sized {
    /// Why it cannot be built (what the integrator itself refuses; the
    /// scenario is already validated by type).
    type Error;

    /// The object of `scenario` (see the implementations).
    fn from_scenario(scenario: &ValidScenario) -> Result<Self, Self::Error>;
}

impl FromScenario for Simulation {
    type Error = SolverError;

    /// The scenario's model from its start (`[initial]`: straight, at rest)
    /// at t = 0, integrated by its `solver.method`, with its g for the cost
    /// of transport. The scenario is validated by type (see
    /// [`Scenario::into_valid`](crate::Scenario::into_valid)); an error is
    /// left only for what the integrator itself refuses.
    fn from_scenario(scenario: &ValidScenario) -> Result<Simulation, SolverError> {
        let model = scenario.build_model();
        let state = scenario.initial_state(&model);
        let mut simulation = Simulation::with_method(
            model,
            0.0,
            &state,
            scenario.solver_options(),
            scenario.method(),
        )?;
        simulation.set_gravity(scenario.friction.gravity);
        Ok(simulation)
    }
}

/// A changed scenario applied to a running simulation.
pub trait ApplyScenario {
    /// Applies a changed scenario to the running simulation without
    /// restarting it: friction, gait, controller, actuator, joint stops,
    /// world, guidance and solver options take effect from the current
    /// time (so does `solver.dynamics`, which changes nothing but the
    /// speed; another `solver.method` starts a stepper of that method at
    /// the current state, as a fresh simulation would, and
    /// [`Simulation::stats`] keeps counting across it). The robot (`[robot]`) and the
    /// state's layout (the actuator's lag on or off, ILOS on or off) cannot
    /// change under a running simulation: if they differ, nothing is applied and
    /// `Ok(false)` says that a restart (e.g. [`FromScenario::from_scenario`])
    /// is needed. `[simulation]` is not used here.
    fn apply_scenario(&mut self, scenario: &ValidScenario) -> Result<bool, SolverError>;
}

impl ApplyScenario for Simulation {
    fn apply_scenario(&mut self, scenario: &ValidScenario) -> Result<bool, SolverError> {
        if scenario.robot_params() != *self.model().robot().params() {
            return Ok(false);
        }
        let built = scenario.build_model();
        if built.layout() != self.model().layout() {
            return Ok(false);
        }
        self.set_solver_options(scenario.solver_options())?;
        // g lives once: the friction's and the cost of transport's.
        self.set_gravity(scenario.friction.gravity);
        let model = self.model_mut();
        model.set_friction(scenario.friction_model());
        model.set_gait(scenario.serpenoid());
        model.set_controller(scenario.joint_controller());
        model.set_torque_limit(scenario.controller.max_torque);
        model.set_actuator(*built.actuator());
        model.set_joint_stops(built.joint_stops().copied());
        model.set_ramp(built.ramp());
        model.set_formulation(scenario.formulation());
        // The world (issue 26): rebuilt only when it changed (`model_mut`
        // has already made the stepper re-evaluate the derivative).
        let world = scenario.world_spec();
        if world.as_ref() != model.world().map(snake_core::world::World::spec) {
            model.set_world(world);
        }
        // Guidance: an unchanged law keeps its active segment; a changed
        // one starts on its path from the current state.
        let mut law = scenario.guidance_law();
        if let (Some(new), Some(old)) = (law.as_mut(), self.model().guidance()) {
            new.set_segment(old.segment());
        }
        if law.as_ref() != self.model().guidance() {
            self.set_guidance(law);
        }
        self.set_method(scenario.method(), scenario.solver_options())?;
        Ok(true)
    }
}

/// A batched-lanes case built from a validated scenario.
pub trait BatchFromScenario: Sized {
    /// The run of `scenario` from its start over its output grid, with the
    /// metrics over `window`: what [`FromScenario::from_scenario`] followed
    /// by [`Simulation::run`] with a sink that discards its samples
    /// computes. A case the batched path does not cover (another method,
    /// event functions) is [`NotBatched::Uncovered`].
    fn from_scenario(
        scenario: &ValidScenario,
        window: Option<MetricsWindow>,
    ) -> Result<Self, NotBatched>;
}

impl BatchFromScenario for BatchCase {
    fn from_scenario(
        scenario: &ValidScenario,
        window: Option<MetricsWindow>,
    ) -> Result<BatchCase, NotBatched> {
        if scenario.method() != Method::Dopri5 {
            return Err(NotBatched::Uncovered("solver.method other than dopri5"));
        }
        let model = scenario.build_model();
        let state = scenario.initial_state(&model);
        let gravity = scenario.friction.gravity;
        BatchCase::new(
            model,
            0.0,
            &state,
            scenario.solver_options(),
            &scenario.output_times(),
            window,
            gravity,
        )
    }
}
