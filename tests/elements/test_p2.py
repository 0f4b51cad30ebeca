"""P2 triangles and tetrahedra: equal to scikit-fem's ElementTriP2 / ElementTetP2 after
matching DoFs by position; quadratic precision; third-order nodal and L2 convergence."""

import numpy as np
import pytest
import skfem
from skfem.models.elasticity import linear_elasticity
from skfem.models.poisson import laplace
from skfem.models.poisson import mass as sk_mass

import polyfem
from polyfem import ElementError
from polyfem.mesh.generate import irregular_triangle_square, quad_square, tet_cube, triangle_sphere
from polyfem.expressions import parse
from polyfem.problems import BoundaryPart, Poisson


def rel(a, b):
    return abs(a - b).max() / abs(b).max()


def matching(ours, theirs):
    """The permutation p with ours[p] == theirs (DoF positions)."""
    index = {tuple(np.round(x, 10)): i for i, x in enumerate(ours)}
    return np.array([index[tuple(np.round(x, 10))] for x in theirs])


@pytest.mark.parametrize("kind", ["tri", "tet"])
def test_equal_to_scikit_fem(kind):
    if kind == "tri":
        mesh = irregular_triangle_square(6, seed=2)
        sm = skfem.MeshTri(mesh.points.T.copy(), mesh.faces.values.reshape(-1, 3).T.copy())
        el, d = skfem.ElementTriP2(), 2
    else:
        mesh = tet_cube(2, jitter=0.2, seed=1)
        sm = skfem.MeshTet(mesh.points.T.copy(), mesh.tets.T.copy())
        el, d = skfem.ElementTetP2(), 3
    b = skfem.Basis(sm, el)
    p = matching(polyfem.dof_positions(mesh, "p2"), b.doflocs.T)
    assert len(p) == mesh.n_vertices + mesh.n_edges
    K, M = polyfem.stiffness(mesh, "p2"), polyfem.mass(mesh, "p2")
    assert rel(K[p][:, p], laplace.assemble(b)) < 1e-12
    assert rel(M[p][:, p], sk_mass.assemble(b)) < 1e-12
    bv = skfem.Basis(sm, skfem.ElementVector(el))
    pv = (p[:, None] * d + np.arange(d)).ravel()
    E = polyfem.elasticity(mesh, "p2", lmbda=1.3, mu=0.4)
    assert rel(E[pv][:, pv], linear_elasticity(1.3, 0.4).assemble(bv)) < 1e-12


def test_properties_on_a_surface():
    mesh = triangle_sphere(2, cap=0.2)
    K, M = polyfem.stiffness(mesh, "p2"), polyfem.mass(mesh, "p2")
    n = mesh.n_vertices + mesh.n_edges
    assert K.shape == (n, n) and abs(K - K.T).max() < 1e-13
    assert abs(K @ np.ones(n)).max() < 1e-12
    ev = np.linalg.eigvalsh(K.toarray())
    assert ev[0] > -1e-12 and (ev < 1e-10).sum() == 1  # the constants only
    assert M.sum() == pytest.approx(mesh.face_areas.sum(), rel=1e-12)


@pytest.mark.parametrize("make", [lambda: irregular_triangle_square(4, seed=3), lambda: tet_cube(2, jitter=0.2, seed=3)])
def test_hrz_lumped_mass_is_positive_and_keeps_the_measure(make):
    mesh = make()
    L = polyfem.mass(mesh, "p2", lumped=True)
    d = L.diagonal()
    assert L.nnz == len(d) and d.min() > 0
    assert d.sum() == pytest.approx(polyfem.mass(mesh, "p2").sum(), rel=1e-12)


@pytest.mark.parametrize("make", [lambda: irregular_triangle_square(4, seed=5), lambda: tet_cube(2, jitter=0.2, seed=5)])
def test_quadratic_precision(make):
    # a quadratic solution lies in the space: Dirichlet on part of the boundary, the exact
    # flux on the rest (quadratic facet traces), the consistent load
    mesh = make()
    exact = "x^2 - 2*x*y + 0.5*y^2 + x - 3" + (" + z^2 - y*z" if mesh.kind == "volume" else "")
    sol = Poisson(exact=exact, rhs_mode="consistent").solve(mesh, "p2")
    assert sol.errors["max"] < 1e-10 and sol.errors["h1"] < 1e-9
    left = BoundaryPart(parse("x < 1e-9", "where"), None, "left")
    sol = Poisson(exact=exact, rhs_mode="consistent", dirichlet=[left]).solve(mesh, "p2")
    assert sol.errors["max"] < 1e-10


def test_rates():
    e = [Poisson(exact="sin(pi*x)*sinh(y)").solve(irregular_triangle_square(n, seed=1), "p2").errors for n in (4, 8, 16)]
    for key, order in (("rmse", 2.6), ("l2", 2.7), ("h1", 1.85)):
        assert np.log2(e[1][key] / e[2][key]) > order, key


def test_polygons_are_refused_by_name():
    with pytest.raises(ElementError, match=r"element 'p2' needs a triangle mesh; face 0 has 4 vertices"):
        polyfem.stiffness(quad_square(2), "p2")
    with pytest.raises(ElementError, match=r"needs a tetrahedral mesh; cell 0 is a hexahedron"):
        polyfem.stiffness(polyfem.generators.hex_cube(1), "p2")
