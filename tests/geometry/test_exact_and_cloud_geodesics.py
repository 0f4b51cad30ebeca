"""Exact polyhedral geodesics (the reference) and heat-method geodesics on point clouds."""

import numpy as np
import pytest

from polyfem.errors import ElementError, MeshError
from polyfem.geometry import PointCloudGeodesics, exact_geodesics, heat_geodesics, point_cloud_geodesics
from polyfem.mesh import Mesh
from polyfem.mesh.generate import generate

pytest.importorskip("pygeodesic")


def test_exact_geodesics_on_a_plane_are_euclidean_and_pieces_are_unreached():
    m = generate("irregular_triangles", level=2)
    X = np.asarray(m.points)
    np.testing.assert_allclose(exact_geodesics(m, [0]), np.linalg.norm(X - X[0], axis=1), atol=1e-12)
    two = Mesh(np.r_[X, X + [5.0, 0.0]], np.r_[m.faces_array(), m.faces_array() + m.n_vertices])
    d = exact_geodesics(two, [0])
    assert np.isinf(d[m.n_vertices:]).all() and np.isfinite(d[:m.n_vertices]).all()


def _cube_surface(n=4):
    """The unit cube's surface: each side an n × n grid of right triangles, corners merged."""
    u = np.linspace(0, 1, n + 1)
    U, V = np.meshgrid(u, u, indexing="ij")
    uv = np.c_[U.ravel(), V.ravel()]
    i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    a = (i * (n + 1) + j).ravel()
    tri = np.r_[np.c_[a, a + n + 1, a + n + 2], np.c_[a, a + n + 2, a + 1]]
    pts, faces = [], []
    for axis in range(3):
        for side in (0.0, 1.0):
            P = np.insert(uv, axis, side, axis=1)
            t = tri if (side == 1.0) == (axis != 1) else tri[:, ::-1]  # outward orientation
            faces.append(t + sum(len(p) for p in pts))
            pts.append(P)
    P = np.concatenate(pts)
    key, inv = np.unique(np.round(P * n).astype(np.int64), axis=0, return_inverse=True)
    return Mesh(key / n, inv.ravel()[np.concatenate(faces)])


def test_exact_geodesics_over_a_cube_by_hand():
    cube = _cube_surface()
    X = np.asarray(cube.points)
    bottom = int(np.argmin(np.linalg.norm(X - [0.5, 0.5, 0.0], axis=1)))
    top = int(np.argmin(np.linalg.norm(X - [0.5, 0.5, 1.0], axis=1)))
    corner = int(np.argmin(np.linalg.norm(X - [1.0, 1.0, 1.0], axis=1)))
    d = exact_geodesics(cube, [bottom])
    assert d[top] == pytest.approx(2.0, abs=1e-12)  # up one side: 0.5 + 1 + 0.5
    # to the far top corner: unfold the bottom and one side into a plane
    assert d[corner] == pytest.approx(np.hypot(1.5, 0.5), abs=1e-12)  # (0.5, 0.5) to (2, 1) unfolded


def test_exact_geodesics_refuse_polygons_and_bad_sources():
    with pytest.raises(MeshError, match="4 corners"):
        exact_geodesics(generate("sphere_quads", level=1), [0])
    with pytest.raises(MeshError, match="different degrees"):
        exact_geodesics(generate("voronoi", level=1), [0])
    with pytest.raises(ElementError, match="sources must be vertex indices"):
        exact_geodesics(generate("sphere_triangles", level=1), [10**6])


def test_heat_method_against_the_exact_distance_of_the_mesh():
    m = generate("sphere_triangles", level=4)
    ex = exact_geodesics(m, [0])
    great = np.arccos(np.clip(np.asarray(m.points) @ np.asarray(m.points)[0], -1, 1))
    assert np.abs(ex - great).max() < 5e-3  # the polyhedron is close to the sphere
    err = np.abs(heat_geodesics(m, [0]) - ex).mean() / np.pi
    assert 1e-3 < err < 6e-3


def test_point_cloud_geodesics_converge_on_the_sphere():
    errs = []
    for lv in (3, 4):
        P = np.asarray(generate("sphere_triangles", level=lv).points)
        exact = np.arccos(np.clip(P @ P[0], -1, 1))
        errs.append(np.abs(point_cloud_geodesics(P, [0]) - exact).mean() / np.pi)
    assert errs[1] < 0.025 and errs[1] < 0.65 * errs[0]


def test_point_cloud_geodesics_side_by_side_with_potpourri3d():
    pp3d = pytest.importorskip("potpourri3d")
    P = np.asarray(generate("sphere_triangles", level=4).points)
    exact = np.arccos(np.clip(P @ P[0], -1, 1))
    ours = np.abs(PointCloudGeodesics(P).distance([0]) - exact).mean()
    theirs = np.abs(pp3d.PointCloudHeatSolver(P).compute_distance(0) - exact).mean()
    assert ours < 6 * theirs  # measured 4.6x at 2 562 points (docs/geometry.md)


def test_point_cloud_errors():
    with pytest.raises(ElementError, match=r"\(n >= 4, 3\)"):
        PointCloudGeodesics(np.zeros((3, 3)))
    P = np.asarray(generate("sphere_triangles", level=2).points).copy()
    P[5] = np.nan
    with pytest.raises(ElementError, match="point 5 is not finite"):
        PointCloudGeodesics(P)
    line = np.c_[np.linspace(0, 1, 20), np.zeros(20), np.zeros(20)]
    with pytest.raises(ElementError, match="neighbours of point 0 lie on a line"):
        PointCloudGeodesics(line)


def test_the_tangent_gradient_of_a_linear_function_is_exact():
    from polyfem.geometry import tangent_gradient
    rng = np.random.default_rng(3)
    P = np.c_[rng.random((200, 2)), np.zeros(200)]
    G, (e1, e2, _) = tangent_gradient(P)
    g = (G @ (2 * P[:, 0] - 3 * P[:, 1])).reshape(-1, 2)
    grad = np.c_[np.einsum("nd,d->n", e1, [2, -3, 0]), np.einsum("nd,d->n", e2, [2, -3, 0])]
    np.testing.assert_allclose(g, grad, atol=1e-10)
