"""Scenario: loading, overrides with the CLI's keys and validation, errors
that name the key."""

import math

import numpy as np
import pytest

import snake_rs
from snake_rs import Scenario, ScenarioError


def test_paper_file_equals_paper_defaults(paper_toml):
    from_file = Scenario.from_toml(paper_toml)
    assert from_file == Scenario.paper()
    assert from_file.source == str(paper_toml)
    assert Scenario.from_toml(str(paper_toml)) == from_file


def test_to_dict_has_every_key_and_the_papers_values():
    d = Scenario.paper().to_dict()
    flat = {f"{s}.{k}": v for s, keys in d.items() for k, v in keys.items()}
    assert set(flat) == set(Scenario.keys())
    assert flat["robot.links"] == 5 and isinstance(flat["robot.links"], int)
    assert flat["robot.half_length"] == 0.14
    assert flat["friction.ct"] == 0.5 and flat["friction.cn"] == 3.0
    assert flat["gait.applied_to"] == "links"
    assert flat["controller.kind"] == "pd"
    assert flat["solver.max_step"] is None
    assert flat["simulation.duration"] == 60.0


def test_toml_round_trip():
    s = Scenario.paper().with_overrides({"friction.cn": 7.5, "solver.max_step": 0.02, "robot.links": 8})
    assert Scenario.from_str(s.to_toml()) == s
    assert s != Scenario.paper()


def test_overrides_as_mapping_and_as_set_strings_agree():
    a = Scenario.paper().with_overrides({"friction.cn": 5, "gait.applied_to": "joints", "robot.links": 7})
    b = Scenario.paper().with_overrides(["friction.cn=5", "gait.applied_to=joints", "robot.links=7"])
    c = Scenario.paper().with_overrides("friction.cn=5").with_overrides(
        {"gait.applied_to": "joints"}).with_overrides({"robot.links": np.int64(7)})
    assert a == b == c
    assert a["friction.cn"] == 5.0 and a.links == 7
    # The original is unchanged (scenarios are immutable).
    assert Scenario.paper()["friction.cn"] == 3.0


def test_none_resets_a_key_to_its_default():
    s = Scenario.paper().with_overrides({"solver.max_step": 0.01, "friction.cn": 9.0})
    assert s["solver.max_step"] == 0.01
    reset = s.with_overrides({"solver.max_step": None, "friction.cn": None})
    assert reset["solver.max_step"] is None
    assert reset["friction.cn"] == 3.0


@pytest.mark.parametrize(
    "overrides, key, words",
    [
        ({"friction.cn": -1.0}, "friction.cn", ["-1", "≥ 0"]),
        ({"friction.cm": 1.0}, "friction.cm", ["unknown key", "friction.ct"]),
        ({"robot.links": 1}, "robot.links", ["from 2"]),
        ({"robot.links": 2.5}, "robot.links", ["2.5"]),
        ({"solver.rtol": 0.0}, "solver.rtol", ["rtol"]),
        ({"simulation.output_interval": 100.0}, "simulation.output_interval", ["simulation.duration"]),
        ({"gait.applied_to": "tail"}, "gait.applied_to", ["tail"]),
        ({"controller.kp": float("nan")}, "controller.kp", ["nan"]),
        ({"robot.links": [5]}, "robot.links", ["must be an integer, not a list"]),
        (["friction.cn=-3"], "friction.cn", ["-3"]),
    ],
)
def test_bad_overrides_raise_value_error_naming_the_key(overrides, key, words):
    with pytest.raises(ValueError) as info:
        Scenario.paper().with_overrides(overrides)
    err = info.value
    assert isinstance(err, ScenarioError)
    assert key in str(err)
    assert err.key == key
    for w in words:
        assert w in str(err), (w, str(err))


def test_malformed_override_string():
    with pytest.raises(ScenarioError, match="malformed override"):
        Scenario.paper().with_overrides(["friction.cn"])


def test_bad_override_argument_types():
    with pytest.raises(TypeError):
        Scenario.paper().with_overrides(5)
    with pytest.raises(TypeError):
        Scenario.paper().with_overrides({1: 2})
    with pytest.raises(TypeError):
        Scenario.paper().with_overrides([1, 2])


def test_bad_toml_text_names_key_and_source():
    with pytest.raises(ScenarioError) as info:
        Scenario.from_str("[friction]\ncn = -2.0\n", source="mine.toml")
    assert "friction.cn" in str(info.value) and "mine.toml" in str(info.value)
    assert info.value.source.startswith("mine.toml")
    with pytest.raises(ValueError, match="did you mean") as info:
        Scenario.from_str("[friction]\ncnn = 2.0\n")
    assert "friction.cn" in str(info.value)
    with pytest.raises(ValueError):
        Scenario.from_str("[friction\n")


def test_bad_file(tmp_path):
    with pytest.raises(FileNotFoundError):
        Scenario.from_toml(tmp_path / "absent.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[robot]\nlinks = 0\n")
    with pytest.raises(ValueError, match="robot.links"):
        Scenario.from_toml(bad)
    with pytest.raises(ValueError, match="robot.links"):
        snake_rs.run(bad)
    with pytest.raises(ValueError, match="robot.links"):
        snake_rs.Simulator(str(bad))


def test_run_and_simulator_reject_bad_overrides_and_arguments():
    with pytest.raises(ValueError, match="friction.ct"):
        snake_rs.run(Scenario.paper(), {"friction.ct": -0.5})
    with pytest.raises(ValueError, match="friction.ct"):
        snake_rs.Simulator(Scenario.paper(), {"friction.ct": -0.5})
    with pytest.raises(TypeError):
        snake_rs.run(42)


def test_get_unknown_key():
    with pytest.raises(ValueError, match="unknown key"):
        Scenario.paper()["friction.nope"]


def test_output_times_and_gait_period():
    s = Scenario.paper().with_overrides({"simulation.duration": 1.05, "simulation.output_interval": 0.1})
    t = s.output_times()
    assert t[0] == 0.0 and t[-1] == 1.05 and len(t) == 12
    assert math.isclose(Scenario.paper().gait_period, 2 * math.pi / 3)


def test_overrides_are_taken_together():
    """Raising duration and output interval together works in either
    order, though the interval alone is longer than the duration."""
    big = {"simulation.duration": 1.0e6, "simulation.output_interval": 1000.0}
    a = Scenario.paper().with_overrides(big)
    b = Scenario.paper().with_overrides(dict(reversed(list(big.items()))))
    c = Scenario.paper().with_overrides(["simulation.duration=1e6", "simulation.output_interval=1000"])
    assert a == b == c and a.duration == 1.0e6
    # Overrides of one key keep their order: the last wins.
    assert Scenario.paper().with_overrides(["friction.cn=1", "friction.cn=2"])["friction.cn"] == 2.0
    # A combination that is invalid in the end is still refused, naming the key.
    with pytest.raises(ValueError, match="simulation.output_interval"):
        Scenario.paper().with_overrides({"simulation.output_interval": 1000.0})
