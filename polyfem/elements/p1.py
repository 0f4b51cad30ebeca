"""Linear Lagrange elements: P1 triangles (planar and on surfaces) and P1 tetrahedra.

On triangles the stiffness is the cotan Laplacian (Pinkall & Polthier 1993; MacNeal
1949): K_ij = -(cot α_ij + cot β_ij)/2 for an edge ij. All operators come from the
constant barycentric gradients; mass blocks are the exact |T|/12 (1 + δ_ij) in 2D and
|T|/20 (1 + δ_ij) in 3D.
"""

from __future__ import annotations

import numpy as np

from polyfem.elements.base import Batch, Element, register
from polyfem.errors import ElementError

# degree-2 quadrature in barycentric coordinates
_TRI_BARY = np.array([[0.5, 0.5, 0.0], [0.0, 0.5, 0.5], [0.5, 0.0, 0.5]])
_A, _B = 0.5854101966249685, 0.1381966011250105
_TET_BARY = np.full((4, 4), _B) + np.eye(4) * (_A - _B)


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
    """Barycentric gradients of tetrahedra ``x`` (m, 4, 3): returns (m, 3, 4) and volumes (m,)."""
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


def simplex_batch(x: np.ndarray, dofs: np.ndarray, cells: np.ndarray) -> Batch:
    """A P1 batch for simplices ``x`` (m, d+1, D) with global ``dofs`` (m, d+1)."""
    k = x.shape[1]
    if k == 3:
        grad, size = triangle_gradients(x)
        bary, mdiv = _TRI_BARY, 12.0
    else:
        grad, size = tet_gradients(x)
        bary, mdiv = _TET_BARY, 20.0
    r = len(bary)
    mass_ref = (np.ones((k, k)) + np.eye(k)) / mdiv
    return Batch(
        dofs=dofs,
        cells=cells,
        weights=size[:, None],
        points=x.mean(axis=1)[:, None, :],
        grad=grad[:, None, :, :],
        vweights=np.repeat(size[:, None] / r, r, axis=1),
        vpoints=np.einsum("rk,mkd->mrd", bary, x),
        values=np.broadcast_to(bary, (len(x), r, k)),
        vgrad=np.broadcast_to(grad[:, None, :, :], (len(x), r) + grad.shape[1:]),
        stiffness=size[:, None, None] * np.einsum("mdi,mdj->mij", grad, grad),
        mass=size[:, None, None] * mass_ref,
        lumped=np.repeat(size[:, None] / k, k, axis=1),
    )


@register
class P1(Element):
    """Linear triangles and tetrahedra (vertex DoFs); all operators."""

    name = "p1"
    paper = "Courant 1943; cotan formula: Pinkall & Polthier 1993"

    def local(self, mesh) -> list[Batch]:
        if mesh.kind == "volume":
            tets = mesh.tets
            if tets is None:
                bad = np.flatnonzero(mesh.cell_types != "tetra")[0]
                raise ElementError(
                    f"element 'p1' needs a tetrahedral mesh; cell {bad} is a {mesh.cell_types[bad]} "
                    f"({mesh.cells.lengths[bad]} faces). Use a polyhedral element or tetrahedralize the mesh."
                )
            return [simplex_batch(np.take(mesh.points, tets, axis=0), tets, np.arange(len(tets)))]
        deg = mesh.faces.lengths
        if np.any(deg != 3):
            bad = int(np.flatnonzero(deg != 3)[0])
            raise ElementError(
                f"element 'p1' needs a triangle mesh; face {bad} has {deg[bad]} vertices. "
                "Use a polygon element or triangulate the mesh."
            )
        rows, tri = mesh.faces.groups()[3]  # the group block: assembly can use the mesh's clique pattern
        return [simplex_batch(np.take(mesh.points, tri, axis=0), tri, rows)]
