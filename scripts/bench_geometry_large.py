"""Geometry processing on the unit sphere of 1.3 M triangles (level 8, 655 362 vertices)
against potpourri3d and libigl, measured in the same run, with the solver the install has
(PARDISO in the plain install, CHOLMOD where scikit-sparse is installed).

    python scripts/bench_geometry_large.py [--level 8] [--skip-peer-biharmonic]

Rows (seconds; "first" includes every factorization, "again" is one more call on the
built object where the method has one):

- heat geodesics from one vertex: ``HeatGeodesics`` against potpourri3d's
  ``MeshHeatMethodDistanceSolver`` (same t = h², same cotan Laplacian); the mean error
  within distance 1 of the source (beyond it the heat underflows at level 8, for both);
- smoothing, one implicit step of t = 1 h² (``smooth(..., flow=False)``) against libigl's
  cotangent and Voronoi mass matrices solved by scipy (``factorized``: what a libigl user
  in Python writes; libigl's Python bindings have no smoothing solver);
- deformation: a 20° twist of the top cap with the bottom cap fixed,
  ``k_harmonic_deformation`` with k = 1 and 2 against ``igl.harmonic`` (the same method);
  and ``LaplacianEditor`` (hard constraints; build = factorization, then one deform; another
  handle position = one more deform), against ``igl.harmonic`` with k = 1, which factorizes
  at every call (libigl has no Laplacian editing).

The ratio is polyfem's time over the peer's (below 1: polyfem is faster).
"""

from __future__ import annotations

import argparse
import time
import warnings

import numpy as np

from polyfem.geometry import HeatGeodesics, LaplacianEditor, k_harmonic_deformation, smooth
from polyfem.mesh.generate import generate
from polyfem.solvers import cholmod_available, pardiso_available


def timed(fn):
    t = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t


def twist(points, handles, angle):
    c, s = np.cos(angle), np.sin(angle)
    p = points[handles]
    return np.column_stack([c * p[:, 0] - s * p[:, 1], s * p[:, 0] + c * p[:, 1], p[:, 2]])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--level", type=int, default=8)
    ap.add_argument("--skip-peer-biharmonic", action="store_true", help="leave out igl.harmonic with k = 2")
    args = ap.parse_args(argv)
    warnings.simplefilter("ignore")
    import igl
    import potpourri3d as pp3d
    import scipy.sparse.linalg as spla

    mesh = generate("sphere_triangles", args.level)
    V, F = np.asarray(mesh.points), mesh.faces.values.reshape(-1, 3)
    h = mesh.mean_edge_length
    print(f"sphere level {args.level}: {mesh.n_vertices} vertices, {len(F)} triangles; direct solver: "
          f"{'CHOLMOD' if cholmod_available() else 'PARDISO' if pardiso_available() else 'SuperLU'}")
    rows = []

    src = int(np.argmax(V[:, 0]))
    geo, t1 = timed(lambda: HeatGeodesics(mesh))
    d, t2 = timed(lambda: geo.distance([src]))
    _, t3 = timed(lambda: geo.distance([int(np.argmin(V[:, 0]))]))
    solver, p1 = timed(lambda: pp3d.MeshHeatMethodDistanceSolver(V, F))
    dp, p2 = timed(lambda: solver.compute_distance(src))
    _, p3 = timed(lambda: solver.compute_distance(int(np.argmin(V[:, 0]))))
    unit = V / np.linalg.norm(V, axis=1)[:, None]
    exact = np.arccos(np.clip(unit @ unit[src], -1, 1))
    # within distance 1: farther out the heat of t = h² underflows at this resolution (about
    # 1 000 edges to the antipode), for potpourri3d's solver as for this one
    near = exact < 1.0
    rows.append(("heat geodesics, first", t1 + t2, p1 + p2,
                 f"mean error (d < 1) {np.abs(d - exact)[near].mean():.2e} / potpourri3d "
                 f"{np.abs(dp - exact)[near].mean():.2e}"))
    rows.append(("heat geodesics, again", t3, p3, ""))

    sm, t = timed(lambda: smooth(mesh, 1.0, t_unit="h2", flow=False, fix_boundary=False))

    def peer_smooth():
        L = igl.cotmatrix(V, F)
        M = igl.massmatrix(V, F, igl.MASSMATRIX_TYPE_VORONOI)
        solve = spla.factorized((M - h * h * L).tocsc())
        return np.column_stack([solve(M @ V[:, k]) for k in range(3)])

    ps, p = timed(peer_smooth)
    rows.append(("smoothing, one step t = h²", t, p,
                 f"max |x - peer| / h {np.abs(np.asarray(sm.points) - ps).max() / h:.1e} (lumped against Voronoi mass)"))

    top = np.flatnonzero(V[:, 2] > 0.8)
    bottom = np.flatnonzero(V[:, 2] < -0.8)
    b = np.concatenate([bottom, top])
    bc = np.concatenate([V[bottom], twist(V, top, np.radians(20))])
    for k in (1, 2):
        y, t = timed(lambda: k_harmonic_deformation(mesh, b, bc, k=k))
        if k == 2 and args.skip_peer_biharmonic:
            rows.append((f"k-harmonic deformation, k = {k}", t, None, ""))
            continue
        yi, p = timed(lambda: V + igl.harmonic(V, F, b, bc - V[b], k))
        rows.append((f"k-harmonic deformation, k = {k}", t, p, f"max |x - igl| {np.abs(y - yi).max():.1e}"
                     + (" (igl: Voronoi mass)" if k == 2 else "")))
        if k == 1:
            peer_k1 = p
    ed, t1 = timed(lambda: LaplacianEditor(mesh, bottom, top))
    _, t2 = timed(lambda: ed.deform(twist(V, top, np.radians(20))))
    _, t3 = timed(lambda: ed.deform(twist(V, top, np.radians(25))))
    rows.append(("Laplacian editing: build + first move", t1 + t2, peer_k1,
                 "peer: igl.harmonic k = 1 (libigl has no Laplacian editing)"))
    rows.append(("Laplacian editing: another handle position", t3, peer_k1, "igl.harmonic factorizes again"))

    print(f"{'task':<44} {'polyfem s':>10} {'peer s':>9} {'ratio':>7}  note")
    for name, ours, peer, note in rows:
        ratio = f"{ours / peer:6.2f}x" if peer else "      —"
        print(f"{name:<44} {ours:>10.2f} {peer if peer is not None else float('nan'):>9.2f} {ratio}  {note}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
