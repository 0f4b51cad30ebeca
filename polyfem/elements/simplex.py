"""Barycentric gradients of triangles (in their own plane, so surface triangles work) and
tetrahedra: the geometry of P1 and of every family refined into simplices."""

from __future__ import annotations

import numpy as np

from polyfem.errors import ElementError


def triangle_gradients(x: np.ndarray):
    """Barycentric gradients of triangles.

    Parameters
    ----------
    x : (m, 3, D) corner coordinates, D = 2 or 3.

    Returns
    -------
    grad : (m, D, 3) gradient of each barycentric coordinate (in the triangle's plane)
    area : (m,) triangle areas
    """
    e1 = x[:, 1] - x[:, 0]
    e2 = x[:, 2] - x[:, 0]
    a = np.einsum("md,md->m", e1, e1)
    b = np.einsum("md,md->m", e1, e2)
    c = np.einsum("md,md->m", e2, e2)
    det = a * c - b * b
    g1 = (c[:, None] * e1 - b[:, None] * e2) / det[:, None]
    g2 = (a[:, None] * e2 - b[:, None] * e1) / det[:, None]
    grad = np.stack([-(g1 + g2), g1, g2], axis=2)
    return grad, 0.5 * np.sqrt(det)


def tet_gradients(x: np.ndarray):
    """Barycentric gradients of tetrahedra.

    Parameters
    ----------
    x : (m, 4, 3) corner coordinates

    Returns
    -------
    grad : (m, 3, 4); volume : (m,) unsigned volumes
    """
    e1 = x[:, 1] - x[:, 0]
    e2 = x[:, 2] - x[:, 0]
    e3 = x[:, 3] - x[:, 0]
    c23 = np.cross(e2, e3)
    det = np.einsum("md,md->m", e1, c23)
    g1 = c23 / det[:, None]
    g2 = np.cross(e3, e1) / det[:, None]
    g3 = np.cross(e1, e2) / det[:, None]
    grad = np.stack([-(g1 + g2 + g3), g1, g2, g3], axis=2)
    return grad, np.abs(det) / 6.0


def mesh_triangles(mesh, element: str, advice: str):
    """(rows, (m, 3) vertex indices) of a triangle mesh's face group, or an ElementError
    naming the first face that is not a triangle and ``advice``."""
    deg = mesh.faces.lengths
    if np.any(deg != 3):
        bad = int(np.flatnonzero(deg != 3)[0])
        raise ElementError(f"element {element!r} needs a triangle mesh; face {bad} has {deg[bad]} vertices. {advice}")
    return mesh.faces.groups()[3]  # the group block: assembly can use the mesh's clique pattern


def mesh_tetrahedra(mesh, element: str, advice: str) -> np.ndarray:
    """(m, 4) positively oriented tetrahedra of a tetrahedral mesh, or an ElementError naming
    the first other cell and ``advice``."""
    tets = mesh.tets
    if tets is None:
        bad = int(np.flatnonzero(mesh.cell_types != "tetra")[0])
        raise ElementError(f"element {element!r} needs a tetrahedral mesh; cell {bad} is a {mesh.cell_types[bad]} "
                           f"({mesh.cells.lengths[bad]} faces). {advice}")
    return tets
