"""Scaling of polyhedral assembly and an end-to-end Poisson solve on generated Voronoi cubes.

    python scripts/bench_scaling.py [--cells 1000 10000 100000] [--methods vr diamond] [--repeat 2]

For each size: the stiffness build time per cell of every method (cold: the element's
cache is cleared before each build), and its ratio to the smallest size (target: within
±30 %). On the largest mesh: Poisson with vr end to end (assembly, load, Dirichlet
elimination, solve with ``solver: auto``, errors; mesh generation excluded) — target
under a minute on 2 cores, with AMG-CG chosen automatically. Peer in the same run:
P1 on the Kuhn tetrahedra of a hex grid with as many vertices (the cost of the simplest
element on the same number of unknowns).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import polyfem  # noqa: E402
from polyfem.mesh.cache import clear_cache  # noqa: E402
from polyfem.sparse import CLIQUE_PATTERNS  # noqa: E402
from polyfem.mesh.generate import tet_cube, voronoi_cube  # noqa: E402
from polyfem.problems import Poisson  # noqa: E402


def build_seconds(mesh, element, repeat):
    best = float("inf")
    for _ in range(repeat):
        clear_cache(keep=lambda key: key == CLIQUE_PATTERNS)
        t = time.perf_counter()
        polyfem.stiffness(mesh, element)
        best = min(best, time.perf_counter() - t)
    return best


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cells", type=int, nargs="*", default=[1000, 10000, 100000])
    ap.add_argument("--methods", nargs="*", default=["vr", "diamond"], choices=["vr", "diamond", "harmonic"])
    ap.add_argument("--repeat", type=int, default=2)
    args = ap.parse_args(argv)
    if not args.cells or min(args.cells) < 2:
        ap.error("--cells needs one or more sizes of at least 2 cells")

    meshes = {}
    print(f"{'cells':>8} {'vertices':>9} {'generate s':>10}")
    for c in args.cells:
        t = time.perf_counter()
        meshes[c] = voronoi_cube(c, seed=1, lloyd=2)
        print(f"{c:>8} {meshes[c].n_vertices:>9} {time.perf_counter() - t:>10.1f}", flush=True)

    print(f"\nstiffness build, µs per cell (ratio to {args.cells[0]} cells; target 0.7-1.3)")
    print(f"{'method':>10}" + "".join(f" {c:>16}" for c in args.cells))
    worst = 0.0
    for el in args.methods:
        per = [build_seconds(meshes[c], el, args.repeat) / c * 1e6 for c in args.cells]
        dev = max(abs(p / per[0] - 1) for p in per)
        worst = max(worst, dev)
        print(f"{el:>10}" + "".join(f" {p:>8.1f} ({p / per[0]:.2f}x)" for p in per)
              + f"   {'met' if dev <= 0.3 else 'NOT met'}", flush=True)
    print(f"largest deviation from the smallest size: {worst:.0%} ({'met' if worst <= 0.3 else 'NOT met'}: ±30 %)")

    big = meshes[args.cells[-1]]
    prob = Poisson(exact="sin(2*x)*exp(y)*cos(z) + x*y*z")
    clear_cache(keep=lambda key: key == CLIQUE_PATTERNS)
    t = time.perf_counter()
    sol = prob.solve(big, "vr")
    total = time.perf_counter() - t
    print(f"\nPoisson, vr, {args.cells[-1]} Voronoi cells ({big.n_vertices} unknowns): {total:.1f} s end to end "
          f"(assembly {sol.timings.get('assembly', float('nan')):.1f} s, solve {sol.timings.get('solve', float('nan')):.1f} s, "
          f"solver {sol.solver}, {sol.info.get('iterations')} iterations); rmse {sol.errors['rmse']:.3e}; target < 60 s: {'met' if total < 60 else 'NOT met'}")
    # peer: P1 on a tet grid with about as many vertices
    n = max(2, round(big.n_vertices ** (1 / 3)) - 1)
    tets = tet_cube(n)
    t = time.perf_counter()
    ps = prob.solve(tets, "p1")
    tp = time.perf_counter() - t
    print(f"peer: P1, {tets.n_cells} Kuhn tetrahedra ({tets.n_vertices} unknowns): {tp:.1f} s end to end "
          f"(solver {ps.solver}); polyfem vr / P1 time: {total / tp:.2f}x")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
