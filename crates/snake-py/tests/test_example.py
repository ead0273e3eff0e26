"""examples/paper_scenario.py runs (plotting to a file if matplotlib is
installed, printing only otherwise)."""

import importlib.util
import subprocess
import sys


def test_paper_example_runs(repo, tmp_path):
    png = tmp_path / "paper.png"
    done = subprocess.run(
        [sys.executable, str(repo / "examples" / "paper_scenario.py"), str(png)],
        capture_output=True, text=True, timeout=300, cwd=tmp_path,
    )
    assert done.returncode == 0, done.stderr
    assert "mean forward velocity over the last" in done.stdout
    assert "Python PD after 10.0 s" in done.stdout
    if importlib.util.find_spec("matplotlib") is not None:
        assert png.is_file() and png.stat().st_size > 10_000
    else:
        assert "matplotlib is not installed" in done.stdout
