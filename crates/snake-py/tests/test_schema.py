"""The JSON Schemas of docs/schema/ (written by `snake-cli schema`), checked
with an independent validator (the `jsonschema` package) on TOML read by
Python's own `tomllib`: every file in configs/ is accepted, a complete
scenario from `snake-cli show` is accepted, and files with an unknown key
or a wrong type are refused."""

import copy
import os
import subprocess
import sys
from pathlib import Path

import pytest

jsonschema = pytest.importorskip("jsonschema")
if sys.version_info < (3, 11):
    pytest.skip("tomllib needs Python 3.11", allow_module_level=True)
import tomllib  # noqa: E402

ROOT = Path(__file__).resolve().parents[3]
SCHEMAS = ROOT / "docs" / "schema"


def validator(kind):
    import json

    schema = json.loads((SCHEMAS / f"{kind}.schema.json").read_text(encoding="utf-8"))
    jsonschema.Draft7Validator.check_schema(schema)
    return jsonschema.Draft7Validator(schema)


def kind_of(doc):
    if "base" not in doc:
        return "scenario"
    return "optimize" if ("maximize" in doc or "minimize" in doc) else "sweep"


def errors(kind, doc):
    return [e.message for e in validator(kind).iter_errors(doc)]


CONFIGS = sorted((ROOT / "configs").glob("*.toml"))


@pytest.mark.parametrize("path", CONFIGS, ids=[p.name for p in CONFIGS])
def test_every_config_is_accepted(path):
    doc = tomllib.loads(path.read_text(encoding="utf-8"))
    assert errors(kind_of(doc), doc) == []


def test_all_three_kinds_are_among_the_configs():
    kinds = {kind_of(tomllib.loads(p.read_text(encoding="utf-8"))) for p in CONFIGS}
    assert kinds == {"scenario", "sweep", "optimize"}


def test_a_complete_scenario_from_show_is_accepted():
    cli = os.environ.get("SNAKE_CLI")
    if not cli:
        pytest.skip("SNAKE_CLI not set (scripts/test-python.sh sets it)")
    text = subprocess.run(
        [cli, "show", str(ROOT / "configs" / "los_course.toml")], capture_output=True, text=True, check=True
    ).stdout
    doc = tomllib.loads(text)
    assert len(doc) >= 8
    assert errors("scenario", doc) == []


PAPER = tomllib.loads((ROOT / "configs" / "paper.toml").read_text(encoding="utf-8"))


def changed(doc, section, key, value):
    doc = copy.deepcopy(doc)
    doc.setdefault(section, {})[key] = value
    return doc


@pytest.mark.parametrize(
    "section,key,value",
    [
        ("robot", "lenght", 0.3),  # unknown key
        ("robot", "links", "five"),  # wrong type
        ("robot", "links", 1),  # below its range
        ("robot", "links", 10.5),  # not an integer
        ("friction", "model", "icy"),  # not one of the names
        ("friction", "cn", -1.0),  # negative
        ("guidance", "stop_at_end", "yes"),  # not a boolean
        ("guidance", "waypoints", [[0.0, 0.0]]),  # too few points
        ("solver", "rtol", 2.0),  # above 1
    ],
)
def test_a_bad_scenario_is_refused(section, key, value):
    assert errors("scenario", changed(PAPER, section, key, value)) != []


def test_an_unknown_section_is_refused():
    doc = copy.deepcopy(PAPER)
    doc["robto"] = {"links": 5}
    assert errors("scenario", doc) != []


def test_bad_study_files_are_refused():
    sweep = tomllib.loads((ROOT / "configs" / "fig9_cn_sweep.toml").read_text(encoding="utf-8"))
    assert errors("sweep", sweep) == []
    assert errors("sweep", {**sweep, "zzz": 1}) != []
    bad = copy.deepcopy(sweep)
    bad["parameter"][0]["key"] = "friction.cm"
    assert errors("sweep", bad) != []
    bad = copy.deepcopy(sweep)
    bad["parameter"][0]["count"] = "ten"
    assert errors("sweep", bad) != []
    assert errors("sweep", {k: v for k, v in sweep.items() if k != "base"}) != []
    opt = tomllib.loads((ROOT / "configs" / "optimize_speed.toml").read_text(encoding="utf-8"))
    assert errors("optimize", opt) == []
    assert errors("optimize", changed(opt, "cmaes", "seed", "one")) != []
    assert errors("optimize", {**opt, "maximize": "speed"}) != []
    assert errors("optimize", {**opt, "constraints": ["peak_torque < 3"]}) != []
