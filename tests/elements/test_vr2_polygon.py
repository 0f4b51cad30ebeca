"""Quadratic virtual refinement of polygons (vr, order 2): hand-checked rows, properties on
convex, star-shaped, non-convex and non-planar polygons of degree 3..12, equality with P2 on
triangles, third-order convergence and the authors' Franke errors."""

import numpy as np
import pytest

import polyfem
from polyfem import ElementError
from polyfem.benchmarks.course import FRANKE_2D
from polyfem.elements.quadratic_refinement import quadratic_prolongation
from polyfem.elements.virtual_vertex import virtual_vertex_weights
from polyfem.mesh.generate import (concave_sphere, generate, concave_square, irregular_triangle_square, quad_square, tet_cube,
                                   voronoi_sphere, voronoi_square)
from polyfem.problems import Poisson

VR2 = {"order": 2}


def regular(k, r=1.0):
    t = np.linspace(0, 2 * np.pi, k + 1)[:-1]
    return np.c_[r * np.cos(t), r * np.sin(t)]


def test_hand_checked_virtual_vertex_rows():
    # the virtual vertex's value in terms of corners and edge midpoints (the values)
    sq = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    P = quadratic_prolongation(sq[None], np.full((1, 4), 0.25)).P
    assert np.allclose(P[0, 8], [-0.25] * 4 + [0.5] * 4, atol=1e-12)
    P = quadratic_prolongation(regular(6)[None], np.full((1, 6), 1 / 6)).P
    assert np.allclose(P[0, 12], [-0.5] * 6 + [2 / 3] * 6, atol=1e-12)


def nodes(x, w):
    """Positions of the 3k+1 fan nodes: corners, edge midpoints, virtual vertex, spoke midpoints."""
    c = w @ x
    return np.concatenate([x, 0.5 * (x + np.roll(x, -1, axis=0)), c[None], 0.5 * (x + c)])


def polygons(rng):
    """Convex, star-shaped and non-convex polygons of degree 3..12 (and non-planar ones)."""
    out = []
    for k in range(3, 13):
        x = regular(k) * (1 + 0.25 * rng.random((k, 1)))  # convex or star-shaped
        out.append(("star", x))
    chevron = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.5, 0.6], [0.0, 1.0]])  # non-convex
    out.append(("non-convex", chevron))
    out.append(("non-convex", np.array([[0, 0], [2, 0], [2, 2], [1, 2], [1, 1], [0, 1]], dtype=float)))
    return out


@pytest.mark.parametrize("kind, x", polygons(np.random.default_rng(3)), ids=lambda v: v if isinstance(v, str) else "")
def test_partition_of_unity_and_quadratic_precision(kind, x):
    w = virtual_vertex_weights(x[None], "area")
    P = quadratic_prolongation(x[None], w).P
    k = len(x)
    p = nodes(x, w[0])
    assert np.allclose(P[0].sum(axis=1), 1.0, atol=1e-10)  # partition of unity
    assert np.allclose(P[0, : 2 * k], np.eye(2 * k))  # Lagrange property at the coarse nodes
    for q in (lambda y: y[:, 0], lambda y: y[:, 1] ** 2 - y[:, 0] * y[:, 1] + 0.3 * y[:, 0] ** 2 + 2):
        assert np.allclose(P[0] @ q(p[: 2 * k]), q(p), atol=1e-9), kind


def test_partition_of_unity_on_non_planar_polygons():
    rng = np.random.default_rng(4)
    for k in range(3, 10):
        x = np.c_[regular(k), 0.2 * rng.standard_normal(k)]
        P = quadratic_prolongation(x[None], virtual_vertex_weights(x[None], "area")).P
        assert np.allclose(P[0].sum(axis=1), 1.0, atol=1e-10)


MESHES = {
    "voronoi": lambda: voronoi_square(60, seed=2),
    "concave": lambda: concave_square(4),
    "quads": lambda: quad_square(4, jitter=0.2, seed=1),
    "sphere_voronoi": lambda: voronoi_sphere(80),
    "sphere_concave": lambda: concave_sphere(3),
}


@pytest.mark.parametrize("name", list(MESHES))
def test_properties(name):
    mesh = MESHES[name]()
    K = polyfem.stiffness(mesh, "vr", **VR2)
    M = polyfem.mass(mesh, "vr", **VR2)
    n = mesh.n_vertices + mesh.n_edges
    assert K.shape == (n, n) == M.shape
    assert abs(K - K.T).max() <= 1e-12 * abs(K).max()
    ev = np.linalg.eigvalsh(K.toarray())
    assert ev[0] > -1e-10 * ev[-1] and (ev < 1e-9 * ev[-1]).sum() == 1  # null space: the constants
    assert np.linalg.eigvalsh(M.toarray())[0] > 0
    area = polyfem.mass(mesh, "vr").sum()  # the fan's area (|vector area| on non-planar faces differs)
    assert M.sum() == pytest.approx(area, rel=1e-10)  # partition of unity, integrated
    d = polyfem.mass(mesh, "vr", lumped=True, **VR2).diagonal()
    assert d.min() > 0 and d.sum() == pytest.approx(area, rel=1e-10)  # HRZ
    # locality: a DoF couples only with the DoFs of its faces
    i, j = K.nonzero()
    f = mesh.faces
    per_face = [set(np.r_[f.values[f.offsets[r]:f.offsets[r + 1]], mesh.n_vertices + mesh.face_edges[f.offsets[r]:f.offsets[r + 1]]])
                for r in range(len(f))]
    share = {(a, b) for s in per_face for a in s for b in s}
    assert all((a, b) in share for a, b in zip(i[:2000], j[:2000]))


def test_equals_p2_on_triangles():
    mesh = irregular_triangle_square(5, seed=4)
    for op in (polyfem.stiffness, polyfem.mass):
        A, B = op(mesh, "vr", **VR2), op(mesh, "p2")
        assert abs(A - B).max() <= 1e-11 * abs(B).max()


@pytest.mark.parametrize("make", [lambda: voronoi_square(40, seed=5), lambda: concave_square(3)])
def test_quadratic_solutions_are_exact(make):
    sol = Poisson(exact="x^2 - 2*x*y + 0.5*y^2 + x - 3", rhs_mode="consistent").solve(make(), polyfem.get_element("vr", order=2))
    assert sol.errors["max"] < 1e-10 and sol.errors["h1"] < 1e-9


@pytest.mark.parametrize("family, opts", [("voronoi", {"cells": 64}), ("concave", {"n": 4})])
def test_third_order_convergence(family, opts):
    meshes = [generate(family, lv, seed=1, **opts) for lv in range(3)]
    e = [Poisson(exact="sin(2*x)*exp(y)").solve(m, polyfem.get_element("vr", order=2)).errors for m in meshes]
    h = [m.mean_edge_length for m in meshes]
    rate = lambda key: np.log(e[1][key] / e[2][key]) / np.log(h[1] / h[2])  # noqa: E731
    assert rate("rmse") > 2.9 and rate("l2") > 2.8 and rate("h1") > 1.8


# the authors' code (mkazhdan/VariationalPolyShapeFunctions), ../shared/reference/README.md
AUTHORS_VORONOI = {1: 2.498555e-4, 2: 1.993903e-5, 3: 2.017873e-6, 4: 2.281505e-7, 5: 2.726310e-8}


@pytest.mark.parametrize("level", [1, 2, 3])
def test_authors_franke_errors_on_the_voronoi_family(polylaplace, level):
    mesh = polyfem.read_mesh(polylaplace / "surface_meshes" / "grid" / "clean" / f"voronoi_{level}.obj")
    e = Poisson(exact=FRANKE_2D).solve(mesh, polyfem.get_element("vr", order=2)).errors["rmse"]
    assert e == pytest.approx(AUTHORS_VORONOI[level], rel=1e-3)


@pytest.mark.parametrize("el, params, match", [
    ("vr", {"order": 3}, r"element 'vr' on planar, surface meshes: order must be one of \[1, 2\], got 3"),
    ("aw11", {"order": 2}, r"element 'aw11' has no parameter 'order'"),
])
def test_bad_orders_are_named(el, params, match):
    with pytest.raises(ElementError, match=match):
        polyfem.stiffness(quad_square(2), el, **params)


def test_order_picks_the_class_on_every_mesh_kind():
    from polyfem import elements as E

    assert type(polyfem.get_element("vr", quad_square(1), order=2)) is E.QuadraticVirtualRefinementPolygon
    assert type(polyfem.get_element("vr", tet_cube(1), order=2)) is E.QuadraticVirtualRefinementPolyhedron
    assert type(polyfem.get_element("vr", tet_cube(1), order=1)) is E.VirtualRefinementPolyhedron
    with pytest.raises(ElementError, match=r"element 'vr' on volume meshes: order must be one of \[1, 2\], got 3"):
        polyfem.stiffness(tet_cube(1), "vr", order=3)


@pytest.mark.slow
@pytest.mark.parametrize("level", [4, 5])
def test_authors_franke_errors_fine_levels(polylaplace, level):
    mesh = polyfem.read_mesh(polylaplace / "surface_meshes" / "grid" / "clean" / f"voronoi_{level}.obj")
    e = Poisson(exact=FRANKE_2D).solve(mesh, polyfem.get_element("vr", order=2)).errors["rmse"]
    assert e == pytest.approx(AUTHORS_VORONOI[level], rel=1e-3)


@pytest.mark.slow
def test_third_order_on_the_course_grid_families(polylaplace):
    from polyfem.benchmarks.course import quadratic_family_rates

    for row in quadratic_family_rates(polylaplace.parent.parent, levels=4):
        assert min(row["rates"]) >= 2.9, row


def test_sphere_eigenvalues_far_below_the_linear_methods(polylaplace):
    # the course's hex_3 sphere, 49 eigenvalues: best linear method of the reference 0.2587
    from polyfem.problems.eigen import Eigen

    mesh = polyfem.read_mesh(polylaplace / "surface_meshes" / "sphere" / "hex_3.obj")
    e = Eigen(n_eigen=49, analytic="sphere").solve(mesh, polyfem.get_element("vr", order=2)).errors["eig_rmse"]
    assert e == pytest.approx(0.08127, rel=0.01)


@pytest.mark.parametrize("mode, exact", [("never", False), ("auto", True), ("always", True)])
def test_linear_precision_constraints_on_non_planar_polygons(mode, exact):
    from polyfem.elements.quadratic_refinement import constrained_polygons

    rng = np.random.default_rng(7)
    x = np.stack([np.c_[regular(k), 0.2 * rng.standard_normal(k)] for k in (6,)])
    w = virtual_vertex_weights(x, "area")
    P = quadratic_prolongation(x, w, constrained_polygons(x, mode)).P
    p = nodes(x[0], w[0])
    lin = p @ np.array([0.3, -0.2, 0.7])
    assert np.allclose(P[0].sum(axis=1), 1.0, atol=1e-12)
    assert (abs(P[0] @ lin[:12] - lin).max() < 1e-12) == exact


def test_linear_precision_changes_nothing_on_planar_polygons():
    mesh = voronoi_square(40, seed=9)
    A = polyfem.stiffness(mesh, "vr", order=2)
    B = polyfem.stiffness(mesh, "vr", order=2, linear_precision="always")
    assert abs(A - B).max() <= 1e-10 * abs(A).max()
