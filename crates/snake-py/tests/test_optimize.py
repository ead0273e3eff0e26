"""snake_rs.evaluate_many and snake_rs.optimize: the study engine's point
evaluation and CMA-ES optimisation from Python, checked against
snake_rs.run (point by point), the CLI (`snake-cli optimize`, byte for
byte) and the thread count; and the pycma example's loop."""

import importlib.util
import math
import subprocess
import sys

import numpy as np
import pytest

import snake_rs

KEYS = ["gait.amplitude_deg", "gait.phase_shift_deg"]
# Scalar metrics of the summary, and how they read from snake_rs.Metrics.
METRICS = [
    "mean_forward_velocity",
    "distance",
    "displacement_x",
    "final_heading",
    "max_abs_py",
    "mean_power",
    "mean_absolute_power",
    "energy",
    "cost_of_transport",
    "rms_torque",
    "peak_torque",
]


@pytest.fixture(scope="module")
def short():
    """The paper's scenario shortened to 8 s (a 2-period metrics window)."""
    return snake_rs.Scenario.paper().with_overrides({"simulation.duration": 8.0})


POINTS = np.array([[30.0, 60.0], [45.0, 40.0], [12.5, 100.0], [70.0, 25.0]])


def test_evaluate_many_equals_run_point_by_point(short):
    table = snake_rs.evaluate_many(short, KEYS, POINTS)
    assert len(table) == len(POINTS)
    assert list(table["case"]) == list(range(len(POINTS)))
    assert list(table["status"]) == ["ok"] * len(POINTS)
    np.testing.assert_array_equal(table["gait.amplitude_deg"], POINTS[:, 0])
    np.testing.assert_array_equal(table["gait.phase_shift_deg"], POINTS[:, 1])
    for i, (alpha, beta) in enumerate(POINTS):
        m = snake_rs.run(short, {KEYS[0]: alpha, KEYS[1]: beta}).metrics
        for name in METRICS:
            assert table[name][i] == getattr(m, name), (i, name)
        assert table["rms_tracking_error_max"][i] == max(m.rms_tracking_error)
        for j, e in enumerate(m.rms_tracking_error):
            assert table[f"rms_tracking_error_{j + 1}"][i] == e
        assert table["window_start"][i] == m.window_start
        assert table["window_periods"][i] == m.window_periods
    # Different gaits really give different speeds (the rows are not copies).
    assert len(set(table["mean_forward_velocity"].tolist())) == len(POINTS)


def test_evaluate_many_keeps_the_order_of_x(short):
    forward = snake_rs.evaluate_many(short, KEYS, POINTS)
    order = [2, 0, 3, 1]
    permuted = snake_rs.evaluate_many(short, KEYS, POINTS[order])
    for name in METRICS + ["gait.amplitude_deg"]:
        np.testing.assert_array_equal(permuted[name], forward[name][order])


def test_evaluate_many_does_not_depend_on_the_thread_count(short):
    x = np.array([[20.0 + 5 * i, 30.0 + 7 * i] for i in range(6)])
    one = snake_rs.evaluate_many(short, KEYS, x, threads=1)
    two = snake_rs.evaluate_many(short, KEYS, x, threads=2)
    assert one.rows == two.rows
    assert one.to_csv() == two.to_csv()


def test_evaluate_many_table_is_a_sweep_table(short):
    # The same points as a zipped sweep give the same CSV bytes.
    table = snake_rs.evaluate_many(short, KEYS, POINTS)
    sweep = snake_rs.Sweep(
        short, {KEYS[0]: POINTS[:, 0].tolist(), KEYS[1]: POINTS[:, 1].tolist()}, design="zip"
    ).run(threads=2)
    assert table.to_csv() == sweep.to_csv()


def test_evaluate_many_overrides_and_paths(short, paper_toml):
    a = snake_rs.evaluate_many(paper_toml, KEYS, POINTS[:2], overrides={"simulation.duration": 8.0})
    b = snake_rs.evaluate_many(short, KEYS, POINTS[:2])
    assert a.rows == b.rows
    # Any array-like of numbers, integers included.
    c = snake_rs.evaluate_many(short, KEYS, [[30, 60], [45, 40]])
    assert c.rows == b.rows
    # The keyword names.
    d = snake_rs.evaluate_many(scenario=short, keys=KEYS, X=POINTS[:2], threads=1)
    assert d.rows == b.rows


def test_evaluate_many_integer_key(short):
    t = snake_rs.evaluate_many(short, ["robot.links", "gait.amplitude_deg"], [[4.0, 30.0], [6, 30.0]])
    assert t["robot.links"].dtype == np.int64
    assert list(t["robot.links"]) == [4, 6]
    assert list(t["status"]) == ["ok", "ok"]
    # Per-joint columns for the point with the most joints; masked for fewer.
    assert "rms_tracking_error_5" in t.header
    assert t["rms_tracking_error_5"].mask.tolist() == [True, False]


def test_evaluate_many_reports_an_invalid_point_in_its_row(short):
    t = snake_rs.evaluate_many(short, ["robot.links", "robot.mass"], [[5, 1.0], [5.5, 1.0], [5, -1.0]])
    assert list(t["status"]) == ["ok", "failed", "failed"]
    speed = t["mean_forward_velocity"]
    assert isinstance(speed, np.ma.MaskedArray)
    assert speed.mask.tolist() == [False, True, True]
    assert not np.isnan(speed.data).any()
    messages = dict(t.failed)
    assert "robot.links" in messages[1] and "whole" in messages[1]
    assert "robot.mass" in messages[2]
    pytest.importorskip("pandas")
    frame = t.to_pandas()
    assert frame["mean_forward_velocity"].isna().tolist() == [False, True, True]


@pytest.mark.parametrize(
    "keys, x, error, words",
    [
        (KEYS, np.array([30.0, 60.0]), ValueError, ["shape (2)", "N × 2"]),
        (KEYS, np.ones((3, 3)), ValueError, ["shape (3, 3)", "N × 2", "gait.amplitude_deg"]),
        (KEYS, np.ones((0, 2)), ValueError, ["no rows"]),
        (KEYS, [[30.0, float("nan")]], ValueError, ["X[0, 1]", "gait.phase_shift_deg", "finite"]),
        (KEYS, [[30.0, 60.0], [float("inf"), 1.0]], ValueError, ["X[1, 0]", "finite"]),
        (KEYS, [["a", "b"]], ValueError, ["array of numbers"]),
        (["gait.amplitud_deg"], [[1.0]], snake_rs.ScenarioError, ["gait.amplitud_deg", "gait.amplitude_deg"]),
        (["gait.kind"], [[1.0]], snake_rs.ScenarioError, ["gait.kind", "text"]),
        ([KEYS[0], KEYS[0]], [[1.0, 2.0]], snake_rs.ScenarioError, ["twice"]),
        ([], np.ones((1, 0)), snake_rs.ScenarioError, ["no keys"]),
        ("gait.amplitude_deg", [[1.0]], TypeError, ["not a str"]),
        ([3], [[1.0]], TypeError, ["section.key"]),
    ],
)
def test_evaluate_many_bad_input_raises_before_running(short, keys, x, error, words):
    with pytest.raises(error) as info:
        snake_rs.evaluate_many(short, keys, x)
    message = str(info.value)
    for w in words:
        assert w in message, (w, message)


def test_evaluate_many_threads_zero(short):
    with pytest.raises(ValueError, match="threads"):
        snake_rs.evaluate_many(short, KEYS, POINTS, threads=0)


# ------------------------------------------------------------ optimize

OPT_TOML = """\
base = "{base}"
maximize = "mean_forward_velocity"
constraints = ["peak_torque <= 0.8"]

[set]
simulation.duration = 8.0

[[parameter]]
key = "gait.amplitude_deg"
min = 10.0
max = 60.0

[[parameter]]
key = "gait.phase_shift_deg"
min = 20.0
max = 100.0

[cmaes]
seed = 7
population = 5
max_evaluations = 20
"""


@pytest.fixture()
def opt_file(tmp_path, paper_toml):
    path = tmp_path / "opt.toml"
    path.write_text(OPT_TOML.format(base=paper_toml.as_posix()))
    return path


def keyword_form(paper_toml, **extra):
    return dict(
        base=paper_toml,
        parameters={"gait.amplitude_deg": (10.0, 60.0), "gait.phase_shift_deg": (20, 100)},
        maximize="mean_forward_velocity",
        constraints=["peak_torque <= 0.8"],
        set={"simulation.duration": 8.0},
        cmaes={"seed": 7, "population": 5, "max_evaluations": 20},
        **extra,
    )


def test_optimize_equals_the_cli(cli, opt_file, tmp_path):
    history = tmp_path / "history.csv"
    best = tmp_path / "best.toml"
    done = subprocess.run(
        [str(cli), "optimize", str(opt_file), "-o", str(history), "--best", str(best)],
        capture_output=True, text=True, timeout=600,
    )
    assert done.returncode == 0, done.stderr
    result = snake_rs.optimize(str(opt_file))
    assert result.history.to_csv() == history.read_text()
    assert result.best_toml == best.read_text()
    out = tmp_path / "py.csv"
    result.history.to_csv(out)
    assert out.read_bytes() == history.read_bytes()


def test_optimize_result(opt_file):
    result = snake_rs.optimize(opt_file, threads=2)
    h = result.history
    assert len(h) == result.evaluations >= 20
    assert result.generations == int(h["generation"].max())
    assert result.keys == KEYS
    assert h["generation"].dtype == np.int64
    assert list(h["evaluation"]) == list(range(1, len(h) + 1))
    # Bounds hold for every evaluated point.
    assert ((h["gait.amplitude_deg"] >= 10) & (h["gait.amplitude_deg"] <= 60)).all()
    assert ((h["gait.phase_shift_deg"] >= 20) & (h["gait.phase_shift_deg"] <= 100)).all()
    # The best is the fastest feasible evaluation of the history.
    ok = (h["feasible"] == "true")
    speeds = np.ma.asarray(h["mean_forward_velocity"])
    torque = np.ma.asarray(h["peak_torque"])
    np.testing.assert_array_equal(ok, torque <= 0.8)
    assert 0 < ok.sum() < len(h)  # the constraint is active
    assert speeds.max() > speeds[ok].max()  # a faster gait was rejected
    assert result.best_feasible
    assert result.best_objective == speeds[ok].max()
    assert result.best_metrics["mean_forward_velocity"] == result.best_objective
    assert result.best_metrics["peak_torque"] <= 0.8
    i = int(np.flatnonzero(ok & (speeds == speeds[ok].max()))[0])
    assert result.best_parameters == {k: h[k][i] for k in KEYS}
    np.testing.assert_array_equal(result.best_x, [h[k][i] for k in KEYS])
    assert h["best_so_far"][-1] == result.best_objective
    # The best scenario re-run reproduces the best's metrics exactly.
    assert result.best_scenario[KEYS[0]] == result.best_parameters[KEYS[0]]
    m = snake_rs.run(result.best_scenario).metrics
    for name in METRICS:
        assert result.best_metrics[name] == getattr(m, name), name
    assert "maximize mean_forward_velocity" in repr(result)


def test_optimize_keywords_equal_the_file(opt_file, paper_toml):
    from_file = snake_rs.optimize(opt_file)
    from_keywords = snake_rs.optimize(**keyword_form(paper_toml))
    assert from_keywords.history.rows == from_file.history.rows
    # A Scenario as the base, and the list-of-tables form of parameters.
    kw = keyword_form(snake_rs.Scenario.from_toml(paper_toml))
    kw["parameters"] = [
        {"key": "gait.amplitude_deg", "min": 10.0, "max": 60.0},
        {"key": "gait.phase_shift_deg", "min": 20.0, "max": 100.0},
    ]
    assert snake_rs.optimize(**kw).history.rows == from_file.history.rows


def test_optimize_same_seed_same_result_whatever_the_threads(paper_toml):
    one = snake_rs.optimize(**keyword_form(paper_toml, threads=1))
    two = snake_rs.optimize(**keyword_form(paper_toml, threads=2))
    assert one.history.rows == two.history.rows
    kw = keyword_form(paper_toml)
    kw["cmaes"] = dict(kw["cmaes"], seed=8)
    other = snake_rs.optimize(**kw)
    assert other.history.rows != one.history.rows


def test_optimize_progress_callback(paper_toml):
    seen = []
    result = snake_rs.optimize(**keyword_form(paper_toml, progress=seen.append))
    assert [g["generation"] for g in seen] == list(range(1, result.generations + 1))
    assert seen[-1]["evaluations"] == result.evaluations
    assert seen[-1]["best_objective"] == result.best_objective
    assert seen[-1]["best_parameters"] == result.best_parameters
    assert all(len(g["objectives"]) == 5 and g["sigma"] > 0 for g in seen)
    # Once a feasible gait is found the best stays feasible and never gets
    # slower (the ranking rule); the constraint rejects some candidates.
    feasible = [g["best_feasible"] for g in seen]
    assert feasible == sorted(feasible) and feasible[-1]
    best = [g["best_objective"] for g in seen if g["best_feasible"]]
    assert best == sorted(best)
    h = result.history
    assert "false" in set(h["feasible"]) and "true" in set(h["feasible"])


def test_optimize_progress_exception_stops_it(paper_toml):
    calls = []

    def stop(info):
        calls.append(info["generation"])
        raise RuntimeError("enough")

    with pytest.raises(RuntimeError, match="enough"):
        snake_rs.optimize(**keyword_form(paper_toml, progress=stop))
    assert calls == [1]


@pytest.mark.parametrize(
    "change, words",
    [
        ({"parameters": {"gait.amplitude_deg": (60.0, 10.0)}}, ["min", "max", "gait.amplitude_deg"]),
        ({"parameters": {"gait.kind": (0.0, 1.0)}}, ["gait.kind"]),
        ({"parameters": {"gait.amplitud_deg": (0.0, 1.0)}}, ["gait.amplitud_deg"]),
        ({"maximize": "speed"}, ["unknown metric", "speed"]),
        ({"constraints": ["peak_torque < 2"]}, ["constraints[0]", "<="]),
        ({"cmaes": {"population": 1}}, ["population", "2"]),
        ({"set": {"simulation.duration": -1.0}}, ["simulation.duration"]),
    ],
)
def test_optimize_bad_settings(paper_toml, change, words):
    kw = keyword_form(paper_toml)
    kw.update(change)
    with pytest.raises(snake_rs.ScenarioError) as info:
        snake_rs.optimize(**kw)
    for w in words:
        assert w in str(info.value), (w, str(info.value))


def test_optimize_bad_calls(opt_file, paper_toml, tmp_path):
    with pytest.raises(TypeError, match="not both"):
        snake_rs.optimize(opt_file, base=paper_toml)
    with pytest.raises(TypeError, match="base="):
        snake_rs.optimize()
    with pytest.raises(TypeError, match="callable"):
        snake_rs.optimize(opt_file, progress=3)
    bad = tmp_path / "bad.toml"
    bad.write_text(OPT_TOML.format(base=paper_toml.as_posix()).replace("population = 5", "population = 1"))
    with pytest.raises(snake_rs.ScenarioError, match="bad.toml"):
        snake_rs.optimize(bad)


# ------------------------------------------------- the pycma example


def load_example(repo):
    pytest.importorskip("cma")
    spec = importlib.util.spec_from_file_location("optimize_with_pycma", repo / "examples" / "optimize_with_pycma.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_pycma_loop_improves_over_the_start(repo, short):
    example = load_example(repo)
    params = example.box(with_omega=False)
    keys = [p[0] for p in params]
    start = [30.0, 60.0]  # the paper's gait
    v_start = example.speeds(short, keys, np.array([start]))[0]
    best_x, best_v, runs, history = example.optimize(
        short, params, start, max_evaluations=30, popsize=6, seed=2, verbose=False
    )
    assert runs >= 30
    assert history == sorted(history)
    assert best_v > v_start * 1.05, (best_v, v_start)
    # The reported best is what evaluate_many gives at its values.
    assert example.speeds(short, keys, np.array([best_x]))[0] == best_v
    for (lo, hi), x in zip([(p[1], p[2]) for p in params], best_x):
        assert lo <= x <= hi


def test_pycma_example_runs(repo, tmp_path):
    pytest.importorskip("cma")
    done = subprocess.run(
        [sys.executable, str(repo / "examples" / "optimize_with_pycma.py"),
         "--max-evaluations", "12", "--popsize", "6", "--duration", "6"],
        capture_output=True, text=True, timeout=300, cwd=tmp_path,
    )
    assert done.returncode == 0, done.stderr
    assert "best gait: gait.amplitude_deg = " in done.stdout
    assert "13.3 cm/s in the paper" in done.stdout
    speed = float(done.stdout.split("best gait speed over 60 s: ")[1].split()[0])
    assert math.isfinite(speed) and speed > 0


# ------------------------------------------- GIL, Ctrl-C, API surface


def test_evaluate_many_releases_the_gil(short):
    import threading

    ticks = []
    stop = threading.Event()

    def count():
        while not stop.is_set():
            ticks.append(1)
            stop.wait(0.001)

    x = np.column_stack([np.linspace(10, 80, 40), np.full(40, 60.0)])
    t = threading.Thread(target=count)
    t.start()
    try:
        table = snake_rs.evaluate_many(short.with_overrides({"simulation.duration": 30.0}), KEYS, x, threads=1)
    finally:
        stop.set()
        t.join()
    assert len(table) == 40
    # The other thread ran throughout (with the GIL held it would not tick).
    assert len(ticks) > 20, len(ticks)


def interrupt_after(seconds):
    import signal
    import threading

    timer = threading.Timer(seconds, lambda: signal.raise_signal(signal.SIGINT))
    timer.start()
    return timer


def test_ctrl_c_stops_evaluate_many(short):
    import time

    x = np.column_stack([np.linspace(10, 80, 400), np.full(400, 60.0)])
    long = short.with_overrides({"simulation.duration": 600.0})
    started = time.monotonic()
    timer = interrupt_after(0.5)
    try:
        with pytest.raises(KeyboardInterrupt):
            snake_rs.evaluate_many(long, KEYS, x, threads=1)
    finally:
        timer.cancel()
    # 400 runs of 600 s would take minutes; the interrupt stops them at once.
    assert time.monotonic() - started < 10


def test_ctrl_c_stops_optimize(paper_toml):
    import time

    kw = keyword_form(paper_toml, threads=1)
    kw["set"] = {"simulation.duration": 600.0}
    kw["cmaes"] = {"seed": 1, "population": 50, "max_evaluations": 5000}
    started = time.monotonic()
    timer = interrupt_after(0.5)
    try:
        with pytest.raises(KeyboardInterrupt):
            snake_rs.optimize(**kw)
    finally:
        timer.cancel()
    assert time.monotonic() - started < 10


def test_optimisation_names_are_public_documented_and_stubbed():
    import importlib.resources
    import inspect

    stub = importlib.resources.files("snake_rs").joinpath("__init__.pyi").read_text()
    missing = []
    for name in ("evaluate_many", "optimize", "OptimizationResult"):
        assert name in snake_rs.__all__, name
        assert f"def {name}(" in stub or f"class {name}:" in stub, name
        obj = getattr(snake_rs, name)
        if not (obj.__doc__ or "").strip():
            missing.append(name)
        if inspect.isclass(obj):
            for attr, member in vars(obj).items():
                if not attr.startswith("_") and not (getattr(member, "__doc__", None) or "").strip():
                    missing.append(f"{name}.{attr}")
                if not attr.startswith("_"):
                    assert f"def {attr}(" in stub, f"{name}.{attr} not in the stubs"
    assert not missing, missing


def test_optimize_keyword_typos_are_named_plainly(paper_toml):
    kw = keyword_form(paper_toml)
    kw["cmaes"] = {"popsize": 4}
    with pytest.raises(snake_rs.ScenarioError) as info:
        snake_rs.optimize(**kw)
    message = str(info.value)
    assert "unknown key `popsize`" in message and "`population`" in message
    assert "line" not in message  # no reference to text the user did not write


def test_optimize_log_scale_keyword_forms_agree(paper_toml, tmp_path):
    common = dict(
        base=paper_toml,
        maximize="mean_forward_velocity",
        set={"simulation.duration": 6.0},
        cmaes={"seed": 3, "population": 4, "max_evaluations": 12},
    )
    as_mapping = snake_rs.optimize(
        parameters={"friction.cn": {"min": 1.0, "max": 30.0, "scale": "log"}}, **common
    )
    as_list = snake_rs.optimize(
        parameters=[{"key": "friction.cn", "min": 1.0, "max": 30.0, "scale": "log"}], **common
    )
    assert as_mapping.history.rows == as_list.history.rows
    cn = as_mapping.history["friction.cn"]
    assert ((cn >= 1.0) & (cn <= 30.0)).all()
    # The log scale is really applied: the linear box gives other points.
    linear = snake_rs.optimize(parameters={"friction.cn": (1.0, 30.0)}, **common)
    assert not np.array_equal(linear.history["friction.cn"], cn)
    with pytest.raises(snake_rs.ScenarioError, match="log"):
        snake_rs.optimize(parameters={"friction.cn": {"min": 0.0, "max": 30.0, "scale": "log"}}, **common)
