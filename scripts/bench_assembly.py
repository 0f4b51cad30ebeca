"""P1 (or P2) stiffness + mass assembly: polyfem against scikit-fem in the same run.

    python scripts/bench_assembly.py [--tri N] [--tet N] [--repeat R] [--order 2]

Meshes: ``triangle_square(N)`` (2 N² triangles; N=708 gives ~1M) and ``tet_cube(N)``
(6 N³ tetrahedra; N=32 gives ~197k). Timed: everything from a built mesh to the CSR
matrices K and M (polyfem: local batches + scatter; scikit-fem: Basis + two assembles).
Prints the best of R runs, the ratio polyfem / scikit-fem and polyfem's peak extra memory.
polyfem is timed twice: through the COO route (its clique patterns dropped before every run:
what a single assembly on a new mesh costs, like scikit-fem's) and warm, once the mesh's
clique pattern exists (from its third assembly on).
"""

from __future__ import annotations

import argparse
import sys
import time
import tracemalloc
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))



def best(fn, repeat):
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return min(times), out


def polyfem_km(mesh, warm=False, element="p1"):
    import polyfem
    from polyfem.mesh.cache import clear_cache
    from polyfem.sparse import CLIQUE_PATTERNS

    # time the local work too, not only the scatter; cold: the clique pattern dropped as well
    clear_cache(mesh, keep=(lambda key: key == CLIQUE_PATTERNS) if warm else None)
    return polyfem.stiffness(mesh, element), polyfem.mass(mesh, element)


def skfem_km(m, order=1):
    import skfem
    from skfem.models.poisson import laplace, mass

    tri = isinstance(m, skfem.MeshTri)
    e = (skfem.ElementTriP1() if tri else skfem.ElementTetP1()) if order == 1 else (
        skfem.ElementTriP2() if tri else skfem.ElementTetP2())
    b = skfem.Basis(m, e)
    return laplace.assemble(b), mass.assemble(b), b.doflocs.T


def matching(ours, theirs):
    """The permutation p with ours[p] == theirs (DoF positions, by lexicographic sorts)."""
    a, b = np.round(ours, 9), np.round(theirs, 9)
    oa, ob = np.lexsort(a.T[::-1]), np.lexsort(b.T[::-1])
    p = np.empty(len(b), dtype=np.int64)
    p[ob] = oa
    return p


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--tri", type=int, default=708)
    ap.add_argument("--tet", type=int, default=32)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--order", type=int, default=1, choices=(1, 2), help="1: p1 (default), 2: p2")
    a = ap.parse_args()
    element = "p1" if a.order == 1 else "p2"
    import skfem

    import polyfem
    from polyfem.mesh.generate import tet_cube, triangle_square

    rows = []
    for label, mesh in (("triangles", triangle_square(a.tri)), ("tetrahedra", tet_cube(a.tet))):
        if mesh.kind == "volume":
            sm = skfem.MeshTet(mesh.points.T.copy(), mesh.tets.T.copy())
        else:
            sm = skfem.MeshTri(mesh.points.T.copy(), mesh.faces.values.reshape(-1, 3).T.copy())
        tp, (K, M) = best(lambda: polyfem_km(mesh, element=element), a.repeat)
        polyfem_km(mesh, warm=True, element=element)
        polyfem_km(mesh, warm=True, element=element)  # the third assembly builds the pattern
        tw, _ = best(lambda: polyfem_km(mesh, warm=True, element=element), a.repeat)
        ts, (Ks, Ms, locs) = best(lambda: skfem_km(sm, a.order), a.repeat)
        p = matching(polyfem.dof_positions(mesh, element), locs)
        K, M = K[p][:, p], M[p][:, p]
        err = max(abs(K - Ks).max() / abs(Ks).max(), abs(M - Ms).max() / abs(Ms).max())
        tracemalloc.start()
        polyfem_km(mesh, element=element)
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        nnz_bytes = (K.nnz + M.nnz) * 12
        rows.append((label, mesh.n_cells, mesh.n_vertices, tp, tw, ts, tp / ts, tw / ts, err, peak / nnz_bytes))
    print(f"{'mesh':<11} {'cells':>9} {'vertices':>9} {'polyfem s':>10} {'warm s':>8} {'skfem s':>9} {'ratio':>6} "
          f"{'warm':>6} {'max rel diff':>13} {'peak/nnz':>9}")
    for r in rows:
        print(f"{r[0]:<11} {r[1]:>9d} {r[2]:>9d} {r[3]:>10.3f} {r[4]:>8.3f} {r[5]:>9.3f} {r[6]:>6.2f} {r[7]:>6.2f} "
              f"{r[8]:>13.1e} {r[9]:>9.1f}")
    print("ratio = polyfem time (COO route) / scikit-fem time (target <= 1.0); warm = with the mesh's clique pattern; "
          "peak/nnz = peak traced memory (COO route) over the CSR size")


if __name__ == "__main__":
    main()
