import numpy as np
import pytest

from polyfem import CaseError, SolverError
from polyfem import expressions as ex
from polyfem.mesh.generate import irregular_triangle_square, tet_cube, triangle_square
from polyfem.problems import BoundaryPart, Elasticity

LEFT = [BoundaryPart(ex.parse("x < 1e-9", "w"))]


def test_linear_displacement_patch_test():
    for m in (irregular_triangle_square(4, seed=5), tet_cube(2, jitter=0.2)):
        d = m.dim
        u = ["0.01*x + 0.02*y", "-0.03*x + 0.01*y"] + (["0.02*z - 0.01*x"] if d == 3 else [])
        if d == 3:
            u = [s + " + 0.01*z" for s in u[:2]] + u[2:]
        s = Elasticity(exact=u, E=2.0, nu=0.3, dirichlet=LEFT).solve(m, "p1")
        assert s.errors["max"] < 1e-10
        assert s.u.shape == (m.n_vertices, d)


def test_rates_2d_plane_strain():
    p = Elasticity(exact=["0.1*sin(2*x)*y", "0.05*cos(x + y)"], E=5.0, nu=0.35, dirichlet=LEFT)
    sols = [p.solve(triangle_square(n, jitter=0.25, seed=n), "p1") for n in (6, 12, 24)]
    hs = [triangle_square(n).mean_edge_length for n in (6, 12, 24)]
    r = np.log(sols[-2].errors["rmse"] / sols[-1].errors["rmse"]) / np.log(hs[-2] / hs[-1])
    rh1 = np.log(sols[-2].errors["h1"] / sols[-1].errors["h1"]) / np.log(hs[-2] / hs[-1])
    assert r == pytest.approx(2, abs=0.25) and rh1 == pytest.approx(1, abs=0.15)


def test_rates_3d_with_body_force_and_tractions():
    p = Elasticity(exact=["0.1*y*z", "0.05*x*x", "0.02*sin(y)*x"], lmbda=1.0, mu=0.5,
                   dirichlet=[BoundaryPart(ex.parse("z < 1e-9", "w"))])
    e = [p.solve(tet_cube(n, jitter=0.15, seed=1), "p1").errors["rmse"] for n in (2, 4, 8)]
    assert e[1] / e[2] > 3.0


def test_amg_and_direct_agree():
    p = Elasticity(exact=["0.1*y*z", "0.05*x*x", "0.02*y"], E=1.0, nu=0.3, dirichlet=[BoundaryPart(ex.parse("z < 1e-9", "w"))])
    m = tet_cube(4, jitter=0.1)
    a = p.solve(m, "p1", solver="amg", tol=1e-12)
    b = p.solve(m, "p1", solver="superlu")
    assert np.allclose(a.u, b.u, atol=1e-8)
    assert a.solver == "amg" and b.solver == "superlu"


def test_unconstrained_elasticity_is_explained():
    with pytest.raises(SolverError, match="rigid motion"):
        Elasticity(exact=["x", "y"], E=1, nu=0.3, dirichlet="none").solve(triangle_square(2), "p1")


def test_single_pinned_point_is_still_singular():
    pin = [BoundaryPart(ex.parse("(x < 1e-9) & (y < 1e-9)", "w"))]
    with pytest.raises(SolverError, match="fix only 2 of the 3 rigid motions"):
        Elasticity(exact=["x", "y"], E=1, nu=0.3, dirichlet=pin).solve(triangle_square(3), "p1", solver="cholmod")


def test_component_count_is_checked():
    with pytest.raises(CaseError, match="needs 2 components"):
        Elasticity(exact=["x", "y", "z"], E=1, nu=0.3).solve(triangle_square(2), "p1")


@pytest.mark.parametrize("element", ["p1", "vr", ("vr", 2), "p2"])
@pytest.mark.parametrize("plane", ["stress", "strain"])
def test_uniaxial_tension_by_hand(plane, element):
    # a plate pulled by a uniform traction T on x = 1, held at x = 0 with the lateral
    # contraction of the law: plane stress u = (T x / E, −ν T y / E); plane strain
    # u = (T (1 − ν²) x / E, −ν (1 + ν) T y / E). Linear fields: every element is exact.
    import polyfem
    from polyfem.mesh.generate import voronoi_square

    E, nu, T = 200.0, 0.3, 5.0
    ax, ay = (T / E, nu * T / E) if plane == "stress" else (T * (1 - nu**2) / E, nu * (1 + nu) * T / E)
    mesh = irregular_triangle_square(4, seed=3) if element in ("p1", "p2") else voronoi_square(40, seed=2)
    el = polyfem.get_element(element[0], order=element[1]) if isinstance(element, tuple) else element
    prob = Elasticity(E=E, nu=nu, plane=plane,
                      dirichlet=[BoundaryPart("x < 1e-9", ["0", f"-{ay}*y"])],
                      neumann=[BoundaryPart("x > 1 - 1e-9", ["T", "0"])], constants={"T": T})
    s = prob.solve(mesh, el)
    want = np.column_stack([ax * s.dof_positions[:, 0], -ay * s.dof_positions[:, 1]])
    assert np.abs(s.u - want).max() < 1e-10 * ax
    # cell stresses: σ = (T, 0, 0); σzz = 0 (plane stress) or ν T (plane strain)
    st = prob.cell_stresses(mesh, el, s.u)
    assert np.abs(st["stress"] - [T, 0, 0]).max() < 1e-8 * T
    vm = T if plane == "stress" else T * np.sqrt(1 - nu + nu**2)
    assert np.allclose(st["von_mises"], vm, rtol=1e-8)


def test_plane_stress_is_plane_strain_with_reduced_lambda():
    import polyfem

    m = irregular_triangle_square(3, seed=1)
    Ks = polyfem.elasticity(m, "p1", E=1.0, nu=0.3, plane="stress")
    lam, mu = polyfem.lame_parameters(E=1.0, nu=0.3)
    Ke = polyfem.elasticity(m, "p1", lmbda=2 * lam * mu / (lam + 2 * mu), mu=mu)
    assert abs(Ks - Ke).max() < 1e-14
    assert polyfem.lame_parameters(E=1.0, nu=0.5, plane="stress", dim=2) == pytest.approx((1 / 0.75 * 0.5, 1 / 3))


@pytest.mark.parametrize("call, match", [
    (lambda m: __import__("polyfem").elasticity(m, "vr", E=1.0, nu=0.3, plane_stress=True),
     "unknown keyword 'plane_stress'.*material is E, nu .* plane"),
    (lambda m: __import__("polyfem").elasticity(m, "p1", E=1.0, nu=0.3, plane="stres"),
     "plane must be 'strain' or 'stress'"),
    (lambda m: Elasticity(E=1.0, nu=0.3, plane_stress=True), "unknown keyword 'plane_stress'"),
    (lambda m: Elasticity(E=1.0, nu=0.5), r"nu must lie in \(-1, 0.5\).*plane stress or formulation: mixed"),
    (lambda m: Elasticity(E=1.0, nu=0.3, plane="stress").solve(tet_cube(1), "p1"), "applies to 2D meshes"),
])
def test_material_errors_name_the_material(call, match):
    from polyfem import PolyfemError

    with pytest.raises(PolyfemError, match=match):
        call(triangle_square(2))


def test_cell_stresses_of_the_cantilever_match_the_exact_stress():
    import polyfem
    from polyfem.mesh.generate import generate

    c = dict(P=1000.0, L=48.0, D=12.0, E=3e7, nu=0.3)
    I = c["D"] ** 3 / 12
    prob = Elasticity(exact=["-P*y/(6*E*I) * ((6*L - 3*x)*x + (2 + nu)*(y^2 - D^2/4))",
                             "P/(6*E*I) * (3*nu*y^2*(L - x) + (4 + 5*nu)*D^2*x/4 + (3*L - x)*x^2)"],
                      E=c["E"], nu=c["nu"], plane="stress", dirichlet=LEFT, constants={**c, "I": I})
    m = generate("quads", 2, n=2, domain={"box": [[0, -6], [48, 6]]})
    el = polyfem.get_element("vr", order=2)
    s = prob.solve(m, el)
    st = prob.cell_stresses(m, el, s.u)["stress"]
    x, y = m.face_centroids[:, 0], m.face_centroids[:, 1]
    # Timoshenko & Goodier: σxx = −P (L − x) y / I, σyy = 0, τxy = P (D²/4 − y²) / (2 I)
    sxx = -c["P"] * (c["L"] - x) * y / I
    txy = c["P"] * (c["D"] ** 2 / 4 - y**2) / (2 * I)
    scale = np.abs(sxx).max()
    # σxx is bilinear: its cell mean is the centroid value (up to the discretization error);
    # τxy is quadratic in y: the mean differs from the centroid value by O(h²)
    assert np.abs(st[:, 0] - sxx).max() < 1e-4 * scale and np.abs(st[:, 1]).max() < 1e-4 * scale
    assert np.abs(st[:, 2] - txy).max() < 0.01 * np.abs(txy).max()
