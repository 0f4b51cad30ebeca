"""The assembler: an element's typed batches -> global scipy CSR matrices.

Every global operator is derived from the records of :mod:`polyfem.elements.batches` with
array operations (einsum over stacked local blocks) and one COO -> CSR conversion
(:mod:`polyfem.sparse`), or taken from a family that assembles it directly
(:class:`~polyfem.elements.base.AssembledElement`). Nothing here knows a family by name.

Sign convention: ``stiffness`` is symmetric positive semi-definite,
K_ij = ∫ ∇φi·∇φj; the discrete Laplacian is −M⁻¹K (libigl's cotmatrix is −K).
"""

from __future__ import annotations

from typing import Callable

import numpy as np
import scipy.sparse as sp

from polyfem.elements.base import AssembledElement, get_element
from polyfem.elements.batches import BlockBatch, DiagonalBatch
from polyfem.elements.forms import elasticity_form, mass_form, stiffness_form
from polyfem.errors import ElementError
from polyfem.sparse import GradientOperator, clique_pattern, gram_product, scatter
from polyfem.suggest import hint


def resolve(mesh, element="p1", operator: str | None = None, **params):
    """The element object for ``mesh`` (a name picks its class by the mesh kind), checked
    to provide ``operator``."""
    el = get_element(element, mesh, **params)
    el.check(mesh, operator)
    return el


def _scatter_batches(mesh, batches, blocks_list, n) -> sp.csr_matrix:
    """scatter() of per-batch blocks; through the mesh's clique pattern of these DoF blocks
    once it exists. Non-finite cell blocks (a degenerate cell) are refused, naming the cell."""
    for b, blocks in zip(batches, blocks_list):
        bad = ~np.isfinite(np.asarray(blocks).reshape(len(blocks), -1)).all(axis=1)
        if bad.any():
            c = int(np.asarray(b.cells)[np.flatnonzero(bad)[0]])
            raise ElementError(f"the matrix of cell {c} (the face of a polygon mesh) is not finite ({int(bad.sum())} "
                               "such cells): the cell is degenerate (remove it, or merge its near-coincident vertices)")
    pat = clique_pattern(mesh, [b.dofs for b in batches], n)
    if pat is not None:
        return pat.assemble(blocks_list)
    return scatter([b.dofs for b in batches], blocks_list, n)


def stiffness(mesh, element="p1", **params) -> sp.csr_matrix:
    """Stiffness matrix K_ij = ∫ ∇φi·∇φj (symmetric positive semi-definite).

    Parameters
    ----------
    mesh : Mesh
    element : str or Element
        A registered element name (``polyfem.available_elements()``) or element object
        (e.g. ``polyfem.elements.AW11(lam=0.5)``).
    **params
        Element parameters (e.g. ``lam=0.5`` for aw11).

    Returns
    -------
    (n, n) scipy.sparse.csr_matrix, n = number of DoFs. The Laplacian is −M⁻¹K.
    """
    el = resolve(mesh, element, "stiffness", **params)
    if isinstance(el, AssembledElement):
        return el.global_stiffness(mesh)
    n = el.layout(mesh).n_dofs
    blocks = el.stiffness_batches(mesh)
    if blocks is not None:
        return _scatter_batches(mesh, blocks, [b.blocks for b in blocks], n)
    grads = el.gradient_batches(mesh)
    if not grads:
        raise ElementError(f"element {el.name!r} gives neither stiffness blocks nor basis gradients")
    low_rank = sum(b.m * b.q * b.d * b.k for b in grads)
    if 2 * low_rank < sum(b.m * b.k * b.k for b in grads):
        pat = clique_pattern(mesh, [b.dofs for b in grads], n)
        if pat is not None:  # the dense blocks into cached slots beat the sparse product
            return pat.assemble([stiffness_form(b.weights, b.grad) for b in grads])
        return gram_product(grads, n)
    return _scatter_batches(mesh, grads, [stiffness_form(b.weights, b.grad) for b in grads], n)


def _mass_batches(el, mesh) -> list[BlockBatch]:
    blocks = el.mass_batches(mesh)
    if blocks is not None:
        return blocks
    values = el.value_batches(mesh)
    if not values:
        raise ElementError(f"element {el.name!r} provides neither mass blocks nor basis values")
    return [BlockBatch(b.dofs, b.cells, mass_form(b.weights, b.values)) for b in values]


def mass(mesh, element="p1", lumped: bool = False, **params) -> sp.csr_matrix:
    """Mass matrix M_ij = ∫ φi φj.

    With ``lumped=True`` the family's lumped mass: the row-lumped Galerkin mass unless the
    family defines its own (the diagonal polygon mass of aw11/degoes20; Pᵀ M◇ P of diamond,
    lumped before the prolongation and so not diagonal).

    Returns
    -------
    (n, n) scipy.sparse.csr_matrix
    """
    el = resolve(mesh, element, "mass", **params)
    if isinstance(el, AssembledElement):
        return el.global_mass(mesh, lumped=lumped)
    n = el.layout(mesh).n_dofs
    if not lumped:
        blocks = _mass_batches(el, mesh)
        return _scatter_batches(mesh, blocks, [b.blocks for b in blocks], n)
    own = el.lumped_batches(mesh)
    if own is not None and any(isinstance(b, BlockBatch) for b in own):
        # a lumped mass that is not diagonal (lumped before a prolongation): blocks
        return scatter([b.dofs for b in own], [b.blocks if isinstance(b, BlockBatch) else
                                               b.diagonal[:, :, None] * np.eye(b.k) for b in own], n)
    diag = own if own is not None else [DiagonalBatch(b.dofs, b.cells, b.blocks.sum(axis=2))
                                        for b in _mass_batches(el, mesh)]
    d = np.zeros(n)
    for b in diag:
        d += np.bincount(b.dofs.ravel(), b.diagonal.ravel(), minlength=n)
    return sp.diags(d, format="csr")


def mass_product(mesh, element, v: np.ndarray, lumped: bool = False, **params) -> np.ndarray:
    """M @ v for a DoF vector ``v`` (n,), without assembling the consistent mass where the
    family gives its cell blocks (a load M · f needs only the product)."""
    el = resolve(mesh, element, "mass", **params)
    if lumped or isinstance(el, AssembledElement):
        return mass(mesh, el, lumped=lumped) @ v
    n = el.layout(mesh).n_dofs
    out = np.zeros(n)
    for b in _mass_batches(el, mesh):
        out += np.bincount(b.dofs.ravel(), np.matmul(b.blocks, v[b.dofs][:, :, None]).ravel(), minlength=n)
    return out


def gradient(mesh, element="p1", **params) -> GradientOperator:
    """The gradient operator G and weights W with K = Gᵀ W G.

    Returns
    -------
    :class:`polyfem.sparse.GradientOperator`; unpacks as ``G, W`` with G (nq·d, n), row
    ``q·d + c`` the component c at quadrature point q.
    """
    el = resolve(mesh, element, "gradient", **params)
    if isinstance(el, AssembledElement):
        return el.global_gradient(mesh)
    batches, n = el.gradient_batches(mesh), el.layout(mesh).n_dofs
    if not batches:
        raise ElementError(f"element {el.name!r} gives no basis gradients")
    rows, cols, data, w, pts, cells = [], [], [], [], [], []
    offset = 0
    d = mesh.dim
    for b in batches:
        m, q, _, k = b.grad.shape
        qid = offset + np.arange(m * q).reshape(m, q)
        r = (qid[:, :, None, None] * d + np.arange(d)[None, None, :, None])
        rows.append(np.broadcast_to(r, (m, q, d, k)).ravel())
        cols.append(np.broadcast_to(b.dofs[:, None, None, :], (m, q, d, k)).ravel())
        data.append(b.grad.ravel())
        w.append(b.weights.ravel())
        pts.append(b.points.reshape(m * q, -1))
        cells.append(np.repeat(b.cells, q))
        offset += m * q
    G = sp.coo_matrix((np.concatenate(data), (np.concatenate(rows), np.concatenate(cols))), shape=(offset * d, n)).tocsr()
    return GradientOperator(G, np.concatenate(w), np.concatenate(pts), np.concatenate(cells), d)


PLANES = ("strain", "stress")
MATERIAL_KEYS = ("E", "nu", "lmbda", "mu", "plane")


def lame_parameters(E=None, nu=None, lmbda=None, mu=None, plane=None, dim=3,
                    incompressible: bool = False) -> tuple[float, float]:
    """Lamé (λ, μ) of the law used on a ``dim``-dimensional mesh.

    λ = Eν/((1+ν)(1−2ν)), μ = E/(2(1+ν)) (or λ, μ given directly). In 2D, ``plane`` is
    "strain" (the default: ε_zz = 0, the 3D law) or "stress" (σ_zz = 0), which is plane
    strain with λ replaced by λ* = 2λμ/(λ + 2μ) = Eν/(1 − ν²) (e.g. Sadd, Elasticity, §7.3);
    plane stress also allows ν = 1/2. ``plane`` on a 3D mesh is an error. With
    ``incompressible`` (a mixed formulation) ν = 1/2 gives λ = inf.
    """
    if plane is not None and plane not in PLANES:
        raise ElementError(f"material: plane must be 'strain' or 'stress', got {plane!r}")
    if plane is not None and dim == 3:
        raise ElementError(f"material: plane: {plane} applies to 2D meshes; a volume mesh uses the 3D law")
    stress = plane == "stress" and dim == 2
    if lmbda is not None or mu is not None:
        if lmbda is None or mu is None or E is not None or nu is not None:
            raise ElementError("material: give either E and nu or lmbda and mu")
        lam, mu_ = float(lmbda), float(mu)
        if mu_ <= 0:
            raise ElementError(f"material: the shear modulus mu must be positive, got {mu_}")
        return (2 * lam * mu_ / (lam + 2 * mu_) if stress else lam), mu_
    if E is None or nu is None:
        raise ElementError("material: elasticity needs E and nu (or lmbda and mu)")
    E, nu = float(E), float(nu)
    if E <= 0:
        raise ElementError(f"material: Young's modulus E must be positive, got {E}")
    if not -1.0 < nu < 0.5 and not ((stress or incompressible) and nu == 0.5):
        raise ElementError(f"material: Poisson's ratio nu must lie in (-1, 0.5), got {nu}"
                           + ("" if stress else " (nu = 0.5 needs plane stress or formulation: mixed)"))
    if stress:
        return E * nu / (1 - nu**2), E / (2 * (1 + nu))
    if nu == 0.5:
        return float("inf"), E / 3
    return E * nu / ((1 + nu) * (1 - 2 * nu)), E / (2 * (1 + nu))


def law_name(dim: int, plane=None) -> str:
    """'plane strain', 'plane stress' or '3D': the law :func:`lame_parameters` uses."""
    return "3D" if dim == 3 else f"plane {plane or 'strain'}"


def elasticity(mesh, element="p1", E=None, nu=None, lmbda=None, mu=None, plane=None, **params) -> sp.csr_matrix:
    """Linear-elasticity stiffness ∫ σ(φi) : ε(φj) from the element's gradients.

    Parameters
    ----------
    mesh : Mesh (planar or volume)
    element : element name, spec or object
    E, nu or lmbda, mu : float
        The material (see :func:`lame_parameters`).
    plane : "strain" (default) or "stress"
        The 2D law.
    **params
        Element parameters.

    Returns
    -------
    (n·d, n·d) scipy.sparse.csr_matrix; DoFs are interleaved per node: u0x, u0y[, u0z],
    u1x, ... (as scikit-fem orders them).
    """
    _refuse_non_element(element, params)
    _refuse_surface(mesh, "elasticity is defined on planar and volume meshes, not on surfaces")
    lam, m_ = lame_parameters(E, nu, lmbda, mu, plane=plane, dim=mesh.dim)
    el = resolve(mesh, element, "elasticity", **params)
    if isinstance(el, AssembledElement):
        return el.global_elasticity(mesh, lam, m_)
    batches, n = el.gradient_batches(mesh), el.layout(mesh).n_dofs
    if not batches:
        raise ElementError(f"element {el.name!r} gives no basis gradients")
    d = mesh.dim
    dofs = [(b.dofs[:, :, None] * d + np.arange(d)).reshape(b.m, -1) for b in batches]
    return scatter(dofs, [elasticity_form(b.weights, b.grad, lam, m_) for b in batches], n * d)


def _refuse_surface(mesh, message: str) -> None:
    """Elasticity and point location are defined for planar and volume meshes only."""
    if mesh.kind == "surface":
        raise ElementError(message)


def _refuse_non_element(element, params) -> None:
    """A keyword that is neither material nor a parameter of the element: say both lists
    (a misspelt material key must not be blamed on the element)."""
    if not params or not isinstance(element, str):
        return
    known = list(get_element(element).parameters)
    bad = [k for k in params if k not in known]
    if bad:
        raise ElementError(f"elasticity: unknown keyword {bad[0]!r}{hint(bad[0], list(MATERIAL_KEYS) + known)}: the "
                           "material is E, nu (or lmbda, mu) and plane ('strain' or 'stress'); element "
                           f"{element!r} takes {', '.join(known) or 'no parameters'}")


def point_interpolation(mesh, element, points, **params) -> tuple[sp.csr_matrix, bool]:
    """The map from DoF values to the FE function's values at ``points``.

    Each point is located in the element's sample simplices
    (:meth:`~polyfem.elements.base.Element.sample_simplices`: where the function is P1 or
    P2) through a k-d tree of their centroids, and evaluated by the simplex's Lagrange
    basis. A point on a face shared by several cells takes the first; conforming families
    agree there.

    Parameters
    ----------
    mesh : Mesh (planar or volume)
    element : element name, spec or object
    points : (p, D) array_like

    Returns
    -------
    E : (p, n_dofs) scipy.sparse.csr_matrix
        ``E @ u`` are the values (per component for a (n, c) array).
    exact : bool
        False when the family has no pointwise basis and a linear reconstruction is used.

    Raises
    ------
    ElementError for a surface mesh or a point outside the mesh (naming the point).
    """
    _refuse_surface(mesh, "point values (probes) need a planar or volume mesh, not a surface")
    pts = np.atleast_2d(np.asarray(points, dtype=float))
    d = mesh.dim
    if pts.shape[1] != d:
        raise ElementError(f"a point of a {d}D mesh has {d} coordinates, got {pts.shape[1]}")
    el = get_element(element, mesh, **params)
    S = el.samples(mesh)
    return sample_interpolation(S, pts, d), S.exact


#: ``extrapolate``: how far outside (the least barycentric coordinate) a point may lie
EXTRAPOLATE_LIMIT = 0.5


def sample_interpolation(S, pts: np.ndarray, d: int, extrapolate: bool = False) -> sp.csr_matrix:
    """(p, n_dofs) CSR: the values at the points ``pts`` (p, d) of the function that is P1 or
    P2 on the sample simplices ``S`` (:class:`~polyfem.elements.sampling.SampleSimplices`),
    located through a k-d tree of the simplex centroids (see :func:`point_interpolation`).

    ``extrapolate``: a point outside every simplex takes the linear (P1: exact for linear
    functions) extension of the nearest candidate's, up to :data:`EXTRAPOLATE_LIMIT`
    outside it. Why: a pressure on the refinement of another element (the face points of
    bent faces differ) is evaluated at points of the displacement's bent boundary faces,
    a fraction of a cell outside its own refinement."""
    from scipy.spatial import cKDTree

    corners = S.points[S.simplices[:, : d + 1]]  # (s, d+1, d)
    tree = cKDTree(corners.mean(axis=1))
    k = min(len(corners), 24)
    _, cand = tree.query(pts, k=k)
    cand = cand.reshape(len(pts), k)
    lam = _barycentric(corners[cand], pts[:, None, :])  # (p, k, d+1)
    tol = 1e-9
    inside = lam.min(axis=2) >= -tol
    found = inside.any(axis=1)
    outside = np.zeros(len(pts), dtype=bool)
    if not found.all():  # the nearest centroids missed it (stretched simplices): all of them
        for i in np.flatnonzero(~found):
            lam_all = _barycentric(corners, pts[i][None, :])
            ok = np.flatnonzero(lam_all.min(axis=1) >= -tol)
            if not len(ok):
                best = int(np.argmax(lam_all.min(axis=1)))
                if not extrapolate or lam_all[best].min() < -EXTRAPOLATE_LIMIT:
                    raise ElementError(f"point {pts[i].tolist()} is outside the mesh")
                ok, outside[i] = [best], True
            cand[i, 0], lam[i, 0], inside[i, 0] = ok[0], lam_all[ok[0]], True
    first = inside.argmax(axis=1)
    simplex = cand[np.arange(len(pts)), first]
    lam = lam[np.arange(len(pts)), first]
    lam = np.where(outside[:, None], lam, np.clip(lam, 0.0, 1.0))
    lam /= lam.sum(axis=1, keepdims=True)
    if S.degree == 1:
        phi = lam
    else:
        edges = TRI6_EDGES if d == 2 else TET10_EDGES
        phi = np.concatenate([lam * (2 * lam - 1), 4 * lam[:, edges[:, 0]] * lam[:, edges[:, 1]]], axis=1)
    nodes = S.simplices[simplex][:, : phi.shape[1]]
    W = sp.csr_matrix((phi.ravel(), (np.repeat(np.arange(len(pts)), nodes.shape[1]), nodes.ravel())),
                      shape=(len(pts), len(S.points)))
    return (W @ S.interp).tocsr()


def probe(mesh, element, u, points, **params) -> np.ndarray:
    """The FE function with DoF values ``u`` ((n,) or (n, c)) at ``points`` (p, D): (p,)
    or (p, c). See :func:`point_interpolation`."""
    E, _ = point_interpolation(mesh, element, points, **params)
    return E @ np.asarray(u)


def cell_gradients(mesh, element, U, **params) -> tuple[np.ndarray, bool]:
    """The mean gradient of the FE fields over every cell, from the element's sample
    simplices (:meth:`~polyfem.elements.base.Element.sample_simplices`): the gradient at each
    simplex's centroid (its mean: P2 gradients are linear) weighted by the simplex's size.

    Parameters
    ----------
    U : (n,) or (n, c) DoF values

    Returns
    -------
    G : (n_cells, d, c) the mean of ∂u_c/∂x_d over each cell (faces of a planar mesh)
    exact : bool, False for a family sampled by a linear reconstruction
    """
    _refuse_surface(mesh, "cell gradients need a planar or volume mesh, not a surface")
    el = get_element(element, mesh, **params)
    S = el.samples(mesh)
    if S.cells is None:
        raise ElementError(f"element {el.name!r} does not say which cell its sample simplices belong to")
    U = np.asarray(U, dtype=float)
    U = U.reshape(len(U), -1)
    d = mesh.dim
    size, grad_lam = simplex_geometry(S, d)
    node_vals = (S.interp @ U)[S.simplices]  # (s, nodes, c)
    if S.degree == 1:
        g = np.einsum("sdi,sic->sdc", grad_lam, node_vals)
    else:  # at the centroid λ = 1/(d+1): corners (4λ − 1)∇λ_i, edges 4λ (∇λ_i + ∇λ_j)
        lam = 1.0 / (d + 1)
        edges = TRI6_EDGES if d == 2 else TET10_EDGES
        g = (4 * lam - 1) * np.einsum("sdi,sic->sdc", grad_lam, node_vals[:, : d + 1])
        ge = grad_lam[:, :, edges[:, 0]] + grad_lam[:, :, edges[:, 1]]  # (s, d, e)
        g += 4 * lam * np.einsum("sde,sec->sdc", ge, node_vals[:, d + 1:])
    nc = mesh.n_cells  # cells of a volume mesh, faces of a planar one
    vol = np.bincount(S.cells, size, minlength=nc)
    G = np.stack([np.stack([np.bincount(S.cells, size * g[:, i, c], minlength=nc) for c in range(U.shape[1])], axis=1)
                  for i in range(d)], axis=1)
    return G / np.where(vol > 0, vol, 1.0)[:, None, None], S.exact


def simplex_geometry(S, d: int) -> tuple[np.ndarray, np.ndarray]:
    """(vol (s,), grad_lam (s, d, d+1)): the size of every sample simplex of ``S`` and the
    gradients of its barycentric coordinates (column i: ∇λ_i)."""
    corners = S.points[S.simplices[:, : d + 1]]
    T = corners[:, 1:] - corners[:, :1]  # (s, d, d): rows are edge vectors
    inv = np.linalg.inv(T)  # columns: gradients of λ_1..λ_d
    grad_lam = np.concatenate([-inv.sum(axis=2, keepdims=True), inv], axis=2)
    return np.abs(np.linalg.det(T)) / (2 if d == 2 else 6), grad_lam


# VTK's edge order of the quadratic triangle and tetrahedron (the P2 sample simplices)
TRI6_EDGES = np.array([(0, 1), (1, 2), (2, 0)])
TET10_EDGES = np.array([(0, 1), (1, 2), (0, 2), (0, 3), (1, 3), (2, 3)])


def _barycentric(corners, x):
    """Barycentric coordinates (..., d+1) of points x (..., d) in simplices (..., d+1, d)."""
    T = np.swapaxes(corners[..., 1:, :] - corners[..., :1, :], -1, -2)  # (..., d, d)
    with np.errstate(all="ignore"):
        lam = np.linalg.solve(T, (x - corners[..., 0, :])[..., None])[..., 0]
    lam = np.nan_to_num(lam, nan=-1.0)
    return np.concatenate([1 - lam.sum(axis=-1, keepdims=True), lam], axis=-1)


def dof_positions(mesh, element="p1", **params) -> np.ndarray:
    """(n, D) the nodal point of every DoF (mesh vertices for linear elements)."""
    return get_element(element, mesh, **params).layout(mesh).positions


def load_vector(mesh, element, f: Callable[[np.ndarray], np.ndarray], **params) -> np.ndarray:
    """b_i = ∫ f φ_i by the element's value quadrature.

    Parameters
    ----------
    f : callable
        (N, D) points -> (N,) values.

    Returns
    -------
    (n,) load vector
    """
    el = resolve(mesh, element, None, **params)
    n = el.layout(mesh).n_dofs
    batches = el.value_batches(mesh)
    if not batches:
        raise ElementError(f"element {el.name!r} gives no basis values on {mesh.kind} meshes: use rhs_mode: lumped")
    b = np.zeros(n)
    for bt in batches:
        fv = np.asarray(f(bt.points.reshape(-1, bt.points.shape[-1]))).reshape(bt.weights.shape)
        loc = np.einsum("mr,mr,mrk->mk", bt.weights, fv, bt.values)
        b += np.bincount(bt.dofs.ravel(), loc.ravel(), minlength=n)
    return b


def mass_norms(mesh, element, U: np.ndarray, **params) -> np.ndarray | None:
    """(c,) uᵀ M u of every column of U (n, c) with the consistent mass (without assembling
    M where the family can); None if the family has no consistent mass."""
    el = resolve(mesh, element, None, **params)
    if isinstance(el, AssembledElement):
        return el.mass_norms(mesh, U)
    if "mass" not in el.operators:
        return None
    try:
        batches = _mass_batches(el, mesh)
    except ElementError:
        return None
    U = np.asarray(U).reshape(el.layout(mesh).n_dofs, -1)
    out = np.zeros(U.shape[1])
    for b in batches:  # Σ over the cells of u_cᵀ M_c u_c: no assembly
        u = U[b.dofs]
        out += np.einsum("mic,mij,mjc->c", u, b.blocks, u)
    return out


def energy_error(mesh, element, U: np.ndarray, exact_gradients: list[Callable], lmbda: float, mu: float,
                 keep: np.ndarray | None = None, **params) -> float | None:
    """∫ σ(e) : ε(e) for e = u − u_h (the squared energy norm of the elasticity error) by
    the element's gradient quadrature, or None when the family gives no basis gradients.

    Parameters
    ----------
    U : (n, d) displacement DoF values
    exact_gradients : d callables, (N, D) points -> (N, D) gradients of the components
    lmbda, mu : the Lamé parameters of the law used
    keep : optional boolean mask over the entities of the element's ``gradient_support``
        (cells or facets): the integral over their points only
    """
    el = resolve(mesh, element, None, **params)
    U = np.asarray(U).reshape(el.layout(mesh).n_dofs, -1)
    d = U.shape[1]
    total, found = 0.0, False
    for w, p, gh in _field_gradient_rules(mesh, el, U, keep):
        found = True
        m, q = w.shape
        pts = p.reshape(m * q, -1)
        # H[..., i, j] = ∂e_i/∂x_j
        H = np.stack([gh[..., i] - np.asarray(exact_gradients[i](pts)).reshape(m, q, -1)[..., :d] for i in range(d)],
                     axis=2)
        eps = 0.5 * (H + np.swapaxes(H, 2, 3))
        tr = np.trace(eps, axis1=2, axis2=3)
        total += float(np.einsum("mq,mq->", w, lmbda * tr**2 + 2 * mu * np.einsum("mqij,mqij->mq", eps, eps)))
    return total if found else None


def _field_gradient_rules(mesh, el, U, keep=None):
    """(weights (m, q), points (m, q, D), gradients (m, q, d, c)) of the fields U (n, c): the
    assembled gradient operator of the families that have one, else the element's rules;
    ``keep``: the entities whose points count (the others get weight 0)."""
    if isinstance(el, AssembledElement) and "gradient" in el.operators:
        op = el.global_gradient(mesh)
        if op.n_cols == U.shape[0]:
            g = np.stack([op.apply(U[:, i]) for i in range(U.shape[1])], axis=-1)  # (N, d, c)
            w = op.weights if keep is None else op.weights * keep[op.cells]
            yield w[None, :], op.points[None], g[None]
            return
    yield from el.field_gradients(mesh, U, keep)


def gradient_error(mesh, element, U: np.ndarray, exact_gradients: list[Callable], keep: np.ndarray | None = None,
                   **params) -> float | None:
    """Σ_components ∫ |∇u_h − ∇u|² by the element's quadrature (the squared H1 seminorm
    of the error), or None when the family gives no basis gradients.

    Parameters
    ----------
    U : (n, c) DoF values per component
    exact_gradients : c callables, (N, D) points -> (N, D) gradients (only the first d
        components are compared)
    keep : optional boolean mask over the entities of the element's ``gradient_support``
        (cells or facets): the integral over their points only (a rank's share)
    """
    el = resolve(mesh, element, None, **params)
    U = np.asarray(U).reshape(el.layout(mesh).n_dofs, -1)
    if isinstance(el, AssembledElement) and "gradient" in el.operators:
        op = el.global_gradient(mesh)
        if op.n_cols == U.shape[0]:
            w = op.weights if keep is None else op.weights * keep[op.cells]
            total = 0.0
            for i, grad in enumerate(exact_gradients):
                gh = op.apply(U[:, i])
                total += float(w @ ((gh - grad(op.points)[:, : op.dim]) ** 2).sum(axis=1))
            return total
    total, found = 0.0, False
    for w, p, gh in el.field_gradients(mesh, U, keep):
        found = True
        m, q = w.shape
        pts = p.reshape(m * q, -1)
        for i, grad in enumerate(exact_gradients):
            gx = np.asarray(grad(pts)).reshape(m, q, -1)
            total += float(np.einsum("mq,mqd->", w, (gh[..., i] - gx[..., : gh.shape[2]]) ** 2))
    if not found:
        return None
    return total
