"""Quadratic Lagrange shape functions on simplices in barycentric coordinates (P2 and
the quadratic traces of its facets). Pure array code."""

from __future__ import annotations

import numpy as np

# local edges (corner pairs) in the local DoF order after the corners (scikit-fem's order)
TRI_EDGES = ((0, 1), (1, 2), (0, 2))
TET_EDGES = ((0, 1), (1, 2), (0, 2), (0, 3), (1, 3), (2, 3))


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
