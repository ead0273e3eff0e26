"""No snake_rs entry point panics (issue 17): adversarial values (NaN, inf,
negative, zero, huge, wrong types, wrong array lengths) given to every
entry point raise an ordinary Python exception (ScenarioError, ValueError,
TypeError, OverflowError, SimulationError, ...), never a
``pyo3_runtime.PanicException`` (which derives from BaseException, not
Exception, so ``except Exception`` would not catch it)."""

import math

import numpy as np
import pytest

import snake_rs
from snake_rs import Scenario

NAN, INF = float("nan"), float("inf")

#: Values of every Python type, chosen to break things.
ADVERSARIAL = [
    NAN,
    INF,
    -INF,
    -1.0,
    0.0,
    -0.0,
    1e-320,
    1e308,
    -1e308,
    0,
    1,
    -1,
    -3,
    10_001,
    2**31,
    2**63,
    -(2**63) - 1,
    2**64,
    10**30,
    True,
    None,
    "",
    "x",
    "nan",
    "\x00",
    [],
    [1, 2],
    [[NAN, 0.0]],
    {},
    {"a": 1},
    (1.0,),
    object(),
]


def call(f, *args, **kwargs):
    """Calls f; returns ("ok", result) or ("error", exception). A panic (or
    any exception that is not an Exception) fails the test."""
    try:
        return "ok", f(*args, **kwargs)
    except Exception as e:  # noqa: BLE001 -- the point: any ordinary error
        assert type(e).__name__ != "PanicException", f"panic: {e!r}"
        return "error", e
    except BaseException as e:  # PanicException lands here
        pytest.fail(f"{type(e).__name__} (not an Exception) from {f!r}{args!r}: {e!r}")


def short(scenario):
    """A scenario cut to a short, bounded run (or the error it raises)."""
    return scenario.with_overrides(
        {
            "simulation.duration": 0.2,
            "simulation.output_interval": 0.1,
            "solver.max_steps": 300,
        }
    )


def test_call_sees_a_panic():
    # The helper itself: a BaseException that is not an Exception fails it.
    class Fake(BaseException):
        pass

    def boom():
        raise Fake("x")

    with pytest.raises(pytest.fail.Exception):
        call(boom)
    assert call(lambda: 1) == ("ok", 1)
    assert call(int, "x")[0] == "error"


@pytest.mark.parametrize("key", Scenario.keys())
def test_every_key_with_adversarial_values(key):
    paper = Scenario.paper()
    for value in ADVERSARIAL:
        kind, result = call(paper.with_overrides, {key: value})
        if kind == "error":
            # A refusal of a value names the key (the message and .key).
            if isinstance(result, snake_rs.ScenarioError) and result.key is not None:
                assert result.key == key or key in str(result) or result.key in str(result)
            continue
        # Accepted: the scenario must work (short run, simulator, a step)
        # or refuse with an ordinary error.
        kind, cut = call(short, result)
        if kind == "ok":
            call(snake_rs.run, cut)
        kind, sim = call(snake_rs.Simulator, result)
        if kind == "ok" and sim.links <= 50:
            call(sim.step)
            call(sim.observe)


def test_string_overrides_and_toml_text():
    for text in [
        "robot.links=-1",
        "robot.links=0",
        "robot.links=1",
        "robot.links=99999999999999999999",
        "friction.cn=nan",
        "simulation.duration=0",
        "simulation.duration=inf",
        "solver.rtol=-1",
        "=",
        "",
        "robot.",
        "nope.nope=1",
    ]:
        kind, e = call(Scenario.paper().with_overrides, text)
        assert kind == "error", text
    for waypoints in [
        [[NAN, 0.0], [1.0, 0.0]],
        [[0.0, 0.0], [INF, 0.0]],
        [[0.0, 0.0]],
        [],
        [[0.0, 0.0], [0.0, 0.0]],
        [[1e308, 0.0], [-1e308, 0.0]],
        [[0.0, 0.0], [1.0, 0.0], [1.0, 0.0], [2.0, 0.0]],
    ]:
        kind, e = call(
            Scenario.paper().with_overrides,
            {
                "gait.applied_to": "joints",
                "guidance.kind": "path",
                "guidance.waypoints": waypoints,
            },
        )
        if kind == "ok":
            kind, sim = call(snake_rs.Simulator, short(e))
            if kind == "ok":
                call(sim.advance_to, 0.2)
    for toml in [
        "[robot]\nlinks = -3\n",
        "[robot]\nlinks = 1e400\n",
        "[simulation]\nduration = nan\n",
        "[robot\n",
        "\x00",
        "[guidance]\nkind = 'path'\nwaypoints = []\n",
    ]:
        kind, e = call(Scenario.from_str, toml)
        assert kind == "error", toml
        assert isinstance(e, ValueError), repr(e)
    for bad in [NAN, -1, None, [], object()]:
        call(Scenario.from_str, bad)
        call(Scenario.from_toml, bad)
    call(Scenario.from_toml, "/nonexistent/scenario.toml")


def test_scenario_accessors():
    s = Scenario.paper()
    for key in [None, 1, "", "robot", "robot.nope", "x.y", NAN]:
        call(s.get, key)
        call(s.__getitem__, key)
    for links in ADVERSARIAL:
        call(snake_rs.column_names, links)


EXTERNAL = Scenario.paper().with_overrides({"controller.kind": "external"})


def test_simulator_methods():
    sim = snake_rs.Simulator(EXTERNAL)
    n = sim.links
    for value in ADVERSARIAL + [np.full(n - 1, NAN), np.zeros(n), np.zeros(0)]:
        call(sim.set_joint_torques, value)
        call(sim.set_state, value)
        call(sim.joint_references, value)
        # Time-moving calls on a fresh simulator each (1e308 is reachable).
        call(snake_rs.Simulator(EXTERNAL).advance_to, value)
        call(snake_rs.Simulator(EXTERNAL).record, value)
    for state in [np.zeros(2 * n + 3), np.zeros(2 * n + 5), np.full(2 * n + 4, NAN)]:
        kind, _ = call(sim.set_state, state)
        assert kind == "error"
    for torques in [np.zeros(n - 2), np.zeros(n), [1.0] * (n + 10)]:
        kind, _ = call(sim.set_joint_torques, torques)
        assert kind == "error"
    for times in [[NAN], [INF], [-1.0], [1.0, 0.5], [[1.0]]]:
        call(snake_rs.Simulator(EXTERNAL).record, times)
    for t in [NAN, -1.0, INF]:
        kind, _ = call(sim.advance_to, t)
        assert kind == "error", t
    call(sim.apply_scenario, None)
    call(sim.apply_scenario, Scenario.paper().with_overrides({"robot.links": 7}))
    # After all that, the simulator still works.
    sim.set_state(np.zeros(2 * n + 4))
    sim.set_joint_torques(np.zeros(n - 1))
    assert sim.step() > 0


def test_simulator_and_run_arguments():
    for arg in ADVERSARIAL + ["/nonexistent.toml"]:
        call(snake_rs.Simulator, arg)
        call(snake_rs.run, arg)
        call(snake_rs.run, Scenario.paper(), arg)
    external = short(Scenario.paper().with_overrides({"controller.kind": "external"}))

    def wrong_length(t, y):
        return [0.0]

    def not_numbers(t, y):
        return "x"

    def nan(t, y):
        return [NAN] * 4

    def raises(t, y):
        raise RuntimeError("from the law")

    for law in [wrong_length, not_numbers, nan, raises, 1, "x"]:
        kind, _ = call(snake_rs.run, external, None, law)
        assert kind == "error", law
        call(snake_rs.Simulator, external, None, law)


def test_sweeps_and_run_many():
    paper = short(Scenario.paper())
    for parameters in [
        {"robot.links": [1, -3, 2**63, NAN]},
        {"friction.cn": [NAN, INF, -1.0, "x", None]},
        {"nope.nope": [1]},
        {"robot.links": []},
        {},
        None,
        [1],
    ]:
        kind, sweep = call(snake_rs.Sweep, paper, parameters)
        if kind == "ok":
            call(sweep.run, threads=1)
            for index in [-1, 0, len(sweep), 2**64, NAN]:
                call(sweep.scenario, index)
    for design in ["", "nope", None, 1]:
        call(snake_rs.Sweep, paper, {"friction.cn": [1.0]}, design=design)
    for periods in [0, -1, 2**64, NAN, 10**9]:
        kind, sweep = call(snake_rs.Sweep, paper, {"friction.cn": [1.0]}, periods=periods)
        if kind == "ok":
            call(sweep.run, threads=1)
    for threads in [0, -1, 2**64, NAN]:
        call(snake_rs.run_many, [paper], threads=threads)
    call(snake_rs.run_many, [paper, "/nonexistent.toml", None])
    call(snake_rs.run_many, None)


def test_env_steppers():
    options = {
        "task": "forward",
        "action": "joint_targets",
        "control_interval": 0.04,
        "max_torque": 1.0,
        "max_joint_angle": math.pi / 4,
        "gait_bounds": {
            "amplitude": (0.0, 1.0),
            "angular_frequency": (0.5, 6.0),
            "phase_shift": (0.0, 2.0),
            "offset": (-0.5, 0.5),
        },
        "forward_weight": 1.0,
        "ctrl_cost_weight": 1e-4,
        "power_cost_weight": 0.01,
        "contact_forces": True,
        "progress_weight": 1.0,
        "goal_bonus": 10.0,
        "goal_radius": 0.1,
        "goal_distance": (0.5, 1.5),
        "goal_bearing": math.pi,
        "reset_noise_scale": 0.1,
        "max_solver_steps": 10_000,
    }
    paper = Scenario.paper()
    kind, env = call(snake_rs.EnvStepper, paper, options)
    assert kind == "ok", env
    for name in options:
        for value in ADVERSARIAL:
            call(snake_rs.EnvStepper, paper, {**options, name: value})
    for value in ADVERSARIAL + [np.full(env.draws_len, NAN), np.zeros(env.draws_len + 1)]:
        call(env.reset, value)
    env.reset(np.full(env.draws_len, 0.5))
    for value in ADVERSARIAL + [np.full(env.action_len, NAN), np.zeros(env.action_len + 1)]:
        call(env.step, value)
    for num_envs in [0, -1, 2**64, NAN]:
        call(snake_rs.VecEnvStepper, paper, options, num_envs)
    for steps in [0, -1, 2**64, NAN]:
        call(snake_rs.VecEnvStepper, paper, options, 2, steps)


#: A scenario with one of each world entry, to reach their nested keys.
WORLD_TOML = """
[robot]
radius = 0.03
[[obstacle]]
center = [0.8, 0.5]
radius = 0.05
[obstacles.lattice]
spacing = 0.3
radius = 0.05
x = [-1.0, 3.0]
y = [0.3, 0.9]
[[wall]]
point = [0.0, -0.12]
normal = [0.0, 1.0]
[[terrain.patch]]
shape = "rectangle"
x = [1.5, 2.5]
y = [-10.0, 10.0]
model = "coulomb"
mu_t = 0.02
mu_n = 0.1
"""

NESTED_KEYS = [
    "obstacle.0.center", "obstacle.0.radius",
    "obstacles.lattice.spacing", "obstacles.lattice.radius", "obstacles.lattice.x",
    "obstacles.lattice.y", "obstacles.lattice.stagger",
    "wall.0.point", "wall.0.normal",
    "terrain.patch.0.x", "terrain.patch.0.y", "terrain.patch.0.ct", "terrain.patch.0.cn",
    "terrain.patch.0.mu_t", "terrain.patch.0.mu_n", "terrain.patch.0.smoothing_velocity",
    "terrain.patch.0.model", "terrain.patch.0.shape",
]

#: Pairs for the [x, y] / [min, max] keys.
PAIRS = [[NAN, 0.0], [0.0, INF], [-INF, INF], [1e308, 1e308], [-1e308, 1e308], [1e-300, 1e-300], [0.0, 0.0]]


def _check_accepted(scenario):
    """An accepted scenario runs (short) to finite numbers, or refuses with
    an ordinary error; it never gives NaN."""
    kind, cut = call(short, scenario)
    if kind != "ok":
        return
    kind, result = call(snake_rs.run, cut)
    if kind == "ok":
        assert np.isfinite(result.to_numpy()).all()
        if result.has_metrics:
            for k, v in result.metrics.to_dict().items():
                assert not isinstance(v, float) or math.isfinite(v), (k, v)


@pytest.mark.parametrize("key", NESTED_KEYS)
def test_every_world_key_with_adversarial_values(key):
    base = Scenario.from_str(WORLD_TOML)
    for value in ADVERSARIAL + PAIRS:
        kind, result = call(base.with_overrides, {key: value})
        if kind == "error":
            if isinstance(result, snake_rs.ScenarioError):
                # The key, or its entry (a start inside an obstacle names
                # the obstacle by its centre).
                entry = key.rsplit(".", 1)[0]
                assert entry in str(result), f"{key} = {value!r}: {result}"
            continue
        _check_accepted(result)


@pytest.mark.parametrize(
    "key, value, rule",
    [
        ("contact.damping", 1e300, "at most 1000"),
        ("contact.friction", 1e6, "at most 10"),
        ("friction.mu_n", 1e6, "at most 10"),
        ("terrain.patch.0.mu_t", 1e300, "at most 10"),
        ("actuator.time_constant", 1e-300, "1e-4"),
        ("actuator.time_constant", 1e-8, "1e-4"),
        ("obstacles.lattice.spacing", 1e-300, "at most"),
    ],
)
def test_absurd_but_finite_values_fail_fast_by_name(key, value, rule):
    """Values that would only crawl (a 1e-300 s torque lag spends the step
    budget over hours) or diverge (1e300 contact damping) are refused by
    name, before anything runs."""
    base = Scenario.from_str(WORLD_TOML)
    with pytest.raises(snake_rs.ScenarioError) as e:
        base.with_overrides({key: value})
    assert key in str(e.value) and rule in str(e.value), str(e.value)


def test_with_world_entries_with_adversarial_values():
    paper = Scenario.paper().with_overrides({"robot.radius": 0.03})
    entries = []
    for v in ADVERSARIAL + PAIRS:
        entries += [
            {"obstacles": [{"center": v, "radius": 0.05}]},
            {"obstacles": [{"center": (0.8, 0.5), "radius": v}]},
            {"obstacles": {"spacing": v, "radius": 0.05, "x": (-1.0, 3.0), "y": (0.3, 0.9)}},
            {"obstacles": {"spacing": 0.3, "radius": 0.05, "x": v, "y": (0.3, 0.9)}},
            {"walls": [{"point": v, "normal": (0.0, 1.0)}]},
            {"walls": [{"point": (0.0, -0.12), "normal": v}]},
        ]
    entries += [{"obstacles": v} for v in ADVERSARIAL] + [{"walls": v} for v in ADVERSARIAL]
    for kwargs in entries:
        kind, result = call(paper.with_world, **kwargs)
        if kind == "ok":
            _check_accepted(result)


def test_gym_world_and_actuator_options_with_adversarial_values():
    gym = pytest.importorskip("snake_rs.gym")
    options = []
    for v in ADVERSARIAL + PAIRS:
        options += [
            {"obstacles": [{"center": v, "radius": 0.05}]},
            {"walls": [{"point": (0.0, -0.12), "normal": v}]},
            {"actuator": {"actuator.time_constant": v}},
            {"actuator": {"actuator.stall_torque": v}},
            {"joint_limit_deg": v},
            {"overrides": {"contact.damping": v}},
        ]
    options += [{"actuator": {"actuator.time_constant": 1e-300}}, {"joint_limit_deg": 1e300}]
    for kwargs in options:
        kind, env = call(gym.SnakeEnv, **kwargs)
        if kind == "error":
            continue
        kind, reset = call(env.reset, seed=0)
        if kind != "ok":
            continue
        assert np.isfinite(reset[0]).all()
        for _ in range(3):
            kind, out = call(env.step, env.action_space.sample())
            if kind != "ok":
                break
            assert np.isfinite(out[0]).all() and math.isfinite(out[1])
