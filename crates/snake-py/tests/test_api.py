"""The module's surface: the names of the issue, docstrings everywhere,
stubs shipped, Ctrl-C honoured."""

import importlib.resources
import inspect
import signal
import sys
import threading
import time

import pytest

import snake_rs

PUBLIC = ["Scenario", "run", "Result", "Metrics", "SolverStats", "Simulator",
          "ScenarioError", "SimulationError", "column_names"]


def test_public_names():
    for name in PUBLIC:
        assert hasattr(snake_rs, name), name
        assert name in snake_rs.__all__
    assert issubclass(snake_rs.ScenarioError, ValueError)
    assert issubclass(snake_rs.SimulationError, RuntimeError)
    assert snake_rs.__version__.count(".") == 2


def test_every_public_function_class_and_method_has_a_docstring():
    missing = []
    assert snake_rs.__doc__ and len(snake_rs.__doc__) > 40
    for name in PUBLIC:
        obj = getattr(snake_rs, name)
        if not (obj.__doc__ or "").strip():
            missing.append(name)
        if inspect.isclass(obj):
            for attr, member in vars(obj).items():
                if attr.startswith("_"):
                    continue
                if not (getattr(member, "__doc__", None) or "").strip():
                    missing.append(f"{name}.{attr}")
    assert not missing, missing


def test_type_stubs_are_installed():
    files = importlib.resources.files("snake_rs")
    assert files.joinpath("py.typed").is_file()
    stub = files.joinpath("__init__.pyi").read_text()
    for name in PUBLIC:
        assert f"{name}" in stub, name


@pytest.mark.skipif(sys.platform == "win32", reason="POSIX signals")
def test_ctrl_c_interrupts_a_long_run():
    endless = snake_rs.Scenario.paper().with_overrides(
        {"simulation.duration": 1.0e6, "simulation.output_interval": 1000.0})
    timer = threading.Timer(0.3, signal.raise_signal, args=(signal.SIGINT,))
    started = time.perf_counter()
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            snake_rs.run(endless)
    finally:
        timer.cancel()
    assert time.perf_counter() - started < 5.0
