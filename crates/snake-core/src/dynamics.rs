//! The right-hand side of the snake model (docs/model.md, "Dynamics"): the
//! reduced form M(θ)θ̈ + W(θ)θ̇² − lSK f_Rx + lCK f_Ry − τ_R = Dᵀu and the CM
//! equation n·m·p̈ = Eᵀf_R, written to fill preallocated buffers; and the
//! dispatch to the banded O(n) form of [`crate::banded`] that gives the same
//! motion (see [`Formulation`]).

use nalgebra::{DMatrix, DVector};

use crate::actuator::{Actuator, JointStops};
use crate::banded::{chain_link_positions, chain_link_velocities, BandedWorkspace};
use crate::control::{clamp_torques, Controller};
use crate::friction::Friction;
use crate::gait::{Ramp, Serpenoid};
use crate::guidance::{Guidance, GuidanceOutput};
use crate::integrate::{EventAction, EventDirection, OdeSystem};
use crate::jacobian::{JacobianWorkspace, TorqueLaw};
use crate::robot::{Robot, RobotParams};
use crate::world::{World, WorldSpec};

/// Where each quantity sits in the state vector
/// x = (θ₁…θₙ, px, py, θ̇₁…θ̇ₙ, ṗx, ṗy, auxiliary…): the 2n + 4 mechanical
/// states, then the auxiliary states that some options integrate along
/// with them (one mechanism for all): the actuator's lagged torques
/// u_a (N·m, n − 1, with `actuator.time_constant`), then the ILOS integral
/// state y_int (m, one, with `guidance.kind = "integral_path"`). Without
/// those options the state is the mechanical one, of length 2n + 4.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StateLayout {
    /// Number of links n.
    pub links: usize,
    /// Whether the n − 1 lagged actuator torques follow the mechanical
    /// states.
    pub torque_lag: bool,
    /// Whether the ILOS integral state follows (after the torques).
    pub integral: bool,
}

impl StateLayout {
    /// The mechanical layout of `links` links: no auxiliary state.
    pub fn mechanical(links: usize) -> StateLayout {
        StateLayout {
            links,
            torque_lag: false,
            integral: false,
        }
    }
    /// Length of the mechanical part, 2n + 4.
    pub fn mechanical_dimension(&self) -> usize {
        2 * self.links + 4
    }
    /// Length of the state vector: 2n + 4 plus the auxiliary states.
    pub fn dimension(&self) -> usize {
        self.mechanical_dimension() + self.auxiliary_count()
    }
    /// Number of auxiliary states.
    pub fn auxiliary_count(&self) -> usize {
        let lag = if self.torque_lag {
            self.links.saturating_sub(1)
        } else {
            0
        };
        lag + usize::from(self.integral)
    }
    /// Range of the auxiliary states (empty without any).
    pub fn auxiliary(&self) -> std::ops::Range<usize> {
        self.mechanical_dimension()..self.dimension()
    }
    /// Range of the lagged actuator torques u_a (N·m), n − 1, if they are
    /// states.
    pub fn torque_states(&self) -> Option<std::ops::Range<usize>> {
        let start = self.mechanical_dimension();
        self.torque_lag
            .then(|| start..start + self.links.saturating_sub(1))
    }
    /// Index of the ILOS integral state y_int (m), if it is a state.
    pub fn integral_state(&self) -> Option<usize> {
        self.integral.then(|| self.dimension() - 1)
    }
    /// Range of the link angles θ (rad).
    pub fn theta(&self) -> std::ops::Range<usize> {
        0..self.links
    }
    /// Index of px (m).
    pub fn px(&self) -> usize {
        self.links
    }
    /// Index of py (m).
    pub fn py(&self) -> usize {
        self.links + 1
    }
    /// Range of the link angular velocities θ̇ (rad/s).
    pub fn theta_rate(&self) -> std::ops::Range<usize> {
        self.links + 2..2 * self.links + 2
    }
    /// Index of ṗx (m/s).
    pub fn vx(&self) -> usize {
        2 * self.links + 2
    }
    /// Index of ṗy (m/s).
    pub fn vy(&self) -> usize {
        2 * self.links + 3
    }
}

/// How the right-hand side computes the accelerations. Both give the same
/// motion up to rounding (a test checks 1e-9 on random states).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Formulation {
    /// The reduced form M(θ)θ̈ = … with the dense n×n mass matrix and the
    /// constant K and V products: O(n²) per evaluation plus an O(n³)
    /// Cholesky factorisation, and O(n²) memory.
    Reduced,
    /// The constrained form with the joint forces as unknowns, a
    /// block-tridiagonal SPD system solved by block elimination, or, for
    /// links of large inertia ratio, the augmented banded system in (θ̈, h)
    /// ([`crate::banded`]): O(n) time and memory.
    Banded,
    /// The faster of the two for the robot: [`Formulation::Banded`] from
    /// [`AUTO_BANDED_FROM_LINKS`] links on (from [`AUTO_AUGMENTED_FROM_LINKS`]
    /// for links of large inertia ratio), [`Formulation::Reduced`] below.
    /// Both are accurate for every robot.
    #[default]
    Auto,
}

/// Smallest number of links for which [`Formulation::Auto`] chooses the
/// banded form. Measured with `cargo bench --bench compare -- scaling` (see
/// docs/performance.md): the banded form is faster than the reduced one at
/// every size, from 2 links (75 vs 123 ns per evaluation) to 1000
/// (30 µs vs 144 ms), so `Auto` means banded for every snake of ordinary
/// links.
pub const AUTO_BANDED_FROM_LINKS: usize = 2;

/// Smallest number of links for which [`Formulation::Auto`] chooses the
/// banded form when the links' inertia ratio m·l²/J exceeds
/// [`crate::banded::JOINT_FORCE_MAX_INERTIA_RATIO`]: the banded form then
/// solves its larger augmented system, 2.5–3.7× the cost of its
/// joint-force path, and is slower than the reduced form below about 15
/// links (`cargo bench --bench compare -- inertia-ratio`: 408 vs 327 ns at
/// n = 5, 1.3 vs 0.92 µs at 10, 1.95 vs 2.84 µs at 20, 12.6 vs 132 µs at
/// 100).
pub const AUTO_AUGMENTED_FROM_LINKS: usize = 16;

impl Formulation {
    /// The concrete form (never `Auto`) used for a robot.
    pub fn resolve(self, params: &RobotParams) -> Formulation {
        let augmented = params.inertia_ratio() > crate::banded::JOINT_FORCE_MAX_INERTIA_RATIO;
        let from = if augmented {
            AUTO_AUGMENTED_FROM_LINKS
        } else {
            AUTO_BANDED_FROM_LINKS
        };
        match self {
            Formulation::Auto if params.links >= from => Formulation::Banded,
            Formulation::Auto => Formulation::Reduced,
            other => other,
        }
    }
}

/// Everything derived from one state at one time that a recorder needs:
/// one CSV row. Built with [`SnakeModel::observe`].
#[derive(Debug, Clone, PartialEq)]
pub struct Observation {
    /// Time (s).
    pub t: f64,
    /// CM position (m).
    pub px: f64,
    /// CM position (m).
    pub py: f64,
    /// CM velocity (m/s).
    pub vx: f64,
    /// CM velocity (m/s).
    pub vy: f64,
    /// Forward velocity v_t = ṗx cos θ̄ + ṗy sin θ̄ (m/s).
    pub forward_velocity: f64,
    /// Heading θ̄, the mean link angle (rad).
    pub heading: f64,
    /// Link angles θ (rad), n.
    pub theta: Vec<f64>,
    /// Link angular velocities θ̇ (rad/s), n.
    pub theta_rate: Vec<f64>,
    /// Joint angles φ = Dθ (rad), n − 1.
    pub phi: Vec<f64>,
    /// Joint references φ_ref (rad), n − 1: the gait's, whatever the
    /// controller.
    pub phi_ref: Vec<f64>,
    /// Joint torques u (N·m), n − 1, after any torque limit.
    pub torques: Vec<f64>,
    /// Link CM x coordinates (m), n.
    pub x: Vec<f64>,
    /// Link CM y coordinates (m), n.
    pub y: Vec<f64>,
    /// Joint power Σ u_i φ̇_i (W): the mechanical power the actuators put in
    /// (net: a joint doing negative work cancels one doing positive work).
    pub power: f64,
    /// Absolute joint power Σ |u_i φ̇_i| (W), with φ̇_i = θ̇_i − θ̇_{i+1}:
    /// what actuators that cannot recover energy spend (the integrand of
    /// the metrics' `mean_absolute_power` and cost of transport).
    pub absolute_power: f64,
    /// The guidance's outputs (joint offset φ0, heading reference,
    /// cross-track error, active segment) when guidance is on, `None`
    /// without guidance.
    pub guidance: Option<GuidanceOutput>,
    /// Whether the guidance is path following (its CSV row has the
    /// `cross_track_error` and `segment` columns).
    pub guidance_path: bool,
    /// Σ f_n on each link (N), n, when the world has obstacles or walls;
    /// empty otherwise.
    pub contact_normal: Vec<f64>,
    /// The joint stops' torques τ_s (N·m), n − 1, added to u in the
    /// joints; zero without joint limits.
    pub stop_torques: Vec<f64>,
    /// Whether the model has joint limits (`[joints]`): its CSV row then
    /// has the `stop_torque_*` columns.
    pub joint_stops: bool,
    /// The ILOS integral state y_int (m) with `guidance.kind =
    /// "integral_path"`, `None` otherwise.
    pub integral_state: Option<f64>,
}

impl Observation {
    /// An all-zero observation sized for `links` links.
    pub fn new(links: usize) -> Observation {
        Observation {
            t: 0.0,
            px: 0.0,
            py: 0.0,
            vx: 0.0,
            vy: 0.0,
            forward_velocity: 0.0,
            heading: 0.0,
            theta: vec![0.0; links],
            theta_rate: vec![0.0; links],
            phi: vec![0.0; links - 1],
            phi_ref: vec![0.0; links - 1],
            torques: vec![0.0; links - 1],
            x: vec![0.0; links],
            y: vec![0.0; links],
            power: 0.0,
            absolute_power: 0.0,
            guidance: None,
            guidance_path: false,
            contact_normal: Vec::new(),
            stop_torques: vec![0.0; links - 1],
            joint_stops: false,
            integral_state: None,
        }
    }
}

/// Preallocated work space of the right-hand side.
#[derive(Debug, Clone)]
struct Scratch {
    sin: DVector<f64>,
    cos: DVector<f64>,
    sin_rate: DVector<f64>,
    cos_rate: DVector<f64>,
    link_vx: DVector<f64>,
    link_vy: DVector<f64>,
    force_x: DVector<f64>,
    force_y: DVector<f64>,
    k_force_x: DVector<f64>,
    k_force_y: DVector<f64>,
    cos_rate_sq: DVector<f64>,
    sin_rate_sq: DVector<f64>,
    v_cos_rate_sq: DVector<f64>,
    v_sin_rate_sq: DVector<f64>,
    rhs: Vec<f64>,
    mass_matrix: DMatrix<f64>,
    phi: Vec<f64>,
    phi_rate: Vec<f64>,
    phi_ref: Vec<f64>,
    phi_ref_rate: Vec<f64>,
    phi_ref_acceleration: Vec<f64>,
    /// The controller's command (ū for feedback linearisation).
    command: Vec<f64>,
    torques: Vec<f64>,
    /// The controller's torque u_c before the actuator's lag (its state
    /// follows it), with a lag; without one, before the limits, with a
    /// limit.
    demand: Vec<f64>,
    /// Joint-stop torques τ_s and u + τ_s, with joint limits.
    stop_torques: Vec<f64>,
    joint_torques: Vec<f64>,
    /// Joints whose torque a limit changed at the last evaluation.
    limited: usize,
    /// Feedback linearisation in the reduced form: M⁻¹Dᵀ (n × (n−1)),
    /// D M⁻¹ Dᵀ ((n−1) × (n−1)), M⁻¹b; empty unless needed.
    pfl_minv_dt: DMatrix<f64>,
    pfl_schur: DMatrix<f64>,
    pfl_bias: Vec<f64>,
    /// (β, sin β, cos β) of the gait's phase shift β at the last torque
    /// evaluation: the gait's rotation from joint to joint, recomputed only
    /// when β changes.
    phase_rotation: (f64, f64, f64),
    /// What `phi_ref`, `phi_ref_rate` (and `phi_ref_acceleration`, if the
    /// flag is set) were last computed from: the bits of t and the gait in
    /// force. Evaluations at one time with one gait (the columns of a
    /// finite-difference Jacobian) reuse them.
    reference_key: Option<(u64, Serpenoid, bool)>,
}

impl Scratch {
    /// Work space for `n` links; the n×n mass matrix only when `dense`, the
    /// dense feedback-linearisation work space only when `dense && pfl`.
    fn new(n: usize, dense: bool, pfl: bool) -> Scratch {
        let v = || DVector::zeros(n);
        Scratch {
            sin: v(),
            cos: v(),
            sin_rate: v(),
            cos_rate: v(),
            link_vx: v(),
            link_vy: v(),
            force_x: v(),
            force_y: v(),
            k_force_x: v(),
            k_force_y: v(),
            cos_rate_sq: v(),
            sin_rate_sq: v(),
            v_cos_rate_sq: v(),
            v_sin_rate_sq: v(),
            rhs: vec![0.0; n],
            mass_matrix: if dense {
                DMatrix::zeros(n, n)
            } else {
                DMatrix::zeros(0, 0)
            },
            phi: vec![0.0; n - 1],
            phi_rate: vec![0.0; n - 1],
            phi_ref: vec![0.0; n - 1],
            phi_ref_rate: vec![0.0; n - 1],
            phi_ref_acceleration: vec![0.0; n - 1],
            command: vec![0.0; n - 1],
            torques: vec![0.0; n - 1],
            demand: vec![0.0; n - 1],
            stop_torques: vec![0.0; n - 1],
            joint_torques: vec![0.0; n - 1],
            limited: 0,
            pfl_minv_dt: if dense && pfl {
                DMatrix::zeros(n, n - 1)
            } else {
                DMatrix::zeros(0, 0)
            },
            pfl_schur: if dense && pfl {
                DMatrix::zeros(n - 1, n - 1)
            } else {
                DMatrix::zeros(0, 0)
            },
            pfl_bias: vec![0.0; if dense && pfl { n } else { 0 }],
            phase_rotation: (f64::NAN, f64::NAN, f64::NAN),
            reference_key: None,
        }
    }
}

/// A slice of the wrong length given to the model (e.g. external torques
/// that are not n − 1 values).
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("{what}: {found} values given, {expected} expected")]
pub struct LengthError {
    /// What the values were for.
    pub what: &'static str,
    /// The length the model needs.
    pub expected: usize,
    /// The length given.
    pub found: usize,
}

/// The snake: robot, ground, gait and joint controller, as an [`OdeSystem`]
/// on the state of [`StateLayout`].
#[derive(Debug, Clone)]
pub struct SnakeModel {
    robot: Robot,
    friction: Friction,
    gait: Serpenoid,
    controller: Controller,
    torque_limit: Option<f64>,
    /// The motor's limits and lag, after the controller.
    actuator: Actuator,
    /// Mechanical joint limits, if any.
    stops: Option<JointStops>,
    /// The gait's start-up ramp.
    ramp: Ramp,
    external_torques: Vec<f64>,
    /// Heading control or path following, steering through the joint
    /// offset (joint form).
    guidance: Option<Guidance>,
    /// The guidance's outputs at the last torque evaluation.
    guidance_output: Option<GuidanceOutput>,
    /// The concrete form in use (never `Auto`).
    formulation: Formulation,
    scratch: Scratch,
    banded: BandedWorkspace,
    /// Work space of the analytic Jacobian ([`crate::jacobian`]).
    jacobian: JacobianWorkspace,
    /// Obstacles, walls, slope and friction patches ([`crate::world`]);
    /// `None` for the paper's empty, level, uniform floor.
    world: Option<Box<World>>,
}

impl SnakeModel {
    /// Assembles the model with [`Formulation::Auto`]. Everything the
    /// right-hand side needs is allocated here (for the reduced form this
    /// builds the robot's dense matrices), so that evaluating it never
    /// allocates.
    pub fn new(
        robot: Robot,
        friction: impl Into<Friction>,
        gait: Serpenoid,
        controller: Controller,
    ) -> Self {
        Self::with_formulation(robot, friction, gait, controller, Formulation::Auto)
    }

    /// Assembles the model with the given formulation.
    pub fn with_formulation(
        robot: Robot,
        friction: impl Into<Friction>,
        gait: Serpenoid,
        controller: Controller,
        formulation: Formulation,
    ) -> Self {
        let n = robot.links();
        let formulation = formulation.resolve(robot.params());
        let dense = formulation == Formulation::Reduced;
        if dense {
            robot.build_dense_matrices();
        }
        let jacobian = JacobianWorkspace::new(&robot);
        SnakeModel {
            jacobian,
            robot,
            friction: friction.into(),
            gait,
            controller,
            torque_limit: None,
            actuator: Actuator::UNLIMITED,
            stops: None,
            ramp: Ramp::NONE,
            external_torques: vec![0.0; n - 1],
            guidance: None,
            guidance_output: None,
            formulation,
            scratch: Scratch::new(n, dense, controller.is_model_based()),
            banded: BandedWorkspace::new(n),
            world: None,
        }
    }

    /// The formulation in use ([`Formulation::Reduced`] or
    /// [`Formulation::Banded`], never `Auto`).
    pub fn formulation(&self) -> Formulation {
        self.formulation
    }

    /// Switches the formulation (`Auto` is resolved as in
    /// [`Formulation::resolve`]). Switching to the reduced form allocates
    /// its n×n work space and the robot's dense matrices (once); switching
    /// to the banded form
    /// frees the work space. Callers driving an integrator need not
    /// invalidate its derivative: both forms give the same values.
    pub fn set_formulation(&mut self, formulation: Formulation) {
        let n = self.links();
        let formulation = formulation.resolve(self.robot.params());
        if formulation == self.formulation {
            return;
        }
        let dense = formulation == Formulation::Reduced;
        if dense {
            self.robot.build_dense_matrices();
        }
        self.scratch = Scratch::new(n, dense, self.controller.is_model_based());
        self.formulation = formulation;
    }

    /// Whether the right-hand side depends on the CM position (px, py).
    /// The dynamics are translation invariant, so only position-dependent
    /// inputs (guidance, whose φ0 depends on (px, py) through the path)
    /// make it so. A stiff integrator skips the Jacobian columns of
    /// independent components.
    pub fn depends_on_position(&self) -> bool {
        self.guidance.is_some() || self.world.as_ref().is_some_and(|w| w.depends_on_position())
    }

    /// The world (obstacles, walls, slope, friction patches), if any.
    pub fn world(&self) -> Option<&World> {
        self.world.as_deref()
    }

    /// Sets the world ([`crate::world`]); `None`, or a spec that
    /// [`WorldSpec::is_empty`], is the paper's empty level floor (the model
    /// then computes exactly as without a world). Allocates the world's
    /// work space and broad phase.
    pub fn set_world(&mut self, spec: Option<WorldSpec>) {
        self.world = spec
            .filter(|s| !s.is_empty())
            .map(|s| Box::new(World::new(s, self.robot.params(), self.friction)));
    }

    /// The world's loads at `state` (friction per link, contact and
    /// gravity forces), into the world's work space.
    fn evaluate_world(&mut self, state: &[f64]) {
        self.evaluate_world_in(state, true);
    }

    /// [`evaluate_world`](Self::evaluate_world), kept in the world's memo
    /// only if `remember` ([`World::evaluate_transient`] otherwise: an
    /// integrator's stages are not asked for again).
    fn evaluate_world_in(&mut self, state: &[f64], remember: bool) {
        let layout = self.layout();
        if let Some(world) = self.world.as_deref_mut() {
            let evaluate = if remember {
                World::evaluate
            } else {
                World::evaluate_transient
            };
            evaluate(
                world,
                self.robot.params(),
                &state[layout.theta()],
                &state[layout.theta_rate()],
                (state[layout.px()], state[layout.py()]),
                (state[layout.vx()], state[layout.vy()]),
            );
        }
    }

    /// The world evaluated at `state` (its loads, normal forces and
    /// penetration), `None` without a world.
    pub(crate) fn world_at(&mut self, state: &[f64]) -> Option<&World> {
        self.evaluate_world(state);
        self.world.as_deref()
    }

    /// Calls `each` with every contact at `state` (link, obstacle or wall,
    /// point, normal, forces); nothing without obstacles or walls.
    pub fn contacts_at(&mut self, state: &[f64], each: impl FnMut(crate::world::Contact)) {
        let layout = self.layout();
        if let Some(world) = self.world.as_deref_mut() {
            world.evaluate_with(
                self.robot.params(),
                &state[layout.theta()],
                &state[layout.theta_rate()],
                (state[layout.px()], state[layout.py()]),
                (state[layout.vx()], state[layout.vy()]),
                each,
            );
        }
    }

    /// The guidance (heading control or path following), if on.
    pub fn guidance(&self) -> Option<&Guidance> {
        self.guidance.as_ref()
    }

    /// Sets the guidance (or `None` to turn it off). While it is on, its
    /// joint offset φ0, computed from the state at every evaluation,
    /// replaces the gait's offset γ (with zero time derivatives); it needs
    /// the joint form of the gait (the scenario refuses the link form, in
    /// which the offset cancels). Its active segment is kept; call
    /// [`reset_guidance`](Self::reset_guidance) at a run's start.
    pub fn set_guidance(&mut self, guidance: Option<Guidance>) {
        self.guidance = guidance;
        self.guidance_output = None;
    }

    /// Starts the guidance's path at the first segment, moved on past any
    /// segment whose end the CM of `state` is already beyond.
    pub fn reset_guidance(&mut self, state: &[f64]) {
        let layout = self.layout();
        if let Some(g) = self.guidance.as_mut() {
            g.reset(state[layout.px()], state[layout.py()]);
        }
    }

    /// The active path segment (from 0), for path following.
    pub fn guidance_segment(&self) -> Option<usize> {
        self.guidance
            .as_ref()
            .filter(|g| g.is_path())
            .map(Guidance::segment)
    }

    /// Sets the active path segment (an observer restoring the segment a
    /// step was taken with); ignored without path following.
    pub fn set_guidance_segment(&mut self, segment: usize) {
        if let Some(g) = self.guidance.as_mut() {
            g.set_segment(segment);
        }
    }

    /// The guidance's outputs (φ0, θ̄_ref, e, k) at `state`, `None`
    /// without guidance.
    pub fn guidance_output(&self, state: &[f64]) -> Option<GuidanceOutput> {
        let layout = self.layout();
        // The heading (a sum over the links) only when there is guidance.
        let integral = layout.integral_state().map_or(0.0, |i| state[i]);
        self.guidance.as_ref().map(|g| {
            g.evaluate_integral(
                self.heading(state),
                state[layout.px()],
                state[layout.py()],
                integral,
            )
        })
    }

    /// The gait in force at `state`: with guidance, its offset replaced by
    /// the guidance's φ0 there.
    fn gait_at(&mut self, state: &[f64]) -> Serpenoid {
        self.guidance_output = self.guidance_output(state);
        match self.guidance_output {
            // `+ 0.0` makes a zero offset +0, as the gait's default γ, so
            // that k_θ = 0 reproduces the unguided run bit for bit.
            Some(out) => Serpenoid {
                offset: out.offset + 0.0,
                ..self.gait
            },
            None => self.gait,
        }
    }

    /// The robot and its constant matrices.
    pub fn robot(&self) -> &Robot {
        &self.robot
    }
    /// Number of links n.
    pub fn links(&self) -> usize {
        self.robot.links()
    }
    /// Where things sit in the state vector.
    pub fn layout(&self) -> StateLayout {
        StateLayout {
            links: self.links(),
            torque_lag: self.actuator.has_lag(),
            integral: self.guidance.as_ref().is_some_and(Guidance::is_integral),
        }
    }
    /// Ground friction.
    pub fn friction(&self) -> &Friction {
        &self.friction
    }
    /// Replaces the ground friction.
    pub fn set_friction(&mut self, friction: impl Into<Friction>) {
        self.friction = friction.into();
        if let Some(world) = self.world.as_deref_mut() {
            world.set_base_friction(self.friction);
        }
    }
    /// Gait.
    pub fn gait(&self) -> &Serpenoid {
        &self.gait
    }
    /// Replaces the gait.
    pub fn set_gait(&mut self, gait: Serpenoid) {
        self.gait = gait;
    }
    /// Joint controller.
    pub fn controller(&self) -> &Controller {
        &self.controller
    }
    /// Replaces the joint controller. Switching to
    /// [`Controller::FeedbackLinearizing`] in the reduced form allocates its
    /// dense work space (once).
    pub fn set_controller(&mut self, controller: Controller) {
        let dense = self.formulation == Formulation::Reduced;
        if controller.is_model_based() && dense && self.scratch.pfl_bias.is_empty() {
            self.scratch = Scratch::new(self.links(), true, true);
        }
        self.controller = controller;
    }
    /// The torque limit (N·m): every u_i is clamped to [−limit, limit]
    /// after the controller; `None` for unlimited.
    pub fn torque_limit(&self) -> Option<f64> {
        self.torque_limit
    }
    /// Sets the torque limit (N·m, > 0), or `None` for unlimited.
    pub fn set_torque_limit(&mut self, limit: Option<f64>) {
        self.torque_limit = limit;
    }
    /// The actuator (torque–speed envelope, power limit, lag) applied
    /// after the controller and the flat torque limit.
    pub fn actuator(&self) -> &Actuator {
        &self.actuator
    }
    /// Sets the actuator. Turning its lag on or off changes the state's
    /// length ([`StateLayout`]): do it before a simulation is built (a
    /// running [`crate::Simulation`] refuses such a change).
    pub fn set_actuator(&mut self, actuator: Actuator) {
        self.actuator = actuator;
    }
    /// The mechanical joint limits, if any.
    pub fn joint_stops(&self) -> Option<&JointStops> {
        self.stops.as_ref()
    }
    /// Sets the joint limits (`None`: none).
    pub fn set_joint_stops(&mut self, stops: Option<JointStops>) {
        self.stops = stops;
    }
    /// The gait's start-up ramp.
    pub fn ramp(&self) -> Ramp {
        self.ramp
    }
    /// Sets the gait's start-up ramp.
    pub fn set_ramp(&mut self, ramp: Ramp) {
        self.ramp = ramp;
        self.scratch.reference_key = None;
    }
    /// The joint-stop torques τ_s (N·m, n − 1) at (t, state): zero without
    /// joint limits.
    pub fn stop_torques(&mut self, t: f64, state: &[f64], out: &mut [f64]) {
        self.compute_torques(t, state);
        out.copy_from_slice(&self.scratch.stop_torques);
    }
    /// The joint-stop torques of the last torque evaluation (any of the
    /// methods that compute torques at a state), n − 1 (N·m).
    pub(crate) fn last_stop_torques(&self) -> &[f64] {
        &self.scratch.stop_torques
    }
    /// How many joints' torques a limit changed at the last torque
    /// evaluation.
    pub(crate) fn last_limited_joints(&self) -> usize {
        self.scratch.limited
    }
    /// How many joints' torques a limit (`controller.max_torque` or the
    /// actuator) changes at (t, state).
    pub fn limited_joints(&mut self, t: f64, state: &[f64]) -> usize {
        self.compute_torques(t, state);
        self.scratch.limited
    }
    /// Torques applied under [`Controller::External`] (N·m), n − 1.
    pub fn external_torques(&self) -> &[f64] {
        &self.external_torques
    }
    /// Sets the torques applied under [`Controller::External`] (N·m),
    /// held until changed; an error (and no change) unless `u.len()` is
    /// n − 1.
    pub fn set_external_torques(&mut self, u: &[f64]) -> Result<(), LengthError> {
        if u.len() != self.external_torques.len() {
            return Err(LengthError {
                what: "external joint torques",
                expected: self.external_torques.len(),
                found: u.len(),
            });
        }
        self.external_torques.copy_from_slice(u);
        Ok(())
    }

    /// The straight snake at rest with its CM at the origin, heading along x:
    /// the all-zero state.
    pub fn rest_state(&self) -> Vec<f64> {
        vec![0.0; self.layout().dimension()]
    }

    /// The straight snake at rest with its CM at (`px`, `py`) (m), every
    /// link at the angle `heading` (rad): θ_i = heading, all rates zero.
    pub fn initial_state(&self, px: f64, py: f64, heading: f64) -> Vec<f64> {
        let layout = self.layout();
        let mut state = self.rest_state();
        state[layout.theta()].fill(heading);
        state[layout.px()] = px;
        state[layout.py()] = py;
        state
    }

    /// Heading θ̄ = (1/n) Σ θ_i (rad).
    pub fn heading(&self, state: &[f64]) -> f64 {
        let theta = &state[self.layout().theta()];
        theta.iter().sum::<f64>() / theta.len() as f64
    }

    /// Forward velocity v_t = ṗx cos θ̄ + ṗy sin θ̄ (m/s).
    pub fn forward_velocity(&self, state: &[f64]) -> f64 {
        let layout = self.layout();
        let (s, c) = self.heading(state).sin_cos();
        state[layout.vx()] * c + state[layout.vy()] * s
    }

    /// Link CM positions X = −lKᵀcos θ + e·px, Y = −lKᵀsin θ + e·py (m).
    /// In the banded form it is computed along the chain in O(n)
    /// ([`crate::banded::chain_link_positions`]), the same up to rounding.
    pub fn link_positions(&self, state: &[f64], x: &mut [f64], y: &mut [f64]) {
        let layout = self.layout();
        let l = self.robot.params().half_length;
        let theta = &state[layout.theta()];
        let (px, py) = (state[layout.px()], state[layout.py()]);
        if self.formulation == Formulation::Banded {
            chain_link_positions(l, theta, (px, py), x, y);
            return;
        }
        let kt = self.robot.k_transpose();
        for (r, (xr, yr)) in x.iter_mut().zip(y.iter_mut()).enumerate() {
            let (mut sx, mut sy) = (0.0, 0.0);
            for (col, &th) in theta.iter().enumerate() {
                let (s, c) = th.sin_cos();
                sx += kt[(r, col)] * c;
                sy += kt[(r, col)] * s;
            }
            *xr = px - l * sx;
            *yr = py - l * sy;
        }
    }

    /// Link CM velocities Ẋ = lKᵀSθ̇ + e·ṗx, Ẏ = −lKᵀCθ̇ + e·ṗy (m/s).
    /// In the banded form it is computed along the chain in O(n)
    /// ([`crate::banded::chain_link_velocities`]), the same up to rounding.
    pub fn link_velocities(&self, state: &[f64], vx: &mut [f64], vy: &mut [f64]) {
        let layout = self.layout();
        let l = self.robot.params().half_length;
        let theta = &state[layout.theta()];
        let rate = &state[layout.theta_rate()];
        let (pvx, pvy) = (state[layout.vx()], state[layout.vy()]);
        if self.formulation == Formulation::Banded {
            chain_link_velocities(l, theta, rate, (pvx, pvy), vx, vy);
            return;
        }
        let kt = self.robot.k_transpose();
        for (r, (xr, yr)) in vx.iter_mut().zip(vy.iter_mut()).enumerate() {
            let (mut sx, mut sy) = (0.0, 0.0);
            for col in 0..theta.len() {
                let (s, c) = theta[col].sin_cos();
                sx += kt[(r, col)] * s * rate[col];
                sy += kt[(r, col)] * c * rate[col];
            }
            *xr = pvx + l * sx;
            *yr = pvy - l * sy;
        }
    }

    /// Kinetic energy ½m Σ(ẋ_i² + ẏ_i²) + ½J Σθ̇_i² (J).
    pub fn kinetic_energy(&self, state: &[f64]) -> f64 {
        let n = self.links();
        let p = self.robot.params();
        let (mut vx, mut vy) = (vec![0.0; n], vec![0.0; n]);
        self.link_velocities(state, &mut vx, &mut vy);
        let translational: f64 = vx.iter().zip(&vy).map(|(a, b)| a * a + b * b).sum();
        let rotational: f64 = state[self.layout().theta_rate()]
            .iter()
            .map(|w| w * w)
            .sum();
        0.5 * p.mass * translational + 0.5 * p.inertia * rotational
    }

    /// The gait's joint references φ_ref(t) and rates (rad, rad/s), whatever
    /// the controller (an external controller is judged against them too),
    /// with the gait's own offset. With guidance the references depend on
    /// the state: use [`joint_references_at`](Self::joint_references_at).
    pub fn joint_references(&self, t: f64, phi_ref: &mut [f64], phi_ref_rate: &mut [f64]) {
        self.gait.joint_references(t, phi_ref, phi_ref_rate);
        self.ramp.apply(t, phi_ref, phi_ref_rate, None);
    }

    /// The joint references φ_ref and rates (rad, rad/s) at (t, state):
    /// the gait's, with the guidance's offset φ0 at `state` when guidance
    /// is on (its rate taken as zero).
    pub fn joint_references_at(
        &mut self,
        t: f64,
        state: &[f64],
        phi_ref: &mut [f64],
        phi_ref_rate: &mut [f64],
    ) {
        self.gait_at(state)
            .joint_references(t, phi_ref, phi_ref_rate);
        self.ramp.apply(t, phi_ref, phi_ref_rate, None);
    }

    /// Joint torques u (N·m) the controller applies at (t, state).
    pub fn joint_torques(&mut self, t: f64, state: &[f64], u: &mut [f64]) {
        self.compute_torques(t, state);
        u.copy_from_slice(&self.scratch.torques);
    }

    /// [`joint_torques`](Self::joint_torques) and
    /// [`joint_references_at`](Self::joint_references_at)'s φ_ref (rad)
    /// together, from one evaluation of the gait: the torques are computed
    /// from those very references.
    pub(crate) fn joint_torques_and_references(
        &mut self,
        t: f64,
        state: &[f64],
        u: &mut [f64],
        phi_ref: &mut [f64],
    ) {
        self.compute_torques(t, state);
        u.copy_from_slice(&self.scratch.torques);
        phi_ref.copy_from_slice(&self.scratch.phi_ref);
    }

    /// (sin β, cos β) of `gait`'s phase shift, from `cache` (β, sin β,
    /// cos β) when β is the cached one, else computed and cached.
    fn rotation_of(cache: &mut (f64, f64, f64), gait: &Serpenoid) -> (f64, f64) {
        if cache.0.to_bits() != gait.phase_shift.to_bits() {
            let (s, c) = gait.phase_rotation();
            *cache = (gait.phase_shift, s, c);
        }
        (cache.1, cache.2)
    }

    /// Fills φ, φ̇, φ_ref, φ̇_ref (and φ̈_ref) and u in the scratch space: the
    /// controller's torques, or for feedback linearisation the torques that
    /// realise its commanded accelerations, then the torque limit.
    ///
    /// The world is evaluated here only for feedback linearisation (whose
    /// torques see its loads); the right-hand side and
    /// [`observe`](Self::observe) evaluate it themselves, so that the
    /// metrics' torques at their quadrature points do not.
    fn compute_torques(&mut self, t: f64, state: &[f64]) {
        if self.controller.is_model_based() {
            self.evaluate_world(state);
        }
        let layout = self.layout();
        let theta = &state[layout.theta()];
        let rate = &state[layout.theta_rate()];
        let sc = &mut self.scratch;
        let joints = sc.phi.len();
        let phi_rate = &mut sc.phi_rate[..joints];
        for (((phi, phi_rate), theta), rate) in sc
            .phi
            .iter_mut()
            .zip(phi_rate)
            .zip(theta.windows(2))
            .zip(rate.windows(2))
        {
            *phi = theta[0] - theta[1];
            *phi_rate = rate[0] - rate[1];
        }
        let gait = self.gait_at(state);
        let ramp = self.ramp;
        let sc = &mut self.scratch;
        let model_based = self.controller.is_model_based();
        let key = (t.to_bits(), gait, model_based);
        if !sc
            .reference_key
            .is_some_and(|old| same_reference_key(&old, &key))
        {
            let rotation = Self::rotation_of(&mut sc.phase_rotation, &gait);
            gait.references_rotated(
                t,
                rotation,
                &mut sc.phi_ref,
                &mut sc.phi_ref_rate,
                model_based.then_some(&mut sc.phi_ref_acceleration[..]),
            );
            ramp.apply(
                t,
                &mut sc.phi_ref,
                &mut sc.phi_ref_rate,
                model_based.then_some(&mut sc.phi_ref_acceleration[..]),
            );
            sc.reference_key = Some(key);
        }
        let out = if model_based {
            &mut sc.command
        } else {
            &mut sc.torques
        };
        self.controller.command(
            &sc.phi,
            &sc.phi_rate,
            &sc.phi_ref,
            &sc.phi_ref_rate,
            &sc.phi_ref_acceleration,
            &self.external_torques,
            out,
        );
        if model_based {
            match (self.formulation, self.world.as_deref()) {
                (Formulation::Banded, Some(world)) => {
                    self.banded.feedback_linearizing_torques_with_loads(
                        self.robot.params(),
                        world.loads(),
                        theta,
                        rate,
                        (state[layout.vx()], state[layout.vy()]),
                        &sc.command,
                        &mut sc.torques,
                    )
                }
                (Formulation::Banded, None) => self.banded.feedback_linearizing_torques(
                    self.robot.params(),
                    &self.friction,
                    theta,
                    rate,
                    (state[layout.vx()], state[layout.vy()]),
                    &sc.command,
                    &mut sc.torques,
                ),
                _ => self.reduced_feedback_linearizing_torques(state),
            }
        }
        self.actuate(state);
    }

    /// The actuator stage after the controller, whose torques are in
    /// `scratch.torques`: with a lag its state u_a replaces them (the
    /// controller's kept as the lag's demand), then the flat limit
    /// `controller.max_torque` and the actuator's envelope and power
    /// limit give the applied torques u; then the joint stops' torques τ_s
    /// and u + τ_s, the joint torques the dynamics see.
    fn actuate(&mut self, state: &[f64]) {
        let layout = self.layout();
        let sc = &mut self.scratch;
        let actuator = self.actuator;
        let limited = actuator.limits() || self.torque_limit.is_some();
        if let Some(lagged) = layout.torque_states().and_then(|r| state.get(r)) {
            sc.demand.copy_from_slice(&sc.torques);
            sc.torques.copy_from_slice(lagged);
        } else if limited {
            // The torques before the limits, for the analytic Jacobian.
            sc.demand.copy_from_slice(&sc.torques);
        }
        if limited {
            let mut limited = 0;
            for (u, &rate) in sc.torques.iter_mut().zip(&sc.phi_rate) {
                let demanded = *u;
                clamp_torques(std::slice::from_mut(u), self.torque_limit);
                if actuator.limits() {
                    *u = actuator.limit(*u, rate);
                }
                limited += usize::from(*u != demanded);
            }
            sc.limited = limited;
        } else {
            sc.limited = 0;
        }
        if let Some(stops) = self.stops {
            for i in 0..sc.torques.len() {
                let tau = stops.torque(sc.phi[i], sc.phi_rate[i]);
                sc.stop_torques[i] = tau;
                sc.joint_torques[i] = sc.torques[i] + tau;
            }
        }
    }

    /// The rates of the auxiliary states ([`StateLayout`]): the lag
    /// u_a′ = (u_c − u_a)/τ_m and ILOS's ẏ_int; torques already computed.
    fn auxiliary_rates(&self, state: &[f64], dydt: &mut [f64]) {
        let layout = self.layout();
        if let (Some(range), Some(tau)) = (layout.torque_states(), self.actuator.time_constant()) {
            for ((d, &ua), &uc) in dydt[range.clone()]
                .iter_mut()
                .zip(&state[range])
                .zip(&self.scratch.demand)
            {
                *d = (uc - ua) / tau;
            }
        }
        if let (Some(i), Some(g)) = (layout.integral_state(), self.guidance.as_ref()) {
            dydt[i] = g.integral_rate(state[layout.px()], state[layout.py()], state[i]);
        }
    }

    /// The torques u that give the joint accelerations ū (in
    /// `scratch.command`) in the reduced form, through M:
    /// u = (D M⁻¹ Dᵀ)⁻¹ [ū − D M⁻¹ b] with M θ̈ = Dᵀu + b, i.e.
    /// b = −Wθ̇² + lSK f_Rx − lCK f_Ry + τ_R. O(n³), no allocation.
    fn reduced_feedback_linearizing_torques(&mut self, state: &[f64]) {
        if self.scratch.pfl_bias.is_empty() {
            // Not reachable through the public API (the work space is made
            // with the controller); kept allocation-free otherwise.
            self.scratch = Scratch::new(self.links(), true, true);
        }
        let n = self.links();
        let p = *self.robot.params();
        let (l, j) = (p.half_length, p.inertia);
        let rate = &state[self.layout().theta_rate()];
        self.reduced_terms(state);
        let c_theta = self.friction.link_torque_coefficient();
        let sc = &mut self.scratch;
        let ml2 = p.mass * l * l;
        let loads = self.world.as_deref().map(World::loads);
        for i in 0..n {
            let w = ml2 * (sc.sin[i] * sc.v_cos_rate_sq[i] - sc.cos[i] * sc.v_sin_rate_sq[i]);
            let (c_theta, extra) = match loads {
                Some(loads) => (loads.friction[i].link_torque_coefficient(), loads.torque[i]),
                None => (c_theta, 0.0),
            };
            sc.pfl_bias[i] = -c_theta * j * rate[i]
                + l * (sc.sin[i] * sc.k_force_x[i] - sc.cos[i] * sc.k_force_y[i])
                - w;
            if loads.is_some() {
                sc.pfl_bias[i] += extra;
            }
        }
        cholesky_factor_lower(&mut sc.mass_matrix);
        cholesky_solve_factored(&sc.mass_matrix, &mut sc.pfl_bias);
        // M⁻¹Dᵀ column by column: column k solves M x = e_k − e_(k+1).
        for k in 0..n - 1 {
            for i in 0..n {
                sc.rhs[i] = 0.0;
            }
            sc.rhs[k] = 1.0;
            sc.rhs[k + 1] = -1.0;
            cholesky_solve_factored(&sc.mass_matrix, &mut sc.rhs);
            for i in 0..n {
                sc.pfl_minv_dt[(i, k)] = sc.rhs[i];
            }
        }
        // D M⁻¹ Dᵀ (lower triangle) and ū − D M⁻¹ b.
        for col in 0..n - 1 {
            for row in col..n - 1 {
                sc.pfl_schur[(row, col)] =
                    sc.pfl_minv_dt[(row, col)] - sc.pfl_minv_dt[(row + 1, col)];
            }
        }
        for k in 0..n - 1 {
            sc.torques[k] = sc.command[k] - (sc.pfl_bias[k] - sc.pfl_bias[k + 1]);
        }
        cholesky_solve_lower(&mut sc.pfl_schur, &mut sc.torques);
    }

    /// Everything a CSV row holds, at (t, state).
    pub fn observe(&mut self, t: f64, state: &[f64], out: &mut Observation) {
        let layout = self.layout();
        self.evaluate_world(state);
        self.compute_torques(t, state);
        out.t = t;
        out.px = state[layout.px()];
        out.py = state[layout.py()];
        out.vx = state[layout.vx()];
        out.vy = state[layout.vy()];
        out.heading = self.heading(state);
        out.forward_velocity = self.forward_velocity(state);
        out.theta.copy_from_slice(&state[layout.theta()]);
        out.theta_rate.copy_from_slice(&state[layout.theta_rate()]);
        out.phi.copy_from_slice(&self.scratch.phi);
        out.phi_ref.copy_from_slice(&self.scratch.phi_ref);
        out.torques.copy_from_slice(&self.scratch.torques);
        let joint_powers = || {
            self.scratch
                .torques
                .iter()
                .zip(&self.scratch.phi_rate)
                .map(|(u, w)| u * w)
        };
        out.power = joint_powers().sum();
        out.absolute_power = joint_powers().map(f64::abs).sum();
        self.link_positions(state, &mut out.x, &mut out.y);
        out.guidance = self.guidance_output;
        out.guidance_path = self.guidance.as_ref().is_some_and(Guidance::is_path);
        match self.world.as_deref() {
            Some(world) if world.spec().has_contacts() => {
                out.contact_normal.clear();
                out.contact_normal
                    .extend_from_slice(world.normal_force_sums());
            }
            _ => out.contact_normal.clear(),
        }
        out.joint_stops = self.stops.is_some();
        if out.joint_stops {
            out.stop_torques.copy_from_slice(&self.scratch.stop_torques);
        }
        out.integral_state = layout.integral_state().map(|i| state[i]);
    }
}

impl OdeSystem for SnakeModel {
    fn dimension(&self) -> usize {
        self.layout().dimension()
    }

    /// y = (θ, p, θ̇, ṗ): n + 2 positions, then their rates (both
    /// formulations).
    fn kinematic_split(&self) -> Option<usize> {
        let layout = self.layout();
        // Auxiliary states (first-order) break the (q, v) structure.
        (layout.auxiliary_count() == 0).then_some(layout.links + 2)
    }

    /// The CM position (px, py), unless guidance steers by it.
    fn is_independent_of(&self, index: usize) -> bool {
        let layout = self.layout();
        !self.depends_on_position() && (index == layout.px() || index == layout.py())
    }

    fn rhs(&mut self, t: f64, state: &[f64], dydt: &mut [f64]) {
        if state.len() != self.layout().dimension() || dydt.len() != state.len() {
            // A state of another layout (e.g. the lag turned on under a
            // running integrator): reported as a non-finite derivative.
            dydt.fill(f64::NAN);
            return;
        }
        if !self.controller.is_model_based() {
            // (Feedback linearisation's torques evaluate it.) A stage's
            // state is not asked for again, except the step's end (dopri5's
            // last stage), which the metrics evaluate once more.
            self.evaluate_world_in(state, false);
        }
        self.compute_torques(t, state);
        match self.formulation {
            Formulation::Banded => self.rhs_banded(state, dydt),
            _ => self.rhs_reduced(state, dydt),
        }
        if self.layout().auxiliary_count() > 0 {
            self.auxiliary_rates(state, dydt);
        }
    }

    /// The analytic Jacobian of [`crate::jacobian`] (both formulations),
    /// up to [`crate::jacobian::ANALYTIC_JACOBIAN_MAX_LINKS`] links and for
    /// every controller but feedback linearisation, on the empty level
    /// floor; otherwise false (the integrator takes finite differences:
    /// the documented fallback whenever the model has a world).
    fn jacobian(
        &mut self,
        t: f64,
        y: &[f64],
        dydt: &[f64],
        rows: usize,
        jacobian: &mut [f64],
        dfdt: &mut [f64],
    ) -> bool {
        let layout = self.layout();
        if !self.jacobian.is_available()
            || self.world.is_some()
            || self.controller.is_model_based()
            || y.len() != layout.dimension()
        {
            return false;
        }
        // φ, φ̇ and the torques before the limits, at this point.
        self.compute_torques(t, y);
        let gait = self.gait_at(y);
        let sc = &self.scratch;
        let unlimited = match layout.torque_states() {
            Some(range) => &y[range],
            None => &sc.demand[..],
        };
        let law = TorqueLaw {
            controller: &self.controller,
            gait: &gait,
            ramp: self.ramp,
            guidance: self.guidance.as_ref(),
            torque_limit: self.torque_limit,
            actuator: &self.actuator,
            stops: self.stops.as_ref(),
            layout,
            phi: &sc.phi,
            phi_rate: &sc.phi_rate,
            unlimited,
        };
        self.jacobian
            .evaluate(&self.friction, law, t, y, dydt, rows, jacobian, dfdt)
    }

    /// One event function with path following: s − L_k on the active
    /// segment (m), rising at its end; none otherwise.
    fn event_count(&self) -> usize {
        self.guidance_event_count() + self.stop_event_count() + self.world_event_count()
    }

    fn event_values(&mut self, _t: f64, y: &[f64], g: &mut [f64]) {
        let layout = self.layout();
        let first = self.guidance_event_count();
        if let (Some(guidance), Some(g0)) = (self.guidance.as_ref(), g.first_mut()) {
            *g0 = guidance.event_value(y[layout.px()], y[layout.py()]);
        }
        let stops_end = first + self.stop_event_count();
        if let Some(stops) = self.stops {
            // φ_i ∓ φ_max for each joint: onset and end of a stop contact.
            let theta = &y[layout.theta()];
            for (pair, w) in g[first..stops_end]
                .chunks_exact_mut(2)
                .zip(theta.windows(2))
            {
                pair.copy_from_slice(&stops.event_values(w[0] - w[1]));
            }
        }
        if let Some(world) = self.world.as_deref_mut() {
            world.event_values(
                &y[layout.theta()],
                (y[layout.px()], y[layout.py()]),
                &mut g[stops_end..],
            );
        }
    }

    /// The guidance's event rises; the joint stops' and the world's
    /// (contact onset and end, patch crossings) count both ways.
    fn event_direction(&self, index: usize) -> EventDirection {
        if index < self.guidance_event_count() {
            EventDirection::Rising
        } else {
            EventDirection::Both
        }
    }

    /// The CM reached the end of the active segment: the next segment
    /// becomes active, or the run ends at the end of the last one with
    /// `stop_at_end`.
    fn handle_event(&mut self, index: usize, _t: f64, y: &mut [f64]) -> EventAction {
        if index >= self.guidance_event_count() {
            // A joint stop's or a world event (contact onset or end, a patch
            // crossing) only ends the step there, so that no step straddles
            // the kink: the right-hand side chooses stops, friction and
            // contacts from the state.
            return EventAction::Continue;
        }
        let layout = self.layout();
        let (px, py) = (y[layout.px()], y[layout.py()]);
        let stop = self
            .guidance
            .as_mut()
            .is_some_and(|g| g.handle_event(px, py));
        if stop {
            EventAction::Stop
        } else {
            EventAction::Continue
        }
    }
}

impl SnakeModel {
    /// The world's event functions ([`World::event_values`]), after the
    /// guidance's.
    fn world_event_count(&self) -> usize {
        self.world
            .as_deref()
            .map_or(0, |w| w.event_count(self.links()))
    }

    /// The guidance's event functions (the end of the active segment).
    fn guidance_event_count(&self) -> usize {
        self.guidance.as_ref().map_or(0, Guidance::event_count)
    }

    /// The joint stops' event functions: two per joint, after the
    /// guidance's.
    fn stop_event_count(&self) -> usize {
        if self.stops.is_some() {
            2 * (self.links() - 1)
        } else {
            0
        }
    }

    /// The banded O(n) right-hand side; torques already in the scratch.
    fn rhs_banded(&mut self, state: &[f64], dydt: &mut [f64]) {
        let layout = self.layout();
        let (pvx, pvy) = (state[layout.vx()], state[layout.vy()]);
        let (rates, accelerations) = dydt[layout.theta().start..].split_at_mut(layout.links + 2);
        // Feedback linearisation has just computed the first phase of the
        // banded evaluation at this state (for its torques): reused.
        let accelerations_of = if self.controller.is_model_based() {
            BandedWorkspace::accelerations_after_feedback_linearization
        } else {
            BandedWorkspace::accelerations
        };
        let applied = if self.stops.is_some() {
            &self.scratch.joint_torques
        } else {
            &self.scratch.torques
        };
        let (pxdd, pydd) = match self.world.as_deref() {
            Some(world) => self.banded.accelerations_with_loads(
                self.robot.params(),
                world.loads(),
                &state[layout.theta()],
                &state[layout.theta_rate()],
                (pvx, pvy),
                applied,
                &mut accelerations[..layout.links],
            ),
            None => accelerations_of(
                &mut self.banded,
                self.robot.params(),
                &self.friction,
                &state[layout.theta()],
                &state[layout.theta_rate()],
                (pvx, pvy),
                applied,
                &mut accelerations[..layout.links],
            ),
        };
        rates[..layout.links].copy_from_slice(&state[layout.theta_rate()]);
        rates[layout.links] = pvx;
        rates[layout.links + 1] = pvy;
        accelerations[layout.links] = pxdd;
        accelerations[layout.links + 1] = pydd;
    }

    /// The reduced form's state-dependent terms: sines and cosines, link
    /// velocities, friction forces (and their sum, returned), the K and V
    /// products, and the lower triangle of M(θ).
    fn reduced_terms(&mut self, state: &[f64]) -> (f64, f64) {
        let layout = self.layout();
        let n = layout.links;
        let p = *self.robot.params();
        let (l, m, j) = (p.half_length, p.mass, p.inertia);
        let ml2 = m * l * l;
        let theta = &state[layout.theta()];
        let rate = &state[layout.theta_rate()];
        let sc = &mut self.scratch;
        let loads = self.world.as_deref().map(World::loads);

        for i in 0..n {
            // In a world, the sines and cosines its evaluation at this
            // state computed (the same bits).
            let (s, c) = match loads {
                Some(w) if w.theta[i].to_bits() == theta[i].to_bits() => (w.sin[i], w.cos[i]),
                _ => theta[i].sin_cos(),
            };
            sc.sin[i] = s;
            sc.cos[i] = c;
            sc.sin_rate[i] = s * rate[i];
            sc.cos_rate[i] = c * rate[i];
            sc.sin_rate_sq[i] = s * rate[i] * rate[i];
            sc.cos_rate_sq[i] = c * rate[i] * rate[i];
        }
        // Link velocities: Ẋ = lKᵀSθ̇ + e ṗx, Ẏ = −lKᵀCθ̇ + e ṗy.
        let kt = self.robot.k_transpose();
        sc.link_vx.fill(state[layout.vx()]);
        sc.link_vx.gemv(l, kt, &sc.sin_rate, 1.0);
        sc.link_vy.fill(state[layout.vy()]);
        sc.link_vy.gemv(-l, kt, &sc.cos_rate, 1.0);
        // Friction forces on every link.
        let (mut sum_fx, mut sum_fy) = (0.0, 0.0);
        for i in 0..n {
            let (fx, fy) = match loads {
                Some(loads) => {
                    let (fx, fy) = loads.friction[i].force(
                        m,
                        sc.sin[i],
                        sc.cos[i],
                        sc.link_vx[i],
                        sc.link_vy[i],
                    );
                    (fx + loads.fx[i], fy + loads.fy[i])
                }
                None => self
                    .friction
                    .force(m, sc.sin[i], sc.cos[i], sc.link_vx[i], sc.link_vy[i]),
            };
            sc.force_x[i] = fx;
            sc.force_y[i] = fy;
            sum_fx += fx;
            sum_fy += fy;
        }
        let k = self.robot.k();
        let v = self.robot.v();
        sc.k_force_x.gemv(1.0, k, &sc.force_x, 0.0);
        sc.k_force_y.gemv(1.0, k, &sc.force_y, 0.0);
        sc.v_cos_rate_sq.gemv(1.0, v, &sc.cos_rate_sq, 0.0);
        sc.v_sin_rate_sq.gemv(1.0, v, &sc.sin_rate_sq, 0.0);
        // M_ij = J δ_ij + ml² V_ij cos(θ_i − θ_j), lower triangle.
        for col in 0..n {
            for row in col..n {
                let cos_diff = sc.cos[row] * sc.cos[col] + sc.sin[row] * sc.sin[col];
                sc.mass_matrix[(row, col)] = ml2 * v[(row, col)] * cos_diff;
            }
            sc.mass_matrix[(col, col)] += j;
        }
        (sum_fx, sum_fy)
    }

    /// The reduced dense right-hand side; torques already in the scratch.
    fn rhs_reduced(&mut self, state: &[f64], dydt: &mut [f64]) {
        let (sum_fx, sum_fy) = self.reduced_terms(state);
        let layout = self.layout();
        let n = layout.links;
        let p = *self.robot.params();
        let (l, m, j) = (p.half_length, p.mass, p.inertia);
        let ml2 = m * l * l;
        let rate = &state[layout.theta_rate()];
        let c_theta = self.friction.link_torque_coefficient();
        let loads = self.world.as_deref().map(World::loads);
        let stops = self.stops.is_some();
        let sc = &mut self.scratch;
        let applied = if stops {
            &sc.joint_torques
        } else {
            &sc.torques
        };
        // Right-hand side Dᵀu + τ_R + lSK f_Rx − lCK f_Ry − Wθ̇², with
        // (Wθ̇²)_i = ml²(sin θ_i (V Cθ̇²)_i − cos θ_i (V Sθ̇²)_i) and
        // τ_R = −c_θ J θ̇ (each link's own c_θ and the world's torques in
        // a world).
        for i in 0..n {
            let dtu =
                if i < n - 1 { applied[i] } else { 0.0 } - if i > 0 { applied[i - 1] } else { 0.0 };
            let w = ml2 * (sc.sin[i] * sc.v_cos_rate_sq[i] - sc.cos[i] * sc.v_sin_rate_sq[i]);
            let (c_theta, extra) = match loads {
                Some(loads) => (loads.friction[i].link_torque_coefficient(), loads.torque[i]),
                None => (c_theta, 0.0),
            };
            sc.rhs[i] = dtu - c_theta * j * rate[i]
                + l * (sc.sin[i] * sc.k_force_x[i] - sc.cos[i] * sc.k_force_y[i])
                - w;
            if loads.is_some() {
                sc.rhs[i] += extra;
            }
        }
        cholesky_solve_lower(&mut sc.mass_matrix, &mut sc.rhs);

        dydt[layout.theta()].copy_from_slice(rate);
        dydt[layout.px()] = state[layout.vx()];
        dydt[layout.py()] = state[layout.vy()];
        dydt[layout.theta_rate()].copy_from_slice(&sc.rhs);
        let total_mass = n as f64 * m;
        dydt[layout.vx()] = sum_fx / total_mass;
        dydt[layout.vy()] = sum_fy / total_mass;
    }
}

/// Whether two reference keys (t's bits, the gait, whether accelerations
/// were computed) give the same references bit for bit: every number of
/// the gait compared by its bits (0 and −0 are different offsets).
fn same_reference_key(a: &(u64, Serpenoid, bool), b: &(u64, Serpenoid, bool)) -> bool {
    let same = |x: f64, y: f64| x.to_bits() == y.to_bits();
    let (ga, gb) = (&a.1, &b.1);
    a.0 == b.0
        && a.2 == b.2
        && ga.kind == gb.kind
        && ga.form == gb.form
        && same(ga.amplitude, gb.amplitude)
        && same(ga.angular_frequency, gb.angular_frequency)
        && same(ga.phase_shift, gb.phase_shift)
        && same(ga.offset, gb.offset)
}

/// Solves M x = b in place for symmetric positive-definite M given by its
/// lower triangle; overwrites that triangle with the Cholesky factor L and
/// `b` with x. A matrix that is not positive definite yields NaN, which the
/// integrator reports as a non-finite state.
pub fn cholesky_solve_lower(m: &mut DMatrix<f64>, b: &mut [f64]) {
    cholesky_factor_lower(m);
    cholesky_solve_factored(m, b);
}

/// Overwrites the lower triangle of the symmetric positive-definite `m`
/// with its Cholesky factor L (M = L Lᵀ).
pub fn cholesky_factor_lower(m: &mut DMatrix<f64>) {
    let n = m.nrows();
    for j in 0..n {
        let mut diag = m[(j, j)];
        for k in 0..j {
            diag -= m[(j, k)] * m[(j, k)];
        }
        let diag = diag.sqrt();
        m[(j, j)] = diag;
        for i in j + 1..n {
            let mut v = m[(i, j)];
            for k in 0..j {
                v -= m[(i, k)] * m[(j, k)];
            }
            m[(i, j)] = v / diag;
        }
    }
}

/// Solves L Lᵀ x = b in place, L the lower triangle of `m` (from
/// [`cholesky_factor_lower`]).
pub fn cholesky_solve_factored(m: &DMatrix<f64>, b: &mut [f64]) {
    let n = b.len();
    // L z = b.
    for i in 0..n {
        let mut v = b[i];
        for k in 0..i {
            v -= m[(i, k)] * b[k];
        }
        b[i] = v / m[(i, i)];
    }
    // Lᵀ x = z.
    for i in (0..n).rev() {
        let mut v = b[i];
        for k in i + 1..n {
            v -= m[(k, i)] * b[k];
        }
        b[i] = v / m[(i, i)];
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gait::GaitForm;

    fn model(gait: Serpenoid, controller: Controller) -> SnakeModel {
        let robot = Robot::new(RobotParams {
            links: 6,
            ..RobotParams::PAPER
        })
        .unwrap();
        SnakeModel::new(robot, Friction::PAPER, gait, controller)
    }

    fn state(k: f64) -> Vec<f64> {
        (0..16).map(|i| 0.2 * (0.7 * i as f64 + k).sin()).collect()
    }

    fn bits(v: &[f64]) -> Vec<u64> {
        v.iter().map(|x| x.to_bits()).collect()
    }

    /// The derivative of a model that has evaluated other points before
    /// (so that its cached sines, cosines and references are those of
    /// other angles, times or gaits) has the bits of a fresh model's: each
    /// cache is refreshed exactly when its key changes.
    #[test]
    fn cached_sines_and_references_give_a_fresh_evaluation() {
        let joints = Serpenoid {
            form: GaitForm::Joints,
            offset: 0.0,
            ..Serpenoid::PAPER
        };
        let fresh = |gait: Serpenoid, controller: Controller, t: f64, y: &[f64]| {
            let mut out = vec![0.0; 16];
            model(gait, controller).rhs(t, y, &mut out);
            bits(&out)
        };
        for controller in [
            Controller::PAPER,
            Controller::FeedbackLinearizing { kp: 20.0, kd: 5.0 },
        ] {
            let mut m = model(joints, controller);
            let mut out = vec![0.0; 16];
            let (y0, mut y1) = (state(0.0), state(0.0));
            y1[2] += 1e-3; // one angle changed
            let mut y2 = y0.clone();
            y2[9] += 1e-3; // one rate changed, no angle
                           // (time, state, gait) in order: same time other states, other
                           // times, then gaits that differ in one number only (−0 included).
            let steps: [(f64, &[f64], Serpenoid); 7] = [
                (1.0, &y0, joints),
                (1.0, &y1, joints),
                (1.0, &y2, joints),
                (1.5, &y2, joints),
                (
                    1.5,
                    &y2,
                    Serpenoid {
                        offset: -0.0,
                        ..joints
                    },
                ),
                (
                    1.5,
                    &y2,
                    Serpenoid {
                        amplitude: 0.4,
                        ..joints
                    },
                ),
                (
                    1.5,
                    &y2,
                    Serpenoid {
                        phase_shift: 0.9,
                        ..joints
                    },
                ),
            ];
            for (t, y, gait) in steps {
                m.set_gait(gait);
                m.rhs(t, y, &mut out);
                assert_eq!(
                    bits(&out),
                    fresh(gait, controller, t, y),
                    "t = {t}, {gait:?}"
                );
            }
        }
    }
}
