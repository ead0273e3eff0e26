//! Scenario files (TOML): every parameter of a run, validated, with the
//! paper's values as defaults, and `section.key=value` overrides.
//!
//! ```
//! use snake_scenario::Scenario;
//!
//! let text = "[friction]\ncn = 5.0\n";
//! let scenario = Scenario::from_toml_str(text, "inline.toml")
//!     .unwrap()
//!     .with_override_str("robot.links=7", "--set")
//!     .unwrap();
//! assert_eq!(scenario.friction.cn, 5.0);
//! assert_eq!(scenario.robot.links, 7);
//! assert_eq!(scenario.friction.ct, 0.5); // the paper's value
//! ```
//!
//! Layout: one file per section (`robot.rs`, `friction.rs`, `gait.rs`,
//! `controller.rs`, `initial.rs`, `guidance.rs`, `solver.rs`, `simulation.rs`,
//! `metrics.rs`) holds its keys' types, defaults, range checks and allowed
//! values in words; `validate.rs` runs them in order and adds the rules
//! that join sections; `overrides.rs` holds `section.key=value` overrides
//! and the error text (nearest keys and names); `file.rs` bounded file
//! reading; `output_times.rs` the output grid; `valid.rs` the validated
//! type; `warnings.rs` the settings that do nothing
//! ([`Scenario::warnings`]). A new section is one new file, plus its field
//! in [`Scenario`], its keys in [`KEYS`] and its name in the section list
//! (a test checks that `KEYS` matches what a scenario serialises). Every
//! key has one entry in `keys.rs` ([`KEY_DOCS`]: meaning, unit, range),
//! from which the reference page, `snake-cli keys` and the JSON Schema are
//! generated; a test fails for a key without one.

mod actuator;
mod controller;
mod file;
mod friction;
mod gait;
mod guidance;
mod initial;
mod integer;
mod keys;
mod metrics;
mod output_times;
mod overrides;
mod robot;
mod simulation;
mod solver;
mod valid;
mod validate;
mod warnings;
mod world;

pub use actuator::{ActuatorSection, JointsSection, MAX_TIME_SECONDS};
pub use controller::{ControllerKind, ControllerSection};
pub use file::{read_bounded, read_text_bounded, MAX_INPUT_BYTES};
pub use friction::{FrictionModel, FrictionSection};
pub use gait::{AppliedTo, GaitSection};
pub use guidance::{GuidanceKind, GuidanceSection};
pub use initial::InitialSection;
pub use integer::{integer, integral_float, optional_integer};
pub use keys::{key_doc, Allowed, KeyDoc, KEY_DOCS};
pub use metrics::{check_periods, MetricsSection, MAX_PERIODS};
pub use output_times::{OutputTimes, OutputTimesError};
use overrides::{fmt_f64, key_line, parse_error, value_text};
pub use overrides::{
    nearest_key, nearest_keys, parse_override, plain_toml_error, plain_words, ScenarioError,
};
pub use robot::RobotSection;
pub use simulation::SimulationSection;
pub use solver::{DynamicsName, MethodName, SolverSection, StepControllerName};
pub use valid::ValidScenario;
pub use validate::allowed_values;
use validate::Check;
pub use warnings::ScenarioWarning;
pub use world::{
    is_nested_key, nested_value, ContactSection, LatticeSection, ObstacleEntry, ObstaclesSection,
    PatchEntry, PatchShape, TerrainSection, WallEntry, DEFAULT_LINK_RADIUS, MAX_OBSTACLES,
    MAX_STIFFNESS, MAX_WALLS_OR_PATCHES,
};

use std::path::Path;

use serde::{Deserialize, Serialize};
use thiserror::Error;

use snake_core::control::Controller;
use snake_core::display::{Compact, Count};
use snake_core::dynamics::{Formulation, SnakeModel};
use snake_core::friction::{CoulombFriction, Friction, ViscousFriction};
pub use snake_core::gait::GaitKind;
use snake_core::gait::{GaitForm, Serpenoid};
use snake_core::integrate::{Method, SolverOptions, StepController, DEFAULT_MAX_STEPS};
use snake_core::metrics::MetricsWindow;
use snake_core::robot::{Robot, RobotParams};
use snake_io::record::{column_count_with, GuidanceColumns};

/// Most links a scenario may have.
pub const MAX_LINKS: i64 = 10_000;

/// Most links the dense reduced form (`solver.dynamics = "reduced"`) may
/// have: it builds n×n matrices and solves them at every evaluation
/// (about 0.15 s per evaluation at 1000 links).
pub const MAX_REDUCED_LINKS: i64 = 1_000;

/// Most output samples (CSV rows) a written trajectory may have (a run's
/// CSV, a sweep's `--keep`, Python's arrays; see
/// [`Scenario::check_output_size`]). A run that keeps only its summary is
/// not limited by it.
pub const MAX_SAMPLES: u64 = 10_000_000;

/// Most samples an output grid may have: 2⁵³, beyond which consecutive
/// times k·Δt cannot be told apart in f64.
pub const MAX_GRID_SAMPLES: u64 = 1 << 53;

/// Most output values (rows × columns) a written trajectory may have
/// (about 4 GB of CSV).
pub const MAX_OUTPUT_VALUES: u64 = 200_000_000;

/// Smallest relative tolerance accepted (a hundred times f64's epsilon).
pub const MIN_RTOL: f64 = 100.0 * f64::EPSILON;

/// Largest |ω| of `gait.angular_frequency` (rad/s): a gait period of
/// 2π/10⁴ s ≈ 0.6 ms. Faster gaits leave no gait period the integrator and
/// the metrics window can resolve (at ω = 10³⁰⁰ a period is below the
/// spacing of floating-point times).
pub const MAX_ANGULAR_FREQUENCY: f64 = 1e4;

/// Largest m·l²/J of a link (`robot.mass`·`robot.half_length`²/`robot.inertia`):
/// a uniform rod has 3, a dumbbell 1. A link far lighter in rotation makes
/// the rotational time scale so short that the run cannot finish; the
/// bound is 10⁶, i.e. J ≥ 10⁻⁶·m·l².
pub const MAX_MASS_LENGTH_SQUARED_OVER_INERTIA: f64 = 1e6;

/// An angle in degrees reduced to (−360, 360) when it lies outside it,
/// exactly (the remainder of a division by 360 is exact in floating
/// point); smaller angles are returned unchanged. A heading of 10³⁰⁰°
/// converted to radians without it would be a number whose sine and
/// cosine carry no information.
pub fn wrap_degrees(angle: f64) -> f64 {
    if angle.abs() < 360.0 {
        angle
    } else {
        angle % 360.0
    }
}

/// A complete, validated description of one run. Every field has the
/// paper's value by default (`Scenario::default()` is the paper's scenario).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct Scenario {
    /// `[robot]`.
    pub robot: RobotSection,
    /// `[friction]`.
    pub friction: FrictionSection,
    /// `[gait]`.
    pub gait: GaitSection,
    /// `[controller]`.
    pub controller: ControllerSection,
    /// `[solver]`.
    pub solver: SolverSection,
    /// `[simulation]`.
    pub simulation: SimulationSection,
    /// `[metrics]`.
    pub metrics: MetricsSection,
    /// `[initial]`.
    pub initial: InitialSection,
    /// `[guidance]`.
    pub guidance: GuidanceSection,
    /// `[contact]`: the contact law between links and obstacles or walls.
    pub contact: ContactSection,
    /// `[terrain]`: the slope and `[[terrain.patch]]` friction patches.
    pub terrain: TerrainSection,
    /// `[[obstacle]]`: circular obstacles (pegs).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub obstacle: Vec<ObstacleEntry>,
    /// `[obstacles]`: obstacle generators (`[obstacles.lattice]`).
    #[serde(skip_serializing_if = "ObstaclesSection::is_empty")]
    pub obstacles: ObstaclesSection,
    /// `[[wall]]`: half-plane walls.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub wall: Vec<WallEntry>,
    /// `[actuator]`.
    pub actuator: ActuatorSection,
    /// `[joints]`.
    pub joints: JointsSection,
}

/// Every key a scenario accepts, as `section.key`.
pub const KEYS: &[&str] = &[
    "robot.links",
    "robot.half_length",
    "robot.mass",
    "robot.inertia",
    "friction.model",
    "friction.ct",
    "friction.cn",
    "friction.mu_t",
    "friction.mu_n",
    "friction.gravity",
    "friction.smoothing_velocity",
    "friction.link_torque",
    "gait.kind",
    "gait.applied_to",
    "gait.amplitude_deg",
    "gait.angular_frequency",
    "gait.phase_shift_deg",
    "gait.offset_deg",
    "gait.ramp_time",
    "controller.kind",
    "controller.kp",
    "controller.kd",
    "controller.max_torque",
    "solver.rtol",
    "solver.atol",
    "solver.max_step",
    "solver.max_steps",
    "solver.step_controller",
    "solver.dynamics",
    "solver.method",
    "simulation.duration",
    "simulation.output_interval",
    "metrics.periods",
    "initial.px",
    "initial.py",
    "initial.heading_deg",
    "guidance.kind",
    "guidance.heading_deg",
    "guidance.waypoints",
    "guidance.lookahead",
    "guidance.heading_gain",
    "guidance.max_offset_deg",
    "guidance.stop_at_end",
    "robot.radius",
    "contact.stiffness",
    "contact.damping",
    "contact.friction",
    "terrain.slope_deg",
    "terrain.downhill_deg",
    "guidance.integral_gain",
    "actuator.stall_torque",
    "actuator.no_load_speed",
    "actuator.max_power",
    "actuator.time_constant",
    "joints.max_angle_deg",
    "joints.stop_stiffness",
    "joints.stop_damping",
];

/// The section names.
const SECTIONS: [&str; 13] = [
    "robot",
    "friction",
    "gait",
    "controller",
    "solver",
    "simulation",
    "metrics",
    "initial",
    "guidance",
    "contact",
    "terrain",
    "actuator",
    "joints",
];

impl Scenario {
    /// The paper's scenario (Tables I and II), 60 s at 0.01 s output.
    pub fn paper() -> Scenario {
        Scenario::default()
    }

    /// Parses and validates TOML text; `source_name` (usually the path)
    /// appears in error messages.
    pub fn from_toml_str(text: &str, source_name: &str) -> Result<Scenario, ScenarioError> {
        let scenario: Scenario =
            toml::from_str(text).map_err(|e| parse_error(source_name, text, &e))?;
        scenario.validate(source_name).map_err(|e| match e {
            // Point at the line that sets the offending key, compiler style.
            ScenarioError::Invalid {
                source_name,
                key,
                value,
                reason,
            } => ScenarioError::Invalid {
                source_name: match key_line(text, &key).or_else(|| world::key_line(text, &key)) {
                    Some(line) => format!("{source_name}:{line}"),
                    None => source_name,
                },
                key,
                value,
                reason,
            },
            other => other,
        })?;
        Ok(scenario)
    }

    /// The robot's parameters.
    pub fn robot_params(&self) -> RobotParams {
        RobotParams {
            // Negative counts become 0 (refused), never a wrapped huge n.
            links: usize::try_from(self.robot.links).unwrap_or(0),
            half_length: self.robot.half_length,
            mass: self.robot.mass,
            inertia: self.robot.inertia,
        }
    }

    /// The gait in radians.
    pub fn serpenoid(&self) -> Serpenoid {
        let g = &self.gait;
        Serpenoid {
            kind: g.kind,
            form: match g.applied_to {
                AppliedTo::Links => GaitForm::Links,
                AppliedTo::Joints => GaitForm::Joints,
            },
            amplitude: g.amplitude_deg.to_radians(),
            angular_frequency: g.angular_frequency,
            phase_shift: g.phase_shift_deg.to_radians(),
            offset: g.offset_deg.to_radians(),
        }
    }

    /// The ground friction model (`[friction]`).
    pub fn friction_model(&self) -> Friction {
        friction_of(&self.friction)
    }

    /// The start (`[initial]`) as a state of `model`: straight, at rest,
    /// CM at (px, py), every link at the heading.
    pub fn initial_state(&self, model: &SnakeModel) -> Vec<f64> {
        let i = &self.initial;
        model.initial_state(i.px, i.py, wrap_degrees(i.heading_deg).to_radians())
    }

    /// The joint controller.
    pub fn joint_controller(&self) -> Controller {
        let (kp, kd) = (self.controller.kp, self.controller.kd);
        match self.controller.kind {
            ControllerKind::Pd => Controller::Pd { kp, kd },
            ControllerKind::PdReferenceRate => Controller::PdReferenceRate { kp, kd },
            ControllerKind::External => Controller::External,
            ControllerKind::FeedbackLinearizing => Controller::FeedbackLinearizing { kp, kd },
        }
    }

    /// The model of this scenario around `robot` (see
    /// [`ValidScenario::build_model`], the only way to build one).
    pub(super) fn model_with(&self, robot: Robot) -> SnakeModel {
        let mut model = SnakeModel::with_formulation(
            robot,
            self.friction_model(),
            self.serpenoid(),
            self.joint_controller(),
            self.formulation(),
        );
        model.set_torque_limit(self.controller.max_torque);
        model.set_actuator(self.actuator.build().unwrap_or_default());
        model.set_joint_stops(self.joints.build().ok().flatten());
        model.set_ramp(snake_core::gait::Ramp {
            time: self.gait.ramp_time,
        });
        model.set_guidance(self.guidance_law());
        model.set_world(self.world_spec());
        model
    }

    /// The robot's length 2nl (m): the default LOS lookahead.
    pub fn robot_length(&self) -> f64 {
        2.0 * self.robot.links as f64 * self.robot.half_length
    }

    /// The guidance columns of this scenario's CSV (after `power`).
    pub fn guidance_columns(&self) -> GuidanceColumns {
        match self.guidance.kind {
            GuidanceKind::None => GuidanceColumns::None,
            GuidanceKind::Heading => GuidanceColumns::Heading,
            GuidanceKind::Path => GuidanceColumns::Path,
            GuidanceKind::IntegralPath => GuidanceColumns::IntegralPath,
        }
    }

    /// The guidance law (`[guidance]`), or `None` without guidance (or for
    /// a `[guidance]` section that does not validate).
    pub fn guidance_law(&self) -> Option<snake_core::guidance::Guidance> {
        self.guidance.build(self.robot_length()).ok().flatten()
    }

    /// The formulation of the dynamics (`solver.dynamics`).
    pub fn formulation(&self) -> Formulation {
        match self.solver.dynamics {
            DynamicsName::Auto => Formulation::Auto,
            DynamicsName::Reduced => Formulation::Reduced,
            DynamicsName::Banded => Formulation::Banded,
        }
    }

    /// The integration method (`solver.method`).
    pub fn method(&self) -> Method {
        self.solver.method.method()
    }

    /// The integrator options.
    pub fn solver_options(&self) -> SolverOptions {
        SolverOptions {
            rtol: self.solver.rtol,
            atol: self.solver.atol,
            max_step: self.solver.max_step,
            initial_step: None,
            max_steps: self.solver.max_steps.max(1) as u64,
            controller: match self.solver.step_controller {
                StepControllerName::Pi => StepController::Pi,
                StepControllerName::Integral => StepController::Integral,
            },
        }
    }

    /// The window the run's metrics average over, for a run from t = 0:
    /// the last `metrics.periods` whole gait periods, or by default the
    /// whole periods in the last third of the run; more periods than fit
    /// is an error (see [`crate::run::metrics_window`], the one rule).
    pub fn metrics_window(&self) -> Result<MetricsWindow, snake_core::metrics::MetricsWindowError> {
        crate::run::metrics_window(self, 0.0, None)
    }

    /// The output times: k·Δt for every k with k·Δt ≤ T, then T itself when
    /// T is not a multiple of Δt (to 1e-9 relative), so the first sample is
    /// at 0 and the last at T.
    ///
    /// For a scenario that does not validate (a duration or interval that
    /// is not a finite number > 0, an interval longer than the duration),
    /// which validation refuses, the grid is the single time 0.
    pub fn output_times(&self) -> OutputTimes {
        OutputTimes::new(self.simulation.duration, self.simulation.output_interval)
            .unwrap_or(OutputTimes::START_ONLY)
    }

    /// The scenario as TOML text (all keys explicit).
    pub fn to_toml_string(&self) -> String {
        toml::to_string(self).expect("a scenario always serialises")
    }
}

/// The ground friction model of a `[friction]` table.
fn friction_of(f: &FrictionSection) -> Friction {
    let viscous = ViscousFriction {
        tangential: f.ct,
        normal: f.cn,
        link_torque: f.link_torque,
    };
    let coulomb = CoulombFriction {
        mu_t: f.mu_t,
        mu_n: f.mu_n,
        gravity: f.gravity,
        smoothing_velocity: f.smoothing_velocity,
    };
    match f.model {
        FrictionModel::Viscous => Friction::Viscous(viscous),
        FrictionModel::Coulomb => Friction::Coulomb(coulomb),
        FrictionModel::ViscousCoulomb => Friction::ViscousCoulomb(viscous, coulomb),
    }
}
