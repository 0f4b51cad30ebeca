"""Sparse direct solvers side by side on polyfem's systems: the pip-installable ones
against CHOLMOD (scikit-sparse, needs Debian's libsuitesparse-dev) and scipy's SuperLU.

    python scripts/bench_direct.py [--systems all] [--solvers all] [--repeat 2]

Systems (Dirichlet-reduced, symmetric positive definite):
- ``p1_2d``: Poisson, P1 on a triangle grid (588 289 unknowns);
- ``vr_3d``: Poisson, vr on 3000 Voronoi polyhedra (16 401 unknowns);
- ``vr2_3d``: Poisson, quadratic vr on 1000 Voronoi polyhedra (15 400 unknowns);
- ``elast_2d``: elasticity, P1 on a triangle grid (293 378 unknowns);
- ``elast_3d``: elasticity, P1 on Kuhn tetrahedra (20 577 unknowns);
- ``heat``: the heat-geodesics system M + t K of the cotan Laplacian on the unit sphere
  of 1.3 M triangles (655 362 unknowns): one factorization, one solve, as potpourri3d's
  ``MeshHeatMethodDistanceSolver`` does per query set.

Solvers (each skipped with a note when not installed): ``cholespy`` (CHOLMOD bundled in a
wheel), ``pypardiso`` (Intel MKL PARDISO, wheels on x86-64), ``cholmod`` (scikit-sparse),
``superlu`` (scipy). Printed per system: the factorization and one solve in seconds (best
of --repeat) and the ratio to CHOLMOD in the same run (or to SuperLU without CHOLMOD),
and the relative residual.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import polyfem  # noqa: E402
from polyfem.mesh.generate import generate, tet_cube, voronoi_cube  # noqa: E402


def interior(K, free):
    return K[free][:, free].tocsr()


def p1_2d():
    m = generate("triangles", 8)  # 257 x 257 vertices
    return interior(polyfem.stiffness(m, "p1"), ~m.is_boundary_vertex)


def vr_3d():
    m = voronoi_cube(3000, seed=1, lloyd=2)
    return interior(polyfem.stiffness(m, "vr"), ~m.is_boundary_vertex)


def vr2_3d():
    m = voronoi_cube(1000, seed=1, lloyd=2)
    K = polyfem.stiffness(m, "vr", order=2)
    x = polyfem.dof_positions(m, "vr", order=2)
    on = np.isclose(x, 0).any(axis=1) | np.isclose(x, 1).any(axis=1)
    return interior(K, ~on)


def elast_2d():
    m = generate("triangles", 7)
    K = polyfem.elasticity(m, "p1", E=1.0, nu=0.3)
    return interior(K, ~np.repeat(m.is_boundary_vertex, 2))


def elast_3d():
    m = tet_cube(20)
    K = polyfem.elasticity(m, "p1", E=1.0, nu=0.3)
    return interior(K, ~np.repeat(m.is_boundary_vertex, 3))


def heat():
    m = generate("sphere_triangles", 8)
    K, M = polyfem.stiffness(m, "p1"), polyfem.mass(m, "p1", lumped=True)
    h = np.mean(np.linalg.norm(m.points[m.edges[:, 0]] - m.points[m.edges[:, 1]], axis=1))
    return (M + h * h * K).tocsr()


SYSTEMS = {"p1_2d": p1_2d, "vr_3d": vr_3d, "vr2_3d": vr2_3d, "elast_2d": elast_2d, "elast_3d": elast_3d, "heat": heat}


def with_cholespy(A):
    from cholespy import CholeskySolverD, MatrixType

    A = A.tocsr()
    s = CholeskySolverD(A.shape[0], A.indptr.astype(np.int32), A.indices.astype(np.int32), A.data, MatrixType.CSR)

    def solve(b):
        x = np.zeros_like(b)
        s.solve(b, x)
        return x

    return solve


def with_pypardiso(A):
    import pypardiso

    solver = pypardiso.PyPardisoSolver(mtype=2)  # real symmetric positive definite
    U = sp.triu(A, format="csr")
    solver.factorize(U)
    return lambda b: solver.solve(U, b)


def with_cholmod(A):
    from sksparse.cholmod import cholesky

    return cholesky(A.tocsc())


def with_superlu(A):
    return spla.splu(A.tocsc(), permc_spec="COLAMD").solve


SOLVERS = {"cholespy": with_cholespy, "pypardiso": with_pypardiso, "cholmod": with_cholmod, "superlu": with_superlu}
#: SuperLU's fill on these 3D systems takes minutes: left out above these sizes
SUPERLU_MAX = {"heat": 0}


def available(name):
    try:
        __import__({"cholespy": "cholespy", "pypardiso": "pypardiso", "cholmod": "sksparse.cholmod",
                    "superlu": "scipy"}[name])
    except ImportError:
        return False
    return True


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--systems", nargs="*", default=list(SYSTEMS), choices=list(SYSTEMS))
    ap.add_argument("--solvers", nargs="*", default=list(SOLVERS), choices=list(SOLVERS))
    ap.add_argument("--repeat", type=int, default=2)
    args = ap.parse_args(argv)
    solvers = [s for s in args.solvers if available(s)]
    for s in set(args.solvers) - set(solvers):
        print(f"({s} is not installed: left out)")
    peer = "cholmod" if "cholmod" in solvers else "superlu"
    print(f"{'system':>9} {'unknowns':>9} {'nnz':>10} " + "".join(f"{s:>22}" for s in solvers)
          + f"   (factorize + solve s, ratio to {peer})")
    for name in args.systems:
        A = SYSTEMS[name]()
        b = np.random.default_rng(0).standard_normal(A.shape[0])
        times, notes = {}, {}
        for s in solvers:
            if s == "superlu" and A.shape[0] > SUPERLU_MAX.get(name, 10**9):
                notes[s] = "left out"
                continue
            best = np.inf
            for _ in range(args.repeat):
                t = time.perf_counter()
                solve = SOLVERS[s](A)
                x = solve(b)
                best = min(best, time.perf_counter() - t)
            res = np.linalg.norm(A @ x - b) / np.linalg.norm(b)
            times[s], notes[s] = best, f"res {res:.0e}"
        ref = times.get(peer)
        cells = []
        for s in solvers:
            if s not in times:
                cells.append(f"{notes[s]:>22}")
                continue
            ratio = f" {times[s] / ref:.2f}x" if ref else ""
            cells.append(f"{times[s]:>10.2f}{ratio:>7} {notes[s]:>4}"[-22:].rjust(22))
        print(f"{name:>9} {A.shape[0]:>9} {A.nnz:>10} " + "".join(cells), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
