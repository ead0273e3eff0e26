"""Type stubs of snake_rs, the Python package of snake-rs.

snake_rs simulates the planar wheel-less snake robot of Baysal & Altas
(2020) with the snake-rs Rust core: the same scenario files, stepper,
metrics and CSV as the ``snake-cli`` binary.
"""

import os
from typing import (
    Any,
    Callable,
    Iterable,
    Literal,
    Mapping,
    Optional,
    Sequence,
    Tuple,
    Union,
    final,
)

import numpy as np
import numpy.typing as npt

__version__: str
__all__ = [
    "__version__",
    "EnvStepper",
    "Metrics",
    "OptimizationResult",
    "Result",
    "Scenario",
    "ScenarioError",
    "SimulationError",
    "Simulator",
    "SolverStats",
    "Sweep",
    "SweepResult",
    "VecEnvStepper",
    "column_names",
    "evaluate_many",
    "optimize",
    "run",
    "run_many",
]

_Path = Union[str, "os.PathLike[str]"]
_Value = Union[bool, int, float, str, None]
_Overrides = Union[Mapping[str, _Value], Iterable[str], str]
_Floats = Union[Sequence[float], npt.NDArray[np.float64]]
_Array = npt.NDArray[np.float64]

class ScenarioError(ValueError):
    """A scenario is invalid: TOML syntax, an unknown key, or a bad value.

    The message names the key, the value and what is allowed.
    """

    key: Optional[str]
    """The ``section.key`` at fault, or None (e.g. a TOML syntax error)."""
    value: Optional[str]
    """The value as given, or None."""
    source: str
    """Where the input came from: a file path, ``<string>``, ``with_overrides``..."""

class SimulationError(RuntimeError):
    """The integrator failed (step too small, divergence, step budget)."""

    time: Optional[float]
    """The simulated time reached (s), or None."""
    kind: str
    """``step_size_too_small``, ``non_finite_state``, ``step_budget_exhausted``
    or ``invalid_options``."""

@final
class Scenario:
    """A complete, validated description of one run, read from TOML.

    The same format, keys and checks as the CLI's scenario files; keys left
    out take the paper's values. Immutable: ``with_overrides`` returns a new
    scenario.
    """

    @staticmethod
    def from_toml(path: _Path) -> "Scenario":
        """Reads and validates a scenario file exactly as ``snake-cli run`` does.

        Raises FileNotFoundError (or another OSError) if it cannot be read
        and ScenarioError (a ValueError naming the key) if it is invalid.
        A setting that does nothing (e.g. ``gait.offset_deg`` with
        ``gait.applied_to = "links"``) gives a UserWarning.
        """
    @staticmethod
    def from_str(text: str, source: str = "<string>") -> "Scenario":
        """Parses and validates scenario TOML text; ``source`` names it in errors.

        A setting that does nothing gives a UserWarning.
        """
    @staticmethod
    def paper() -> "Scenario":
        """The paper's scenario (Tables I and II), 60 s at 0.01 s output."""
    @staticmethod
    def keys() -> list[str]:
        """Every key a scenario accepts, as ``"section.key"`` strings."""
    def with_overrides(self, overrides: _Overrides) -> "Scenario":
        """A new scenario with keys changed, validated like the CLI's ``--set``.

        ``overrides`` is a mapping ``{"section.key": value}`` (bool, int,
        float or str, numpy scalars and arrays too; an integer key takes an
        integral float such as ``10.0`` and refuses ``10.5``; None resets a
        key to its default), or a sequence of
        ``"section.key=value"`` strings read exactly as ``--set`` reads them.
        Taken together: only the final scenario must be valid.
        Raises ScenarioError (a ValueError) naming the key.
        """
    def with_world(
        self,
        *,
        obstacles: Union[Mapping[str, Any], Sequence[Mapping[str, Any]], None] = None,
        walls: Optional[Sequence[Mapping[str, Any]]] = None,
    ) -> "Scenario":
        """A new scenario with its obstacles and/or walls replaced.

        ``obstacles``: a lattice ``{"spacing", "radius", "x": (min, max),
        "y": (min, max), "stagger"}`` (m) or a list of pegs
        ``{"center": (x, y), "radius": R}`` (``[]``: none), replacing the
        ``[[obstacle]]`` list and the lattice; ``walls``: a list of
        ``{"point": (x, y), "normal": (nx, ny)}``, replacing ``[[wall]]``.
        None keeps the scenario's. Raises ScenarioError naming the key.
        """
    def to_dict(self) -> dict[str, dict[str, Any]]:
        """The scenario as ``{section: {key: value}}``, every key present."""
    def get(self, key: str) -> Any:
        """The value of one ``"section.key"`` (None for an unset optional key)."""
    def __getitem__(self, key: str, /) -> Any:
        """``scenario["friction.cn"]``: the same as ``get``."""
    def to_toml(self) -> str:
        """The scenario as TOML text with every key explicit."""
    @property
    def source(self) -> str:
        """Where the scenario came from: a file path, ``<string>`` or ``paper``."""
    @property
    def links(self) -> int:
        """Number of links n."""
    @property
    def duration(self) -> float:
        """Simulated time T (s)."""
    @property
    def gait_period(self) -> float:
        """The gait period 2π/ω (s); infinite for a static gait."""
    def output_times(self) -> _Array:
        """The output times of a run (s): 0, Δt, 2Δt, ... and T.

        Raises ScenarioError for more than 10,000,000 times, naming the
        ``simulation.output_interval`` that would fit.
        """
    def __eq__(self, other: object, /) -> bool:
        """Equal when every value is equal (the source is ignored)."""

@final
class Metrics:
    """Steady-state metrics over the CLI's window (whole gait periods at the end).

    Picklable (as ``to_dict()``); equal when every value is.
    """

    @property
    def window_start(self) -> float:
        """Start of the averaging window (s)."""
    @property
    def window_end(self) -> float:
        """End of the averaging window (s)."""
    @property
    def window_periods(self) -> int:
        """Whole gait periods in the window (0 if not made of periods)."""
    @property
    def mean_forward_velocity(self) -> float:
        """Mean forward velocity over the window (m/s)."""
    @property
    def rms_tracking_error(self) -> _Array:
        """RMS joint tracking error per joint over the window (rad), n − 1 values."""
    @property
    def distance(self) -> float:
        """Straight-line distance of the CM from start to end (m)."""
    @property
    def displacement_x(self) -> float:
        """CM displacement along x from start to end (m)."""
    @property
    def final_heading(self) -> float:
        """Heading at the end (rad)."""
    @property
    def max_abs_py(self) -> float:
        """Largest |py| at any step end (m)."""
    @property
    def mean_power(self) -> float:
        """Mean net joint power (1/(t_b − t_a)) ∫ Σ u_i φ̇_i dt over the window (W)."""
    @property
    def mean_absolute_power(self) -> float:
        """Mean absolute joint power (1/(t_b − t_a)) ∫ Σ |u_i φ̇_i| dt (W)."""
    @property
    def energy(self) -> float:
        """∫ Σ |u_i φ̇_i| dt over the window (J)."""
    @property
    def cost_of_transport(self) -> Optional[float]:
        """energy / (n m g · CM travel over the window); None if the CM did not move."""
    @property
    def rms_torque(self) -> float:
        """RMS joint torque over the window and the joints (N·m)."""
    @property
    def peak_torque(self) -> float:
        """Largest |u_i| over the window (N·m)."""
    @property
    def cross_track_error_rms(self) -> Optional[float]:
        """RMS cross-track error over the window (m); None without path following."""
    @property
    def cross_track_error_final(self) -> Optional[float]:
        """Cross-track error at the end of the run (m); None without path following."""
    @property
    def peak_torque_run(self) -> float:
        """Largest |u_i| over the whole run, start-up included (N·m)."""
    @property
    def peak_power_run(self) -> float:
        """Largest |u_i φ̇_i| over the whole run (W)."""
    @property
    def max_joint_angle_run(self) -> float:
        """Largest |φ_i| over the whole run (rad)."""
    @property
    def time_at_torque_limit(self) -> float:
        """Time of the run during which a torque limit changed a torque (s)."""
    @property
    def stop_loss(self) -> float:
        """Energy the joint stops took over the window (J); 0 without [joints]."""
    @property
    def contact_impulse(self) -> Optional[float]:
        """∫ Σ f_n dt over the window (N·s); None without obstacles, walls or slope."""
    @property
    def contact_time_fraction(self) -> Optional[float]:
        """Fraction of the window with at least one contact; None without a world."""
    @property
    def max_penetration(self) -> Optional[float]:
        """Largest contact penetration over the whole run (m); None without a world."""
    @property
    def work_against_gravity(self) -> Optional[float]:
        """Work done against gravity over the window (J); None without a world."""
    @property
    def early_end(self) -> Optional["EarlyEnd"]:
        """Set when an event (``guidance.stop_at_end``) ended the run before
        the end of its scheduled window: how the window was chosen instead;
        None when the run reached it."""
    def to_dict(self) -> dict[str, Any]:
        """The metrics as a dict (``early_end`` None or ``EarlyEnd.to_dict()``)."""
    def __eq__(self, other: object, /) -> bool:
        """Equal when every value is."""

@final
class EarlyEnd:
    """How the metrics of a run that ended early were averaged: the last
    K' = min(K, whole periods passed) whole gait periods before the end
    (``Metrics.window_periods`` = K'), or the whole run when none fits."""

    @property
    def scheduled_start(self) -> float:
        """Start of the scheduled metrics window (s)."""
    @property
    def scheduled_end(self) -> float:
        """End of the scheduled metrics window (s), after ``ended_at``."""
    @property
    def scheduled_periods(self) -> int:
        """Whole gait periods of the scheduled window."""
    @property
    def ended_at(self) -> float:
        """The time the run ended (s)."""
    @property
    def shorter_than_one_period(self) -> bool:
        """No whole period fitted: the metrics cover the whole run."""
    @property
    def description(self) -> str:
        """The rule's outcome in words, as the CLI's summary prints it."""
    def to_dict(self) -> dict[str, float]:
        """scheduled_start, scheduled_end, scheduled_periods, ended_at."""
    def __eq__(self, other: object, /) -> bool: ...

@final
class SolverStats:
    """Counters of the integrator's work. Picklable (as ``to_dict()``)."""

    @property
    def accepted_steps(self) -> int:
        """Steps whose error estimate passed the tolerance test."""
    @property
    def rejected_steps(self) -> int:
        """Steps rejected and retried with a smaller step."""
    @property
    def rhs_evaluations(self) -> int:
        """Evaluations of the right-hand side."""
    @property
    def jacobian_evaluations(self) -> int:
        """Jacobian evaluations (the stiff method)."""
    @property
    def lu_decompositions(self) -> int:
        """LU factorisations (the stiff method)."""
    @property
    def events(self) -> int:
        """Events located and handled (e.g. path segment switches)."""
    @property
    def method_switches(self) -> int:
        """Switches between methods under ``solver.method = "auto"``."""
    @property
    def stiff_time(self) -> float:
        """Simulated time spent on the stiff method (s)."""
    def to_dict(self) -> dict[str, float]:
        """The counters as a dict."""
    def __eq__(self, other: object, /) -> bool:
        """Equal when every counter is."""

@final
class Result:
    """The trajectory and summary of one run.

    ``result["px"]`` is a column (1-D); ``result["theta"]`` (and ``dtheta``,
    ``phi``, ``phi_ref``, ``u``, ``x``, ``y``; ``contact_fn`` with
    obstacles or walls, ``stop_torque`` with joint stops) a (samples × n)
    or (samples × (n − 1)) array. Every array is a fresh copy. The columns
    are those of ``snake-cli run``'s CSV for the scenario.

    Picklable as what it holds (scenario, table, metrics, statistics): a
    result of ``Simulator.record``, of a ``torque_fn`` or of held torques
    unpickles as the same run, without running anything.
    """

    def __getitem__(self, key: str, /) -> _Array:
        """A column or a group of columns as a new array; KeyError if unknown."""
    def __contains__(self, key: object, /) -> bool:
        """Whether ``key`` is a column or group name."""
    def __len__(self) -> int:
        """Number of samples (CSV rows)."""
    @property
    def columns(self) -> list[str]:
        """The CSV column names, in order."""
    def keys(self) -> list[str]:
        """The column names followed by the group names."""
    def to_numpy(self) -> _Array:
        """The whole table as a new (samples × columns) array, CSV column order."""
    def to_dict(self) -> dict[str, _Array]:
        """Every column as ``{name: 1-D array}``."""
    def to_csv(self, path: Optional[_Path] = None) -> Optional[str]:
        """Writes the CLI's exact CSV to ``path``; with None, returns the text."""
    @property
    def scenario(self) -> Scenario:
        """The scenario that was run (overrides applied)."""
    @property
    def links(self) -> int:
        """Number of links n."""
    @property
    def metrics(self) -> Metrics:
        """Summary metrics (as ``snake-cli run`` reports them).

        Every run has them unless an event (``guidance.stop_at_end``) ended
        it before its metrics window began: then reading ``metrics`` raises
        AttributeError saying so (test ``has_metrics`` first, or use
        ``getattr(result, "metrics", None)`` for an ``Optional[Metrics]``).
        """
    @property
    def has_metrics(self) -> bool:
        """Whether ``metrics`` is there (False only when an event ended the
        run before its metrics window began)."""
    @property
    def stopped_at(self) -> Optional[float]:
        """When an event ended the run early (s), e.g. ``guidance.stop_at_end``."""
    @property
    def stats(self) -> SolverStats:
        """The integrator's work over the run."""
    def __eq__(self, other: object, /) -> bool:
        """Equal when they hold the same run (scenario, every table value,
        metrics, statistics, stop time)."""

_TorqueFn = Callable[[float, npt.NDArray[np.float64]], _Floats]

def run(
    scenario_or_path: Union[Scenario, _Path],
    overrides: Optional[_Overrides] = None,
    torque_fn: Optional[_TorqueFn] = None,
) -> Result:
    """Simulates a scenario from rest exactly as ``snake-cli run`` does.

    ``torque_fn(t, state) -> torques`` (with ``controller.kind =
    "external"``) is called at every right-hand-side evaluation; the
    samples' torques and the energy metrics are then its torques.
    Releases the interpreter lock while it runs (held with a
    ``torque_fn``); Ctrl-C interrupts it.
    A setting that does nothing (e.g. ``gait.offset_deg`` with
    ``gait.applied_to = "links"``) gives a UserWarning.
    Raises ScenarioError (ValueError; also for a trajectory too large to
    return, naming the ``simulation.output_interval`` that fits), OSError,
    or SimulationError (RuntimeError, with the time reached).
    """

def column_names(links: int) -> list[str]:
    """The CSV column names for ``links`` links, in order (ValueError unless
    2 ≤ links ≤ 10000)."""

@final
class Simulator:
    """The resumable stepper: the same integrator ``run`` uses.

    State layout: (θ_1..θ_n, px, py, θ̇_1..θ̇_n, ṗx, ṗy), length 2n + 4.
    Arrays returned are copies. With ``controller.kind = "external"`` the
    torques are the caller's: ``torque_fn(t, state) -> torques`` evaluated
    at every right-hand-side evaluation (for a continuous-time control
    law: a Python PD equals the built-in PD to the integrator's
    tolerance), or ``set_joint_torques(u)`` held constant until changed
    (for a policy acting at a control interval; holding a stiff PD law
    samples the loop and can make it unstable).

    Inside its own ``torque_fn`` the simulator is between the stages of a
    step: there ``sim.joint_references(t)`` (with the ``t`` the function
    received) works, and every other method raises RuntimeError (use the
    ``(t, state)`` passed in).

    Not picklable (TypeError): its integrator's state is not data; pickle
    ``scenario`` and ``state``, or the ``Result`` of ``record``.
    """

    def __new__(
        cls,
        scenario_or_path: Union[Scenario, _Path],
        overrides: Optional[_Overrides] = None,
        torque_fn: Optional[_TorqueFn] = None,
    ) -> "Simulator":
        """Builds the simulator at the scenario's start, t = 0.

        A setting that does nothing gives a UserWarning.
        """
    @property
    def t(self) -> float:
        """Current simulated time (s)."""
    @property
    def state(self) -> _Array:
        """A copy of the state vector, length 2n + 4."""
    @property
    def theta(self) -> _Array:
        """Link angles θ (rad), length n."""
    @property
    def theta_rate(self) -> _Array:
        """Link angular velocities θ̇ (rad/s), length n."""
    @property
    def position(self) -> _Array:
        """CM position (px, py) (m)."""
    @property
    def velocity(self) -> _Array:
        """CM velocity (ṗx, ṗy) (m/s)."""
    @property
    def phi(self) -> _Array:
        """Joint angles φ_i = θ_i − θ_(i+1) (rad), length n − 1."""
    @property
    def phi_rate(self) -> _Array:
        """Joint angular velocities φ̇ (rad/s), length n − 1."""
    @property
    def segment(self) -> Optional[int]:
        """The active path segment (from 0) under ``guidance.kind = "path"``, else None."""
    @property
    def phi0(self) -> Optional[float]:
        """The joint offset φ0 (rad) the guidance applies now, or None without guidance."""
    @property
    def heading_ref(self) -> Optional[float]:
        """The guidance's heading reference θ̄_ref (rad) now, or None."""
    @property
    def cross_track_error(self) -> Optional[float]:
        """The cross-track error e (m, > 0 left of the path) now, or None."""
    def set_state(self, state: _Floats) -> None:
        """Replaces the state at the current time (ValueError if malformed)."""
    def advance_to(self, t: float) -> None:
        """Advances exactly to ``t`` (s), releasing the interpreter lock.

        Ctrl-C stops it within about one step and 50 ms, at any size
        (KeyboardInterrupt; the simulator stays at the time it reached).
        ValueError if ``t`` is in the past or not finite; SimulationError
        if the integrator fails.
        """
    def record(self, times: Sequence[float]) -> Result:
        """Advances through ``times`` (increasing, the last after now) and
        returns the trajectory sampled at exactly those times and the
        metrics over [now, last time]. Ctrl-C stops it."""
    def step(self) -> float:
        """Takes one accepted adaptive step; returns the new time (s)."""
    def set_joint_torques(self, u: _Floats) -> None:
        """Sets the joint torques (N·m), n − 1 values, held until changed.

        Only with ``controller.kind = "external"`` (ValueError otherwise).
        """
    def joint_torques(self) -> _Array:
        """The joint torques applied at the current state (N·m)."""
    def joint_references(self, t: Optional[float] = None) -> Tuple[_Array, _Array]:
        """The gait's (φ_ref, φ̇_ref) at ``t`` (s; default: now), whatever the
        controller (rad, rad/s; ValueError for a non-finite ``t``).

        Also works inside this simulator's own ``torque_fn``, where ``t``
        must be given (the time the function received)."""
    def link_positions(self) -> Tuple[_Array, _Array]:
        """Link CM positions (x, y) (m), two arrays of length n."""
    def forward_velocity(self) -> float:
        """Forward velocity v_t (m/s) now."""
    def heading(self) -> float:
        """Heading θ̄, the mean link angle (rad), now."""
    def kinetic_energy(self) -> float:
        """Kinetic energy of all links (J) now."""
    def observe(self) -> dict[str, Union[float, _Array]]:
        """The CSV row of the current state as a dict (``Result``'s names;
        ``contact_fn``, Σ f_n per link in N, with obstacles or walls;
        ``stop_torque``, the joint stops' torques in N·m, with ``[joints]``
        stops)."""
    def contacts(self) -> list["Contact"]:
        """Every active contact with an obstacle or a wall at the current
        state (empty without obstacles or walls): link, what it touches,
        point, normal, penetration, f_n, f_t, force, torque (m, N, N·m),
        the core's contact law at this state."""
    def apply_scenario(self, scenario: Scenario) -> bool:
        """Applies a changed scenario from now: friction (and its g),
        gait, controller, actuator, joint stops, world (obstacles, walls,
        contact, slope, patches), guidance and solver (tolerances, step
        controller, dynamics; another ``solver.method`` starts a stepper of
        that method at the current state). Applied at t = 0 it gives
        exactly a fresh ``Simulator`` of the changed scenario.

        Returns False (and changes nothing) if ``[robot]`` differs or the
        state's layout would change (``actuator.time_constant`` set or
        unset, ``guidance.kind = "integral_path"`` entered or left): those
        need a new ``Simulator``. ``[simulation]`` and ``[initial]`` are not
        used.
        """
    @property
    def stats(self) -> SolverStats:
        """The integrator's work so far."""
    @property
    def next_step_size(self) -> float:
        """The step size the integrator will try next (s)."""
    @property
    def links(self) -> int:
        """Number of links n."""
    @property
    def scenario(self) -> Scenario:
        """The scenario in force."""

@final
class Contact:
    """One active contact between a link and an obstacle or a wall.
    Units: m, N, N·m."""

    @property
    def link(self) -> int:
        """The link, from 0 (tail first)."""
    @property
    def kind(self) -> Literal["obstacle", "wall"]:
        """What the link touches."""
    @property
    def index(self) -> int:
        """The obstacle's (``[[obstacle]]`` list, then the lattice) or wall's index, from 0."""
    @property
    def point(self) -> Tuple[float, float]:
        """Contact point on the link's surface (m)."""
    @property
    def normal(self) -> Tuple[float, float]:
        """Unit normal, from the obstacle or wall towards the link."""
    @property
    def penetration(self) -> float:
        """Penetration δ > 0 (m)."""
    @property
    def f_n(self) -> float:
        """Normal force f_n ≥ 0 (N), along ``normal``."""
    @property
    def f_t(self) -> float:
        """Tangential force (N), along (−ν_y, ν_x)."""
    @property
    def force(self) -> Tuple[float, float]:
        """The force on the link (N)."""
    @property
    def torque(self) -> float:
        """The force's torque about the link's CM (N·m)."""
    def to_dict(self) -> dict[str, Any]:
        """The fields as a dict."""
    def __eq__(self, other: object, /) -> bool: ...

# ---------------------------------------------------------------- studies
# (Sweep, SweepResult, run_many: the study engine of crates/snake-study.)

_Column = Union[npt.NDArray[Any], "np.ma.MaskedArray[Any, Any]"]

@final
class SweepResult:
    """The table of a sweep: one row per case, in case order.

    ``columns`` gives every column as a numpy array: int64 for ``case``,
    the step counts, ``window_periods`` and integer parameters; float64 for
    the metrics (m/s, m, rad) and number parameters; str for ``status``,
    ``message`` and text parameters. Cells a failed case leaves empty are
    masked (a ``numpy.ma.MaskedArray``; never NaN). Picklable; equal when
    the tables are.
    """

    def __len__(self) -> int:
        """Number of rows (cases)."""
    @property
    def header(self) -> list[str]:
        """The column names, in CSV order."""
    @property
    def rows(self) -> list[list[str]]:
        """The rows as text cells, exactly as the CSV holds them."""
    @property
    def columns(self) -> dict[str, _Column]:
        """Every column as a numpy array, in CSV order."""
    def __getitem__(self, name: str) -> _Column:
        """One column; KeyError for an unknown name."""
    @property
    def failed(self) -> list[Tuple[int, str]]:
        """The failed cases as (case, message) pairs."""
    def to_pandas(self) -> Any:
        """A pandas DataFrame (nullable Int64/Float64 where cells are missing).

        Imports pandas only when called (``pip install "snake_rs[pandas]"``).
        """
    def to_csv(self, path: Optional[_Path] = None) -> Optional[str]:
        """Writes the bytes of ``snake-cli sweep``; with no path, returns the text."""

@final
class Sweep:
    """A base scenario run over parameters, one case per row of the result.

    ``parameters`` maps "section.key" to a sequence of values; two or more
    keys make a full grid (the last varies fastest) or, with
    ``design="zip"``, are varied together. ``fixed`` is applied to the base
    first. ``Sweep.from_toml`` reads a ``snake-cli sweep`` file (any
    design, including "latin_hypercube" and "random"). Picklable.
    """

    def __init__(
        self,
        base: Union[Scenario, _Path],
        parameters: Mapping[str, Iterable[_Value]],
        fixed: Optional[Mapping[str, _Value]] = None,
        design: str = "grid",
        periods: Optional[int] = None,
    ) -> None: ...
    @staticmethod
    def from_toml(path: _Path, periods: Optional[int] = None) -> Sweep:
        """Reads a sweep file exactly as ``snake-cli sweep`` does."""
    def __len__(self) -> int:
        """Number of cases."""
    @property
    def parameters(self) -> dict[str, list[_Value]]:
        """The parameters and their values."""
    @property
    def design(self) -> str:
        """"grid", "zip", "latin_hypercube" or "random"."""
    def scenario(self, index: int) -> Scenario:
        """The scenario of case ``index`` (from 0)."""
    def run(
        self,
        threads: Optional[int] = None,
        engine: Optional[str] = None,
        client: Any = None,
        chunk_size: Optional[int] = None,
        retries: int = 3,
        progress: Optional[bool] = None,
    ) -> SweepResult:
        """Runs every case; rows in case order whatever the engine.

        Locally on ``threads`` threads (GIL released, Ctrl-C stops it), or
        on ``engine="dask"`` (with ``client``) or ``engine="ray"`` (after
        ``ray.init``) in chunks, bit for bit equal to the local run.
        """

def run_many(
    scenarios: Iterable[Union[Scenario, _Path]], threads: Optional[int] = None
) -> SweepResult:
    """Runs scenarios in parallel, one row each (no parameter columns)."""

# ------------------------------------------------------------ optimisation
# (evaluate_many, optimize: snake_study::evaluate_points and
# run_optimization, the engine of ``snake-cli optimize``.)

_Parameters = Union[
    Mapping[str, Union[Tuple[float, float], Sequence[float], Mapping[str, Union[float, str]]]],
    Sequence[Mapping[str, Union[float, str]]],
]
_Objective = Union[str, Mapping[str, float]]

def evaluate_many(
    scenario: Union[Scenario, _Path],
    keys: Sequence[str],
    X: npt.ArrayLike,
    *,
    overrides: Optional[_Overrides] = None,
    threads: Optional[int] = None,
) -> SweepResult:
    """Runs the scenario at each row of ``X`` (N × k, row i sets ``keys[j]``
    to ``X[i, j]``), in parallel (GIL released, Ctrl-C stops it), and
    returns one row of metrics per point in the order of ``X``: the columns
    of a sweep table (``case`` = row of ``X``, the keys, ``status``, the
    metrics in m/s, W, J, N·m, …, ``message``). A point whose scenario is
    invalid or whose run fails is a "failed" row with masked cells (never
    NaN). The numbers equal ``run(scenario with the point)``'s and do not
    depend on ``threads``.

    Raises ValueError for ``X`` not an N × k array of finite numbers and
    ScenarioError (a ValueError) for an unknown, text or repeated key,
    before running anything.
    """

_Progress = Callable[[dict[str, Any]], Any]

@final
class OptimizationResult:
    """The result of ``optimize``: every evaluation and the best.

    ``history`` is the table of ``snake-cli optimize -o history.csv`` (its
    ``to_csv()`` writes the CLI's bytes): ``generation``, ``evaluation``,
    ``restart``, the parameters, ``status``, ``feasible`` ("true" or
    "false"), ``objective``, ``best_so_far``, ``violation``, the metrics,
    ``message``. The ``best_*`` attributes are None when no evaluation
    succeeded. Picklable (its history and its best evaluation).
    """

    @property
    def history(self) -> SweepResult:
        """Every evaluation, in order."""
    @property
    def keys(self) -> list[str]:
        """The parameter keys, in column order."""
    @property
    def best_parameters(self) -> Optional[dict[str, float]]:
        """The best parameters {key: value} (inside their bounds)."""
    @property
    def best_x(self) -> Optional[_Array]:
        """The best parameters as an array in key order."""
    @property
    def best_objective(self) -> Optional[float]:
        """The best objective (its own units and sense)."""
    @property
    def best_feasible(self) -> bool:
        """Whether the best evaluation meets every constraint."""
    @property
    def best_metrics(self) -> Optional[dict[str, Optional[float]]]:
        """The metrics of the best evaluation (sweep-summary names)."""
    @property
    def best_scenario(self) -> Optional[Scenario]:
        """The base scenario with the best parameters."""
    @property
    def best_toml(self) -> Optional[str]:
        """The text of ``snake-cli optimize --best``."""
    @property
    def termination(self) -> str:
        """Why the strategy stopped (``max_evaluations``, ``tolfun``, …)."""
    @property
    def objective(self) -> str:
        """The objective in words (``maximize mean_forward_velocity``)."""
    @property
    def evaluations(self) -> int:
        """Number of evaluations."""
    @property
    def generations(self) -> int:
        """Number of generations (over all restarts)."""
    def to_pandas(self) -> Any:
        """The history as a pandas DataFrame."""

def optimize(
    path: Optional[_Path] = None,
    *,
    base: Optional[Union[Scenario, _Path]] = None,
    parameters: Optional[_Parameters] = None,
    maximize: Optional[_Objective] = None,
    minimize: Optional[_Objective] = None,
    constraints: Optional[Union[str, Sequence[str]]] = None,
    set: Optional[Mapping[str, _Value]] = None,
    cmaes: Optional[Mapping[str, Union[int, float]]] = None,
    title: Optional[str] = None,
    threads: Optional[int] = None,
    progress: Optional[_Progress] = None,
) -> OptimizationResult:
    """CMA-ES over scenario keys, exactly as ``snake-cli optimize``.

    ``path``: an optimisation file; or its content as keywords (``base``,
    ``parameters`` {key: (min, max)}, ``maximize``/``minimize`` a metric
    or {metric: weight}, ``constraints`` ["peak_torque <= 2.0"], ``set``,
    ``cmaes`` {"seed", "population", "sigma0", "max_evaluations",
    "tolerance", "restarts"}). Populations run in parallel (GIL released,
    Ctrl-C stops it); same seed, same result, whatever ``threads``.
    ``progress(info)`` is called after each generation with
    {"generation", "evaluations", "restart", "sigma", "objectives",
    "best_objective", "best_feasible", "best_parameters"}; an exception
    it raises stops the run and propagates. ScenarioError for bad
    settings, before anything runs.
    """

# --- Fitting to a measured trajectory (snake-cli fit) ------------------------

@final
class FitResult:
    """The result of ``fit``: estimates, standard errors, correlations."""

    @property
    def names(self) -> list[str]:
        """The estimated quantities: parameter keys, then "time_offset" if estimated."""
    @property
    def estimates(self) -> dict[str, float]:
        """{name: estimate}, in the keys' units."""
    @property
    def x(self) -> _Array:
        """The estimates in ``names`` order."""
    @property
    def std_errors(self) -> dict[str, Optional[float]]:
        """{name: standard error}; None on a bound or when not identifiable."""
    @property
    def intervals(self) -> dict[str, Optional[tuple[float, float]]]:
        """{name: 95 % interval (in ln for a log-scaled parameter)}."""
    @property
    def correlation(self) -> Optional[_Array]:
        """p × p correlation matrix; None if some quantity has no standard error."""
    @property
    def at_bound(self) -> dict[str, bool]:
        """{name: held on a bound at the optimum}."""
    @property
    def residual_rms(self) -> dict[str, float]:
        """{column: RMS of measured − simulated} (the data's units)."""
    @property
    def sigma(self) -> dict[str, Optional[float]]:
        """{column: σ used, given or estimated} (None with weights)."""
    @property
    def samples(self) -> int:
        """N: measured values fitted."""
    @property
    def dof(self) -> int:
        """N − p."""
    @property
    def s2(self) -> float:
        """s² of the covariance (1 with noise levels given)."""
    @property
    def reduced_chi2(self) -> float:
        """Σ r²/(N − p) of the weighted residuals."""
    @property
    def cost(self) -> float:
        """½ Σ r² at the optimum."""
    @property
    def simulations(self) -> int:
        """Simulations run."""
    @property
    def iterations(self) -> int:
        """Levenberg–Marquardt iterations."""
    @property
    def termination(self) -> str:
        """Why the fit stopped."""
    @property
    def fitted_scenario(self) -> Optional[Scenario]:
        """The base scenario with the estimates."""
    @property
    def fitted_toml(self) -> Optional[str]:
        """The text of ``snake-cli fit --best``."""
    def to_csv(self, path: Optional[_Path] = None) -> str:
        """The estimates CSV of ``snake-cli fit -o`` (also written to ``path``)."""
    def summary(self) -> str:
        """The summary lines ``snake-cli fit`` prints."""

def fit(
    path: Optional[_Path] = None,
    *,
    base: Optional[Union[Scenario, _Path]] = None,
    data: Optional[Union[_Path, Mapping[str, Sequence[float]]]] = None,
    columns: Optional[Sequence[str]] = None,
    parameters: Optional[_Parameters] = None,
    set: Optional[Mapping[str, _Value]] = None,
    noise: Optional[Mapping[str, float]] = None,
    weights: Optional[Mapping[str, float]] = None,
    units: Optional[Mapping[str, str]] = None,
    time_span: Optional[Sequence[float]] = None,
    time_offset: Optional[Union[float, Mapping[str, float]]] = None,
    fit: Optional[Mapping[str, Union[int, float, str]]] = None,
    title: Optional[str] = None,
    threads: Optional[int] = None,
    progress: Optional[Callable[[dict[str, Any]], Any]] = None,
) -> FitResult:
    """Least-squares fit of scenario keys to a measured trajectory, as ``snake-cli fit``.

    ``path``: a fit file; or its content as keywords (``base``, ``data`` a
    CSV path or {column: values} with "t", ``columns``, ``parameters``
    {key: (min, max)} or {key: {"min", "max", "scale": "log"}}, optional
    ``set``, ``noise``, ``weights``, ``units``, ``time_span``,
    ``time_offset``, ``fit``). Levenberg–Marquardt with parallel
    finite-difference Jacobians (GIL released, Ctrl-C stops it).
    ScenarioError for bad settings or data, before anything runs.
    """

# --- Reinforcement learning: the engines of snake_rs.gym -------------------
# snake_rs.gym.SnakeEnv and SnakeVectorEnv (gymnasium) are thin layers over
# these two classes, which need no gymnasium. ``config`` is the dict of every
# option of SnakeEnv but the scenario (``SnakeEnvConfig.native_options()``).

_EnvConfig = Mapping[str, Any]
_Info = dict[str, Any]

@final
class EnvStepper:
    """One snake environment: reset with random draws, step under an action.

    ``EnvStepper(scenario, config)``; ValueError names an option out of
    range. Actions are float64 arrays in [-1, 1] (clipped); observations
    float64 arrays (see ``snake_rs.gym.SnakeEnv``).
    """

    def __new__(cls, scenario: Scenario, config: _EnvConfig) -> "EnvStepper": ...
    def reset(self, draws: _Array) -> Tuple[_Array, _Info]:
        """Starts an episode at t = 0; ``draws``: ``draws_len`` uniform
        numbers in [0, 1] (reset noise, then the goal's distance and
        bearing). Returns (observation, info)."""
    def step(self, action: _Array) -> Tuple[_Array, float, bool, _Info]:
        """One control interval. Returns (observation, reward, terminated,
        info). Never raises for a non-finite action or a failing simulation:
        the episode ends with ``info["error"]``."""
    @property
    def links(self) -> int:
        """Number of links n."""
    @property
    def action_len(self) -> int:
        """Length of the action (n − 1, or 4 for the gait mode)."""
    @property
    def draws_len(self) -> int:
        """Number of uniform draws ``reset`` takes."""
    @property
    def observation_bounds(self) -> Tuple[_Array, _Array]:
        """(low, high) of the observation."""
    @property
    def observation_names(self) -> list[str]:
        """Names of the observation's entries."""
    @property
    def time(self) -> float:
        """Simulated time of the episode (s)."""
    @property
    def steps(self) -> int:
        """Calls of ``step`` in this episode."""
    @property
    def state(self) -> _Array:
        """A copy of the state (θ, px, py, θ̇, ṗx, ṗy), length 2n + 4."""
    @property
    def goal(self) -> Tuple[float, float]:
        """The goal point (m) of the goal task."""
    @property
    def solver_stats(self) -> SolverStats:
        """The integrator's work in this episode."""

@final
class VecEnvStepper:
    """``num_envs`` snake environments stepped in one call, in parallel
    (``num_threads``, default all cores) with the interpreter lock released;
    NEXT_STEP autoreset and per-env truncation at ``max_episode_steps``."""

    def __new__(
        cls,
        scenario: Scenario,
        config: _EnvConfig,
        num_envs: int,
        max_episode_steps: Optional[int] = None,
        num_threads: Optional[int] = None,
    ) -> "VecEnvStepper": ...
    @property
    def num_envs(self) -> int:
        """Number of environments."""
    @property
    def num_threads(self) -> int:
        """Threads that step them."""
    @property
    def draws_len(self) -> int:
        """Number of uniform draws one reset takes."""
    def pending_resets(self) -> npt.NDArray[np.int64]:
        """Indices of the envs that the next ``step`` resets."""
    def reset(
        self, draws: npt.NDArray[np.float64], mask: Optional[npt.NDArray[np.bool_]] = None
    ) -> Tuple[npt.NDArray[np.float64], _Info]:
        """Resets the envs of ``mask`` (all if None), one row of draws each.
        Returns (observations of all envs, infos with ``_key`` masks)."""
    def step(
        self, actions: npt.NDArray[np.float64], draws: npt.NDArray[np.float64]
    ) -> Tuple[
        npt.NDArray[np.float64],
        npt.NDArray[np.float64],
        npt.NDArray[np.bool_],
        npt.NDArray[np.bool_],
        _Info,
    ]:
        """Steps every env, resetting those of ``pending_resets()`` with one
        row of ``draws`` each. Returns (observations, rewards, terminated,
        truncated, infos)."""
    @property
    def states(self) -> npt.NDArray[np.float64]:
        """Copies of the states, shape (num_envs, 2n + 4)."""
    @property
    def episode_steps(self) -> npt.NDArray[np.uint64]:
        """Calls of ``step`` in each env's episode."""
    @property
    def goals(self) -> list[Tuple[float, float]]:
        """Each env's goal point (m)."""
