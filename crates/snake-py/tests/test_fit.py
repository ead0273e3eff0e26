"""snake_rs.fit: the example's fit (file form) equals the CLI's estimates
byte for byte and recovers the truth within its standard errors; the
keyword form with the data as arrays; bad input raises before running."""

import os
import pathlib
import subprocess
import tempfile

import numpy as np
import pytest

import snake_rs

ROOT = pathlib.Path(__file__).resolve().parents[3]
EXAMPLE = ROOT / "examples" / "fit_friction"
CLI = pathlib.Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target")) / "release" / "snake-cli"


def test_example_file_matches_the_cli_and_recovers_the_truth():
    r = snake_rs.fit(str(EXAMPLE / "fit.toml"))
    assert r.names == ["friction.ct", "friction.cn"]
    for key, truth in [("friction.ct", 0.35), ("friction.cn", 4.2)]:
        assert abs(r.estimates[key] - truth) <= 3 * r.std_errors[key]
        lo, hi = r.intervals[key]
        assert lo < r.estimates[key] < hi
    c = r.correlation
    assert c.shape == (2, 2) and c[0, 0] == 1.0 and abs(c[0, 1]) < 1.0
    assert set(r.residual_rms) == {"px", "py", "theta_1", "x_5", "y_5"}
    assert 0.4 < r.residual_rms["theta_1"] < 0.6  # degrees, as declared
    assert r.simulations > 3
    assert "ct = " in r.fitted_toml
    if CLI.exists():
        with tempfile.TemporaryDirectory() as d:
            out = pathlib.Path(d) / "est.csv"
            subprocess.run([str(CLI), "fit", str(EXAMPLE / "fit.toml"), "-o", str(out)],
                           check=True, capture_output=True)
            assert out.read_text() == r.to_csv()


def test_keywords_with_data_as_arrays():
    truth = snake_rs.Scenario.paper().with_overrides({
        "simulation.duration": 3.0, "simulation.output_interval": 0.05,
        "friction.ct": 0.6, "friction.cn": 2.5, "solver.rtol": 1e-10, "solver.atol": 1e-12})
    run = snake_rs.run(truth)
    rng = np.random.default_rng(7)
    data = {"t": run["t"], "px": run["px"] + rng.normal(0, 0.001, len(run["t"])),
            "py": run["py"] + rng.normal(0, 0.001, len(run["t"]))}
    data["px"][5] = np.nan  # a missing sample
    base = snake_rs.Scenario.paper().with_overrides({"simulation.duration": 3.0})
    seen = []
    r = snake_rs.fit(base=base, data=data, columns=["t", "px", "py"],
                     parameters={"friction.ct": {"min": 0.1, "max": 5.0, "scale": "log"},
                                 "friction.cn": (0.5, 20.0)},
                     noise={"px": 0.001, "py": 0.001}, threads=2, progress=seen.append)
    assert seen and seen[-1]["stage"] == "lm"
    assert r.samples == 2 * len(run["t"]) - 1
    for key, t in [("friction.ct", 0.6), ("friction.cn", 2.5)]:
        assert abs(r.estimates[key] - t) <= 3 * r.std_errors[key], (key, r.estimates, r.std_errors)
    assert r.fitted_scenario.to_dict()["friction"]["ct"] == r.estimates["friction.ct"]


def test_bad_input_names_the_column_or_key():
    with pytest.raises(snake_rs.ScenarioError, match="pz"):
        snake_rs.fit(base=snake_rs.Scenario.paper(), data={"t": [0.0, 0.1, 0.2], "px": [0, 0, 0]},
                     columns=["t", "pz"], parameters={"friction.ct": (0.1, 1.0)})
    with pytest.raises(snake_rs.ScenarioError, match="friction.cq"):
        snake_rs.fit(base=snake_rs.Scenario.paper(), data={"t": [0.0, 0.1, 0.2], "px": [0, 0, 0]},
                     columns=["t", "px"], parameters={"friction.cq": (0.1, 1.0)})
    with pytest.raises(snake_rs.ScenarioError, match="increas"):
        snake_rs.fit(base=snake_rs.Scenario.paper(), data={"t": [0.0, 0.2, 0.1], "px": [0, 0, 0]},
                     columns=["t", "px"], parameters={"friction.ct": (0.1, 1.0)})
    with pytest.raises(TypeError):
        snake_rs.fit(str(EXAMPLE / "fit.toml"), columns=["t", "px"])


def test_fit_names_are_public_documented_and_stubbed():
    import importlib.resources
    import inspect

    stub = importlib.resources.files("snake_rs").joinpath("__init__.pyi").read_text()
    missing = []
    for name in ("fit", "FitResult"):
        assert name in snake_rs.__all__, name
        assert f"def {name}(" in stub or f"class {name}:" in stub, name
        obj = getattr(snake_rs, name)
        if not (obj.__doc__ or "").strip():
            missing.append(name)
        if inspect.isclass(obj):
            for attr, member in vars(obj).items():
                if attr.startswith("_"):
                    continue
                if not (getattr(member, "__doc__", None) or "").strip():
                    missing.append(f"{name}.{attr}")
                if f"def {attr}(" not in stub:
                    missing.append(f"stub of {name}.{attr}")
    assert not missing, missing
