#!/usr/bin/env python3
"""`solver.method = dopri5 | stiff | auto` as a user runs them, against an
independent tight reference, in one run (issue 13, "How it will be judged").

For each case the whole `snake-cli run SCENARIO --set solver.method=M`
process (parse, simulate, write the full CSV) is timed, median of
interleaved rounds, and its CM track (every 0.1 s) is compared with a
reference computed here by numpy/scipy from the model's equations
(the reduced form M(θ)θ̈ = …, written from docs/model.md, not from the Rust
code) with DOP853 at rtol 1e-12, atol 1e-14. scipy's own RK45 and Radau
at the scenario's tolerances run in the same command, so the ratios to them
are measured minutes apart on the same machine.

    python3 benches/stiff_judge.py                     # every case
    python3 benches/stiff_judge.py paper stiff-gains   # some cases
    python3 benches/stiff_judge.py --rounds 15 --no-scipy-timing

Cases: `paper` (configs/paper.toml, 60 s), `stiff-gains` (kp = 1000,
kd = 10, 20 s), `coulomb` (Coulomb friction, ε = 1e-3 m/s, 5 s). Needs
numpy and scipy (not in the test requirements: a bench, not a CI test) and
a release build of snake-cli (`cargo build --release -p snake-cli`; found
in $CARGO_TARGET_DIR or target/, or given with --cli). References are
cached in target/stiff-judge/.
"""

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

ROOT = Path(__file__).resolve().parent.parent

# The paper's parameters (configs/paper.toml); a case overrides some.
PAPER = dict(
    n=5, l=0.14, m=1.0, J=0.0065, friction="viscous", ct=0.5, cn=3.0,
    mu_t=0.1, mu_n=0.5, g=9.81, eps=1e-3,
    alpha=np.radians(30.0), omega=3.0, beta=np.radians(60.0), gamma=0.0,
    kp=100.0, kd=1.0, rtol=1e-3, atol=1e-6,
)

CASES = {
    "paper": dict(duration=60.0, params={}, overrides=[]),
    "stiff-gains": dict(
        duration=20.0,
        params=dict(kp=1000.0, kd=10.0),
        overrides=["controller.kp=1000", "controller.kd=10", "simulation.duration=20"],
    ),
    "coulomb": dict(
        duration=5.0,
        params=dict(friction="coulomb", eps=1e-3),
        overrides=[
            "friction.model=coulomb",
            "friction.smoothing_velocity=1e-3",
            "simulation.duration=5",
        ],
    ),
}

METHODS = ["dopri5", "stiff", "auto"]


sys.path.insert(0, str(Path(__file__).resolve().parent))
import scipy_baseline  # noqa: E402  (the paper's model; its A, D, K, V)


class Snake(scipy_baseline.Snake):
    """The reduced model with the serpenoid on the link angles and the PD
    law u = kp (φ_ref − φ) − kd φ̇ (benches/scipy_baseline.py's), with
    viscous (and the link torque τ_R = −cn J θ̇) or smoothed Coulomb
    friction (no link torque)."""

    def friction(self, s, c, Xd, Yd):
        p = self.p
        if p["friction"] == "viscous":
            ct, cn = p["ct"], p["cn"]
            fx = -((ct * c**2 + cn * s**2) * Xd + (ct - cn) * s * c * Yd)
            fy = -((ct - cn) * s * c * Xd + (ct * s**2 + cn * c**2) * Yd)
            return fx, fy, cn
        # Link frame: v_t along the link, v_n across it; f = R diag(f_t, f_n).
        vt = Xd * c + Yd * s
        vn = -Xd * s + Yd * c
        w = p["m"] * p["g"]
        ft = -w * p["mu_t"] * np.tanh(vt / p["eps"])
        fn = -w * p["mu_n"] * np.tanh(vn / p["eps"])
        return ft * c - fn * s, ft * s + fn * c, 0.0

    def rhs(self, t, x):
        self.nfev += 1
        p, n = self.p, self.n
        l, m, J = p["l"], p["m"], p["J"]
        theta = x[:n]
        dtheta = x[n + 2 : 2 * n + 2]
        vx, vy = x[2 * n + 2], x[2 * n + 3]
        s, c = np.sin(theta), np.cos(theta)
        Xd = l * self.K.T @ (s * dtheta) + vx
        Yd = -l * self.K.T @ (c * dtheta) + vy
        fx, fy, c_theta = self.friction(s, c, Xd, Yd)
        theta_ref = p["alpha"] * np.sin(p["omega"] * t + self.phase) + p["gamma"]
        u = p["kp"] * (self.D @ theta_ref - self.D @ theta) - p["kd"] * (self.D @ dtheta)
        ml2 = m * l * l
        V = self.V
        M = J * np.eye(n) + ml2 * (s[:, None] * V * s[None, :] + c[:, None] * V * c[None, :])
        W = ml2 * (s[:, None] * V * c[None, :] - c[:, None] * V * s[None, :])
        r = (
            self.D.T @ u
            - c_theta * J * dtheta
            + l * s * (self.K @ fx)
            - l * c * (self.K @ fy)
            - W @ (dtheta**2)
        )
        dx = np.empty_like(x)
        dx[:n] = dtheta
        dx[n], dx[n + 1] = vx, vy
        dx[n + 2 : 2 * n + 2] = np.linalg.solve(M, r)
        dx[2 * n + 2] = fx.sum() / (n * m)
        dx[2 * n + 3] = fy.sum() / (n * m)
        return dx


def scipy_solve(case, method, rtol, atol):
    c = CASES[case]
    p = dict(PAPER, **c["params"])
    snake = Snake(p)
    t_eval = np.linspace(0.0, c["duration"], int(round(c["duration"] / 0.1)) + 1)
    start = time.process_time()
    with warnings.catch_warnings():
        # Radau's finite-difference Jacobian overflows its increment factor
        # on the CM position columns (they are exactly zero) and warns.
        warnings.simplefilter("ignore", RuntimeWarning)
        sol = solve_ivp(
            snake.rhs, (0.0, c["duration"]), np.zeros(2 * p["n"] + 4),
            method=method, rtol=rtol, atol=atol, t_eval=t_eval,
        )
    cpu = time.process_time() - start
    if not sol.success:
        sys.exit(f"stiff_judge: scipy {method} failed on {case}: {sol.message}")
    n = p["n"]
    track = np.stack([sol.y[n], sol.y[n + 1]], axis=1)
    return dict(
        track=track, cpu=cpu, nfev=sol.nfev, njev=sol.njev, nlu=sol.nlu,
    )


def reference(case):
    cache = ROOT / "target" / "stiff-judge" / f"reference-{case}.npy"
    if cache.exists():
        return np.load(cache)
    print(f"[{case}] reference: scipy DOP853 at rtol 1e-12 (once, cached in {cache})", file=sys.stderr)
    track = scipy_solve(case, "DOP853", 1e-12, 1e-14)["track"]
    cache.parent.mkdir(parents=True, exist_ok=True)
    np.save(cache, track)
    return track


def find_cli(given):
    if given:
        return given
    target = os.environ.get("CARGO_TARGET_DIR") or str(ROOT / "target")
    cli = Path(target) / "release" / "snake-cli"
    if not cli.exists():
        sys.exit(f"stiff_judge: no {cli}; run `cargo build --release -p snake-cli` or pass --cli")
    return str(cli)


def cli_run(cli, case, method, out):
    """One whole process; returns (wall s, CPU s, summary text)."""
    args = [cli, "run", str(ROOT / "configs" / "paper.toml"), "-o", out]
    for o in CASES[case]["overrides"] + [f"solver.method={method}"]:
        args += ["--set", o]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    done = subprocess.run(args, capture_output=True, text=True)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if done.returncode != 0:
        sys.exit(f"stiff_judge: {' '.join(args)} failed:\n{done.stderr}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu, done.stderr


def cli_track(path, duration):
    data = np.genfromtxt(path, delimiter=",", names=True)
    t = data["t"]
    want = np.linspace(0.0, duration, int(round(duration / 0.1)) + 1)
    idx = np.searchsorted(t, want - 1e-9)
    if np.max(np.abs(t[idx] - want)) > 1e-9:
        sys.exit(f"stiff_judge: {path} has no rows at every 0.1 s")
    return np.stack([data["px"][idx], data["py"][idx]], axis=1)


def cm_error(track, ref):
    return float(np.max(np.hypot(track[:, 0] - ref[:, 0], track[:, 1] - ref[:, 1])))


def summary_line(text, key):
    for line in text.splitlines():
        if line.strip().startswith(key):
            return line.strip()
    return ""


def judge(case, cli, rounds, scipy_timing):
    c = CASES[case]
    ref = reference(case)
    print(f"\n== {case}: {c['duration']:g} s, rtol 1e-3, atol 1e-6; "
          f"snake-cli run configs/paper.toml {' '.join('--set ' + o for o in c['overrides'])} "
          f"--set solver.method=M (whole process, full CSV), median of {rounds} interleaved rounds")
    walls = {m: [] for m in METHODS}
    cpus = {m: [] for m in METHODS}
    info = {}
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(rounds):
            for m in METHODS:
                out = os.path.join(tmp, f"{m}.csv")
                wall, cpu, text = cli_run(cli, case, m, out)
                walls[m].append(wall)
                cpus[m].append(cpu)
                if r == 0:
                    info[m] = (cm_error(cli_track(out, c["duration"]), ref), text)
    wall_dp = statistics.median(walls["dopri5"])
    cpu_dp = statistics.median(cpus["dopri5"])
    print(f"{'method':<8} {'wall ms':>9} {'CPU ms':>9} {'speed (wall)':>13} {'speed (CPU)':>12} "
          f"{'CM error m':>11}  steps")
    for m in METHODS:
        err, text = info[m]
        wall, cpu = statistics.median(walls[m]), statistics.median(cpus[m])
        steps = summary_line(text, "steps:").replace("steps: ", "")
        print(f"{m:<8} {1e3 * wall:9.2f} {1e3 * cpu:9.2f} {wall_dp / wall:12.2f}× "
              f"{cpu_dp / cpu:11.2f}× {err:11.2e}  {steps}")
    dp_err = info["dopri5"][0]
    for m in ("stiff", "auto"):
        err = info[m][0]
        verdict = "no worse than" if err <= dp_err else "WORSE than"
        print(f"  {m}: CM error {err:.2e} m, {verdict} dopri5's {dp_err:.2e} m")
    if scipy_timing:
        for method in ("RK45", "Radau"):
            s = scipy_solve(case, method, PAPER["rtol"], PAPER["atol"])
            err = cm_error(s["track"], ref)
            print(f"scipy {method:<6} CPU {s['cpu']:8.3f} s  RHS {s['nfev']:>7}  Jacobians {s['njev']:>5}  "
                  f"LU {s['nlu']:>5}  CM error {err:.2e} m  "
                  f"(snake-cli stiff is {s['cpu'] / statistics.median(cpus['stiff']):.0f}× faster, "
                  f"dopri5 {s['cpu'] / cpu_dp:.0f}×)")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("cases", nargs="*", help=f"some of {', '.join(CASES)} (default: all)")
    ap.add_argument("--rounds", type=int, default=9)
    ap.add_argument("--cli", help="snake-cli binary (default: the release build)")
    ap.add_argument("--no-scipy-timing", action="store_true",
                    help="skip scipy's RK45 and Radau at the scenario's tolerances")
    a = ap.parse_args()
    unknown = [c for c in a.cases if c not in CASES]
    if unknown:
        ap.error(f"unknown case {unknown[0]!r}; the cases are {', '.join(CASES)}")
    cli = find_cli(a.cli)
    for case in a.cases or list(CASES):
        judge(case, cli, a.rounds, not a.no_scipy_timing)


if __name__ == "__main__":
    main()
