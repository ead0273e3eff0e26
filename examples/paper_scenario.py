"""The paper's scenario from Python, notebook style.

Runs Baysal & Altas (2020)'s snake (configs/paper.toml) with snake_rs,
prints the summary, drives the same robot with a PD controller written in
Python through external torques, and plots both with matplotlib if it is
installed (otherwise it only prints).

    python examples/paper_scenario.py            # show the figure
    python examples/paper_scenario.py out.png    # or save it
"""

# %% Setup
import sys
from pathlib import Path

import numpy as np

import snake_rs

REPO = Path(__file__).resolve().parents[1]
scenario = snake_rs.Scenario.from_toml(REPO / "configs" / "paper.toml")
print(scenario)

# %% One run, exactly as `snake-cli run configs/paper.toml` does it
result = snake_rs.run(scenario)
m = result.metrics
print(result)
print(f"final CM: px = {result['px'][-1]:.4f} m, py = {result['py'][-1]:.4f} m")
print(
    f"mean forward velocity over the last {m.window_periods} gait periods "
    f"({m.window_start:.2f}-{m.window_end:.2f} s): {m.mean_forward_velocity:.4f} m/s"
)
print("RMS joint tracking error (deg):", np.round(np.degrees(m.rms_tracking_error), 3))
print(result.stats)

# %% The same robot under a PD law written in Python (10 s, 1 ms hold)
short = scenario.with_overrides({"simulation.duration": 10.0, "controller.kind": "external"})
sim = snake_rs.Simulator(short)
kp, kd, h = scenario["controller.kp"], scenario["controller.kd"], 0.001
trace_t, trace_px = [0.0], [0.0]
for k in range(round(short.duration / h)):
    phi_ref, _ = sim.joint_references()
    sim.set_joint_torques(kp * (phi_ref - sim.phi) - kd * sim.phi_rate)
    sim.advance_to((k + 1) * h)
    if (k + 1) % 50 == 0:
        trace_t.append(sim.t)
        trace_px.append(sim.position[0])
print(f"Python PD after {sim.t:.1f} s: px = {sim.position[0]:.4f} m "
      f"(built-in PD: {np.interp(sim.t, result['t'], result['px']):.4f} m)")

# %% Plot, if matplotlib is there
try:
    import matplotlib

    if len(sys.argv) > 1:
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError:
    print("matplotlib is not installed: skipping the plots (pip install matplotlib)")
    sys.exit(0)

t = result["t"]
fig, ax = plt.subplots(2, 2, figsize=(11, 7), constrained_layout=True)
ax[0, 0].plot(t, result["vx"], label="ṗx")
ax[0, 0].plot(t, result["vy"], label="ṗy")
ax[0, 0].plot(t, result["vt"], "--", label="forward $v_t$")
ax[0, 0].set(xlabel="t (s)", ylabel="m/s", title="CM velocity (cf. paper Fig. 7)")
ax[0, 0].legend()
for j in (0, 2):
    ax[0, 1].plot(t, np.degrees(result["phi"][:, j]), label=f"φ{j + 1}")
    ax[0, 1].plot(t, np.degrees(result["phi_ref"][:, j]), ":", label=f"φ{j + 1},ref")
ax[0, 1].set(xlabel="t (s)", ylabel="deg", title="joints 1 and 3 (cf. Fig. 8)", xlim=(50, 60))
ax[0, 1].legend(ncol=2)
ax[1, 0].plot(result["px"], result["py"])
for k in range(0, len(t), 500):
    ax[1, 0].plot(result["x"][k], result["y"][k], "o-", ms=3, color="gray")
ax[1, 0].set(xlabel="x (m)", ylabel="y (m)", title="CM path and link positions every 5 s")
ax[1, 1].plot(t[t <= 10], result["px"][t <= 10], label="built-in PD")
ax[1, 1].plot(trace_t, trace_px, "--", label="PD in Python, 1 ms hold")
ax[1, 1].set(xlabel="t (s)", ylabel="px (m)", title="external control from Python")
ax[1, 1].legend()
if len(sys.argv) > 1:
    fig.savefig(sys.argv[1], dpi=100)
    print("saved", sys.argv[1])
else:
    plt.show()
