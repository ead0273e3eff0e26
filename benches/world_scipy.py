#!/usr/bin/env python3
"""The peg-lattice scenario (configs/peg_lattice.toml) in numpy/scipy, timed
beside `snake-cli run` of the same scenario in one command (issue 26).

The equations are those of docs/model.md ("The world"): the reduced form of
benches/scipy_baseline.py with, on each link, the contact forces of the pegs
(capsule links of radius r, Hunt–Crossley normal force
f_n = max(0, k δ (1 + c δ̇)), smoothed-Coulomb tangential force
f_t = −μ_o f_n tanh(v_s/ε), applied at the contact point: a force at the
CM and a torque about it). It is written from the documentation, not from
the Rust code, and integrated with scipy.integrate.solve_ivp(method="RK45")
at the scenario's tolerances. The pegs near the snake come from a uniform
grid (cells of 0.5 m), so a right-hand side tests some twenty pegs, not all
6,741.

Two parts, both printed as `key value` lines:

* timing: the whole run (60 s, rtol 1e-3, atol 1e-6) on both sides, CPU
  seconds (the CLI's as a child process: `snake-cli run --summary-only`,
  the best of --repeat runs; scipy's one run), and their ratio;
* check: both sides at rtol 1e-10, atol 1e-12 over the first --check
  seconds (the lattice run is chaotic over 60 s: at rtol 1e-3 and 1e-10
  our own final CMs are 1.8 m apart, so the end of the long run is no
  test), and the distance between their final CMs, which must be below
  --tolerance (default 1e-6 m, that of the issue's hidden references).

    python3 benches/world_scipy.py                 # 60-s timing, 4-s check
    python3 benches/world_scipy.py --smoke         # 2-s timing, 1-s check

It needs numpy and scipy and a release build of the CLI
(`cargo build --release -p snake-cli`; --cli names another binary).
Exits non-zero when the check fails.
"""

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
import tomllib

import numpy as np
from scipy.integrate import solve_ivp

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from scipy_baseline import PAPER, Snake  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CONFIG = os.path.join(ROOT, "configs", "peg_lattice.toml")


def lattice(spacing, radius, x, y, stagger):
    """Peg centres x_min + a·spacing (+ spacing/2 on odd rows when
    staggered), y_min + b·spacing, inside the box."""
    centres = []
    rows = int(np.floor((y[1] - y[0]) / spacing + 1e-9)) + 1
    for b in range(rows):
        shift = 0.5 * spacing if stagger and b % 2 == 1 else 0.0
        cols = np.floor((x[1] - x[0] - shift) / spacing + 1e-9)
        for a in range(int(cols) + 1):
            centres.append((x[0] + shift + a * spacing, y[0] + b * spacing))
    c = np.array(centres)
    return c, np.full(len(c), radius)


class PegGrid:
    """A uniform grid of the pegs' centres: the pegs in the cells that a box
    overlaps."""

    def __init__(self, centres, cell):
        self.cell = cell
        self.lo = centres.min(axis=0)
        ij = np.floor((centres - self.lo) / cell).astype(int)
        self.nx, self.ny = ij.max(axis=0) + 1
        key = ij[:, 1] * self.nx + ij[:, 0]
        self.order = np.argsort(key, kind="stable")
        self.start = np.searchsorted(key[self.order], np.arange(self.nx * self.ny + 1))

    def near(self, lo, hi):
        i0, j0 = np.floor((lo - self.lo) / self.cell).astype(int)
        i1, j1 = np.floor((hi - self.lo) / self.cell).astype(int)
        i0, i1 = max(i0, 0), min(i1, self.nx - 1)
        j0, j1 = max(j0, 0), min(j1, self.ny - 1)
        if i0 > i1 or j0 > j1:
            return self.order[:0]
        parts = [
            self.order[self.start[j * self.nx + i0] : self.start[j * self.nx + i1 + 1]]
            for j in range(j0, j1 + 1)
        ]
        return np.concatenate(parts)


class PegSnake(Snake):
    """The paper's snake (scipy_baseline.Snake) among circular pegs."""

    def __init__(self, p, centres, radii, r, k, c, mu, eps):
        super().__init__(p)
        self.centres, self.radii = centres, radii
        self.r, self.k, self.c, self.mu, self.eps = r, k, c, mu, eps
        self.grid = PegGrid(centres, 0.5)
        self.reach = r + radii.max()

    def loads(self, theta, s, c, dtheta, x, Xd, Yd):
        n, l, r = self.n, self.p["l"], self.r
        # Link CMs: X = −lKᵀcos θ + e px, Y = −lKᵀsin θ + e py.
        X = -l * self.KT @ c + x[n]
        Y = -l * self.KT @ s + x[n + 1]
        ends_x = np.concatenate((X - l * c, X + l * c))
        ends_y = np.concatenate((Y - l * s, Y + l * s))
        lo = np.array((ends_x.min(), ends_y.min())) - self.reach
        hi = np.array((ends_x.max(), ends_y.max())) + self.reach
        near = self.grid.near(lo, hi)
        zero = np.zeros(n)
        if near.size == 0:
            return zero, zero, zero
        C = self.centres[near]  # (m, 2)
        R = self.radii[near]
        # Closest point on each link's axis to each peg: (n, m).
        rel_x = C[None, :, 0] - X[:, None]
        rel_y = C[None, :, 1] - Y[:, None]
        along = np.clip(rel_x * c[:, None] + rel_y * s[:, None], -l, l)
        qx = X[:, None] + along * c[:, None]
        qy = Y[:, None] + along * s[:, None]
        dx, dy = qx - C[None, :, 0], qy - C[None, :, 1]
        d = np.hypot(dx, dy)
        delta = R[None, :] + r - d
        hit = delta > 0.0
        if not hit.any():
            return zero, zero, zero
        li, _ = np.nonzero(hit)
        delta, d, dx, dy = delta[hit], d[hit], dx[hit], dy[hit]
        qx, qy = qx[hit], qy[hit]
        safe = np.where(d > 0.0, d, 1.0)
        # ν from the peg towards the link (the link's normal if d = 0).
        nu_x = np.where(d > 0.0, dx / safe, -s[li])
        nu_y = np.where(d > 0.0, dy / safe, c[li])
        arm_x = qx - r * nu_x - X[li]
        arm_y = qy - r * nu_y - Y[li]
        vc_x = Xd[li] - dtheta[li] * arm_y
        vc_y = Yd[li] + dtheta[li] * arm_x
        delta_rate = -(vc_x * nu_x + vc_y * nu_y)
        fn = np.maximum(0.0, self.k * delta * (1.0 + self.c * delta_rate))
        tau_x, tau_y = -nu_y, nu_x
        ft = -self.mu * fn * np.tanh((vc_x * tau_x + vc_y * tau_y) / self.eps)
        fx = fn * nu_x + ft * tau_x
        fy = fn * nu_y + ft * tau_y
        torque = arm_x * fy - arm_y * fx
        return (
            np.bincount(li, fx, n),
            np.bincount(li, fy, n),
            np.bincount(li, torque, n),
        )


def scenario():
    with open(CONFIG, "rb") as f:
        cfg = tomllib.load(f)
    lat = cfg["obstacles"]["lattice"]
    centres, radii = lattice(lat["spacing"], lat["radius"], lat["x"], lat["y"], lat["stagger"])
    con = cfg.get("contact", {})
    p = dict(PAPER, ct=cfg["friction"]["ct"], cn=cfg["friction"]["cn"])
    return p, centres, radii, dict(
        r=cfg["robot"]["radius"],
        k=con.get("stiffness", 1e4),
        c=con.get("damping", 5.0),
        mu=con.get("friction", 0.0),
        eps=cfg["friction"].get("smoothing_velocity", 1e-3),
    )


def scipy_run(duration, rtol, atol):
    """Final CM, CPU seconds and RHS evaluations of one solve_ivp run."""
    p, centres, radii, law = scenario()
    snake = PegSnake(p, centres, radii, **law)
    x0 = np.zeros(2 * snake.n + 4)
    start = time.process_time()
    sol = solve_ivp(snake.rhs, (0.0, duration), x0, method="RK45", rtol=rtol, atol=atol)
    elapsed = time.process_time() - start
    if not sol.success:
        sys.exit(f"solve_ivp failed: {sol.message}")
    n = snake.n
    return (sol.y[n, -1], sol.y[n + 1, -1]), elapsed, snake.nfev


def child_cpu():
    u = resource.getrusage(resource.RUSAGE_CHILDREN)
    return u.ru_utime + u.ru_stime


def ours(cli, duration, rtol=None, atol=None):
    """Final CM (from the CSV's last row) and CPU seconds of one CLI run."""
    args = [cli, "run", CONFIG, "--set", f"simulation.duration={duration}"]
    if rtol is not None:
        args += ["--set", f"solver.rtol={rtol}", "--set", f"solver.atol={atol}"]
    with tempfile.TemporaryDirectory() as tmp:
        csv = os.path.join(tmp, "run.csv")
        before = child_cpu()
        subprocess.run(args + ["-o", csv], check=True, capture_output=True)
        cpu = child_cpu() - before
        with open(csv) as f:
            header = f.readline().strip().split(",")
            last = f.readlines()[-1].strip().split(",")
    row = dict(zip(header, last))
    return (float(row["px"]), float(row["py"])), cpu


def ours_timed(cli, duration, repeat):
    """The best CPU seconds of `repeat` summary-only runs."""
    best = float("inf")
    for _ in range(repeat):
        before = child_cpu()
        subprocess.run(
            [cli, "run", CONFIG, "--set", f"simulation.duration={duration}", "--summary-only"],
            check=True,
            capture_output=True,
        )
        best = min(best, child_cpu() - before)
    return best


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    target = os.environ.get("CARGO_TARGET_DIR", os.path.join(ROOT, "target"))
    ap.add_argument("--cli", default=os.path.join(target, "release", "snake-cli"))
    ap.add_argument("--duration", type=float, default=60.0, help="timed run (s)")
    ap.add_argument("--check", type=float, default=4.0, help="tight-tolerance check (s)")
    ap.add_argument("--tolerance", type=float, default=1e-6, help="final CM agreement (m)")
    ap.add_argument("--repeat", type=int, default=3, help="CLI timing repeats")
    ap.add_argument("--smoke", action="store_true", help="2-s timing, 1-s check")
    a = ap.parse_args()
    if a.smoke:
        # 1 s holds 21 located contact events already.
        a.duration, a.check, a.repeat = 2.0, 1.0, 1
    if not os.access(a.cli, os.X_OK):
        sys.exit(f"world_scipy.py: no CLI at {a.cli} (cargo build --release -p snake-cli)")

    # The check: both sides at tight tolerances over the first seconds.
    cm_ours, _ = ours(a.cli, a.check, 1e-10, 1e-12)
    cm_scipy, _, _ = scipy_run(a.check, 1e-10, 1e-12)
    gap = float(np.hypot(cm_ours[0] - cm_scipy[0], cm_ours[1] - cm_scipy[1]))
    print(f"check_seconds {a.check:g}")
    print(f"check_final_cm_ours {cm_ours[0]:.12f} {cm_ours[1]:.12f}")
    print(f"check_final_cm_scipy {cm_scipy[0]:.12f} {cm_scipy[1]:.12f}")
    print(f"check_cm_distance_m {gap:.3e} (tolerance {a.tolerance:g})")

    # The timing: the scenario's own tolerances.
    t_ours = ours_timed(a.cli, a.duration, a.repeat)
    cm_timed, t_scipy, nfev = scipy_run(a.duration, 1e-3, 1e-6)
    print(f"timed_seconds {a.duration:g}")
    print(f"ours_cpu_seconds {t_ours:.4f}")
    print(f"scipy_cpu_seconds {t_scipy:.4f}")
    print(f"scipy_rhs_evaluations {nfev}")
    print(f"scipy_final_cm {cm_timed[0]:.6f} {cm_timed[1]:.6f}")
    print(f"scipy / ours: {t_scipy / t_ours:.1f}x")
    if not gap <= a.tolerance:
        sys.exit(f"world_scipy.py: final CMs differ by {gap:.3e} m > {a.tolerance:g} m")


if __name__ == "__main__":
    main()
