"""Simulator.joint_references: the gait's references, also from inside the
simulator's own torque_fn (a tracking law), and never NaN."""

import numpy as np
import pytest

import snake_rs
from snake_rs import Scenario

TIGHT = {"solver.rtol": 1e-11, "solver.atol": 1e-13}
ALPHA, OMEGA, BETA = np.radians(30.0), 3.0, np.radians(60.0)


def closed_form(t: float):
    """The paper's joint references in closed form (link-form serpenoid):
    φ_i,ref = −2α sin(β/2) cos(ωt + (i−1)β + β/2), and its time derivative."""
    i = np.arange(4)
    arg = OMEGA * t + i * BETA + BETA / 2
    return (-2 * ALPHA * np.sin(BETA / 2) * np.cos(arg),
            2 * ALPHA * np.sin(BETA / 2) * OMEGA * np.sin(arg))


@pytest.mark.parametrize("t", [0.0, 0.7, 13.25, 1e6])
def test_references_are_the_closed_form(t):
    sim = snake_rs.Simulator(Scenario.paper())
    ref, rate = sim.joint_references(t)
    want_ref, want_rate = closed_form(t)
    # The closed form's own rounding grows with ωt.
    tol = 1e-12 * max(1.0, OMEGA * t)
    assert np.allclose(ref, want_ref, rtol=0, atol=tol)
    assert np.allclose(rate, want_rate, rtol=0, atol=tol * OMEGA)


@pytest.mark.parametrize("t", [float("inf"), float("-inf"), float("nan")])
def test_a_non_finite_time_is_an_error_not_nan(t):
    sim = snake_rs.Simulator(Scenario.paper())
    with pytest.raises(ValueError, match="not finite"):
        sim.joint_references(t)


def test_a_tracking_law_reads_the_references_inside_its_own_torque_fn():
    """The natural tracking controller, u = kp (φ_ref − φ) + kd (φ̇_ref − φ̇)
    with φ_ref from sim.joint_references(t), equals the built-in
    "pd_reference_rate" controller (the same law) to the tolerance."""
    gains = {"controller.kp": 100.0, "controller.kd": 1.0, **TIGHT}
    builtin = snake_rs.Simulator(
        Scenario.paper(), {**gains, "controller.kind": "pd_reference_rate"}
    )
    calls = []

    def law(t, state):
        ref, ref_rate = sim.joint_references(t)
        calls.append(t)
        phi = state[0:4] - state[1:5]
        rate = state[7:11] - state[8:12]
        return 100.0 * (ref - phi) + 1.0 * (ref_rate - rate)

    sim = snake_rs.Simulator(
        Scenario.paper(), {**gains, "controller.kind": "external"}, torque_fn=law
    )
    for k in range(1, 11):
        builtin.advance_to(0.1 * k)
        sim.advance_to(0.1 * k)
    assert len(calls) > 100
    assert np.max(np.abs(builtin.state - sim.state)) < 1e-9
    # step and record answer it too.
    sim.step()
    rec = sim.record([sim.t, sim.t + 0.1])
    assert len(rec) == 2
    # And after the run, the simulator answers "now" as usual.
    now_ref, _ = sim.joint_references()
    assert np.allclose(now_ref, closed_form(sim.t)[0], atol=1e-12)


def test_inside_the_torque_fn_a_time_is_needed_and_other_methods_say_why_not():
    def no_time(t, state):
        sim.joint_references()
        return np.zeros(4)

    sim = snake_rs.Simulator(Scenario.paper(), {"controller.kind": "external"}, torque_fn=no_time)
    with pytest.raises(RuntimeError, match="pass the t the function received"):
        sim.advance_to(0.1)

    def reads_state(t, state):
        return np.zeros(4) + sim.t

    sim = snake_rs.Simulator(
        Scenario.paper(), {"controller.kind": "external"}, torque_fn=reads_state
    )
    with pytest.raises(RuntimeError) as raised:
        sim.advance_to(0.1)
    notes = getattr(raised.value, "__notes__", [])
    if hasattr(BaseException, "add_note"):  # Python >= 3.11
        assert any("joint_references(t)" in n for n in notes), notes

    def recurses(t, state):
        sim.advance_to(t + 1.0)
        return np.zeros(4)

    sim = snake_rs.Simulator(Scenario.paper(), {"controller.kind": "external"}, torque_fn=recurses)
    with pytest.raises(RuntimeError, match="busy"):
        sim.advance_to(0.1)
    # Still usable afterwards, at the time it had reached.
    assert sim.t < 0.1
    sim2 = snake_rs.Simulator(Scenario.paper())
    sim2.advance_to(0.1)


def test_another_simulators_references_are_its_own():
    """Inside sim A's law, sim B (not advancing, another gait) answers
    with B's gait."""
    fast = snake_rs.Simulator(Scenario.paper(), {"gait.angular_frequency": 5.0})
    seen = []

    def law(t, state):
        seen.append((sim.joint_references(t)[0], fast.joint_references(t)[0], t))
        return np.zeros(4)

    sim = snake_rs.Simulator(Scenario.paper(), {"controller.kind": "external"}, torque_fn=law)
    sim.advance_to(0.2)
    ours, theirs, t = seen[-1]
    assert np.allclose(ours, closed_form(t)[0], atol=1e-12)
    assert not np.allclose(theirs, ours)
