"""Guidance from Python: the same keys as the CLI (lists and numpy arrays
for waypoints), the same CSV byte for byte, an early stop at the end of
the course, and the Simulator's view of the active segment and offset."""

import subprocess

import numpy as np
import pytest

import snake_rs

COURSE = {
    "gait.applied_to": "joints",
    "guidance.kind": "path",
    "guidance.stop_at_end": True,
    "simulation.duration": 120.0,
    "simulation.output_interval": 0.5,
}
POINTS = [[0.0, 0.0], [3.0, 0.0], [3.0, 3.0]]


def test_a_course_from_python_equals_the_cli(cli, paper_toml, tmp_path):
    r = snake_rs.run(paper_toml, {**COURSE, "guidance.waypoints": np.array(POINTS)})
    assert r.stopped_at is not None and 30.0 < r.stopped_at < 120.0
    assert r["t"][-1] == r.stopped_at
    assert r["segment"][-1] == 1.0 and r["segment"][0] == 0.0
    # The course ends before the scheduled window: the metrics are over the
    # last whole gait periods before the stop (the core's early-end rule).
    assert r.has_metrics
    m = r.metrics
    assert m is not None and m.cross_track_error_rms is not None
    assert m.window_periods >= 1 and m.window_end <= r.stopped_at
    ours = tmp_path / "py.csv"
    r.to_csv(ours)
    theirs = tmp_path / "cli.csv"
    sets = [f"--set={k}={str(v).lower() if isinstance(v, bool) else v}" for k, v in COURSE.items()]
    sets.append("--set=guidance.waypoints=[[0,0],[3,0],[3,3]]")
    done = subprocess.run([str(cli), "run", str(paper_toml), "-o", str(theirs), *sets],
                          capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert "stopped at t" in done.stderr
    assert ours.read_bytes() == theirs.read_bytes()


def test_the_simulator_reports_segment_offset_and_error():
    s = snake_rs.Scenario.paper().with_overrides({**COURSE, "guidance.waypoints": POINTS})
    sim = snake_rs.Simulator(s)
    assert sim.segment == 0
    sim.advance_to(10.0)
    assert sim.segment == 0
    assert abs(sim.phi0) <= np.radians(30.0) + 1e-12
    assert abs(sim.cross_track_error) < 0.2
    assert sim.stats.events == 0
    plain = snake_rs.Simulator(snake_rs.Scenario.paper())
    assert plain.segment is None and plain.phi0 is None and plain.cross_track_error is None


def test_guidance_keys_are_checked():
    with pytest.raises(snake_rs.ScenarioError, match="guidance"):
        snake_rs.Scenario.paper().with_overrides(
            {"guidance.kind": "path", "guidance.waypoints": POINTS})  # link form
    with pytest.raises(snake_rs.ScenarioError):
        snake_rs.Scenario.paper().with_overrides(
            {**COURSE, "guidance.waypoints": [[0.0, 0.0], [0.0, 0.0]]})
    with pytest.raises(snake_rs.ScenarioError):
        snake_rs.Scenario.paper().with_overrides({**COURSE, "guidance.waypoints": [[0.0, 0.0]]})


def test_a_start_past_the_end_of_the_path_is_refused_before_simulating(cli, paper_toml, tmp_path):
    # With stop_at_end the end event could never fire (s − L starts above
    # zero): the scenario is refused, naming the key and the start, as the
    # CLI refuses it (exit 2, no CSV).
    past = {**COURSE, "guidance.waypoints": [[0.0, 0.0], [1.0, 0.0]], "initial.px": 2.0}
    with pytest.raises(snake_rs.ScenarioError, match=r"stop_at_end.*already past the end"):
        snake_rs.Scenario.paper().with_overrides(past)
    with pytest.raises(snake_rs.ScenarioError, match="already past the end"):
        snake_rs.run(paper_toml, past)
    out = tmp_path / "never.csv"
    done = subprocess.run(
        [str(cli), "run", str(paper_toml), "-o", str(out),
         "--set=gait.applied_to=joints", "--set=guidance.kind=path",
         "--set=guidance.waypoints=[[0,0],[1,0]]", "--set=guidance.stop_at_end=true",
         "--set=initial.px=2"],
        capture_output=True, text=True)
    assert done.returncode == 2, done.stderr
    assert "guidance.stop_at_end" in done.stderr and "already past the end" in done.stderr
    assert not out.exists()
    # Without stop_at_end the last segment extends beyond its end: a run.
    r = snake_rs.run(paper_toml, {**past, "guidance.stop_at_end": False,
                                  "simulation.duration": 2.0})
    assert r.stopped_at is None and r["segment"][0] == 0.0


def test_a_start_past_an_intermediate_segment_starts_on_the_next():
    # (2.5, 0.5) is past the end of [0,0]→[2,0] (s = 2.5 ≥ 2) and 0.5 m
    # along [2,0]→[2,3]: the run starts on segment 1, e measured there
    # (−(px − 2)·1 = −0.5 m, right of a path heading north).
    pts = [[0.0, 0.0], [2.0, 0.0], [2.0, 3.0], [0.0, 3.0]]
    s = snake_rs.Scenario.paper().with_overrides(
        {**COURSE, "guidance.waypoints": pts, "initial.px": 2.5, "initial.py": 0.5,
         "simulation.duration": 1.0})
    sim = snake_rs.Simulator(s)
    assert sim.segment == 1
    assert abs(sim.cross_track_error - (-0.5)) < 1e-12
    r = snake_rs.run(s)
    assert r["segment"][0] == 1.0
    assert abs(r["cross_track_error"][0] + 0.5) < 1e-12
