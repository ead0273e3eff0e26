"""Ctrl-C: a real SIGINT to a Python process stops Simulator.advance_to,
Simulator.record and run within 0.5 s, however slow a step is (a long snake, the
stiff method), and leaves the simulator usable."""

import signal
import subprocess
import sys
import textwrap
import time

import pytest

pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="POSIX signals")

CHILD = textwrap.dedent(
    """
    import sys, time
    import numpy as np
    import snake_rs

    links, method, call = int(sys.argv[1]), sys.argv[2], sys.argv[3]
    sim = snake_rs.Simulator(
        snake_rs.Scenario.paper(), {"robot.links": links, "solver.method": method}
    )
    sim.step()  # the first step's set-up is not what is timed
    print("ready", flush=True)
    try:
        if call == "advance_to":
            sim.advance_to(1.0e6)
        elif call == "record":
            sim.record(np.linspace(sim.t, 1.0e3, 1000))
        else:
            snake_rs.run(sim.scenario, {"simulation.duration": 1.0e3,
                                        "simulation.output_interval": 1.0})
    except KeyboardInterrupt:
        print("interrupted", time.monotonic(), sim.t, sim.stats.accepted_steps, flush=True)
        sim.step()  # still usable
        print("usable", flush=True)
    """
)

# Steps at these sizes take from ~0.1 ms (dopri5, 1,500 links) to ~0.1 s
# (the stiff method's dense Jacobian and LU at 800 links), so that a fixed
# batch of steps between looks for Ctrl-C (64, as before) takes seconds.
CASES = [
    (1500, "dopri5", "advance_to"),
    (800, "stiff", "advance_to"),
    (800, "stiff", "record"),
    (800, "stiff", "run"),
]


@pytest.mark.parametrize("links,method,call", CASES)
def test_sigint_stops_within_half_a_second(links, method, call):
    child = subprocess.Popen(
        [sys.executable, "-c", CHILD, str(links), method, call],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        assert child.stdout.readline().strip() == "ready", child.stderr.read()
        time.sleep(1.0)  # well into the run
        sent = time.monotonic()
        child.send_signal(signal.SIGINT)
        line = child.stdout.readline().split()
        assert line and line[0] == "interrupted", child.stderr.read()
        stopped, t, steps = float(line[1]), float(line[2]), int(line[3])
        assert child.stdout.readline().strip() == "usable"
        assert child.wait(timeout=60) == 0
    finally:
        child.kill()
        child.wait()
    if call != "run":  # the simulator stopped mid-way, where it had reached
        assert steps > 1 and 0.0 < t < 1.0e3
    assert stopped - sent < 0.5, f"KeyboardInterrupt {stopped - sent:.2f} s after SIGINT"
