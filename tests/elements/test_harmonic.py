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


def test_reproduce_linear_restores_both_identities():
    from polyfem.elements.harmonic_basis import reproduce_linear

    rng = np.random.default_rng(3)
    m, k, ns = 4, 6, 10
    corners = rng.normal(size=(m, k, 2))
    coef = rng.normal(size=(m, ns + 3, k))
    out = reproduce_linear(coef, corners, ns)
    V = np.concatenate([corners, np.ones((m, k, 1))], axis=2)
    T = np.zeros((ns + 3, 3))
    T[ns:, :] = np.eye(3)
    assert np.allclose(out @ V, T, atol=1e-12)
    # the change is orthogonal to the corner polynomials: data already exact stay unchanged
    exact = coef - (coef @ V - T) @ np.linalg.pinv(V)
    assert np.allclose(reproduce_linear(exact, corners, ns), exact, atol=1e-12)


def test_gradient_correction_sets_the_integrals_and_keeps_the_identities():
    from polyfem.elements.harmonic_basis import correct_gradients

    # unit square, a basis whose gradients are the bilinear ones plus noise that keeps the
    # pointwise identities (Σ ∇φ_i = 0, Σ x_i ∇φ_iᵀ = I); the exact ∮ φ_i n are ±½ per side
    X = np.array([[0, 0], [1, 0], [1, 1], [0, 1.0]])
    rng = np.random.default_rng(1)
    q = rng.uniform(size=(7, 2))
    w = np.full(7, 1 / 7)
    gx = np.array([[-(1 - y), 1 - y, y, -y] for x, y in q])
    gy = np.array([[-(1 - x), -x, x, 1 - x] for x, y in q])
    grad = np.stack([gx, gy], axis=1)[None]  # (1, q, 2, 4)
    noise = rng.normal(size=(1, 7, 2, 4))
    V = np.c_[X, np.ones(4)]
    noise -= noise @ V @ np.linalg.pinv(V)  # keep the identities
    exact = 0.5 * np.array([[-1, 1, 1, -1], [-1, -1, 1, 1.0]])[None]
    out = correct_gradients(grad + noise, w[None], exact)
    assert np.allclose(np.einsum("mq,mqdk->mdk", w[None], out), exact, atol=1e-13)
    assert np.allclose(out.sum(-1), 0, atol=1e-13)
    assert np.allclose(np.einsum("mqdk,ke->mqde", out, X), np.eye(2), atol=1e-13)


def _star_patch(k, seed, nonconvex, **params):
    from test_polygon_elements import star_polygon_mesh
    import scipy.sparse.linalg as spla

    m = polyfem.Mesh(*star_polygon_mesh(k, seed, nonconvex))
    el = polyfem.get_element("harmonic", m, **params)
    K = polyfem.stiffness(m, el).tocsr()
    lay = el.layout(m)
    b = lay.boundary_dofs(m)
    inner = np.setdiff1d(np.arange(lay.n_dofs), b)
    u = lay.positions[:, :2] @ np.array([0.3, -0.8]) + 0.2
    ui = spla.spsolve(K[inner][:, inner].tocsc(), -K[inner][:, b] @ u[b])
    return abs(ui - u[inner]).max() / abs(u).max()


@pytest.mark.parametrize("k", [5, 6, 8, 10, 12])
@pytest.mark.parametrize("nonconvex", [False, True])
def test_linear_patch_test_holds_to_round_off_on_star_polygons(k, nonconvex):
    """The linear patch test on a k-gon inside a ring of quads (every corner interior),
    with harmonic's default parameters, both quadratures."""
    for seed in range(3):
        assert _star_patch(k, seed, nonconvex and k >= 6) < 1e-10
        assert _star_patch(k, seed, nonconvex and k >= 6, quadrature="area_fan") < 1e-10


def test_the_plain_fit_fails_the_patch_test():
    """consistent: false is the reference code's basis: the patch test then fails by the
    fit and quadrature error (measured 2e-4..6e-4 on these polygons)."""
    assert _star_patch(8, 0, False, consistent=False) > 1e-5


@pytest.mark.parametrize("levels", [0, 1, 3])
def test_graded_rule_is_degree_four_with_unit_weight(levels):
    from math import factorial

    from polyfem.elements.quadrature import graded_rule

    bary, w = graded_rule(2, levels)
    assert len(w) == 24 * (2 * levels + 1) and np.all(w > 0) and w.sum() == pytest.approx(1.0, abs=1e-14)
    # ∫ λ^a over the unit-area triangle = 2 a! b! c! / (a+b+c+2)!
    for e in [(4, 0, 0), (0, 2, 2), (1, 1, 2), (0, 0, 4), (2, 1, 0)]:
        exact = 2 * np.prod([factorial(x) for x in e]) / factorial(sum(e) + 2)
        assert (w * np.prod(bary ** np.array(e), axis=1)).sum() == pytest.approx(exact, rel=1e-12)
    if levels:  # graded: the last strip reaches within 2^-levels of the base (1, 2)
        assert bary[:, 0].min() < 0.5 ** levels


def test_many_sided_polygons_are_integrated_to_the_quadrature_limit():
    """On a regular 50-gon the fan triangles are 8× higher than wide; the graded rule keeps
    harmonic's stiffness at 2 subdivisions within 1 % of that at 6 (uniform: 24 % off)."""
    t = np.linspace(0, 2 * np.pi, 51)[:-1]
    P = np.c_[np.cos(t), np.sin(t)]
    K = []
    for s in (2, 6):
        _, w, _, g = harmonic_local(P[None], 4, 16, 0.25, s, 2)
        K.append(np.einsum("mq,mqdi,mqdj->ij", w, g, g))
    assert abs(K[0] - K[1]).max() < 1e-2 * abs(K[1]).max()
    _, w, _, g = harmonic_local(P[None], 4, 16, 0.25, 2, 2, graded=False)
    assert abs(np.einsum("mq,mqdi,mqdj->ij", w, g, g) - K[1]).max() > 0.1 * abs(K[1]).max()
