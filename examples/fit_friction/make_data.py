#!/usr/bin/env python3
"""Make the synthetic "measured" trajectory of the fit_friction example.

    python3 examples/fit_friction/make_data.py [path/to/snake-cli]

1. Runs the true robot (truth.toml: ct = 0.35, cn = 4.2 N·s/m) with
   `snake-cli run --columns t,px,py,theta_1,x_5,y_5` (SI units, 0.02 s
   grid, 10 s).
2. Shifts its clock by OFFSET = 0.5 s (the recording started before the
   robot: the data's t = simulation t + 0.5) and prepends the 0.5 s of the
   robot at rest.
3. Adds independent Gaussian noise (Python's `random.gauss`, seed 29):
   σ = 2 mm on px, py, x_5, y_5, σ = 0.5° on theta_1, which is written in
   degrees.
4. Drops samples as a tracker does: every 13th row is absent, and in
   every 7th row the head marker (x_5, y_5) is missing (empty cells).

Writes measured.csv next to this script. Only the standard library is
used, so the data do not depend on the fit's own code.
"""

import csv
import io
import math
import os
import random
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
OFFSET = 0.5
SIGMA = {"px": 0.002, "py": 0.002, "theta_1": math.radians(0.5), "x_5": 0.002, "y_5": 0.002}
COLUMNS = ["px", "py", "theta_1", "x_5", "y_5"]


def main():
    cli = sys.argv[1] if len(sys.argv) > 1 else "snake-cli"
    out = subprocess.run(
        [cli, "run", os.path.join(HERE, "truth.toml"), "--columns",
         "t," + ",".join(COLUMNS), "-o", "-"],
        check=True, capture_output=True, text=True,
    ).stdout
    rows = list(csv.DictReader(io.StringIO(out)))
    rng = random.Random(29)
    lines = ["t," + ",".join(COLUMNS)]
    # The robot at rest before it starts (its t = 0 state), then the run.
    rest = [r for r in rows[:1]]
    k = 0
    samples = [(-OFFSET + i * 0.02, rest[0]) for i in range(int(round(OFFSET / 0.02)))]
    samples += [(float(r["t"]), r) for r in rows]
    for t, r in samples:
        k += 1
        if k % 13 == 0:
            continue  # an absent row
        cells = []
        for c in COLUMNS:
            v = float(r[c]) + rng.gauss(0.0, SIGMA[c])
            if c == "theta_1":
                v = math.degrees(v)
            cells.append(repr(v))
        if k % 7 == 0:
            cells[3] = cells[4] = ""  # the head marker lost for a frame
        lines.append(repr(round(t + OFFSET, 10)) + "," + ",".join(cells))
    with open(os.path.join(HERE, "measured.csv"), "w") as f:
        f.write("\n".join(lines) + "\n")
    print(f"wrote {os.path.join(HERE, 'measured.csv')}: {len(lines) - 1} rows")


if __name__ == "__main__":
    main()
