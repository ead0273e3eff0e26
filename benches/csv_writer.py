#!/usr/bin/env python3
"""The CLI's CSV writer (issue 28): `snake-cli run SCENARIO -o out.csv`
against `snake-cli run SCENARIO --summary-only`, as whole processes, in
one command: interleaved rounds, medians of the wall time (what a user
waits) and of the CPU time of all the process's threads (getrusage of the
child), and their ratios to the summary-only run.

Besides the full CSV over the existing file of the previous round (what
the target is about), the same rounds run the pieces of its cost, so that
the differences say where the time goes:

    csv_t_only      `--columns t`: the interpolation at the output times
                    and the hand-over to the formatting worker, almost no
                    formatting or writing
    csv_dev_null    `-o /dev/null`: every row formatted and written to a
                    device in place (no file system, no atomic replace)
    csv_new_file    into a new file each round (no old content to drop)
    full_csv        over the existing file (the atomic replace unlinks
                    the old content)

With --baseline BINARY the same rounds also run another build (e.g. the
one before a change), and its CSV is compared byte for byte with ours.

    python3 benches/csv_writer.py --cli target/release/snake-cli
    python3 benches/csv_writer.py --cli target/release/snake-cli \\
        --baseline /tmp/snake-cli-before --rounds 30 configs/paper.toml

Target (issue 28): full CSV ≤ 1.3× the --summary-only run, wall.
"""

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time


def run(cmd):
    """Wall and CPU seconds (user + system of the child) of one process."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("scenario", nargs="?", default="configs/paper.toml")
    p.add_argument("--cli", default=os.path.join(os.environ.get("CARGO_TARGET_DIR", "target"), "release", "snake-cli"))
    p.add_argument("--baseline", help="another snake-cli build to run in the same rounds")
    p.add_argument("--rounds", type=int, default=20)
    p.add_argument("--quick", action="store_true", help="only the summary-only and full-CSV runs")
    a = p.parse_args()
    tmp = tempfile.mkdtemp(prefix="csv-writer-bench-")
    new_file = os.path.join(tmp, "new.csv")

    def variants_of(cli, prefix, out):
        v = {
            prefix + "summary_only": [cli, "run", a.scenario, "--summary-only"],
            prefix + "full_csv": [cli, "run", a.scenario, "-o", os.path.join(tmp, out)],
        }
        if not a.quick:
            v[prefix + "csv_t_only"] = [cli, "run", a.scenario, "--columns", "t", "-o", os.path.join(tmp, "t.csv")]
            v[prefix + "csv_dev_null"] = [cli, "run", a.scenario, "-o", "/dev/null"]
            v[prefix + "csv_new_file"] = [cli, "run", a.scenario, "-o", new_file]
        return v

    variants = variants_of(a.cli, "", "ours.csv")
    if a.baseline:
        variants.update(variants_of(a.baseline, "baseline_", "base.csv"))
    for cmd in variants.values():  # warm the page cache and the files
        run(cmd)
    times = {k: ([], []) for k in variants}
    for _ in range(a.rounds):
        for name, cmd in variants.items():
            if os.path.exists(new_file):
                os.remove(new_file)
            wall, cpu = run(cmd)
            times[name][0].append(wall)
            times[name][1].append(cpu)
    med = {k: (statistics.median(w), statistics.median(c)) for k, (w, c) in times.items()}
    print(f"scenario {a.scenario}, {a.rounds} interleaved rounds (medians of {a.rounds} runs each), "
          f"load average {os.getloadavg()[0]:.1f}, {os.cpu_count()} cores")
    for name, (w, c) in med.items():
        ref = med[("baseline_" if name.startswith("baseline_") else "") + "summary_only"]
        print(f"{name:30s} wall {1e3 * w:7.2f} ms   cpu {1e3 * c:7.2f} ms   "
              f"/ summary-only: wall {w / ref[0]:.3f}x, cpu {c / ref[1]:.3f}x")
    for prefix in ["", "baseline_"] if a.baseline else [""]:
        w = med[prefix + "full_csv"][0] / med[prefix + "summary_only"][0]
        c = med[prefix + "full_csv"][1] / med[prefix + "summary_only"][1]
        print(f"{(prefix or 'ours_') + 'ratio':30s} full CSV / summary-only: wall {w:.3f}x, cpu {c:.3f}x")
    if a.baseline:
        same = open(os.path.join(tmp, "ours.csv"), "rb").read() == open(os.path.join(tmp, "base.csv"), "rb").read()
        print(f"csv_identical_to_baseline {same}")
        if not same:
            sys.exit(1)


if __name__ == "__main__":
    main()
