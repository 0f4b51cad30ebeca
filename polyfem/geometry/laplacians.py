"""Laplacians as operators L (L u ≈ Δu, rows summing to zero): the uniform ("umbrella")
and the mean value weights, which are not symmetric and have no weak form, and L = −M⁻¹K
of every element.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from polyfem.assembly import mass, stiffness
from polyfem.elements import get_element
from polyfem.elements.graph import adjacency
from polyfem.elements.polygon import corner_angles
from polyfem.errors import ElementError
from polyfem.solvers import factorized

OPERATOR_NAMES = ("uniform", "mean_value")  # besides the elements (p1 alias: cotan)


def _with_diagonal(W: sp.csr_matrix) -> sp.csr_matrix:
    """W − diag(W·1): the rows of a weight matrix as an operator that kills constants."""
    return (W - sp.diags(np.asarray(W.sum(axis=1)).ravel())).tocsr()


def uniform_laplacian(mesh) -> sp.csr_matrix:
    """The umbrella operator (L u)_i = (1/d_i) Σ_{j ~ i} (u_j − u_i) over the mesh edges
    (Taubin 1995): the random-walk graph Laplacian.

    Returns
    -------
    (n, n) CSR, not symmetric on irregular meshes; rows sum to zero. A vertex without edges
    is refused.
    """
    A = adjacency(mesh)
    d = np.asarray(A.sum(axis=1)).ravel()
    if (d == 0).any():
        raise ElementError(f"uniform Laplacian: vertex {np.flatnonzero(d == 0)[0]} has no edge (drop unused vertices)")
    return _with_diagonal(sp.diags(1.0 / d) @ A)


def mean_value_laplacian(mesh) -> sp.csr_matrix:
    """Mean value weights (Floater 2003, *Mean value coordinates*, Eq. (3.1)):
    w_ij = (tan(δ_ij / 2) + tan(γ_ij / 2)) / ‖x_j − x_i‖, with δ_ij and γ_ij the angles at
    x_i between the edge ij and the neighbouring edges of the two faces along it; the
    weights of a row are normalized to sum to one, (L u)_i = Σ_j λ_ij (u_j − u_i).

    On polygon faces the angle at x_i is the face's corner angle between edge ij and the
    face's other edge at i. The weights are positive (corner angles below π) and reproduce
    linear functions at interior vertices of planar meshes (they are barycentric
    coordinates), but they are not symmetric: an operator, not an element.

    Returns
    -------
    (n, n) CSR; rows sum to zero.
    """
    a, b, prev, angle = corner_angles(mesh)
    X = mesh.points
    lu, lv = np.linalg.norm(X[b] - X[a], axis=1), np.linalg.norm(X[prev] - X[a], axis=1)
    half = np.tan(0.5 * angle)  # tan of half the corner angle at a
    # the corner at a lies along the edges (a, b) and (a, prev): one half-angle to each
    n = mesh.n_vertices
    rows = np.r_[a, a]
    cols = np.r_[b, prev]
    vals = np.r_[half / lu, half / lv]
    W = sp.coo_matrix((vals, (rows, cols)), shape=(n, n)).tocsr()
    s = np.asarray(W.sum(axis=1)).ravel()
    if (s == 0).any():
        raise ElementError(f"mean value Laplacian: vertex {np.flatnonzero(s == 0)[0]} has no face (drop unused vertices)")
    return _with_diagonal(sp.diags(1.0 / s) @ W)


def vertex_element(mesh, element, what: str, **params):
    """The element ``element`` (``"cotan"`` is p1) on ``mesh``, refused unless its DoFs are
    the mesh vertices (a refined ``idt`` has more): ``what`` names the caller."""
    el = get_element("p1" if element == "cotan" else element, mesh, **params)
    n = el.layout(mesh).n_dofs
    if n != mesh.n_vertices:
        raise ElementError(f"{what}: element {el.name!r} has {n - mesh.n_vertices} DoFs besides the mesh vertices "
                           f"(idt with refine: true); this needs an operator on the vertices: refine: false (heat "
                           f"geodesics and the Poisson and eigen problems take the refined one)")
    return el


def laplacian(mesh, element="p1", lumped: bool = True, **params) -> sp.csr_matrix:
    """The Laplacian L (L u ≈ Δu) of ``element``: ``"uniform"``, ``"mean_value"`` or any
    polyfem element (``"cotan"`` is ``p1``), then L = −M⁻¹K with its lumped mass (the
    diagonal M⁻¹ of a non-diagonal lumped mass, as diamond's, is refused: use the
    stiffness and mass).

    Returns
    -------
    (n, n) CSR.
    """
    if element == "uniform":
        return uniform_laplacian(mesh)
    if element == "mean_value":
        return mean_value_laplacian(mesh)
    el = vertex_element(mesh, element, "laplacian", **params)
    K = stiffness(mesh, el)
    M = mass(mesh, el, lumped=lumped)
    if abs(M - sp.diags(M.diagonal())).max() > 0:
        raise ElementError(f"element {el.name!r}: its lumped mass is not diagonal, so M⁻¹K is dense; use "
                           "polyfem.stiffness and polyfem.mass")
    d = M.diagonal()
    if (d <= 0).any():
        raise ElementError(f"element {el.name!r}: vertex {np.flatnonzero(d <= 0)[0]} has no mass (drop unused vertices)")
    return (-sp.diags(1.0 / d) @ K).tocsr()


def weak_pair(mesh, element="p1", what: str = "weak_pair", **params):
    """(K, solve_mass) of an element: its stiffness and a function b -> M⁻¹ b with its
    lumped mass (diagonal), or its consistent mass (factorized) where the lumped one is not
    diagonal. ``"cotan"`` is ``p1``."""
    el = vertex_element(mesh, element, what, **params)
    K = stiffness(mesh, el)
    M = mass(mesh, el, lumped=True)
    d = M.diagonal()
    if abs(M - sp.diags(d)).max() == 0 and (d > 0).all():
        inv = 1.0 / d
        return K, (lambda b: inv[:, None] * b if np.ndim(b) == 2 else inv * b)
    return K, factorized(mass(mesh, el))
