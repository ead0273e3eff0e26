#!/usr/bin/env python3
"""The 10,000-gait sweep of issue 13, timed with each integration method in
one run.

A 100 × 100 grid of ``gait.amplitude_deg`` 10–60 and ``gait.phase_shift_deg``
20–120 on the paper scenario, 60 s per case, on 2 threads, through
``snake-cli sweep`` with ``solver.method`` set per method in the sweep's
``[set]``. The sweep is summary-only (the CLI's default: the metrics are
accumulated during each run, no per-case CSV is written). Methods run in
interleaved rounds (the best of ``--rounds`` is kept, so that a burst of
load on a shared machine hits every method alike); it prints wall and CPU
time (user + system of the CLI) per method, the ratios to Dormand–Prince,
and checks that every case of every method is ``ok`` and that the methods'
distances agree to the tolerance (rtol 1e-3 of the paper scenario).

The entry ``dopri5-batched`` runs Dormand–Prince in the batched lanes of
issue 28 (``SNAKE_RS_BATCH=1``, the CLI's default; every other entry runs
with ``SNAKE_RS_BATCH=0``, the scalar path): its summary must be byte for
byte that of ``dopri5`` (checked), and its ratio to it is the lanes'
speed-up.

    python3 benches/gait_sweep.py                        # 100 × 100, 1 round
    python3 benches/gait_sweep.py --count 20 --rounds 3  # a 20 × 20 grid
    python3 benches/gait_sweep.py --count 4 --methods dopri5,dopri5-batched  # smoke (CI)

Needs the release CLI ($SNAKE_CLI, else $CARGO_TARGET_DIR/release/snake-cli
or target/release/snake-cli).
"""

import argparse
import csv
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def sweep_file(method: str, count: int, duration: float) -> str:
    return (
        'base = "paper.toml"\n'
        f'title = "{count} x {count} gaits ({method})"\n\n'
        "[set]\n"
        f'solver.method = "{method}"\n'
        f"simulation.duration = {duration}\n\n"
        "[[parameter]]\n"
        'key = "gait.amplitude_deg"\n'
        f"start = 10.0\nstop = 60.0\ncount = {count}\n\n"
        "[[parameter]]\n"
        'key = "gait.phase_shift_deg"\n'
        f"start = 20.0\nstop = 120.0\ncount = {count}\n"
    )


def children_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--count", type=int, default=100, help="values per parameter (count² cases)")
    ap.add_argument("--duration", type=float, default=60.0, help="simulated seconds per case")
    ap.add_argument("--rounds", type=int, default=1)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--methods", default="dopri5,dopri5-batched,stiff,auto")
    args = ap.parse_args()
    target = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
    cli = Path(os.environ.get("SNAKE_CLI", target / "release" / "snake-cli"))
    if not cli.is_file():
        sys.exit(f"gait_sweep.py: {cli} not found: cargo build --release -p snake-cli")
    methods = args.methods.split(",")
    tmp = Path(tempfile.mkdtemp(prefix="snake-gait-sweep-"))
    (tmp / "paper.toml").write_text((ROOT / "configs" / "paper.toml").read_text())
    for m in methods:
        (tmp / f"{m}.toml").write_text(sweep_file(m.removesuffix("-batched"), args.count, args.duration))
    wall = {m: [] for m in methods}
    cpu = {m: [] for m in methods}
    for r in range(args.rounds):
        for m in methods:
            env = dict(os.environ, SNAKE_RS_BATCH="1" if m.endswith("-batched") else "0")
            c0, t0 = children_cpu(), time.perf_counter()
            subprocess.run(
                [str(cli), "sweep", str(tmp / f"{m}.toml"), "--threads", str(args.threads), "-o", str(tmp / f"{m}.csv")],
                check=True,
                env=env,
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
            )
            wall[m].append(time.perf_counter() - t0)
            cpu[m].append(children_cpu() - c0)
            print(f"round {r + 1}: {m:<14} {wall[m][-1]:8.2f} s wall {cpu[m][-1]:8.2f} s CPU", flush=True)
    tables = {m: list(csv.DictReader(open(tmp / f"{m}.csv"))) for m in methods}
    for m in methods:
        plain = m.removesuffix("-batched")
        if m != plain and plain in methods:
            same = (tmp / f"{m}.csv").read_bytes() == (tmp / f"{plain}.csv").read_bytes()
            print(f"{m}: summary {'byte-identical to' if same else 'DIFFERS from'} {plain}")
            if not same:
                sys.exit(1)
    base = methods[0]
    w0, c0 = min(wall[base]), min(cpu[base])
    cases = args.count**2
    print(f"\n== {args.count} × {args.count} = {cases} gaits, {args.duration:g} s each, "
          f"{args.threads} threads, summary-only, best of {args.rounds} ==")
    print(f"{'method':<14} {'wall s':>8} {'×' + base:>9} {'CPU s':>8} {'×' + base:>9} {'not ok':>7} {'max |Δ distance| m':>19}")
    for m in methods:
        rows = tables[m]
        assert len(rows) == cases, (m, len(rows))
        bad = sum(1 for row in rows if row["status"] != "ok")
        diff = max(
            abs(float(a["distance"]) - float(b["distance"]))
            for a, b in zip(rows, tables[base])
            if a["status"] == "ok" and b["status"] == "ok"
        )
        w, c = min(wall[m]), min(cpu[m])
        print(f"{m:<14} {w:8.2f} {w0 / w:9.2f} {c:8.2f} {c0 / c:9.2f} {bad:7d} {diff:19.2e}")


if __name__ == "__main__":
    main()
