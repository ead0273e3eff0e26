//! # snake-core
//!
//! The planar wheel-less snake robot of Baysal & Altas (2020), after
//! Liljebäck et al. (2012): n rigid links joined by n − 1 motorised joints,
//! moving on the ground under anisotropic viscous friction, driven by a
//! serpenoid gait through PD joint control; and the adaptive
//! Dormand–Prince 5(4) integrator that solves it.
//!
//! This crate is the numerical core only: no file formats, no I/O, no
//! `unsafe` (`#![forbid(unsafe_code)]`), and no dependencies beyond
//! nalgebra and thiserror (a test, `tests/core_is_numerics.rs`, reads its
//! manifest). Scenarios (TOML, validation, overrides, warnings) are
//! `snake-scenario`, which builds a [`SnakeModel`] and a [`Simulation`]
//! from one; the trajectory CSV writer and output files are `snake-io`.
//! A [`Simulation`] steps a model and delivers [`Observation`]s at the
//! output times.
//!
//! ```
//! use snake_core::{Controller, Friction, MetricsWindow, Robot, RobotParams};
//! use snake_core::{Serpenoid, Simulation, SnakeModel, SolverOptions};
//!
//! let robot = Robot::new(RobotParams::PAPER).unwrap();
//! let model = SnakeModel::new(robot, Friction::PAPER, Serpenoid::PAPER, Controller::PAPER);
//! let state = vec![0.0; model.layout().dimension()];
//! let mut sim = Simulation::new(model, 0.0, &state, SolverOptions::default()).unwrap();
//! let window = MetricsWindow::last_periods(0.0, 6.0, sim.model().gait().period(), None);
//! let times: Vec<f64> = (0..=12).map(|k| 0.5 * k as f64).collect();
//! let mut samples = Vec::new();
//! let report = sim.run(&times[..], Some(window), &mut samples).unwrap();
//! assert_eq!(samples.len(), 13);
//! assert!(report.metrics.unwrap().mean_forward_velocity > 0.0);
//! ```

#![forbid(unsafe_code)]

pub mod actuator;
pub mod banded;
pub mod batch;
pub mod control;
pub mod display;
pub mod dynamics;
pub mod friction;
pub mod gait;
pub mod guidance;
pub mod integrate;
pub mod jacobian;
pub mod metrics;
pub mod robot;
pub mod simulation;
pub mod world;

pub use control::Controller;
pub use dynamics::{Formulation, LengthError, Observation, SnakeModel, StateLayout};
pub use friction::{CoulombFriction, Friction, ViscousFriction};
pub use gait::{GaitForm, GaitKind, Serpenoid};
pub use integrate::{
    DormandPrince, Integrator, Method, OdeSystem, SolverError, SolverOptions, SolverStats,
    StepController, Stepper,
};
pub use metrics::{EarlyEnd, Metrics, MetricsAccumulator, MetricsWindow, MetricsWindowError};
pub use robot::{Robot, RobotError, RobotParams};
pub use simulation::{
    DiscardSamples, Drive, RunError, RunReport, SampleSink, Simulation, TimeGrid, TorqueLaw,
};
