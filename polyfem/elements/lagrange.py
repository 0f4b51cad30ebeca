"""Quadratic Lagrange shape functions on simplices in barycentric coordinates (P2 and
the quadratic traces of its facets). Pure array code."""

from __future__ import annotations

import numpy as np

# local edges (corner pairs) in the local DoF order after the corners (scikit-fem's order)
TRI_EDGES = ((0, 1), (1, 2), (0, 2))
TET_EDGES = ((0, 1), (1, 2), (0, 2), (0, 3), (1, 3), (2, 3))
# VTK's node order of VTK_QUADRATIC_TRIANGLE and VTK_QUADRATIC_TETRA after the corners (the
# P2 sample simplices, written as such): the triangle's third edge runs (2, 0)
VTK_TRI6_EDGES = ((0, 1), (1, 2), (2, 0))
VTK_TET10_EDGES = TET_EDGES


def p2_values(bary: np.ndarray, edges) -> np.ndarray:
    """P2 basis values at barycentric points.

    Parameters
    ----------
    bary : (r, c) barycentric coordinates (c = 3 triangle, 4 tetrahedron)
    edges : the local edges (pairs of corners)

    Returns
    -------
    (r, c + len(edges)): corners first, then the edges in the given order
    """
    i, j = np.array(edges).T
    return np.concatenate([bary * (2 * bary - 1), 4 * bary[:, i] * bary[:, j]], axis=1)


def p2_gradients(bary: np.ndarray, G: np.ndarray, edges) -> np.ndarray:
    """P2 basis gradients at barycentric points.

    Parameters
    ----------
    bary : (r, c) barycentric coordinates, the same for every simplex, or (m, r, c) per simplex
    G : (m, d, c) gradients of the barycentric coordinates of m simplices

    Returns
    -------
    (m, r, d, c + len(edges))
    """
    i, j = np.array(edges).T
    b = bary if bary.ndim == 3 else bary[None]
    corner = G[:, None, :, :] * (4 * b - 1)[:, :, None, :]
    edge = 4 * (b[:, :, None, i] * G[:, None, :, j] + b[:, :, None, j] * G[:, None, :, i])
    return np.concatenate([corner, edge], axis=3)


def p2_gradient_coefficients(bary: np.ndarray, edges) -> np.ndarray:
    """The P2 basis gradients as combinations of the barycentric gradients:
    ∇φ_j(b_r) = Σ_c C[r, j, c] ∇λ_c.

    Parameters
    ----------
    bary : (r, c) barycentric coordinates; edges : the local edges

    Returns
    -------
    C : (r, c + len(edges), c), basis functions in the order of :func:`p2_values`
    """
    r, c = bary.shape
    i, j = np.array(edges).T
    e = c + np.arange(len(edges))
    C = np.zeros((r, c + len(edges), c))
    C[:, np.arange(c), np.arange(c)] = 4 * bary - 1  # ∇(λ(2λ − 1)) = (4λ − 1) ∇λ
    C[:, e, j] = 4 * bary[:, i]  # ∇(4 λ_i λ_j) = 4 (λ_i ∇λ_j + λ_j ∇λ_i)
    C[:, e, i] = 4 * bary[:, j]
    return C


def p2_stiffness_tensor(bary: np.ndarray, weights: np.ndarray, edges) -> np.ndarray:
    """The P2 stiffness of a simplex as a linear map of the Gram matrix S = Gᵀ G of its
    barycentric gradients: K = |T| · (S.reshape(-1) @ R).reshape(n, n), exact for a rule of
    degree 2 (weights summing to 1).

    Returns
    -------
    R : (c², n²) with n = c + len(edges)
    """
    C = p2_gradient_coefficients(bary, edges)
    c, n = C.shape[2], C.shape[1]
    return np.einsum("q,qic,qjd->cdij", weights, C, C).reshape(c * c, n * n)
