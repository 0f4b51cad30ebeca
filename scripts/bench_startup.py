"""Start-up of the ``polyfem`` command: the imports of ``--version``, ``import polyfem`` and
``validate`` of small cases, against the third-party modules such a command cannot do
without (numpy, scipy.sparse, sympy, pydantic, yaml), timed in the same run.

    python scripts/bench_startup.py [--repeat 7] [CASE ...]

Each command runs ``--repeat`` times in a fresh interpreter (``python -X importtime``).
Printed per command: the imports (the sum of every module's own import time, the
interpreter's start-up modules included), the whole process's wall time, both the best of
the runs and their median, and the polyfem modules loaded.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: what ``validate`` of a case with an expression needs at least: the array and sparse
#: modules (assembly), sympy (the expressions), pydantic and yaml (the case)
FLOOR = "import numpy, scipy.sparse, sympy, pydantic, yaml"


def one(args: list[str]) -> tuple[float, float, int]:
    """(seconds of imports, wall seconds, polyfem modules) of one fresh process."""
    t = time.perf_counter()
    p = subprocess.run([sys.executable, "-X", "importtime", *args], capture_output=True, text=True, cwd=ROOT)
    wall = time.perf_counter() - t
    if p.returncode != 0:
        raise SystemExit(f"{' '.join(args)}: exit {p.returncode}: {p.stderr.strip().splitlines()[-1]}")
    own, n = 0, 0
    for line in p.stderr.splitlines():
        if line.startswith("import time:") and "self [us]" not in line:
            a, _, name = line.split("|")
            own += int(a.split(":")[1])
            n += name.strip().startswith("polyfem")
    return own / 1e6, wall, n


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("cases", nargs="*", default=["cases/poisson_tets.yaml", "cases/sphere_eigen.yaml",
                                                 "cases/geometry/sphere_geodesics.yaml"])
    args = ap.parse_args(argv)
    commands = [("third-party floor", ["-c", FLOOR]), ("polyfem --version", ["-m", "polyfem.cli", "--version"]),
                ("import polyfem", ["-c", "import polyfem"])]
    commands += [(f"validate {c}", ["-m", "polyfem.cli", "validate", c]) for c in args.cases if (ROOT / c).exists()]
    rows = []
    for label, cmd in commands:
        runs = [one(cmd) for _ in range(args.repeat)]
        imp, wall = [r[0] for r in runs], [r[1] for r in runs]
        rows.append((label, min(imp), statistics.median(imp), min(wall), statistics.median(wall), runs[0][2]))
    floor = rows[0][1]
    print(f"{'command':<48} {'imports best':>12} {'median':>8} {'wall best':>10} {'median':>8} {'/ floor':>8} "
          f"{'polyfem modules':>16}")
    for label, ib, im, wb, wm, n in rows:
        print(f"{label:<48} {ib:>11.3f}s {im:>7.3f}s {wb:>9.3f}s {wm:>7.3f}s {ib / floor:>7.2f}x {n:>16}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
