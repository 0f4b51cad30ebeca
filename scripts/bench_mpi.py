"""Distributed assembly and solve (solver.method: petsc) on 1 and 2 MPI ranks against the
serial path, in one run; memory per rank; and the figures for the weak-scaling estimate in
docs/distributed.md (matrix entries per cell, the partition's interface).

    python scripts/bench_mpi.py [--levels 2 3] [--ranks 1 2]

Meshes: Voronoi polyhedra of the unit cube (``voronoi_cube``, with vr) and the peer, P1 on
tetrahedra (``tets``), written once to VTU files that every rank reads. Each rank prints its
assembly and solve seconds and its peak resident memory; the serial path (CHOLMOD or AMG-CG,
as ``auto`` picks) runs in this process. Needs the mpi extra (petsc4py, mpi4py) and mpirun.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np


def worker(path: str, element: str, tol: float):
    """One rank: read, assemble, solve; prints a JSON line per rank."""
    from mpi4py import MPI

    import polyfem
    from polyfem.problems import Poisson
    from polyfem.problems.distributed import PetscSettings, solve

    comm = MPI.COMM_WORLD
    t = time.perf_counter()
    mesh = polyfem.read_mesh(path)
    t_read = time.perf_counter() - t
    comm.Barrier()
    t = time.perf_counter()
    sol = solve(Poisson(exact="sin(x)*exp(y)*z"), mesh, element, PetscSettings(tol=tol))
    t_total = time.perf_counter() - t
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # MiB (Linux: kB)
    print(json.dumps({"rank": comm.Get_rank(), "ranks": comm.Get_size(), "read": t_read, "assembly":
                      sol.timings["assembly"], "solve": sol.timings["solve"], "total": t_total, "peak_mib": peak,
                      "iterations": sol.info["iterations"], "l2": sol.errors.get("l2"), "dofs": sol.n_dofs}),
          flush=True)


def serial(path: str, element: str, tol: float) -> dict:
    import polyfem
    from polyfem.problems import Poisson

    mesh = polyfem.read_mesh(path)
    t = time.perf_counter()
    sol = Poisson(exact="sin(x)*exp(y)*z").solve(mesh, element, tol=tol)
    return {"assembly": sol.timings["assembly"], "solve": sol.timings["solve"], "total": time.perf_counter() - t,
            "solver": sol.solver, "l2": sol.errors.get("l2"), "dofs": sol.n_dofs, "cells": mesh.n_cells}


def interface_stats(mesh, parts_list=(2, 4, 8, 16, 32, 64)) -> list[tuple[int, float]]:
    """For every number of parts: the fraction of vertices whose cells lie in several parts
    (the DoFs whose rows need a halo, and whose values travel in a matrix-vector product)."""
    from polyfem.mesh.partition import sfc_partition

    cv = mesh.cell_vertices
    out = []
    for k in parts_list:
        part = sfc_partition(mesh, k)
        lo = np.full(mesh.n_vertices, k)
        hi = np.full(mesh.n_vertices, -1)
        np.minimum.at(lo, cv.values, part[cv.row_of])
        np.maximum.at(hi, cv.values, part[cv.row_of])
        out.append((k, float(np.mean(lo != hi))))
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--levels", type=int, nargs="+", default=[2, 3])
    ap.add_argument("--ranks", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--tol", type=float, default=1e-8)
    ap.add_argument("--worker", nargs=3, metavar=("MESH", "ELEMENT", "TOL"), help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.worker:
        return worker(a.worker[0], a.worker[1], float(a.worker[2]))
    import polyfem
    from polyfem.mesh.generate import generate

    env = {**os.environ, "OMPI_ALLOW_RUN_AS_ROOT": "1", "OMPI_ALLOW_RUN_AS_ROOT_CONFIRM": "1"}
    with tempfile.TemporaryDirectory() as tmp:
        for family, element, levels in (("voronoi_cube", "vr", a.levels), ("tets", "p1", [lv + 2 for lv in a.levels])):
            for lv in levels:
                mesh = generate(family, lv)
                path = str(Path(tmp) / f"{family}_{lv}.vtu")
                polyfem.write_mesh(path, mesh)
                s = serial(path, element, a.tol)
                K = polyfem.stiffness(mesh, element)
                print(f"{family} level {lv} ({mesh.n_cells} cells, {mesh.n_vertices} DoFs, {element}): serial "
                      f"{s['solver']}: assembly {s['assembly']:.2f} s, solve {s['solve']:.2f} s; matrix {K.nnz} entries "
                      f"= {K.nnz / mesh.n_cells:.1f} per cell ({12 * K.nnz / mesh.n_cells:.0f} bytes in CSR)", flush=True)
                for n in a.ranks:
                    p = subprocess.run(["mpirun", "-n", str(n), sys.executable, __file__, "--worker", path, element,
                                        str(a.tol)], capture_output=True, text=True, env=env)
                    if p.returncode != 0:
                        print(f"  {n} rank(s): failed: {p.stderr.strip().splitlines()[-1:]}")
                        continue
                    rows = [json.loads(line) for line in p.stdout.splitlines() if line.startswith("{")]
                    worst = {k: max(r[k] for r in rows) for k in ("assembly", "solve", "total", "peak_mib")}
                    peaks = ", ".join("%.0f" % r["peak_mib"] for r in sorted(rows, key=lambda r: r["rank"]))
                    print(f"  {n} rank(s), GAMG-CG: assembly {worst['assembly']:.2f} s, solve {worst['solve']:.2f} s "
                          f"({rows[0]['iterations']} iterations; serial/this: {s['total'] / worst['total']:.2f}); peak "
                          f"{peaks} MiB per "
                          f"rank; l2 {rows[0]['l2']:.3e} (serial {s['l2']:.3e})", flush=True)
                if family == "voronoi_cube" and lv == levels[-1]:
                    stats = interface_stats(mesh)
                    print("  interface vertices (fraction) per parts: " + ", ".join(f"{k}: {f:.3f}" for k, f in stats))


if __name__ == "__main__":
    main()
