"""Quadratic virtual refinement of polygons: Bunge, Herholz, Sorkine-Hornung, Botsch &
Kazhdan 2022, "Variational quadratic shape functions for polygons and polyhedra", ACM TOG
41(4).

Coarse DoFs: the polygon's corners and edge midpoints. The polygon is refined into the fan
of triangles (x_i, x_{i+1}, c) about its virtual vertex c (``virtual_vertex`` as for linear
``vr``: the squared-area minimizer by default); the fine space is P2 on the fan, whose
fine-only nodes are c and the midpoints of the spokes (x_i, c). Every coarse basis function
is its coarse P2 hat plus the combination of fine-only hats that minimizes the squared
jump of the gradient across the spokes, Σ_spokes ∫ |∇φ⁺ − ∇φ⁻|² ds (Sec. 4 of the paper;
for continuous P2 functions only the normal derivatives jump, and each triangle's
normal derivative is taken in its own plane, so non-planar polygons work). Where the
jump energy leaves freedom (its kernel on the fine-only nodes), the member with the least
Dirichlet energy on the cell is taken, as the authors' code does. On planar polygons the
constants and the quadratics have no jumps, so partition of unity and quadratic precision
hold without constraints. K = Pᵀ K_fan P, M = Pᵀ M_fan P with the fan's exact P2
quadrature; on triangles this is P2.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from polyfem.elements.base import DofLayout, Element, register
from polyfem.elements.batches import BlockBatch, DiagonalBatch, GradientBatch, ValueBatch
from polyfem.elements.facets import quadratic_facet_batches
from polyfem.elements.forms import hrz_diagonal
from polyfem.elements.lagrange import TRI_EDGES, p2_gradients, p2_values
from polyfem.elements.params import Param
from polyfem.elements.quadratic_refinement import (LINEAR_PRECISION, QuadraticFan, constrained_polygons, fan_nodes,
                                                   quadratic_prolongation, restricted)
from polyfem.elements.quadrature import TRI_GAUSS6_BARY, TRI_GAUSS6_W, TRI_MIDPOINTS_BARY
from polyfem.elements.virtual_vertex import mesh_virtual_weights, virtual_vertex_param

@dataclass
class PolygonChunk:
    """The polygons of one degree k: their face ``rows`` (m,), coarse ``dofs`` (m, 2k: the
    corners, then the edges) and the prolongation and fan data ``fan``."""

    rows: np.ndarray
    dofs: np.ndarray
    fan: QuadraticFan


@register
class QuadraticVirtualRefinementPolygon(Element):
    """Quadratic virtual refinement of polygons (``vr`` with ``order: 2``), planar and on
    surfaces: vertex and edge-midpoint DoFs; all operators."""

    name = "vr"

    summary = "quadratic virtual refinement (vertex and edge DoFs; volumes: a DoF on every non-planar face)"
    kinds = ("planar", "surface")
    parameters = {
        "virtual_vertex": virtual_vertex_param(),
        "order": Param(int, 2, "polynomial order: 1 (linear) | 2 (quadratic)", choices=(2,)),
        "linear_precision": Param(str, "never", "hard partition-of-unity and linear-precision constraints: "
                                  "never (the authors' default) | auto (on non-planar polygons) | always",
                                  choices=LINEAR_PRECISION),
    }
    selects = {"order": 2}
    lumped_loads = False
    degree = 2
    paper = ("Bunge, Herholz, Sorkine-Hornung, Botsch & Kazhdan 2022, Variational quadratic shape functions "
             "for polygons and polyhedra")

    def dof_layout(self, mesh) -> DofLayout:
        return DofLayout.vertices_and_edges(mesh)

    def pressure_pair(self):
        """vr order 2 – vr order 1 on the same virtual points (:mod:`polyfem.mixed`)."""
        return self.linear_pair()

    def linear_pair(self):
        return "vr", {"order": 1, "virtual_vertex": self.params["virtual_vertex"]}

    def _cells(self, mesh) -> list[PolygonChunk]:
        """Per face degree a :class:`PolygonChunk`."""
        def build(mesh):
            f = mesh.faces
            weights = mesh_virtual_weights(mesh, self.params["virtual_vertex"])
            out = []
            for k, (rows, block) in f.groups().items():
                x = np.take(mesh.points, block, axis=0)
                edges = mesh.face_edges[f.offsets[rows][:, None] + np.arange(k)]
                dofs = np.concatenate([block, mesh.n_vertices + edges], axis=1)
                fan = quadratic_prolongation(x, weights[k], constrained_polygons(x, self.params["linear_precision"]))
                out.append(PolygonChunk(rows, dofs, fan))
            return out

        return self._memo(mesh, "prolongation", build)

    def _rule(self, mesh, bary, weights, with_values):
        out = []
        for ch in self._cells(mesh):
            rows, dofs, P, tri, G, area = ch.rows, ch.dofs, ch.fan.P, ch.fan.tri, ch.fan.G, ch.fan.area
            m, k = area.shape
            D, r, C = tri.shape[-1], len(bary), P.shape[2]
            Pt = P[:, fan_nodes(k).ravel(), :].reshape(m, k, 6, C)  # each triangle's rows of P
            g = p2_gradients(bary, G.reshape(m * k, D, 3), TRI_EDGES).reshape(m, k, r * D, 6)
            grad = np.matmul(g, Pt).reshape(m, k, r, D, C).reshape(m, k * r, D, C)
            w = (area[:, :, None] * weights[None, None, :]).reshape(m, k * r)
            pts = np.einsum("qc,mtcd->mtqd", bary, tri).reshape(m, k * r, D)
            if with_values:
                vals = np.matmul(p2_values(bary, TRI_EDGES)[None, None], Pt).reshape(m, k * r, C)
                out.append(ValueBatch(dofs, rows, values=vals, weights=w, points=pts, grad=grad))
            else:
                out.append(GradientBatch(dofs, rows, grad=grad, weights=w, points=pts))
        return out

    def local_gradients(self, mesh):
        # the P2 gradients are linear: the midpoint rule of every fan triangle is exact
        return self._rule(mesh, TRI_MIDPOINTS_BARY, np.full(3, 1 / 3), with_values=False)

    def local_values(self, mesh):
        return self._rule(mesh, TRI_GAUSS6_BARY, TRI_GAUSS6_W, with_values=True)

    def local_stiffness(self, mesh):
        return [BlockBatch(ch.dofs, ch.rows, restricted(ch.fan.P, ch.fan.K)) for ch in self._cells(mesh)]

    def local_mass(self, mesh):
        return [BlockBatch(ch.dofs, ch.rows, restricted(ch.fan.P, ch.fan.M)) for ch in self._cells(mesh)]

    def local_lumped_mass(self, mesh):
        """The HRZ diagonal (diag(M_f) scaled to the polygon's area): row sums of a
        quadratic mass are not a usable lumping."""
        return [DiagonalBatch(b.dofs, b.cells, hrz_diagonal(b.blocks)) for b in self.mass_batches(mesh)]

    def local_facets(self, mesh):
        return quadratic_facet_batches(mesh, self.layout(mesh))

    def plot_simplex_cells(self, mesh):
        return np.concatenate([np.repeat(ch.rows, ch.fan.tri.shape[1]) for ch in self._cells(mesh)])

    def plot_simplices(self, mesh):
        """The fan triangles (P2 on each): the DoFs, then every polygon's virtual vertex and
        spoke midpoints as extra points."""
        layout = self.layout(mesh)
        n = layout.n_dofs
        pts, cells, rows, cols, vals = [layout.positions], [], [np.arange(n)], [np.arange(n)], [np.ones(n)]
        start = n
        for ch in self._cells(mesh):
            dofs, P, tri = ch.dofs, ch.fan.P, ch.fan.tri
            m, k = tri.shape[:2]
            C = 2 * k
            c = tri[:, 0, 2]  # the virtual vertices
            extra = np.concatenate([c[:, None], 0.5 * (tri[:, :, 0] + c[:, None])], axis=1)  # (m, k+1, D)
            ids = start + np.arange(m * (k + 1)).reshape(m, k + 1)
            start += m * (k + 1)
            pts.append(extra.reshape(-1, tri.shape[-1]))
            node = np.concatenate([dofs, ids], axis=1)  # fan node -> plot point
            cells.append(node[:, fan_nodes(k)].reshape(-1, 6))
            rows.append(np.repeat(ids.ravel(), C))
            cols.append(np.repeat(dofs, k + 1, axis=0).ravel())
            vals.append(P[:, C:, :].ravel())
        interp = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(start, n))
        return np.concatenate(pts), "triangle6", np.concatenate(cells), interp
