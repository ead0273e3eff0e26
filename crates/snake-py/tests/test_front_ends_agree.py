"""Every front end gives the same numbers for the same scenario.

For the shipped scenarios (paper, path following that stops at the end of
its course, a walled corridor, a peg lattice, a slope with ILOS-style
guidance, patchy ground) and one with the actuator stage and joint stops,
the metrics (every field) and the sampled trajectory are compared across
`snake-cli run` (CSV and summary), `snake-cli run --summary-only`,
`snake-cli sweep` of a one-case sweep (its summary row and its `--keep`
trajectory), `snake_rs.run`, `Simulator.record`, `Sweep.run`,
`Sweep.from_toml(...).run`, `run_many`, `evaluate_many` and the objective
values of `optimize`. Numbers that cross as text are the shortest
round-trip form, so they are compared exactly; the CLI's summary prints
fixed decimals, compared at its precision.

`Simulator.apply_scenario` is checked against a fresh simulator of the
changed scenario for every kind of change, and the Gym env core's episode
against a `Simulator` driven with the same held torques.

A failure here is a front end that disagrees with the others: the
numbers on both sides are printed.
"""

import math
import re
import subprocess
from pathlib import Path

import numpy as np
import pytest

import snake_rs

REPO = Path(__file__).resolve().parents[3]
CONFIGS = REPO / "configs"

# The actuator stage and joint stops (no shipped config has both): the
# paper robot with a motor envelope, a power limit, a torque lag below
# kd/kp and stops the gait's 30° joint swing reaches.
ACTUATED = {
    "actuator.stall_torque": 0.4,
    "actuator.no_load_speed": 6.0,
    "actuator.max_power": 0.5,
    "actuator.time_constant": 0.004,
    "joints.max_angle_deg": 25.0,
    "simulation.duration": 20.0,
}

# (id, file, overrides): shortened where the whole run is long, but every
# run still has whole gait periods in its window.
CASES = [
    ("paper", "paper.toml", {"simulation.duration": 20.0}),
    ("los_course", "los_course.toml", {}),
    ("corridor", "corridor.toml", {"simulation.duration": 15.0}),
    ("peg_lattice", "peg_lattice.toml", {"simulation.duration": 15.0}),
    ("hill_traverse", "hill_traverse.toml", {"simulation.duration": 25.0}),
    ("hill_ilos", "hill_traverse.toml", {"simulation.duration": 25.0, "guidance.kind": "integral_path"}),
    ("patchy_ground", "patchy_ground.toml", {}),
    ("actuated", "paper.toml", ACTUATED),
]


def _metric_values(m: snake_rs.Metrics) -> dict:
    """The sweep table's metric columns of `m` (None where empty)."""
    return {
        "mean_forward_velocity": m.mean_forward_velocity,
        "distance": m.distance,
        "displacement_x": m.displacement_x,
        "final_heading": m.final_heading,
        "max_abs_py": m.max_abs_py,
        "rms_tracking_error_max": float(np.max(m.rms_tracking_error)),
        "mean_power": m.mean_power,
        "mean_absolute_power": m.mean_absolute_power,
        "energy": m.energy,
        "cost_of_transport": m.cost_of_transport,
        "rms_torque": m.rms_torque,
        "peak_torque": m.peak_torque,
        "cross_track_error_rms": m.cross_track_error_rms,
        "cross_track_error_final": m.cross_track_error_final,
        "contact_impulse": m.contact_impulse,
        "contact_time_fraction": m.contact_time_fraction,
        "max_penetration": m.max_penetration,
        "work_against_gravity": m.work_against_gravity,
        "peak_torque_run": m.peak_torque_run,
        "peak_power_run": m.peak_power_run,
        "max_joint_angle_run": m.max_joint_angle_run,
        "time_at_torque_limit": m.time_at_torque_limit,
        "stop_loss": m.stop_loss,
        "window_start": m.window_start,
        "window_end": m.window_end,
        "window_periods": m.window_periods,
    }


class _Zero:
    """A stand-in Metrics with every field 0, to list the names."""

    rms_tracking_error = [0.0]

    def __getattr__(self, name):
        return 0.0


_ZERO = _Zero()


def _cell(text: str):
    return None if text == "" else float(text)


def _row_metrics(header: list, row: list) -> dict:
    """The metric columns of a sweep-table row, as numbers (None where empty)."""
    cells = dict(zip(header, row))
    assert cells["status"] == "ok", f"case failed: {cells.get('message')}"
    # The optimiser's history has no window columns (every evaluation is
    # over the same scheduled window); every other table has them all.
    names = [n for n in _metric_values_names() if n in cells or not n.startswith("window_")]
    return {name: _cell(cells[name]) for name in names}


def _metric_values_names() -> list:
    """The names `_metric_values` gives, in its order."""
    return list(_metric_values(_ZERO).keys())


def _assert_same(where: str, expected: dict, got: dict) -> None:
    diff = {k: (expected[k], got.get(k)) for k in got if expected[k] != got[k]}
    assert len(got) >= len(expected) - 3, f"{where} lacks metrics: {sorted(set(expected) - set(got))}"
    assert not diff, f"{where} disagrees with snake_rs.run on {diff}"


def _scenario(file: str, overrides: dict) -> snake_rs.Scenario:
    return snake_rs.Scenario.from_toml(CONFIGS / file).with_overrides(overrides)


def _sets(overrides: dict) -> list:
    out = []
    for k, v in overrides.items():
        out += ["--set", f"{k}={v!r}" if isinstance(v, str) else f"{k}={v}"]
    return [s.replace("'", '"') for s in out]


def _toml_value(v) -> str:
    return f'"{v}"' if isinstance(v, str) else repr(v)


def _cli(cli: Path, *args: str) -> subprocess.CompletedProcess:
    done = subprocess.run([str(cli), *args], capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, f"snake-cli {' '.join(args)} failed: {done.stderr}"
    return done


# The numbers of the CLI's run summary, keyed as `_metric_values`.
_SUMMARY = [
    (r"over [^(]*\((-?[\d.]+)-(-?[\d.]+) s\): (-?[\d.]+) m/s",
     ["window_start", "window_end", "mean_forward_velocity"], [3, 3, 6]),
    (r"distance (-?[\d.]+) m \(x: (-?[\d.]+) m\), final heading (-?[\d.]+) rad, max \|py\| (-?[\d.]+) m, "
     r"worst RMS joint tracking error (-?[\d.]+) rad",
     ["distance", "displacement_x", "final_heading", "max_abs_py", "rms_tracking_error_max"], [6] * 5),
    (r"mean power (-?[\d.]+) W \(absolute (-?[\d.]+) W\), energy (-?[\d.]+) J, cost of transport (-?[\d.]+), "
     r"RMS torque (-?[\d.]+) N·m, peak torque (-?[\d.]+) N·m",
     ["mean_power", "mean_absolute_power", "energy", "cost_of_transport", "rms_torque", "peak_torque"], [6] * 6),
    (r"cross-track error: RMS (-?[\d.]+) m over the window, final (-?[\d.]+) m",
     ["cross_track_error_rms", "cross_track_error_final"], [6, 6]),
    (r"contact impulse (-?[\d.]+) N·s, in contact (-?[\d.]+) % of the window, max penetration (\S+) m, "
     r"work against gravity (-?[\d.]+) J",
     ["contact_impulse", "contact_time_fraction", "max_penetration", "work_against_gravity"], [6, 1, None, 6]),
]


def _check_summary(where: str, summary: str, result: snake_rs.Result) -> None:
    """The CLI's summary text against `result` at the summary's precision."""
    m = _metric_values(result.metrics)
    for pattern, names, decimals in _SUMMARY:
        found = re.search(pattern, summary)
        optional = names[0] in ("cross_track_error_rms", "contact_impulse")
        if optional and m[names[0]] is None:
            assert not found, f"{where} prints {names[0]} the run does not have:\n{summary}"
            continue
        assert found, f"{where}: no {names} in the summary:\n{summary}"
        for name, digits, text in zip(names, decimals, found.groups()):
            value = m[name]
            if name == "contact_time_fraction":
                value *= 100.0
            if digits is None:
                assert math.isclose(float(text), value, rel_tol=1e-3, abs_tol=1e-300), (where, name, text, value)
            else:
                assert text == f"{value:.{digits}f}", f"{where}: {name} printed {text}, run gives {value}"
    final = re.search(r"final CM: px = (-?[\d.]+) m, py = (-?[\d.]+) m", summary)
    assert final, summary
    assert final.groups() == (f"{result['px'][-1]:.6f}", f"{result['py'][-1]:.6f}"), (where, final.groups())
    steps = re.search(r"steps: (\d+) accepted, (\d+) rejected; RHS evaluations: (\d+)", summary)
    s = result.stats
    assert steps and tuple(map(int, steps.groups())) == (
        s.accepted_steps, s.rejected_steps, s.rhs_evaluations), (where, steps and steps.groups())


@pytest.fixture(scope="module", params=CASES, ids=[c[0] for c in CASES])
def case(request):
    """(name, file, overrides, scenario, result of snake_rs.run)."""
    name, file, overrides = request.param
    scenario = _scenario(file, overrides)
    return name, file, overrides, scenario, snake_rs.run(scenario)


def test_the_run_has_metrics_and_a_finite_table(case):
    name, _, _, _, result = case
    assert result.has_metrics, name
    assert np.isfinite(result.to_numpy()).all()
    for k, v in _metric_values(result.metrics).items():
        assert v is None or math.isfinite(v), (name, k, v)
    # Joint stops: the table ends with their torques, as the CLI's CSV does.
    stops = result.scenario["joints.max_angle_deg"] is not None
    assert ("stop_torque" in result.keys()) == stops
    if stops:
        assert result["stop_torque"].shape == (len(result), result.links - 1)
        assert result.columns[-1] == f"stop_torque_{result.links - 1}"
        assert np.abs(result["stop_torque"]).max() > 0.0  # the 25° stops are reached


def test_cli_run_csv_and_summary(case, cli, tmp_path):
    name, file, overrides, _, result = case
    out = tmp_path / "cli.csv"
    done = _cli(cli, "run", str(CONFIGS / file), "-o", str(out), *_sets(overrides))
    assert out.read_bytes() == result.to_csv().encode(), f"{name}: the CLI's CSV differs from run()'s"
    _check_summary(f"{name}: snake-cli run", done.stderr, result)


def test_cli_summary_only_is_the_same_summary(case, cli, tmp_path):
    name, file, overrides, _, result = case
    full = _cli(cli, "run", str(CONFIGS / file), "-o", str(tmp_path / "x.csv"), *_sets(overrides)).stderr
    only = _cli(cli, "run", str(CONFIGS / file), "--summary-only", *_sets(overrides)).stderr
    _check_summary(f"{name}: snake-cli run --summary-only", only, result)

    def body(text: str) -> list:
        # Lines after the first two (destination, wall time) are numbers only.
        return text.splitlines()[2:]

    assert body(only) == body(full), f"{name}: --summary-only differs from the CSV run"


def _one_case_sweep(tmp_path: Path, file: str, overrides: dict, key: str, value) -> Path:
    lines = [f'base = "{CONFIGS / file}"', ""]
    if overrides:
        lines.append("[set]")
        lines += [f"{k} = {_toml_value(v)}" for k, v in overrides.items()]
        lines.append("")
    lines += ["[[parameter]]", f'key = "{key}"', f"values = [{_toml_value(value)}]", ""]
    path = tmp_path / "one.toml"
    path.write_text("\n".join(lines))
    return path


def test_one_case_sweeps_and_batches(case, cli, tmp_path):
    name, file, overrides, scenario, result = case
    expected = _metric_values(result.metrics)
    key = "friction.ct"
    value = scenario[key]
    sweep_file = _one_case_sweep(tmp_path, file, overrides, key, value)
    out = tmp_path / "summary.csv"
    keep = tmp_path / "keep"
    _cli(cli, "sweep", str(sweep_file), "-o", str(out), "--keep", str(keep))
    lines = out.read_text().splitlines()
    header = lines[0].split(",")
    cli_row = next(iter(__import__("csv").reader(lines[1:])))
    _assert_same(f"{name}: snake-cli sweep", expected, _row_metrics(header, cli_row))
    kept = sorted(keep.glob("*.csv"))
    assert len(kept) == 1, kept
    assert kept[0].read_bytes() == result.to_csv().encode(), f"{name}: sweep --keep trajectory differs"

    tables = {
        "Sweep.from_toml(...).run": snake_rs.Sweep.from_toml(sweep_file).run(threads=1),
        "Sweep(...).run": snake_rs.Sweep(scenario, {key: [value]}).run(threads=1),
        "run_many": snake_rs.run_many([scenario], threads=1),
        "evaluate_many": snake_rs.evaluate_many(scenario, [key], np.array([[value]]), threads=1),
    }
    for where, table in tables.items():
        assert len(table) == 1, where
        _assert_same(f"{name}: {where}", expected, _row_metrics(table.header, table.rows[0]))
    # The Python sweep's table is the CLI's, byte for byte.
    assert tables["Sweep.from_toml(...).run"].to_csv() == out.read_text()


def test_optimiser_objectives_are_the_runs_metrics(case):
    name, _, _, scenario, _ = case
    if name not in ("paper", "los_course", "actuated", "corridor"):
        pytest.skip("one optimisation per kind of run is enough")
    key = "gait.amplitude_deg"
    opt = snake_rs.optimize(
        base=scenario,
        parameters={key: (20.0, 40.0)},
        maximize="mean_forward_velocity",
        cmaes={"seed": 3, "population": 4, "max_evaluations": 4},
        threads=1,
    )
    history = opt.history
    assert len(history) == 4
    for row in history.rows:
        cells = dict(zip(history.header, row))
        x = float(cells[key])
        mine = snake_rs.run(scenario, {key: x})
        expected = _metric_values(mine.metrics)
        _assert_same(f"{name}: optimize history at {key} = {x}", expected, _row_metrics(history.header, row))
        assert float(cells["objective"]) == mine.metrics.mean_forward_velocity
    best = opt.best_scenario
    assert best is not None
    assert snake_rs.run(best).metrics.mean_forward_velocity == opt.best_objective


def test_simulator_record_is_the_run(case):
    name, _, _, scenario, result = case
    sim = snake_rs.Simulator(scenario)
    recorded = sim.record(scenario.output_times())
    assert recorded.columns == result.columns
    assert recorded.stopped_at == result.stopped_at, name
    a, b = recorded.to_numpy(), result.to_numpy()
    assert a.shape == b.shape, (name, a.shape, b.shape)
    assert np.array_equal(a, b), f"{name}: Simulator.record's trajectory differs from run()'s"
    assert recorded.stats == result.stats, name
    # The whole-run quantities do not depend on the window.
    rm, mm = recorded.metrics, result.metrics
    for field in ("peak_torque_run", "peak_power_run", "max_joint_angle_run", "max_abs_py"):
        assert getattr(rm, field) == getattr(mm, field), (name, field, getattr(rm, field), getattr(mm, field))
    # The record's window is [0, the last sample].
    assert rm.window_start == 0.0
    assert rm.window_end == result["t"][-1]


# --- apply_scenario after a change vs a fresh simulator of the changed scenario

BASE = ("paper.toml", {"simulation.duration": 6.0, "gait.applied_to": "joints", "robot.radius": 0.03})
# A base with ILOS (its integral state is part of the state's layout).
BASE_ILOS = {"guidance.kind": "integral_path", "guidance.waypoints": [[0.0, 0.0], [3.0, 0.2]]}

CHANGES = {
    "friction": {"friction.cn": 6.0},
    "friction_model": {"friction.model": "viscous_coulomb", "friction.mu_n": 0.4},
    "gravity": {"friction.model": "coulomb", "friction.gravity": 3.71},
    "gait": {"gait.amplitude_deg": 40.0, "gait.angular_frequency": 2.0},
    "gait_ramp": {"gait.ramp_time": 2.0},
    "controller": {"controller.kp": 40.0, "controller.kd": 2.0, "controller.max_torque": 0.4},
    "world_walls": {
        "wall": [{"point": [0.0, -0.12], "normal": [0.0, 1.0]}, {"point": [0.0, 0.12], "normal": [0.0, -1.0]}],
    },
    "world_obstacle": {"obstacle": [{"center": [0.8, 0.18], "radius": 0.05}]},
    "world_lattice": {"obstacles.lattice": {"spacing": 0.3, "radius": 0.05, "x": [-1.0, 3.0], "y": [0.2, 0.8]}},
    "world_slope": {"terrain.slope_deg": 5.0, "terrain.downhill_deg": 90.0},
    "world_patch": {"terrain.patch": [{"shape": "rectangle", "x": [0.2, 0.6], "y": [-5.0, 5.0],
                                       "model": "coulomb", "mu_t": 0.05, "mu_n": 0.2}]},
    "contact": {"wall": [{"point": [0.0, -0.12], "normal": [0.0, 1.0]}],
                "contact.stiffness": 2e4, "contact.friction": 0.2},
    "actuators": {"actuator.stall_torque": 0.3, "actuator.max_power": 0.4, "actuator.no_load_speed": 8.0},
    "joint_stops": {"joints.max_angle_deg": 20.0},
    "guidance_heading": {"guidance.kind": "heading", "guidance.heading_deg": 20.0},
    "guidance_path": {"guidance.kind": "path", "guidance.waypoints": [[0.0, 0.0], [1.0, 0.3], [3.0, 0.3]]},
    "guidance_ilos_gain": {"guidance.integral_gain": 0.5},
    "solver_tolerance": {"solver.rtol": 1e-6, "solver.atol": 1e-9},
    "solver_max_step": {"solver.max_step": 0.002},
    "solver_dynamics": {"solver.dynamics": "banded"},
    "solver_method": {"solver.method": "rodas5p"},
    "solver_method_auto": {"solver.method": "auto"},
    "solver_step_controller": {"solver.step_controller": "integral"},
}


def _with(scenario: snake_rs.Scenario, change: dict) -> snake_rs.Scenario:
    """`scenario` with `change`: dotted keys as overrides, lists of tables
    (`wall`, `obstacle`, `terrain.patch`) appended to its TOML text."""
    tables = {k: v for k, v in change.items()
              if isinstance(v, dict) or (isinstance(v, list) and v and isinstance(v[0], dict))}
    if tables:
        text = scenario.to_toml()
        for name, entries in tables.items():
            if isinstance(entries, dict):
                text += f"\n[{name}]\n" + "".join(f"{k} = {_toml_value(v)}\n" for k, v in entries.items())
                continue
            for entry in entries:
                text += f"\n[[{name}]]\n" + "".join(f"{k} = {_toml_value(v)}\n" for k, v in entry.items())
        scenario = snake_rs.Scenario.from_str(text, scenario.source)
    dotted = {k: v for k, v in change.items() if k not in tables}
    return scenario.with_overrides(dotted) if dotted else scenario


@pytest.mark.parametrize("kind", list(CHANGES))
def test_apply_scenario_at_the_start_is_a_fresh_run(kind):
    file, overrides = BASE
    base = _scenario(file, overrides)
    if kind.startswith("guidance_ilos"):
        base = base.with_overrides(BASE_ILOS)
    changed = _with(base, CHANGES[kind])
    assert changed != base
    times = changed.output_times()
    fresh = snake_rs.Simulator(changed).record(times)
    sim = snake_rs.Simulator(base)
    assert sim.apply_scenario(changed) is True, kind
    applied = sim.record(times)
    assert applied.columns == fresh.columns, kind
    a, b = applied.to_numpy(), fresh.to_numpy()
    assert a.shape == b.shape, kind
    worst = float(np.max(np.abs(a - b))) if a.size else 0.0
    assert np.array_equal(a, b), f"{kind}: apply_scenario then record differs from a fresh run by up to {worst}"
    _assert_same(f"{kind}: apply_scenario", _metric_values(fresh.metrics), _metric_values(applied.metrics))
    assert applied.stats == fresh.stats, kind
    # And the simulator reports the changed scenario.
    assert sim.scenario == changed


@pytest.mark.parametrize(
    "change",
    [{"actuator.time_constant": 0.004}, BASE_ILOS, {"robot.links": 6}, {"robot.mass": 2.0}],
    ids=["torque_lag", "ilos", "links", "mass"],
)
def test_apply_scenario_refuses_a_new_layout_or_robot(change):
    """A change of the robot or of the state's layout is refused (False,
    nothing changed), as documented: it needs a new Simulator."""
    file, overrides = BASE
    base = _scenario(file, overrides)
    sim = snake_rs.Simulator(base)
    sim.advance_to(1.0)
    before = sim.state
    assert sim.apply_scenario(base.with_overrides(change)) is False
    assert sim.scenario == base
    assert np.array_equal(sim.state, before)


@pytest.mark.parametrize("kind", ["friction", "gravity", "gait", "controller", "world_walls",
                                  "actuators", "guidance_heading", "solver_tolerance", "solver_method"])
def test_apply_scenario_midway_takes_effect(kind):
    """Midway, the change is in force from then on: the second half differs
    from the unchanged run's, the first half does not (and the CoT of a
    gravity change uses the new g, issue 25)."""
    file, overrides = BASE
    base = _scenario(file, overrides)
    changed = _with(base, CHANGES[kind])
    times = base.output_times()
    half = len(times) // 2
    plain = snake_rs.Simulator(base)
    p1, p2 = plain.record(times[: half + 1]), plain.record(times[half:])
    sim = snake_rs.Simulator(base)
    s1 = sim.record(times[: half + 1])
    assert np.array_equal(s1.to_numpy(), p1.to_numpy())
    assert sim.apply_scenario(changed)
    s2 = sim.record(times[half:])
    cols = [c for c in s2.columns if c in p2.columns]
    differ = any(not np.array_equal(s2[c], p2[c]) for c in cols) or s2.stats != p2.stats
    assert differ, f"{kind}: apply_scenario midway changed nothing"
    if kind == "gravity":
        m = s2.metrics
        moved = math.hypot(s2["px"][-1] - s2["px"][0], s2["py"][-1] - s2["py"][0])
        expected = m.energy / (changed.links * changed["robot.mass"] * 3.71 * moved)
        assert math.isclose(m.cost_of_transport, expected, rel_tol=1e-12)


# --- the Gym env core against a Simulator driven the same way


def test_env_episode_is_the_simulator_with_the_same_torques():
    pytest.importorskip("gymnasium")
    from snake_rs.gym import SnakeEnv

    scenario = _scenario("paper.toml", {})
    env = SnakeEnv(scenario=scenario, action="torque", reset_noise_scale=0.0, max_torque=1.0)
    env.reset(seed=0)
    dt = env.config.control_interval
    rng = np.random.default_rng(7)
    actions = rng.uniform(-1.0, 1.0, size=(25, scenario.links - 1))
    infos = []
    for a in actions:
        _, _, terminated, truncated, info = env.step(a)
        infos.append(info)
        assert not terminated
    # The env's own scenario (the servo's actuator and joint limit filled in).
    ext = env.config.scenario.with_overrides({"controller.kind": "external"})
    sim = snake_rs.Simulator(ext)
    for k, a in enumerate(actions, start=1):
        sim.set_joint_torques(a * 1.0)
        sim.advance_to(k * dt)
        px, py = sim.position
        assert (infos[k - 1]["x_position"], infos[k - 1]["y_position"]) == (px, py), (
            f"after {k} intervals the env's CM {infos[k - 1]['x_position'], infos[k - 1]['y_position']} "
            f"is not the Simulator's {(px, py)}"
        )


# --- a metrics window of K periods, given each front end's way


@pytest.mark.parametrize("name", ["paper", "los_course", "actuated"])
def test_periods_given_every_way_give_one_window(name, cli, tmp_path):
    """`metrics.periods` in the scenario, a sweep's `periods` (Python) and
    `snake-cli sweep --periods` are one window, one set of numbers."""
    _, file, overrides = next(c for c in CASES if c[0] == name)
    scenario = _scenario(file, overrides)
    k = 3
    expected = _metric_values(snake_rs.run(scenario, {"metrics.periods": k}).metrics)
    assert expected["window_periods"] == k
    key, value = "friction.ct", scenario["friction.ct"]
    by_sweep = snake_rs.Sweep(scenario, {key: [value]}, periods=k).run(threads=1)
    _assert_same(f"{name}: Sweep(periods={k})", expected, _row_metrics(by_sweep.header, by_sweep.rows[0]))
    by_key = snake_rs.Sweep(scenario, {key: [value]}, fixed={"metrics.periods": k}).run(threads=1)
    _assert_same(f"{name}: Sweep(fixed metrics.periods)", expected, _row_metrics(by_key.header, by_key.rows[0]))
    sweep_file = _one_case_sweep(tmp_path, file, overrides, key, value)
    out = tmp_path / "k.csv"
    _cli(cli, "sweep", str(sweep_file), "-o", str(out), "--periods", str(k))
    lines = out.read_text().splitlines()
    row = next(iter(__import__("csv").reader(lines[1:])))
    _assert_same(f"{name}: snake-cli sweep --periods {k}", expected, _row_metrics(lines[0].split(","), row))
    points = snake_rs.evaluate_many(scenario, [key], np.array([[value]]), overrides={"metrics.periods": k})
    _assert_same(f"{name}: evaluate_many(overrides)", expected, _row_metrics(points.header, points.rows[0]))


def test_torque_fn_through_run_and_simulator_agree():
    """A Python PD law through `run(torque_fn=)` and
    `Simulator(torque_fn=).record` is one trajectory, one solver history and
    one set of whole-run metrics."""
    scenario = _scenario("paper.toml", {"simulation.duration": 4.0, "controller.kind": "external"})
    n, kp, kd = scenario.links, 100.0, 1.0
    gait = snake_rs.Simulator(scenario)  # only for the gait's references

    def law(t, state):
        phi_ref, _ = gait.joint_references(t)
        theta, rate = state[:n], state[n + 2: 2 * n + 2]
        return kp * (phi_ref - (theta[:-1] - theta[1:])) - kd * (rate[:-1] - rate[1:])

    by_run = snake_rs.run(scenario, torque_fn=law)
    rec = snake_rs.Simulator(scenario, torque_fn=law).record(scenario.output_times())
    assert np.array_equal(by_run.to_numpy(), rec.to_numpy())
    assert by_run.stats == rec.stats
    for field in ("peak_torque_run", "peak_power_run", "max_joint_angle_run", "max_abs_py"):
        assert getattr(by_run.metrics, field) == getattr(rec.metrics, field), field


#: The metrics averaged or integrated over the window (the rest are of the
#: whole run: distance, displacement, the *_run extremes, max |py|,
#: time at the torque limit, max penetration, final values).
WINDOW_METRICS = [
    "mean_forward_velocity", "mean_power", "mean_absolute_power", "energy", "cost_of_transport",
    "rms_torque", "peak_torque", "cross_track_error_rms", "contact_impulse", "contact_time_fraction",
    "work_against_gravity", "stop_loss",
]


@pytest.mark.parametrize("name", ["paper", "corridor", "actuated", "los_course"])
def test_window_metrics_by_record_equal_the_runs(name):
    """`Simulator.advance_to(t_a)` then `record` over the run's own window
    [t_a, t_b] gives the run's window metrics: one definition of every
    metric (the CoT from the window's own end points, ...), reached on
    another step sequence, so equal to the tolerance (rtol 1e-8 here),
    not bit for bit."""
    _, file, overrides = next(c for c in CASES if c[0] == name)
    scenario = _scenario(file, {**overrides, "solver.rtol": 1e-8, "solver.atol": 1e-10})
    m = snake_rs.run(scenario).metrics
    sim = snake_rs.Simulator(scenario)
    sim.advance_to(m.window_start)
    rec = sim.record(np.linspace(m.window_start, m.window_end, 40)).metrics
    assert (rec.window_start, rec.window_end) == (m.window_start, m.window_end)
    for k in WINDOW_METRICS:
        a, b = getattr(m, k), getattr(rec, k)
        assert (a is None) == (b is None), (k, a, b)
        if a is not None:
            assert math.isclose(a, b, rel_tol=1e-4, abs_tol=1e-9), f"{name}: {k} {a} (run) vs {b} (record)"
    assert np.allclose(m.rms_tracking_error, rec.rms_tracking_error, rtol=1e-4, atol=1e-9)
