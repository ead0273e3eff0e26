"""Progress lines on a stream that is not a terminal are whole lines (no
carriage returns running into the next output), and a Sweep's repr says
where it came from truthfully."""

import io
import subprocess
import sys
import textwrap

import snake_rs
from snake_rs import Scenario


def test_sweep_progress_on_a_pipe_is_whole_lines():
    code = textwrap.dedent(
        """
        import sys
        import snake_rs
        sweep = snake_rs.Sweep(
            snake_rs.Scenario.paper(),
            {"friction.cn": [1.0 + i for i in range(8)]},
            fixed={"simulation.duration": 40.0},
        )
        sweep.run(threads=1, progress=True)
        sys.stderr.write("NEXT\\n")
        """
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    err = done.stderr
    assert "\r" not in err, repr(err)
    lines = err.splitlines()
    assert lines[-1] == "NEXT"
    assert lines[-2].startswith("snake_rs: 8/8 cases")
    assert all(line.startswith("snake_rs: ") for line in lines[:-1]), lines


def test_distributed_progress_on_a_pipe_is_whole_lines(monkeypatch):
    from snake_rs import distributed

    stream = io.StringIO()
    monkeypatch.setattr(sys, "stderr", stream)
    bar = distributed._Progress(3, True)
    bar.add(1)
    bar.add(2)
    text = stream.getvalue()
    assert "\r" not in text and text.endswith("\n")
    assert text.splitlines()[-1].startswith("snake_rs: 3/3 cases")


def test_sweep_repr(repo):
    keywords = snake_rs.Sweep(Scenario.paper(), {"friction.cn": [1.0, 2.0]})
    text = repr(keywords)
    assert text.startswith("<snake_rs.Sweep: 2 cases over friction.cn (grid)")
    assert '"Sweep"' not in text
    path = repo / "configs" / "sensitivity_lhs.toml"
    from_file = snake_rs.Sweep.from_toml(path)
    assert f'from "{path}"' in repr(from_file) or "from " in repr(from_file)
    assert "sensitivity_lhs.toml" in repr(from_file)
