"""Distributed assembly and solve (solver.method: petsc) on 1 and 2 MPI ranks against the
serial path, in one run; memory per rank; and the figures for the weak-scaling estimate in
docs/distributed.md (matrix entries per cell, the partition's interface).

    python scripts/bench_mpi.py [--levels 2 3] [--ranks 1 2]

Meshes: Voronoi polyhedra of the unit cube (``voronoi_cube``, with vr), written once as
one VTU piece per rank that each rank reads (one rank: the VTU file), and the peer, P1 on
tetrahedra (``tets``), generated per rank (:mod:`polyfem.mesh.generate.slab`). Each rank
prints its seconds for getting its part, assembly and solve, and its peak resident memory;
the serial path (CHOLMOD or AMG-CG, as ``auto`` picks) runs in this process. Needs the mpi extra (petsc4py, mpi4py) and mpirun.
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


def worker(source: str, element: str, tol: float):
    """One rank: get its part, assemble, solve; rank 0 prints a JSON line per rank. ``source``:
    ``slab:FAMILY:N`` (generated per rank), a ``.pvtu`` (its piece read per rank) or a mesh
    file (read on rank 0 and scattered)."""
    from mpi4py import MPI

    from polyfem.mesh.distribute import read_part, scatter_part
    from polyfem.mesh.generate.slab import slab_part
    from polyfem.problems import Poisson
    from polyfem.problems.distributed import PetscSettings, solve_part

    import polyfem

    comm = MPI.COMM_WORLD
    t = time.perf_counter()
    if source.startswith("slab:"):
        _, family, n = source.split(":")
        part = slab_part(family, int(n), comm.Get_rank(), comm.Get_size())
    elif source.endswith(".pvtu"):
        part = read_part(source, comm)
    else:
        part = scatter_part(comm, lambda: polyfem.read_mesh(source))
    t_read = time.perf_counter() - t
    comm.Barrier()
    t = time.perf_counter()
    sol = solve_part(Poisson(exact="sin(x)*exp(y)*z"), part, element, PetscSettings(tol=tol), comm=comm)
    t_total = time.perf_counter() - t
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # MiB (Linux: kB)
    row = {"rank": comm.Get_rank(), "ranks": comm.Get_size(), "read": t_read, "assembly":
                      sol.timings["assembly"], "solve": sol.timings["solve"], "total": t_total, "peak_mib": peak,
                      "errors": sol.timings.get("errors", 0.0), "iterations": sol.info["iterations"],
                      "l2": sol.errors.get("l2"), "dofs": sol.n_dofs, "solver": sol.solver, "part_cells": int(part.mesh.n_cells)}
    rows = comm.gather(row, root=0)  # printed by rank 0: the ranks' lines would interleave
    if comm.Get_rank() == 0:
        for r in rows:
            print(json.dumps(r), flush=True)


def write_pieces(mesh, path: str, ranks: int):
    """The mesh as one VTU piece per rank and a .pvtu index (what a distributed run writes)."""
    import numpy as np

    from polyfem.mesh.partition import mesh_part, sfc_partition, vertex_owners
    from polyfem.report.vtu import write_piece
    from polyfem.results import LevelResult

    cut = sfc_partition(mesh, ranks)
    owners = vertex_owners(mesh, cut)
    for r in range(ranks):
        p = mesh_part(mesh, cut, r, owners)
        lv = LevelResult(label="mesh", mesh=p.mesh, n_dofs=0, h=0.0, u=np.zeros(p.mesh.n_vertices),
                         dof_positions=p.mesh.points, errors={}, timings={}, vertex_dofs=np.arange(p.mesh.n_vertices),
                         part=p)
        write_piece(path, lv, index=r == 0)


def serial(path: str, element: str, tol: float) -> dict:
    import polyfem
    from polyfem.problems import Poisson

    mesh = polyfem.read_mesh(path)
    t = time.perf_counter()
    sol = Poisson(exact="sin(x)*exp(y)*z").solve(mesh, element, tol=tol)
    return {"assembly": sol.timings["assembly"], "solve": sol.timings["solve"], "total": time.perf_counter() - t,
            "solver": sol.solver, "l2": sol.errors.get("l2"), "dofs": sol.n_dofs, "cells": mesh.n_cells}


def interface_stats(mesh, partition, parts_list=(2, 4, 8, 16, 32, 64)) -> list[tuple[int, float]]:
    """For every number of parts: the fraction of vertices whose cells lie in several parts
    (the DoFs whose rows need a halo, and whose values travel in a matrix-vector product)."""
    cv = mesh.cell_vertices
    out = []
    for k in parts_list:
        part = partition(mesh, k)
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
    ap.add_argument("--families", nargs="+", default=["voronoi_cube", "tets"])
    ap.add_argument("--worker", nargs=3, metavar=("MESH", "ELEMENT", "TOL"), help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.worker:
        return worker(a.worker[0], a.worker[1], float(a.worker[2]))
    import polyfem
    from polyfem.mesh.generate import generate

    from polyfem.mesh.generate.families import FAMILIES

    env = {**os.environ, "OMPI_ALLOW_RUN_AS_ROOT": "1", "OMPI_ALLOW_RUN_AS_ROOT_CONFIRM": "1"}
    with tempfile.TemporaryDirectory() as tmp:
        for family, element, levels in (("voronoi_cube", "vr", a.levels), ("tets", "p1", [lv + 2 for lv in a.levels])):
            if family not in a.families:
                continue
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
                    if family == "tets":  # generated per rank
                        source, how = f"slab:tets:{FAMILIES['tets'].size_at(lv)}", "slabs generated per rank"
                    elif n > 1:  # the pieces of a distributed run, each read by its rank
                        source, how = str(Path(tmp) / f"{family}_{lv}_{n}.pvtu"), "pieces read per rank"
                        write_pieces(mesh, source, n)
                    else:
                        source, how = path, "read"
                    p = subprocess.run(["mpirun", "-n", str(n), sys.executable, __file__, "--worker", source, element,
                                        str(a.tol)], capture_output=True, text=True, env=env)
                    if p.returncode != 0:
                        print(f"  {n} rank(s): failed: {p.stderr.strip().splitlines()[-1:]}")
                        continue
                    rows = [json.loads(line) for line in p.stdout.splitlines() if line.startswith("{")]
                    worst = {k: max(r[k] for r in rows) for k in ("read", "assembly", "solve", "errors", "total", "peak_mib")}
                    peaks = ", ".join("%.0f" % r["peak_mib"] for r in sorted(rows, key=lambda r: r["rank"]))
                    cells = ", ".join(str(r["part_cells"]) for r in sorted(rows, key=lambda r: r["rank"]))
                    print(f"  {n} rank(s), {rows[0]['solver'].split(' on ')[0]} ({how}: {worst['read']:.2f} s; cells per rank {cells}): assembly "
                          f"{worst['assembly']:.2f} s, solve {worst['solve']:.2f} s "
                          f"({rows[0]['iterations']} iterations; errors {worst['errors']:.2f} s; serial/this: {s['total'] / worst['total']:.2f}); peak {peaks} MiB per rank; "
                          f"l2 {rows[0]['l2']:.3e} (serial {s['l2']:.3e})", flush=True)
                if family == "voronoi_cube" and lv == levels[-1]:
                    from polyfem.mesh.partition import metis_partition, sfc_partition

                    for name, cut in (("Morton", sfc_partition), ("METIS", metis_partition)):
                        t = time.perf_counter()
                        stats = interface_stats(mesh, cut)
                        print(f"  interface vertices (fraction) per parts, {name} ({time.perf_counter() - t:.1f} s for "
                              "all): " + ", ".join(f"{k}: {f:.3f}" for k, f in stats))


if __name__ == "__main__":
    main()
