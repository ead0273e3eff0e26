"""Gymnasium environments of the snake robot: ``SnakeEnv`` (one snake) and
``SnakeVectorEnv`` (many snakes stepped in one call into Rust, in parallel).

``import snake_rs`` registers, when gymnasium is installed:

* ``snake_rs/Snake-v0``: move forward, along the start heading;
* ``snake_rs/SnakeGoal-v0``: reach a goal point sampled at reset;

each with ``max_episode_steps=1000`` (40 s at the default 0.04 s control
interval) and a ``vector_entry_point``, so that::

    import gymnasium as gym
    import snake_rs

    env = gym.make("snake_rs/Snake-v0")                    # SnakeEnv
    envs = gym.make_vec("snake_rs/Snake-v0", num_envs=64)  # SnakeVectorEnv

Both classes are thin layers over one Rust engine (``snake_rs._native``'s
``EnvStepper`` and ``VecEnvStepper`` drive the same per-snake code), so a
``SnakeVectorEnv`` equals a ``gymnasium.vector.SyncVectorEnv`` of
``SnakeEnv``\\ s step for step. The random numbers of a reset (the start
noise and the goal) come from each env's ``np_random``, seeded by
``reset(seed=...)`` as gymnasium prescribes.

Options (keyword arguments of both classes; see ``SnakeEnv``) choose the
scenario (any robot, friction model, gait form and controller, slope), the
obstacles and walls, the robot's limits (by default a servo-class actuator
and ±90° joint stops, ``SERVO_ACTUATOR``), the control interval, the action
mode, the observation (``contact_forces``), the reward weights (a power
cost by default) and the reset noise.
See docs/rl.md for the spaces, the reward and a learning example.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field, fields
from typing import Any, Mapping, Optional, Sequence, Tuple, Union

try:
    import gymnasium
except ImportError as error:  # pragma: no cover - exercised without gymnasium
    raise ImportError(
        "snake_rs.gym needs gymnasium (>= 1.0): pip install gymnasium"
    ) from error

import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from . import _native
from ._native import Scenario

__all__ = [
    "DEFAULT_GAIT_BOUNDS",
    "DEFAULT_POWER_COST_WEIGHT",
    "MAX_EPISODE_STEPS",
    "SERVO_ACTUATOR",
    "SERVO_JOINT_LIMIT_DEG",
    "SnakeEnv",
    "SnakeEnvConfig",
    "SnakeVectorEnv",
    "register_envs",
]

#: Episode length of the registered environments (control intervals).
MAX_EPISODE_STEPS = 1000

#: Bounds of the gait action (rad, rad/s, rad, rad): a = -1 gives the lower,
#: a = +1 the upper bound.
DEFAULT_GAIT_BOUNDS: Mapping[str, Tuple[float, float]] = {
    "amplitude": (0.0, math.radians(60.0)),
    "angular_frequency": (0.5, 6.0),
    "phase_shift": (0.0, math.radians(120.0)),
    "offset": (math.radians(-30.0), math.radians(30.0)),
}

#: The joint actuator the environments give every joint unless told
#: otherwise (``actuator="servo"``): a servo-class DC motor, the size of a
#: large hobby/robot servo (Hitec HSR-5990TG class at 7.4 V: 30 kg·cm stall
#: torque, 0.12 s per 60° without load), as on servo-driven lab snake
#: robots. Stall torque 2.94 N·m, no-load speed 8.73 rad/s, and a power
#: limit of 6.4 W per joint: the motor's peak mechanical output
#: tau_stall * omega_0 / 4, so that braking is bounded like driving. The
#: paper's gait needs 0.47 N·m and 0.8 W on average: these limits bind
#: only a policy that asks for more.
SERVO_ACTUATOR: Mapping[str, float] = {
    "actuator.stall_torque": 2.94,
    "actuator.no_load_speed": 8.73,
    "actuator.max_power": 6.4,
}

#: The mechanical joint limit of the environments (``joint_limit_deg="servo"``):
#: |phi_i| <= 90°, a servo's travel of 180° (joint stops with the core's
#: default stiffness and damping).
SERVO_JOINT_LIMIT_DEG = 90.0

#: Reward lost per W of mean absolute joint power (``power_cost_weight``):
#: with the forward reward of 1 per m/s, a gait's net reward v - w P is
#: positive while its cost of transport P / (n m g v) stays below
#: 1 / (w n m g), about 2 for the paper's 5-kg robot (its own gait: 0.12).
DEFAULT_POWER_COST_WEIGHT = 0.01

ScenarioLike = Union[Scenario, str, "os.PathLike[str]", None]

class _Keep:
    """The default of ``obstacles`` and ``walls``: the scenario's own."""

    def __repr__(self) -> str:
        return "<the scenario's>"


_KEEP: Any = _Keep()


def _scenario(scenario: ScenarioLike, overrides: Any) -> Scenario:
    if scenario is None:
        scenario = Scenario.paper()
    elif not isinstance(scenario, Scenario):
        scenario = Scenario.from_toml(scenario)
    if overrides is not None:
        scenario = scenario.with_overrides(overrides)
    return scenario


def _with_robot_limits(
    scenario: Scenario, actuator: Any, joint_limit_deg: Any
) -> Scenario:
    """The scenario with the environment's actuator and joint limit:
    ``"servo"`` fills the keys the scenario leaves unlimited with the servo's
    (``SERVO_ACTUATOR``, ``SERVO_JOINT_LIMIT_DEG``), a mapping of
    ``actuator.*`` keys (or a number of degrees) sets them, None keeps the
    scenario's own."""
    overrides: dict = {}
    if isinstance(actuator, str):
        if actuator != "servo":
            raise ValueError(
                f'actuator = {actuator!r}: use "servo", None (the scenario\'s own '
                "[actuator]) or a mapping of actuator.* keys"
            )
        overrides.update(
            {k: v for k, v in SERVO_ACTUATOR.items() if scenario[k] is None}
        )
    elif actuator is not None:
        if not hasattr(actuator, "items"):
            raise TypeError(
                "actuator must be \"servo\", None or a mapping {\"actuator.stall_torque\": N·m, ...}"
            )
        for key, value in dict(actuator).items():
            if not str(key).startswith("actuator."):
                raise ValueError(
                    f"actuator has the key {key!r}: only actuator.* keys "
                    "(stall_torque, no_load_speed, max_power, time_constant)"
                )
            overrides[key] = value
    if isinstance(joint_limit_deg, str):
        if joint_limit_deg != "servo":
            raise ValueError(
                f'joint_limit_deg = {joint_limit_deg!r}: use "servo", None (the '
                "scenario's own [joints]) or a number of degrees in (0, 180]"
            )
        if scenario["joints.max_angle_deg"] is None:
            overrides["joints.max_angle_deg"] = SERVO_JOINT_LIMIT_DEG
    elif joint_limit_deg is not None:
        overrides["joints.max_angle_deg"] = joint_limit_deg
    return scenario.with_overrides(overrides) if overrides else scenario


def _action_torque(scenario: Scenario) -> float:
    """The torque of a = ±1 under ``action="torque"`` when not given: the
    actuator's stall torque, else the flat limit ``controller.max_torque``,
    else 1 N·m."""
    for key in ("actuator.stall_torque", "controller.max_torque"):
        value = scenario[key]
        if value is not None:
            return float(value)
    return 1.0


@dataclass(frozen=True)
class SnakeEnvConfig:
    """Everything that defines a snake environment; picklable (the scenario
    is pickled as its TOML text). Units: s, N·m, rad, rad/s, m.

    Build it with ``SnakeEnvConfig.build(scenario, **options)`` (which
    applies the defaults and checks the values) or take ``env.config``.
    """

    scenario: Scenario
    task: str = "forward"
    action: str = "joint_targets"
    control_interval: float = 0.04
    max_torque: float = 1.0
    max_joint_angle: float = math.pi / 4
    gait_bounds: Mapping[str, Tuple[float, float]] = field(
        default_factory=lambda: dict(DEFAULT_GAIT_BOUNDS)
    )
    forward_weight: float = 1.0
    ctrl_cost_weight: float = 1e-4
    power_cost_weight: float = DEFAULT_POWER_COST_WEIGHT
    contact_forces: bool = False
    progress_weight: float = 1.0
    goal_bonus: float = 10.0
    goal_radius: float = 0.1
    goal_distance: Tuple[float, float] = (0.5, 1.5)
    goal_bearing: float = math.pi
    reset_noise_scale: float = 0.1
    max_solver_steps: int = 10_000

    @classmethod
    def build(
        cls,
        scenario: ScenarioLike = None,
        *,
        overrides: Any = None,
        gait_bounds: Optional[Mapping[str, Sequence[float]]] = None,
        forward_weight: Optional[float] = None,
        obstacles: Any = _KEEP,
        walls: Any = _KEEP,
        actuator: Any = "servo",
        joint_limit_deg: Any = "servo",
        max_torque: Optional[float] = None,
        **options: Any,
    ) -> "SnakeEnvConfig":
        """The configuration of a scenario (a ``Scenario``, a TOML path or
        None for the paper's) with ``overrides`` applied (as
        ``Scenario.with_overrides``), then ``obstacles`` and ``walls``
        (as ``Scenario.with_world``; left out: the scenario's), then the
        robot's limits (``actuator``, ``joint_limit_deg``: ``"servo"``
        fills what the scenario leaves unlimited, see ``SERVO_ACTUATOR``),
        and the options given; the rest take their defaults.
        ``gait_bounds`` may name only some parameters. ``forward_weight``
        defaults to 1 for the forward task and 0 for the goal task;
        ``max_torque`` (the torque of a = ±1 with ``action="torque"``) to
        the actuator's stall torque. Raises ValueError (naming the option
        and its allowed range) or TypeError for a bad option, ScenarioError
        for a bad scenario."""
        known = {f.name for f in fields(cls)} - {"scenario"}
        unknown = sorted(set(options) - known)
        if unknown:
            extra = {"overrides", "obstacles", "walls", "actuator", "joint_limit_deg"}
            raise TypeError(
                f"unknown option(s) {', '.join(unknown)}; the options are "
                f"{', '.join(sorted(known | extra))}"
            )
        bounds = dict(DEFAULT_GAIT_BOUNDS)
        if gait_bounds is not None:
            for name, pair in dict(gait_bounds).items():
                bounds[name] = tuple(float(v) for v in pair)
        if forward_weight is None:
            forward_weight = 0.0 if options.get("task") == "goal" else 1.0
        if "goal_distance" in options:
            options["goal_distance"] = tuple(options["goal_distance"])
        base = _scenario(scenario, overrides)
        if obstacles is not _KEEP or walls is not _KEEP:
            base = base.with_world(
                obstacles=None if obstacles is _KEEP else (obstacles if obstacles is not None else []),
                walls=None if walls is _KEEP else (walls if walls is not None else []),
            )
        base = _with_robot_limits(base, actuator, joint_limit_deg)
        if max_torque is None:
            max_torque = _action_torque(base)
        config = cls(
            scenario=base,
            gait_bounds=bounds,
            forward_weight=forward_weight,
            max_torque=max_torque,
            **options,
        )
        # The native engine checks every value (one place for the ranges).
        _native.EnvStepper(config.scenario, config.native_options())
        return config

    def native_options(self) -> dict:
        """The options as the native steppers take them."""
        options = {f.name: getattr(self, f.name) for f in fields(self)}
        del options["scenario"]
        options["gait_bounds"] = dict(self.gait_bounds)
        return options

    def __reduce__(self):
        options = self.native_options()
        return (
            _config_from_toml,
            (self.scenario.to_toml(), self.scenario.source, options),
        )


def _config_from_toml(text: str, source: str, options: dict) -> SnakeEnvConfig:
    return SnakeEnvConfig(scenario=Scenario.from_str(text, source), **options)


def _spaces(stepper: Any) -> Tuple[spaces.Box, spaces.Box]:
    low, high = stepper.observation_bounds
    observation_space = spaces.Box(low=low, high=high, dtype=np.float64)
    action_space = spaces.Box(
        low=-1.0, high=1.0, shape=(stepper.action_len,), dtype=np.float64
    )
    return observation_space, action_space


#: Size (width, height) in pixels of the frames ``render()`` returns.
RENDER_SIZE = (480, 480)
#: Points of the CM trail a rendered frame keeps (the latest ones).
RENDER_TRAIL = 5000


class _Renderer:
    """Frames of one snake, drawn by ``snake-cli animate``'s code
    (``snake_rs._render_frame``): the body to scale, its CM trail, the
    path or the goal, the world (pegs, walls and friction patches, as
    ``snake-cli plot run`` draws them), a time stamp and a scale bar. The view follows the
    CM and shows ``span`` metres across (three robot lengths, at least
    2 m)."""

    def __init__(self, scenario: Scenario, size: Tuple[int, int] = RENDER_SIZE) -> None:
        self.scenario = scenario
        self.half_length = float(scenario["robot.half_length"])
        self.links = int(scenario["robot.links"])
        self.span = max(3.0 * 2.0 * self.links * self.half_length, 2.0)
        self.size = size
        path = scenario["guidance.kind"] == "path"
        self.waypoints = [list(p) for p in scenario["guidance.waypoints"]] if path else None
        self.trail: list = []
        self._window = None
        self._image = None

    def restart(self, state: np.ndarray) -> None:
        self.trail = [(float(state[self.links]), float(state[self.links + 1]))]

    def moved(self, state: np.ndarray) -> None:
        self.trail.append((float(state[self.links]), float(state[self.links + 1])))
        if len(self.trail) > RENDER_TRAIL:
            del self.trail[: len(self.trail) - RENDER_TRAIL]

    def frame(self, state: np.ndarray, time: Optional[float], goal: Optional[Tuple[float, float]] = None) -> np.ndarray:
        marks = self.waypoints
        if goal is not None and all(math.isfinite(g) for g in goal):
            marks = [list(goal)]
        width, height = self.size
        return _native._render_frame(
            [float(v) for v in state], self.half_length, self.trail, marks, None if time is None else float(time),
            width, height, self.span, scenario=self.scenario,
        )

    def show(self, frame: np.ndarray, fps: float) -> None:
        """Shows `frame` in a matplotlib window (``render_mode="human"``)."""
        try:
            import matplotlib.pyplot as plt
        except ImportError as error:
            raise gymnasium.error.DependencyNotInstalled(
                'render_mode="human" draws with matplotlib: pip install matplotlib'
            ) from error
        if self._window is None:
            plt.ion()
            self._window, ax = plt.subplots(figsize=(5, 5))
            ax.set_axis_off()
            self._image = ax.imshow(frame)
            self._window.tight_layout()
        else:
            self._image.set_data(frame)
        self._window.canvas.draw_idle()
        plt.pause(1.0 / fps)

    def close(self) -> None:
        if self._window is not None:
            import matplotlib.pyplot as plt

            plt.close(self._window)
            self._window = None


class SnakeEnv(gymnasium.Env):
    """One snake robot as a Gymnasium environment.

    ``SnakeEnv(scenario=None, *, overrides=None, task="forward",
    action="joint_targets", control_interval=0.04, ...)``

    * ``scenario``: a ``snake_rs.Scenario``, a scenario TOML path, or None
      for the paper's; ``overrides`` are applied to it
      (``Scenario.with_overrides``; e.g. ``{"terrain.slope_deg": 3}``).
      Its robot, friction, world, gait form, controller gains, start and
      solver options are used; its ``[simulation]`` section is not.
    * ``obstacles``: pegs the snake can push against, as
      ``Scenario.with_world``: a lattice ``{"spacing": m, "radius": m,
      "x": (x_min, x_max), "y": (y_min, y_max), "stagger": bool}`` or a
      list of pegs ``[{"center": (x, y), "radius": m}, ...]`` (None or
      ``[]``: none); ``walls``: a list ``[{"point": (x, y), "normal":
      (nx, ny)}, ...]``. Left out: the scenario's. A start that penetrates
      one is refused (ScenarioError naming the link and the obstacle).
    * ``actuator``: the joints' motors. ``"servo"`` (default) gives every
      joint the limits of ``SERVO_ACTUATOR`` (stall torque 2.94 N·m,
      no-load speed 8.73 rad/s, 6.4 W) where the scenario's ``[actuator]``
      leaves them unlimited; a mapping ``{"actuator.stall_torque": ...}``
      sets those keys; None keeps the scenario's own (the paper's:
      unlimited). ``joint_limit_deg``: the mechanical joint stops
      |phi_i| <= limit, ``"servo"`` (default) 90° where the scenario has
      none, a number of degrees, or None for the scenario's own.
    * ``task``: ``"forward"`` (reward: CM speed along the start heading) or
      ``"goal"`` (reward: approach speed to a goal point sampled at reset,
      a bonus on reaching it, which ends the episode).
    * ``control_interval``: simulated time per step (s), default 0.04.
    * ``action``, a in [-1, 1]^k (clipped):

      - ``"joint_targets"`` (default, k = n - 1): joint references
        phi_ref = a * ``max_joint_angle`` (rad, default pi/4), held over the
        interval and tracked by the scenario's PD gains at integrator rate;
      - ``"torque"`` (k = n - 1): joint torques u = a * ``max_torque``
        (N·m; default the actuator's stall torque, else
        ``controller.max_torque``, else 1), held over the interval and
        limited by the actuator's torque–speed envelope and power limit;
      - ``"gait"`` (k = 4): the serpenoid's amplitude, angular frequency,
        phase shift and offset, mapped linearly from [-1, 1] to
        ``gait_bounds`` (defaults ``DEFAULT_GAIT_BOUNDS``), applied from the
        start of the interval with the gait's phase kept continuous, and
        tracked by the scenario's controller.

    * reward = ``forward_weight`` * (CM displacement along the start
      heading) / dt - ``ctrl_cost_weight`` * sum(a^2) -
      ``power_cost_weight`` * P (P: the mean absolute joint power
      sum |u_i dphi_i| over the interval, W, by the trapezoid rule on the
      interval's two ends, the start taken after the action took effect;
      default weight ``DEFAULT_POWER_COST_WEIGHT`` = 0.01 per W), and for the goal task
      + ``progress_weight`` * (distance decrease) / dt + ``goal_bonus`` when
      the CM comes within ``goal_radius`` (m) of the goal. The goal lies at
      a distance uniform in ``goal_distance`` (m) from the start CM, at a
      bearing uniform in +-``goal_bearing`` (rad) from the start heading.
      ``forward_weight`` defaults to 1 (forward) or 0 (goal).
    * ``reset_noise_scale``: half-width of the uniform noise on the start's
      joint angles (rad) and joint rates (rad/s), drawn from ``np_random``
      (seeded by ``reset(seed=...)``).
    * ``max_solver_steps``: integrator steps allowed per control interval
      before the episode ends with an error (a scenario too stiff to step).

    Observation (float64): joint angles phi (n - 1, rad), joint rates
    (n - 1, rad/s), sin and cos of the heading, the CM velocity along and
    across the heading (m/s), for the goal task the goal's position
    relative to the CM along and across the heading (m), and with
    ``contact_forces=True`` the sum of the normal contact forces on each
    link (n, N, >= 0; tactile sensing as on the Kulko robot; zeros without
    obstacles or walls). The Box is [-1, 1] for the sine and cosine,
    [0, inf) for the contact forces and unbounded for the rest (a joint
    stop is a stiff spring, not a hard bound).

    ``info``: ``x_position``, ``y_position``, ``x_velocity``,
    ``y_velocity`` (CM, m and m/s), ``forward_velocity`` (m/s), ``power``
    and ``absolute_power`` (sum u_i dphi_i and sum |u_i dphi_i| at the end
    of the step, W), for the goal task
    ``goal_x``, ``goal_y``, ``distance_to_goal``; after a step also the
    reward terms ``reward_forward``, ``reward_ctrl``, ``reward_power`` (and
    ``reward_progress``, ``reward_goal``, ``is_success``) and
    ``solver_steps``. A non-finite action, a solver failure or a non-finite
    state ends the episode (``terminated=True``, ``info["error"]`` says
    why, the observation stays the last finite one): ``step`` never raises
    for them.

    Rendering: ``render_mode="rgb_array"`` makes ``render()`` return the
    current frame, a (480, 480, 3) uint8 array drawn by the same code as
    ``snake-cli animate`` (the body to scale, the CM trail, the path's
    waypoints or the goal, a time stamp and a scale bar; the view follows
    the CM), so that gymnasium's ``RecordVideo`` and stable-baselines3's
    ``make_vec_env`` (which asks for ``"rgb_array"``) work;
    ``render_mode="human"`` shows each frame in a matplotlib window at
    ``metadata["render_fps"]`` during ``reset`` and ``step``.

    Pickling an env pickles its configuration: the copy is a new env (call
    ``reset``).
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 25}

    def __init__(
        self,
        scenario: ScenarioLike = None,
        *,
        render_mode: Optional[str] = None,
        config: Optional[SnakeEnvConfig] = None,
        **options: Any,
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode = {render_mode!r}: SnakeEnv renders \"rgb_array\" or \"human\" (or None)"
            )
        if config is None:
            config = SnakeEnvConfig.build(scenario, **options)
        elif scenario is not None or options:
            raise TypeError("pass either config or scenario and options, not both")
        self.render_mode = render_mode
        self.config: SnakeEnvConfig = config
        self._renderer = _Renderer(config.scenario)
        self._stepper = _native.EnvStepper(config.scenario, config.native_options())
        self._draws = self._stepper.draws_len
        self.observation_space, self.action_space = _spaces(self._stepper)
        #: Names of the observation's entries.
        self.observation_names = tuple(self._stepper.observation_names)

    def reset(
        self, *, seed: Optional[int] = None, options: Optional[dict] = None
    ) -> Tuple[np.ndarray, dict]:
        """Starts an episode at t = 0: the scenario's start with noise on the
        joint angles and rates, and for the goal task a new goal. Returns
        (observation, info)."""
        super().reset(seed=seed)
        result = self._stepper.reset(self.np_random.random(self._draws))
        self._renderer.restart(self._stepper.state)
        if self.render_mode == "human":
            self.render()
        return result

    def step(self, action: Any) -> Tuple[np.ndarray, float, bool, bool, dict]:
        """Advances one control interval under ``action``. Returns
        (observation, reward, terminated, truncated=False, info); the time
        limit is gymnasium's TimeLimit (``max_episode_steps``)."""
        a = np.asarray(action, dtype=np.float64).reshape(-1)
        obs, reward, terminated, info = self._stepper.step(a)
        self._renderer.moved(self._stepper.state)
        if self.render_mode == "human":
            self.render()
        return obs, reward, terminated, False, info

    def render(self) -> Optional[np.ndarray]:
        """The current frame as a (480, 480, 3) uint8 array with
        ``render_mode="rgb_array"``; shows it with ``"human"`` (returns
        None); None without a render mode."""
        if self.render_mode is None:
            return None
        goal = self._stepper.goal if self.config.task == "goal" else None
        frame = self._renderer.frame(self._stepper.state, self._stepper.time, goal)
        if self.render_mode == "human":
            self._renderer.show(frame, self.metadata["render_fps"])
            return None
        return frame

    def close(self) -> None:
        """Closes the ``"human"`` window, if any."""
        self._renderer.close()

    @property
    def time(self) -> float:
        """Simulated time of the episode (s)."""
        return self._stepper.time

    @property
    def state(self) -> np.ndarray:
        """A copy of the state (theta_1..theta_n, px, py, dtheta_1..dtheta_n,
        vx, vy), the layout of ``snake_rs.Simulator.state``."""
        return self._stepper.state

    @property
    def goal(self) -> Tuple[float, float]:
        """The goal point (m), for the goal task."""
        return self._stepper.goal

    def __reduce__(self):
        return (_env_from_config, (self.config,))


def _env_from_config(config: SnakeEnvConfig) -> SnakeEnv:
    return SnakeEnv(config=config)


class SnakeVectorEnv(VectorEnv):
    """``num_envs`` snakes stepped in one call into Rust, in parallel across
    cores (``num_threads``, default all) with the interpreter lock released.

    ``SnakeVectorEnv(num_envs, scenario=None, *, max_episode_steps=None,
    num_threads=None, **options)`` with the options of ``SnakeEnv``. The
    gymnasium 1.x vector API: ``single_observation_space``,
    ``single_action_space``, batched ``observation_space`` and
    ``action_space``, ``metadata["autoreset_mode"] =
    AutoresetMode.NEXT_STEP`` (the step after an episode ends resets that
    env: reward 0, not terminated, not truncated, its reset info),
    ``reset(seed=s)`` seeding env i with s + i (or a list of seeds),
    ``reset(options={"reset_mask": mask})``, per-env truncation at
    ``max_episode_steps``, and infos as dicts of arrays with ``_key``
    masks, exactly as ``gymnasium.vector.SyncVectorEnv`` of ``SnakeEnv``
    (with TimeLimit) gives them.
    """

    metadata = {
        "autoreset_mode": AutoresetMode.NEXT_STEP,
        "render_modes": ["rgb_array"],
        "render_fps": 25,
    }

    def __init__(
        self,
        num_envs: int = 1,
        scenario: ScenarioLike = None,
        *,
        max_episode_steps: Optional[int] = None,
        num_threads: Optional[int] = None,
        render_mode: Optional[str] = None,
        config: Optional[SnakeEnvConfig] = None,
        **options: Any,
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode = {render_mode!r}: SnakeVectorEnv renders \"rgb_array\" (or None)"
            )
        if config is None:
            config = SnakeEnvConfig.build(scenario, **options)
        elif scenario is not None or options:
            raise TypeError("pass either config or scenario and options, not both")
        self.config: SnakeEnvConfig = config
        self.render_mode = render_mode
        self._renderer = _Renderer(config.scenario)
        self._stepper = _native.VecEnvStepper(
            config.scenario,
            config.native_options(),
            int(num_envs),
            max_episode_steps,
            num_threads,
        )
        self.num_envs = int(num_envs)
        self.max_episode_steps = max_episode_steps
        self._draws = self._stepper.draws_len
        probe = _native.EnvStepper(config.scenario, config.native_options())
        self.single_observation_space, self.single_action_space = _spaces(probe)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._action_shape = (self.num_envs, probe.action_len)
        #: Names of the observation's entries.
        self.observation_names = tuple(probe.observation_names)
        self._rngs: list = [None] * self.num_envs

    def _rng(self, i: int, seed: Optional[int] = None) -> np.random.Generator:
        # As gymnasium.Env.reset: a seed makes a new generator; without one
        # the env's generator goes on (made from entropy the first time).
        if seed is not None or self._rngs[i] is None:
            self._rngs[i], _ = seeding.np_random(seed)
        return self._rngs[i]

    def reset(
        self,
        *,
        seed: Union[int, Sequence[Optional[int]], None] = None,
        options: Optional[dict] = None,
    ) -> Tuple[np.ndarray, dict]:
        """Resets every env, or those of ``options["reset_mask"]`` (a bool
        array of shape (num_envs,)). ``seed``: None, an int s (env i gets
        s + i) or a list of per-env seeds. Returns (observations, infos)."""
        n = self.num_envs
        if seed is None:
            seeds: list = [None] * n
        elif isinstance(seed, (int, np.integer)):
            seeds = [int(seed) + i for i in range(n)]
        else:
            seeds = list(seed)
            if len(seeds) != n:
                raise ValueError(
                    f"If seeds are passed as a list the length must match num_envs={n} "
                    f"but got length={len(seeds)}."
                )
        mask = None
        if options is not None and "reset_mask" in options:
            mask = options["reset_mask"]
            if not isinstance(mask, np.ndarray):
                raise TypeError(
                    f"`options['reset_mask']` must be a numpy array, got {type(mask)}"
                )
            if mask.shape != (n,):
                raise ValueError(
                    f"`options['reset_mask']` must have shape `({n},)`, got {mask.shape}"
                )
            if mask.dtype != np.bool_:
                raise TypeError(
                    f"`options['reset_mask']` must have `dtype=np.bool_`, got {mask.dtype}"
                )
            if not np.any(mask):
                raise ValueError(
                    "`options['reset_mask']` must contain a boolean array with at least "
                    f"one True value, got reset_mask={mask}"
                )
        chosen = range(n) if mask is None else np.flatnonzero(mask)
        draws = np.empty((len(chosen), self._draws))
        for row, i in enumerate(chosen):
            draws[row] = self._rng(int(i), seeds[int(i)]).random(self._draws)
        return self._stepper.reset(draws, None if mask is None else np.ascontiguousarray(mask))

    def step(
        self, actions: Any
    ) -> Tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict]:
        """Steps every env (resetting those whose episode ended at the last
        step). Returns (observations, rewards, terminated, truncated,
        infos)."""
        a = np.ascontiguousarray(actions, dtype=np.float64).reshape(self._action_shape)
        pending = self._stepper.pending_resets()
        draws = np.empty((len(pending), self._draws))
        for row, i in enumerate(pending):
            draws[row] = self._rng(int(i)).random(self._draws)
        return self._stepper.step(a, draws)

    def render(self) -> Optional[Tuple[np.ndarray, ...]]:
        """With ``render_mode="rgb_array"``: one frame per env (as
        ``SnakeEnv.render``, without the trail), else None."""
        if self.render_mode is None:
            return None
        return tuple(self._renderer.frame(state, None) for state in self.states)

    @property
    def num_threads(self) -> int:
        """Threads that step the envs."""
        return self._stepper.num_threads

    @property
    def states(self) -> np.ndarray:
        """Copies of the envs' states, shape (num_envs, 2n + 4)."""
        return self._stepper.states

    def __reduce__(self):
        return (
            _vector_from_config,
            (self.num_envs, self.max_episode_steps, self.config),
        )


def _vector_from_config(
    num_envs: int, max_episode_steps: Optional[int], config: SnakeEnvConfig
) -> SnakeVectorEnv:
    return SnakeVectorEnv(num_envs, max_episode_steps=max_episode_steps, config=config)


#: The registered environments: id -> keyword arguments.
ENV_IDS = {
    "snake_rs/Snake-v0": {"task": "forward"},
    "snake_rs/SnakeGoal-v0": {"task": "goal"},
}


def register_envs() -> None:
    """Registers ``snake_rs/Snake-v0`` and ``snake_rs/SnakeGoal-v0`` with
    gymnasium (``import snake_rs`` does this when gymnasium is installed);
    calling it again changes nothing."""
    for env_id, kwargs in ENV_IDS.items():
        if env_id in gymnasium.registry:
            continue
        gymnasium.register(
            id=env_id,
            entry_point="snake_rs.gym:SnakeEnv",
            vector_entry_point="snake_rs.gym:SnakeVectorEnv",
            max_episode_steps=MAX_EPISODE_STEPS,
            kwargs=dict(kwargs),
        )
