"""Whole Poisson runs on Voronoi polyhedra from 10⁴ to 10⁶ cells: every phase's time and
the peak memory, against peers measured in the same run.

    python scripts/bench_scaling.py [--cells 10000 100000] [--methods vr diamond vr2 p1]
                                    [--generate-only 1000000] [--solver auto]

Per size, each run in a fresh process (its peak is its own):
- ``generate``: ``voronoi_cube(cells, lloyd=2)`` (mesh validated), and the peer: the
  same three diagrams (two Lloyd steps and the final one) through ``scipy.spatial.Voronoi``
  alone — Qhull's own Voronoi output with its regions and ridges read from Python lists,
  which the generator used before, without building the mesh from them;
- ``vr``, ``diamond``, ``vr2`` (vr order 2): Poisson end to end on those cells, with
  ``solver: auto`` (or ``--solver``, e.g. ``amg``: p-multigrid CG for vr order 2 at
  every size) — assembly (operators and load), solve (with the AMG or factorization
  setup), errors, and writing the VTU;
- ``p1``: the peer of the linear methods, P1 on the Kuhn tetrahedra of a hex grid with
  about as many vertices as the Voronoi mesh has (as many unknowns), end to end the same way.

With ``--in-memory``, every vr and vr order 2 run is repeated with the mesh's cache and
vr order 2's cell chunks kept in memory (``KIND+memory``: no temporary file,
:mod:`polyfem.spill`), the peer of the spilling runs.

Printed: seconds per phase, the peak resident memory of the process (``VmHWM``) and per
Voronoi cell (for P1: per cell of the Voronoi mesh with as many unknowns), CG iterations,
and the ratio of each method's whole run to P1's. ``--generate-only``
sizes run the generator (and, unless --no-peer, its peer) only.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def peak_gb() -> float:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmHWM"):
                return int(line.split()[1]) / 1e6
    return float("nan")


def child(kind: str, cells: int, solver: str = "auto") -> dict:
    """One measurement in this (fresh) process; returns its figures."""
    import numpy as np

    from polyfem.elements import get_element
    from polyfem.mesh.generate import tet_cube, voronoi_cube
    from polyfem.mesh.generate.cube import mirror_images
    from polyfem.mesh.io import write_mesh
    from polyfem.problems import Poisson

    out = {"kind": kind, "cells": cells}
    kind, _, keep = kind.partition("+")
    if keep == "memory":  # nothing goes to a temporary file
        import os

        os.environ["POLYFEM_SPILL"] = "off"
    if kind == "scipy_voronoi":
        from scipy.spatial import Voronoi

        rng = np.random.default_rng(1)
        p = (rng.random((cells, 3)) * 0.96 + 0.02)
        t = time.perf_counter()
        for step in range(3):
            vor = Voronoi(mirror_images(p))
            regs = [vor.regions[r] for r in vor.point_region[:cells]]
            if step < 2:  # the Lloyd step of voronoi_cube: the mean of each cell's clipped vertices
                v = np.clip(vor.vertices, 0, 1)
                lens = np.fromiter((len(r) for r in regs), dtype=np.int64, count=cells)
                flat = np.fromiter((i for r in regs for i in r), dtype=np.int64, count=int(lens.sum()))
                owner = np.repeat(np.arange(cells), lens)
                p = np.stack([np.bincount(owner, v[flat, k], minlength=cells) for k in range(3)], 1) / lens[:, None]
        rv = [vor.ridge_vertices[i] for i in range(len(vor.ridge_points))]
        out.update(generate=time.perf_counter() - t, ridges=len(rv))
        out["peak_gb"] = peak_gb()
        return out
    t = time.perf_counter()
    if kind == "p1":
        # as many vertices as the Voronoi mesh of `cells` cells has (about 6.3 per cell)
        n = max(2, round((6.3 * cells) ** (1 / 3)) - 1)
        mesh = tet_cube(n)
    else:
        mesh = voronoi_cube(cells, seed=1, lloyd=2)
    out["generate"] = time.perf_counter() - t
    out["vertices"], out["mesh_cells"] = mesh.n_vertices, mesh.n_cells
    if kind == "generate":
        out["peak_gb"] = peak_gb()
        return out
    name, params = {"vr2": ("vr", {"order": 2})}.get(kind, (kind, {}))
    prob = Poisson(exact="sin(2*x)*exp(y)*cos(z) + x*y*z")
    t = time.perf_counter()
    sol = prob.solve(mesh, get_element(name, mesh, **params), solver=solver)
    out["run"] = time.perf_counter() - t
    out.update(assembly=sol.timings.get("assembly"), solve=sol.timings.get("solve"),
               setup=sol.timings.get("solver_setup"), solver=sol.solver, iterations=sol.info.get("iterations"),
               l2=sol.errors.get("l2"), dofs=int(len(sol.u)))
    with tempfile.TemporaryDirectory() as d:
        t = time.perf_counter()
        write_mesh(Path(d) / "u.vtu", mesh, point_data={"u": sol.u[: mesh.n_vertices]})
        out["write"] = time.perf_counter() - t
    out["peak_gb"] = peak_gb()
    return out


def measure(kind: str, cells: int, solver: str = "auto") -> dict:
    p = subprocess.run([sys.executable, __file__, "--child", kind, str(cells), solver], capture_output=True, text=True)
    if p.returncode != 0:
        tail = (p.stderr.strip().splitlines() or ["killed (out of memory?)"])[-1]
        return {"kind": kind, "cells": cells, "error": tail[:120] or f"exit {p.returncode}"}
    return json.loads(p.stdout.strip().splitlines()[-1])


def fmt(x, spec=".1f"):
    return "—" if x is None else format(x, spec)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cells", type=int, nargs="*", default=[10_000, 100_000])
    ap.add_argument("--methods", nargs="*", default=["vr", "diamond", "vr2", "p1"],
                    choices=["vr", "diamond", "vr2", "p1", "harmonic"])
    ap.add_argument("--vr2-max", type=int, default=100_000, help="largest size for vr order 2 (its memory)")
    ap.add_argument("--generate-only", type=int, nargs="*", default=[])
    ap.add_argument("--no-peer", action="store_true", help="leave out scipy.spatial.Voronoi")
    ap.add_argument("--solver", default="auto", help="solver.method of the Poisson runs (auto, amg, pardiso, ...)")
    ap.add_argument("--no-generation", action="store_true", help="leave out the generator's own table")
    ap.add_argument("--in-memory", action="store_true",
                    help="also run vr and vr2 with their cached data kept in memory (no temporary file)")
    ap.add_argument("--child", nargs="+", metavar=("KIND", "CELLS"),
                    help="one measurement in this process: KIND (vr, diamond, vr2, p1, generate) CELLS [SOLVER]; "
                         "prints its JSON row")
    args = ap.parse_args(argv)
    if args.child:
        if len(args.child) not in (2, 3):
            ap.error("--child takes KIND CELLS [SOLVER]")
        print(json.dumps(child(args.child[0], int(args.child[1]), *args.child[2:])))
        return 0
    print(f"{'cells':>8} {'generate s':>11} {'peak GB':>8} {'kB/cell':>8} {'scipy Voronoi s':>16} {'peak GB':>8} "
          f"{'ratio':>6}")
    for c in sorted(set([] if args.no_generation else args.cells) | set(args.generate_only)):
        g = measure("generate", c)
        peer = {} if args.no_peer else measure("scipy_voronoi", c)
        if "error" in g:
            print(f"{c:>8} {g['error']}")
            continue
        ratio = f"{peer['generate'] / g['generate']:.2f}x" if "generate" in peer else peer.get("error", "—")[:30]
        print(f"{c:>8} {g['generate']:>11.1f} {g['peak_gb']:>8.2f} {g['peak_gb'] * 1e6 / c:>8.1f} "
              f"{fmt(peer.get('generate')):>16} {fmt(peer.get('peak_gb'), '.2f'):>8} {ratio:>6}", flush=True)
    print(f"\n{'method':>10} {'cells':>8} {'unknowns':>9} {'generate':>9} {'assembly':>9} {'setup':>6} {'solve':>7} "
          f"{'write':>6} {'whole s':>8} {'its':>4} {'peak GB':>8} {'kB/cell':>8} {'/ P1':>6}")
    for c in args.cells:
        methods = [x for m in args.methods for x in ([m, m + "+memory"] if args.in_memory and m in ("vr", "vr2") else [m])]
        rows = {m: measure(m, c, args.solver) for m in methods if not (m.startswith("vr2") and c > args.vr2_max)}
        p1 = rows.get("p1", {})
        p1_whole = p1.get("generate", 0) + p1["run"] + p1["write"] if "run" in p1 else None
        for m, r in rows.items():
            if "error" in r:
                print(f"{m:>10} {c:>8} {r['error']}")
                continue
            whole = r["generate"] + r["run"] + r["write"]
            ratio = f"{whole / p1_whole:.2f}x" if p1_whole and m != "p1" else ""
            print(f"{m:>10} {r['mesh_cells']:>8} {r['dofs']:>9} {r['generate']:>9.1f} {fmt(r['assembly']):>9} "
                  f"{fmt(r['setup']):>6} {fmt(r['solve']):>7} {r['write']:>6.1f} {whole:>8.1f} "
                  f"{fmt(r['iterations'], 'd'):>4} {r['peak_gb']:>8.2f} {r['peak_gb'] * 1e6 / c:>8.1f} "
                  f"{ratio:>6}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
