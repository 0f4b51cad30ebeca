"""Quadratic Lagrange elements: P2 triangles (planar and on surfaces) and P2 tetrahedra.

DoFs at the vertices and the edge midpoints (global numbering: the mesh vertices, then
the mesh edges). With barycentric coordinates λ, the basis is λ_i(2λ_i − 1) at vertex i
and 4 λ_i λ_j at the midpoint of edge (i, j); its gradients are (4λ_i − 1)∇λ_i and
4(λ_i∇λ_j + λ_j∇λ_i). Stiffness and elasticity are integrated exactly by a degree-2 rule
(the gradients are linear), mass and loads by a degree-4 (triangles) or degree-5
(tetrahedra) rule, exact for the mass.

Row-sum lumping is meaningless for P2 (the vertex rows of the mass sum to 0), so the
lumped mass is the HRZ diagonal (Hinton, Rock & Zienkiewicz 1976): the diagonal of the
consistent mass scaled so that every cell keeps its area or volume.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from polyfem.elements.base import DofLayout, Element, register
from polyfem.elements.batches import DiagonalBatch, GradientBatch, ValueBatch
from polyfem.elements.facets import quadratic_facet_batches
from polyfem.elements.quadrature import (TET_DEGREE2_BARY, TET_GAUSS14_BARY, TET_GAUSS14_W, TRI_GAUSS6_BARY, TRI_GAUSS6_W,
                                         TRI_MIDPOINTS_BARY)
from polyfem.elements.forms import hrz_diagonal, mass_form
from polyfem.elements.lagrange import TET_EDGES, TRI_EDGES, p2_gradients, p2_values
from polyfem.elements.simplex import mesh_tetrahedra, mesh_triangles, tet_gradients, triangle_gradients

class _Simplices:
    """Corners x (m, c, D), P2 DoFs (m, c + edges), barycentric gradients (m, d, c), sizes (m,)."""

    def __init__(self, mesh, x, corners, cells, edges):
        self.x, self.cells, self.edges = x, cells, edges
        self.c = x.shape[1]
        i, j = np.array(edges).T
        eid = mesh.edge_index(corners[:, i], corners[:, j])
        self.dofs = np.concatenate([corners, mesh.n_vertices + eid], axis=1)
        if self.c == 3:
            self.grad, self.size = triangle_gradients(x)
            self.stiff_rule, (self.mass_rule, self.mass_w) = TRI_MIDPOINTS_BARY, (TRI_GAUSS6_BARY, TRI_GAUSS6_W)
        else:
            self.grad, self.size = tet_gradients(x)
            self.stiff_rule, (self.mass_rule, self.mass_w) = TET_DEGREE2_BARY, (TET_GAUSS14_BARY, TET_GAUSS14_W)


class _P2(Element):
    """Shared hooks of the P2 classes (subclasses give :meth:`simplices`)."""

    name = "p2"

    summary = "quadratic triangles and tetrahedra (vertex and edge DoFs)"
    lumped_loads = False
    degree = 2
    paper = "Lagrange P2 (e.g. Zienkiewicz & Taylor, The Finite Element Method, Vol. 1, Ch. 8)"

    def simplices(self, mesh) -> _Simplices:  # pragma: no cover - abstract
        raise NotImplementedError

    def _s(self, mesh) -> _Simplices:
        return self._memo(mesh, "simplices", self.simplices)

    def dof_layout(self, mesh) -> DofLayout:
        return DofLayout.vertices_and_edges(mesh)

    def pressure_pair(self):
        """Taylor–Hood P2–P1."""
        return self.linear_pair()

    def linear_pair(self):
        return "p1", {}

    def local_gradients(self, mesh):
        s = self._s(mesh)
        r = len(s.stiff_rule)
        return [GradientBatch(s.dofs, s.cells, grad=p2_gradients(s.stiff_rule, s.grad, s.edges),
                              weights=np.repeat(s.size[:, None] / r, r, axis=1),
                              points=np.einsum("rc,mcd->mrd", s.stiff_rule, s.x))]

    def local_values(self, mesh):
        s = self._s(mesh)
        m = len(s.x)
        vals = p2_values(s.mass_rule, s.edges)
        return [ValueBatch(s.dofs, s.cells, values=np.broadcast_to(vals, (m,) + vals.shape),
                           weights=s.size[:, None] * s.mass_w[None, :],
                           points=np.einsum("rc,mcd->mrd", s.mass_rule, s.x),
                           grad=p2_gradients(s.mass_rule, s.grad, s.edges))]

    def local_lumped_mass(self, mesh):
        """The HRZ diagonal: row sums of the P2 mass vanish at the vertices, so row lumping is
        not used."""
        return [DiagonalBatch(b.dofs, b.cells, hrz_diagonal(mass_form(b.weights, b.values)))
                for b in self.value_batches(mesh)]

    def local_mass(self, mesh):
        return None  # Σ_r w_r φi φj of the values (exact)

    def local_facets(self, mesh):
        return quadratic_facet_batches(mesh, self.layout(mesh))

    def plot_simplex_cells(self, mesh):
        return self._s(mesh).cells

    def plot_simplices(self, mesh):
        s = self._s(mesh)
        layout = self.layout(mesh)
        # VTK's quadratic triangle and tetrahedron order corners, then the edges (0,1), (1,2),
        # (0,2) [, (0,3), (1,3), (2,3)]: the local order here
        return (layout.positions, "triangle6" if s.c == 3 else "tetra10", s.dofs,
                sp.identity(layout.n_dofs, format="csr"))


@register
class P2Triangles(_P2):
    """Quadratic triangles (vertex and edge-midpoint DoFs) on planar and surface meshes."""

    kinds = ("planar", "surface")

    def simplices(self, mesh):
        rows, tri = mesh_triangles(mesh, "p2", "Use vr with order: 2 on polygons, or triangulate the mesh.")
        return _Simplices(mesh, np.take(mesh.points, tri, axis=0), tri, rows, TRI_EDGES)


@register
class P2Tetrahedra(_P2):
    """Quadratic tetrahedra (vertex and edge-midpoint DoFs)."""

    kinds = ("volume",)

    def simplices(self, mesh):
        tets = mesh_tetrahedra(mesh, "p2", "Tetrahedralize the mesh (mesh.tetrahedralize) or use a polyhedral element.")
        return _Simplices(mesh, np.take(mesh.points, tets, axis=0), tets, np.arange(len(tets)), TET_EDGES)
