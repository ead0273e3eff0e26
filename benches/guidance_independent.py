#!/usr/bin/env python3
"""An independent check of guidance (docs/model.md, "Heading control and
path following"): the paper robot in the joint form with heading control
or LOS path following, written from the specification alone (numpy, the
reduced form M(θ)θ̈ = …), integrated by scipy's solve_ivp (DOP853) with the
segment switches as terminal events (s − L_k rising), restarted from each
event. It runs `snake-cli run configs/paper.toml --set …` on the same
case at the same tight tolerances and prints the largest differences of
the CM, the link angles and the cross-track error on the output grid, and
of the switch times. It is not part of the product.

    python3 benches/guidance_independent.py [--cli target/release/snake-cli]
        [--case corner|line|heading|all] [--rtol 1e-11] [--atol 1e-12]

Exits 1 if a difference exceeds --tolerance (default 1e-6).
"""

import argparse
import csv
import io
import subprocess
import sys
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

REPO = Path(__file__).resolve().parent.parent

# The paper's robot, friction and controller; Liljebäck's joint-form gait.
N, L, M, J = 5, 0.14, 1.0, 0.0065
CT, CN = 0.5, 3.0
ALPHA, OMEGA, BETA = np.radians(30.0), 3.0, np.radians(60.0)
KP, KD = 100.0, 1.0

CASES = {
    # name: (--set overrides for the CLI, guidance for this script, duration)
    "heading": (
        ["guidance.kind=heading", "guidance.heading_deg=60"],
        dict(kind="heading", heading=np.radians(60.0)),
        20.0,
    ),
    "line": (
        ["guidance.kind=path", "guidance.waypoints=[[0,0],[20,0]]", "initial.py=0.5"],
        dict(kind="path", points=[[0.0, 0.0], [20.0, 0.0]], py0=0.5),
        30.0,
    ),
    "corner": (
        ["guidance.kind=path", "guidance.waypoints=[[0,0],[1,0],[1,3]]", "initial.py=0.2"],
        dict(kind="path", points=[[0.0, 0.0], [1.0, 0.0], [1.0, 3.0]], py0=0.2),
        30.0,
    ),
}


def wrap(a):
    """Into (−π, π]."""
    w = a - 2.0 * np.pi * np.round(a / (2.0 * np.pi))
    return w + 2.0 * np.pi if w <= -np.pi else w


class Guided:
    def __init__(self, g, gain=1.0, max_offset=np.radians(30.0), lookahead=2 * N * L):
        A = np.zeros((N - 1, N))
        D = np.zeros((N - 1, N))
        for i in range(N - 1):
            A[i, i] = A[i, i + 1] = 1.0
            D[i, i], D[i, i + 1] = 1.0, -1.0
        G = np.linalg.inv(D @ D.T)
        self.D, self.K, self.V = D, A.T @ G @ D, A.T @ G @ A
        self.g, self.gain, self.max_offset, self.delta = g, gain, max_offset, lookahead
        self.k = 0
        if g["kind"] == "path":
            p = np.asarray(g["points"], float)
            d = np.diff(p, axis=0)
            self.start, self.length = p[:-1], np.hypot(d[:, 0], d[:, 1])
            self.psi = np.arctan2(d[:, 1], d[:, 0])

    def along_cross(self, k, px, py):
        dx, dy = px - self.start[k, 0], py - self.start[k, 1]
        c, s = np.cos(self.psi[k]), np.sin(self.psi[k])
        return dx * c + dy * s, -dx * s + dy * c

    def advance(self, px, py):
        """k moves on while s ≥ L_k and k is not the last segment."""
        while self.k + 1 < len(self.length) and self.along_cross(self.k, px, py)[0] >= self.length[self.k]:
            self.k += 1

    def reference(self, px, py):
        if self.g["kind"] == "heading":
            return self.g["heading"], 0.0
        _, e = self.along_cross(self.k, px, py)
        return self.psi[self.k] - np.arctan(e / self.delta), e

    def offset(self, theta, px, py):
        ref, _ = self.reference(px, py)
        return np.clip(self.gain * wrap(theta.mean() - ref), -self.max_offset, self.max_offset)

    def rhs(self, t, x):
        n = N
        theta, px, py = x[:n], x[n], x[n + 1]
        dtheta, vx, vy = x[n + 2 : 2 * n + 2], x[2 * n + 2], x[2 * n + 3]
        s, c = np.sin(theta), np.cos(theta)
        Xd = L * self.K.T @ (s * dtheta) + vx
        Yd = -L * self.K.T @ (c * dtheta) + vy
        fx = -((CT * c**2 + CN * s**2) * Xd + (CT - CN) * s * c * Yd)
        fy = -((CT - CN) * s * c * Xd + (CT * s**2 + CN * c**2) * Yd)
        tau = -CN * J * dtheta
        # Joint-form serpenoid with the guidance offset φ0 in place of γ.
        phi0 = self.offset(theta, px, py)
        phi_ref = ALPHA * np.sin(OMEGA * t + np.arange(n - 1) * BETA) + phi0
        u = KP * (phi_ref - self.D @ theta) - KD * (self.D @ dtheta)
        ml2 = M * L * L
        V = self.V
        Mm = J * np.eye(n) + ml2 * (s[:, None] * V * s[None, :] + c[:, None] * V * c[None, :])
        W = ml2 * (s[:, None] * V * c[None, :] - c[:, None] * V * s[None, :])
        b = self.D.T @ u + tau + L * s * (self.K @ fx) - L * c * (self.K @ fy) - W @ dtheta**2
        dx = np.empty_like(x)
        dx[:n] = dtheta
        dx[n], dx[n + 1] = vx, vy
        dx[n + 2 : 2 * n + 2] = np.linalg.solve(Mm, b)
        dx[2 * n + 2] = fx.sum() / (n * M)
        dx[2 * n + 3] = fy.sum() / (n * M)
        return dx


def simulate(g, duration, rtol, atol, dt=0.1):
    model = Guided(g)
    x = np.zeros(2 * N + 4)
    x[N + 1] = g.get("py0", 0.0)
    grid = np.linspace(0.0, duration, int(round(duration / dt)) + 1)
    rows, switches, t0 = {}, [], 0.0
    if g["kind"] == "path":
        model.advance(x[N], x[N + 1])
    while True:
        k = model.k
        events = []
        if g["kind"] == "path" and k + 1 < len(model.length):
            ev = lambda t, y, k=k: model.along_cross(k, y[N], y[N + 1])[0] - model.length[k]
            ev.terminal, ev.direction = True, 1.0
            events = [ev]
        sol = solve_ivp(model.rhs, (t0, duration), x, method="DOP853", rtol=rtol, atol=atol,
                        dense_output=True, events=events or None)
        t_end = sol.t[-1]
        for t in grid[(grid >= t0) & (grid <= t_end)]:
            if t in rows and t != t0:
                continue
            y = sol.sol(t)
            ref, e = model.reference(y[N], y[N + 1])
            rows[t] = (y.copy(), e, model.k)
        if sol.status == 1:  # a switch
            x = sol.y_events[0][0].copy()
            t0 = sol.t_events[0][0]
            switches.append(t0)
            model.k += 1
            model.advance(x[N], x[N + 1])
            continue
        return rows, switches


def cli_run(cli, sets, duration, rtol, atol):
    args = [str(cli), "run", str(REPO / "configs/paper.toml"), "-o", "-",
            "--set", "gait.applied_to=joints", "--set", f"simulation.duration={duration}",
            "--set", "simulation.output_interval=0.1", "--set", f"solver.rtol={rtol}",
            "--set", f"solver.atol={atol}"]
    for s in sets:
        args += ["--set", s]
    done = subprocess.run(args, capture_output=True, text=True)
    if done.returncode != 0:
        sys.exit(done.stderr)
    table = list(csv.DictReader(io.StringIO(done.stdout)))
    events = [line for line in done.stderr.splitlines() if "events" in line]
    return table, events


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cli", default=str(REPO / "target/release/snake-cli"))
    ap.add_argument("--case", default="all", choices=["all", *CASES])
    ap.add_argument("--rtol", type=float, default=1e-11)
    ap.add_argument("--atol", type=float, default=1e-12)
    ap.add_argument("--tolerance", type=float, default=1e-6)
    a = ap.parse_args()
    worst = 0.0
    for name in CASES if a.case == "all" else [a.case]:
        sets, g, duration = CASES[name]
        rows, switches = simulate(g, duration, a.rtol, a.atol)
        table, events = cli_run(a.cli, sets, duration, a.rtol, a.atol)
        d_cm = d_theta = d_e = 0.0
        seg_mismatch = 0
        for r in table:
            t = float(r["t"])
            key = min(rows, key=lambda s: abs(s - t))
            assert abs(key - t) < 1e-9, (t, key)
            y, e, k = rows[key]
            d_cm = max(d_cm, abs(float(r["px"]) - y[N]), abs(float(r["py"]) - y[N + 1]))
            d_theta = max(d_theta, *(abs(float(r[f"theta_{i + 1}"]) - y[i]) for i in range(N)))
            if "cross_track_error" in r:
                d_e = max(d_e, abs(float(r["cross_track_error"]) - e))
                seg_mismatch += int(float(r["segment"]) != k)
        print(f"{name}: {len(table)} rows to t = {duration} s; max |Δ| CM {d_cm:.2e} m, "
              f"θ {d_theta:.2e} rad, e {d_e:.2e} m; segment mismatches {seg_mismatch}; "
              f"scipy switches at {['%.9f' % s for s in switches]}; CLI: {'; '.join(events) or 'no events'}")
        worst = max(worst, d_cm, d_theta, d_e, float(seg_mismatch))
    print(f"largest difference {worst:.2e} (tolerance {a.tolerance:g})")
    sys.exit(0 if worst <= a.tolerance else 1)


if __name__ == "__main__":
    main()
