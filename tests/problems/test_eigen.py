import numpy as np
import pytest

import polyfem
from polyfem.mesh.generate import generate, quad_square
from polyfem.problems.eigen import Eigen, is_unit_sphere, spherical_harmonic_error, spherical_harmonic_y32, sphere_eigenvalues


def test_sphere_eigenvalue_list():
    assert sphere_eigenvalues(10).tolist() == [0, 2, 2, 2, 6, 6, 6, 6, 6, 12]


def test_y32_is_an_orthonormal_eigenfunction():
    m = generate("sphere_triangles", 4)
    Y = spherical_harmonic_y32(m.points)
    M = polyfem.mass(m, "p1")
    assert Y @ (M @ Y) == pytest.approx(1.0, rel=0.01)
    assert spherical_harmonic_error(m, "p1") < 0.02


@pytest.mark.parametrize("el", ["p1", "vr", "diamond"])
def test_eigenvalues_converge_on_the_sphere(el):
    fam = "sphere_triangles" if el == "p1" else "sphere_voronoi"
    e = [Eigen(n_eigen=16).solve(generate(fam, lv), el).errors["eig_rmse"] for lv in (1, 2)]
    assert e[1] < e[0] / 3


def test_square_membrane_needs_no_analytic():
    s = Eigen(n_eigen=4).solve(quad_square(8), "vr")
    assert s.errors == {} and s.info["eigenvalues"][0] == pytest.approx(0, abs=1e-8)
    assert not is_unit_sphere(quad_square(2))


def test_consistent_mass_option():
    m = generate("sphere_hexagons", 1)
    a = Eigen(n_eigen=10, mass_kind="consistent").solve(m, "vr").info["eigenvalues"]
    b = Eigen(n_eigen=10).solve(m, "vr").info["eigenvalues"]
    assert np.allclose(a[1:4], 2, rtol=0.05) and np.allclose(b[1:4], 2, rtol=0.05) and not np.allclose(a, b)


def test_ball_eigenvalues_are_squared_bessel_zeros():
    from polyfem.problems.eigen import ball_eigenvalues

    ev = ball_eigenvalues(34)
    # l = 0: z = kπ; multiplicities 1, 3, 5, 1, 7, 3, 9, 5 in the order of the zeros
    assert ev[0] == pytest.approx(np.pi**2, rel=1e-12) and ev[9] == pytest.approx(4 * np.pi**2, rel=1e-12)
    groups = [(ev[0], 1), (ev[1], 3), (ev[4], 5), (ev[9], 1), (ev[10], 7), (ev[17], 3), (ev[20], 9), (ev[29], 5)]
    assert [m for _, m in groups] == [1, 3, 5, 1, 7, 3, 9, 5]
    assert np.allclose([g for g, _ in groups], [9.8696044, 20.1907286, 33.2174619, 39.4784176, 48.8311936,
                                                59.6795159, 66.9543119, 82.7192311], rtol=1e-8)
    assert len(ball_eigenvalues(200)) == 200


@pytest.mark.parametrize("el,family", [("vr", "ball_hexes"), ("diamond", "ball_hexes"), ("p1", "ball_tets")])
def test_dirichlet_eigenvalues_converge_on_the_ball(el, family):
    # the tetrahedral ball at levels 2 -> 3 (7.85, 3.44, 0.96 at levels 1-3)
    levels = (2, 3) if family == "ball_tets" else (1, 2)
    e = [Eigen(n_eigen=10, dirichlet=True).solve(generate(family, lv), el) for lv in levels]
    assert all(s.info.get("analytic_kind") == "ball" for s in e)
    r = [s.errors["eig_rmse"] for s in e]
    assert r[1] < r[0] / 2.5
    assert e[1].u[generate(family, levels[1]).boundary_vertices].max() == 0.0  # u = 0 on the boundary


def test_ball_spectrum_needs_dirichlet():
    from polyfem.errors import CaseError

    with pytest.raises(CaseError, match="Dirichlet"):
        Eigen(n_eigen=4, analytic="ball").solve(generate("ball_hexes", 0), "vr")
    with pytest.raises(CaseError, match="no boundary"):
        Eigen(n_eigen=4, dirichlet=True).solve(generate("sphere_quads", 0), "vr")


def test_course_ball_table(polylaplace):
    """eig3d.csv: the 34 smallest Dirichlet eigenvalues of the hexahedral ball, within 2 %."""
    from polyfem.benchmarks.course import reproduce

    rows = reproduce(polylaplace.parents[1], ["eig3d.csv"], methods=["vr", "diamond"])
    assert {r.element for r in rows} == {"vr", "diamond"}
    assert all(r.ok for r in rows), [(r.method, r.reference, r.ours) for r in rows]
