"""Pickling: a run Result pickles as what it holds (whatever produced it),
Metrics, SolverStats and OptimizationResult pickle, and a Simulator
refuses to, saying what to pickle instead."""

import copy
import pickle

import numpy as np
import pytest

import snake_rs
from snake_rs import Scenario

EXTERNAL = {"controller.kind": "external"}


def pd_law(links: int, kp: float = 20.0, kd: float = 1.0):
    """A PD law on the gait's references, through the simulator's own
    joint_references (inside its torque_fn)."""
    holder = {}

    def law(t, state):
        ref, ref_rate = holder["sim"].joint_references(t)
        phi = state[0 : links - 1] - state[1:links]
        rate = state[links + 2 : 2 * links + 1] - state[links + 3 : 2 * links + 2]
        return kp * (ref - phi) + kd * (ref_rate - rate)

    return holder, law


def same_result(back, result):
    """Everything a Result holds is equal, bit for bit."""
    assert len(back) == len(result)
    assert back.columns == result.columns
    assert np.array_equal(back.to_numpy(), result.to_numpy())
    assert back.to_csv() == result.to_csv()
    assert back.scenario == result.scenario
    assert back.has_metrics == result.has_metrics
    if result.has_metrics:
        assert back.metrics == result.metrics
        assert back.metrics.to_dict() == result.metrics.to_dict()
    assert back.stats == result.stats
    assert back.stopped_at == result.stopped_at
    assert back == result


def test_a_record_driven_by_a_torque_fn_unpickles_as_the_same_run():
    holder, law = pd_law(5)
    sim = snake_rs.Simulator(Scenario.paper(), EXTERNAL, torque_fn=law)
    holder["sim"] = sim
    sim.advance_to(2.0)
    times = np.linspace(2.0, 2.49, 50)
    result = sim.record(times)
    assert len(result) == 50 and np.array_equal(result["t"], times)
    # The torques are the law's, not zero.
    assert np.max(np.abs(result["u"])) > 0.05
    back = pickle.loads(pickle.dumps(result))
    same_result(back, result)
    # The recorded span, not a run of the scenario from t = 0.
    assert back["t"][0] == 2.0 and len(back) == 50


def test_a_record_under_held_torques_unpickles_as_the_same_run():
    sim = snake_rs.Simulator(Scenario.paper(), EXTERNAL)
    u = np.array([0.3, -0.2, 0.1, 0.05])
    sim.set_joint_torques(u)
    result = sim.record(np.linspace(0.0, 0.49, 50))
    assert np.array_equal(result["u"], np.tile(u, (50, 1)))
    back = pickle.loads(pickle.dumps(result, protocol=pickle.HIGHEST_PROTOCOL))
    same_result(back, result)
    assert np.array_equal(back["u"], np.tile(u, (50, 1)))


def test_a_course_result_keeps_its_guidance_columns_and_stop_time():
    result = snake_rs.run(
        Scenario.paper(),
        {
            "gait.applied_to": "joints",
            "guidance.kind": "path",
            "guidance.waypoints": np.array([[0.0, 0.0], [0.5, 0.0]]),
            "guidance.stop_at_end": True,
            "simulation.duration": 30.0,
            "simulation.output_interval": 0.5,
        },
    )
    assert result.stopped_at is not None and "segment" in result
    back = pickle.loads(pickle.dumps(result))
    same_result(back, result)
    assert back["segment"].tolist() == result["segment"].tolist()


def test_metrics_and_solver_stats_pickle():
    result = snake_rs.run(Scenario.paper(), {"simulation.duration": 6.0})
    metrics = pickle.loads(pickle.dumps(result.metrics))
    assert metrics == result.metrics and metrics.to_dict() == result.metrics.to_dict()
    assert np.array_equal(metrics.rms_tracking_error, result.metrics.rms_tracking_error)
    assert copy.deepcopy(result.metrics) == result.metrics
    stats = pickle.loads(pickle.dumps(result.stats))
    assert stats == result.stats and stats.accepted_steps > 0
    # Different metrics (and results) are not equal.
    longer = snake_rs.run(Scenario.paper(), {"simulation.duration": 9.0})
    assert longer.metrics != result.metrics
    assert longer != result and result != result.metrics


def test_an_optimization_result_pickles():
    result = snake_rs.optimize(
        base=Scenario.paper().with_overrides({"simulation.duration": 4.0}),
        parameters={"gait.amplitude_deg": (20.0, 40.0)},
        maximize="mean_forward_velocity",
        cmaes={"seed": 3, "population": 4, "max_evaluations": 8},
        threads=1,
    )
    # Its history table pickles on its own too.
    assert pickle.loads(pickle.dumps(result.history)) == result.history
    back = pickle.loads(pickle.dumps(result))
    assert back.history == result.history
    assert back.keys == result.keys
    assert back.best_parameters == result.best_parameters
    assert np.array_equal(back.best_x, result.best_x)
    assert back.best_objective == result.best_objective
    assert back.best_feasible == result.best_feasible
    assert back.best_metrics == result.best_metrics
    assert back.best_scenario == result.best_scenario
    assert back.best_toml == result.best_toml
    assert (back.termination, back.objective) == (result.termination, result.objective)
    assert (back.evaluations, back.generations) == (result.evaluations, result.generations)
    assert repr(back) == repr(result)


def test_a_simulator_refuses_to_pickle_and_says_what_to_pickle():
    sim = snake_rs.Simulator(Scenario.paper())
    sim.advance_to(0.5)
    for attempt in (pickle.dumps, copy.copy, copy.deepcopy):
        with pytest.raises(TypeError, match="cannot be pickled.*sim.scenario and sim.state"):
            attempt(sim)
    # What it suggests does pickle.
    assert pickle.loads(pickle.dumps(sim.scenario)) == sim.scenario


def test_a_tampered_result_pickle_is_refused():
    result = snake_rs.run(Scenario.paper(), {"simulation.duration": 1.0})
    rebuild, state = result.__reduce__()
    scenario, rows, data, metrics, stopped_at, stats = state
    with pytest.raises(ValueError, match="bytes of table"):
        rebuild(scenario, rows + 1, data, metrics, stopped_at, stats)
    # A table of another scenario's columns (heading guidance adds two).
    heading = scenario.with_overrides(
        {"gait.applied_to": "joints", "guidance.kind": "heading"}
    )
    with pytest.raises(ValueError, match="bytes of table"):
        rebuild(heading, rows, data, metrics, stopped_at, stats)
    nan = bytearray(data)
    nan[0:8] = np.float64("nan").tobytes()
    with pytest.raises(ValueError, match="not finite"):
        rebuild(scenario, rows, bytes(nan), metrics, stopped_at, stats)
    values = result.metrics.to_dict()
    with pytest.raises(ValueError, match="missing"):
        snake_rs.Metrics._from_dict({k: v for k, v in values.items() if k != "energy"})
    with pytest.raises(ValueError, match="energy"):
        snake_rs.Metrics._from_dict({**values, "energy": float("inf")})
