"""The geometry toolbox side by side with its peers (libigl, potpourri3d, pygeodesic), in one run.

    python scripts/bench_geometry_toolbox.py [--shared ../shared]

Each row: what is compared, polyfem's figure, the peer's, and both times (seconds, best of
two). Meshes: unit spheres (icosahedral, levels 3–5), the torus (R = 1, r = 0.4) for
principal curvatures, and the shared models (the Stanford bunny, Spot).
"""

from __future__ import annotations

import argparse
import warnings
from pathlib import Path

import numpy as np
from bench_geometry import best  # noqa: E402  (the scripts folder is on sys.path)

from polyfem.geometry import (PointCloudGeodesics, VectorHeat, exact_geodesics, fill_holes, gaussian_curvature,
                              heat_geodesics, k_harmonic, lscm, principal_curvatures, spectral_conformal, distortion)
from polyfem.geometry.patches import boundary_loops
from polyfem.geometry.sphere_exact import sphere_log_map, sphere_transport
from polyfem.mesh.generate import generate
from polyfem.mesh.generate.sphere import torus_surface
from polyfem.mesh.io import read_mesh


def row(what, ours, theirs, t_ours, t_theirs, peer):
    print(f"| {what} | {ours} | {theirs} ({peer}) | {t_ours:.3g} | {t_theirs:.3g} |")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--shared", type=Path, default=Path(__file__).resolve().parents[1].parent / "shared")
    args = ap.parse_args()
    import igl
    import potpourri3d as pp3d

    warnings.simplefilter("ignore")
    models = args.shared / "data" / "models"
    bunny = read_mesh(models / "stanford-bunny.obj")
    spot = read_mesh(models / "spot_triangulated.obj")
    print("| comparison | polyfem | peer | polyfem s | peer s |")
    print("| --- | ---: | ---: | ---: | ---: |")

    # principal curvatures: the torus's exact values, max error over vertices
    for n in (32, 64):
        m = torus_surface(n, 1.0, 0.4)
        X, F = np.asarray(m.points), m.faces_array()
        rho = np.hypot(X[:, 0], X[:, 1])
        k1x, k2x = np.full(len(X), 2.5), ((rho - 1) / 0.4) / rho
        (k1, k2, _, _), t0 = best(lambda: principal_curvatures(m))
        (_, _, v1, v2, *_), t1 = best(lambda: igl.principal_curvature(X, F))
        row(f"principal curvatures, torus {len(X)} vertices, max error κ1 / κ2",
            f"{np.abs(k1 - k1x).max():.2e} / {np.abs(k2 - k2x).max():.2e}",
            f"{np.abs(v1 - k1x).max():.2e} / {np.abs(v2 - k2x).max():.2e}", t0, t1, "igl.principal_curvature")
    X, F = np.asarray(bunny.points), bunny.faces_array()
    (_, t0) = best(lambda: principal_curvatures(bunny))
    (_, t1) = best(lambda: igl.principal_curvature(X, F))
    row("principal curvatures, bunny (time only)", "-", "-", t0, t1, "igl.principal_curvature")
    g, t0 = best(lambda: gaussian_curvature(bunny, integrated=True, boundary="full"))
    gi, t1 = best(lambda: igl.gaussian_curvature(X, F))
    row("angle defect, bunny (boundary='full'), max difference", f"{np.abs(g - gi).max():.1e}", "0", t0, t1,
        "igl.gaussian_curvature")

    # conformal maps of the bunny with its holes filled but one
    disk = fill_holes(bunny)
    Xd, Fd = np.asarray(disk.points), disk.faces_array()
    uv, t0 = best(lambda: lscm(disk))
    loop = np.concatenate(boundary_loops(disk))
    a = loop[np.argmax(np.linalg.norm(Xd[loop] - Xd[loop[0]], axis=1))]
    b = loop[np.argmax(np.linalg.norm(Xd[loop] - Xd[a], axis=1))]
    pins = np.array([a, b])
    (ref, _), t1 = best(lambda: igl.lscm(Xd, Fd, pins, uv[pins]))
    row("LSCM, bunny disk, max |uv − igl| / max |uv|", f"{np.abs(uv - ref).max() / np.abs(uv).max():.1e}", "0", t0, t1,
        "igl.lscm")
    us, t2 = best(lambda: spectral_conformal(disk))
    dl, ds = distortion(disk, uv), distortion(disk, us)
    row("LSCM / spectral conformal, bunny disk, median σ1/σ2",
        f"{np.median(dl['conformal']):.4f} / {np.median(ds['conformal']):.4f}", "-", t0, t2, "no peer for SCP")

    # k-harmonic: a cap of the sphere, boundary 0 and the pole 1
    from polyfem.geometry import geodesic_disk
    cap = geodesic_disk(generate("sphere_triangles", level=5), 0, 1.2)[0]
    Xc, Fc = np.asarray(cap.points), cap.faces_array()
    bb = np.r_[np.flatnonzero(cap.is_boundary_vertex), 0]
    bc = np.zeros((len(bb), 1))
    bc[-1] = 1
    for k in (1, 2):
        u, t0 = best(lambda: k_harmonic(cap, bb, bc, k))
        r, t1 = best(lambda: igl.harmonic(Xc, Fc, bb, bc, k))
        row(f"k-harmonic k = {k}, sphere cap {cap.n_vertices} vertices, max |u − igl|", f"{np.abs(u - r).max():.1e}",
            "0" if k == 1 else "(Voronoi mass)", t0, t1, "igl.harmonic")

    # vector heat: transport and log map on spheres against the exact answer
    d = np.array([0.3, 0.2, 0.93]) / np.linalg.norm([0.3, 0.2, 0.93])
    for lv in (4, 5):
        m = generate("sphere_triangles", level=lv)
        X, F = np.asarray(m.points), m.faces_array()
        s = int(np.argmax(X @ d))
        p = X[s]
        near = np.arccos(np.clip(X @ p, -1, 1)) < 0.5 * np.pi
        vh, t0 = best(lambda: VectorHeat(m))
        v = vh.e1[s]
        T, tq = best(lambda: vh.transport([s], [v]))
        L, tl = best(lambda: vh.log_map(s))
        solver, t1 = best(lambda: pp3d.MeshVectorHeatSolver(X, F))
        bx, by, _ = solver.get_tangent_frames()
        Tp, tq1 = best(lambda: solver.transport_tangent_vector(s, [v @ bx[s], v @ by[s]]))
        Lp, tl1 = best(lambda: solver.compute_log_map(s))
        T3 = Tp[:, :1] * bx + Tp[:, 1:] * by
        L3 = Lp[:, :1] * bx[s] + Lp[:, 1:] * by[s]
        L2 = np.c_[L3 @ vh.e1[s], L3 @ vh.e2[s]]
        ex = sphere_transport(X, p, v)
        el = sphere_log_map(X, p, vh.e1[s], vh.e2[s])
        row(f"vector heat transport, sphere {len(X)}, mean error (hemisphere); build",
            f"{np.linalg.norm(T - ex, axis=1)[near].mean():.2e}", f"{np.linalg.norm(T3 - ex, axis=1)[near].mean():.2e}",
            t0, t1, "potpourri3d")
        row(f"log map, sphere {len(X)}, mean error (hemisphere); one query",
            f"{np.linalg.norm(L - el, axis=1)[near].mean():.2e}", f"{np.linalg.norm(L2 - el, axis=1)[near].mean():.2e}",
            tl, tl1, "potpourri3d")
    for name, mesh in (("Spot (quads)", read_mesh(models / "spot_quadrangulated.obj")),):
        vh, t0 = best(lambda: VectorHeat(mesh, "diamond"))
        _, tq = best(lambda: vh.transport([0], [vh.e1[0]]))
        row(f"vector heat on polygons, {name} {mesh.n_vertices} vertices, diamond: build / one query",
            f"{t0:.3g} / {tq:.3g} s", "triangles only", t0, float("nan"), "potpourri3d")

    # exact geodesics: pygeodesic (used) against igl.exact_geodesic; heat methods against exact
    for name, mesh in (("bunny", bunny), ("Spot", spot)):
        X, F = np.asarray(mesh.points), mesh.faces_array()
        ex, t0 = best(lambda: exact_geodesics(mesh, [0]), 1)
        ei, t1 = best(lambda: igl.exact_geodesic(X, F, np.array([0]), np.array([], np.int64), np.arange(len(X)),
                                                 np.array([], np.int64)), 1)
        row(f"exact geodesics, {name} {len(X)} vertices, max difference", f"{np.abs(ex - ei).max():.1e}", "0", t0, t1,
            "igl.exact_geodesic")
        scale = ex.max()
        for element in ("p1", "idt", "diamond"):
            h, th = best(lambda: heat_geodesics(mesh, [0], element))
            row(f"heat method {element}, {name}, mean |d − exact| / max d", f"{np.abs(h - ex).mean() / scale:.2e}", "-",
                th, float("nan"), "exact")
        hp, tp = best(lambda: pp3d.MeshHeatMethodDistanceSolver(X, F).compute_distance(0))
        row(f"heat method, {name}, mean |d − exact| / max d", "-", f"{np.abs(hp - ex).mean() / scale:.2e}",
            float("nan"), tp, "potpourri3d")

        # point clouds: the model's vertices
        pc, t0 = best(lambda: PointCloudGeodesics(X).distance([0]))
        pp, t1 = best(lambda: pp3d.PointCloudHeatSolver(X).compute_distance(0))
        row(f"point-cloud geodesics, {name} vertices, mean |d − exact| / max d", f"{np.abs(pc - ex).mean() / scale:.2e}",
            f"{np.abs(pp - ex).mean() / scale:.2e}", t0, t1, "potpourri3d")
        break  # Spot's rows: the same picture; kept to the bunny for the run's length
    for lv in (4, 5):
        P = np.asarray(generate("sphere_triangles", level=lv).points)
        exact = np.arccos(np.clip(P @ P[0], -1, 1))
        pc, t0 = best(lambda: PointCloudGeodesics(P).distance([0]))
        pp, t1 = best(lambda: pp3d.PointCloudHeatSolver(P).compute_distance(0))
        row(f"point-cloud geodesics, sphere {len(P)} points, mean error / π", f"{np.abs(pc - exact).mean() / np.pi:.2e}",
            f"{np.abs(pp - exact).mean() / np.pi:.2e}", t0, t1, "potpourri3d")


if __name__ == "__main__":
    main()
