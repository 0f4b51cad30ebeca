"""Virtual refinement of polygons: Bunge, Herholz, Kazhdan & Botsch 2020, "Polygon
Laplacian made simple".

Every polygon gets a virtual vertex p = Σ w_i x_i (affine weights,
:mod:`polyfem.elements.virtual_vertex`); the polygon is refined into the fan of triangles
(x_i, x_{i+1}, p) and the P1 operators of the fan are restricted to the corner values
through the prolongation P (p's value is Σ w_i u_i): K = Pᵀ K_fan P, M = Pᵀ M_fan P,
G = G_fan P (Sec. 3 of the paper). On triangles every choice of p gives the P1 (cotan)
operators. Polyhedra: :mod:`polyfem.elements.vr_polyhedron`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from polyfem.elements.base import Element, register
from polyfem.elements.batches import BlockBatch, GradientBatch, ValueBatch
from polyfem.elements.params import Param
from polyfem.elements.polygon import chunks, corner_major, fan_cotan_halves, fan_gradients, prv
from polyfem.elements.sampling import polygon_fans
from polyfem.elements.virtual_vertex import mesh_virtual_weights, virtual_vertex_param


def fan_cotan_stiffness(x: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Pᵀ K_fan P of the fan (x_i, x_{i+1}, p) from cotangents, without gradient arrays.

    On fan triangle i, with c0, c1, c2 the cotangents at p, x_{i+1}, x_i, the P1 weights
    are −c0/2 (x_i x_{i+1}), −c1/2 (x_i p), −c2/2 (x_{i+1} p)
    (:func:`polyfem.elements.polygon.fan_cotan_halves`). Computed corner-major in chunks.

    Parameters
    ----------
    x : (m, k, D) polygon corners
    w : (m, k) virtual-vertex weights

    Returns
    -------
    (m, k, k) the view of a C-contiguous (k, k, m) array (``polyfem.sparse.scatter`` takes
    it without a copy)
    """
    m, k, _ = x.shape
    K = np.empty((k, k, m))
    i = np.arange(k)
    j = (i + 1) % k
    for s in chunks(m):
        wt = np.ascontiguousarray(w[s].T)  # (k, c)
        h0, h1, h2, g = fan_cotan_halves(corner_major(x[s]), wt)
        Ks = K[:, :, s]
        for a in range(k):  # g wᵀ + w gᵀ row by row (a loop over the corner index, not the cells)
            np.multiply(wt, g[a], out=Ks[a])
            Ks[a] += g * wt[a]
        Ks[i, i] += h0 + h1 + prv(h0 + h2)  # corner i is x_i of triangle i, x_{i+1} of i-1
        Ks[i, j] -= h0  # k = 2 cannot occur; for k >= 3 (i, j) and (j, i) differ
        Ks[j, i] -= h0
    return K.transpose(2, 0, 1)


def fan_values(x: np.ndarray, w: np.ndarray, p: np.ndarray, area: np.ndarray, grad: np.ndarray, dofs, cells):
    """Value quadrature of the fans: the three edge midpoints of every fan triangle (exact
    for degree 2), values through the prolongation; (m, 3k, k) values."""
    m, k, dim = x.shape
    eye = np.eye(k)
    nxt = np.roll(eye, -1, axis=0)
    vals = np.stack([
        np.broadcast_to(0.5 * (eye + nxt), (m, k, k)),
        0.5 * (nxt[None] + w[:, None, :]),
        0.5 * (eye[None] + w[:, None, :]),
    ], axis=2).reshape(m, 3 * k, k)
    x1 = np.roll(x, -1, axis=1)
    pts = np.stack([0.5 * (x + x1), 0.5 * (x1 + p[:, None]), 0.5 * (x + p[:, None])], axis=2).reshape(m, 3 * k, dim)
    return ValueBatch(dofs, cells, values=vals, weights=np.repeat(area / 3.0, 3, axis=1), points=pts,
                      grad=np.repeat(grad, 3, axis=1))


@dataclass
class FanGroup:
    """The polygons of one degree k and their fans about the virtual vertices.

    Attributes
    ----------
    rows : (m,) face indices; block : (m, k) their corners' vertex indices
    x : (m, k, D) corners; w : (m, k) the virtual vertices' affine weights
    grad : (m, k, D, k) the gradients of the k corner functions on the k fan triangles
    area : (m, k) the fan triangles' areas; p : (m, D) the virtual vertices
    """

    rows: np.ndarray
    block: np.ndarray
    x: np.ndarray
    w: np.ndarray
    grad: np.ndarray
    area: np.ndarray
    p: np.ndarray


@register
class VirtualRefinementPolygon(Element):
    """Virtual refinement (linear) of polygons, planar and on surfaces: all operators."""

    name = "vr"

    summary = "virtual refinement: P1 on the fan about a virtual vertex per cell (and face)"
    kinds = ("planar", "surface")
    parameters = {"virtual_vertex": virtual_vertex_param(),
                  "order": Param(int, 1, "polynomial order: 1 (linear) | 2 (quadratic)", choices=(1, 2))}
    paper = "Bunge, Herholz, Kazhdan & Botsch 2020, Polygon Laplacian made simple"

    def _groups(self, mesh):
        """(rows, block, corners (m, k, D), weights (m, k)) per face degree."""
        groups = mesh.faces.groups()
        corners = {k: np.take(mesh.points, block, axis=0) for k, (rows, block) in groups.items()}  # gathered once
        weights = mesh_virtual_weights(mesh, self.params["virtual_vertex"], corners)
        return [(rows, block, corners[k], weights[k]) for k, (rows, block) in groups.items()]

    def _fans(self, mesh) -> list[FanGroup]:
        """Per face degree a :class:`FanGroup`."""
        return self._memo(mesh, "fans", lambda mesh: [
            FanGroup(rows, block, x, w, *fan_gradients(x, w)) for rows, block, x, w in self._groups(mesh)])

    def local_gradients(self, mesh):
        return [GradientBatch(f.block, f.rows, grad=f.grad, weights=f.area,
                              points=(f.x + np.roll(f.x, -1, axis=1) + f.p[:, None]) / 3.0) for f in self._fans(mesh)]

    def local_values(self, mesh):
        return [fan_values(f.x, f.w, f.p, f.area, f.grad, f.block, f.rows) for f in self._fans(mesh)]

    def local_stiffness(self, mesh):
        return [BlockBatch(block, rows, fan_cotan_stiffness(x, w)) for rows, block, x, w in self._groups(mesh)]

    def sample_simplices(self, mesh):
        """The fan about each virtual vertex, on which the function is P1 (exact samples)."""
        nv, nf = mesh.n_vertices, mesh.n_faces
        rows_, cols, vals = [], [], []
        centres = np.zeros((nf, mesh.points.shape[1]))
        for rows, block, x, w in self._groups(mesh):
            rows_.append(np.repeat(rows, block.shape[1]))
            cols.append(block.ravel())
            vals.append(w.ravel())
            centres[rows] = np.einsum("mk,mkd->md", w, x)
        W = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows_), np.concatenate(cols))), shape=(nf, nv))
        return polygon_fans(mesh, self.layout(mesh), centres, W)
