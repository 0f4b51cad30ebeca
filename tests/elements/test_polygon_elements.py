"""The course's properties for every polygon family, on planar convex, planar non-convex
and non-planar surface polygons of degrees 3..12 (hypothesis draws the meshes)."""

import numpy as np
import pytest
import scipy.sparse as sp
from hypothesis import given, settings
from hypothesis import strategies as st

import polyfem
from polyfem import Mesh
from polyfem.mesh.generate import concave_square, irregular_triangle_square, quad_square, triangle_sphere, voronoi_square

FAMILIES = [
    ("aw11", {"lam": 1.0}), ("aw11", {"lam": 0.1}), ("degoes20", {"lam": 1.0}), ("degoes20", {"lam": 2.0}),
    ("vr", {"virtual_vertex": "area"}), ("vr", {"virtual_vertex": "centroid"}), ("vr", {"virtual_vertex": "trace"}),
    ("diamond", {"virtual_vertex": "area"}), ("diamond", {"virtual_vertex": "trace"}),
    ("harmonic", {}), ("harmonic", {"quadrature": "area_fan"}),
    ("vr", {"order": 2}),  # vertex and edge-midpoint DoFs
]
IDS = [f"{n}-{'-'.join(map(str, p.values()))}" for n, p in FAMILIES]


def star_polygon_mesh(k, seed, nonconvex):
    """One k-gon (convex, or a star when ``nonconvex``) inside a ring of k quads, so that every
    corner of the k-gon is an interior vertex."""
    rng = np.random.default_rng(seed)
    t = np.sort(rng.uniform(0, 2 * np.pi, k))
    t += np.linspace(0, 2 * np.pi, k, endpoint=False) - t  # nearly regular: no tiny edges
    t += rng.uniform(-0.15, 0.15, k) * 2 * np.pi / k
    r = 1 + rng.uniform(-0.1, 0.1, k)
    if nonconvex:
        r[::2] *= 0.55  # a star: every second corner pulled in
    inner = np.stack([r * np.cos(t), r * np.sin(t)], 1)
    outer = 2.5 * np.stack([np.cos(t), np.sin(t)], 1)
    pts = np.concatenate([inner, outer])
    faces = [list(range(k))] + [[i, k + i, k + (i + 1) % k, (i + 1) % k] for i in range(k)]
    return pts, faces


def lift(pts, amp, seed):
    rng = np.random.default_rng(seed)
    z = amp * rng.uniform(-1, 1, len(pts))
    return np.column_stack([pts, z])


def assert_properties(mesh, el, params, planar=True):
    K = polyfem.stiffness(mesh, el, **params)
    layout = polyfem.get_element(el, mesh, **params).layout(mesh)
    n, pos = layout.n_dofs, layout.positions
    scale = abs(K).max()
    assert abs(K - K.T).max() <= 1e-10 * scale, "symmetry"
    assert abs(K @ np.ones(n)).max() <= 1e-8 * scale, "null property: constants"
    ev = np.linalg.eigvalsh(K.toarray())
    assert ev[0] >= -1e-9 * ev[-1], "positive semi-definite"
    assert np.sum(ev <= 1e-9 * ev[-1]) == 1, "kernel = constants"
    if planar:
        inner = np.setdiff1d(np.arange(n), layout.boundary_dofs(mesh))
        for a in ([1.0, 0.0], [0.3, -0.8]):
            u = pos[:, :2] @ np.array(a)
            assert np.all(abs((K @ u)[inner]) <= 1e-9 * scale), "linear precision"
    M = polyfem.mass(mesh, el, lumped=True, **params)
    if planar:  # non-planar polygons: each family has its own notion of area
        assert M.sum() == pytest.approx(mesh.face_areas.sum(), rel=1e-6)
    assert abs(M - M.T).max() <= 1e-14 * abs(M).max()
    return K


@pytest.mark.parametrize("el, params", FAMILIES, ids=IDS)
@settings(max_examples=6, deadline=None)
@given(k=st.integers(3, 12), seed=st.integers(0, 1000), nonconvex=st.booleans())
def test_planar_polygons(el, params, k, seed, nonconvex):
    if nonconvex and k < 6:
        nonconvex = False
    pts, faces = star_polygon_mesh(k, seed, nonconvex)
    mesh = Mesh(pts, faces)
    try:
        assert_properties(mesh, el, params)
    except AssertionError as exc:
        raise AssertionError(f"{el} {params}: {exc}; polygon {mesh.points[mesh.faces[0]].round(4).tolist()}") from None


@pytest.mark.parametrize("el, params", FAMILIES, ids=IDS)
@settings(max_examples=5, deadline=None)
@given(k=st.integers(4, 10), seed=st.integers(0, 1000), amp=st.floats(0.05, 0.3))
def test_nonplanar_surface_polygons(el, params, k, seed, amp):
    pts, faces = star_polygon_mesh(k, seed, False)
    mesh = Mesh(lift(pts, amp, seed), faces)
    assert mesh.kind == "surface"
    try:
        assert_properties(mesh, el, params, planar=False)
    except AssertionError as exc:
        raise AssertionError(f"{el} {params}: {exc}; polygon {mesh.points[mesh.faces[0]].round(4).tolist()}") from None


@pytest.mark.parametrize("el, params", FAMILIES, ids=IDS)
def test_generated_families(el, params):
    for mesh in (voronoi_square(40, seed=3, lloyd=5), concave_square(4), quad_square(4, jitter=0.2, seed=1)):
        K = assert_properties(mesh, el, params)
        # locality: entries only between vertices sharing a face (diamond: faces sharing an edge;
        # vr order 2, with edge DoFs: tests/elements/test_vr2_polygon.py)
        if el != "diamond" and params.get("order", 1) == 1:
            n = mesh.n_vertices
            adj = sp.csr_matrix((n, n))
            for kk, (_, block) in mesh.faces.groups().items():
                r = np.repeat(block, kk, axis=1).ravel()
                c = np.tile(block, (1, kk)).ravel()
                adj = adj + sp.coo_matrix((np.ones(len(r)), (r, c)), shape=(n, n)).tocsr()
            assert (abs(K).astype(bool) > adj.astype(bool)).nnz == 0
        off = K - sp.diags(K.diagonal())
        print(el, params, "positive off-diagonal weights (negative K entries):", int((off < -1e-14).nnz),
              "of", off.nnz)


LINEAR = [(f, i) for f, i in zip(FAMILIES, IDS) if f[0] != "diamond" and f[1].get("order", 1) == 1]


@pytest.mark.parametrize("el, params", [f for f, _ in LINEAR], ids=[i for _, i in LINEAR])
def test_reduces_to_p1_on_triangles(el, params):
    for mesh in (irregular_triangle_square(5, seed=8), triangle_sphere(2)):
        K1 = polyfem.stiffness(mesh, "p1")
        tol = 2e-3 if el == "harmonic" else 1e-12
        assert abs(polyfem.stiffness(mesh, el, **params) - K1).max() <= tol * abs(K1).max()


def test_vr_mass_equals_p1_on_triangles():
    mesh = irregular_triangle_square(4, seed=1)
    for vv in ("area", "centroid", "trace"):
        assert abs(polyfem.mass(mesh, "vr", virtual_vertex=vv) - polyfem.mass(mesh, "p1")).max() < 1e-15


def test_area_minimizer_of_a_square_is_its_centre():
    from polyfem.elements.polygon import area_minimizer_weights

    x = np.array([[[0, 0], [2, 0], [2, 2], [0, 2.0]]])
    w = area_minimizer_weights(x)
    assert np.allclose(w, 0.25) and np.isclose(w.sum(), 1)


def test_min_norm_weights_keep_the_normal_of_nearly_planar_faces():
    """A face planar only to 1e-7 (as stored in 6-7 digit files) keeps its normal direction
    in the pseudo-inverse, as the reference's complete orthogonal decomposition does: the
    weights reproduce the point exactly. A face planar to round-off drops it (weights stay
    bounded); the minimum-norm weights of a planar pentagon are those of its 2D problem."""
    from polyfem.elements.polygon import min_norm_affine_weights

    rng = np.random.default_rng(3)
    ang = np.sort(rng.uniform(0, 2 * np.pi, 5))
    flat = np.column_stack([np.cos(ang), np.sin(ang), np.zeros(5)])
    bumpy = flat + np.column_stack([np.zeros((5, 2)), 1e-7 * rng.standard_normal(5)])
    for x in (flat, bumpy):
        X = (x - x.mean(axis=0))[None]
        p = np.array([[0.1, -0.05, X[0, :, 2].mean() + 3e-8]])  # a point slightly off the plane
        w = min_norm_affine_weights(X, p)
        assert np.isclose(w.sum(), 1) and np.all(np.isfinite(w))
        if x is bumpy:
            assert np.allclose(w[0] @ X[0], p[0], atol=1e-12)
        else:  # the off-plane part cannot be reached: the in-plane minimum-norm solution
            w2 = min_norm_affine_weights(X * [1, 1, 0], p * [1, 1, 0])
            assert np.allclose(w, w2, atol=1e-9) and abs(w).max() < 10


def test_aw11_quad_by_hand():
    # unit square: AW11 with λ = 1 is the bilinear-like stencil 1/2 (I - J/4) ... check the
    # energy of u = x (must be the area 1) and of the checkerboard mode (only stabilization)
    mesh = Mesh(np.array([[0, 0], [1, 0], [1, 1], [0, 1.0]]), [[0, 1, 2, 3]])
    K = polyfem.stiffness(mesh, "aw11", lam=1.0).toarray()
    ux = np.array([0, 1, 1, 0.0])
    assert ux @ K @ ux == pytest.approx(1.0)
    chk = np.array([1, -1, 1, -1.0])
    K2 = polyfem.stiffness(mesh, "aw11", lam=2.0).toarray()
    assert chk @ K2 @ chk == pytest.approx(2 * (chk @ K @ chk))


def test_degoes_gradient_is_exact_for_linear_functions():
    mesh = voronoi_square(30, seed=2, lloyd=3)
    go = polyfem.gradient(mesh, "degoes20")
    assert np.allclose(go.apply(mesh.points @ np.array([0.4, -1.1])), [0.4, -1.1])


def test_operators_that_a_family_lacks_are_refused():
    mesh = quad_square(2)
    with pytest.raises(polyfem.ElementError, match="aw11.*not elasticity"):
        polyfem.elasticity(mesh, "aw11", E=1, nu=0.3)
    with pytest.raises(polyfem.ElementError, match="does not support volume"):
        from polyfem.mesh.generate import hex_cube

        polyfem.stiffness(hex_cube(1), "aw11")
    with pytest.raises(polyfem.ElementError, match="virtual_vertex must be one of"):
        polyfem.stiffness(mesh, "vr", virtual_vertex="middle")


@pytest.mark.parametrize("el", ["vr", "diamond", "harmonic"])
def test_elasticity_patch_test(el):
    from polyfem import expressions as ex
    from polyfem.problems import BoundaryPart, Elasticity

    mesh = voronoi_square(40, seed=5, lloyd=5)
    s = Elasticity(exact=["0.01*x + 0.02*y", "-0.03*x + 0.01*y"], E=1, nu=0.3,
                   dirichlet=[BoundaryPart(ex.parse("x < 0.2", "w"))]).solve(mesh, el)
    assert s.errors["max"] < 1e-10


def _literal_aw11(x, lam):
    """AW11 Eq. (10) as written: K = dᵀ (B Bᵀ/|a| + λ (I − Ē(ĒᵀĒ)⁻¹Ēᵀ)) d, one polygon."""
    X = np.column_stack([x, np.zeros(len(x))]) if x.shape[1] == 2 else x
    k = len(X)
    d = np.roll(np.eye(k), 1, axis=1) - np.eye(k)  # (d u)_i = u_{i+1} − u_i
    E, B = d @ X, 0.5 * (np.roll(X, -1, axis=0) + X)
    a = 0.5 * np.cross(X, np.roll(X, -1, axis=0)).sum(axis=0)
    n = a / np.linalg.norm(a)
    Ebar = E - np.outer(E @ n, n)
    U, s, _ = np.linalg.svd(Ebar, full_matrices=False)
    Q = U[:, :2]  # Ē has rank 2
    return d.T @ (B @ B.T / np.linalg.norm(a) + lam * (np.eye(k) - Q @ Q.T)) @ d


def _literal_degoes(x, lam):
    """dGBD20 Sec. 4 as written: G = U d, P = I − V U, K = A GᵀG + λ (P d)ᵀ(P d)."""
    X = np.column_stack([x, np.zeros(len(x))]) if x.shape[1] == 2 else x
    k = len(X)
    d = np.roll(np.eye(k), 1, axis=1) - np.eye(k)
    E, B, c = d @ X, 0.5 * (np.roll(X, -1, axis=0) + X), X.mean(axis=0)
    a = 0.5 * np.cross(X, np.roll(X, -1, axis=0)).sum(axis=0)
    A = np.linalg.norm(a)
    n = a / A
    U = np.cross(n, B - c).T / A
    V = E - np.outer(E @ n, n)
    P = np.eye(k) - V @ U
    G = U @ d
    return A * G.T @ G + lam * (P @ d).T @ (P @ d), G


@pytest.mark.parametrize("planar", [True, False])
@pytest.mark.parametrize("k", [3, 4, 5, 7, 12])
def test_aw11_and_degoes_closed_forms_equal_the_papers_formulas(k, planar):
    # the corner-major closed forms (Cholesky / Gram–Schmidt / squares) against the literal
    # matrices of the papers, on random convex, star-shaped and non-planar polygons
    from polyfem.elements.aw11 import aw11_blocks
    from polyfem.elements.degoes20 import degoes_blocks

    rng = np.random.default_rng(k)
    polys = []
    for nonconvex in (False, True):
        pts, faces = star_polygon_mesh(k, int(rng.integers(1000)), nonconvex)
        x = pts[faces[0]] * 3.0 + [100.0, -50.0]  # offset: the forms must be translation-stable
        polys.append(x if planar else np.column_stack([x, 0.2 * rng.uniform(-1, 1, k)]))
    x = np.stack(polys)
    for lam in (0.0, 0.5, 2.0):
        K, _ = aw11_blocks(x, lam)
        Kd, G, _, _ = degoes_blocks(x, lam)
        for j in range(len(x)):
            ref = _literal_aw11(x[j], lam)
            assert np.allclose(K[j], ref, rtol=0, atol=1e-9 * abs(ref).max())
            refd, Gref = _literal_degoes(x[j], lam)
            assert np.allclose(Kd[j], refd, rtol=0, atol=1e-9 * abs(refd).max())
            assert np.allclose(G[j], Gref[: x.shape[2]], atol=1e-9 * abs(Gref).max())
        assert np.array_equal(K, np.transpose(K, (0, 2, 1))) and np.array_equal(Kd, np.transpose(Kd, (0, 2, 1)))


@pytest.mark.parametrize("el", ["vr", "aw11", "degoes20"])
def test_polygon_stiffness_is_exactly_symmetric(el):
    K = polyfem.stiffness(voronoi_square(200, seed=4, lloyd=2), el)
    assert (K != K.T).nnz == 0


@pytest.mark.parametrize("el", ["aw11", "degoes20"])
def test_a_negative_stabilization_is_refused(el):
    with pytest.raises(polyfem.ElementError, match=f"{el}.*lam must be a finite number >= 0"):
        polyfem.stiffness(quad_square(2), el, lam=-1.0)


def test_trace_minimizer_helpers_equal_their_dense_forms():
    from polyfem.elements.polygon import corner_major
    from polyfem.elements.trace import newton_step, stiffness_trace
    from polyfem.elements.vr_polygon import fan_cotan_stiffness

    rng = np.random.default_rng(5)
    # the clamped 2x2 Newton step against an eigendecomposition, for definite and indefinite H
    H = rng.standard_normal((200, 2, 2))
    H = H + np.transpose(H, (0, 2, 1))
    g = rng.standard_normal((200, 2))
    lam, V = np.linalg.eigh(H)
    lam = np.maximum(lam, 1e-12 * np.abs(lam).max(axis=1, keepdims=True))
    ref = -np.einsum("mij,mj,mkj,mk->mi", V, 1 / lam, V, g)
    dx, dy = newton_step(g[:, 0], g[:, 1], H[:, 0, 0], H[:, 0, 1], H[:, 1, 1])
    assert np.allclose(np.stack([dx, dy], 1), ref, rtol=1e-9, atol=1e-9 * abs(ref).max())
    # the trace in closed form against the fan stiffness, planar and lifted polygons
    pts, faces = star_polygon_mesh(7, 3, True)
    for x in (pts[faces[0]][None], lift(pts, 0.2, 1)[faces[0]][None]):
        w = rng.dirichlet(np.ones(7), size=1)
        assert stiffness_trace(corner_major(x), w.T.copy())[0] == pytest.approx(
            np.trace(fan_cotan_stiffness(x, w)[0]), rel=1e-12)
