"""Linear Lagrange elements: P1 triangles (planar and on surfaces) and P1 tetrahedra.

On triangles the stiffness is the cotan Laplacian (Pinkall & Polthier 1993; MacNeal
1949): K_ij = -(cot α_ij + cot β_ij)/2 for an edge ij. All operators come from the
constant barycentric gradients; mass blocks are the exact |T|/12 (1 + δ_ij) in 2D and
|T|/20 (1 + δ_ij) in 3D, the lumped mass |T|/(d+1) per corner.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from polyfem.elements.base import Element, register
from polyfem.elements.batches import (
    BlockBatch,
    DiagonalBatch,
    GradientBatch,
    ValueBatch,
)
from polyfem.elements.quadrature import TET_DEGREE2_BARY, TRI_MIDPOINTS_BARY
from polyfem.elements.sampling import SampleSimplices
from polyfem.elements.simplex import (
    mesh_tetrahedra,
    mesh_triangles,
    tet_gradients,
    triangle_gradients,
)


class _Simplices:
    """Gradients (m, d, k) and sizes (m,) of simplices x (m, k, D), with their DoFs."""

    def __init__(self, x: np.ndarray, dofs: np.ndarray, cells: np.ndarray):
        self.x, self.dofs, self.cells = x, dofs, cells
        self.k = x.shape[1]
        if self.k == 3:
            self.grad, self.size = triangle_gradients(x)
            self.bary, self.mdiv = TRI_MIDPOINTS_BARY, 12.0
        else:
            self.grad, self.size = tet_gradients(x)
            self.bary, self.mdiv = TET_DEGREE2_BARY, 20.0


class _P1(Element):
    """Shared hooks of the P1 classes (subclasses give :meth:`simplices`)."""

    name = "p1"

    summary = "linear triangles (cotan) and tetrahedra"
    paper = "Courant 1943; cotan formula: Pinkall & Polthier 1993"

    def simplices(self, mesh) -> _Simplices:  # pragma: no cover - abstract
        raise NotImplementedError

    def _s(self, mesh) -> _Simplices:
        return self._memo(mesh, "simplices", self.simplices)

    def local_gradients(self, mesh):
        s = self._s(mesh)
        return [GradientBatch(s.dofs, s.cells, grad=s.grad[:, None], weights=s.size[:, None],
                              points=s.x.mean(axis=1)[:, None, :])]

    def local_values(self, mesh):
        s = self._s(mesh)
        m, r = len(s.x), len(s.bary)
        return [ValueBatch(s.dofs, s.cells, values=np.broadcast_to(s.bary, (m, r, s.k)),
                           weights=np.repeat(s.size[:, None] / r, r, axis=1),
                           points=np.einsum("rk,mkd->mrd", s.bary, s.x),
                           grad=np.broadcast_to(s.grad[:, None], (m, r) + s.grad.shape[1:]))]

    def local_stiffness(self, mesh):
        s = self._s(mesh)
        return [BlockBatch(s.dofs, s.cells, s.size[:, None, None] * np.einsum("mdi,mdj->mij", s.grad, s.grad))]

    def local_mass(self, mesh):
        s = self._s(mesh)
        return [BlockBatch(s.dofs, s.cells, s.size[:, None, None] * ((np.ones((s.k, s.k)) + np.eye(s.k)) / s.mdiv))]

    def local_lumped_mass(self, mesh):
        s = self._s(mesh)
        return [DiagonalBatch(s.dofs, s.cells, np.repeat(s.size[:, None] / s.k, s.k, axis=1))]

    def sample_simplices(self, mesh):
        """The triangles or tetrahedra themselves (the DoFs are the vertices)."""
        s = self._s(mesh)
        n = mesh.n_vertices
        return SampleSimplices(mesh.points, s.dofs, 1, sp.identity(n, format="csr"), cells=s.cells)


@register
class P1Triangles(_P1):
    """Linear triangles (vertex DoFs) on planar and surface meshes; all operators."""

    kinds = ("planar", "surface")

    def simplices(self, mesh):
        rows, tri = mesh_triangles(mesh, "p1", "Use a polygon element or triangulate the mesh.")
        return _Simplices(np.take(mesh.points, tri, axis=0), tri, rows)


@register
class P1Tetrahedra(_P1):
    """Linear tetrahedra (vertex DoFs); all operators."""

    kinds = ("volume",)

    def simplices(self, mesh):
        tets = mesh_tetrahedra(mesh, "p1", "Use a polyhedral element or tetrahedralize the mesh.")
        return _Simplices(np.take(mesh.points, tets, axis=0), tets, np.arange(len(tets)))
