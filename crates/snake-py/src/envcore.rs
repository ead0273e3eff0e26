//! The reinforcement-learning environment of `snake_rs.gym`, in plain Rust:
//! one snake stepped over one control interval, its observation and its
//! reward. `snake_rs.gym.SnakeEnv` (one snake) and `SnakeVectorEnv` (many,
//! stepped in parallel) both drive [`EnvCore`], so the two are equal step
//! for step by construction.
//!
//! The physics and the run loop are the core's: a [`Simulation`] of the
//! scenario (any robot, friction model, gait form, start, method and
//! solver options), advanced over each control interval by
//! [`Simulation::advance_driven`], which locates the model's events and
//! latches a stop (an episode on a course with `guidance.stop_at_end`
//! terminates at the course's end). What this module adds is how an
//! action drives the model (a [`snake_core::Drive`]):
//!
//! * [`ActionMode::Torque`]: u = a · `max_torque`, held over the interval
//!   (the model's external-torque input);
//! * [`ActionMode::JointTargets`]: joint references φ_ref = a · `max_joint_angle`,
//!   held over the interval and tracked by the scenario's PD law
//!   u = kp (φ_ref − φ) − kd φ̇ evaluated at every right-hand-side evaluation
//!   (with a constant reference both PD forms of the core are this law);
//! * [`ActionMode::Gait`]: the serpenoid's (α, ω, β, γ), mapped from [−1, 1]
//!   to their bounds, take effect from the start of the interval, tracked by
//!   the scenario's own controller. The gait's phase stays continuous when ω
//!   changes (see [`EnvSystem`]).
//!
//! The observation can end with the world's contact forces (Σ f_n per
//! link, the contact law's own numbers at the state, read from the core's
//! [`snake_core::world::World`]), and the reward can charge for the
//! interval's mean absolute joint power (the torques the model applies,
//! after the actuator's limits, at the interval's two ends).
//!
//! Every interval ends exactly on a multiple of the control interval (the
//! last integrator step is shortened to land there, since the input changes
//! there). Reaching the end of a course with `guidance.stop_at_end`
//! terminates the episode (not an error). A solver failure, a non-finite
//! state or a non-finite action ends
//! the episode with an error message; nothing here panics on any input and no
//! NaN reaches an observation.

use snake_core::integrate::{Method, Stepper};
use snake_core::{Controller, Drive, Simulation, SnakeModel, SolverOptions};
use snake_scenario::FromScenario;
use snake_scenario::Scenario;

/// Number of gait parameters of [`ActionMode::Gait`]: α, ω, β, γ.
pub const GAIT_PARAMETERS: usize = 4;

/// What the agent is rewarded for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Task {
    /// Move the CM along the start heading (`snake_rs/Snake-v0`).
    Forward,
    /// Reach a goal point sampled at reset (`snake_rs/SnakeGoal-v0`).
    Goal,
}

impl Task {
    /// The task of a name ("forward" or "goal").
    pub fn parse(name: &str) -> Option<Task> {
        match name {
            "forward" => Some(Task::Forward),
            "goal" => Some(Task::Goal),
            _ => None,
        }
    }
}

/// How an action in [−1, 1]^k drives the joints.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ActionMode {
    /// Joint torques u = a · max_torque (N·m), k = n − 1.
    Torque,
    /// Joint references φ_ref = a · max_joint_angle (rad), tracked by the
    /// scenario's PD gains at integrator rate, k = n − 1.
    JointTargets,
    /// Serpenoid parameters (α, ω, β, γ) within their bounds, k = 4.
    Gait,
}

impl ActionMode {
    /// The mode of a name ("torque", "joint_targets" or "gait").
    pub fn parse(name: &str) -> Option<ActionMode> {
        match name {
            "torque" => Some(ActionMode::Torque),
            "joint_targets" => Some(ActionMode::JointTargets),
            "gait" => Some(ActionMode::Gait),
            _ => None,
        }
    }
}

/// A configuration value out of range: the keyword, the value and what is
/// allowed.
#[derive(Debug, Clone, PartialEq)]
pub struct ConfigError {
    /// The keyword argument.
    pub key: String,
    /// The value as given.
    pub value: String,
    /// What is allowed.
    pub allowed: String,
}

impl std::fmt::Display for ConfigError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} = {} is out of range: {}",
            self.key, self.value, self.allowed
        )
    }
}

/// Everything that defines an environment besides the scenario. Units: s,
/// N·m, rad, rad/s, m.
#[derive(Debug, Clone, PartialEq)]
pub struct EnvConfig {
    /// The task.
    pub task: Task,
    /// The action mode.
    pub action: ActionMode,
    /// Simulated time per `step` (s), > 0.
    pub control_interval: f64,
    /// Torque of a = ±1 in [`ActionMode::Torque`] (N·m), > 0.
    pub max_torque: f64,
    /// Joint reference of a = ±1 in [`ActionMode::JointTargets`] (rad), > 0.
    pub max_joint_angle: f64,
    /// Lower bounds of (α, ω, β, γ) in [`ActionMode::Gait`] (rad, rad/s,
    /// rad, rad).
    pub gait_low: [f64; GAIT_PARAMETERS],
    /// Upper bounds of (α, ω, β, γ).
    pub gait_high: [f64; GAIT_PARAMETERS],
    /// Weight of the forward velocity (reward per m/s).
    pub forward_weight: f64,
    /// Weight of the control cost Σ a_i² (reward per unit).
    pub ctrl_cost_weight: f64,
    /// Weight of the power cost (reward per W), ≥ 0: the reward loses
    /// `power_cost_weight` · P̄, with P̄ the mean absolute joint power
    /// Σ |u_i φ̇_i| over the interval by the trapezoid rule on its two
    /// ends (the start after the action took effect).
    pub power_cost_weight: f64,
    /// Whether the observation ends with Σ f_n on each link (N, n
    /// entries): contact (tactile) sensing, zeros without obstacles or
    /// walls.
    pub contact_forces: bool,
    /// Goal task: weight of the approach speed (reward per m/s).
    pub progress_weight: f64,
    /// Goal task: reward on reaching the goal.
    pub goal_bonus: f64,
    /// Goal task: the goal is reached within this CM distance (m), > 0.
    pub goal_radius: f64,
    /// Goal task: range of the goal's distance from the start CM (m).
    pub goal_distance: (f64, f64),
    /// Goal task: the goal's bearing from the start heading is uniform in
    /// [−goal_bearing, goal_bearing] (rad), in [0, π].
    pub goal_bearing: f64,
    /// Half-width of the uniform noise on the start's joint angles (rad) and
    /// joint rates (rad/s), ≥ 0.
    pub reset_noise_scale: f64,
    /// Most integrator steps in one control interval before the episode ends
    /// with an error (a scenario too stiff to step), ≥ 1.
    pub max_solver_steps: u64,
}

impl EnvConfig {
    /// Checks every value's range.
    pub fn validate(&self) -> Result<(), ConfigError> {
        fn check(key: &str, value: f64, ok: bool, allowed: &str) -> Result<(), ConfigError> {
            if ok {
                Ok(())
            } else {
                Err(ConfigError {
                    key: key.to_string(),
                    value: format!("{value}"),
                    allowed: allowed.to_string(),
                })
            }
        }
        let positive =
            |key: &str, v: f64| check(key, v, v.is_finite() && v > 0.0, "finite and > 0");
        let finite = |key: &str, v: f64| check(key, v, v.is_finite(), "finite");
        positive("control_interval", self.control_interval)?;
        positive("max_torque", self.max_torque)?;
        positive("max_joint_angle", self.max_joint_angle)?;
        finite("forward_weight", self.forward_weight)?;
        check(
            "ctrl_cost_weight",
            self.ctrl_cost_weight,
            self.ctrl_cost_weight.is_finite() && self.ctrl_cost_weight >= 0.0,
            "finite and >= 0",
        )?;
        check(
            "power_cost_weight",
            self.power_cost_weight,
            self.power_cost_weight.is_finite() && self.power_cost_weight >= 0.0,
            "finite and >= 0 (reward per W)",
        )?;
        finite("progress_weight", self.progress_weight)?;
        finite("goal_bonus", self.goal_bonus)?;
        positive("goal_radius", self.goal_radius)?;
        let (lo, hi) = self.goal_distance;
        check(
            "goal_distance[0]",
            lo,
            lo.is_finite() && lo >= 0.0,
            "finite and >= 0 (m)",
        )?;
        check(
            "goal_distance[1]",
            hi,
            hi.is_finite() && hi >= lo,
            "finite and >= goal_distance[0] (m)",
        )?;
        check(
            "goal_bearing",
            self.goal_bearing,
            (0.0..=std::f64::consts::PI).contains(&self.goal_bearing),
            "in [0, pi] (rad)",
        )?;
        check(
            "reset_noise_scale",
            self.reset_noise_scale,
            self.reset_noise_scale.is_finite() && self.reset_noise_scale >= 0.0,
            "finite and >= 0 (rad, rad/s)",
        )?;
        if self.max_solver_steps == 0 {
            return Err(ConfigError {
                key: "max_solver_steps".into(),
                value: "0".into(),
                allowed: ">= 1".into(),
            });
        }
        const NAMES: [&str; GAIT_PARAMETERS] =
            ["amplitude", "angular_frequency", "phase_shift", "offset"];
        for ((name, &lo), &hi) in NAMES.iter().zip(&self.gait_low).zip(&self.gait_high) {
            let key = format!("gait_bounds[\"{name}\"]");
            check(&format!("{key}[0]"), lo, lo.is_finite(), "finite")?;
            check(
                &format!("{key}[1]"),
                hi,
                hi.is_finite() && hi >= lo,
                "finite and >= the lower bound",
            )?;
        }
        check(
            "gait_bounds[\"amplitude\"][0]",
            self.gait_low[0],
            self.gait_low[0] >= 0.0,
            ">= 0 (rad)",
        )?;
        check(
            "gait_bounds[\"angular_frequency\"][0]",
            self.gait_low[1],
            self.gait_low[1] > 0.0,
            "> 0 (rad/s), so that the gait's phase stays continuous",
        )?;
        Ok(())
    }
}

/// The env's drive of the model (a [`Drive`] of the core's
/// [`Simulation`], so every hook of the model, its analytic Jacobian
/// included, reaches the integrator through the core's one forwarding).
///
/// Gait phase: the serpenoid is a function of time, φ_ref(ωt + …). Changing
/// ω at time t would jump its phase by Δω·t, so the model sees the shifted
/// time t + `time_offset`, and a change of ω from ω to ω' moves the offset
/// so that ω'(t + offset') = ω(t + offset): the phase is continuous. Nothing
/// else in the model depends on time.
#[derive(Debug, Clone)]
struct EnvDrive {
    drive: DriveMode,
    time_offset: f64,
}

#[derive(Debug, Clone)]
enum DriveMode {
    /// The model's external torques, set per interval.
    Torque,
    /// PD tracking of held references; `u` is scratch.
    Targets {
        kp: f64,
        kd: f64,
        targets: Vec<f64>,
        u: Vec<f64>,
    },
    /// The scenario's controller tracking the model's gait.
    Gait,
}

impl Drive for EnvDrive {
    /// Under [`DriveMode::Targets`], sets the model's external torques to
    /// the PD law at `state`.
    fn prepare(&mut self, model: &mut SnakeModel, _t: f64, state: &[f64]) -> bool {
        if let DriveMode::Targets { kp, kd, targets, u } = &mut self.drive {
            let layout = model.layout();
            let theta = &state[layout.theta()];
            let rate = &state[layout.theta_rate()];
            for i in 0..u.len() {
                let phi = theta[i] - theta[i + 1];
                let phi_rate = rate[i] - rate[i + 1];
                u[i] = *kp * (targets[i] - phi) - *kd * phi_rate;
            }
            // n − 1 torques by construction (the scratch buffer).
            let _ = model.set_external_torques(u);
        }
        true
    }

    fn model_time(&self, t: f64) -> f64 {
        t + self.time_offset
    }

    // The model's Jacobian holds its external torques constant: not the
    // PD law of the targets, whose torques depend on the joint state.
    fn keeps_jacobian(&self) -> bool {
        !matches!(self.drive, DriveMode::Targets { .. })
    }
}

/// The quantities of one state that the info dict reports.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StateInfo {
    /// CM position (m).
    pub x_position: f64,
    /// CM position (m).
    pub y_position: f64,
    /// CM velocity (m/s).
    pub x_velocity: f64,
    /// CM velocity (m/s).
    pub y_velocity: f64,
    /// Forward velocity v_t = ṗx cos θ̄ + ṗy sin θ̄ (m/s).
    pub forward_velocity: f64,
    /// Joint power Σ u_i φ̇_i (W).
    pub power: f64,
    /// Absolute joint power Σ |u_i φ̇_i| (W).
    pub absolute_power: f64,
    /// Goal task: goal position (m).
    pub goal_x: f64,
    /// Goal task: goal position (m).
    pub goal_y: f64,
    /// Goal task: CM distance to the goal (m).
    pub distance_to_goal: f64,
}

/// What one `step` returns besides the observation.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct StepInfo {
    /// The reward: forward + progress + goal − ctrl − power.
    pub reward: f64,
    /// The episode ended: goal reached, or an error.
    pub terminated: bool,
    /// forward_weight · (displacement along the start heading) / Δt.
    pub reward_forward: f64,
    /// −ctrl_cost_weight · Σ a_i² (of the clipped action).
    pub reward_ctrl: f64,
    /// −power_cost_weight · (mean Σ |u_i φ̇_i| over the interval, W).
    pub reward_power: f64,
    /// Goal task: progress_weight · (distance before − after) / Δt.
    pub reward_progress: f64,
    /// Goal task: goal_bonus when reached, else 0.
    pub reward_goal: f64,
    /// Goal task: the goal was reached.
    pub is_success: bool,
    /// Accepted integrator steps in this interval.
    pub solver_steps: u64,
    /// Why the episode ended with an error, if it did.
    pub error: Option<String>,
}

/// One snake environment: the model, its stepper and the episode's state.
#[derive(Debug, Clone)]
pub struct EnvCore {
    config: EnvConfig,
    /// The core's driver: model, stepper, events, the latched stop.
    sim: Simulation,
    drive: EnvDrive,
    /// The scenario's model, gait, solver options and method, restored at
    /// reset.
    model0: SnakeModel,
    gait0: snake_core::Serpenoid,
    options: SolverOptions,
    method: Method,
    /// The scenario's start state, heading θ̄0 and CM.
    start: Vec<f64>,
    heading0: f64,
    origin: (f64, f64),
    goal: (f64, f64),
    /// Control intervals taken in this episode.
    steps: u64,
    /// Set when the episode ended (the reason); stepping then does nothing.
    ended: Option<String>,
    observation: Vec<f64>,
    info: StateInfo,
    action: Vec<f64>,
    scratch_state: Vec<f64>,
    scratch_u: Vec<f64>,
    scratch_obs: Vec<f64>,
    scratch_delta: Vec<f64>,
}

impl EnvCore {
    /// The environment of `scenario`, reset to the scenario's start (no
    /// noise; the goal, for the goal task, straight ahead at the nearest
    /// distance until the first `reset`). Errors name what is wrong.
    pub fn new(scenario: &Scenario, config: EnvConfig) -> Result<EnvCore, String> {
        config.validate().map_err(|e| e.to_string())?;
        let valid = scenario.to_valid("scenario").map_err(|e| e.to_string())?;
        let sim = Simulation::from_scenario(&valid).map_err(|e| e.to_string())?;
        let options = *sim.stepper().options();
        let method = sim.stepper().inner().method();
        let start = sim.state().to_vec();
        let mut model = sim.model().clone();
        let joints = model.links() - 1;
        let gait0 = *model.gait();
        let drive = match config.action {
            ActionMode::Torque => {
                model.set_controller(Controller::External);
                DriveMode::Torque
            }
            ActionMode::JointTargets => {
                let (kp, kd) = match *model.controller() {
                    Controller::Pd { kp, kd, .. } | Controller::PdReferenceRate { kp, kd, .. } => {
                        (kp, kd)
                    }
                    _ => {
                        return Err(format!(
                            "action = \"joint_targets\" tracks its references with the scenario's PD gains: \
                             it needs controller.kind = \"pd\" or \"pd_reference_rate\", not {:?}",
                            model.controller()
                        ))
                    }
                };
                model.set_controller(Controller::External);
                DriveMode::Targets {
                    kp,
                    kd,
                    targets: vec![0.0; joints],
                    u: vec![0.0; joints],
                }
            }
            ActionMode::Gait => {
                if matches!(model.controller(), Controller::External) {
                    return Err(
                        "action = \"gait\" needs a controller that tracks the gait: controller.kind \
                         \"external\" has none (use \"pd\" or \"pd_reference_rate\")"
                            .to_string(),
                    );
                }
                DriveMode::Gait
            }
        };
        let heading0 = model.heading(&start);
        let layout = model.layout();
        let origin = (start[layout.px()], start[layout.py()]);
        let drive = EnvDrive {
            drive,
            time_offset: 0.0,
        };
        let sim = Simulation::with_method(model.clone(), 0.0, &start, options, method)
            .map_err(|e| e.to_string())?;
        let obs_len = observation_len(&config, joints + 1);
        let action_len = action_len(config.action, joints + 1);
        let dim = start.len();
        let mut env = EnvCore {
            goal: (
                origin.0 + config.goal_distance.0 * heading0.cos(),
                origin.1 + config.goal_distance.0 * heading0.sin(),
            ),
            config,
            sim,
            drive,
            model0: model,
            gait0,
            options,
            method,
            start,
            heading0,
            origin,
            steps: 0,
            ended: None,
            observation: vec![0.0; obs_len],
            info: StateInfo::default(),
            action: vec![0.0; action_len],
            scratch_state: vec![0.0; dim],
            scratch_u: vec![0.0; joints],
            scratch_obs: vec![0.0; obs_len],
            scratch_delta: vec![0.0; joints + 1],
        };
        env.refresh();
        if env.observation.iter().any(|v| !v.is_finite()) {
            return Err("the scenario's start state gives a non-finite observation".into());
        }
        Ok(env)
    }

    /// The configuration.
    pub fn config(&self) -> &EnvConfig {
        &self.config
    }

    /// Number of links n.
    pub fn links(&self) -> usize {
        self.sim.model().links()
    }

    /// Length of the action vector.
    pub fn action_len(&self) -> usize {
        self.action.len()
    }

    /// Number of uniform [0, 1) numbers `reset` takes: 2(n − 1) for the
    /// noise on joint angles and rates, and 2 more (distance, bearing) for
    /// the goal task.
    pub fn draws_len(&self) -> usize {
        draws_len(self.config.task, self.links())
    }

    /// The observation's lower and upper bounds (see [`observation_bounds`]).
    pub fn observation_bounds(&self) -> (Vec<f64>, Vec<f64>) {
        observation_bounds(&self.config, self.links())
    }

    /// The observation's entry names (see [`observation_names`]).
    pub fn observation_names(&self) -> Vec<String> {
        observation_names(&self.config, self.links())
    }

    /// The current observation.
    pub fn observation(&self) -> &[f64] {
        &self.observation
    }

    /// The current state's info values.
    pub fn state_info(&self) -> &StateInfo {
        &self.info
    }

    /// Calls of `step` in this episode (as gymnasium's TimeLimit counts).
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// The simulated time of the episode (s).
    pub fn time(&self) -> f64 {
        self.sim.time()
    }

    /// The state (θ, p, θ̇, ṗ), as the core lays it out.
    pub fn state(&self) -> &[f64] {
        self.sim.state()
    }

    /// The integrator's work in this episode.
    pub fn solver_stats(&self) -> snake_core::SolverStats {
        self.sim.stats()
    }

    /// The simulation driving the episode (model, stepper, events).
    #[cfg(test)]
    pub fn simulation(&self) -> &Simulation {
        &self.sim
    }

    /// The goal point (m).
    pub fn goal(&self) -> (f64, f64) {
        self.goal
    }

    /// Starts an episode at t = 0 from the scenario's start with noise, and
    /// for the goal task a new goal. `draws` are [`draws_len`](Self::draws_len)
    /// numbers in [0, 1) (out-of-range or non-finite ones are an error):
    /// the first n − 1 give the joint-angle noise δφ_i = s(2d − 1), the next
    /// n − 1 the joint-rate noise, s = `reset_noise_scale`; the link angles
    /// and rates change by the Δθ with DΔθ = δφ and zero mean, so the mean
    /// heading, its rate and the CM are the scenario's. For the goal task
    /// the last two give the goal's distance from the start CM (uniform in
    /// `goal_distance`) and its bearing from the start heading (uniform in
    /// ±`goal_bearing`).
    pub fn reset(&mut self, draws: &[f64]) -> Result<(), String> {
        if draws.len() != self.draws_len() {
            return Err(format!(
                "reset needs {} random draws, got {}",
                self.draws_len(),
                draws.len()
            ));
        }
        if let Some(i) = draws.iter().position(|d| !(0.0..=1.0).contains(d)) {
            return Err(format!("random draw {i} = {} is not in [0, 1]", draws[i]));
        }
        let n = self.links();
        let layout = self.sim.model().layout();
        let s = self.config.reset_noise_scale;
        self.scratch_state.copy_from_slice(&self.start);
        for (range, noise) in [
            (layout.theta(), &draws[..n - 1]),
            (layout.theta_rate(), &draws[n - 1..2 * (n - 1)]),
        ] {
            // Δθ_n = 0 and Δθ_i = Δθ_(i+1) + δφ_i (so DΔθ = δφ), then
            // Δθ's mean removed; Δθ_i is the sum of δφ_i..δφ_(n-1).
            let mut delta = 0.0;
            let mut sum = 0.0;
            for i in (0..n - 1).rev() {
                delta += s * (2.0 * noise[i] - 1.0);
                self.scratch_delta[i] = delta;
                sum += delta;
            }
            self.scratch_delta[n - 1] = 0.0;
            let mean = sum / n as f64;
            for (slot, d) in self.scratch_state[range]
                .iter_mut()
                .zip(&self.scratch_delta)
            {
                *slot += d - mean;
            }
        }
        if self.config.task == Task::Goal {
            let (lo, hi) = self.config.goal_distance;
            let distance = lo + (hi - lo) * draws[2 * (n - 1)];
            let bearing = self.config.goal_bearing * (2.0 * draws[2 * (n - 1) + 1] - 1.0);
            let angle = self.heading0 + bearing;
            self.goal = (
                self.origin.0 + distance * angle.cos(),
                self.origin.1 + distance * angle.sin(),
            );
        }
        // The drive back to its start: the scenario's gait, zero inputs.
        self.drive.time_offset = 0.0;
        match &mut self.drive.drive {
            DriveMode::Torque => {}
            DriveMode::Targets { targets, .. } => targets.fill(0.0),
            DriveMode::Gait => {}
        }
        self.action.fill(0.0);
        // A fresh simulation of the scenario's model (its gait, zero
        // external torques, its guidance from the start): the step-size
        // controller's memory is part of the trajectory, so an episode must
        // not inherit the last one's.
        let mut model = self.model0.clone();
        model.set_gait(self.gait0);
        self.scratch_u.fill(0.0);
        let _ = model.set_external_torques(&self.scratch_u);
        self.sim =
            Simulation::with_method(model, 0.0, &self.scratch_state, self.options, self.method)
                .map_err(|e| e.to_string())?;
        self.steps = 0;
        self.ended = None;
        self.refresh();
        if self.observation.iter().any(|v| !v.is_finite()) {
            return Err("the start state gives a non-finite observation".into());
        }
        Ok(())
    }

    /// Advances one control interval under `action` (k numbers; values
    /// outside [−1, 1] are clipped). Never panics and never leaves a
    /// non-finite observation: a non-finite action, a solver failure or a
    /// non-finite result ends the episode (`terminated`, `error`), keeping
    /// the last finite observation. After the episode ended, `step` changes
    /// nothing and reports it ended again.
    pub fn step(&mut self, action: &[f64]) -> StepInfo {
        // Every call counts, as gymnasium's TimeLimit counts them.
        self.steps += 1;
        if let Some(reason) = &self.ended {
            return StepInfo {
                terminated: true,
                error: Some(format!(
                    "the episode has ended ({reason}); call reset() before step()"
                )),
                ..StepInfo::default()
            };
        }
        if action.len() != self.action.len() {
            return self.fail(format!(
                "the action must have {} entries, got {}",
                self.action.len(),
                action.len()
            ));
        }
        if let Some(i) = action.iter().position(|a| !a.is_finite()) {
            return self.fail(format!("action[{i}] = {} is not finite", action[i]));
        }
        for (slot, a) in self.action.iter_mut().zip(action) {
            *slot = a.clamp(-1.0, 1.0);
        }
        let dt = self.config.control_interval;
        let t_start = self.sim.time();
        let t_end = self.steps as f64 * dt;
        self.apply_action(t_start);
        // The interval's start under the new action, for the power cost.
        let (_, start_absolute_power) = self.joint_powers();

        let before = (self.info.x_position, self.info.y_position);
        let distance_before = self.info.distance_to_goal;
        let steps_before = self.sim.stats().accepted_steps;
        let reached = self
            .sim
            .advance_driven(t_end, self.config.max_solver_steps, &mut self.drive);
        let taken = self.sim.stats().accepted_steps - steps_before;
        let course_ended = match reached {
            Ok(true) => false,
            Ok(false) if self.sim.stopped_at().is_some() => true,
            Ok(false) => {
                return self.fail(format!(
                    "{} integrator steps did not reach the end of the control interval \
                     (t = {} s of {} s): the system is too stiff to step (e.g. gains too high); \
                     max_solver_steps sets the limit",
                    taken,
                    self.sim.time(),
                    t_end
                ));
            }
            Err(e) => return self.fail(format!("simulation failed: {e}")),
        };
        self.scratch_obs.copy_from_slice(&self.observation);
        let previous_info = self.info;
        self.refresh();
        if self.observation.iter().any(|v| !v.is_finite()) || !self.info_finite() {
            self.observation.copy_from_slice(&self.scratch_obs);
            self.info = previous_info;
            return self.fail(format!(
                "the state became non-finite at t = {} s",
                self.sim.time()
            ));
        }
        let c = &self.config;
        let (dx, dy) = (
            self.info.x_position - before.0,
            self.info.y_position - before.1,
        );
        let along = dx * self.heading0.cos() + dy * self.heading0.sin();
        let reward_forward = c.forward_weight * along / dt;
        let reward_ctrl = -c.ctrl_cost_weight * self.action.iter().map(|a| a * a).sum::<f64>();
        let reward_power =
            -c.power_cost_weight * 0.5 * (start_absolute_power + self.info.absolute_power);
        let (mut reward_progress, mut reward_goal, mut is_success) = (0.0, 0.0, false);
        if c.task == Task::Goal {
            reward_progress =
                c.progress_weight * (distance_before - self.info.distance_to_goal) / dt;
            is_success = self.info.distance_to_goal < c.goal_radius;
            if is_success {
                reward_goal = c.goal_bonus;
                self.ended = Some("the goal was reached".into());
            }
        }
        let reward = reward_forward + reward_ctrl + reward_power + reward_progress + reward_goal;
        if !reward.is_finite() {
            // Finite weights times finite terms can still overflow.
            return self.fail(format!(
                "the reward is not finite at t = {} s (forward {reward_forward}, ctrl \
                 {reward_ctrl}, power {reward_power}, progress {reward_progress}, goal \
                 {reward_goal}): a reward weight is too large",
                self.sim.time()
            ));
        }
        if course_ended {
            self.ended = Some(format!(
                "the end of the course was reached at t = {} s (guidance.stop_at_end)",
                self.sim.time()
            ));
        }
        StepInfo {
            reward,
            terminated: is_success || course_ended,
            reward_forward,
            reward_ctrl,
            reward_power,
            reward_progress,
            reward_goal,
            is_success,
            solver_steps: taken,
            error: None,
        }
    }

    /// Ends the episode with an error; the observation stays the last
    /// finite one.
    fn fail(&mut self, error: String) -> StepInfo {
        self.ended = Some(error.clone());
        StepInfo {
            terminated: true,
            error: Some(error),
            ..StepInfo::default()
        }
    }

    /// Sets the model's inputs from the clipped action, at time `t`.
    fn apply_action(&mut self, t: f64) {
        match &mut self.drive.drive {
            DriveMode::Torque => {
                for (u, a) in self.scratch_u.iter_mut().zip(&self.action) {
                    *u = a * self.config.max_torque;
                }
                let _ = self.sim.set_external_torques(&self.scratch_u);
            }
            DriveMode::Targets { targets, .. } => {
                for (target, a) in targets.iter_mut().zip(&self.action) {
                    *target = a * self.config.max_joint_angle;
                }
            }
            DriveMode::Gait => {
                let (lo, hi) = (self.config.gait_low, self.config.gait_high);
                let p: [f64; GAIT_PARAMETERS] =
                    std::array::from_fn(|i| lo[i] + 0.5 * (self.action[i] + 1.0) * (hi[i] - lo[i]));
                let mut gait = *self.sim.model().gait();
                // Keep the phase ω (t + offset) continuous across the change.
                let phase_time = t + self.drive.time_offset;
                self.drive.time_offset = gait.angular_frequency * phase_time / p[1] - t;
                gait.amplitude = p[0];
                gait.angular_frequency = p[1];
                gait.phase_shift = p[2];
                gait.offset = p[3];
                self.sim.model_mut().set_gait(gait);
            }
        }
    }

    /// The joint power Σ u_i φ̇_i and the absolute joint power
    /// Σ |u_i φ̇_i| (W) at the current time and state, with the torques the
    /// model applies there under the drive (after the actuator's limits).
    /// Leaves the state in `scratch_state`.
    fn joint_powers(&mut self) -> (f64, f64) {
        let t = self.sim.time();
        self.scratch_state.copy_from_slice(self.sim.state());
        let model = self.sim.model_mut();
        self.drive.prepare(model, t, &self.scratch_state);
        let tm = self.drive.model_time(t);
        model.joint_torques(tm, &self.scratch_state, &mut self.scratch_u);
        let rate = &self.scratch_state[model.layout().theta_rate()];
        let (mut power, mut absolute) = (0.0, 0.0);
        for (u, w) in self.scratch_u.iter().zip(rate.windows(2)) {
            let p = u * (w[0] - w[1]);
            power += p;
            absolute += p.abs();
        }
        (power, absolute)
    }

    fn info_finite(&self) -> bool {
        let i = &self.info;
        [
            i.x_position,
            i.y_position,
            i.x_velocity,
            i.y_velocity,
            i.forward_velocity,
            i.power,
            i.absolute_power,
            i.distance_to_goal,
        ]
        .iter()
        .all(|v| v.is_finite())
    }

    /// Recomputes the observation and the state info from the stepper's
    /// state.
    fn refresh(&mut self) {
        let state = self.sim.state();
        let model = self.sim.model();
        let layout = model.layout();
        let n = layout.links;
        let theta = &state[layout.theta()];
        let rate = &state[layout.theta_rate()];
        let (px, py) = (state[layout.px()], state[layout.py()]);
        let (vx, vy) = (state[layout.vx()], state[layout.vy()]);
        let heading = model.heading(state);
        let (sh, ch) = heading.sin_cos();
        let obs = &mut self.observation;
        for i in 0..n - 1 {
            obs[i] = theta[i] - theta[i + 1];
            obs[n - 1 + i] = rate[i] - rate[i + 1];
        }
        let k = 2 * (n - 1);
        obs[k] = sh;
        obs[k + 1] = ch;
        // CM velocity in the heading frame: along and across the heading.
        obs[k + 2] = vx * ch + vy * sh;
        obs[k + 3] = -vx * sh + vy * ch;
        let (gx, gy) = (self.goal.0 - px, self.goal.1 - py);
        if self.config.task == Task::Goal {
            obs[k + 4] = gx * ch + gy * sh;
            obs[k + 5] = -gx * sh + gy * ch;
        }
        let forward_velocity = model.forward_velocity(state);
        let (power, absolute_power) = self.joint_powers();
        if self.config.contact_forces {
            // Σ f_n per link, the world's contact law at this state (the
            // forces the dynamics apply); zeros without a world.
            let at = observation_len(&self.config, n) - n;
            let model = self.sim.model_mut();
            model.contacts_at(&self.scratch_state, |_| {});
            let sensed = &mut self.observation[at..at + n];
            match model.world() {
                Some(world) => sensed.copy_from_slice(&world.normal_force_sums()[..n]),
                None => sensed.fill(0.0),
            }
        }
        let goal_task = self.config.task == Task::Goal;
        self.info = StateInfo {
            x_position: px,
            y_position: py,
            x_velocity: vx,
            y_velocity: vy,
            forward_velocity,
            power,
            absolute_power,
            goal_x: if goal_task { self.goal.0 } else { 0.0 },
            goal_y: if goal_task { self.goal.1 } else { 0.0 },
            distance_to_goal: if goal_task { gx.hypot(gy) } else { 0.0 },
        };
    }
}

/// Length of the observation: φ (n − 1), φ̇ (n − 1), sin θ̄, cos θ̄, the CM
/// velocity along and across the heading, for the goal task the goal's
/// position relative to the CM along and across the heading, and with
/// `contact_forces` Σ f_n on each link (n).
pub fn observation_len(config: &EnvConfig, links: usize) -> usize {
    2 * (links - 1)
        + 4
        + if config.task == Task::Goal { 2 } else { 0 }
        + if config.contact_forces { links } else { 0 }
}

/// The observation's entry names, in order.
pub fn observation_names(config: &EnvConfig, links: usize) -> Vec<String> {
    let mut names: Vec<String> = (1..links).map(|i| format!("phi_{i}")).collect();
    names.extend((1..links).map(|i| format!("dphi_{i}")));
    for name in ["sin_heading", "cos_heading", "v_along", "v_across"] {
        names.push(name.to_string());
    }
    if config.task == Task::Goal {
        names.push("goal_along".to_string());
        names.push("goal_across".to_string());
    }
    if config.contact_forces {
        names.extend((1..=links).map(|i| format!("contact_fn_{i}")));
    }
    names
}

/// Bounds of the observation: [−1, 1] for the sine and cosine of the
/// heading, [0, ∞) for the contact forces (a normal force never pulls),
/// ±∞ for the rest (the joint angles overshoot a joint stop by a
/// stiffness-dependent amount, and the rates and speeds have no hard
/// bound).
pub fn observation_bounds(config: &EnvConfig, links: usize) -> (Vec<f64>, Vec<f64>) {
    let len = observation_len(config, links);
    let mut low = vec![f64::NEG_INFINITY; len];
    let mut high = vec![f64::INFINITY; len];
    let k = 2 * (links - 1);
    for i in [k, k + 1] {
        low[i] = -1.0;
        high[i] = 1.0;
    }
    if config.contact_forces {
        low[len - links..].fill(0.0);
    }
    (low, high)
}

/// Length of the action: n − 1 joints, or the 4 gait parameters.
pub fn action_len(action: ActionMode, links: usize) -> usize {
    match action {
        ActionMode::Torque | ActionMode::JointTargets => links - 1,
        ActionMode::Gait => GAIT_PARAMETERS,
    }
}

/// Number of uniform draws a reset takes (see [`EnvCore::reset`]).
pub fn draws_len(task: Task, links: usize) -> usize {
    2 * (links - 1) + if task == Task::Goal { 2 } else { 0 }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::alloc::{GlobalAlloc, Layout, System};
    use std::cell::Cell;

    /// Counts the allocations of the current thread.
    struct Counting;
    thread_local! {
        static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
    }
    unsafe impl GlobalAlloc for Counting {
        unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
            ALLOCATIONS.with(|a| a.set(a.get() + 1));
            // SAFETY: forwarded unchanged to the system allocator.
            unsafe { System.alloc(layout) }
        }
        unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
            // SAFETY: forwarded unchanged to the system allocator.
            unsafe { System.dealloc(ptr, layout) }
        }
    }
    #[global_allocator]
    static GLOBAL: Counting = Counting;

    fn allocations() -> u64 {
        ALLOCATIONS.with(|a| a.get())
    }

    fn config(task: Task, action: ActionMode) -> EnvConfig {
        EnvConfig {
            task,
            action,
            control_interval: 0.04,
            max_torque: 1.0,
            max_joint_angle: std::f64::consts::FRAC_PI_4,
            gait_low: [0.0, 0.5, 0.0, -0.5],
            gait_high: [1.0, 6.0, 2.0, 0.5],
            forward_weight: 1.0,
            ctrl_cost_weight: 1e-4,
            power_cost_weight: 0.0,
            contact_forces: false,
            progress_weight: 1.0,
            goal_bonus: 10.0,
            goal_radius: 0.1,
            goal_distance: (0.5, 1.5),
            goal_bearing: std::f64::consts::PI,
            reset_noise_scale: 0.1,
            max_solver_steps: 10_000,
        }
    }

    /// A deterministic sequence in [-1, 1].
    fn wave(k: usize, i: usize) -> f64 {
        ((k * 7 + i * 13) as f64 * 0.37).sin()
    }

    /// `steps` actions of `k` entries from [`wave`].
    fn waves(steps: usize, k: usize) -> Vec<Vec<f64>> {
        (0..steps)
            .map(|s| (0..k).map(|i| wave(s, i)).collect())
            .collect()
    }

    /// The paper's robot in the joint form on a 0.3 m course that stops at
    /// its end.
    fn short_course(sets: &[&str]) -> Scenario {
        let mut all = vec![
            "gait.applied_to=joints",
            "guidance.kind=path",
            "guidance.waypoints=[[0,0],[0.3,0]]",
            "guidance.stop_at_end=true",
        ];
        all.extend_from_slice(sets);
        Scenario::paper().with_overrides_str(&all, "test").unwrap()
    }

    /// The gait action of the paper's α = 30°, ω = 3 rad/s, β = 60°, γ = 0.
    fn paper_gait_action(c: &EnvConfig) -> Vec<f64> {
        let p = [30f64.to_radians(), 3.0, 60f64.to_radians(), 0.0];
        (0..GAIT_PARAMETERS)
            .map(|i| 2.0 * (p[i] - c.gait_low[i]) / (c.gait_high[i] - c.gait_low[i]) - 1.0)
            .collect()
    }

    #[test]
    fn an_episode_on_a_course_that_stops_at_its_end_terminates_there() {
        let c = config(Task::Forward, ActionMode::Gait);
        let action = paper_gait_action(&c);
        let mut env = EnvCore::new(&short_course(&[]), c).unwrap();
        let mut ended = None;
        for k in 0..1000 {
            let info = env.step(&action);
            assert_eq!(info.error, None, "step {k}");
            if info.terminated {
                ended = Some(k);
                break;
            }
        }
        let k = ended.expect("the episode terminates at the course's end");
        let stop = env.simulation().stopped_at().expect("stopped");
        assert_eq!(env.time(), stop);
        assert!(stop > k as f64 * 0.04 && stop <= (k + 1) as f64 * 0.04);
        // The CM is past the end of the course.
        assert!(env.state_info().x_position >= 0.3 - 1e-9);
        let again = env.step(&action);
        assert!(again.terminated);
        assert!(again.error.unwrap().contains("course"));
    }

    /// With the stiff method the env's drive keeps the model's analytic
    /// Jacobian (forwarded by the core's wrapper), so a Jacobian costs no
    /// right-hand-side evaluations per column: far fewer evaluations than
    /// finite differences (2n + 4 = 14 per Jacobian) would take.
    #[test]
    fn the_stiff_method_uses_the_analytic_jacobian_through_the_drive() {
        let s = Scenario::paper()
            .with_overrides_str(&["solver.method=stiff"], "test")
            .unwrap();
        let c = config(Task::Forward, ActionMode::Gait);
        let action = paper_gait_action(&c);
        let mut env = EnvCore::new(&s, c).unwrap();
        for _ in 0..25 {
            assert_eq!(env.step(&action).error, None);
        }
        let stats = env.solver_stats();
        assert!(stats.jacobian_evaluations > 0);
        let per_step = stats.rhs_evaluations as f64 / stats.accepted_steps as f64;
        let per_jacobian_fd =
            14.0 * stats.jacobian_evaluations as f64 / stats.accepted_steps as f64;
        assert!(
            per_step < per_jacobian_fd,
            "{per_step} evaluations per step: the Jacobian is not the analytic one"
        );
    }

    #[test]
    fn a_step_allocates_nothing() {
        for action in [
            ActionMode::Torque,
            ActionMode::JointTargets,
            ActionMode::Gait,
        ] {
            for task in [Task::Forward, Task::Goal] {
                let mut env = EnvCore::new(&Scenario::paper(), config(task, action)).unwrap();
                let draws = vec![0.3; env.draws_len()];
                env.reset(&draws).unwrap();
                let actions = waves(20, env.action_len());
                env.step(&actions[0]); // warm-up
                let before = allocations();
                for a in &actions[1..] {
                    let info = env.step(a);
                    assert!(info.error.is_none(), "{:?}", info.error);
                }
                assert_eq!(allocations() - before, 0, "{action:?} {task:?}");
            }
        }
    }

    /// The paper's robot in a corridor of two walls it pushes on, with a
    /// servo's limits and joint stops.
    fn corridor_with_servo() -> Scenario {
        Scenario::from_toml_str(
            r#"
            [robot]
            radius = 0.03
            [actuator]
            stall_torque = 2.94
            no_load_speed = 8.73
            max_power = 6.4
            [joints]
            max_angle_deg = 90.0
            [[wall]]
            point = [0.0, -0.12]
            normal = [0.0, 1.0]
            [[wall]]
            point = [0.0, 0.12]
            normal = [0.0, -1.0]
            "#,
            "test",
        )
        .unwrap()
    }

    #[test]
    fn a_step_with_contact_forces_and_a_power_cost_allocates_nothing() {
        for action in [
            ActionMode::Torque,
            ActionMode::JointTargets,
            ActionMode::Gait,
        ] {
            let mut c = config(Task::Goal, action);
            c.contact_forces = true;
            c.power_cost_weight = 0.01;
            let mut env = EnvCore::new(&corridor_with_servo(), c).unwrap();
            env.reset(&vec![0.3; env.draws_len()]).unwrap();
            let actions = waves(40, env.action_len());
            env.step(&actions[0]); // warm-up
            let before = allocations();
            let mut touched = 0.0f64;
            for a in &actions[1..] {
                let info = env.step(a);
                assert!(info.error.is_none(), "{:?}", info.error);
                assert!(info.reward_power <= 0.0);
                let obs = env.observation();
                let sensed = &obs[obs.len() - 5..];
                assert!(sensed.iter().all(|f| f.is_finite() && *f >= 0.0));
                touched = touched.max(sensed.iter().copied().fold(0.0, f64::max));
            }
            assert_eq!(allocations() - before, 0, "{action:?}");
            assert!(touched > 0.0, "{action:?}: the walls were never touched");
        }
    }

    #[test]
    fn an_overflowing_reward_ends_the_episode_instead_of_reaching_the_agent() {
        let mut c = config(Task::Forward, ActionMode::Torque);
        c.power_cost_weight = 1e308;
        let mut env = EnvCore::new(&Scenario::paper(), c).unwrap();
        env.reset(&vec![0.5; env.draws_len()]).unwrap();
        let info = env.step(&[1.0, -1.0, 1.0, -1.0]);
        assert!(info.terminated);
        assert!(info.error.unwrap().contains("reward is not finite"));
        assert_eq!(info.reward, 0.0);
        assert!(env.observation().iter().all(|v| v.is_finite()));
    }

    #[test]
    fn the_gait_phase_is_continuous_across_a_change_of_omega() {
        let mut env =
            EnvCore::new(&Scenario::paper(), config(Task::Forward, ActionMode::Gait)).unwrap();
        env.reset(&vec![0.5; env.draws_len()]).unwrap();
        let joints = env.links() - 1;
        let (mut before, mut after) = (vec![0.0; joints], vec![0.0; joints]);
        let mut rates = vec![0.0; joints];
        for (k, omega_action) in [-0.8, 0.9, -1.0, 0.2, 1.0].into_iter().enumerate() {
            // Same amplitude, phase shift and offset; only omega changes.
            let a = [0.3, omega_action, -0.2, 0.1];
            let t = env.time();
            let gait = *env.sim.model().gait();
            gait.joint_references(t + env.drive.time_offset, &mut before, &mut rates);
            env.action.copy_from_slice(&a);
            env.apply_action(t);
            let new = *env.sim.model().gait();
            if k > 0 {
                assert_ne!(new.angular_frequency, gait.angular_frequency);
                new.joint_references(t + env.drive.time_offset, &mut after, &mut rates);
                for (x, y) in before.iter().zip(&after) {
                    assert!((x - y).abs() < 1e-9, "{x} vs {y} at t = {t}");
                }
            }
            env.step(&a);
        }
    }

    #[test]
    fn reset_noise_gives_the_drawn_joint_angles_with_the_mean_kept() {
        let mut env = EnvCore::new(
            &Scenario::paper(),
            config(Task::Forward, ActionMode::JointTargets),
        )
        .unwrap();
        let n = env.links();
        let draws: Vec<f64> = (0..env.draws_len())
            .map(|i| (i as f64 * 0.29) % 1.0)
            .collect();
        env.reset(&draws).unwrap();
        let state = env.state().to_vec();
        let layout = env.sim.model().layout();
        for (range, noise) in [
            (layout.theta(), &draws[..n - 1]),
            (layout.theta_rate(), &draws[n - 1..2 * (n - 1)]),
        ] {
            let v = &state[range];
            for i in 0..n - 1 {
                let expected = 0.1 * (2.0 * noise[i] - 1.0);
                assert!((v[i] - v[i + 1] - expected).abs() < 1e-15);
            }
            assert!(v.iter().sum::<f64>().abs() < 1e-15);
        }
        assert!(env.reset(&draws[1..]).is_err());
        let mut bad = draws.clone();
        bad[0] = f64::NAN;
        assert!(env.reset(&bad).is_err());
    }
}
