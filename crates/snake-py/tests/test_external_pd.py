"""A PD controller written in Python, driving the Simulator through
external torques held over a fixed control interval h (zero-order hold),
approaches the built-in continuous PD as h shrinks."""

import numpy as np
import pytest

import snake_rs
from snake_rs import Scenario

T = 4.0  # s, a bit over 1.9 gait periods
# Tight tolerances so that the integrator's own error stays far below the
# hold error being measured.
BASE = Scenario.paper().with_overrides(
    {"simulation.duration": T, "solver.rtol": 1e-9, "solver.atol": 1e-11}
)
KP, KD = BASE["controller.kp"], BASE["controller.kd"]


def python_pd(h: float) -> np.ndarray:
    """Runs the paper's PD law (eq. 22) in Python every h seconds, holding
    the torques in between; returns the state at T."""
    sim = snake_rs.Simulator(BASE, {"controller.kind": "external"})
    steps = round(T / h)
    for k in range(steps):
        phi_ref, _ = sim.joint_references()
        sim.set_joint_torques(KP * (phi_ref - sim.phi) - KD * sim.phi_rate)
        sim.advance_to((k + 1) * h)
    assert sim.t == T
    return sim.state


@pytest.fixture(scope="module")
def builtin() -> np.ndarray:
    sim = snake_rs.Simulator(BASE)
    sim.advance_to(T)
    return sim.state


def test_python_pd_converges_to_builtin_pd(builtin):
    n = BASE.links
    intervals = [0.002, 0.001, 0.0005, 0.00025]
    errors = []
    for h in intervals:
        state = python_pd(h)
        theta_err = np.max(np.abs(state[:n] - builtin[:n]))
        p_err = np.max(np.abs(state[n:n + 2] - builtin[n:n + 2]))
        errors.append(max(theta_err, p_err))
    print("hold interval (s) -> max |error| in theta (rad) and p (m) at T:",
          dict(zip(intervals, errors)))
    # The error shrinks with h, at first order (halving h about halves it) ...
    for coarse, fine in zip(errors, errors[1:]):
        assert 1.6 < coarse / fine < 2.5, errors
    # ... and is small at the finest interval.
    assert errors[-1] < 1e-4
    # The snake did move (4 s of undulation), so the comparison means something.
    assert builtin[n] > 0.1


def test_torques_not_updated_do_not_track(builtin):
    """Control: torques set once and never updated leave the snake far from
    the built-in PD's result, so the test above can fail."""
    sim = snake_rs.Simulator(BASE, {"controller.kind": "external"})
    phi_ref, _ = sim.joint_references()
    sim.set_joint_torques(KP * (phi_ref - sim.phi) - KD * sim.phi_rate)
    sim.advance_to(T)
    assert np.max(np.abs(sim.state[:BASE.links] - builtin[:BASE.links])) > 0.1
