"""The fastest gait of the paper's robot, found by pycma driving snake_rs.

pycma (``cma``) owns the search: each generation it *asks* for a
population of candidate gaits, ``snake_rs.evaluate_many`` runs the whole
population in one call (in parallel in Rust, the interpreter lock
released), and pycma is *told* their fitness. The same pattern works with
the ``cmaes`` package or Optuna's ``CmaEsSampler``; ``snake_rs.optimize``
runs the whole loop in Rust instead (see docs/optimization-python.md).

The search is over the serpenoid gait's amplitude α and phase shift β
(``--omega`` adds the angular frequency ω), in a box normalised to
[0, 1] per parameter so that one σ fits all of them; it starts from the
paper's gait (α = 30°, ω = 3 rad/s, β = 60°). The objective is the mean
forward velocity over the metrics window (maximised: pycma minimises its
negative). A failed run (none in this box, but an optimiser must expect
them) is given a fitness worse than any real gait. Candidates run a
shortened scenario (``--duration``, default 20 s); the best gait is then
run for the paper's full 60 s and compared with the paper's 13.3 cm/s.

    pip install cma ./crates/snake-py
    python examples/optimize_with_pycma.py                 # a few seconds
    python examples/optimize_with_pycma.py --omega --max-evaluations 120

Run with ``--help`` for the options.
"""

from __future__ import annotations

import argparse
import time
from typing import List, Sequence, Tuple

import numpy as np

try:
    import cma
except ImportError as error:  # pragma: no cover
    raise SystemExit("this example needs pycma: pip install cma") from error

import snake_rs

#: The paper's mean forward velocity of its gait (m/s), Baysal & Altas 2020.
PAPER_SPEED = 0.133

#: (key, min, max) of each searched parameter.
ALPHA = ("gait.amplitude_deg", 5.0, 90.0)
OMEGA = ("gait.angular_frequency", 0.5, 6.0)
BETA = ("gait.phase_shift_deg", 10.0, 120.0)

#: Fitness of a failed run (m/s; worse than any forward speed).
FAILED_FITNESS = 10.0


def box(with_omega: bool) -> List[Tuple[str, float, float]]:
    """The searched parameters: (α, β), or (α, ω, β)."""
    return [ALPHA, OMEGA, BETA] if with_omega else [ALPHA, BETA]


def to_values(u: np.ndarray, params: Sequence[Tuple[str, float, float]]) -> np.ndarray:
    """Normalised coordinates u ∈ [0, 1]ᵏ (rows) to parameter values."""
    lo = np.array([p[1] for p in params])
    hi = np.array([p[2] for p in params])
    return lo + np.clip(u, 0.0, 1.0) * (hi - lo)


def to_unit(x: Sequence[float], params: Sequence[Tuple[str, float, float]]) -> np.ndarray:
    """Parameter values to normalised coordinates."""
    lo = np.array([p[1] for p in params])
    hi = np.array([p[2] for p in params])
    return (np.asarray(x, dtype=float) - lo) / (hi - lo)


def speeds(scenario: snake_rs.Scenario, keys: Sequence[str], values: np.ndarray,
           threads=None) -> np.ndarray:
    """Mean forward velocity (m/s) of every row of ``values``, one
    ``evaluate_many`` call; NaN-free: a failed run gives -FAILED_FITNESS."""
    table = snake_rs.evaluate_many(scenario, keys, values, threads=threads)
    v = table["mean_forward_velocity"]  # a masked array if a run failed
    return np.ma.filled(np.ma.asarray(v, dtype=float), -FAILED_FITNESS)


def optimize(
    scenario: snake_rs.Scenario,
    params: Sequence[Tuple[str, float, float]],
    start: Sequence[float],
    max_evaluations: int,
    popsize: int,
    seed: int,
    threads=None,
    verbose: bool = True,
):
    """pycma's ask/tell loop over ``params`` from ``start`` (values).
    Returns (best values, best speed in m/s, evaluations, history of the
    best speed per generation)."""
    keys = [p[0] for p in params]
    es = cma.CMAEvolutionStrategy(
        to_unit(start, params).tolist(),
        0.3,
        {
            "bounds": [0.0, 1.0],  # pycma's BoundTransform keeps u in [0, 1]
            "popsize": popsize,
            "seed": seed,
            "maxfevals": max_evaluations,
            "verbose": -9,
        },
    )
    best_x, best_v, history = None, -np.inf, []
    while not es.stop():
        us = es.ask()
        values = to_values(np.array(us), params)
        v = speeds(scenario, keys, values, threads)
        es.tell(us, (-v).tolist())
        i = int(np.argmax(v))
        if v[i] > best_v:
            best_x, best_v = values[i], float(v[i])
        history.append(best_v)
        if verbose:
            gait = ", ".join(f"{k.split('.')[1]} = {x:.4g}" for k, x in zip(keys, best_x))
            print(f"generation {es.countiter:3d}: {es.countevals:4d} runs, best "
                  f"{100 * best_v:6.2f} cm/s at {gait}, sigma {es.sigma:.3g}")
    return best_x, best_v, es.countevals, history


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--omega", action="store_true",
                        help="also search the angular frequency ω (default: α and β)")
    parser.add_argument("--max-evaluations", type=int, default=60,
                        help="budget of simulations (default 60)")
    parser.add_argument("--popsize", type=int, default=10,
                        help="population per generation (default 10)")
    parser.add_argument("--seed", type=int, default=1, help="pycma's seed (default 1)")
    parser.add_argument("--duration", type=float, default=20.0,
                        help="simulated seconds per candidate (default 20)")
    parser.add_argument("--threads", type=int, default=None,
                        help="worker threads (default one per core)")
    args = parser.parse_args()

    paper = snake_rs.Scenario.paper()
    short = paper.with_overrides({"simulation.duration": args.duration})
    params = box(args.omega)
    keys = [p[0] for p in params]
    start = [paper[k] for k in keys]

    t0 = time.perf_counter()
    best_x, best_v, runs, _ = optimize(short, params, start, args.max_evaluations,
                                       args.popsize, args.seed, args.threads)
    elapsed = time.perf_counter() - t0

    # The best gait and the paper's, each run for the paper's full 60 s.
    best = paper.with_overrides(dict(zip(keys, (float(x) for x in best_x))))
    v_best = snake_rs.run(best).metrics.mean_forward_velocity
    v_paper = snake_rs.run(paper).metrics.mean_forward_velocity
    gait = ", ".join(f"{k} = {x:.4g}" for k, x in zip(keys, best_x))
    print(f"\n{runs} runs of {args.duration:g} s in {elapsed:.1f} s")
    print(f"best gait: {gait}")
    print(f"best gait speed over 60 s: {100 * v_best:.2f} cm/s")
    print(f"paper's gait (alpha = 30 deg, omega = 3 rad/s, beta = 60 deg): "
          f"{100 * v_paper:.2f} cm/s simulated, {100 * PAPER_SPEED:.1f} cm/s in the paper")
    print(f"ratio to the paper's 13.3 cm/s: {v_best / PAPER_SPEED:.2f}")


if __name__ == "__main__":
    main()
