"""Virtual refinement: Bunge, Herholz, Kazhdan & Botsch 2020, "Polygon Laplacian made simple".

Every polygon gets a virtual vertex p = Σ w_i x_i (affine weights); the polygon is refined
into the fan of triangles (x_i, x_{i+1}, p) and the P1 operators of the fan are restricted
to the corner values through the prolongation P (p's value is Σ w_i u_i): K = Pᵀ K_fan P,
M = Pᵀ M_fan P, G = G_fan P (Sec. 3 of the paper). The virtual vertex:

- ``area`` (default) minimizes the sum of squared fan-triangle areas; minimum-norm weights;
- ``centroid``: the mean of the corners, w_i = 1/k;
- ``trace``: minimizes the trace of the refined stiffness (Bunge et al. 2024, "Polygon
  Laplacian made robust"), with the weights of that point that the paper uses.

On triangles every choice gives the P1 (cotan) operators.
"""

from __future__ import annotations

import numpy as np

from polyfem.elements.base import Batch, Element, register
from polyfem.elements.polygon import (chunks, corner_major, fan_cotan_halves, fan_gradients, mesh_virtual_weights, prv,
                                      virtual_vertex_param)


def fan_batch(x, dofs, cells, w, dim) -> Batch:
    """The batch of polygons ``x`` (m, k, D) refined about their virtual vertices (weights w)."""
    m, k, _ = x.shape
    grad, area, p = fan_gradients(x, w)
    eye = np.eye(k)
    nxt = np.roll(eye, -1, axis=0)
    # value quadrature: the three edge midpoints of every fan triangle (degree 2 exact)
    vals = np.stack([
        np.broadcast_to(0.5 * (eye + nxt), (m, k, k)),
        0.5 * (nxt[None] + w[:, None, :]),
        0.5 * (eye[None] + w[:, None, :]),
    ], axis=2).reshape(m, 3 * k, k)
    x1 = np.roll(x, -1, axis=1)
    pts = np.stack([0.5 * (x + x1), 0.5 * (x1 + p[:, None]), 0.5 * (x + p[:, None])], axis=2).reshape(m, 3 * k, dim)
    return Batch(
        dofs=dofs, cells=cells,
        weights=area, points=(x + x1 + p[:, None]) / 3.0, grad=grad,
        vweights=np.repeat(area / 3.0, 3, axis=1), vpoints=pts, values=vals,
        vgrad=np.repeat(grad, 3, axis=1),
    )


def fan_cotan_stiffness(x: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Pᵀ K_fan P (m, k, k) of the fan (x_i, x_{i+1}, p) from cotangents, without gradient
    arrays: on fan triangle i, with c0, c1, c2 the cotangents at p, x_{i+1}, x_i, the P1
    weights are −c0/2 (x_i x_{i+1}), −c1/2 (x_i p), −c2/2 (x_{i+1} p)
    (:func:`polygon.fan_cotan_halves`). Computed corner-major in chunks; the result is the (m, k, k)
    view of a (k, k, m) array (``assembly.scatter`` takes it without a copy)."""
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


@register
class VirtualRefinement(Element):
    """Virtual refinement (linear) of polygons and polyhedra: all operators."""

    name = "vr"
    kinds = ("planar", "surface", "volume")
    parameters = {"virtual_vertex": virtual_vertex_param()}
    paper = "Bunge, Herholz, Kazhdan & Botsch 2020, Polygon Laplacian made simple"

    def _groups(self, mesh):
        groups = mesh.faces.groups()
        corners = {k: np.take(mesh.points, block, axis=0) for k, (rows, block) in groups.items()}  # gathered once
        weights = mesh_virtual_weights(mesh, self.params["virtual_vertex"], corners)
        for k, (rows, block) in groups.items():
            yield rows, block, corners[k], weights[k]

    def local(self, mesh):
        if mesh.kind == "volume":
            from polyfem.elements.polyhedron import volume_vr_batches

            return volume_vr_batches(mesh, self.params["virtual_vertex"])
        return [fan_batch(x, block, rows, w, mesh.dim) for rows, block, x, w in self._groups(mesh)]

    def global_matrix(self, mesh, operator, lumped=False):
        """Polyhedra: stiffness, mass and gradient through the refined tetrahedra, condensed
        cell by cell (linear memory; elasticity: :meth:`elasticity_matrix`); polygon meshes
        use the batches."""
        if mesh.kind != "volume" or operator not in ("stiffness", "mass", "gradient"):
            return None
        from polyfem.elements.base import _CACHE
        from polyfem.elements.polyhedron import volume_vr_operators

        per_mesh = _CACHE.setdefault(mesh, {})
        if operator == "mass" and lumped:  # row-lumped Galerkin mass, without the consistent one
            key = ("vr3d", "lumped") + self.key
            if key not in per_mesh:
                import scipy.sparse as sp

                per_mesh[key] = sp.diags(volume_vr_operators(mesh, self.params["virtual_vertex"], "lumped")).tocsr()
            return per_mesh[key]
        key = ("vr3d", operator) + self.key
        if key not in per_mesh:
            per_mesh[key] = volume_vr_operators(mesh, self.params["virtual_vertex"], operator)
        if operator != "mass":
            return per_mesh[key]
        M = per_mesh[key]
        if lumped:  # row-lumped Galerkin mass
            import scipy.sparse as sp

            return sp.diags(np.asarray(M.sum(axis=1)).ravel()).tocsr()
        return M

    def elasticity_matrix(self, mesh, lmbda, mu):
        if mesh.kind != "volume":
            return None
        from polyfem.elements.polyhedron import _condensed, volume_virtual_points

        return _condensed(mesh, volume_virtual_points(mesh, self.params["virtual_vertex"]), "elasticity", lmbda, mu)

    def mass_norms(self, mesh, U):
        if mesh.kind != "volume":
            return None
        from polyfem.elements.polyhedron import volume_mass_norms

        return volume_mass_norms(mesh, self.params["virtual_vertex"], U)

    def boundary_batches(self, mesh):
        if mesh.kind != "volume":
            return super().boundary_batches(mesh)
        from polyfem.elements.polyhedron import virtual_point_facet_batches

        return virtual_point_facet_batches(mesh, self.layout(mesh), self.params["virtual_vertex"])

    def local_stiffness(self, mesh):
        if mesh.kind == "volume":
            return None
        return [Batch(dofs=block, cells=rows, stiffness=fan_cotan_stiffness(x, w)) for rows, block, x, w in self._groups(mesh)]
