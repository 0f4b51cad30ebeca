"""Build time of every Laplace–Beltrami operator from 10⁴ to 10⁶ vertices (unit spheres of
levels 5–8: 10 242 to 655 362 vertices), to check that each is O(n) or O(n log n).

    python scripts/bench_geometry_scaling.py [--max-level 8] [--belkin-max-level 8]

Prints seconds per build (on a freshly validated mesh, best of two) and microseconds per
vertex; a per-vertex time that stays flat (or grows like log n) is the claim. belkin's
default kernel (radius 5h) keeps about 200 neighbours per vertex: 6·10⁷ entries and a peak
of about 3.4 GB at level 8 (``--belkin-max-level 7`` leaves that out).
"""

from __future__ import annotations

import argparse
import time
import warnings

import numpy as np

import polyfem
from polyfem.geometry import laplacian
from polyfem.mesh.generate import generate

OPERATORS = ["p1", "graph", "idt", "tufted", "belkin", "vr", "diamond", "uniform", "mean_value"]


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--max-level", type=int, default=8)
    ap.add_argument("--belkin-max-level", type=int, default=8)
    a = ap.parse_args()
    warnings.simplefilter("ignore")
    levels = list(range(5, a.max_level + 1))
    print("operator   " + "".join(f"{'level ' + str(lv):>22}" for lv in levels))
    base = {lv: generate("sphere_triangles", lv) for lv in levels}
    for op in OPERATORS:
        cells = []
        for lv in levels:
            if op == "belkin" and lv > a.belkin_max_level:
                cells.append(f"{'—':>22}")
                continue
            m0 = base[lv]
            V, F = m0.points, m0.faces.values.reshape(-1, 3)
            ts = []
            for _ in range(2):
                m = polyfem.Mesh(V, F)
                t = time.perf_counter()
                if op in ("uniform", "mean_value"):
                    laplacian(m, op)
                else:
                    polyfem.stiffness(m, op)
                ts.append(time.perf_counter() - t)
            t = min(ts)
            cells.append(f"{t:9.3f} s {1e6 * t / m.n_vertices:6.2f} µs/v")
        print(f"{op:10s} " + "".join(f"{c:>22}" for c in cells), flush=True)
    print("vertices   " + "".join(f"{base[lv].n_vertices:>22}" for lv in levels))


if __name__ == "__main__":
    np.seterr(all="ignore")
    main()
