"""Issue 18 in Python: integral floats (also numpy's) for integer keys,
a plain message for a fraction, UserWarning for settings that do nothing,
and the size limit only on what a run returns."""

import warnings

import numpy as np
import pytest

import snake_rs
from snake_rs import Scenario, ScenarioError

JARGON = ["i64", "invalid type", "unknown variant", "expected"]

SHORT = {"simulation.duration": 1.0, "simulation.output_interval": 0.1}


@pytest.mark.parametrize(
    "value", [10.0, np.float64(10.0), np.float32(10.0), np.int64(10), np.int32(10), 10, "10.0"]
)
def test_integer_keys_take_integral_values(value):
    if isinstance(value, str):
        s = Scenario.paper().with_overrides([f"robot.links={value}"])
    else:
        s = Scenario.paper().with_overrides({"robot.links": value})
    assert s["robot.links"] == 10 and isinstance(s["robot.links"], int)
    assert s.links == 10


@pytest.mark.parametrize("value", [10.5, np.float64(10.5), "10.5"])
def test_a_fraction_is_refused_in_plain_words(value):
    with pytest.raises(ScenarioError) as info:
        if isinstance(value, str):
            Scenario.paper().with_overrides([f"robot.links={value}"])
        else:
            Scenario.paper().with_overrides({"robot.links": value})
    text = str(info.value)
    assert "robot.links" in text and "must be an integer, not 10.5" in text, text
    assert info.value.key == "robot.links"
    for word in JARGON:
        assert word not in text, text


def test_from_str_takes_integral_floats_and_names_the_key_of_a_fraction():
    assert Scenario.from_str("[robot]\nlinks = 7.0\n").links == 7
    with pytest.raises(ScenarioError, match="robot.links must be an integer, not 7.5"):
        Scenario.from_str("[robot]\nlinks = 7.5\n")


def test_numpy_waypoints_of_ints_and_floats():
    base = {"gait.applied_to": "joints", "guidance.kind": "path"}
    for points in (np.array([[0, 0], [5, 1]], dtype=np.int64), np.array([[0.0, 0.0], [5.0, 1.0]])):
        s = Scenario.paper().with_overrides({**base, "guidance.waypoints": points})
        assert s["guidance.waypoints"] == [[0.0, 0.0], [5.0, 1.0]]


def test_overrides_and_cli_strings_agree():
    """One implementation: a mapping and `--set` strings give equal
    scenarios, and `None` resets to the default."""
    a = Scenario.paper().with_overrides({"robot.links": 8.0, "friction.cn": np.float64(4.0), "solver.max_step": 0.1})
    b = Scenario.paper().with_overrides(["robot.links=8", "friction.cn=4", "solver.max_step=0.1"])
    assert a == b
    assert a.with_overrides({"robot.links": None, "friction.cn": None, "solver.max_step": None}) == Scenario.paper()


def _offset_warnings(record):
    return [w for w in record if issubclass(w.category, UserWarning) and "gait.offset_deg" in str(w.message)]


def test_link_form_offset_warns_in_run_simulator_and_load():
    link_form = {**SHORT, "gait.offset_deg": 10.0}
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        result = snake_rs.run(Scenario.paper(), link_form)
    found = _offset_warnings(record)
    assert len(found) == 1, [str(w.message) for w in record]
    assert '"links"' in str(found[0].message) and "cancels" in str(found[0].message)
    # The warning points at this file, the caller's line.
    assert found[0].filename == __file__

    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        snake_rs.Simulator(Scenario.paper(), link_form)
    assert len(_offset_warnings(record)) == 1

    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        Scenario.from_str("[gait]\noffset_deg = 10\n")
    assert len(_offset_warnings(record)) == 1

    # What the warning says is true: the run equals γ = 0.
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        zero = snake_rs.run(Scenario.paper(), {**SHORT, "gait.offset_deg": 0.0})
    np.testing.assert_allclose(result["px"], zero["px"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(result["phi"], zero["phi"], rtol=0, atol=1e-9)


def test_no_warning_where_the_setting_counts():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        snake_rs.run(Scenario.paper(), {**SHORT, "gait.applied_to": "joints", "gait.offset_deg": 10.0})
        snake_rs.Simulator(Scenario.paper(), SHORT)
        Scenario.from_str("[friction]\ncn = 5\n")
        Scenario.paper()


def test_a_trajectory_too_large_to_return_names_the_interval_that_fits():
    huge = {"robot.links": 2, "simulation.duration": 1.0, "simulation.output_interval": 9.9e-8}
    s = Scenario.paper().with_overrides(huge)  # valid: only what is returned is limited
    with pytest.raises(ScenarioError, match=r"raise simulation.output_interval to at least 1.1e-07|1.1e-7"):
        snake_rs.run(s)
    with pytest.raises(ScenarioError, match="simulation.output_interval"):
        s.output_times()
