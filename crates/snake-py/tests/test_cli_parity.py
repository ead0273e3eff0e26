"""snake_rs.run reproduces `snake-cli run` exactly: the CSV byte for byte,
the metrics and the solver statistics."""

import re
import subprocess
from pathlib import Path

import numpy as np
import pytest

import snake_rs


def cli_run(cli: Path, scenario: Path, out: Path, *sets: str) -> str:
    """Runs `snake-cli run`, returns its summary (stderr)."""
    args = [str(cli), "run", str(scenario), "-o", str(out)]
    for s in sets:
        args += ["--set", s]
    done = subprocess.run(args, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, f"snake-cli failed: {done.stderr}"
    return done.stderr


def test_paper_csv_equals_cli_bit_for_bit(cli, paper_toml, tmp_path):
    expected = tmp_path / "cli.csv"
    cli_run(cli, paper_toml, expected)
    result = snake_rs.run(paper_toml)
    mine = tmp_path / "py.csv"
    assert result.to_csv(mine) is None
    cli_bytes, py_bytes = expected.read_bytes(), mine.read_bytes()
    assert len(cli_bytes) > 100_000  # a real 60 s run, 6001 rows
    if py_bytes != cli_bytes:
        a, b = cli_bytes.splitlines(), py_bytes.splitlines()
        first = next((i for i, (x, y) in enumerate(zip(a, b)) if x != y), min(len(a), len(b)))
        pytest.fail(
            f"CSV differs from the CLI's at line {first + 1}: {a[first:first + 1]} vs {b[first:first + 1]}"
            " (if snake-core changed since one of them was built, rebuild both: scripts/test-python.sh)"
        )
    # The in-memory text is the same bytes.
    assert result.to_csv().encode() == cli_bytes
    # And the numpy columns are those numbers.
    header = cli_bytes.split(b"\n", 1)[0].decode().split(",")
    assert result.columns == header
    table = np.loadtxt(expected, delimiter=",", skiprows=1)
    assert np.array_equal(result.to_numpy(), table)
    assert np.array_equal(result["px"], table[:, header.index("px")])


def test_paper_csv_equals_cli_with_path_string_and_overrides(cli, paper_toml, tmp_path):
    sets = ["friction.cn=5", "simulation.duration=12", "gait.applied_to=joints"]
    expected = tmp_path / "cli.csv"
    cli_run(cli, paper_toml, expected, *sets)
    # Overrides as a mapping of Python values ...
    r1 = snake_rs.run(str(paper_toml), {"friction.cn": 5, "simulation.duration": 12.0, "gait.applied_to": "joints"})
    # ... and as --set strings.
    r2 = snake_rs.run(paper_toml, sets)
    for r in (r1, r2):
        out = tmp_path / "py.csv"
        r.to_csv(str(out))
        assert out.read_bytes() == expected.read_bytes()
    assert r1.scenario["friction.cn"] == 5.0
    assert r1.scenario["gait.applied_to"] == "joints"


def test_metrics_and_stats_equal_cli_summary(cli, paper_toml, tmp_path):
    summary = cli_run(cli, paper_toml, tmp_path / "cli.csv")
    result = snake_rs.run(paper_toml)
    steps = re.search(r"steps: (\d+) accepted, (\d+) rejected; RHS evaluations: (\d+)", summary)
    assert steps, summary
    s = result.stats
    assert (s.accepted_steps, s.rejected_steps, s.rhs_evaluations) == tuple(int(g) for g in steps.groups())
    v = re.search(r"mean forward velocity over .*\(([\d.]+)-([\d.]+) s\): (-?[\d.]+) m/s", summary)
    assert v, summary
    m = result.metrics
    assert f"{m.window_start:.3f}" == v.group(1)
    assert f"{m.window_end:.3f}" == v.group(2)
    assert f"{m.mean_forward_velocity:.6f}" == v.group(3)
    final = re.search(r"final CM: px = (-?[\d.]+) m, py = (-?[\d.]+) m", summary)
    assert final, summary
    assert f"{result['px'][-1]:.6f}" == final.group(1)
    assert f"{result['py'][-1]:.6f}" == final.group(2)
    assert m.window_periods > 0
    assert m.rms_tracking_error.shape == (4,)
