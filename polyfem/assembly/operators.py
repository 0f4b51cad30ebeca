"""The global operators: an element's typed batches -> scipy CSR matrices (stiffness,
mass, gradient, elasticity) and load vectors.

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

from polyfem.assembly.material import MATERIAL_KEYS, lame_parameters
from polyfem.elements.base import AssembledElement, get_element
from polyfem.elements.batches import BlockBatch, BlockStream, DiagonalBatch
from polyfem.elements.forms import elasticity_form, mass_form, stiffness_form
from polyfem.errors import ElementError
from polyfem.memory import release_free_memory
from polyfem.sparse import GradientOperator, add_blocks, clique_csr, clique_pattern, gram_product, scatter
from polyfem.suggest import hint


def resolve(mesh, element="p1", operator: str | None = None, **params):
    """The element object for ``mesh`` (a name picks its class by the mesh kind), checked
    to provide ``operator``."""
    el = get_element(element, mesh, **params)
    el.check(mesh, operator)
    return el


def _refuse_non_finite(b, blocks) -> None:
    bad = ~np.isfinite(np.asarray(blocks).reshape(len(blocks), -1)).all(axis=1)
    if bad.any():
        c = int(np.asarray(b.cells)[np.flatnonzero(bad)[0]])
        raise ElementError(f"the matrix of cell {c} (the face of a polygon mesh) is not finite ({int(bad.sum())} "
                           "such cells): the cell is degenerate (remove it, or merge its near-coincident vertices)")


def assemble_blocks(mesh, batches, n) -> sp.csr_matrix:
    """The matrix of BlockBatch records: a :class:`BlockStream` is added batch by batch into
    its preallocated pattern (the blocks are never all in memory), a list goes through
    :func:`scatter_batches`."""
    if not isinstance(batches, BlockStream):
        return scatter_batches(mesh, batches, [b.blocks for b in batches], n)
    K = clique_csr(batches.dofs, n)
    for b in batches:
        _refuse_non_finite(b, b.blocks)
        add_blocks(K, b.dofs, b.blocks)
    release_free_memory()  # the blocks were computed on threads: their arenas keep the pages
    return K


def scatter_batches(mesh, batches, blocks_list, n) -> sp.csr_matrix:
    """scatter() of per-batch blocks; through the mesh's clique pattern of these DoF blocks
    once it exists. Non-finite cell blocks (a degenerate cell) are refused, naming the cell."""
    for b, blocks in zip(batches, blocks_list):
        _refuse_non_finite(b, blocks)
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

    Examples
    --------
    The unit square as one polygon: virtual refinement puts its point at the centroid and
    takes P1 on the four fan triangles.

    >>> import polyfem
    >>> square = polyfem.Mesh([[0, 0], [1, 0], [1, 1], [0, 1]], [[0, 1, 2, 3]])
    >>> K = polyfem.stiffness(square, "vr")
    >>> K.toarray()
    array([[ 0.75, -0.25, -0.25, -0.25],
           [-0.25,  0.75, -0.25, -0.25],
           [-0.25, -0.25,  0.75, -0.25],
           [-0.25, -0.25, -0.25,  0.75]])
    >>> float(abs(K @ [1, 1, 1, 1]).max())  # constants are in the kernel
    0.0
    """
    el = resolve(mesh, element, "stiffness", **params)
    if isinstance(el, AssembledElement):
        return el.global_stiffness(mesh)
    n = el.layout(mesh).n_dofs
    blocks = el.stiffness_batches(mesh)
    if blocks is not None:
        return assemble_blocks(mesh, blocks, n)
    grads = el.gradient_batches(mesh)
    if not grads:
        raise ElementError(f"element {el.name!r} gives neither stiffness blocks nor basis gradients")
    low_rank = sum(b.m * b.q * b.d * b.k for b in grads)
    if 2 * low_rank < sum(b.m * b.k * b.k for b in grads):
        pat = clique_pattern(mesh, [b.dofs for b in grads], n)
        if pat is not None:  # the dense blocks into cached slots beat the sparse product
            return pat.assemble([stiffness_form(b.weights, b.grad) for b in grads])
        return gram_product(grads, n)
    return scatter_batches(mesh, grads, [stiffness_form(b.weights, b.grad) for b in grads], n)


def mass_batches(el, mesh) -> list[BlockBatch]:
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

    Examples
    --------
    >>> import polyfem
    >>> square = polyfem.Mesh([[0, 0], [1, 0], [1, 1], [0, 1]], [[0, 1, 2, 3]])
    >>> polyfem.mass(square, "vr", lumped=True).diagonal()
    array([0.25, 0.25, 0.25, 0.25])
    >>> round(float(polyfem.mass(square, "vr").sum()), 12)  # the area
    1.0
    """
    el = resolve(mesh, element, "mass", **params)
    if isinstance(el, AssembledElement):
        return el.global_mass(mesh, lumped=lumped)
    n = el.layout(mesh).n_dofs
    if not lumped:
        return assemble_blocks(mesh, mass_batches(el, mesh), n)
    own = el.lumped_batches(mesh)
    if own is not None and any(isinstance(b, BlockBatch) for b in own):
        # a lumped mass that is not diagonal (lumped before a prolongation): blocks
        return scatter([b.dofs for b in own], [b.blocks if isinstance(b, BlockBatch) else
                                               b.diagonal[:, :, None] * np.eye(b.k) for b in own], n)
    diag = own if own is not None else [DiagonalBatch(b.dofs, b.cells, b.blocks.sum(axis=2))
                                        for b in mass_batches(el, mesh)]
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
    for b in mass_batches(el, mesh):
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
    refuse_non_element(element, params)
    refuse_surface(mesh, "elasticity is defined on planar and volume meshes, not on surfaces")
    lam, m_ = lame_parameters(E, nu, lmbda, mu, plane=plane, dim=mesh.dim)
    return _elasticity(mesh, resolve(mesh, element, "elasticity", **params), lam, m_)


def elasticity_by_cell(mesh, element, lmbda, mu, **params) -> sp.csr_matrix:
    """Linear-elasticity stiffness with a material per cell (regions of a tagged mesh).

    Parameters
    ----------
    mesh : Mesh (planar or volume)
    element : element name, spec or object
    lmbda, mu : (n_cells,) arrays
        The Lamé parameters of every cell (of the law used: see :func:`lame_parameters`).

    Returns
    -------
    (n·d, n·d) scipy.sparse.csr_matrix, DoFs interleaved as :func:`elasticity`.
    """
    refuse_surface(mesh, "elasticity is defined on planar and volume meshes, not on surfaces")
    lam, m_ = (np.asarray(v, dtype=float) for v in (lmbda, mu))
    if lam.shape != (mesh.n_cells,) or m_.shape != (mesh.n_cells,):
        raise ElementError(f"elasticity_by_cell: lmbda and mu need one value per cell ({mesh.n_cells}), got "
                           f"{lam.shape} and {m_.shape}")
    return _elasticity(mesh, resolve(mesh, element, "elasticity", **params), lam, m_)


def _elasticity(mesh, el, lam, m_) -> sp.csr_matrix:
    """The elasticity of a resolved element; λ, μ numbers or per-cell arrays."""
    if isinstance(el, AssembledElement):
        return el.global_elasticity(mesh, lam, m_)
    batches, n = el.gradient_batches(mesh), el.layout(mesh).n_dofs
    if not batches:
        raise ElementError(f"element {el.name!r} gives no basis gradients")
    d = mesh.dim
    dofs = [(b.dofs[:, :, None] * d + np.arange(d)).reshape(b.m, -1) for b in batches]
    def at(v, b):
        return v[b.cells] if np.ndim(v) else v

    return scatter(dofs, [elasticity_form(b.weights, b.grad, at(lam, b), at(m_, b)) for b in batches], n * d)


def refuse_surface(mesh, message: str) -> None:
    """Elasticity and point location are defined for planar and volume meshes only."""
    if mesh.kind == "surface":
        raise ElementError(message)


def refuse_non_element(element, params) -> None:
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


def dof_positions(mesh, element="p1", **params) -> np.ndarray:
    """(n, D) the nodal point of every DoF (mesh vertices for linear elements)."""
    return get_element(element, mesh, **params).layout(mesh).positions


def load_vector(mesh, element, f: Callable[[np.ndarray], np.ndarray], cells=None, **params) -> np.ndarray:
    """b_i = ∫ f φ_i by the element's value quadrature.

    Parameters
    ----------
    f : callable
        (N, D) points -> (N,) values.
    cells : (n_cells,) bool array, optional
        Integrate over these cells only (a region of a tagged mesh).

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
        w = bt.weights if cells is None else bt.weights * np.asarray(cells)[bt.cells][:, None]
        loc = np.einsum("mr,mr,mrk->mk", w, fv, bt.values)
        b += np.bincount(bt.dofs.ravel(), loc.ravel(), minlength=n)
    return b
