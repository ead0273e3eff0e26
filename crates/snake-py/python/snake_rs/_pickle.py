"""Rebuilders of pickled snake_rs objects (``__reduce__`` points here).

A ``Scenario`` pickles as its TOML text; a run ``Result`` as what it
holds (its scenario, its table of float64 values, metrics, solver
statistics and stop time), so that a result of ``Simulator.record``, a
``torque_fn`` or held torques comes back as the same run, without running
anything; ``Metrics`` and ``SolverStats`` as their ``to_dict()``; a
``Sweep`` as its state text (base scenario, parameters, design); a
``SweepResult`` as its table; an ``OptimizationResult`` as its history
and its best evaluation. A ``Simulator`` does not pickle (TypeError: its
integrator's state is not data). Each rebuild validates again, so a
tampered pickle cannot give an invalid object (but, as with any pickle,
load only pickles you trust).
"""


def scenario(text, source):
    """A Scenario from ``Scenario.to_toml()`` text and its source name."""
    from . import Scenario

    return Scenario.from_str(text, source)


def sweep(state):
    """A Sweep from its state text."""
    from . import Sweep

    return Sweep._from_state(state)


def sweep_result(header, rows, kinds):
    """A SweepResult from its header, rows of text cells and column kinds."""
    from . import SweepResult

    return SweepResult._from_state(header, rows, kinds)


def run_result(scenario, rows, data, metrics, stopped_at, stats):
    """A run Result from its scenario, row count, table (little-endian
    float64 bytes, row-major, the scenario's CSV columns), Metrics (or
    None), stop time (or None) and SolverStats."""
    from . import Result

    return Result._from_state(scenario, rows, data, metrics, stopped_at, stats)


def metrics(values):
    """Metrics from ``Metrics.to_dict()``."""
    from . import Metrics

    return Metrics._from_dict(values)


def solver_stats(values):
    """SolverStats from ``SolverStats.to_dict()``."""
    from . import SolverStats

    return SolverStats._from_dict(values)


def optimization_result(state):
    """An OptimizationResult from its state (see ``OptimizationResult.__reduce__``)."""
    from . import OptimizationResult

    return OptimizationResult._from_state(*state)
