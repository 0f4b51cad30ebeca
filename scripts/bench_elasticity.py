"""3D elasticity, assembly and AMG-CG solve: polyfem's vr (order 1 and 2) on hexahedra
against scikit-fem's P1 and P2 tetrahedra with the same solver, in one run.

    python scripts/bench_elasticity.py [--dofs 100000 300000] [--tol 1e-8]

Problem: the unit cube clamped at z = 0 under the body force (0, 0, −1), E = 1, ν = 0.3.
For each target size and family the mesh is sized to about that many DoFs; timed:
- assembly: from a built mesh to the CSR elasticity matrix (polyfem.elasticity;
  scikit-fem: Basis + linear_elasticity.assemble);
- solve: the free block solved by CG with polyfem's AMG preconditioner (polyfem.solvers:
  smoothed aggregation with the six rigid motions; for the quadratic families the
  p-multigrid cycle on the vertex space), rtol --tol; its iterations and the peak memory of
  the process so far.
"""

from __future__ import annotations

import argparse
import resource
import sys
import time
from pathlib import Path

import numpy as np
import scipy.sparse as sp

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

E, NU = 1.0, 0.3


def _rigid(x):
    n = len(x)
    modes = [np.tile(np.eye(3)[i], (n, 1)) for i in range(3)]
    for i, j in ((0, 1), (1, 2), (0, 2)):
        m = np.zeros((n, 3))
        m[:, i], m[:, j] = -x[:, j], x[:, i]
        modes.append(m)
    return np.stack([m.reshape(-1) for m in modes], axis=1)


def _vertex_space(n_dofs, positions, vertex_dofs, interp):
    """(P, rows) of all 3 n unknowns from the vertex unknowns (interleaved components)."""
    V = sp.kron(interp, sp.identity(3), format="csr")
    rows = (vertex_dofs[:, None] * 3 + np.arange(3)).ravel()
    return V, rows


def solve(K, positions, fixed_nodes, coarse=None, tol=1e-8):
    from polyfem.solvers import solve as solve_linear

    n = len(positions)
    fixed = np.zeros(3 * n, dtype=bool)
    fixed[(fixed_nodes[:, None] * 3 + np.arange(3)).ravel()] = True
    free = np.flatnonzero(~fixed)
    b = np.zeros(3 * n)
    b[2::3] = -1.0 / n  # a lumped uniform body force
    A = K[free][:, free].tocsr()
    c = None
    if coarse is not None:
        P, rows = coarse
        pos = np.full(3 * n, -1)
        pos[free] = np.arange(len(free))
        keep = np.flatnonzero(pos[rows] >= 0)
        c = (P[free][:, keep].tocsr(), pos[rows[keep]])
    t = time.perf_counter()
    _, info = solve_linear(A, b[free], method="amg", tol=tol, dim=3, near_null=_rigid(positions)[free],
                           degree=2 if coarse is not None else 1, coarse=c)
    return time.perf_counter() - t, info.iterations


def polyfem_case(order, target, tol):
    import polyfem
    from polyfem.mesh.generate import hex_cube

    per_cell = 3 if order == 1 else 12  # DoFs per hexahedron: vertices (and edges) x 3
    n = max(2, round((target / per_cell) ** (1 / 3)))
    mesh = hex_cube(n)
    el = polyfem.get_element("vr", order=order)
    t = time.perf_counter()
    K = polyfem.elasticity(mesh, el, E=E, nu=NU)
    ta = time.perf_counter() - t
    layout = polyfem.get_element(el, mesh).layout(mesh)
    pos = layout.positions
    fixed = np.flatnonzero(pos[:, 2] < 1e-12)
    coarse = None
    if order == 2:
        V = layout.vertex_interpolation(mesh)
        coarse = _vertex_space(layout.n_dofs, pos, layout.vertex_dofs, V)
    ts, its = solve(K, pos, fixed, coarse, tol)
    return f"vr order {order} (hexes n={n})", K.shape[0], ta, ts, its


def skfem_case(order, target, tol):
    import skfem
    from skfem.models.elasticity import lame_parameters, linear_elasticity

    from polyfem.mesh.generate import tet_cube

    per_cell = 0.5 if order == 1 else 4.0 / 1.3  # DoFs per Kuhn tet (3 per node)
    n = max(2, round((target / (6 * per_cell)) ** (1 / 3)))
    m = tet_cube(n)
    sm = skfem.MeshTet(m.points.T.copy(), m.tets.T.copy())
    e = skfem.ElementVector(skfem.ElementTetP1() if order == 1 else skfem.ElementTetP2())
    t = time.perf_counter()
    b = skfem.Basis(sm, e)
    K = linear_elasticity(*lame_parameters(E, NU)).assemble(b).tocsr()
    ta = time.perf_counter() - t
    pos = b.doflocs[:, b.nodal_dofs[0]].T if order == 1 else np.concatenate(
        [b.doflocs[:, b.nodal_dofs[0]].T, b.doflocs[:, b.edge_dofs[0]].T])
    # scikit-fem numbers vector DoFs node-interleaved for nodal and edge DoFs: reorder to ours
    order_ids = np.concatenate([b.nodal_dofs.T.ravel()] + ([b.edge_dofs.T.ravel()] if order == 2 else []))
    K = K[order_ids][:, order_ids].tocsr()
    fixed = np.flatnonzero(pos[:, 2] < 1e-12)
    coarse = None
    if order == 2:  # edge DoFs from their two vertices
        nv = b.nodal_dofs.shape[1]
        edges = sm.edges.T  # (ne, 2)
        ne = len(edges)
        V = sp.vstack([sp.identity(nv, format="csr"),
                       sp.csr_matrix((np.full(2 * ne, 0.5), (np.repeat(np.arange(ne), 2), edges.ravel())), shape=(ne, nv))])
        coarse = _vertex_space(len(pos), pos, np.arange(nv), V.tocsr())
    ts, its = solve(K, pos, fixed, coarse, tol)
    return f"scikit-fem P{order} (tets n={n})", K.shape[0], ta, ts, its


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--dofs", type=int, nargs="*", default=[100_000, 300_000])
    ap.add_argument("--tol", type=float, default=1e-8)
    a = ap.parse_args()
    print(f"{'family':<30} {'DoFs':>9} {'assembly s':>11} {'solve s':>8} {'CG its':>7} {'peak GB':>8}")
    for target in a.dofs:
        for fn, order in ((polyfem_case, 1), (skfem_case, 1), (polyfem_case, 2), (skfem_case, 2)):
            name, n, ta, ts, its = fn(order, target, a.tol)
            peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e6
            print(f"{name:<30} {n:>9} {ta:>11.2f} {ts:>8.2f} {its:>7} {peak:>8.2f}", flush=True)


if __name__ == "__main__":
    main()
