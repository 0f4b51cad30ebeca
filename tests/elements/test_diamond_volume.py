"""The diamond Laplace on polyhedra: symmetry, PSD, null property, linear precision,
exact gradients of linear functions, mass = volume; convergence."""

import numpy as np
import pytest

import polyfem
from polyfem.mesh.generate import hex_cube, tet_cube


@pytest.mark.parametrize("make", [lambda: hex_cube(3, jitter=0.15, seed=1), lambda: tet_cube(2, jitter=0.1, seed=3)],
                         ids=["jittered hexes", "tets"])
def test_properties(make):
    m = make()
    K = polyfem.stiffness(m, "diamond").toarray()
    assert abs(K - K.T).max() < 1e-13 * abs(K).max()
    ev = np.linalg.eigvalsh(K)
    assert ev[0] > -1e-10 * ev[-1] and np.sum(ev < 1e-10 * ev[-1]) == 1
    a = np.array([0.3, -0.2, 0.5])
    u = m.points @ a
    assert np.all(abs((K @ u)[~m.is_boundary_vertex]) < 1e-10 * abs(K).max())
    go = polyfem.gradient(m, "diamond")
    assert np.allclose(go.apply(u), a)
    assert polyfem.mass(m, "diamond").sum() == pytest.approx(m.cell_volumes.sum(), rel=1e-4)


def test_poisson_converges_on_hexes():
    from polyfem.problems import Poisson

    p = Poisson(exact="sin(2*x)*exp(y)*cos(z)")
    e = [p.solve(hex_cube(n), "diamond").errors["rmse"] for n in (4, 8, 16)]
    # the diamond's nodal error converges late on hexes (rates 1.1, 1.6, then 1.8 at n = 24;
    # the reference code shows the same numbers, see tests/report/test_course.py)
    assert e[0] > e[1] > e[2] and e[1] / e[2] > 2.8


def test_volume_elasticity():
    """From the diamond gradient: symmetric, PSD, kernel = the 6 rigid motions; linear
    displacements are reproduced and the error converges."""
    from polyfem import expressions as ex
    from polyfem.mesh.generate import perturb, voronoi_cube
    from polyfem.problems import BoundaryPart, Elasticity

    from polyfem.assembly import lame_parameters
    from polyfem.sparse import elasticity_from_gradient

    m = perturb(voronoi_cube(30, seed=3), 0.1, seed=2)
    K = polyfem.elasticity(m, "diamond", E=1.0, nu=0.3).toarray()
    # assembled on the refined nodes, then restricted: the same as from G = Ĝ P
    Kg = elasticity_from_gradient(polyfem.gradient(m, "diamond"), *lame_parameters(1.0, 0.3, None, None)).toarray()
    assert abs(K - Kg).max() < 1e-12 * abs(Kg).max()
    ev = np.linalg.eigvalsh(K)
    assert abs(K - K.T).max() < 1e-12 * abs(K).max()
    assert ev[0] > -1e-10 * ev[-1] and np.sum(ev < 1e-9 * ev[-1]) == 6
    left = [BoundaryPart(ex.parse("x < 1e-9", "w"))]
    # the patch test on planar faces (with non-planar faces the polyhedral diamond loses
    # linear precision, also for the Laplacian: its gradient stays exact, the weights do not)
    lin = Elasticity(exact=["0.01*x + 0.02*y - 0.01*z", "-0.03*x + 0.01*y", "0.02*z - 0.01*x"], E=2.0, nu=0.3,
                     dirichlet="all").solve(voronoi_cube(30, seed=3), "diamond")
    assert lin.errors["max"] < 1e-10
    p = Elasticity(exact=["0.1*y*z", "0.05*x*x", "0.02*sin(y)*x"], lmbda=1.0, mu=0.5, dirichlet=left)
    e = [p.solve(hex_cube(n), "diamond").errors for n in (4, 8)]
    assert e[1]["rmse"] < e[0]["rmse"] / 2.5 and e[1]["h1"] < e[0]["h1"] / 1.7


def test_unsupported_volume_options_are_named():
    with pytest.raises(polyfem.ElementError, match=r"element 'diamond' on volume meshes: virtual_vertex must be one of \['area'\], got 'trace'"):
        polyfem.stiffness(hex_cube(1), "diamond", virtual_vertex="trace")


@pytest.mark.parametrize("family", ["pyramids", "prisms", "voronoi_cube"])
@pytest.mark.parametrize("el", ["vr", "diamond"])
def test_generated_polyhedra(family, el):
    from polyfem.mesh.generate import generate

    m = generate(family, 1, seed=2)
    K = polyfem.stiffness(m, el)
    u = m.points @ np.array([1.0, -2.0, 0.5])
    assert np.all(abs((K @ u)[~m.is_boundary_vertex]) < 1e-9 * abs(K).max())
    assert abs(K @ np.ones(m.n_vertices)).max() < 1e-10 * abs(K).max()
    assert abs(K - K.T).max() < 1e-12 * abs(K).max()
