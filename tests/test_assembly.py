"""The assembler's products that avoid assembling a matrix (M v, the mass norms of the L2
error and the gradients of the H1 error equal the assembled forms, for every family), and
point values (probes)."""

import numpy as np
import pytest

import polyfem
from polyfem.assembly import gradient_error, mass_norms, mass_product
from polyfem.mesh.generate import generate, tet_cube, voronoi_square

CASES = [  # (mesh builder, element, params)
    (lambda: voronoi_square(30, seed=1), "vr", {}),
    (lambda: voronoi_square(30, seed=1), "vr", {"order": 2}),
    (lambda: voronoi_square(30, seed=1), "aw11", {"lam": 1.0}),
    (lambda: voronoi_square(30, seed=1), "diamond", {}),
    (lambda: tet_cube(2, jitter=0.1, seed=1), "p2", {}),
    (lambda: generate("voronoi_cube", 0, cells=12, seed=1), "vr", {}),
    (lambda: generate("voronoi_cube", 0, cells=12, seed=1), "diamond", {}),
    (lambda: generate("voronoi_cube", 0, cells=12, seed=1), "vr", {"order": 2}),
]


@pytest.mark.parametrize("build, element, params", CASES, ids=[f"{c[1]}{c[2].get('order', '')}-{i}" for i, c in enumerate(CASES)])
def test_mass_products_equal_the_assembled_mass(build, element, params):
    mesh = build()
    el = polyfem.get_element(element, mesh, **params)
    n = el.layout(mesh).n_dofs
    V = np.random.default_rng(0).normal(size=(n, 2))
    for lumped in (False, True):
        M = polyfem.mass(mesh, el, lumped=lumped)
        assert np.allclose(mass_product(mesh, el, V[:, 0], lumped=lumped), M @ V[:, 0], rtol=1e-12, atol=1e-14)
    M = polyfem.mass(mesh, el)
    assert np.allclose(mass_norms(mesh, el, V), [V[:, i] @ M @ V[:, i] for i in range(2)], rtol=1e-12)


def test_h1_error_of_an_exact_quadratic_is_zero_and_of_a_perturbation_its_energy():
    # p2 reproduces a quadratic: zero H1 error; adding a DoF vector e adds eᵀ K e exactly
    mesh = tet_cube(2, jitter=0.1, seed=1)
    el = polyfem.get_element("p2", mesh)
    X = polyfem.dof_positions(mesh, el)
    u = X[:, 0] ** 2 - X[:, 1] * X[:, 2]
    grad = [lambda p: np.stack([2 * p[:, 0], -p[:, 2], -p[:, 1]], axis=1)]
    assert gradient_error(mesh, el, u, grad) < 1e-24
    e = np.random.default_rng(1).normal(size=len(u)) * 1e-3
    K = polyfem.stiffness(mesh, el)
    assert gradient_error(mesh, el, u + e, grad) == pytest.approx(e @ K @ e, rel=1e-10)


# -- point values (probes) -------------------------------------------------------------
def test_probe_of_one_square_by_hand():
    from polyfem import Mesh

    m = Mesh(np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]), [[0, 1, 2, 3]])
    u = np.array([1.0, 0.0, 0.0, 0.0])
    # vr: P1 on the fan about the virtual vertex (the centre, weights 1/4): u(centre) = 1/4,
    # u on the edge midpoint (1/2, 0) = 1/2, and (1/4, 1/4) halves the spoke from v0 to the
    # centre: (1 + 1/4) / 2
    v = polyfem.probe(m, "vr", u, [[0.5, 0.5], [0.5, 0.0], [0.25, 0.25], [0.0, 0.0]])
    assert np.allclose(v, [0.25, 0.5, 0.625, 1.0])


@pytest.mark.parametrize("mesh, element", [
    ("voronoi", "vr"), ("voronoi", ("vr", 2)), ("voronoi", "harmonic"), ("voronoi", "diamond"), ("voronoi", "aw11"),
    ("triangles", "p1"), ("triangles", "p2"), ("hexes", "vr"), ("hexes", ("vr", 2)), ("hexes", "diamond"),
    ("voronoi_cube", "vr"), ("voronoi_cube", ("vr", 2)), ("tets", "p1"), ("tets", "p2"),
])
def test_probes_reproduce_linear_fields(mesh, element):
    from polyfem.assembly import point_interpolation
    from polyfem.mesh.generate import generate

    m = generate(mesh, 0, **({"cells": 40} if "voronoi" in mesh else {"n": 3}), seed=1,
                 **({"jitter": 0.2} if mesh in ("triangles", "tets") else {}))
    el = polyfem.get_element(element[0], order=element[1]) if isinstance(element, tuple) else element
    x = polyfem.dof_positions(m, el)
    pts = np.random.default_rng(3).random((30, m.dim))
    f = lambda p: 1 + 2 * p[:, 0] - 3 * p[:, 1] + (p[:, 2] if m.dim == 3 else 0)  # noqa: E731
    E, exact = point_interpolation(m, el, pts)
    assert E.shape == (30, len(x))
    assert np.abs(E @ f(x) - f(pts)).max() < 1e-10
    assert exact == (element not in ("harmonic", "diamond", "aw11"))


@pytest.mark.parametrize("element", ["p2", ("vr", 2)])
def test_quadratic_probes_are_the_quadratic_function(element):
    from polyfem.mesh.generate import generate

    m = generate("irregular_triangles", 0, n=4, seed=2)
    el = polyfem.get_element(element[0], order=element[1]) if isinstance(element, tuple) else element
    x = polyfem.dof_positions(m, el)
    pts = np.random.default_rng(4).random((25, 2))
    f = lambda p: p[:, 0] ** 2 - 2 * p[:, 0] * p[:, 1] + 0.5 * p[:, 1] ** 2  # noqa: E731
    assert np.abs(polyfem.probe(m, el, f(x), pts) - f(pts)).max() < 1e-12


def test_probe_errors():
    from polyfem.mesh.generate import quad_square, triangle_sphere

    with pytest.raises(polyfem.ElementError, match=r"point \[1.5, 0.5\] is outside the mesh"):
        polyfem.probe(quad_square(2), "vr", np.zeros(9), [[0.5, 0.5], [1.5, 0.5]])
    with pytest.raises(polyfem.ElementError, match="has 2 coordinates, got 3"):
        polyfem.probe(quad_square(2), "vr", np.zeros(9), [[0.5, 0.5, 0.0]])
    with pytest.raises(polyfem.ElementError, match="not a surface"):
        polyfem.probe(triangle_sphere(1), "p1", np.zeros(42), [[0.0, 0.0, 1.0]])
