"""snake_rs.Sweep reproduces `snake-cli sweep` byte for byte; its table as
numpy columns and pandas; failures in their rows; run_many; pickling."""

import pickle
import signal
import subprocess
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import snake_rs


def cli_sweep(cli: Path, sweep_file: Path, out: Path, *extra: str) -> subprocess.CompletedProcess:
    done = subprocess.run(
        [str(cli), "sweep", str(sweep_file), "-o", str(out), *extra],
        capture_output=True,
        text=True,
        timeout=600,
    )
    return done


@pytest.mark.parametrize("name", ["fig9_cn_sweep.toml", "fig10_links_sweep.toml"])
def test_config_sweeps_equal_the_cli_byte_for_byte(cli, repo, tmp_path, name):
    expected = tmp_path / "cli.csv"
    done = cli_sweep(cli, repo / "configs" / name, expected)
    assert done.returncode == 0, done.stderr
    result = snake_rs.Sweep.from_toml(repo / "configs" / name).run(threads=2)
    mine = tmp_path / "py.csv"
    assert result.to_csv(mine) is None
    assert mine.read_bytes() == expected.read_bytes()
    assert result.to_csv().encode() == expected.read_bytes()
    assert len(result) == (20 if "fig9" in name else 19)


def write_grid(tmp_path: Path, repo: Path) -> Path:
    base = tmp_path / "base.toml"
    base.write_text((repo / "configs" / "paper.toml").read_text())
    sweep = tmp_path / "grid.toml"
    sweep.write_text(
        'base = "base.toml"\n[set]\nsimulation.duration = 6.0\n'
        '[[parameter]]\nkey = "friction.cn"\nvalues = [2, 3, 5]\n'
        '[[parameter]]\nkey = "robot.links"\nvalues = [3, 6]\n'
    )
    return sweep


def test_a_two_parameter_grid_in_code_equals_the_cli_file(cli, repo, tmp_path):
    sweep_file = write_grid(tmp_path, repo)
    expected = tmp_path / "cli.csv"
    done = cli_sweep(cli, sweep_file, expected)
    assert done.returncode == 0, done.stderr
    in_code = snake_rs.Sweep(
        tmp_path / "base.toml",
        {"friction.cn": [2, 3, 5], "robot.links": np.array([3, 6])},
        fixed={"simulation.duration": 6.0},
    )
    assert len(in_code) == 6
    result = in_code.run(threads=1)
    assert result.to_csv().encode() == expected.read_bytes()
    # The file and the code describe the same cases.
    from_file = snake_rs.Sweep.from_toml(sweep_file)
    assert [from_file.scenario(i) for i in range(6)] == [in_code.scenario(i) for i in range(6)]
    # Row-major: the last key varies fastest.
    assert list(result["robot.links"]) == [3, 6, 3, 6, 3, 6]
    assert result["robot.links"].dtype == np.int64


def test_columns_are_the_csv_numbers(repo, tmp_path):
    result = snake_rs.Sweep.from_toml(repo / "configs" / "fig9_cn_sweep.toml").run()
    csv = tmp_path / "s.csv"
    result.to_csv(csv)
    header = csv.read_text().splitlines()[0].split(",")
    assert list(result.columns) == header == result.header
    table = np.genfromtxt(csv, delimiter=",", names=True, dtype=None, encoding="utf-8")
    for name in ("friction.cn", "mean_forward_velocity", "distance", "window_start"):
        assert np.array_equal(result.columns[name], table[name.replace(".", "")]), name
    assert result["case"].tolist() == list(range(20))
    # Fig. 9's physics: isotropic friction (cn = ct = 1) does not move.
    assert abs(result["mean_forward_velocity"][0]) < 1e-12
    assert (np.diff(result["mean_forward_velocity"]) > 0).all()


def test_a_failing_case_is_reported_in_its_row_not_raised(repo, tmp_path):
    sweep = snake_rs.Sweep(
        repo / "configs" / "paper.toml",
        {"solver.max_steps": [5, 5_000_000, 7]},
        fixed={"simulation.duration": 5.0},
    )
    result = sweep.run()
    assert [c for c, _ in result.failed] == [0, 2]
    assert all("step budget" in m for _, m in result.failed)
    assert list(result["status"]) == ["failed", "ok", "failed"]
    v = result["mean_forward_velocity"]
    # Missing cells are masked, never NaN.
    assert isinstance(v, np.ma.MaskedArray)
    assert list(v.mask) == [True, False, True]
    assert not np.isnan(v.data).any()
    assert v[1] > 0.05
    df = result.to_pandas()
    assert df.shape == (3, len(result.header))
    assert df["mean_forward_velocity"].isna().tolist() == [True, False, True]
    assert df["mean_forward_velocity"][1] == v[1]
    assert df["status"].tolist() == ["failed", "ok", "failed"]


def test_latin_hypercube_from_a_file_runs_like_the_cli(cli, repo, tmp_path):
    sweep_file = tmp_path / "lhs.toml"
    (tmp_path / "paper.toml").write_text((repo / "configs" / "paper.toml").read_text())
    sweep_file.write_text(
        (repo / "configs" / "sensitivity_lhs.toml").read_text().replace("samples = 64", "samples = 12")
    )
    expected = tmp_path / "cli.csv"
    done = cli_sweep(cli, sweep_file, expected)
    assert done.returncode == 0, done.stderr
    sweep = snake_rs.Sweep.from_toml(sweep_file)
    assert sweep.design == "latin_hypercube" and len(sweep) == 12
    assert sweep.run().to_csv().encode() == expected.read_bytes()


def test_bad_sweeps_raise_naming_the_key(repo):
    paper = repo / "configs" / "paper.toml"
    with pytest.raises(snake_rs.ScenarioError, match="friction.cnn"):
        snake_rs.Sweep(paper, {"friction.cnn": [1]})
    with pytest.raises(snake_rs.ScenarioError, match="robot.links must be an integer, not 2.5"):
        snake_rs.Sweep(paper, {"robot.links": [2.5]})
    with pytest.raises(snake_rs.ScenarioError, match="case 1.*friction.cn"):
        snake_rs.Sweep(paper, {"friction.cn": [1, -1]})
    with pytest.raises(snake_rs.ScenarioError, match="same number"):
        snake_rs.Sweep(paper, {"friction.cn": [1, 2], "robot.links": [3]}, design="zip")
    with pytest.raises(ValueError, match="design"):
        snake_rs.Sweep(paper, {"friction.cn": [1]}, design="latin_hypercube")
    with pytest.raises(TypeError):
        snake_rs.Sweep(paper, {"friction.cn": "1, 2"})
    with pytest.raises(snake_rs.ScenarioError, match="no parameters"):
        snake_rs.Sweep(paper, {})
    with pytest.raises(ValueError, match="threads"):
        snake_rs.Sweep(paper, {"friction.cn": [1]}).run(threads=0)
    with pytest.raises(ValueError, match="engine"):
        snake_rs.Sweep(paper, {"friction.cn": [1]}).run(engine="spark")
    with pytest.raises(snake_rs.ScenarioError, match="missing.toml"):
        snake_rs.Sweep.from_toml(repo / "missing.toml")


def test_zip_varies_parameters_together(repo):
    sweep = snake_rs.Sweep(
        repo / "configs" / "paper.toml",
        {"friction.cn": [2.0, 4.0], "robot.links": [3, 7]},
        fixed={"simulation.duration": 2.0},
        design="zip",
    )
    assert len(sweep) == 2
    assert [(sweep.scenario(i)["friction.cn"], sweep.scenario(i).links) for i in range(2)] == [(2.0, 3), (4.0, 7)]


def test_run_many_equals_single_runs(repo):
    base = snake_rs.Scenario.from_toml(repo / "configs" / "paper.toml").with_overrides({"simulation.duration": 4.0})
    scenarios = [base.with_overrides({"friction.cn": cn}) for cn in (2.0, 6.0)] + [
        base.with_overrides({"robot.links": 3})
    ]
    table = snake_rs.run_many(scenarios, threads=2)
    assert len(table) == 3 and table.failed == []
    for i, s in enumerate(scenarios):
        single = snake_rs.run(s)
        assert table["mean_forward_velocity"][i] == single.metrics.mean_forward_velocity
        assert table["displacement_x"][i] == single.metrics.displacement_x
        assert table["accepted_steps"][i] == single.stats.accepted_steps
    # The 3-link case has 2 joints: its third and fourth joint cells are masked.
    assert list(table["rms_tracking_error_4"].mask) == [False, False, True]


def test_pickle_round_trips(repo):
    scenario = snake_rs.Scenario.from_toml(repo / "configs" / "paper.toml").with_overrides(
        {"friction.cn": 0.1 + 0.2, "solver.max_step": 1e-3}
    )
    back = pickle.loads(pickle.dumps(scenario))
    assert back == scenario and back.source == scenario.source
    assert back.to_toml() == scenario.to_toml()

    sweep = snake_rs.Sweep.from_toml(repo / "configs" / "sensitivity_lhs.toml")
    again = pickle.loads(pickle.dumps(sweep))
    assert again == sweep and len(again) == 64
    assert again.parameters == sweep.parameters

    small = snake_rs.Sweep(scenario.with_overrides({"solver.max_step": None}), {"solver.max_steps": [3, 100000]}, fixed={"simulation.duration": 1.0})
    result = small.run()
    copy = pickle.loads(pickle.dumps(result))
    assert copy == result and copy.to_csv() == result.to_csv() and copy.failed == result.failed
    assert copy["status"].tolist() == ["failed", "ok"]
    # A different table is not equal.
    assert result != snake_rs.Sweep(scenario, {"solver.max_steps": [100000]}).run()


def test_a_run_result_survives_pickle(repo):
    result = snake_rs.run(repo / "configs" / "paper.toml", {"simulation.duration": 3.0})
    back = pickle.loads(pickle.dumps(result))
    assert back.scenario == result.scenario
    assert np.array_equal(back.to_numpy(), result.to_numpy())
    assert back.to_csv() == result.to_csv()
    assert back.metrics.to_dict() == result.metrics.to_dict()
    assert back.stats == result.stats


def test_ctrl_c_stops_a_sweep(repo):
    sweep = snake_rs.Sweep(
        repo / "configs" / "paper.toml",
        {"friction.cn": list(np.linspace(1, 20, 400))},
        fixed={"simulation.duration": 600.0},
    )
    timer = threading.Timer(0.5, lambda: signal.raise_signal(signal.SIGINT))
    started = time.monotonic()
    timer.start()
    with pytest.raises(KeyboardInterrupt):
        sweep.run(threads=1)
    # 400 cases of 600 s would take minutes; the interrupt stops it at once.
    assert time.monotonic() - started < 10


def test_study_names_are_public_documented_and_stubbed():
    import importlib.resources
    import inspect

    stub = importlib.resources.files("snake_rs").joinpath("__init__.pyi").read_text()
    missing = []
    for name in ("Sweep", "SweepResult", "run_many"):
        assert name in snake_rs.__all__ and f"{name}" in stub, name
        obj = getattr(snake_rs, name)
        if not (obj.__doc__ or "").strip():
            missing.append(name)
        if inspect.isclass(obj):
            for attr, member in vars(obj).items():
                if not attr.startswith("_") and not (getattr(member, "__doc__", None) or "").strip():
                    missing.append(f"{name}.{attr}")
    assert not missing, missing
    import snake_rs.distributed as d

    assert d.__doc__ and d.run.__doc__
