//! # snake-scenario
//!
//! Scenario files (TOML) of the snake-rs simulator: every parameter of a
//! run with the paper's values as defaults ([`Scenario`]), its validation
//! into a [`ValidScenario`] (errors that name the source, the key, the
//! value and what is allowed: [`ScenarioError`]), the key registry
//! ([`KEY_DOCS`]), `section.key=value` overrides and the warnings about
//! settings that do nothing ([`ScenarioWarning`]); and what builds the
//! core's objects from a validated scenario ([`FromScenario`],
//! [`ApplyScenario`], [`BatchFromScenario`]) and runs it ([`run`]).
//!
//! Data flows one way: TOML → [`Scenario`] → [`ValidScenario`] → a
//! `snake_core::Simulation` → samples → `snake_io::record::CsvWriter`.
//!
//! ```
//! use snake_core::{MetricsWindow, Simulation};
//! use snake_scenario::{FromScenario, Scenario};
//!
//! let mut scenario = Scenario::paper();
//! scenario.simulation.duration = 6.0;
//! scenario.simulation.output_interval = 0.5;
//! let scenario = scenario.into_valid("example").unwrap();
//! let mut sim = Simulation::from_scenario(&scenario).unwrap();
//! let window = MetricsWindow::last_periods(0.0, 6.0, sim.model().gait().period(), None);
//! let mut samples = Vec::new();
//! let report = sim.run(&scenario.output_times(), Some(window), &mut samples).unwrap();
//! assert_eq!(samples.len(), 13);
//! assert!(report.metrics.unwrap().mean_forward_velocity > 0.0);
//! ```

#![forbid(unsafe_code)]

mod build;
pub mod run;
mod scenario;

pub use build::{ApplyScenario, BatchFromScenario, FromScenario};
pub use scenario::*;
