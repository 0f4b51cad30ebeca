"""The size guard's memory model (polyfem.cases.budget) against measured peaks.

    python scripts/bench_budget.py [--scale S]

Each row runs one case in a fresh process (``polyfem.run(case, write=False)``, one level)
and prints the cells and unknowns polyfem built, the estimate of ``budget.estimates`` for the
same case, the measured peak resident size (``ru_maxrss``) and the ratio estimate / measured.
The guard refuses a case whose estimate exceeds the memory limit, so a ratio above 1 errs on
the side of refusing; the model is meant to hold within a factor of about 2 either way.
``--scale`` multiplies the sizes (1: a few seconds per row).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys

ROWS = [  # family, size key, size, element, problem
    ("triangles", "n", 256, "p1", "poisson"),
    ("triangles", "n", 128, "p2", "poisson"),
    ("voronoi", "cells", 40000, "vr", "poisson"),
    ("quads", "n", 160, "vr2", "poisson"),
    ("voronoi", "cells", 20000, "vr", "elasticity"),
    ("tets", "n", 24, "p1", "poisson"),
    ("tets", "n", 12, "p2", "elasticity"),
    ("hexes", "n", 24, "vr", "poisson"),
    ("hexes", "n", 12, "vr2", "poisson"),
    ("voronoi_cube", "cells", 8000, "vr", "poisson"),
    ("hexes", "n", 16, "vr", "elasticity"),
]

CHILD = r"""
import json, resource, sys
import polyfem
from polyfem.cases import budget
from polyfem.cases.schema import parse_case
case = json.loads(sys.argv[1])
est = budget.estimates(parse_case(case))[0]
r = polyfem.run(case, write=False)
lv = r.levels[0]
print(json.dumps({"cells": lv.mesh.n_cells, "dofs": lv.n_dofs, "est_cells": est[1], "est_dofs": est[2],
                  "est_bytes": est[3], "peak": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024}))
"""


def case_of(family, key, size, element, problem, volume):
    el = {"name": "vr", "order": 2} if element == "vr2" else element
    case = {"problem": problem, "mesh": {"generate": family, key: size}, "element": el}
    if problem == "poisson":
        case["exact"] = "sin(x)*y"
    else:
        case["exact"] = ["0.1*x*y", "0.05*x"] + (["0.02*z"] if volume else [])
        case["material"] = {"E": 1, "nu": 0.3}
    return case


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scale", type=float, default=1.0)
    args = ap.parse_args()
    from polyfem.mesh.generate.families import FAMILIES

    print(f"{'case':34s} {'cells':>8s} {'est':>8s} {'unknowns':>9s} {'est':>9s} {'peak MB':>8s} {'est MB':>8s} "
          f"{'est/peak':>8s}")
    for fam, key, size, element, problem in ROWS:
        volume = FAMILIES[fam].kind == "volume"
        s = max(1, round(size * args.scale ** (1 / 3 if key == "n" and volume else 1 / 2 if key == "n" else 1)))
        case = case_of(fam, key, s, element, problem, volume)
        out = subprocess.run([sys.executable, "-c", CHILD, json.dumps(case)], capture_output=True, text=True)
        if out.returncode:
            print(f"{fam} {element} {problem}: failed: {out.stderr.strip().splitlines()[-1]}")
            continue
        d = json.loads(out.stdout.strip().splitlines()[-1])
        print(f"{f'{fam} {key}={s} {element} {problem}':34s} {d['cells']:>8d} {d['est_cells']:>8.0f} {d['dofs']:>9d} "
              f"{d['est_dofs']:>9.0f} {d['peak'] / 2**20:>8.0f} {d['est_bytes'] / 2**20:>8.0f} "
              f"{d['est_bytes'] / d['peak']:>8.2f}")


if __name__ == "__main__":
    main()
