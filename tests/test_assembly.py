"""The assembler's products that avoid assembling a matrix: M v, the mass norms of the L2
error and the gradients of the H1 error equal the assembled forms, for every family."""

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
