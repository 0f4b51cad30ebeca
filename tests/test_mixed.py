"""The u–p pair (polyfem.mixed): hand-checked single cells, exactness on linear fields,
the pressure mass, the discrete inf-sup constant under refinement, refused elements."""

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla

import polyfem
from polyfem import mixed
from polyfem.errors import ElementError
from polyfem.mesh.generate import generate
from polyfem.mesh.mesh import CellLoops
from polyfem.mesh.ragged import Ragged

VR2 = {"name": "vr", "order": 2}


def _el(mesh, spec):
    return polyfem.get_element(spec, mesh) if isinstance(spec, str) else polyfem.get_element(spec["name"], mesh, order=2)


def test_single_triangle_by_hand():
    """One P2 triangle (0,0), (1,0), (0,1): the P1 pressure mass is area/12 [[2,1,1],...];
    ∫ q_i div φ for the displacement u = (x, 0) (div u = 1) is ∫ q_i = area/3."""
    m = polyfem.Mesh(np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]), [[0, 1, 2]])
    M = mixed.pressure_mass(m, "p2").toarray()
    assert np.allclose(M, (np.ones((3, 3)) + np.eye(3)) / 24)
    B = mixed.divergence(m, "p2")
    pos = polyfem.dof_positions(m, "p2")
    u = np.stack([pos[:, 0], 0 * pos[:, 0]], axis=1).ravel()
    assert np.allclose(B @ u, np.full(3, 1 / 6))
    # u = (x², 0): div u = 2x = 2 λ_1, and ∫ λ_i λ_1 = area (1 + δ_i1) / 12
    u2 = np.stack([pos[:, 0] ** 2, 0 * pos[:, 0]], axis=1).ravel()
    assert np.allclose(B @ u2, [1 / 12, 1 / 6, 1 / 12])


FAMILIES_2D = [("triangles", "p2"), ("irregular_triangles", "p2"), ("quads", VR2), ("voronoi", VR2), ("concave", VR2)]
FAMILIES_3D = [("tets", "p2"), ("hexes", VR2), ("voronoi_cube", VR2)]


@pytest.mark.parametrize("fam,spec", FAMILIES_2D + FAMILIES_3D)
def test_divergence_and_mass_are_exact_on_linear_fields(fam, spec):
    """B u = tr(G) M 1 for u = G x (div u = tr G), and 1ᵀ M 1 is the domain's measure."""
    m = generate(fam, 0)
    el = _el(m, spec)
    P = mixed.pressure_space(m, el)
    B, M = mixed.divergence(m, el, P), mixed.pressure_mass(m, el, P)
    G = np.random.default_rng(3).standard_normal((m.dim, m.dim))
    u = (polyfem.dof_positions(m, el) @ G.T).ravel()
    assert np.allclose(B @ u, np.trace(G) * (M @ np.ones(P.n)), atol=1e-11)
    assert np.isclose(M.sum(), 1.0)
    assert abs(M - M.T).max() < 1e-14
    assert np.linalg.eigvalsh(M.toarray()).min() > 0
    # the pressure reproduces linear fields: its values at the corners are the field's
    S = el.samples(m)
    corners = np.unique(S.simplices[:, : m.dim + 1])
    q = P.positions @ G[0]
    assert np.allclose((P.corner_values @ q)[corners], S.points[corners] @ G[0])


def test_pressures_nest_where_the_refinements_agree():
    """The pair's pressure is the linear element's own function on polygons and hexahedra
    (shared virtual points); on Voronoi polyhedra the quadratic refinement's cell point
    differs, and the pressure is the linear function's P1 interpolant there."""
    for fam, nested in (("quads", True), ("voronoi", True), ("hexes", True), ("tets", True), ("voronoi_cube", False)):
        m = generate(fam, 0)
        el = _el(m, "p2" if fam == "tets" else VR2)
        assert mixed.pressure_space(m, el).nested is nested, fam


def test_constant_pressure_does_no_work_on_clamped_displacements():
    """Σ_i B_ij = ∫ div φ_j = ∫_∂Ω φ_j · n: zero for every interior displacement DoF."""
    m = generate("voronoi", 1)
    el = _el(m, VR2)
    B = mixed.divergence(m, el)
    lay = el.layout(m)
    interior = np.setdiff1d(np.arange(lay.n_dofs), lay.boundary_dofs(m))
    cols = (interior[:, None] * 2 + np.arange(2)).ravel()
    assert np.abs(np.asarray(B.sum(axis=0)).ravel()[cols]).max() < 1e-13


@pytest.mark.parametrize("element", ["p1", "vr", "diamond", "harmonic", "aw11"])
def test_elements_without_a_pair_are_refused(element):
    m = generate("triangles" if element == "p1" else "voronoi", 0)
    with pytest.raises(ElementError, match="no order-2 pair"):
        mixed.pressure_space(m, element)
    with pytest.raises(ElementError, match="no order-2 pair"):
        mixed.check_pair(element, {}, ("planar",))


# the discrete inf-sup constant of the fully clamped unit square / cube: measured values,
# pinned so that a change of the pair or of B shows (docs/locking.md has the table)
INF_SUP_2D = {
    "triangles": (0.368, 0.446, 0.442),
    "quads": (0.207, 0.246, 0.247),
    "voronoi": (0.262, 0.265, 0.281),
    "concave": (0.089, 0.096, 0.097),
}


@pytest.mark.parametrize("fam", list(INF_SUP_2D))
def test_inf_sup_constant_stays_bounded_in_2d(fam):
    spec = "p2" if fam == "triangles" else VR2
    beta = [mixed.inf_sup_constant(m, _el(m, spec)) for m in (generate(fam, lv) for lv in range(3))]
    assert np.allclose(beta, INF_SUP_2D[fam], atol=2e-3)
    assert min(beta) > 0.05 and beta[-1] >= 0.9 * beta[-2]


def test_p1_p1_is_unstable_and_the_constant_shows_it():
    """Equal-order P1–P1 has spurious pressure modes (β_h = 0): the measure detects them."""
    for lv in range(3):
        m = generate("triangles", lv, pattern="diagonal")
        assert mixed.inf_sup_constant(m, "p1", pressure="p1") < 1e-6
        assert mixed.inf_sup_constant(m, "p2") > 0.35


def test_inf_sup_constant_in_3d():
    """Taylor–Hood on Kuhn tetrahedra stays near 0.2; vr order 2 – vr order 1 on hexahedra
    has eight pressure modes at the cube's corners (a cell with seven clamped vertices) with
    small eigenvalues that do not shrink under refinement; the rest of its spectrum is ≈ 0.16.
    The cell bubbles (the default on volume meshes) lift those modes into the rest."""
    tets = [mixed.inf_sup_constant(m, "p2") for m in (generate("tets", lv) for lv in (1, 2))]
    assert np.allclose(tets, (0.173, 0.219), atol=2e-3)
    meshes = [generate("hexes", lv) for lv in (1, 2)]
    plain = [mixed.inf_sup_constant(m, _el(m, VR2), bubbles=False) for m in meshes]
    assert np.allclose(plain, (0.0027, 0.0031), atol=2e-4)
    enriched = [mixed.inf_sup_constant(m, _el(m, VR2)) for m in meshes]
    assert np.allclose(enriched, (0.1368, 0.1524), atol=2e-3)


@pytest.mark.slow
def test_inf_sup_constant_on_voronoi_polyhedra():
    """Bounded away from zero, with and without the bubbles. The values themselves depend
    on the vertex numbering (see the next test), so only bounds are pinned."""
    meshes = [generate("voronoi_cube", lv) for lv in (0, 1)]
    plain = [mixed.inf_sup_constant(m, _el(m, VR2), bubbles=False) for m in meshes]
    assert min(plain) > 0.05
    enriched = [mixed.inf_sup_constant(m, _el(m, VR2)) for m in meshes]
    assert min(enriched) > 0.15


@pytest.mark.xfail(strict=True, reason="known defect: on Voronoi polyhedra the pressure space of the vr order 2 / "
                                       "vr order 1 pair (its mass matrix already) changes with the vertex numbering, and "
                                       "β_h with it (0.054-0.073 for one mesh)")
def test_inf_sup_spectrum_does_not_depend_on_the_vertex_numbering():
    m = generate("voronoi_cube", 0)
    loops, owner = m.cell_face_loops
    perm = np.random.default_rng(0).permutation(m.n_vertices)
    renumbered = polyfem.Mesh(m.points[perm], cells=CellLoops(Ragged(np.argsort(perm)[loops.values], loops.offsets),
                                                              owner))
    a = mixed.inf_sup_spectrum(m, _el(m, VR2), bubbles=False, k=3)
    b = mixed.inf_sup_spectrum(renumbered, _el(renumbered, VR2), bubbles=False, k=3)
    assert np.allclose(a, b, rtol=1e-8)


def test_inf_sup_refuses_large_meshes():
    m = generate("voronoi", 1)
    with pytest.raises(ElementError, match="max_pressure_dofs"):
        mixed.inf_sup_constant(m, _el(m, VR2), max_pressure_dofs=10)


def test_inf_sup_on_the_other_volume_families():
    """Without bubbles: pyramids stay bounded, prisms are weak; truncated cubes have exactly
    eight zero pressure modes, at the cube's corners (corner cells with every vertex
    clamped), and the rest of the spectrum bounded. With the cell bubbles every family is
    bounded well away from zero — the pinned description of docs/locking.md."""
    for fam, beta in (("pyramids", (0.3091, 0.3450)), ("prisms", (0.0316, 0.0330))):
        got = [mixed.inf_sup_constant(m, _el(m, VR2), bubbles=False) for m in (generate(fam, lv) for lv in (1, 2))]
        assert np.allclose(got, beta, atol=2e-3), fam
    m = generate("truncated", 1)
    beta = mixed.inf_sup_spectrum(m, _el(m, VR2), k=10, bubbles=False)
    assert beta[7] < 1e-6 < 0.03 < beta[8]  # eight zero modes, then the bounded rest
    hexes = mixed.inf_sup_spectrum(generate("hexes", 1), _el(generate("hexes", 1), VR2), k=10, bubbles=False)
    assert hexes[7] < 0.04 and hexes[8] > 0.15  # eight weak corner modes, one per corner
    for fam, lowest in (("truncated", 0.23), ("prisms", 0.24), ("pyramids", 0.30)):
        got = [mixed.inf_sup_constant(m, _el(m, VR2)) for m in (generate(fam, lv) for lv in (1, 2))]
        assert min(got) > lowest and got[1] > 0.9 * got[0], (fam, got)


def test_bubble_of_the_unit_square_by_hand():
    """vr order 2 on the unit square: the virtual vertex is the centre, the bubble is
    λ_c (3 − 2 λ_c) on the four fan triangles (λ_c the centre's hat, |∇λ_c| = 2, area ¼):
    ∫ b = 4 · ¼ · ⅔ = ⅔, ∫ |∇b|² = 4 · 4 · ¼ · 11/3 = 44/3; the deviatoric elasticity with
    μ = 1 gives 44/3 + 22/3 = 22 per component; ∫ x div(b e_x) = −∫ b = −⅔; a linear
    displacement does not couple to it (∫ ∇x · ∇b = 0)."""
    m = polyfem.Mesh(np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]), [[0, 1, 2, 3]])
    el = polyfem.get_element("vr", m, order=2)
    bb = mixed.cell_bubbles(m, el)
    P = mixed.pressure_space(m, el)
    assert bb.n == 1 and list(bb.cells) == [0]
    A_ub, A_bb, B_b = mixed.bubble_blocks(m, el, bb, P)
    assert np.allclose(A_bb[0], 44 / 3 * np.eye(2))
    _, A_el, _ = mixed.bubble_blocks(m, el, bb, P, mu=1.0)
    assert np.allclose(A_el[0], 22 * np.eye(2))
    one_x = lambda p: np.stack([np.ones(len(p)), np.zeros(len(p))], axis=1)  # noqa: E731
    assert np.allclose(mixed.bubble_load(m, el, bb, one_x), [2 / 3, 0])
    assert np.allclose(P.positions[:, 0] @ B_b, [-2 / 3, 0]) and np.allclose(np.ones(P.n) @ B_b, 0)
    pos = polyfem.dof_positions(m, el)
    u = np.stack([pos[:, 0], 0 * pos[:, 0]], axis=1).ravel()
    assert np.allclose(u @ A_ub, 0, atol=1e-12)


def test_no_bubbles_on_simplices():
    """Taylor–Hood's simplices are the cells: no interior node, no bubble, the same β."""
    m = generate("tets", 1)
    assert mixed.cell_bubbles(m, "p2").n == 0
    assert mixed.inf_sup_constant(m, "p2") == pytest.approx(mixed.inf_sup_constant(m, "p2", bubbles=False))


def test_condensed_bubbles_equal_the_enriched_system():
    """Eliminating the bubbles cell by cell gives the solution of the whole enriched
    system [A A_ub Bᵀ; A_bu A_bb B_bᵀ; B B_b −C] (one truncated cube, every unknown free)."""
    m = generate("truncated", 0)
    el = polyfem.get_element("vr", m, order=2)
    P = mixed.pressure_space(m, el)
    bb = mixed.cell_bubbles(m, el)
    A = polyfem.elasticity(m, el, lmbda=0.0, mu=1.0) + 1e-2 * sp.identity(3 * el.layout(m).n_dofs)  # no rigid modes
    B = mixed.divergence(m, el, P)
    C = 0.1 * mixed.pressure_mass(m, el, P)
    A_ub, A_bb, B_b = mixed.bubble_blocks(m, el, bb, P, mu=1.0)
    rng = np.random.default_rng(3)
    f, fb, g = rng.standard_normal(A.shape[0]), rng.standard_normal(bb.n * 3), rng.standard_normal(P.n)
    Abb = sp.block_diag(list(A_bb))
    K = sp.bmat([[A, A_ub, B.T], [A_ub.T, Abb, B_b.T], [B, B_b, -C]], format="csc")
    whole = spla.spsolve(K, np.concatenate([f, fb, g]))
    red = mixed.condense_bubbles(A, B, C, f, A_ub, A_bb, B_b, fb)
    Kc = sp.bmat([[red.A, red.B.T], [red.B, -red.C]], format="csc")
    x = spla.spsolve(Kc, np.concatenate([red.f, red.g + g]))
    u, p = x[: A.shape[0]], x[A.shape[0]:]
    n = A.shape[0]
    assert np.allclose(u, whole[:n]) and np.allclose(p, whole[n + 3 * bb.n:])
    assert np.allclose(red.bubbles(u, p), whole[n:n + 3 * bb.n])


def test_pressure_on_bent_faces_is_linear_where_the_refinements_differ():
    # cube-sphere hexahedra: vr order 2 puts DoFs on the bent faces (their points on a
    # diagonal), so its sample corners on the bent boundary leave vr order 1's refinement;
    # the pressure there is the linear extension, exact for linear pressures
    m = generate("ball_hexes", 1)
    el = _el(m, VR2)
    P = mixed.pressure_space(m, el)
    S = el.samples(m)
    lin = np.array([0.3, -1.2, 0.7])
    corners = np.unique(S.simplices[:, :4])
    got = (P.corner_values @ (P.positions @ lin))[corners]
    assert np.allclose(got, S.points[corners] @ lin, atol=1e-12)
    assert mixed.inf_sup_constant(m, el) > 0.2  # with the face DoFs and bubbles (0.263)
