#!/usr/bin/env python3
"""A straightforward numpy/scipy implementation of the snake model of
docs/model.md (the reduced form M(θ)θ̈ = …), integrated with
scipy.integrate.solve_ivp(method="RK45").

It is the baseline of the performance comparison (issue 6) and an
independent check of the physics: it is written from docs/model.md alone, not
from the Rust code. It is not part of the product.

    python3 benches/scipy_baseline.py bench [--repeat 3] [--links 5] [--duration 60]
    python3 benches/scipy_baseline.py trajectory --rtol 1e-10 --atol 1e-12 --out cm.csv

`bench` prints `key value` lines (CPU seconds, RHS evaluations, final CM);
`trajectory` writes t, px, py at every 0.1 s.
"""

import argparse
import sys
import time

import numpy as np
from scipy.integrate import solve_ivp

# The paper's scenario (docs/model.md, Tables I and II).
PAPER = dict(
    n=5,
    l=0.14,
    m=1.0,
    J=0.0065,
    ct=0.5,
    cn=3.0,
    alpha=np.radians(30.0),
    omega=3.0,
    beta=np.radians(60.0),
    gamma=0.0,
    kp=100.0,
    kd=1.0,
)


class Snake:
    """The model of docs/model.md with the paper's gait (serpenoid on the link
    angles, eqs. 20-21) and the PD joint controller (eq. 22)."""

    def __init__(self, p):
        self.p = p
        n = p["n"]
        self.n = n
        A = np.zeros((n - 1, n))
        D = np.zeros((n - 1, n))
        for i in range(n - 1):
            A[i, i] = A[i, i + 1] = 1.0
            D[i, i], D[i, i + 1] = 1.0, -1.0
        G = np.linalg.inv(D @ D.T)
        self.D = D
        self.K = A.T @ G @ D  # K = Aᵀ(DDᵀ)⁻¹D
        self.V = A.T @ G @ A  # V = Aᵀ(DDᵀ)⁻¹A
        self.KT = self.K.T
        self.DT = D.T
        self.phase = np.arange(n) * p["beta"]
        self.nfev = 0

    def loads(self, theta, s, c, dtheta, x, Xd, Yd):
        """Extra (fx, fy, τ) per link from the world: none on the paper's
        empty floor."""
        return None

    def rhs(self, t, x):
        self.nfev += 1
        p, n = self.p, self.n
        l, m, J, ct, cn = p["l"], p["m"], p["J"], p["ct"], p["cn"]
        theta = x[:n]
        dtheta = x[n + 2 : 2 * n + 2]
        vx, vy = x[2 * n + 2], x[2 * n + 3]
        s, c = np.sin(theta), np.cos(theta)

        # Link velocities: Ẋ = lKᵀSθ̇ + e ṗx, Ẏ = −lKᵀCθ̇ + e ṗy.
        Xd = l * self.KT @ (s * dtheta) + vx
        Yd = -l * self.KT @ (c * dtheta) + vy
        # Anisotropic viscous friction in the global frame.
        fx = -((ct * c**2 + cn * s**2) * Xd + (ct - cn) * s * c * Yd)
        fy = -((ct - cn) * s * c * Xd + (ct * s**2 + cn * c**2) * Yd)
        tau = -cn * J * dtheta
        extra = self.loads(theta, s, c, dtheta, x, Xd, Yd)
        if extra is not None:
            # A world's forces at the CMs and torques about them
            # (benches/world_scipy.py), added to f_R and τ_R.
            fx, fy, tau = fx + extra[0], fy + extra[1], tau + extra[2]

        # Gait: θ_ref,i = α sin(ωt + (i−1)β) + γ; φ_ref = Dθ_ref. PD control.
        theta_ref = p["alpha"] * np.sin(p["omega"] * t + self.phase) + p["gamma"]
        phi_ref = self.D @ theta_ref
        phi = self.D @ theta
        dphi = self.D @ dtheta
        u = p["kp"] * (phi_ref - phi) - p["kd"] * dphi

        # M θ̈ + W θ̇² − lSK f_Rx + lCK f_Ry − τ_R = Dᵀu.
        ml2 = m * l * l
        V = self.V
        M = J * np.eye(n) + ml2 * (s[:, None] * V * s[None, :] + c[:, None] * V * c[None, :])
        W = ml2 * (s[:, None] * V * c[None, :] - c[:, None] * V * s[None, :])
        rhs = (
            self.DT @ u
            + tau
            + l * s * (self.K @ fx)
            - l * c * (self.K @ fy)
            - W @ (dtheta**2)
        )
        ddtheta = np.linalg.solve(M, rhs)

        dx = np.empty_like(x)
        dx[:n] = dtheta
        dx[n] = vx
        dx[n + 1] = vy
        dx[n + 2 : 2 * n + 2] = ddtheta
        dx[2 * n + 2] = fx.sum() / (n * m)
        dx[2 * n + 3] = fy.sum() / (n * m)
        return dx


def solve(links, duration, rtol, atol, t_eval=None):
    p = dict(PAPER, n=links)
    snake = Snake(p)
    x0 = np.zeros(2 * links + 4)
    # CPU time of this process: on a shared machine wall time mostly
    # measures the other work (the Rust side measures its CPU time too).
    start = time.process_time()
    sol = solve_ivp(
        snake.rhs, (0.0, duration), x0, method="RK45", rtol=rtol, atol=atol, t_eval=t_eval
    )
    elapsed = time.process_time() - start
    if not sol.success:
        sys.exit(f"solve_ivp failed: {sol.message}")
    return sol, snake.nfev, elapsed


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("mode", choices=["bench", "trajectory"])
    ap.add_argument("--links", type=int, default=5)
    ap.add_argument("--duration", type=float, default=60.0)
    ap.add_argument("--rtol", type=float, default=1e-3)
    ap.add_argument("--atol", type=float, default=1e-6)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--out", default="-")
    a = ap.parse_args()
    n = a.links
    if a.mode == "bench":
        best = float("inf")
        for _ in range(a.repeat):
            sol, nfev, elapsed = solve(n, a.duration, a.rtol, a.atol)
            best = min(best, elapsed)
        y = sol.y[:, -1]
        print(f"scipy_seconds {best:.6f}")
        print(f"scipy_rhs_evaluations {nfev}")
        print(f"scipy_steps {len(sol.t) - 1}")
        print(f"scipy_final_px {y[n]:.12e}")
        print(f"scipy_final_py {y[n + 1]:.12e}")
        print(f"scipy_us_per_rhs {1e6 * best / nfev:.3f}")
    else:
        t_eval = np.linspace(0.0, a.duration, int(round(a.duration / 0.1)) + 1)
        sol, nfev, elapsed = solve(n, a.duration, a.rtol, a.atol, t_eval)
        out = sys.stdout if a.out == "-" else open(a.out, "w")
        out.write("t,px,py\n")
        for k, t in enumerate(sol.t):
            out.write(f"{t:.6f},{sol.y[n, k]:.15e},{sol.y[n + 1, k]:.15e}\n")
        print(f"scipy_trajectory_seconds {elapsed:.3f} rhs {nfev}", file=sys.stderr)


if __name__ == "__main__":
    main()
