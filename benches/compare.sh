#!/usr/bin/env bash
# Performance comparison of issue 6, all in one run so that every ratio is
# taken between figures measured minutes apart on the same machine:
#
#   * the numpy/scipy solve_ivp(RK45) baseline (benches/scipy_baseline.py)
#     against our in-process run of the same paper scenario, with RHS counts;
#   * our CLI as a whole process (parse, simulate, write the CSV at the
#     default 0.01 s) against the in-process run;
#   * our integrator against the ode_solvers crate's Dopri5 at equal
#     tolerances, with the error of each against a tight reference;
#   * RHS cost against n for both formulations (CSV + log-log PNG);
#   * a 1000-link snake for 60 s; a sweep on 1 and 2 threads.
#
# Usage: bash benches/compare.sh [OUTDIR]     (default target/perf-report)
# Environment: PYTHON (a python with numpy, scipy and matplotlib; default
# python3), REPEATS (default 3), CROSSCHECK=1 to add the physics check
# against scipy at rtol 1e-10 (about a minute of CPU for scipy),
# CARGO_TARGET_DIR as usual.
#
# Times are CPU times (of the measuring thread in process, of the process
# for scipy and the CLI): on a shared machine wall time mostly measures the
# other work. The sweep alone is timed on the wall clock.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-python3}
REPEATS=${REPEATS:-3}
OUT=${1:-target/perf-report}
mkdir -p "$OUT"
TARGET=${CARGO_TARGET_DIR:-target}

"$PY" -c "import numpy, scipy, matplotlib" || {
    echo "compare.sh: $PY needs numpy, scipy and matplotlib (python3 -m venv /tmp/v && /tmp/v/bin/pip install numpy scipy matplotlib; PYTHON=/tmp/v/bin/python)" >&2
    exit 2
}

echo "== building (release)" >&2
cargo build --release -p snake-cli >&2
BENCH=$(cargo bench --bench compare --no-run --message-format=json 2>/dev/null |
    grep -o '"executable":"[^"]*compare[^"]*"' | tail -1 | cut -d'"' -f4)
CLI="$TARGET/release/snake-cli"
[ -x "$BENCH" ] && [ -x "$CLI" ] || { echo "compare.sh: build products missing" >&2; exit 1; }

{
    echo "machine $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs), $(nproc) cores"
    echo "load_average_at_start $(cut -d' ' -f1-3 /proc/loadavg | tr ' ' ,)"
    "$PY" -c "import sys, numpy, scipy; print('python', sys.version.split()[0], 'numpy', numpy.__version__, 'scipy', scipy.__version__)"
    rustc --version
} | tee "$OUT/machine.txt" >&2

# This machine has slow stretches of seconds to tens of seconds (every
# process in them 50-70 % slower), so the two sides are measured in turns,
# REPEATS rounds of one scipy run and four in-process runs of each variant,
# and the best of each side over all rounds is kept: both then sample the
# same stretches of time.
echo "== scipy baseline (paper scenario, 60 s, RK45 rtol 1e-3 atol 1e-6) and in process, in turns" >&2
for round in $(seq "$REPEATS"); do
    "$PY" benches/scipy_baseline.py bench --repeat 1 > "$OUT/scipy.$round.txt"
    "$BENCH" paper 4 > "$OUT/ours.$round.txt"
    cat "$OUT/scipy.$round.txt" "$OUT/ours.$round.txt" | grep _seconds >&2
done
# Best of the rounds for every *_seconds key (and the per-RHS times that
# derive from them); everything else from round 1: RHS counts and final
# positions are the same in every round.
for side in scipy ours; do
    "$PY" - "$OUT" "$side" "$REPEATS" <<'EOF' | tee "$OUT/$side.txt" >&2
import sys
out, side, rounds = sys.argv[1], sys.argv[2], int(sys.argv[3])
merged = {}
for r in range(1, rounds + 1):
    for line in open(f"{out}/{side}.{r}.txt"):
        key, _, value = line.strip().partition(" ")
        timed = key.endswith(("_seconds", "_per_rhs"))
        if key in merged and timed:
            merged[key] = str(min(float(merged[key]), float(value)))
        else:
            merged.setdefault(key, value)
for key, value in merged.items():
    print(key, value)
EOF
done

echo "== CLI as a whole process (writes the CSV at 0.01 s) vs in process, interleaved" >&2
"$BENCH" cli "$(realpath "$CLI")" "$OUT" $((REPEATS * 10)) | tee "$OUT/cli.txt" >&2

echo "== ode_solvers Dopri5 vs ours (paper scenario, 60 s, no output)" >&2
"$BENCH" ode-solvers | tee "$OUT/peer.txt" >&2

echo "== RHS cost vs n, both forms" >&2
"$BENCH" scaling "$OUT/scaling.csv" | tee "$OUT/scaling.txt" >&2

echo "== 1000 links for 60 s (banded)" >&2
"$BENCH" long 1000 60 | tee "$OUT/long.txt" >&2

echo "== sweep of 8 scenarios on 1 and 2 threads" >&2
"$BENCH" sweep $((REPEATS * 4)) | tee "$OUT/sweep.txt" >&2

if [ "${CROSSCHECK:-0}" = 1 ]; then
    echo "== physics cross-check: CM trajectory, scipy vs ours, rtol 1e-10 atol 1e-12, 60 s" >&2
    "$PY" benches/scipy_baseline.py trajectory --rtol 1e-10 --atol 1e-12 --out "$OUT/scipy_cm.csv"
    "$BENCH" trajectory 1e-10 1e-12 "$OUT/ours_cm.csv" >&2
    "$PY" - "$OUT" <<'EOF' | tee "$OUT/crosscheck.txt" >&2
import sys
import numpy as np
out = sys.argv[1]
a = np.loadtxt(f"{out}/scipy_cm.csv", delimiter=",", skiprows=1)
b = np.loadtxt(f"{out}/ours_cm.csv", delimiter=",", skiprows=1)
assert a.shape == b.shape and np.abs(a[:, 0] - b[:, 0]).max() < 1e-9
d = np.hypot(a[:, 1] - b[:, 1], a[:, 2] - b[:, 2])
print(f"crosscheck_max_cm_difference_m {d.max():.3e}")
print(f"crosscheck_final_px_m {b[-1, 1]:.9f}")
EOF
fi

"$PY" - "$OUT" <<'EOF'
import math, sys
out = sys.argv[1]
v = {}
for name in ["scipy", "ours", "cli", "peer", "scaling", "long", "sweep"]:
    for line in open(f"{out}/{name}.txt"):
        k, _, val = line.strip().partition(" ")
        try:
            v[k] = float(val)
        except ValueError:
            v[k] = val

def row(what, value, target=""):
    print(f"{what:<62} {value:>14} {target}")

print()
print("== summary (each figure a ratio of two measurements of this run)")
s = v["scipy_seconds"]
for form in ["banded", "reduced"]:
    for ctl in ["pi", "integral"]:
        o = v[f"ours_{form}_{ctl}_seconds"]
        row(f"scipy RK45 / ours in process ({form}, {ctl} controller)", f"{s / o:.0f}x", "(target >= 200x)")
for ctl in ["pi", "integral"]:
    r = v[f"ours_banded_{ctl}_rhs_evaluations"] / v["scipy_rhs_evaluations"]
    row(f"RHS evaluations ours ({ctl}) / scipy", f"{r:.4f}", "(target within 10%)")
row("ours in process, paper 60 s, banded, pi (CPU ms)", f"{1e3 * v['ours_banded_pi_seconds']:.1f}", "(target 12-20 ms)")
row("ours ns per RHS in the paper run (banded, pi; incl. stepper)", f"{v['ours_banded_pi_ns_per_rhs']:.0f}", "")
row("scipy us per RHS", f"{v['scipy_us_per_rhs']:.1f}", "")
dx = abs(v["ours_banded_integral_final_px"] - v["scipy_final_px"])
row("|px(60 s)| ours (integral) - scipy, same tolerances (m)", f"{dx:.1e}", "")
for case in ["new_file", "existing_file"]:
    c = f"cli_{case}"
    row(f"CLI process wall / in process wall, medians ({case.replace('_', ' ')})",
        f"{v[f'{c}_over_in_process_wall_median']:.2f}", "(target <= 2)")
    row(f"  paired by round; best / best",
        f"{v[f'{c}_over_in_process_wall_paired_median']:.2f}",
        f"{v[f'{c}_wall_best_seconds'] / v['in_process_wall_best_seconds']:.2f}")
    row(f"  CPU (all threads) / in process CPU, medians",
        f"{v[f'{c}_over_in_process_cpu_median']:.2f}", "")
row("CLI wall ms, median (best), new file / existing file",
    f"{1e3 * v['cli_new_file_wall_median_seconds']:.1f} ({1e3 * v['cli_new_file_wall_best_seconds']:.1f})",
    f"{1e3 * v['cli_existing_file_wall_median_seconds']:.1f} ({1e3 * v['cli_existing_file_wall_best_seconds']:.1f})")
row("in process wall ms, median (best), same rounds",
    f"{1e3 * v['in_process_wall_median_seconds']:.1f} ({1e3 * v['in_process_wall_best_seconds']:.1f})", "")
for tag in ["rtol1e-3", "rtol1e-6", "rtol1e-9"]:
    row(f"ode_solvers Dopri5 / ours, time, {tag}", f"{v[f'odesolvers_{tag}_peer_over_ours']:.2f}", "")
    row(f"  RHS ours / peer; CM error ours, peer (m)",
        f"{int(v[f'odesolvers_{tag}_ours_rhs'])}/{int(v[f'odesolvers_{tag}_peer_rhs'])}",
        f"{v[f'odesolvers_{tag}_ours_cm_error_m']:.1e}, {v[f'odesolvers_{tag}_peer_cm_error_m']:.1e}")
row("RHS at n = 5, banded (ns)", f"{v['rhs_banded_n5_ns']:.0f}", "(target 250-450 ns)")
row("RHS at n = 5, reduced (ns)", f"{v['rhs_reduced_n5_ns']:.0f}", "")
for n in [5, 20, 100, 1000]:
    row(f"RHS reduced / banded at n = {n}", f"{v[f'rhs_reduced_over_banded_n{n}']:.1f}x", "(target >= 10x at 100)" if n == 100 else "")
slope = math.log(v["rhs_banded_n5000_ns"] / v["rhs_banded_n50_ns"]) / math.log(100)
row("banded log-log slope, n = 50 -> 5000", f"{slope:.3f}", "(target <= 1.1)")
row("1000 links, 60 s, banded (CPU s)", f"{v['long_n1000_60s_seconds']:.2f}", "(target: seconds)")
row("  same run in the reduced form, estimated from its RHS cost (s)", f"{v['long_n1000_reduced_estimated_seconds']:.0f}", "")
row("sweep 8 x 30 s: wall 1 thread / 2 threads", f"{v['sweep_speedup_2_over_1']:.2f}", "(target >= 1.8)")

# The scaling plot.
import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
rows = [l.strip().split(",") for l in open(f"{out}/scaling.csv")][1:]
fig, ax = plt.subplots(figsize=(6.4, 4.4), dpi=120)
for form, style in [("reduced", "s-"), ("banded", "o-")]:
    pts = [(int(n), float(t)) for n, f, t in rows if f == form]
    ax.loglog([p[0] for p in pts], [p[1] * 1e-3 for p in pts], style, label=f"{form}")
ns = [50, 5000]
t50 = v["rhs_banded_n50_ns"] * 1e-3
ax.loglog(ns, [t50, t50 * 100], "k:", lw=1, label="slope 1")
ax.set_xlabel("links n")
ax.set_ylabel("CPU time per RHS evaluation (µs)")
ax.set_title("snake-rs: cost of one right-hand side vs n")
ax.grid(True, which="both", alpha=0.3)
ax.legend()
fig.tight_layout()
fig.savefig(f"{out}/rhs_scaling.png")
print(f"\nplot: {out}/rhs_scaling.png")
EOF
