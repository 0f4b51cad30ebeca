"""The displacement–pressure (u–p) pair of mixed elasticity: the pressure space of a
quadratic family, the divergence and pressure-mass matrices, the discrete inf-sup constant.

The pair is quadratic displacement, continuous linear pressure (Taylor–Hood; Taylor & Hood
1973, Comput. Fluids 1; Boffi, Brezzi & Fortin, Mixed Finite Element Methods, 2013, §8.8):
P2–P1 on triangles and tetrahedra, and on polygons and polyhedra ``vr`` order 2 with the
pressure of ``vr`` order 1 (Bunge et al. 2020, 2022). The pressure is taken piecewise
linear on the simplices where the displacement is P2 (the element's sample simplices):

- on triangles and tetrahedra these are the cells: the pressure is P1;
- on polygons, and on polyhedra whose refinements agree (hexahedra), the linear and the
  quadratic refinement share their virtual points: the pressure is ``vr`` order 1;
- where the quadratic refinement's cell point differs from the linear one's (polyhedra in
  general), the pressure is the P1 interpolant of the ``vr`` order 1 function on the
  quadratic refinement: its values at the refinement's corners are those of ``vr`` order 1.

Either way the pressure is continuous, reproduces linear fields and is linear on every
displacement simplex, so ∫ q div v and ∫ p q are integrated exactly. Its stability on
polygons and polyhedra is not proven: :func:`inf_sup_constant` measures it
(docs/locking.md reports it per mesh family under refinement).

Cell bubbles (:func:`cell_bubbles`): where the displacement's refinement has nodes inside a
cell (the virtual vertex of a polygon, the cell point of a polyhedron and the midpoints of
their spokes), the displacement is enriched with one vector bubble per cell, the P2
function of the refinement that is 1 at those nodes and 0 on the cell's boundary. A cell
whose vertices are all (or all but one) clamped leaves the pressure at a corner of the
domain uncontrolled by the displacement's DoFs (a spurious or weak pressure mode); the
bubble adds the control inside the cell, as the bubble of the MINI element does (Arnold,
Brezzi & Fortin 1984, Calcolo 21). The bubbles are condensed cell by cell
(:func:`condense_bubbles`): the system keeps the unknowns and the sparsity of the pair, and
gains a pressure block B_b A_bb⁻¹ B_bᵀ. Taylor–Hood on triangles and tetrahedra has no
interior node, hence no bubble.

Index order: pressure DoFs are the pressure element's DoFs (the mesh vertices);
displacement DoFs are interleaved per node (u0x, u0y[, u0z], u1x, ...).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from polyfem.assembly import (TET10_EDGES, TRI6_EDGES, sample_interpolation, simplex_geometry,
                              stiffness)
from polyfem.elements.base import Element, element_classes, get_element
from polyfem.elements.lagrange import p2_values
from polyfem.elements.quadrature import TET_GAUSS14_BARY, TET_GAUSS14_W, TRI_GAUSS6_BARY, TRI_GAUSS6_W
from polyfem.elements.sampling import SampleSimplices
from polyfem.errors import ElementError
from polyfem.mesh.cache import cached
from polyfem.sparse import principal_submatrix


@dataclass
class PressureSpace:
    """The pressure of a u–p pair on one mesh.

    ``element``: the linear element whose DoFs are the pressure's; ``n`` its DoF count;
    ``positions`` (n, D) their points; ``corner_values`` (P, n) CSR: the pressure at the
    nodes of the displacement's sample simplices (zero rows at nodes that are no simplex
    corner); ``nested``: the pressure is the linear element's own function (its simplices
    agree with the displacement's)."""

    element: Element
    n: int
    positions: np.ndarray
    corner_values: sp.csr_matrix
    nested: bool


def pressure_element(mesh, element) -> Element:
    """The linear element of the pair of a quadratic ``element`` on ``mesh``.

    Raises
    ------
    ElementError for a family without an order-2 pair (naming the elements that have one).
    """
    el = get_element(element, mesh)
    pair = el.pressure_pair()
    if pair is None:
        raise ElementError(_no_pair(el.name, el.degree))
    name, params = pair
    return get_element(name, mesh, **params)


def _no_pair(name: str, degree: int) -> str:
    return (f"formulation: mixed needs a quadratic displacement with a linear pressure pair; element {name!r}"
            f"{' (linear)' if degree == 1 else ''} has no order-2 pair: use p2 on triangles and tetrahedra or "
            "{name: vr, order: 2} on polygons and polyhedra")


def check_pair(name: str, params: dict, kinds=None) -> None:
    """Refuse an element (name and Python parameters) without a u–p pair on the mesh
    ``kinds`` (default: any), before a mesh exists (case validation).

    Raises
    ------
    ElementError naming the element and the elements that have a pair.
    """
    degree = 1
    for cls in element_classes(name):
        if kinds is not None and not set(cls.kinds) & set(kinds):
            continue
        try:
            el = cls.variant(params)(**params)
        except ElementError:
            continue
        if el.pressure_pair() is not None:
            return
        degree = el.degree
    raise ElementError(_no_pair(name, degree))


def pressure_space(mesh, element, pressure=None) -> PressureSpace:
    """The pressure space of ``element``'s pair (or of the linear element ``pressure``).

    Parameters
    ----------
    mesh : Mesh (planar or volume)
    element : the displacement element (name, spec or object)
    pressure : a linear element, optional
        Instead of the element's pair (e.g. P1–P1, to show an unstable pair).

    Returns
    -------
    :class:`PressureSpace`, computed once per mesh and pair.
    """
    el = get_element(element, mesh)
    lin = pressure_element(mesh, el) if pressure is None else get_element(pressure, mesh)
    return cached(mesh, ("pressure_space", el.key, lin.key), lambda: _pressure_space(mesh, el, lin))


def _pressure_space(mesh, el, lin) -> PressureSpace:
    S = el.samples(mesh)
    if not S.exact:
        raise ElementError(f"element {el.name!r} has no piecewise-polynomial basis to pair a pressure with")
    d = mesh.dim
    corners = S.simplices[:, : d + 1]
    nodes = np.unique(corners)
    LS = lin.samples(mesh)
    exact = LS.exact
    # extrapolated: the corners on bent boundary faces lie outside the pressure's own
    # refinement when the displacement's face points differ (vr order 2's face DoFs)
    E = sample_interpolation(LS, S.points[nodes], d, extrapolate=True)
    if not exact or lin.degree != 1:
        raise ElementError(f"element {lin.name!r} is not a linear element with a pointwise basis: it cannot be a pressure")
    E = E.tocoo()
    R = sp.csr_matrix((E.data, (nodes[E.row], E.col)), shape=(len(S.points), E.shape[1]))
    # nested when the pressure is linear on the displacement simplices: its value at their
    # centroids is the mean of the corner values (informational: checked on a sample of them)
    some = corners[:: max(1, len(corners) // 2000)]
    Ec = sample_interpolation(LS, S.points[some].mean(axis=1), d, extrapolate=True)
    probe = np.random.default_rng(0).standard_normal(R.shape[1])
    mean = (R @ probe)[some].mean(axis=1)
    nested = bool(np.allclose(Ec @ probe, mean, rtol=0, atol=1e-8 * max(1.0, np.abs(probe).max())))
    lay = lin.layout(mesh)
    return PressureSpace(lin, lay.n_dofs, lay.positions, R, nested)


def _p1_mass(vol, d):
    """(s, d+1, d+1) ∫ λa λb = vol (1 + δab) / ((d+1)(d+2))."""
    base = (np.ones((d + 1, d + 1)) + np.eye(d + 1)) / ((d + 1) * (d + 2))
    return vol[:, None, None] * base


def _node_gradients_at_corners(grad_lam, degree, d):
    """(s, nodes, d+1, d): the gradient of every node's basis function at every corner (the
    gradients are linear (P2) or constant (P1) on the simplex)."""
    s = len(grad_lam)
    gl = np.swapaxes(grad_lam, 1, 2)  # (s, d+1, d): ∇λ_i
    eye = np.eye(d + 1)
    if degree == 1:
        return np.broadcast_to(gl[:, :, None, :], (s, d + 1, d + 1, d))
    # corner i: ∇(λi(2λi − 1)) = (4λi − 1)∇λi; edge (i, j): ∇(4 λi λj) = 4(λi ∇λj + λj ∇λi)
    g_corner = (4 * eye - 1)[None, :, :, None] * gl[:, :, None, :]
    edges = TRI6_EDGES if d == 2 else TET10_EDGES
    i, j = edges[:, 0], edges[:, 1]
    g_edge = 4 * (eye[i][None, :, :, None] * gl[:, j][:, :, None, :] + eye[j][None, :, :, None] * gl[:, i][:, :, None, :])
    return np.concatenate([g_corner, g_edge], axis=1)


def divergence(mesh, element, pressure: PressureSpace | None = None) -> sp.csr_matrix:
    """B_ij = ∫ q_i div φ_j of the displacement ``element`` and its pair's pressure.

    Parameters
    ----------
    mesh : Mesh (planar or volume)
    element : the displacement element
    pressure : PressureSpace, optional (default: :func:`pressure_space` of the element)

    Returns
    -------
    (n_p, n·d) scipy.sparse.csr_matrix; displacement DoFs interleaved per node. For a
    displacement u, B u are the moments of div u against the pressure basis.
    """
    el = get_element(element, mesh)
    P = pressure if pressure is not None else pressure_space(mesh, el)
    S = el.samples(mesh)
    d = mesh.dim
    vol, grad_lam = simplex_geometry(S, d)
    g = _node_gradients_at_corners(grad_lam, S.degree, d)  # (s, k, d+1, d)
    # ∫ λa ∂φ_k/∂x_c = Σ_b M1[a, b] ∂φ_k/∂x_c (x_b): the divergence is linear on the simplex
    blocks = np.einsum("sab,skbc->sakc", _p1_mass(vol, d), g)  # (s, d+1, k, d)
    s, k = S.simplices.shape
    rows = np.broadcast_to(S.simplices[:, : d + 1, None, None], blocks.shape)
    cols = np.broadcast_to(S.simplices[:, None, :, None] * d + np.arange(d), blocks.shape)
    npts = len(S.points)
    Bf = sp.csr_matrix((blocks.ravel(), (rows.ravel(), cols.ravel())), shape=(npts, npts * d))
    Iu = sp.kron(S.interp, sp.identity(d), format="csr")
    return (P.corner_values.T @ (Bf @ Iu)).tocsr()


def pressure_mass(mesh, element, pressure: PressureSpace | None = None) -> sp.csr_matrix:
    """(n_p, n_p) CSR M_ij = ∫ q_i q_j of the pair's pressure (exact on the simplices)."""
    el = get_element(element, mesh)
    P = pressure if pressure is not None else pressure_space(mesh, el)
    S = el.samples(mesh)
    d = mesh.dim
    vol, _ = simplex_geometry(S, d)
    c = S.simplices[:, : d + 1]
    rows = np.broadcast_to(c[:, :, None], (len(c), d + 1, d + 1))
    cols = np.broadcast_to(c[:, None, :], (len(c), d + 1, d + 1))
    npts = len(S.points)
    Mf = sp.csr_matrix((_p1_mass(vol, d).ravel(), (rows.ravel(), cols.ravel())), shape=(npts, npts))
    R = P.corner_values
    return (R.T @ Mf @ R).tocsr()


@dataclass
class Bubbles:
    """The cell bubbles of a displacement element on one mesh (see the module docstring).

    ``cells`` (nb,) the cell of every bubble; ``of_simplex`` (s,) the bubble of every sample
    simplex's cell, −1 where the cell has none; ``interior`` (s, k) bool: the simplices'
    nodes where the bubble is 1 (the cell's interior nodes; 0 at the others)."""

    cells: np.ndarray
    of_simplex: np.ndarray
    interior: np.ndarray

    @property
    def n(self) -> int:
        return len(self.cells)


def uses_bubbles(mesh, bubbles: bool | None) -> bool:
    """Whether a pair is enriched with cell bubbles: ``bubbles``, or by default on volume
    meshes (where the pair alone has spurious or weak corner modes), not on planar ones
    (where it is stable, and the bubbles cost displacement accuracy: docs/locking.md)."""
    return mesh.tdim == 3 if bubbles is None else bool(bubbles)


def cell_bubbles(mesh, element) -> Bubbles:
    """The cell bubbles of the displacement ``element`` on ``mesh``: one per cell whose
    sample simplices have a node off the cell's boundary (the boundary of the union of the
    cell's simplices: the facets that only one of them has). Computed once per mesh.

    Returns
    -------
    :class:`Bubbles` (none on P2 triangles and tetrahedra, whose simplices are the cells)
    """
    el = get_element(element, mesh)
    return cached(mesh, ("cell_bubbles", el.key), lambda: _cell_bubbles(mesh, el))


def _cell_bubbles(mesh, el) -> Bubbles:
    S = el.samples(mesh)
    d = mesh.dim
    if S.degree != 2 or S.cells is None:
        raise ElementError(f"element {el.name!r} has no quadratic sample simplices per cell to place a bubble on")
    simp = S.simplices
    s, k = simp.shape
    edges = TRI6_EDGES if d == 2 else TET10_EDGES
    # the facet opposite corner o: its corners, then the nodes of the edges without o
    facets = [[c for c in range(d + 1) if c != o] + [d + 1 + q for q, e in enumerate(edges) if o not in e]
              for o in range(d + 1)]
    F = np.stack([simp[:, f] for f in facets], axis=1)  # (s, d+1, facet nodes)
    cell_of = np.repeat(S.cells, d + 1)
    key = np.concatenate([cell_of[:, None], np.sort(F[:, :, :d].reshape(-1, d), axis=1)], axis=1)
    _, inv, count = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    boundary = F.reshape(s * (d + 1), -1)[count[inv.ravel()] == 1]  # nodes of the cells' boundary facets
    npts = len(S.points)
    on_boundary = np.zeros(npts, dtype=bool)
    on_boundary[boundary.ravel()] = True
    # a node interior to one cell is on no facet of any cell's boundary
    interior = ~on_boundary[simp]  # (s, k)
    has = interior.any(axis=1)
    cells = np.unique(S.cells[has])
    of_simplex = np.full(s, -1, dtype=np.int64)
    inside = np.isin(S.cells, cells)
    of_simplex[inside] = np.searchsorted(cells, S.cells[inside])
    return Bubbles(cells, of_simplex, interior & inside[:, None])


def _bubble_geometry(S, bb: Bubbles, d: int):
    """For the sample simplices of cells with a bubble: their indices, sizes, the P2 basis
    gradients at their corners (sel, k, d+1, d) and the bubble's (sel, d+1, d) (the
    gradients are linear on a simplex, so the corner values integrate them exactly)."""
    sel = np.flatnonzero(bb.of_simplex >= 0)
    Ssel = SampleSimplices(S.points, S.simplices[sel], S.degree, S.interp, S.exact, S.cells[sel])
    vol, grad_lam = simplex_geometry(Ssel, d)
    g = _node_gradients_at_corners(grad_lam, 2, d)
    gb = np.einsum("sk,skac->sac", bb.interior[sel].astype(float), g)
    return sel, vol, g, gb


def bubble_blocks(mesh, element, bubbles: Bubbles, pressure: PressureSpace, mu: float | None = None):
    """The couplings of the cell bubbles with the displacement and the pressure.

    Parameters
    ----------
    bubbles : :func:`cell_bubbles` of ``element``
    pressure : the pair's :class:`PressureSpace`
    mu : float, optional
        The form: the deviatoric elasticity 2μ (ε(u), ε(v)) (of the mixed formulation, whose
        λ only enters the pressure block) for a given μ; else the vector Laplacian (∇u, ∇v)
        (of :func:`inf_sup_spectrum`).

    Returns
    -------
    A_ub : (n·d, nb·d) CSR, the form between the displacement DoFs (interleaved) and the
        bubbles (bubble j, component c at column j·d + c)
    A_bb : (nb, d, d) each bubble's own block
    B_b : (n_p, nb·d) CSR, ∫ q div(b e_c)
    """
    el = get_element(element, mesh)
    S = el.samples(mesh)
    d = mesh.dim
    bb = bubbles
    sel, vol, g, gb = _bubble_geometry(S, bb, d)
    M1 = _p1_mass(vol, d)
    j = bb.of_simplex[sel]
    # ∫ ∇φ·∇b and ∫ ∂_c φ ∂_e b are exact from the corner values (both gradients linear)
    dots = np.einsum("sab,skac,sbc->sk", M1, g, gb)
    eye = np.eye(d)
    if mu is None:
        blk = dots[:, :, None, None] * eye
        own = np.einsum("sab,sac,sbc->s", M1, gb, gb)[:, None, None] * eye
    else:
        cross = np.einsum("sab,skae,sbc->skce", M1, g, gb)  # (s, k, c, e): ∫ ∂_e φ_k ∂_c b
        blk = mu * (dots[:, :, None, None] * eye + cross)  # rows φ_k e_c, columns b e_e
        gg = np.einsum("sab,sac,sbe->sce", M1, gb, gb)
        own = mu * (np.trace(gg, axis1=1, axis2=2)[:, None, None] * eye + gg)
    npts, nb = len(S.points), bb.n
    rows = np.broadcast_to((S.simplices[sel] * d)[:, :, None, None] + np.arange(d)[:, None], blk.shape)
    cols = np.broadcast_to((j * d)[:, None, None, None] + np.arange(d), blk.shape)
    Af = sp.csr_matrix((blk.ravel(), (rows.ravel(), cols.ravel())), shape=(npts * d, nb * d))
    A_ub = (sp.kron(S.interp, sp.identity(d), format="csr").T @ Af).tocsr()
    A_bb = np.zeros((nb, d, d))
    np.add.at(A_bb, j, own)
    # ∫ λ_a ∂_c b = Σ_b M1[a, b] ∂_c b(x_b)
    div = np.einsum("sab,sbc->sac", M1, gb)  # (s, d+1, d)
    rows = np.broadcast_to(S.simplices[sel, : d + 1, None], div.shape)
    cols = np.broadcast_to((j * d)[:, None, None] + np.arange(d), div.shape)
    Bf = sp.csr_matrix((div.ravel(), (rows.ravel(), cols.ravel())), shape=(npts, nb * d))
    return A_ub, A_bb, (pressure.corner_values.T @ Bf).tocsr()


def bubble_load(mesh, element, bubbles: Bubbles, f) -> np.ndarray:
    """(nb·d,) ∫ f · b e_c of every bubble and component, for a body force ``f``: (N, D)
    points -> (N, d) values (the bubbles vanish on the cells' boundaries: tractions do not
    load them). A degree-4 rule on the sample simplices (14 points on tetrahedra, 6 on
    triangles)."""
    el = get_element(element, mesh)
    S = el.samples(mesh)
    d = mesh.dim
    bb = bubbles
    sel = np.flatnonzero(bb.of_simplex >= 0)
    vol, _ = simplex_geometry(SampleSimplices(S.points, S.simplices[sel], S.degree, S.interp), d)
    bary, w = (TRI_GAUSS6_BARY, TRI_GAUSS6_W) if d == 2 else (TET_GAUSS14_BARY, TET_GAUSS14_W)
    phi = p2_values(bary, TRI6_EDGES if d == 2 else TET10_EDGES)  # (r, k) in the samples' node order
    corners = S.points[S.simplices[sel, : d + 1]]  # (s, d+1, D)
    pts = np.einsum("qa,sad->sqd", bary, corners)
    vals = np.asarray(f(pts.reshape(-1, pts.shape[2]))).reshape(len(sel), len(w), -1)[:, :, :d]
    b = bb.interior[sel].astype(float) @ phi.T  # (s, r) the bubble at the points
    per = np.einsum("s,q,sq,sqc->sc", vol, w, b, vals)
    out = np.zeros((bb.n, d))
    np.add.at(out, bb.of_simplex[sel], per)
    return out.ravel()


@dataclass
class Condensed:
    """The u–p system with the cell bubbles eliminated: A − A_ub A_bb⁻¹ A_bu, B − B_b A_bb⁻¹
    A_bu, C + B_b A_bb⁻¹ B_bᵀ, the loads f − A_ub A_bb⁻¹ f_b and −B_b A_bb⁻¹ f_b."""

    A: sp.csr_matrix
    B: sp.csr_matrix
    C: sp.csr_matrix
    f: np.ndarray
    g: np.ndarray
    A_ub: sp.csr_matrix
    B_b: sp.csr_matrix
    A_bb_inv: sp.csr_matrix
    f_b: np.ndarray

    def bubbles(self, u: np.ndarray, p: np.ndarray) -> np.ndarray:
        """(nb·d,) the bubble coefficients of the solution (u, p)."""
        return self.A_bb_inv @ (self.f_b - self.A_ub.T @ u - self.B_b.T @ p)


def condense_bubbles(A, B, C, f, A_ub, A_bb, B_b, f_b) -> Condensed:
    """Eliminate the bubbles from [A A_ub Bᵀ; A_bu A_bb B_bᵀ; B B_b −C] (symmetric); each
    bubble couples only to its own cell's DoFs, so the products keep the sparsity of A, B
    and the pressure mass. Returns :class:`Condensed`."""
    nb, d, _ = A_bb.shape
    inv = np.linalg.inv(A_bb)
    r = np.repeat(np.arange(nb * d).reshape(nb, d), d, axis=1).ravel()
    c = np.tile(np.arange(nb * d).reshape(nb, d), (1, d)).ravel()
    Ainv = sp.csr_matrix((inv.ravel(), (r, c)), shape=(nb * d, nb * d))
    W, V = A_ub @ Ainv, B_b @ Ainv
    return Condensed((A - W @ A_ub.T).tocsr(), (B - V @ A_ub.T).tocsr(), (C + V @ B_b.T).tocsr(), f - W @ f_b,
                     -(V @ f_b), A_ub, B_b, Ainv, f_b)


def inf_sup_constant(mesh, element, pressure=None, max_pressure_dofs: int = 6000, bubbles: bool | None = None) -> float:
    """The discrete inf-sup constant β_h: the smallest of :func:`inf_sup_spectrum`."""
    return float(inf_sup_spectrum(mesh, element, pressure, 1, max_pressure_dofs, bubbles)[0])


def inf_sup_spectrum(mesh, element, pressure=None, k: int = 1, max_pressure_dofs: int = 6000,
                     bubbles: bool | None = None) -> np.ndarray:
    """The discrete inf-sup constant β_h of the pair on ``mesh`` with the displacement
    clamped on the whole boundary (velocities in H¹₀, pressures of zero mean):

        β_h² = min_q (qᵀ B A⁻¹ Bᵀ q) / (qᵀ M q),  qᵀ M 1 = 0,

    A the vector Laplacian (the H¹ seminorm) of the displacement element, B
    :func:`divergence`, M :func:`pressure_mass` (Boffi, Brezzi & Fortin 2013, §3.4.3). A
    stable pair keeps β_h bounded away from zero under refinement; an unstable one (P1–P1)
    has β_h → 0 or spurious pressure modes (β_h ≈ 0). With ``bubbles`` the displacement
    includes the :func:`cell_bubbles` (as the mixed formulation's does), condensed: the
    Schur complement is B' A'⁻¹ B'ᵀ + B_b A_bb⁻¹ B_bᵀ.

    Parameters
    ----------
    mesh : Mesh (planar or volume)
    element : the displacement element
    pressure : a linear element, optional (default: the element's pair)
    k : int
        How many of the smallest values to return (spurious or weak pressure modes show as
        several small ones).
    max_pressure_dofs : int
        The Schur complement is formed densely (one displacement solve per pressure DoF).
    bubbles : bool, optional
        Enrich the displacement with the cell bubbles (where the element has them); by
        default as the mixed formulation does (:func:`uses_bubbles`: on volume meshes).

    Returns
    -------
    (k,) the k smallest values β (square roots of the eigenvalues), ascending; the first is
    β_h
    """
    el = get_element(element, mesh)
    P = pressure_space(mesh, el, pressure)
    if P.n > max_pressure_dofs:
        raise ElementError(f"inf_sup_constant: {P.n} pressure DoFs exceed max_pressure_dofs={max_pressure_dofs} "
                           "(the Schur complement is dense); use a coarser mesh or raise the limit")
    B = divergence(mesh, el, P)
    M = pressure_mass(mesh, el, P).toarray()
    d = mesh.dim
    A = sp.kron(stiffness(mesh, el), sp.identity(d), format="csr")  # the vector Laplacian, interleaved
    C = sp.csr_matrix((P.n, P.n))
    bb = cell_bubbles(mesh, el) if uses_bubbles(mesh, bubbles) and el.samples(mesh).degree == 2 else None
    if bb is not None and bb.n:
        A_ub, A_bb, B_b = bubble_blocks(mesh, el, bb, P)
        red = condense_bubbles(A, B, C, np.zeros(A.shape[0]), A_ub, A_bb, B_b, np.zeros(bb.n * d))
        A, B, C = red.A, red.B, red.C
    lay = el.layout(mesh)
    free_nodes = np.setdiff1d(np.arange(lay.n_dofs), lay.boundary_dofs(mesh))
    free = (free_nodes[:, None] * d + np.arange(d)).ravel()
    lu = spla.splu(principal_submatrix(A, free).tocsc())
    Bc = B[:, free].toarray()  # (n_p, n_free)
    S = Bc @ lu.solve(np.ascontiguousarray(Bc.T)) + C.toarray()
    S = 0.5 * (S + S.T)
    # constants are in the kernel (∫ div v = 0 for v in H¹₀): move them to the top of the
    # spectrum, leaving the others (M-orthogonal to them) in place
    m1 = M @ np.ones(P.n)
    S += np.trace(S) * np.outer(m1, m1) / m1.sum()
    k = min(k, P.n - 1)
    lam = sla.eigh(S, M, eigvals_only=True, subset_by_index=[0, k - 1])
    return np.sqrt(np.maximum(lam, 0.0))


def pressure_samples(mesh, element, pressure: PressureSpace) -> SampleSimplices:
    """The simplices on which the pair's pressure is P1 (the displacement's sample
    simplices, their corners), with the pressure's values there from its DoFs."""
    S = get_element(element, mesh).samples(mesh)
    return SampleSimplices(S.points, np.ascontiguousarray(S.simplices[:, : mesh.dim + 1]), 1,
                           pressure.corner_values, True, S.cells)


def pressure_interpolation(mesh, element, pressure: PressureSpace, points) -> sp.csr_matrix:
    """(p, n_p) CSR: the pressure's values at ``points`` (p, D) from its DoF values (probes);
    ElementError naming a point outside the mesh."""
    pts = np.atleast_2d(np.asarray(points, dtype=float))
    if pts.shape[1] != mesh.dim:
        raise ElementError(f"a point of a {mesh.dim}D mesh has {mesh.dim} coordinates, got {pts.shape[1]}")
    return sample_interpolation(pressure_samples(mesh, element, pressure), pts, mesh.dim)


def sample_node_values(mesh, element, pressure: PressureSpace, p: np.ndarray) -> np.ndarray:
    """(P,) the pressure with DoF values ``p`` at every node of the displacement's sample
    simplices (corners, and the P2 nodes on their edges: the mean of the edge's corners),
    e.g. for the quadratic VTU output."""
    S = get_element(element, mesh).samples(mesh)
    d = mesh.dim
    vals = pressure.corner_values @ np.asarray(p, dtype=float)
    if S.degree == 2:
        edges = TRI6_EDGES if d == 2 else TET10_EDGES
        c = S.simplices
        vals[c[:, d + 1:]] = 0.5 * (vals[c[:, edges[:, 0]]] + vals[c[:, edges[:, 1]]])
    return vals


def cell_means(mesh, element, pressure: PressureSpace, p: np.ndarray) -> np.ndarray:
    """(n_cells,) the mean of the pressure with DoF values ``p`` over every cell (faces of a
    planar mesh): exact, from its corner values on the displacement's sample simplices."""
    el = get_element(element, mesh)
    S = el.samples(mesh)
    if S.cells is None:
        raise ElementError(f"element {el.name!r} does not say which cell its sample simplices belong to")
    d = mesh.dim
    vol, _ = simplex_geometry(S, d)
    mean = (pressure.corner_values @ np.asarray(p, dtype=float))[S.simplices[:, : d + 1]].mean(axis=1)
    nc = mesh.n_cells
    total = np.bincount(S.cells, vol, minlength=nc)
    return np.bincount(S.cells, vol * mean, minlength=nc) / np.where(total > 0, total, 1.0)
