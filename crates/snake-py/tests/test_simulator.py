"""Simulator: the resumable stepper, copies of its state, external torques,
errors and the released interpreter lock."""

import threading
import time

import numpy as np
import pytest

import snake_rs
from snake_rs import Scenario

EXTERNAL = Scenario.paper().with_overrides({"controller.kind": "external"})


def test_initial_state_and_layout():
    sim = snake_rs.Simulator(Scenario.paper())
    n = sim.links
    assert n == 5 and sim.t == 0.0
    assert sim.state.shape == (2 * n + 4,)
    assert not np.any(sim.state)
    assert sim.theta.shape == (n,) and sim.phi.shape == (n - 1,)
    x, y = sim.link_positions()
    # Straight along x, centred at the origin, links 2l = 0.28 m apart.
    assert np.allclose(np.diff(x), 0.28) and np.allclose(y, 0.0) and abs(x.mean()) < 1e-15


def test_step_takes_one_accepted_step():
    sim = snake_rs.Simulator(Scenario.paper())
    times = []
    for k in range(1, 6):
        times.append(sim.step())
        assert sim.stats.accepted_steps == k
        assert sim.t == times[-1]
    assert all(b > a for a, b in zip([0.0] + times, times))
    assert sim.next_step_size > 0


def test_state_arrays_are_copies():
    sim = snake_rs.Simulator(Scenario.paper())
    twin = snake_rs.Simulator(Scenario.paper())
    sim.advance_to(0.5)
    twin.advance_to(0.5)
    for arr in (sim.state, sim.theta, sim.theta_rate, sim.position, sim.velocity, sim.phi,
                sim.link_positions()[0], sim.joint_torques(), sim.observe()["theta"]):
        arr[:] = 123.0
    assert np.array_equal(sim.state, twin.state)
    sim.advance_to(1.0)
    twin.advance_to(1.0)
    assert np.array_equal(sim.state, twin.state)
    assert sim.stats == twin.stats


def test_set_state_replaces_the_state():
    sim = snake_rs.Simulator(Scenario.paper())
    s = sim.state
    s[5] = 1.5  # px
    sim.set_state(s)
    assert sim.position[0] == 1.5
    with pytest.raises(ValueError, match="entries"):
        sim.set_state([0.0] * 3)
    s[0] = float("nan")
    with pytest.raises(ValueError, match="not finite"):
        sim.set_state(s)


def test_external_control_starts_with_zero_torque():
    sim = snake_rs.Simulator(EXTERNAL)
    sim.advance_to(2.0)
    assert not np.any(sim.state)
    assert not np.any(sim.joint_torques())


def test_external_torques_are_held_and_move_the_snake():
    sim = snake_rs.Simulator(EXTERNAL)
    u = np.array([0.2, -0.1, 0.05, 0.0])
    sim.set_joint_torques(u)
    u[:] = 0.0  # the simulator keeps its own copy
    assert np.array_equal(sim.joint_torques(), [0.2, -0.1, 0.05, 0.0])
    sim.advance_to(0.5)
    assert np.array_equal(sim.observe()["u"], [0.2, -0.1, 0.05, 0.0])
    assert np.any(sim.phi != 0.0)
    # The same torques from a list give the same motion.
    other = snake_rs.Simulator(EXTERNAL)
    other.set_joint_torques([0.2, -0.1, 0.05, 0.0])
    other.advance_to(0.5)
    assert np.array_equal(sim.state, other.state)


def test_set_joint_torques_errors():
    sim = snake_rs.Simulator(EXTERNAL)
    with pytest.raises(ValueError, match="4 entries"):
        sim.set_joint_torques([1.0, 2.0])
    with pytest.raises(ValueError, match="not finite"):
        sim.set_joint_torques([1.0, float("inf"), 0.0, 0.0])
    with pytest.raises(ValueError):
        sim.set_joint_torques("abcd")
    pd = snake_rs.Simulator(Scenario.paper())
    with pytest.raises(ValueError, match="external"):
        pd.set_joint_torques([0.0] * 4)


def test_advance_errors():
    sim = snake_rs.Simulator(Scenario.paper())
    sim.advance_to(1.0)
    with pytest.raises(ValueError, match="back in time"):
        sim.advance_to(0.5)
    with pytest.raises(ValueError):
        sim.advance_to(float("nan"))
    assert sim.t == 1.0
    tight = snake_rs.Simulator(Scenario.paper(), {"solver.max_steps": 30})
    with pytest.raises(snake_rs.SimulationError) as info:
        tight.advance_to(10.0)
    assert info.value.kind == "step_budget_exhausted"
    assert info.value.time == tight.t > 0.0


def test_joint_references_follow_the_gait_under_any_controller():
    pd = snake_rs.Simulator(Scenario.paper())
    ext = snake_rs.Simulator(EXTERNAL)
    for t in (0.0, 0.3, 1.7):
        a, ar = pd.joint_references(t)
        b, br = ext.joint_references(t)
        assert np.array_equal(a, b) and np.array_equal(ar, br)
    # Paper form at beta = 60°: amplitude 2 alpha sin(beta/2) = alpha.
    phi, _ = pd.joint_references(0.0)
    assert np.all(np.abs(phi) <= np.radians(30.0) + 1e-12)
    pd.advance_to(1.0)
    assert np.array_equal(pd.joint_references()[0], pd.observe()["phi_ref"])


def test_apply_scenario():
    sim = snake_rs.Simulator(Scenario.paper())
    sim.advance_to(0.5)
    assert sim.apply_scenario(Scenario.paper().with_overrides({"friction.cn": 10.0}))
    assert sim.scenario["friction.cn"] == 10.0
    assert not sim.apply_scenario(Scenario.paper().with_overrides({"robot.links": 6}))
    assert sim.scenario["friction.cn"] == 10.0
    sim.advance_to(1.0)


def test_long_calls_release_the_interpreter_lock():
    """While another thread runs a long simulation in Rust, this thread keeps
    running Python: the gaps between its iterations stay far below the
    run's wall time (with the lock held they would span the whole run)."""
    long = Scenario.paper().with_overrides({"simulation.duration": 600.0, "simulation.output_interval": 1.0})
    started = time.perf_counter()
    snake_rs.run(long)
    alone = time.perf_counter() - started
    assert alone > 0.05, "the run is too short to tell"
    for target in (lambda: snake_rs.run(long), lambda: snake_rs.Simulator(long).advance_to(600.0)):
        worker = threading.Thread(target=target)
        worker.start()
        last, gaps = time.perf_counter(), []
        while worker.is_alive():
            now = time.perf_counter()
            gaps.append(now - last)
            last = now
            time.sleep(0.001)
        worker.join()
        assert len(gaps) > 5
        assert max(gaps) < 0.5 * alone, (max(gaps), alone)
