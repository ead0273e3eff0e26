"""snake_rs: the planar wheel-less snake robot of Baysal & Altas (2020)
simulated by the snake-rs Rust core.

* ``Scenario``: a validated scenario (TOML, the CLI's keys and checks).
* ``run(scenario_or_path, overrides=None) -> Result``: a whole run as numpy
  arrays, with metrics, solver statistics and the CLI's CSV.
* ``Simulator(scenario)``: the resumable stepper, with external joint
  torques for Python controllers.
* ``evaluate_many(scenario, keys, X) -> SweepResult``: N points of k numeric
  keys run in parallel, one row of metrics each (for pycma, ``cmaes`` or
  Optuna driven from Python); ``optimize(path or keywords) ->
  OptimizationResult``: the CMA-ES of ``snake-cli optimize``.
* ``ScenarioError`` (a ValueError) and ``SimulationError`` (a RuntimeError).

The compiled core is the private extension module ``snake_rs._native``;
everything public is re-exported here. Pure-Python submodules (for example
optional integrations with other libraries) live beside this file.
"""

from . import _native
from ._native import *  # noqa: F401,F403  (the public API, listed in _native.__all__)
from ._native import __version__  # noqa: F401

__all__ = list(_native.__all__)
__doc__ = _native.__doc__ if _native.__doc__ else __doc__

# Gymnasium environments (snake_rs.gym): registered only when gymnasium is
# installed, so that `import snake_rs` works without it.
try:
    import gymnasium as _gymnasium  # noqa: F401
except ImportError:
    pass
else:
    from .gym import register_envs as _register_envs

    _register_envs()
    del _register_envs, _gymnasium
