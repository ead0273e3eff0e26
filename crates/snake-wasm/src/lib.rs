//! # snake-wasm
//!
//! WebAssembly bindings of snake-rs for the browser page in `web/` and for
//! Node. A thin adapter: all physics, validation and integration live in
//! `snake-core`; this crate only converts between JS values and the core's
//! types.
//!
//! Two layers:
//! - [`LiveSimulation`]: plain Rust (testable natively), a scenario and the
//!   core [`snake_core::Simulation`] running it, with live parameter changes;
//! - [`Simulation`] (exported to JS as `Simulation`): the wasm-bindgen shim,
//!   camelCase methods, errors as JS `Error`s.
//!
//! ## Two ways to advance time
//! - `advanceTo(t)` lands exactly on `t` (the last step is shortened), so
//!   the state shown at an animation frame is the state at that frame's
//!   time and a parameter changed between frames takes effect there. This
//!   changes the step sequence, so a run driven frame by frame agrees with
//!   `snake-cli run` only to the solver tolerance (about 1e-3 relative).
//! - `run(duration?, interval?)` is exactly what `snake-cli run` does:
//!   natural adaptive steps from t = 0, samples at the output times taken
//!   from the continuous extension. Its rows equal the CLI's CSV to
//!   rounding (the node test checks 1e-9).
//!
//! ## What the live page reads besides the state
//! - the forward velocity at every accepted step ([`history`], the plot's
//!   samples) and the metrics of the last whole gait period from the
//!   core's one metrics accumulator ([`period_metrics`]), so that neither
//!   depends on the frame rate;
//! - the ranges of the parameters it exposes ([`ranges`]), enforced here
//!   for every front end of this build;
//! - why a simulation stopped ([`Failure`]);
//! - the cross-track error at every accepted step while following a path
//!   (for the page's e(t) plot), and the core's warnings about settings
//!   that do nothing (`Scenario::warnings`).

pub mod export;
pub mod history;
pub mod period_metrics;
pub mod ranges;

use history::PlotSamples;
use period_metrics::PeriodMetrics;
pub use ranges::MAX_LINKS_WASM;
use snake_core::{Metrics, Observation, SampleSink, SolverError, SolverStats};
use snake_io::record::column_names;
use snake_io::record::TableRow;
use snake_scenario::Scenario;
use snake_scenario::KEYS;
use snake_scenario::{ApplyScenario, FromScenario};
use wasm_bindgen::prelude::*;

/// Source name in the messages of errors raised by `set`.
const SET_SOURCE: &str = "sim.set";

/// A value for [`LiveSimulation::set`], as JS hands it over.
#[derive(Debug, Clone, PartialEq)]
pub enum SetValue {
    /// A JS number. Integral values are passed as TOML integers (so
    /// `robot.links` accepts 7), others as floats.
    Number(f64),
    /// A JS boolean.
    Bool(bool),
    /// A JS string, read like the value of `--set` (`"5"`, `"joints"`).
    Text(String),
}

impl SetValue {
    /// The TOML value the scenario override receives.
    fn to_toml(&self) -> toml::Value {
        match self {
            SetValue::Number(v) => {
                if v.is_finite() && v.fract() == 0.0 && v.abs() < 9.007_199_254_740_992e15 {
                    toml::Value::Integer(*v as i64)
                } else {
                    toml::Value::Float(*v)
                }
            }
            SetValue::Bool(b) => toml::Value::Boolean(*b),
            SetValue::Text(s) => {
                // Like `--set key=value`: a TOML value if it parses as one,
                // otherwise the text itself.
                match toml::from_str::<toml::Table>(&format!("v = {s}")) {
                    Ok(mut t) if t.len() == 1 => t.remove("v").expect("one key"),
                    _ => toml::Value::String(s.trim().to_string()),
                }
            }
        }
    }
}

/// What [`LiveSimulation::set`] did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SetOutcome {
    /// Applied to the running simulation from its current time.
    Applied,
    /// The robot changed: the simulation restarted from rest at t = 0.
    Restarted,
}

/// Why a live simulation stopped: the solver's error and its kind in one
/// word, for a page to word its message.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Failure {
    /// The solver's error.
    pub error: SolverError,
    /// Time reached when it stopped (s): the last accepted step, where the
    /// simulation stays.
    pub time: f64,
}

impl Failure {
    /// `"diverged"` (the state became NaN or infinite), `"too_stiff"` (the
    /// step size underflowed), `"budget"` (`solver.max_steps` spent) or
    /// `"other"`.
    pub fn kind(&self) -> &'static str {
        match self.error {
            SolverError::NonFiniteState { .. } => "diverged",
            SolverError::StepSizeTooSmall { .. } => "too_stiff",
            SolverError::StepBudgetExhausted { .. } => "budget",
            _ => "other",
        }
    }
}

/// A running simulation of a scenario whose parameters can change while it
/// runs. Plain Rust; [`Simulation`] exposes it to JS.
#[derive(Debug, Clone)]
pub struct LiveSimulation {
    scenario: Scenario,
    sim: snake_core::Simulation,
    observation: Observation,
    observation_valid: bool,
    metrics: Option<Metrics>,
    /// v_t at the accepted steps, for the page's plot (with the last
    /// period's mean beside each sample).
    history: PlotSamples,
    /// The core's metrics over each whole gait period (the readouts).
    period_metrics: PeriodMetrics,
    /// Cross-track error e (m) at every accepted step while the guidance
    /// follows a path (restarted when path following starts), for the
    /// page's e(t) plot; `None` otherwise.
    cross_track: Option<PlotSamples>,
    plot_interval: f64,
    failure: Option<Failure>,
}

/// Energy readouts over the last whole gait period, the core's metrics
/// (see [`period_metrics`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LiveEnergy {
    /// Mean net joint power Σ u_i φ̇_i (W).
    pub mean_power: f64,
    /// Mean absolute joint power Σ |u_i φ̇_i| (W).
    pub mean_absolute_power: f64,
    /// Σ|u_i φ̇_i| energy over the period / (n m g · CM displacement over
    /// the period) (dimensionless), the core's `cost_of_transport` over
    /// the period; `None` when the CM did not move.
    pub cost_of_transport: Option<f64>,
}

/// The cross-track error (m) of an observation while the guidance follows
/// a path.
fn path_error(obs: &Observation) -> Option<f64> {
    obs.guidance
        .filter(|_| obs.guidance_path)
        .map(|g| g.cross_track_error)
        .filter(|e| e.is_finite())
}

/// The least distance (m) from (px, py) to the surface of a body whose
/// links (centres `x`, `y` in m, angles `theta` in rad) are capsules of
/// half length `l` and radius `r` (m); negative inside the body.
fn body_clearance_of(x: &[f64], y: &[f64], theta: &[f64], l: f64, r: f64, px: f64, py: f64) -> f64 {
    x.iter()
        .zip(y)
        .zip(theta)
        .map(|((&cx, &cy), &th)| {
            // Distance to the link's axis segment, of half length l.
            let (s, c) = th.sin_cos();
            let (dx, dy) = (px - cx, py - cy);
            let along = (dx * c + dy * s).clamp(-l, l);
            (dx - along * c).hypot(dy - along * s) - r
        })
        .fold(f64::INFINITY, f64::min)
}

/// How far a body of capsules (as in [`body_clearance_of`]) stays on the
/// free side of the wall through `point` whose free side `normal` points
/// to (m; negative: the wall cuts the body); NaN for a zero or non-finite
/// normal.
fn wall_clearance_of(
    x: &[f64],
    y: &[f64],
    theta: &[f64],
    l: f64,
    r: f64,
    point: [f64; 2],
    normal: [f64; 2],
) -> f64 {
    let norm = normal[0].hypot(normal[1]);
    if !(norm.is_finite() && norm > 0.0) {
        return f64::NAN;
    }
    let (nx, ny) = (normal[0] / norm, normal[1] / norm);
    x.iter()
        .zip(y)
        .zip(theta)
        .map(|((&cx, &cy), &th)| {
            // The centre's height over the boundary less the capsule's
            // reach towards it.
            let (s, c) = th.sin_cos();
            nx * (cx - point[0]) + ny * (cy - point[1]) - l * (nx * c + ny * s).abs() - r
        })
        .fold(f64::INFINITY, f64::min)
}

impl LiveSimulation {
    /// A simulation of `scenario` from rest at t = 0. The scenario must lie
    /// in the browser's [`ranges`].
    pub fn new(scenario: Scenario) -> Result<LiveSimulation, String> {
        ranges::check_scenario(&scenario, "scenario")?;
        let valid = scenario.to_valid("scenario").map_err(|e| e.to_string())?;
        let sim = snake_core::Simulation::from_scenario(&valid).map_err(|e| e.to_string())?;
        let mut sim = sim;
        let v0 = sim.model().forward_velocity(sim.state());
        let t0 = sim.time();
        let period_metrics = PeriodMetrics::new(&sim);
        let obs = sim.observe();
        let cross_track = path_error(obs).map(|e| PlotSamples::new(t0, e, f64::NAN));
        Ok(LiveSimulation {
            observation: Observation::new(scenario.robot.links as usize),
            history: PlotSamples::new(t0, v0, f64::NAN),
            period_metrics,
            cross_track,
            scenario,
            sim,
            observation_valid: false,
            metrics: None,
            plot_interval: 0.0,
            failure: None,
        })
    }

    /// Records the step just taken (from the active path segment
    /// `segment_before`) in the period metrics and the plot samples.
    fn record_step(&mut self, segment_before: Option<usize>) -> Result<(), String> {
        self.period_metrics
            .add_step(&self.sim, segment_before)
            .map_err(|e| self.fail(e))?;
        let v = self.sim.model().forward_velocity(self.sim.state());
        let t = self.sim.time();
        let mean = self.mean_forward_velocity().unwrap_or(f64::NAN);
        self.history.push(t, v, mean);
        // The observation (O(n)) only while following a path.
        let error = match self.sim.model().guidance_segment() {
            Some(_) => path_error(self.sim.observe()),
            None => None,
        };
        match (error, self.cross_track.as_mut()) {
            (Some(e), Some(history)) => history.push(t, e, f64::NAN),
            (Some(e), None) => {
                let mut history = PlotSamples::new(t, e, f64::NAN);
                history.set_interval(self.plot_interval);
                self.cross_track = Some(history);
            }
            (None, _) => self.cross_track = None,
        }
        self.observation_valid = false;
        Ok(())
    }

    /// Cross-track-error samples for a plot since the last call while the
    /// guidance follows a path: `[t, e, t, e, …]` (s, m), at the accepted
    /// solver steps, at most one per [`set_plot_interval`](Self::set_plot_interval)
    /// of simulated time; empty without path following. A new run of path
    /// following (guidance switched to `"path"`, a restart) starts with a
    /// sample at its first step.
    pub fn take_cross_track_samples(&mut self) -> Vec<f64> {
        let Some(history) = self.cross_track.as_mut() else {
            return Vec::new();
        };
        history
            .take()
            .chunks_exact(3)
            .flat_map(|c| [c[0], c[1]])
            .collect()
    }

    /// What in the scenario in force does nothing (e.g. γ ≠ 0 with the link
    /// form, where it cancels), from the core's
    /// [`Scenario::warnings`](snake_scenario::Scenario::warnings): for each,
    /// the key (`section.key`) and the message (which names the key).
    pub fn warnings(&self) -> Vec<(String, String)> {
        self.scenario
            .warnings()
            .into_iter()
            .map(|w| {
                let message = w.to_string();
                (w.key, message)
            })
            .collect()
    }

    /// Mean power and cost of transport over the last whole gait period,
    /// the core's metrics (see [`period_metrics`]); `None` until a whole
    /// period has passed since the start, the last restart or the last
    /// change of ω, or when ω = 0.
    pub fn live_energy(&self) -> Option<LiveEnergy> {
        let m = self.period_metrics()?;
        Some(LiveEnergy {
            mean_power: m.mean_power,
            mean_absolute_power: m.mean_absolute_power,
            cost_of_transport: m.cost_of_transport,
        })
    }

    /// The core's metrics over the last whole gait period of the period
    /// grid from the start (see [`period_metrics`]): only the window
    /// metrics (means, RMS, cost of transport) are meaningful.
    pub fn period_metrics(&self) -> Option<&Metrics> {
        self.period_metrics.last()
    }

    /// Sets the path of `guidance.waypoints` (m), points `(xs[i], ys[i])`,
    /// validated by the core like [`set`](Self::set).
    pub fn set_waypoints(&mut self, xs: &[f64], ys: &[f64]) -> Result<SetOutcome, String> {
        if xs.len() != ys.len() {
            return Err(format!(
                "{SET_SOURCE}: guidance.waypoints: {} x coordinates but {} y coordinates",
                xs.len(),
                ys.len()
            ));
        }
        let points = xs
            .iter()
            .zip(ys)
            .map(|(x, y)| toml::Value::Array(vec![toml::Value::Float(*x), toml::Value::Float(*y)]))
            .collect();
        self.set_toml("guidance.waypoints", toml::Value::Array(points))
    }

    /// The method running now: `"dopri5"` or `"rodas5p"` (for
    /// `solver.method = "auto"`, the one that took the last step).
    pub fn active_method(&self) -> &'static str {
        self.sim.stepper().inner().active_method().name()
    }

    /// Notes a solver failure (not a refused request, which changes
    /// nothing) and returns its message.
    fn fail(&mut self, error: SolverError) -> String {
        if matches!(
            error,
            SolverError::NonFiniteState { .. }
                | SolverError::StepSizeTooSmall { .. }
                | SolverError::StepBudgetExhausted { .. }
                | SolverError::NonFiniteEvent { .. }
        ) {
            self.failure = Some(Failure {
                error,
                time: self.sim.time(),
            });
        }
        error.to_string()
    }

    /// Why the simulation stopped, if it did (cleared by a reset or a
    /// restart).
    pub fn failure(&self) -> Option<Failure> {
        self.failure
    }

    /// Mean forward velocity v_t over the last whole gait period (m/s),
    /// the core's metric (see [`period_metrics`]); `None` until a whole
    /// period has passed since the start, the last restart or the last
    /// change of ω, or when ω = 0.
    pub fn mean_forward_velocity(&self) -> Option<f64> {
        self.period_metrics().map(|m| m.mean_forward_velocity)
    }

    /// Forward-velocity samples for a plot since the last call: `[t, v_t,
    /// mean, …]` (s, m/s, m/s; mean NaN before a whole period), at most one
    /// per [`set_plot_interval`](Self::set_plot_interval) of simulated time.
    pub fn take_velocity_samples(&mut self) -> Vec<f64> {
        self.history.take()
    }

    /// Least simulated time between two plot samples (s); kept across
    /// restarts.
    pub fn set_plot_interval(&mut self, dt: f64) {
        self.plot_interval = dt;
        self.history.set_interval(dt);
        if let Some(history) = self.cross_track.as_mut() {
            history.set_interval(dt);
        }
    }

    /// Parses and validates a TOML scenario (missing keys take the paper's
    /// values).
    pub fn from_toml(text: &str, source_name: &str) -> Result<LiveSimulation, String> {
        let scenario = Scenario::from_toml_str(text, source_name).map_err(|e| e.to_string())?;
        ranges::check_scenario(&scenario, source_name)?;
        LiveSimulation::new(scenario)
    }

    /// The scenario in force (with every change made by [`set`](Self::set)).
    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }

    /// The core simulation.
    pub fn core(&self) -> &snake_core::Simulation {
        &self.sim
    }

    /// Sets one scenario key (`section.key`, the keys of `snake-cli run
    /// --set`), validated by the core. Friction, gait, controller and solver
    /// changes apply from the current time; a robot change restarts from
    /// rest at t = 0. On error nothing changes.
    ///
    /// Keys with a browser [`ranges::Range`] are checked against it first,
    /// so that every bad number of one key gets the same message.
    ///
    /// A changed `solver.method` restarts from rest at t = 0 (the core
    /// keeps its stepper's method for the whole run).
    pub fn set(&mut self, key: &str, value: &SetValue) -> Result<SetOutcome, String> {
        self.set_toml(key, value.to_toml())
    }

    fn set_toml(&mut self, key: &str, value: toml::Value) -> Result<SetOutcome, String> {
        ranges::check_value(key, &value, SET_SOURCE)?;
        let scenario = self
            .scenario
            .with_override(key, value, SET_SOURCE)
            .map_err(|e| e.to_string())?;
        self.put_scenario(scenario, SET_SOURCE)
    }

    /// Removes an optional key (`controller.max_torque`,
    /// `actuator.stall_torque`, `joints.max_angle_deg`, `guidance.lookahead`,
    /// …): back to its default, which for these is "none" (no limit, the
    /// robot's length). Applied like [`set`](Self::set); on error nothing
    /// changes (e.g. `actuator.stall_torque` while `actuator.no_load_speed`
    /// needs it).
    pub fn unset(&mut self, key: &str) -> Result<SetOutcome, String> {
        let scenario = self
            .scenario
            .with_values(&[(key, None)], SET_SOURCE)
            .map_err(|e| e.to_string())?;
        self.put_scenario(scenario, SET_SOURCE)
    }

    /// Applies a partial TOML scenario over the one in force: each table
    /// of `text` replaces the keys it names in its section (`[terrain]
    /// slope_deg = 5` changes the slope only), and a value that is not a
    /// section (`obstacle = [...]`, `wall = []`) or a sub-table
    /// (`[obstacles]` with or without `lattice`, `terrain.patch`) replaces
    /// the one in force whole: `obstacle = []` removes every listed peg,
    /// `obstacles = {}` the lattice. Validated like a scenario file (the
    /// errors name `source_name`, the line and the key); applied like
    /// [`set`](Self::set); on error nothing changes.
    pub fn update(&mut self, text: &str, source_name: &str) -> Result<SetOutcome, String> {
        let patch: toml::Table =
            toml::from_str(text).map_err(|e| format!("{source_name}: {}", e.message().trim()))?;
        let mut table = toml::Table::try_from(&self.scenario).map_err(|e| e.to_string())?;
        for (name, value) in patch {
            match (table.get_mut(&name), value) {
                // A section (`[terrain]`, `[friction]`): key by key, each
                // value whole.
                (Some(toml::Value::Table(section)), toml::Value::Table(keys))
                    if is_section(&name) =>
                {
                    for (k, v) in keys {
                        section.insert(k, v);
                    }
                }
                (_, value) => {
                    table.insert(name, value);
                }
            }
        }
        let merged = toml::to_string(&table).map_err(|e| e.to_string())?;
        let scenario = Scenario::from_toml_str(&merged, source_name).map_err(|e| e.to_string())?;
        self.put_scenario(scenario, source_name)
    }

    /// Puts a validated scenario in force: live from the current time when
    /// the core can (gait, friction, controller, world, …), otherwise (a
    /// robot, method or state-layout change) restarted from rest at t = 0.
    /// Checks the browser's ranges first; on error nothing changes.
    fn put_scenario(
        &mut self,
        scenario: Scenario,
        source_name: &str,
    ) -> Result<SetOutcome, String> {
        ranges::check_scenario(&scenario, source_name)?;
        if scenario.solver.method.method() != self.scenario.solver.method.method() {
            self.restart(scenario)?;
            return Ok(SetOutcome::Restarted);
        }
        let applied = self
            .sim
            .apply_scenario(&scenario.to_valid(source_name).map_err(|e| e.to_string())?)
            .map_err(|e| e.to_string())?;
        self.observation_valid = false;
        if applied {
            self.scenario = scenario;
            self.period_metrics.sync(&self.sim);
            Ok(SetOutcome::Applied)
        } else {
            self.restart(scenario)?;
            Ok(SetOutcome::Restarted)
        }
    }

    /// Starts `scenario` from rest, keeping the plot interval.
    fn restart(&mut self, scenario: Scenario) -> Result<(), String> {
        let plot_interval = self.plot_interval;
        *self = LiveSimulation::new(scenario)?;
        self.set_plot_interval(plot_interval);
        Ok(())
    }

    /// The value of one scenario key, as TOML; `None` for an unknown key or
    /// an absent optional one (`solver.max_step`).
    pub fn get(&self, key: &str) -> Option<toml::Value> {
        if !KEYS.contains(&key) {
            return None;
        }
        let (section, field) = key.split_once('.')?;
        let table = toml::Table::try_from(&self.scenario).ok()?;
        table.get(section)?.as_table()?.get(field).cloned()
    }

    /// Restarts the current scenario from rest at t = 0.
    pub fn reset(&mut self) {
        self.restart(self.scenario.clone())
            .expect("the scenario was valid when it was set");
    }

    /// Current time (s).
    pub fn time(&self) -> f64 {
        self.sim.time()
    }

    /// Advances exactly to `t` (s); the last step is shortened to land on it.
    pub fn advance_to(&mut self, t: f64) -> Result<(), String> {
        self.advance_to_within_steps(t, u64::MAX).map(|_| ())
    }

    /// Like [`advance_to`](Self::advance_to) but takes at most `max_steps`
    /// accepted steps (so a frame's work stays bounded when the parameters
    /// make the problem stiff); returns whether `t` was reached. The steps
    /// taken are the ones `advance_to(t)` would take.
    pub fn advance_to_within(&mut self, t: f64, max_steps: u32) -> Result<bool, String> {
        self.advance_to_within_steps(t, u64::from(max_steps))
    }

    /// One core step at a time (each bounded by `t`, the steps of the
    /// core's `advance_to(t)`), recording each in the velocity history.
    fn advance_to_within_steps(&mut self, t: f64, max_steps: u64) -> Result<bool, String> {
        self.observation_valid = false;
        if t < self.time() || t.is_nan() {
            // The core's message (it refuses without stepping).
            return self.sim.advance_to_within(t, 0).map_err(|e| self.fail(e));
        }
        let mut taken = 0;
        while self.time() < t {
            // Stopped at the end of the path (`guidance.stop_at_end`): the
            // run is over, not failed.
            if taken >= max_steps || self.sim.stopped_at().is_some() {
                return Ok(false);
            }
            let segment = self.sim.model().guidance_segment();
            self.sim.advance_to_within(t, 1).map_err(|e| self.fail(e))?;
            self.record_step(segment)?;
            taken += 1;
        }
        Ok(true)
    }

    /// Takes one natural adaptive step; returns the new time (s).
    pub fn step(&mut self) -> Result<f64, String> {
        self.observation_valid = false;
        let segment = self.sim.model().guidance_segment();
        let t = self.sim.step().map_err(|e| self.fail(e))?;
        self.record_step(segment)?;
        Ok(t)
    }

    /// The observation (one CSV row's worth) of the current state.
    pub fn observation(&mut self) -> &Observation {
        if !self.observation_valid {
            self.observation.clone_from(self.sim.observe());
            self.observation_valid = true;
        }
        &self.observation
    }

    /// Integrator work so far.
    pub fn stats(&self) -> SolverStats {
        self.sim.stats()
    }

    /// Gait period 2π/ω (s).
    pub fn period(&self) -> f64 {
        self.sim.model().gait().period()
    }

    /// Metrics of the last [`run`](Self::run).
    pub fn run_metrics(&self) -> Option<&Metrics> {
        self.metrics.as_ref()
    }

    /// Every obstacle of the world in force, the `[[obstacle]]` list first
    /// and then the lattice's pegs (the core's order, that of the contact
    /// indices): `[x, y, r, …]` (m).
    pub fn obstacles(&self) -> Vec<f64> {
        self.scenario.world_spec().map_or_else(Vec::new, |w| {
            w.obstacles
                .iter()
                .flat_map(|o| [o.center[0], o.center[1], o.radius])
                .collect()
        })
    }

    /// The walls in force: `[px, py, nx, ny, …]` (m; the normal, of unit
    /// length, points to the free side).
    pub fn walls(&self) -> Vec<f64> {
        self.scenario
            .wall
            .iter()
            .flat_map(|w| {
                let len = w.normal[0].hypot(w.normal[1]);
                [w.point[0], w.point[1], w.normal[0] / len, w.normal[1] / len]
            })
            .collect()
    }

    /// The contacts at the current state, from the core's contact law:
    /// for each, `[link, kind, index, x, y, nx, ny, f_n, f_t, fx, fy]`
    /// (link from 0 tail first; kind 0 an obstacle, 1 a wall; index in
    /// [`obstacles`](Self::obstacles) or [`walls`](Self::walls); the
    /// contact point (m); the unit normal from the obstacle to the link;
    /// the normal and tangential forces (N); the force on the link (N)).
    pub fn contacts(&mut self) -> Vec<f64> {
        let state = self.sim.state().to_vec();
        let mut out = Vec::new();
        self.sim.model_mut().contacts_at(&state, |c| {
            let (kind, index) = match c.with {
                snake_core::world::Touching::Obstacle(j) => (0.0, j),
                snake_core::world::Touching::Wall(j) => (1.0, j),
            };
            let f = c.force;
            out.extend_from_slice(&[
                c.link as f64,
                kind,
                index as f64,
                f.point[0],
                f.point[1],
                f.normal[0],
                f.normal[1],
                f.normal_force,
                f.tangential_force,
                f.force[0],
                f.force[1],
            ]);
        });
        out
    }

    /// For each joint (n − 1, tail first) whether it is at a limit now:
    /// bit 1 its torque is at the torque limit (`controller.max_torque` or
    /// the actuator's envelope or power limit: the limit changed the
    /// controller's torque, so the applied torque equals the bound), bit 2
    /// it is against its mechanical stop (|φ| ≥ `joints.max_angle_deg`).
    pub fn joint_limits(&mut self) -> Vec<u8> {
        let flat = self.scenario.controller.max_torque;
        let actuator = *self.sim.model().actuator();
        let stop = self.sim.model().joint_stops().map(|s| s.max_angle());
        let obs = self.observation();
        (0..obs.phi.len())
            .map(|i| {
                let u = obs.torques[i];
                let rate = obs.theta_rate[i] - obs.theta_rate[i + 1];
                let bound = flat.unwrap_or(f64::INFINITY).min(actuator.bound(u, rate));
                let torque = bound.is_finite() && u.abs() >= bound * (1.0 - 1e-9);
                let angle = stop.is_some_and(|m| obs.phi[i].abs() >= m);
                u8::from(torque) | (u8::from(angle) << 1)
            })
            .collect()
    }

    /// The least distance (m) from the point (x, y) to the surface of the
    /// snake's body now (its links as capsules of `robot.radius`); negative
    /// inside the body. For a page placing a peg: one that overlaps the
    /// body would start in deep contact.
    pub fn body_clearance(&mut self, x: f64, y: f64) -> f64 {
        let (l, r) = (self.scenario.robot.half_length, self.scenario.robot.radius);
        let obs = self.observation();
        body_clearance_of(&obs.x, &obs.y, &obs.theta, l, r, x, y)
    }

    /// How far the snake's body now (its links as capsules of
    /// `robot.radius`) stays on the free side of the wall through (px, py)
    /// whose free side the normal (nx, ny) points to (m; negative: the wall
    /// would cut the body). For a page placing a wall. A zero or non-finite
    /// normal gives NaN.
    pub fn wall_clearance(&mut self, px: f64, py: f64, nx: f64, ny: f64) -> f64 {
        let (l, r) = (self.scenario.robot.half_length, self.scenario.robot.radius);
        let obs = self.observation();
        wall_clearance_of(&obs.x, &obs.y, &obs.theta, l, r, [px, py], [nx, ny])
    }

    /// Exactly what `snake-cli run` does: from t = 0, natural adaptive
    /// steps, a sample at every output time of the scenario's `[simulation]`
    /// (or of the given duration and interval, s) from the continuous
    /// extension, and the CLI's metrics window. Returns the samples
    /// row-major in the CSV's column order ([`column_names`]).
    pub fn run(
        &mut self,
        duration: Option<f64>,
        interval: Option<f64>,
    ) -> Result<Vec<f64>, String> {
        if self.time() != 0.0 {
            return Err(format!(
                "run() samples from t = 0 like `snake-cli run`, but the simulation is at t = {} s; call reset() first",
                self.time()
            ));
        }
        let mut scenario = self.scenario.clone();
        if let Some(d) = duration {
            scenario.simulation.duration = d;
        }
        if let Some(dt) = interval {
            scenario.simulation.output_interval = dt;
        }
        scenario.validate("run").map_err(|e| e.to_string())?;
        let times = scenario.output_times();
        let links = scenario.robot.links as usize;
        let columns = column_names(links).len();
        let mut sink = RowSink {
            rows: Vec::with_capacity(times.len() as usize * columns),
        };
        let window = scenario.metrics_window().map_err(|e| e.to_string())?;
        self.observation_valid = false;
        let report = self
            .sim
            .run(&times, Some(window), &mut sink)
            .map_err(|e| format!("simulation failed: {e}"))?;
        self.metrics = report.metrics;
        self.scenario.simulation = scenario.simulation;
        // Live stepping goes on from the run's end.
        let v = self.sim.model().forward_velocity(self.sim.state());
        self.history = PlotSamples::new(self.time(), v, f64::NAN);
        self.history.set_interval(self.plot_interval);
        self.period_metrics = PeriodMetrics::new(&self.sim);
        self.cross_track = None;
        Ok(sink.rows)
    }
}

/// Whether `name` is a section of plain keys (`[friction]`, `[terrain]`),
/// whose keys [`LiveSimulation::update`] replaces one by one.
fn is_section(name: &str) -> bool {
    KEYS.iter().any(|k| {
        k.split_once('.')
            .is_some_and(|(section, _)| section == name)
    })
}

/// Collects samples as rows of numbers.
struct RowSink {
    rows: Vec<f64>,
}

impl SampleSink for RowSink {
    type Error = std::convert::Infallible;
    fn sample(&mut self, observation: &Observation) -> Result<(), Self::Error> {
        observation.append_row(&mut self.rows);
        Ok(())
    }
}

#[wasm_bindgen]
extern "C" {
    /// `JSON.parse`, to hand plain objects to JS without js-sys.
    #[wasm_bindgen(js_namespace = JSON, js_name = parse)]
    fn json_parse(text: &str) -> JsValue;
}

fn js_error(message: String) -> JsError {
    JsError::new(&message)
}

/// A number as JSON (non-finite numbers as null).
fn json_number(v: f64) -> String {
    if v.is_finite() {
        format!("{v:?}")
    } else {
        "null".to_string()
    }
}

/// A string as a JSON string literal.
fn json_string(s: &str) -> String {
    let mut out = String::with_capacity(s.len() + 2);
    out.push('"');
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            c if (c as u32) < 0x20 => out.push_str(&format!("\\u{:04x}", c as u32)),
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

/// The snake simulator, exported to JS as `Simulation`.
///
/// ```js
/// const sim = Simulation.paper();
/// sim.advanceTo(1.0);
/// sim.set("friction.cn", 10);      // applies from t = 1
/// const [px, py] = sim.centerOfMass();
/// ```
#[wasm_bindgen]
pub struct Simulation {
    inner: LiveSimulation,
}

#[wasm_bindgen]
impl Simulation {
    /// A simulation of a TOML scenario (keys left out take the paper's
    /// values); throws an Error naming the bad key, value and allowed range.
    #[wasm_bindgen(js_name = fromToml)]
    pub fn from_toml(text: &str, source_name: Option<String>) -> Result<Simulation, JsError> {
        let name = source_name.unwrap_or_else(|| "scenario.toml".to_string());
        LiveSimulation::from_toml(text, &name)
            .map(|inner| Simulation { inner })
            .map_err(js_error)
    }

    /// The paper's scenario (Tables I and II).
    pub fn paper() -> Simulation {
        Simulation {
            inner: LiveSimulation::new(Scenario::paper()).expect("the paper's scenario is valid"),
        }
    }

    /// Every key `set` accepts (`section.key`).
    pub fn keys() -> Vec<String> {
        KEYS.iter().map(|k| k.to_string()).collect()
    }

    /// Version of snake-wasm.
    pub fn version() -> String {
        env!("CARGO_PKG_VERSION").to_string()
    }

    /// Current time (s).
    pub fn time(&self) -> f64 {
        self.inner.time()
    }

    /// Advances exactly to `t` (s), shortening the last step to land on it.
    /// For a live page, call it once per animation frame.
    #[wasm_bindgen(js_name = advanceTo)]
    pub fn advance_to(&mut self, t: f64) -> Result<(), JsError> {
        self.inner.advance_to(t).map_err(js_error)
    }

    /// Like `advanceTo(t)` but takes at most `maxSteps` accepted steps;
    /// returns whether `t` was reached (false: the frame's budget ran out
    /// and the simulation is behind).
    #[wasm_bindgen(js_name = advanceToWithin)]
    pub fn advance_to_within(&mut self, t: f64, max_steps: u32) -> Result<bool, JsError> {
        self.inner.advance_to_within(t, max_steps).map_err(js_error)
    }

    /// When the run ended at the end of its path (`guidance.stop_at_end`),
    /// the time (s); `undefined` while it runs. `advanceTo…` then goes no
    /// further (a reset starts again).
    #[wasm_bindgen(js_name = stoppedAt)]
    pub fn stopped_at(&self) -> Option<f64> {
        self.inner.core().stopped_at()
    }

    /// Takes one natural adaptive step; returns the new time (s).
    pub fn step(&mut self) -> Result<f64, JsError> {
        self.inner.step().map_err(js_error)
    }

    /// Runs like `snake-cli run`: from t = 0 (call `reset()` first if
    /// needed) to the scenario's `simulation.duration` (or `duration`),
    /// sampling every `simulation.output_interval` (or `interval`) from the
    /// continuous extension, without shortening steps for the samples.
    /// Returns a Float64Array of rows in the CSV's column order
    /// (`columnNames()`), equal to the CLI's CSV to rounding.
    pub fn run(
        &mut self,
        duration: Option<f64>,
        interval: Option<f64>,
    ) -> Result<Vec<f64>, JsError> {
        self.inner.run(duration, interval).map_err(js_error)
    }

    /// Metrics of the last `run()` over the CLI's window (whole gait periods
    /// in the last third): `{ meanForwardVelocity, distance, displacementX,
    /// finalHeading, maxAbsPy, windowStart, windowEnd, periods }`, or
    /// `undefined` before any run.
    #[wasm_bindgen(js_name = runMetrics)]
    pub fn run_metrics(&self) -> JsValue {
        match self.inner.run_metrics() {
            None => JsValue::UNDEFINED,
            Some(m) => json_parse(&format!(
                "{{\"meanForwardVelocity\":{},\"distance\":{},\"displacementX\":{},\"finalHeading\":{},\"maxAbsPy\":{},\"windowStart\":{},\"windowEnd\":{},\"periods\":{}}}",
                json_number(m.mean_forward_velocity),
                json_number(m.distance),
                json_number(m.displacement_x),
                json_number(m.final_heading),
                json_number(m.max_abs_py),
                json_number(m.window.start),
                json_number(m.window.end),
                m.window.periods
            )),
        }
    }

    /// The CSV column names of this robot, in the order of `run()` and
    /// `observe()` rows.
    #[wasm_bindgen(js_name = columnNames)]
    pub fn column_names(&self) -> Vec<String> {
        column_names(self.links() as usize)
    }

    /// One row (CSV column order) of the current state.
    pub fn observe(&mut self) -> Vec<f64> {
        let mut row = Vec::new();
        self.inner.observation().append_row(&mut row);
        row
    }

    /// Centre of mass of the robot, Float64Array [px, py] (m).
    #[wasm_bindgen(js_name = centerOfMass)]
    pub fn center_of_mass(&mut self) -> Vec<f64> {
        let obs = self.inner.observation();
        vec![obs.px, obs.py]
    }

    /// CM velocity, Float64Array [vx, vy] (m/s).
    #[wasm_bindgen(js_name = centerOfMassVelocity)]
    pub fn center_of_mass_velocity(&mut self) -> Vec<f64> {
        let obs = self.inner.observation();
        vec![obs.vx, obs.vy]
    }

    /// Forward velocity v_t = ṗx cos θ̄ + ṗy sin θ̄ (m/s).
    #[wasm_bindgen(js_name = forwardVelocity)]
    pub fn forward_velocity(&mut self) -> f64 {
        self.inner.observation().forward_velocity
    }

    /// Heading θ̄, the mean link angle (rad).
    pub fn heading(&mut self) -> f64 {
        self.inner.observation().heading
    }

    /// Link CM positions, Float64Array [x_1..x_n, y_1..y_n] (m).
    #[wasm_bindgen(js_name = linkPositions)]
    pub fn link_positions(&mut self) -> Vec<f64> {
        let obs = self.inner.observation();
        let mut out = Vec::with_capacity(2 * obs.x.len());
        out.extend_from_slice(&obs.x);
        out.extend_from_slice(&obs.y);
        out
    }

    /// Link angles θ_1..θ_n (rad).
    #[wasm_bindgen(js_name = linkAngles)]
    pub fn link_angles(&mut self) -> Vec<f64> {
        self.inner.observation().theta.clone()
    }

    /// Joint angles φ_1..φ_{n−1} = θ_i − θ_{i+1} (rad).
    #[wasm_bindgen(js_name = jointAngles)]
    pub fn joint_angles(&mut self) -> Vec<f64> {
        self.inner.observation().phi.clone()
    }

    /// Joint references φ_ref,1..φ_ref,{n−1} of the gait at the current
    /// time (rad).
    #[wasm_bindgen(js_name = jointReferences)]
    pub fn joint_references(&mut self) -> Vec<f64> {
        self.inner.observation().phi_ref.clone()
    }

    /// Joint torques u_1..u_{n−1} (N·m).
    #[wasm_bindgen(js_name = jointTorques)]
    pub fn joint_torques(&mut self) -> Vec<f64> {
        self.inner.observation().torques.clone()
    }

    /// Number of links n.
    pub fn links(&self) -> u32 {
        self.inner.scenario().robot.links as u32
    }

    /// Half link length l (m); links are 2l long.
    #[wasm_bindgen(js_name = halfLength)]
    pub fn half_length(&self) -> f64 {
        self.inner.scenario().robot.half_length
    }

    /// Gait period 2π/ω (s); Infinity when ω = 0.
    pub fn period(&self) -> f64 {
        self.inner.period()
    }

    /// Sets a scenario key (the keys of `snake-cli run --set`, e.g.
    /// `set("friction.cn", 5)`, `set("gait.applied_to", "joints")`).
    /// Friction, gait, controller and solver changes apply from the current
    /// time; changing the robot (`robot.*`) restarts from rest at t = 0.
    /// Returns true when it restarted. Throws an Error with the reason on an
    /// unknown key or an invalid value, and then changes nothing.
    pub fn set(&mut self, key: &str, value: JsValue) -> Result<bool, JsError> {
        let value = if let Some(v) = value.as_f64() {
            SetValue::Number(v)
        } else if let Some(b) = value.as_bool() {
            SetValue::Bool(b)
        } else if let Some(s) = value.as_string() {
            SetValue::Text(s)
        } else {
            return Err(JsError::new(&format!(
                "{SET_SOURCE}: {key}: the value must be a number, a boolean or a string"
            )));
        };
        self.inner
            .set(key, &value)
            .map(|outcome| outcome == SetOutcome::Restarted)
            .map_err(js_error)
    }

    /// Removes an optional key (a limit, the lookahead, …), back to its
    /// default ("none"); returns true when it restarted. Throws like `set`.
    pub fn unset(&mut self, key: &str) -> Result<bool, JsError> {
        self.inner
            .unset(key)
            .map(|outcome| outcome == SetOutcome::Restarted)
            .map_err(js_error)
    }

    /// Applies a partial TOML scenario over the one in force: the keys of
    /// each section it names (`[terrain]\nslope_deg = 5`), and lists and
    /// sub-tables whole (`obstacle = [{ center = [1, 0], radius = 0.05 }]`,
    /// `obstacle = []`, `obstacles = {}` removes the lattice). Validated
    /// like a file (errors name `sourceName`, the line and the key); returns
    /// true when it restarted; throws and changes nothing on error.
    pub fn update(&mut self, text: &str, source_name: Option<String>) -> Result<bool, JsError> {
        let name = source_name.unwrap_or_else(|| "update".to_string());
        self.inner
            .update(text, &name)
            .map(|outcome| outcome == SetOutcome::Restarted)
            .map_err(js_error)
    }

    /// Every obstacle in force, the `[[obstacle]]` list first, then the
    /// lattice's pegs: Float64Array `[x, y, r, …]` (m).
    pub fn obstacles(&self) -> Vec<f64> {
        self.inner.obstacles()
    }

    /// How many of `obstacles()` are the `[[obstacle]]` list (the rest are
    /// the lattice's).
    #[wasm_bindgen(js_name = listedObstacles)]
    pub fn listed_obstacles(&self) -> u32 {
        self.inner.scenario().obstacle.len() as u32
    }

    /// The walls in force: Float64Array `[px, py, nx, ny, …]` (m; unit
    /// normal towards the free side).
    pub fn walls(&self) -> Vec<f64> {
        self.inner.walls()
    }

    /// The friction patches in force, last listed on top: an array of
    /// `{ shape, x, y, center, radius, point, normal, model, ct, cn, muT,
    /// muN, smoothingVelocity }` (shape `"rectangle"`, `"circle"` or
    /// `"half_plane"`; coordinates in m; a friction key absent (null) takes
    /// the ground's value).
    pub fn patches(&self) -> JsValue {
        let pair = |p: Option<[f64; 2]>| {
            p.map_or("null".to_string(), |[a, b]| {
                format!("[{},{}]", json_number(a), json_number(b))
            })
        };
        let num = |v: Option<f64>| v.map_or("null".to_string(), json_number);
        let items: Vec<String> = self
            .inner
            .scenario()
            .terrain
            .patch
            .iter()
            .map(|p| {
                let shape = match p.shape {
                    snake_scenario::PatchShape::Rectangle => "rectangle",
                    snake_scenario::PatchShape::Circle => "circle",
                    snake_scenario::PatchShape::HalfPlane => "half_plane",
                };
                let model = p.model.map_or("null".to_string(), |m| {
                    json_string(toml::Value::try_from(m).ok().and_then(|v| v.as_str().map(str::to_string)).as_deref().unwrap_or(""))
                });
                format!(
                    "{{\"shape\":\"{shape}\",\"x\":{},\"y\":{},\"center\":{},\"radius\":{},\"point\":{},\"normal\":{},\"model\":{model},\"ct\":{},\"cn\":{},\"muT\":{},\"muN\":{},\"smoothingVelocity\":{}}}",
                    pair(p.x),
                    pair(p.y),
                    pair(p.center),
                    num(p.radius),
                    pair(p.point),
                    pair(p.normal),
                    num(p.ct),
                    num(p.cn),
                    num(p.mu_t),
                    num(p.mu_n),
                    num(p.smoothing_velocity)
                )
            })
            .collect();
        json_parse(&format!("[{}]", items.join(",")))
    }

    /// The contacts now, from the core's contact law: Float64Array of
    /// records of 11 numbers `[link, kind, index, x, y, nx, ny, fN, fT, fx,
    /// fy]` (link from 0 tail first; kind 0 an obstacle of `obstacles()`,
    /// 1 a wall of `walls()`; the contact point (m); the unit normal from
    /// the obstacle to the link; normal and tangential force (N); the
    /// force on the link (N)). Empty without contact.
    pub fn contacts(&mut self) -> Vec<f64> {
        self.inner.contacts()
    }

    /// For each joint (n − 1, tail first): bit 1 when its torque is at the
    /// torque limit (`controller.max_torque`, the actuator's stall torque,
    /// speed or power limit), bit 2 when it is against its stop
    /// (`joints.max_angle_deg`). Uint8Array.
    #[wasm_bindgen(js_name = jointLimits)]
    pub fn joint_limits(&mut self) -> Vec<u8> {
        self.inner.joint_limits()
    }

    /// Least distance (m) from (x, y) to the surface of the body now
    /// (negative inside): a peg closer than its radius would overlap it.
    #[wasm_bindgen(js_name = bodyClearance)]
    pub fn body_clearance(&mut self, x: f64, y: f64) -> f64 {
        self.inner.body_clearance(x, y)
    }

    /// How far the body now stays on the free side of the wall through
    /// (px, py) with normal (nx, ny) towards its free side (m; negative:
    /// the wall would cut the body; NaN for a zero normal).
    #[wasm_bindgen(js_name = wallClearance)]
    pub fn wall_clearance(&mut self, px: f64, py: f64, nx: f64, ny: f64) -> f64 {
        self.inner.wall_clearance(px, py, nx, ny)
    }

    /// `bodyClearance(x, y)` for the body at another state of this robot:
    /// `positions` as `linkPositions()` gives them (`[x_1..x_n, y_1..y_n]`,
    /// m), `angles` as `linkAngles()` (rad). For a page whose simulation
    /// steps elsewhere (a worker) and that holds the state it draws. NaN
    /// when the lengths are not this robot's (2n and n).
    #[wasm_bindgen(js_name = bodyClearanceAt)]
    pub fn body_clearance_at(&self, positions: &[f64], angles: &[f64], x: f64, y: f64) -> f64 {
        match self.body_at(positions, angles) {
            Some((xs, ys, l, r)) => body_clearance_of(xs, ys, angles, l, r, x, y),
            None => f64::NAN,
        }
    }

    /// `wallClearance(px, py, nx, ny)` for the body at another state (as
    /// in `bodyClearanceAt`). NaN for lengths not this robot's.
    #[wasm_bindgen(js_name = wallClearanceAt)]
    pub fn wall_clearance_at(
        &self,
        positions: &[f64],
        angles: &[f64],
        px: f64,
        py: f64,
        nx: f64,
        ny: f64,
    ) -> f64 {
        match self.body_at(positions, angles) {
            Some((xs, ys, l, r)) => wall_clearance_of(xs, ys, angles, l, r, [px, py], [nx, ny]),
            None => f64::NAN,
        }
    }

    /// The link centres of `positions` and the robot's half length and
    /// radius, when the lengths are this robot's.
    fn body_at<'a>(
        &self,
        positions: &'a [f64],
        angles: &[f64],
    ) -> Option<(&'a [f64], &'a [f64], f64, f64)> {
        let robot = &self.inner.scenario().robot;
        let n = robot.links as usize;
        (positions.len() == 2 * n && angles.len() == n).then(|| {
            (
                &positions[..n],
                &positions[n..],
                robot.half_length,
                robot.radius,
            )
        })
    }

    /// The value of a scenario key (number or string), `undefined` for an
    /// unknown key or an unset optional one.
    pub fn get(&self, key: &str) -> JsValue {
        match self.inner.get(key) {
            Some(toml::Value::Integer(i)) => JsValue::from_f64(i as f64),
            Some(toml::Value::Float(f)) => JsValue::from_f64(f),
            Some(toml::Value::String(s)) => JsValue::from_str(&s),
            Some(toml::Value::Boolean(b)) => JsValue::from_bool(b),
            _ => JsValue::UNDEFINED,
        }
    }

    /// The scenario in force, as TOML text (every key explicit).
    #[wasm_bindgen(js_name = scenarioToml)]
    pub fn scenario_toml(&self) -> String {
        self.inner.scenario().to_toml_string()
    }

    /// Restarts the current scenario from rest at t = 0.
    pub fn reset(&mut self) {
        self.inner.reset();
    }

    /// Mean forward velocity v_t over the last whole gait period 2π/ω
    /// (m/s), the core's metric from every accepted solver step (not from
    /// animation frames; see `periodMetrics()`); `undefined` until a whole
    /// period has passed since the start, the last restart or the last
    /// change of ω, and when ω = 0.
    #[wasm_bindgen(js_name = meanForwardVelocity)]
    pub fn mean_forward_velocity(&self) -> Option<f64> {
        self.inner.mean_forward_velocity()
    }

    /// The forward velocity at the solver's steps since the last call, for
    /// a plot: a Float64Array `[t, vₜ, mean, t, vₜ, mean, …]` (s, m/s, m/s;
    /// `mean` is the mean over the last whole period before `t`, NaN before
    /// one), at most one sample per `setPlotInterval(dt)` of simulated
    /// time (default: every step), at most 16384 samples kept uncollected.
    #[wasm_bindgen(js_name = takeVelocitySamples)]
    pub fn take_velocity_samples(&mut self) -> Vec<f64> {
        self.inner.take_velocity_samples()
    }

    /// The cross-track error at the solver's steps since the last call,
    /// while the guidance follows a path: a Float64Array `[t, e, t, e, …]`
    /// (s, m; e signed, positive left of the active segment's direction),
    /// at most one sample per `setPlotInterval(dt)` of simulated time;
    /// empty without path following.
    #[wasm_bindgen(js_name = takeCrossTrackSamples)]
    pub fn take_cross_track_samples(&mut self) -> Vec<f64> {
        self.inner.take_cross_track_samples()
    }

    /// What in the scenario in force does nothing, from the core's rules:
    /// an array of `{ key, message }` (`key` as in `set`, `message` in
    /// words, naming the key), e.g. `gait.offset_deg` ≠ 0 with
    /// `gait.applied_to = "links"` (γ cancels there: the run is identical
    /// to γ = 0); empty when there is nothing to say.
    pub fn warnings(&self) -> JsValue {
        let items: Vec<String> = self
            .inner
            .warnings()
            .iter()
            .map(|(key, message)| {
                format!(
                    "{{\"key\":{},\"message\":{}}}",
                    json_string(key),
                    json_string(message)
                )
            })
            .collect();
        json_parse(&format!("[{}]", items.join(",")))
    }

    /// Least simulated time between two samples of
    /// `takeVelocitySamples()` and `takeCrossTrackSamples()` (s); kept
    /// across restarts.
    #[wasm_bindgen(js_name = setPlotInterval)]
    pub fn set_plot_interval(&mut self, dt: f64) {
        self.inner.set_plot_interval(dt);
    }

    /// Why the simulation stopped: `{ kind, time, message }` with `kind`
    /// one of `"diverged"`, `"too_stiff"`, `"budget"`, `"other"` and `time`
    /// in s; `undefined` while it runs (a reset or restart clears it).
    pub fn failure(&self) -> JsValue {
        match self.inner.failure() {
            None => JsValue::UNDEFINED,
            Some(f) => json_parse(&format!(
                "{{\"kind\":\"{}\",\"time\":{},\"message\":{}}}",
                f.kind(),
                json_number(f.time),
                json_string(&f.error.to_string())
            )),
        }
    }

    /// The ranges this build accepts for the page's parameters, an array of
    /// `{ key, min, max, integer, unit, why }` (`why`: the reason for the
    /// limit, in plain words). `set` and `fromToml` refuse values outside.
    pub fn ranges() -> JsValue {
        let items: Vec<String> = ranges::RANGES
            .iter()
            .map(|r| {
                format!(
                    "{{\"key\":{},\"min\":{},\"max\":{},\"integer\":{},\"unit\":{},\"why\":{}}}",
                    json_string(r.key),
                    json_number(r.min),
                    json_number(r.max),
                    r.integer,
                    json_string(r.unit),
                    json_string(r.why)
                )
            })
            .collect();
        json_parse(&format!("[{}]", items.join(",")))
    }

    /// Integrator work so far: `{ acceptedSteps, rejectedSteps,
    /// rhsEvaluations, method, activeMethod, methodSwitches, stiffTime }`:
    /// `method` is `solver.method` (`"dopri5"`, `"rodas5p"` or `"auto"`),
    /// `activeMethod` the one running now (`"dopri5"` or `"rodas5p"`),
    /// `methodSwitches` the switches of `"auto"` and `stiffTime` the
    /// simulated time spent on the stiff method (s).
    pub fn stats(&self) -> JsValue {
        let s = self.inner.stats();
        json_parse(&format!(
            "{{\"acceptedSteps\":{},\"rejectedSteps\":{},\"rhsEvaluations\":{},\"method\":{},\"activeMethod\":{},\"methodSwitches\":{},\"stiffTime\":{}}}",
            s.accepted_steps,
            s.rejected_steps,
            s.rhs_evaluations,
            json_string(self.inner.scenario().solver.method.method().name()),
            json_string(self.inner.active_method()),
            s.method_switches,
            json_number(s.stiff_time)
        ))
    }

    /// Sets the path of `guidance.waypoints`: points `(xs[i], ys[i])` (m),
    /// at least two, consecutive ones distinct (checked by the core).
    /// Throws on a bad path and then changes nothing.
    #[wasm_bindgen(js_name = setWaypoints)]
    pub fn set_waypoints(&mut self, xs: Vec<f64>, ys: Vec<f64>) -> Result<bool, JsError> {
        self.inner
            .set_waypoints(&xs, &ys)
            .map(|outcome| outcome == SetOutcome::Restarted)
            .map_err(js_error)
    }

    /// The path of `guidance.waypoints` in force: `[x0, y0, x1, y1, …]` (m).
    pub fn waypoints(&self) -> Vec<f64> {
        self.inner
            .scenario()
            .guidance
            .waypoints
            .iter()
            .flat_map(|p| [p[0], p[1]])
            .collect()
    }

    /// The guidance's outputs now: `{ offsetDeg, headingRefDeg,
    /// crossTrackError, segment }` (joint offset φ0 and heading reference
    /// θ̄_ref in degrees, cross-track error e in m, active segment from 0),
    /// `undefined` without guidance.
    pub fn guidance(&mut self) -> JsValue {
        match self.inner.observation().guidance {
            None => JsValue::UNDEFINED,
            Some(g) => json_parse(&format!(
                "{{\"offsetDeg\":{},\"headingRefDeg\":{},\"crossTrackError\":{},\"segment\":{}}}",
                json_number(g.offset.to_degrees()),
                json_number(g.heading_ref.to_degrees()),
                json_number(g.cross_track_error),
                g.segment
            )),
        }
    }

    /// Energy over the last whole gait period (the core's metrics, see
    /// `periodMetrics()`):
    /// `{ meanPower, meanAbsolutePower, costOfTransport }` (W, W,
    /// dimensionless; `costOfTransport` null when the CM did not move),
    /// `undefined` until a whole period has passed.
    pub fn energy(&self) -> JsValue {
        match self.inner.live_energy() {
            None => JsValue::UNDEFINED,
            Some(e) => json_parse(&format!(
                "{{\"meanPower\":{},\"meanAbsolutePower\":{},\"costOfTransport\":{}}}",
                json_number(e.mean_power),
                json_number(e.mean_absolute_power),
                e.cost_of_transport.map_or("null".to_string(), json_number)
            )),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use snake_io::record::CsvWriter;

    fn short_paper() -> LiveSimulation {
        let mut scenario = Scenario::paper();
        scenario.simulation.duration = 3.0;
        scenario.simulation.output_interval = 0.05;
        LiveSimulation::new(scenario).unwrap()
    }

    #[test]
    fn run_rows_equal_the_csv_writer_rows() {
        let mut live = short_paper();
        let rows = live.run(None, None).unwrap();
        // The same run through the CLI's writer.
        let scenario = live.scenario().clone();
        let mut sim =
            snake_core::Simulation::from_scenario(&scenario.to_valid("test").unwrap()).unwrap();
        let mut samples: Vec<Observation> = Vec::new();
        sim.run(&scenario.output_times(), None, &mut samples)
            .unwrap();
        let mut writer = CsvWriter::new(Vec::new(), 5).unwrap();
        for s in &samples {
            writer.write(s).unwrap();
        }
        let text = String::from_utf8(writer.finish().unwrap()).unwrap();
        let values: Vec<f64> = text
            .lines()
            .skip(1)
            .flat_map(|line| {
                line.split(',')
                    .map(|v| v.parse::<f64>().unwrap())
                    .collect::<Vec<_>>()
            })
            .collect();
        assert_eq!(column_names(5).len() * samples.len(), rows.len());
        assert_eq!(values, rows);
        assert!(live.run_metrics().unwrap().mean_forward_velocity > 0.0);
    }

    #[test]
    fn waypoints_and_guidance_through_set() {
        let mut live = short_paper();
        live.set("gait.applied_to", &SetValue::Text("joints".into()))
            .unwrap();
        // The path first: "path" needs one.
        assert_eq!(
            live.set_waypoints(&[0.0, 2.0, 2.0], &[0.5, 0.5, 2.0]),
            Ok(SetOutcome::Applied)
        );
        live.set("guidance.kind", &SetValue::Text("path".into()))
            .unwrap();
        assert_eq!(
            live.scenario().guidance.waypoints,
            vec![[0.0, 0.5], [2.0, 0.5], [2.0, 2.0]]
        );
        live.advance_to(0.5).unwrap();
        let g = live.observation().guidance.unwrap();
        // The CM starts at the origin, 0.5 m from the first segment y = 0.5.
        assert!((g.cross_track_error.abs() - 0.5).abs() < 0.2, "{g:?}");
        assert_eq!(g.segment, 0);
        // A bad path changes nothing.
        let before = live.scenario().clone();
        assert!(live.set_waypoints(&[1.0, 1.0], &[1.0, 1.0]).is_err());
        assert!(live.set_waypoints(&[1.0], &[1.0, 2.0]).is_err());
        assert_eq!(live.scenario(), &before);
    }

    #[test]
    fn changing_the_method_restarts_and_the_active_method_follows() {
        let mut live = short_paper();
        live.advance_to(0.2).unwrap();
        assert_eq!(live.active_method(), "dopri5");
        assert_eq!(
            live.set("solver.method", &SetValue::Text("stiff".into())),
            Ok(SetOutcome::Restarted)
        );
        assert_eq!(live.time(), 0.0);
        live.advance_to(0.2).unwrap();
        assert_eq!(live.active_method(), "rodas5p");
        assert!((live.stats().stiff_time - 0.2).abs() < 1e-12);
        // The same method under its other name changes nothing.
        assert_eq!(
            live.set("solver.method", &SetValue::Text("rodas5p".into())),
            Ok(SetOutcome::Applied)
        );
        assert_eq!(live.time(), 0.2);
    }

    #[test]
    fn run_needs_t_zero() {
        let mut live = short_paper();
        live.advance_to(0.1).unwrap();
        let e = live.run(None, None).unwrap_err();
        assert!(e.contains("reset()"), "{e}");
        live.reset();
        assert_eq!(live.time(), 0.0);
        assert!(live.run(Some(0.5), Some(0.1)).is_ok());
    }

    #[test]
    fn set_applies_live_and_validates() {
        let mut live = short_paper();
        live.advance_to(1.0).unwrap();
        assert_eq!(
            live.set("friction.cn", &SetValue::Number(10.0)).unwrap(),
            SetOutcome::Applied
        );
        assert_eq!(live.time(), 1.0);
        assert_eq!(live.scenario().friction.cn, 10.0);
        assert_eq!(
            live.core().model().friction().viscous().unwrap().normal,
            10.0
        );
        assert_eq!(
            live.set("gait.applied_to", &SetValue::Text("joints".into()))
                .unwrap(),
            SetOutcome::Applied
        );
        assert_eq!(
            live.get("gait.applied_to"),
            Some(toml::Value::String("joints".into()))
        );

        let e = live
            .set("friction.cn", &SetValue::Number(-1.0))
            .unwrap_err();
        assert!(
            e.contains("friction.cn = -1") && e.contains("from 0 to 100"),
            "{e}"
        );
        let e = live.set("friction.cm", &SetValue::Number(1.0)).unwrap_err();
        assert!(
            e.contains("unknown key `friction.cm`") && e.contains("did you mean"),
            "{e}"
        );
        let e = live.set("robot.links", &SetValue::Number(2.5)).unwrap_err();
        assert!(e.contains("robot.links"), "{e}");
        let e = live
            .set("friction.ct", &SetValue::Number(f64::NAN))
            .unwrap_err();
        assert!(e.contains("friction.ct"), "{e}");
        let e = live
            .set("robot.links", &SetValue::Number(5000.0))
            .unwrap_err();
        assert!(e.contains("an integer from 2 to 1000"), "{e}");
        // One range for every bad number of a key.
        for bad in [1.0, 2.5, 1001.0] {
            let e = live.set("robot.links", &SetValue::Number(bad)).unwrap_err();
            assert!(
                e.contains("an integer from 2 to 1000 in the browser"),
                "{e}"
            );
        }
        let e = live
            .set("gait.amplitude_deg", &SetValue::Number(100000.0))
            .unwrap_err();
        assert!(e.contains("from 0 to 90 °"), "{e}");
        assert!(live.set("friction.cn", &SetValue::Number(1e308)).is_err());
        // Nothing changed by the failures.
        assert_eq!(live.scenario().friction.cn, 10.0);
        assert_eq!(live.time(), 1.0);
    }

    #[test]
    fn changing_the_robot_restarts() {
        let mut live = short_paper();
        live.advance_to(0.5).unwrap();
        assert_eq!(
            live.set("robot.links", &SetValue::Number(8.0)).unwrap(),
            SetOutcome::Restarted
        );
        assert_eq!(live.time(), 0.0);
        assert_eq!(live.observation().x.len(), 8);
        assert_eq!(live.get("robot.links"), Some(toml::Value::Integer(8)));
        // Text values are read like --set values.
        assert_eq!(
            live.set("robot.links", &SetValue::Text("6".into()))
                .unwrap(),
            SetOutcome::Restarted
        );
        assert_eq!(live.scenario().robot.links, 6);
    }

    #[test]
    fn advance_within_takes_the_steps_of_advance_to() {
        let mut a = short_paper();
        let mut b = short_paper();
        let mut t = 0.0;
        for _ in 0..60 {
            t += 1.0 / 60.0;
            a.advance_to(t).unwrap();
            while !b.advance_to_within(t, 2).unwrap() {}
        }
        assert_eq!(a.time(), b.time());
        assert_eq!(a.core().state(), b.core().state());
        assert_eq!(a.stats(), b.stats());
        // A budget of one step stops short.
        let mut c = short_paper();
        c.advance_to(0.1).unwrap();
        assert!(!c.advance_to_within(2.0, 1).unwrap());
        assert!(c.time() < 2.0);
    }

    #[test]
    fn velocity_samples_follow_the_steps() {
        let mut live = short_paper();
        live.set_plot_interval(0.05);
        live.advance_to(1.0).unwrap();
        let first = live.take_velocity_samples();
        live.advance_to(2.5).unwrap();
        let s = live.take_velocity_samples();
        assert_eq!(first[0], 0.0);
        let times: Vec<f64> = first.chunks(3).chain(s.chunks(3)).map(|c| c[0]).collect();
        assert!(times.windows(2).all(|w| w[1] - w[0] >= 0.05), "{times:?}");
        // About one per 0.05 s although there were only two calls.
        assert!(times.len() >= 45, "{}", times.len());
        // Each sample is the forward velocity of the state at a step end:
        // the last one, at most 0.05 s before now, is within the last steps.
        let last = &s[s.len() - 3..];
        assert!(last[0] <= 2.5 && last[0] > 2.45);
        assert!(last[1].is_finite() && last[2].is_finite());
        // A restart keeps the interval and starts a new history.
        live.set("robot.links", &SetValue::Number(6.0)).unwrap();
        let s = live.take_velocity_samples();
        assert_eq!(&s[..2], &[0.0, 0.0]);
        assert!(s[2].is_nan() && s.len() == 3, "{s:?}");
        live.advance_to(0.2).unwrap();
        let s = live.take_velocity_samples();
        assert!(s.len() / 3 <= 4 && s[0] >= 0.05, "{s:?}");
    }

    #[test]
    fn frame_by_frame_agrees_with_run_to_tolerance() {
        let mut live = short_paper();
        let rows = live.run(None, None).unwrap();
        let cols = column_names(5).len();
        let last = &rows[rows.len() - cols..];
        let mut frames = short_paper();
        let mut t: f64 = 0.0;
        while t < 3.0 {
            t = (t + 1.0 / 60.0).min(3.0);
            frames.advance_to(t).unwrap();
        }
        let obs = frames.observation();
        assert!((obs.px - last[1]).abs() < 1e-3, "{} vs {}", obs.px, last[1]);
    }

    #[test]
    fn cross_track_samples_are_the_distance_from_the_path_at_the_steps() {
        let mut live = short_paper();
        live.set("gait.applied_to", &SetValue::Text("joints".into()))
            .unwrap();
        live.set_plot_interval(0.0);
        live.advance_to(0.2).unwrap();
        assert!(live.take_cross_track_samples().is_empty());
        // A path along y = −0.4 heading +x: e = py + 0.4 (ψ = 0).
        live.set_waypoints(&[-1.0, 5.0], &[-0.4, -0.4]).unwrap();
        live.set("guidance.kind", &SetValue::Text("path".into()))
            .unwrap();
        live.advance_to(1.0).unwrap();
        let s = live.take_cross_track_samples();
        assert!(s.len() >= 20 && s.len().is_multiple_of(2), "{}", s.len());
        assert!(
            s[0] > 0.2 && s[s.len() - 2] == 1.0,
            "{} {}",
            s[0],
            s[s.len() - 2]
        );
        assert!(s.chunks(2).all(|c| c[1].is_finite()));
        let py = live.observation().py;
        let e = s[s.len() - 1];
        assert!((e - (py + 0.4)).abs() < 1e-12, "{e} vs {}", py + 0.4);
        // Off: none; on again: a new series from the first step after.
        live.set("guidance.kind", &SetValue::Text("heading".into()))
            .unwrap();
        live.advance_to(1.5).unwrap();
        assert!(live.take_cross_track_samples().is_empty());
        live.set("guidance.kind", &SetValue::Text("path".into()))
            .unwrap();
        live.advance_to(1.6).unwrap();
        let again = live.take_cross_track_samples();
        assert!(again[0] > 1.5 && again[0] < 1.6, "{again:?}");
    }

    #[test]
    fn warnings_are_the_cores() {
        let mut live = short_paper();
        assert!(live.warnings().is_empty());
        live.set("gait.offset_deg", &SetValue::Number(10.0))
            .unwrap();
        let w = live.warnings();
        assert_eq!(w.len(), 1, "{w:?}");
        assert_eq!(w[0].0, "gait.offset_deg");
        assert_eq!(w[0].1, live.scenario().warnings()[0].message);
        live.set("gait.applied_to", &SetValue::Text("joints".into()))
            .unwrap();
        assert!(live.warnings().is_empty());
    }

    /// The lattice of the page's preset (rows at ±0.15 m beside the
    /// start), on isotropic ground, with the contact damping given.
    fn lattice(damping: f64) -> LiveSimulation {
        let mut live = short_paper();
        live.update(
            &format!(
                "[friction]\nct = 1.0\ncn = 1.0\n[contact]\ndamping = {damping:?}\n[obstacles.lattice]\nspacing = 0.3\nradius = 0.05\nx = [-3.0, 15.0]\ny = [-3.15, 3.15]\nstagger = true\n"
            ),
            "test",
        )
        .unwrap();
        live
    }

    #[test]
    fn update_merges_sections_and_replaces_lists() {
        let mut live = short_paper();
        live.advance_to(0.5).unwrap();
        live.set("terrain.downhill_deg", &SetValue::Number(30.0))
            .unwrap();
        // A section's keys one by one: the downhill direction stays.
        assert_eq!(
            live.update("[terrain]\nslope_deg = 5.0\n", "t"),
            Ok(SetOutcome::Applied)
        );
        assert_eq!(live.time(), 0.5);
        assert_eq!(live.scenario().terrain.slope_deg, 5.0);
        assert_eq!(live.scenario().terrain.downhill_deg, 30.0);
        // Lists and sub-tables whole.
        live.update(
            "obstacle = [{ center = [3.0, 1.0], radius = 0.1 }, { center = [4.0, 1.0], radius = 0.2 }]\n[obstacles.lattice]\nspacing = 1.0\nradius = 0.05\nx = [5.0, 7.0]\ny = [2.0, 2.0]\n",
            "t",
        )
        .unwrap();
        assert_eq!(live.scenario().obstacle.len(), 2);
        let o = live.obstacles();
        // The list first, then the lattice's three pegs.
        assert_eq!(o.len(), 3 * 5, "{o:?}");
        assert_eq!(&o[..6], &[3.0, 1.0, 0.1, 4.0, 1.0, 0.2]);
        assert_eq!(&o[6..9], &[5.0, 2.0, 0.05]);
        assert_eq!(&o[12..], &[7.0, 2.0, 0.05]);
        live.update("obstacle = []\nobstacles = {}\n", "t").unwrap();
        assert!(live.obstacles().is_empty());
        assert!(!live.scenario().has_contacts());
        // A bad value: the key, the line, nothing changed.
        let before = live.scenario().clone();
        let e = live
            .update("[terrain]\nslope_deg = 95.0\n", "the page")
            .unwrap_err();
        assert!(
            e.contains("terrain.slope_deg") && e.contains("the page"),
            "{e}"
        );
        let e = live.update("[terrain\n", "the page").unwrap_err();
        assert!(e.starts_with("the page: "), "{e}");
        // Beyond the browser's range of a key the core allows.
        let e = live
            .update("[terrain]\nslope_deg = 70.0\n", "the page")
            .unwrap_err();
        assert!(e.contains("from 0 to 60 °"), "{e}");
        // A peg over the start pose is refused by the core.
        let e = live
            .update(
                "obstacle = [{ center = [0.0, 0.0], radius = 0.1 }]\n",
                "the page",
            )
            .unwrap_err();
        assert!(e.contains("obstacle"), "{e}");
        assert_eq!(live.scenario(), &before);
        assert_eq!(live.time(), 0.5);
    }

    #[test]
    fn unset_removes_an_optional_key_or_refuses() {
        let mut live = short_paper();
        live.set("controller.max_torque", &SetValue::Number(2.0))
            .unwrap();
        assert_eq!(live.scenario().controller.max_torque, Some(2.0));
        assert_eq!(live.unset("controller.max_torque"), Ok(SetOutcome::Applied));
        assert_eq!(live.scenario().controller.max_torque, None);
        assert_eq!(live.get("controller.max_torque"), None);
        live.set("actuator.stall_torque", &SetValue::Number(5.0))
            .unwrap();
        live.set("actuator.no_load_speed", &SetValue::Number(10.0))
            .unwrap();
        let before = live.scenario().clone();
        let e = live.unset("actuator.stall_torque").unwrap_err();
        assert!(e.contains("no_load_speed"), "{e}");
        assert_eq!(live.scenario(), &before);
    }

    /// Each contact's normal force is the Hunt–Crossley law with c = 0,
    /// f_n = k δ, with the penetration δ = R + r − (distance from the peg's
    /// centre to the link's axis segment) computed here from the link
    /// positions and angles; the lattice preset makes contact.
    #[test]
    fn contacts_are_the_contact_law_at_the_state() {
        let mut live = lattice(0.0);
        let k = live.scenario().contact.stiffness;
        let (l, r) = (
            live.scenario().robot.half_length,
            live.scenario().robot.radius,
        );
        let pegs = live.obstacles();
        let mut seen = 0;
        for step in 1..=40 {
            live.advance_to(f64::from(step) * 0.075).unwrap();
            let c = live.contacts();
            assert_eq!(c.len() % 11, 0);
            let obs = live.observation().clone();
            for rec in c.chunks(11) {
                let (link, kind, j) = (rec[0] as usize, rec[1], rec[2] as usize);
                assert_eq!(kind, 0.0);
                let (px, py, pr) = (pegs[3 * j], pegs[3 * j + 1], pegs[3 * j + 2]);
                let (s, co) = obs.theta[link].sin_cos();
                let (dx, dy) = (px - obs.x[link], py - obs.y[link]);
                let along = (dx * co + dy * s).clamp(-l, l);
                let dist = (dx - along * co).hypot(dy - along * s);
                let delta = pr + r - dist;
                assert!(delta > 0.0, "{delta}");
                assert!(
                    (rec[7] - k * delta).abs() <= 1e-9 * k * delta,
                    "{} vs {}",
                    rec[7],
                    k * delta
                );
                // The force on the link is f_n ν + f_t τ.
                let (nx, ny) = (rec[5], rec[6]);
                assert!((nx.hypot(ny) - 1.0).abs() < 1e-12);
                assert!((rec[9] - (rec[7] * nx - rec[8] * ny)).abs() < 1e-9 * (1.0 + rec[7]));
                seen += 1;
            }
        }
        assert!(seen > 0, "the lattice preset never touched the snake");
        // No world: no contacts.
        assert!(short_paper().contacts().is_empty());
    }

    /// A joint is flagged at its torque limit exactly when its applied
    /// torque is at the limit, and at its stop when |φ| ≥ φ_max.
    #[test]
    fn joint_limits_flag_the_joints_at_a_limit() {
        let mut live = short_paper();
        live.advance_to(0.5).unwrap();
        assert!(live.joint_limits().iter().all(|&b| b == 0));
        live.set("controller.max_torque", &SetValue::Number(0.5))
            .unwrap();
        live.set("joints.max_angle_deg", &SetValue::Number(10.0))
            .unwrap();
        let (mut torque, mut angle) = (0, 0);
        for step in 1..=30 {
            live.advance_to(0.5 + f64::from(step) * 0.05).unwrap();
            let flags = live.joint_limits();
            let obs = live.observation().clone();
            assert_eq!(flags.len(), obs.phi.len());
            for (i, &b) in flags.iter().enumerate() {
                assert!(obs.torques[i].abs() <= 0.5 + 1e-12);
                assert_eq!(
                    b & 1 == 1,
                    (obs.torques[i].abs() - 0.5).abs() < 1e-9,
                    "joint {i}"
                );
                assert_eq!(
                    b & 2 == 2,
                    obs.phi[i].abs() >= 10f64.to_radians(),
                    "joint {i}"
                );
                torque += usize::from(b & 1 == 1);
                angle += usize::from(b & 2 == 2);
            }
        }
        assert!(torque > 0 && angle > 0, "{torque} {angle}");
    }

    #[test]
    fn body_clearance_is_the_distance_to_the_capsules() {
        let mut live = short_paper();
        let s = live.scenario().clone();
        let (n, l, r) = (s.robot.links as f64, s.robot.half_length, s.robot.radius);
        // Straight along x at rest, centred on the origin.
        let c = live.body_clearance(0.1, 0.5);
        assert!((c - (0.5 - r)).abs() < 1e-12, "{c}");
        let c = live.body_clearance(n * l + 0.2, 0.0);
        assert!((c - (0.2 - r)).abs() < 1e-12, "{c}");
        assert!(live.body_clearance(0.0, 0.0) < 0.0);
    }

    #[test]
    fn clearances_at_a_given_state_are_those_of_the_simulation_there() {
        // A page stepping in a worker asks a simulation at rest about the
        // state it draws: the answers equal the stepped simulation's own.
        let mut moved = Simulation {
            inner: short_paper(),
        };
        moved.inner.advance_to(2.0).unwrap();
        let rest = Simulation {
            inner: short_paper(),
        };
        let (pos, th) = (moved.link_positions(), moved.link_angles());
        for (x, y) in [(0.1, 0.5), (0.3, -0.02), (-0.2, 0.1)] {
            let want = moved.body_clearance(x, y);
            assert!((rest.body_clearance_at(&pos, &th, x, y) - want).abs() < 1e-15);
        }
        let want = moved.wall_clearance(0.0, -0.3, 0.2, 1.0);
        let got = rest.wall_clearance_at(&pos, &th, 0.0, -0.3, 0.2, 1.0);
        assert!((got - want).abs() < 1e-15, "{got} vs {want}");
        // The state moved: the answer at rest differs.
        let mut at_rest = Simulation {
            inner: short_paper(),
        };
        assert!(
            (at_rest.body_clearance(0.3, -0.02) - moved.body_clearance(0.3, -0.02)).abs() > 1e-6
        );
        // Another robot's arrays: NaN, not an answer.
        assert!(rest.body_clearance_at(&pos[1..], &th, 0.0, 1.0).is_nan());
        assert!(rest
            .wall_clearance_at(&pos, &th[1..], 0.0, -1.0, 0.0, 1.0)
            .is_nan());
    }

    #[test]
    fn wall_clearance_is_the_capsules_distance_past_the_boundary() {
        let mut live = short_paper();
        let s = live.scenario().clone();
        let (n, l, r) = (s.robot.links as f64, s.robot.half_length, s.robot.radius);
        // Straight along x at rest, centred on the origin: from the side
        // only the radius reaches the boundary, from an end the tail's
        // tip at x = −nl does (an unnormalised normal is normalised).
        let c = live.wall_clearance(0.3, -1.0, 0.0, 2.0);
        assert!((c - (1.0 - r)).abs() < 1e-12, "{c}");
        let c = live.wall_clearance(-(n * l + 0.5), 0.2, 1.0, 0.0);
        assert!((c - (0.5 - r)).abs() < 1e-12, "{c}");
        // A boundary through the body, or the body on the solid side.
        assert!(live.wall_clearance(0.0, 0.0, 0.0, 1.0) < 0.0);
        assert!(live.wall_clearance(0.0, -1.0, 0.0, -1.0) < -1.0);
        assert!(live.wall_clearance(0.0, -1.0, 0.0, 0.0).is_nan());
    }

    #[test]
    fn a_failure_is_reported_and_a_reset_clears_it() {
        let mut live = short_paper();
        live.advance_to(0.5).unwrap();
        // The browser's tolerances are too narrow to make the paper's run
        // diverge (rtol = 1 is refused); a spent step budget fails it.
        assert!(live.set("solver.rtol", &SetValue::Number(1.0)).is_err());
        live.set("solver.max_steps", &SetValue::Number(1000.0))
            .unwrap();
        let e = live.advance_to(1e6).unwrap_err();
        let f = live.failure().expect("a failure");
        assert_eq!(f.kind(), "budget", "{e}");
        assert!(f.time >= 0.5 && f.time < 1e6, "{}", f.time);
        assert_eq!(e, f.error.to_string());
        live.set("solver.max_steps", &SetValue::Number(5e6))
            .unwrap();
        live.reset();
        assert_eq!(live.failure(), None);
        live.advance_to(1.0).unwrap();
        assert!(live.observation().px.is_finite());
        // Asking for the past is a usage error, not a failure.
        assert!(live.advance_to(0.5).is_err());
        assert_eq!(live.failure(), None);
    }
}
