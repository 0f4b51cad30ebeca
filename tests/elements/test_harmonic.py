"""The 2D harmonic element's quadratures and parameters (harmonic.py)."""

import numpy as np
import pytest

import polyfem
from polyfem.elements.harmonic_basis import harmonic_local
from polyfem.elements.quadrature import TRI_S6_BARY, TRI_S6_W
from polyfem.errors import ElementError


def _area(T):
    (a, b), (c, d) = T[1] - T[0], T[2] - T[0]
    return 0.5 * abs(a * d - b * c)


def _polygon_moment(P, f):
    """∫ f over polygon P (k, 2) by a fine fan about its first corner (exact enough)."""
    from polyfem.elements.quadrature import subdivided_rule

    bary, w = subdivided_rule(12)
    total = 0.0
    for i in range(1, len(P) - 1):
        T = np.array([P[0], P[i], P[i + 1]])
        a = _area(T)
        total += a * (w * f(bary @ T)).sum()
    return total


def test_six_point_rule_is_degree_three():
    T = np.array([[0.2, 0.1], [1.3, 0.4], [0.5, 1.1]])
    a = _area(T)
    assert TRI_S6_BARY.sum(axis=1) == pytest.approx(np.ones(6)) and TRI_S6_W.sum() == pytest.approx(1)
    for f in (lambda p: p[:, 0] ** 3, lambda p: p[:, 0] * p[:, 1] ** 2, lambda p: p[:, 1] ** 2 + p[:, 0]):
        assert a * (TRI_S6_W * f(TRI_S6_BARY @ T)).sum() == pytest.approx(_polygon_moment(T, f), rel=1e-12)
    quartic = lambda p: p[:, 0] ** 4
    assert a * (TRI_S6_W * quartic(TRI_S6_BARY @ T)).sum() != pytest.approx(_polygon_moment(T, quartic), rel=1e-6)


def test_area_fan_quadrature_integrates_cubics_on_the_polygon():
    """The area_fan points are the six-point rule on the fan about the squared-area point;
    its weights integrate cubic polynomials exactly over the (original, unscaled) polygon."""
    t = np.linspace(0, 2 * np.pi, 7)[:-1] + 0.1
    P = np.column_stack([0.3 + 0.02 * np.cos(t) * (1 + 0.2 * np.sin(3 * t)), 0.6 + 0.02 * np.sin(t)])
    pts, w, vals, grad = harmonic_local(P[None], 4, 16, 0.25, 2, 2, quadrature="area_fan")
    assert pts.shape == (1, 6 * 6, 2)
    for f in (lambda p: np.ones(len(p)), lambda p: p[:, 0] ** 3 - p[:, 1] * p[:, 0], lambda p: p[:, 1] ** 3):
        assert (w[0] * f(pts[0])).sum() == pytest.approx(_polygon_moment(P, f), rel=1e-11)
    # the basis is a partition of unity that reproduces the coordinates at the quadrature points
    assert vals[0].sum(axis=1) == pytest.approx(np.ones(36), abs=1e-6)
    assert vals[0] @ P == pytest.approx(pts[0], abs=1e-6 * 0.02)


def test_area_fan_centre_is_the_squared_area_point():
    """On a kite the vertex mean and the squared-area point differ; the area_fan triangles
    share the latter."""
    from polyfem.elements.harmonic_basis import quadrature_triangles
    from polyfem.elements.polygon import area_minimizer_weights

    P = np.array([[[0.0, 0.0], [1.0, -0.3], [3.0, 0.0], [1.0, 0.3]]])
    tris = quadrature_triangles(P, P, centre="area")
    c = (area_minimizer_weights(P)[0] @ P[0])
    assert np.allclose(tris[0, :, 0], c) and not np.allclose(c, P[0].mean(axis=0))


@pytest.mark.parametrize("kw, key", [({"offset": 0.0}, "offset"), ({"offset": -1e-3}, "offset"),
                                     ({"quadrature": "gauss"}, "quadrature")])
def test_bad_parameters_are_refused_by_name(kw, key):
    with pytest.raises(ElementError, match=key):
        polyfem.get_element("harmonic", **kw)


def test_area_fan_reproduces_the_course_franke_errors(polylaplace):
    """With the reference code's settings (20 sources and 80 samples per edge, 1e-3 outside,
    six-point rule on the area-point fan) the Voronoi Franke errors of
    franke2d_voronoi_harmonic.csv are reproduced at levels 1-2 to 0.3 % (3 % asked); the
    converged default basis is 1.2-1.5 % below them, and further below at finer levels."""
    from polyfem.problems import Poisson
    from polyfem.benchmarks.course import FRANKE_2D, HARMONIC_2D_REFERENCE

    ref = {1: 9.51702e-3, 2: 2.36514e-3}  # franke2d_voronoi_harmonic.csv
    for lv, e_ref in ref.items():
        mesh = polyfem.read_mesh(polylaplace / "surface_meshes" / "grid" / "clean" / f"voronoi_{lv}.obj")
        e = Poisson(exact=FRANKE_2D).solve(mesh, polyfem.get_element("harmonic", **HARMONIC_2D_REFERENCE)).errors["rmse"]
        assert abs(e / e_ref - 1) < 3e-3, (lv, e, e_ref)
        e0 = Poisson(exact=FRANKE_2D).solve(mesh, polyfem.get_element("harmonic")).errors["rmse"]
        assert e0 < e  # the accurate quadrature sees a smaller error


def test_area_fan_is_refused_on_volume_meshes():
    from polyfem.mesh.generate import hex_cube

    with pytest.raises(ElementError, match="quadrature: area_fan"):
        polyfem.stiffness(hex_cube(2), "harmonic", quadrature="area_fan")
