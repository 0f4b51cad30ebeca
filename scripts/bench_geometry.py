"""Geometry processing side by side with libigl, potpourri3d and robust_laplacian, in one run.

    python scripts/bench_geometry.py [--shared ../shared] [--level 8] [--repeat 3]

Prints, on the same meshes and with the same measures:
1. matrices: polyfem's cotan stiffness and lumped mass against igl.cotmatrix (which is −K)
   and igl.massmatrix (barycentric), polyfem's idt against igl.intrinsic_delaunay_cotmatrix
   and against robust_laplacian (mollify 0): the largest entry difference, relative;
2. heat-method geodesics on the unit sphere (levels 3–5 and --level): mean error against the
   great-circle distance, polyfem (cotan, idt, diamond) and potpourri3d's
   MeshHeatMethodDistanceSolver (its default: the intrinsic Delaunay "robust" Laplacian) and
   igl.heat_geodesics;
3. the effect of slivers: the same sphere with random edges split at 1 % of their length
   (the surface unchanged, the triangulation full of slivers), and with its vertices moved
   tangentially (obtuse triangles): cotan against idt, refined idt (25° and 30°, its DoFs
   and build time) and potpourri3d;
4. times: operator build (cotan vs igl.cotmatrix, idt vs robust_laplacian) and one geodesic
   query after the factorization, on the bunny (69 k triangles) and on a sphere of
   20·4^level triangles (level 8: 1.3 M); Laplacian editing on the bunny: factorization and
   one handle move.
"""

from __future__ import annotations

import argparse
import time
import warnings
from pathlib import Path

import numpy as np
import scipy.sparse as sp

import polyfem
from polyfem.geometry import HeatGeodesics, LaplacianEditor
from polyfem.mesh.generate import generate


def best(fn, repeat=2):
    out, ts = None, []
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        ts.append(time.perf_counter() - t)
    return out, min(ts)


def split_edges(mesh, fraction, at=0.01, seed=0):
    """Split a random set of interior edges (no two in one triangle) at ``at`` of their
    length: four slivers per split, the surface unchanged."""
    rng = np.random.default_rng(seed)
    T = mesh.faces.values.reshape(-1, 3)
    X = mesh.points
    a, b = T.ravel(), T[:, [1, 2, 0]].ravel()
    n = mesh.n_vertices
    key = {(int(x), int(y)): i for i, (x, y) in enumerate(zip(a, b))}
    cand = rng.permutation(len(a))[: int(fraction * len(a))]
    used = np.zeros(len(T), bool)
    newX, newT, k = [X], [], n
    drop = np.zeros(len(T), bool)
    for h in cand:
        t1 = h // 3
        g = key.get((int(b[h]), int(a[h])))
        if g is None or used[t1] or used[g // 3]:
            continue
        t2 = g // 3
        used[t1] = used[t2] = True
        i, j = a[h], b[h]
        c = T[t1][(h % 3 + 2) % 3]
        d = T[t2][(g % 3 + 2) % 3]
        newX.append((X[i] + at * (X[j] - X[i]))[None])
        newT += [[i, k, c], [k, j, c], [j, k, d], [k, i, d]]
        drop[t1] = drop[t2] = True
        k += 1
    return polyfem.Mesh(np.vstack(newX), np.vstack([T[~drop], np.array(newT)]))


def refined(m, error=True) -> str:
    """Refined idt at 25° and 30° on m: new DoFs, smallest angle, build time (s), geodesic error."""
    out = []
    for angle in (25.0, 30.0):
        fresh = polyfem.Mesh(m.points, m.faces)
        t = time.perf_counter()
        el = polyfem.get_element("idt", fresh, refine=True, min_angle=angle)
        polyfem.stiffness(fresh, el)
        dt = time.perf_counter() - t
        it = el.triangulation(fresh)
        L = it.length.reshape(-1, 3)
        l0, l1, l2 = L.T
        cos = np.stack([(l0**2 + l2**2 - l1**2) / (2 * l0 * l2), (l0**2 + l1**2 - l2**2) / (2 * l0 * l1),
                        (l1**2 + l2**2 - l0**2) / (2 * l1 * l2)], 1)
        smallest = np.degrees(np.arccos(np.clip(cos, -1, 1))).min()
        err = f", error {mean_error(fresh, HeatGeodesics(fresh, el).distance([0])):.2e}" if error else ""
        out.append(f"refined {angle:g}°: +{el.layout(fresh).n_dofs - fresh.n_vertices} DoFs, smallest angle "
                   f"{smallest:.1f}° ({el.refinement(fresh).skipped} skipped), {dt:.2f} s{err}")
    return "; ".join(out)


def mean_error(mesh, d, src=0):
    exact = np.arccos(np.clip(mesh.points @ mesh.points[src], -1, 1))
    return float(np.mean(np.abs(d - exact)) / np.pi)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--shared", type=Path, default=Path(__file__).resolve().parents[1].parent / "shared")
    ap.add_argument("--level", type=int, default=8)
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args()
    warnings.simplefilter("ignore")
    import igl
    import potpourri3d as pp3d
    import robust_laplacian

    bunny_path = a.shared / "data" / "models" / "stanford-bunny.obj"
    meshes = {"sphere_4": generate("sphere_triangles", 4)}
    if bunny_path.is_file():
        meshes["bunny"] = polyfem.read_mesh(bunny_path)
    print("1. matrices (max |difference| / max |entry|)")
    for name, m in meshes.items():
        V, F = np.ascontiguousarray(m.points), np.ascontiguousarray(m.faces.values.reshape(-1, 3))
        K, M = polyfem.stiffness(m, "p1"), polyfem.mass(m, "p1", lumped=True)
        Ki = -igl.cotmatrix(V, F)
        Mi = igl.massmatrix(V, F, igl.MASSMATRIX_TYPE_BARYCENTRIC)
        Kd = polyfem.stiffness(m, "idt")
        Kr, _ = robust_laplacian.mesh_laplacian(V, F, mollify_factor=0.0)
        print(f"  {name:9s} cotan vs igl.cotmatrix {abs(K - Ki).max() / abs(Ki).max():.1e}, mass vs igl.massmatrix "
              f"{abs(M - Mi).max() / Mi.max():.1e}; idt vs robust_laplacian {abs(Kd - Kr).max() / abs(Kr).max():.1e}")
    print("2. geodesics on the unit sphere: mean |error| / π (source: vertex 0)")
    for level in (3, 4, 5):
        m = generate("sphere_triangles", level)
        V, F = np.ascontiguousarray(m.points), np.ascontiguousarray(m.faces.values.reshape(-1, 3))
        row = {el: mean_error(m, HeatGeodesics(m, el).distance([0])) for el in ("cotan", "idt", "diamond")}
        row["potpourri3d"] = mean_error(m, pp3d.MeshHeatMethodDistanceSolver(V, F).compute_distance(0))
        try:
            data = igl.HeatGeodesicsData()
            igl.heat_geodesics_precompute(V, F, data)
            d = igl.heat_geodesics_solve(data, np.array([0], dtype=np.int64))
            row["igl"] = mean_error(m, np.asarray(d).ravel())
        except (TypeError, AttributeError, RuntimeError):  # libigl's binding varies by version
            row["igl"] = float("nan")
        print(f"  level {level} ({m.n_vertices} vertices): " + ", ".join(f"{k} {v:.2e}" for k, v in row.items()))
    print("3. slivers: sphere level 4, edges split near an end")
    base = generate("sphere_triangles", 4)
    for frac, at in ((0.0, 0.0), (0.3, 1e-2), (0.3, 1e-4)):
        m = split_edges(base, frac, at) if frac else base
        e = {el: mean_error(m, HeatGeodesics(m, el).distance([0])) for el in ("cotan", "idt")}
        V, F = np.ascontiguousarray(m.points), np.ascontiguousarray(m.faces.values.reshape(-1, 3))
        e["potpourri3d"] = mean_error(m, pp3d.MeshHeatMethodDistanceSolver(V, F).compute_distance(0))
        print(f"  {frac:.0%} of the half-edges split at {at:g} ({m.n_faces} triangles): "
              + ", ".join(f"{k} {v:.2e}" for k, v in e.items()))
    print("3b. obtuse triangles: sphere level 4, vertices moved tangentially by up to a fraction of h")
    rng = np.random.default_rng(0)
    h = base.mean_edge_length
    for amount in (0.3, 0.45):
        X = base.points + amount * h * rng.uniform(-1, 1, base.points.shape)
        m = polyfem.Mesh(X / np.linalg.norm(X, axis=1, keepdims=True), base.faces.values.reshape(-1, 3))
        K = polyfem.stiffness(m, "p1")
        negative = int(((K - sp.diags(K.diagonal())).data > 0).sum())
        e = {el: mean_error(m, HeatGeodesics(m, el).distance([0])) for el in ("cotan", "idt")}
        V, F = np.ascontiguousarray(m.points), np.ascontiguousarray(m.faces.values.reshape(-1, 3))
        e["potpourri3d"] = mean_error(m, pp3d.MeshHeatMethodDistanceSolver(V, F).compute_distance(0))
        print(f"  {amount:.2f} h ({negative} negative cotan weights): " + ", ".join(f"{k} {v:.2e}" for k, v in e.items()))
        print("    " + refined(m))
    if "bunny" in meshes:
        print(f"  bunny: {refined(meshes['bunny'], error=False)}")
    print("4. times (s, best of --repeat)")
    big = generate("sphere_triangles", a.level)
    timed = dict(meshes)
    timed[f"sphere_{a.level}"] = big
    for name, m in timed.items():
        if name == "sphere_4":
            continue
        V, F = np.ascontiguousarray(m.points), np.ascontiguousarray(m.faces.values.reshape(-1, 3))
        _, t_mesh = best(lambda: polyfem.Mesh(V, F), a.repeat)  # validation, orientation, edges

        def build(el):  # on a freshly validated mesh: nothing cached but its connectivity
            ts = []
            for _ in range(a.repeat):
                fresh = polyfem.Mesh(V, F)
                t = time.perf_counter()
                polyfem.stiffness(fresh, el)
                ts.append(time.perf_counter() - t)
            return min(ts)

        t_ours = build("p1")
        _, t_igl = best(lambda: igl.cotmatrix(V, F), a.repeat)
        t_idt = build("idt")
        _, t_rl = best(lambda: robust_laplacian.mesh_laplacian(V, F, mollify_factor=0.0), a.repeat)
        t0 = time.perf_counter()
        hg = HeatGeodesics(m, "cotan")
        hg.distance([0])
        t_pre = time.perf_counter() - t0
        _, t_q = best(lambda: hg.distance([1]), a.repeat)
        t0 = time.perf_counter()
        pp = pp3d.MeshHeatMethodDistanceSolver(V, F)
        pp.compute_distance(0)
        t_pp_pre = time.perf_counter() - t0
        _, t_pp = best(lambda: pp.compute_distance(1), a.repeat)
        print(f"  {name} ({len(F)} triangles): polyfem.Mesh {t_mesh:.3f}; cotan build {t_ours:.3f} (igl {t_igl:.3f}, ratio "
              f"{t_ours / t_igl:.2f}); idt build {t_idt:.3f} (robust_laplacian {t_rl:.3f}, ratio {t_idt / t_rl:.2f}); "
              f"geodesics first query {t_pre:.2f} then {t_q:.3f} (potpourri3d {t_pp_pre:.2f} then {t_pp:.3f}, "
              f"ratio {t_q / t_pp:.2f})")
    if "bunny" in meshes:
        m = meshes["bunny"]
        X = m.points
        anchors = np.flatnonzero(X[:, 1] < np.quantile(X[:, 1], 0.2))
        handles = np.flatnonzero(X[:, 1] > np.quantile(X[:, 1], 0.95))
        ed, t_f = best(lambda: LaplacianEditor(m, anchors, handles, "cotan"), 1)
        _, t_m = best(lambda: ed.deform(X[handles] + [0, 0.01, 0]), a.repeat)
        print(f"  bunny editing: factorization {t_f:.2f}, one handle move {1e3 * t_m:.1f} ms")


if __name__ == "__main__":
    main()
