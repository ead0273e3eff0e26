"""The type stubs, checked by mypy on code written against the documented
API: the common case type-checks (``result.metrics.mean_forward_velocity``
with no Optional to narrow), and a mistake is reported (so the stubs are
really what mypy reads)."""

import subprocess
import sys
import textwrap

import pytest

pytest.importorskip("mypy")

GOOD = textwrap.dedent(
    """
    from typing import Optional

    import numpy as np
    import numpy.typing as npt

    import snake_rs

    result = snake_rs.run(snake_rs.Scenario.paper(), {"simulation.duration": 6.0})
    speed: float = result.metrics.mean_forward_velocity
    cot: Optional[float] = result.metrics.cost_of_transport
    maybe: Optional[snake_rs.Metrics] = result.metrics if result.has_metrics else None
    px: npt.NDArray[np.float64] = result["px"]
    steps: int = result.stats.accepted_steps

    def law(t: float, state: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        ref, rate = sim.joint_references(t)
        return 10.0 * (ref - (state[0:4] - state[1:5]))

    sim = snake_rs.Simulator(snake_rs.Scenario.paper(), {"controller.kind": "external"}, torque_fn=law)
    sim.advance_to(0.5)
    recorded: snake_rs.Result = sim.record([0.5, 0.6])
    sim.set_state(sim.state)
    x, y = sim.link_positions()
    row = sim.observe()

    sweep = snake_rs.Sweep(snake_rs.Scenario.paper(), {"friction.cn": [1.0, 2.0]},
                           fixed={"simulation.duration": 2.0})
    table: snake_rs.SweepResult = sweep.run(threads=1)
    column = table["mean_forward_velocity"]
    failed: list[tuple[int, str]] = table.failed
    points = snake_rs.evaluate_many(snake_rs.Scenario.paper(), ["friction.cn"], np.array([[1.0], [2.0]]),
                                    overrides={"simulation.duration": 2.0})
    best = snake_rs.optimize(
        base=snake_rs.Scenario.paper().with_overrides({"simulation.duration": 2.0}),
        parameters={"gait.amplitude_deg": (20.0, 40.0)},
        maximize="mean_forward_velocity",
        cmaes={"seed": 1, "population": 4, "max_evaluations": 4},
    )
    objective: Optional[float] = best.best_objective
    history: snake_rs.SweepResult = best.history
    """
)

BAD = GOOD + "\nwrong: str = result.metrics.mean_forward_velocity\n"


def mypy(tmp_path, text):
    path = tmp_path / "snippet.py"
    path.write_text(text)
    return subprocess.run(
        [sys.executable, "-m", "mypy", "--no-incremental", "--cache-dir", str(tmp_path / "cache"),
         "--python-executable", sys.executable, str(path)],
        capture_output=True,
        text=True,
        timeout=600,
    )


def test_the_documented_api_type_checks(tmp_path):
    done = mypy(tmp_path, GOOD)
    assert done.returncode == 0, done.stdout + done.stderr
    # The code also runs.
    exec(compile(GOOD, "snippet", "exec"), {})


def test_a_type_error_is_reported(tmp_path):
    done = mypy(tmp_path, BAD)
    assert done.returncode == 1, done.stdout + done.stderr
    assert 'Incompatible types in assignment (expression has type "float", variable has type "str")' in done.stdout
