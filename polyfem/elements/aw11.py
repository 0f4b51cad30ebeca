"""Alexa & Wardetzky 2011, "Discrete Laplacians on general polygonal meshes" (AW11).

Per polygon with edge vectors E (rows e_i = x_{i+1} − x_i), edge midpoints B and vector
area a_f, the inner product on edge differences is M_f = B Bᵀ / |a_f| + λ C Cᵀ, where C is
an orthonormal basis of the kernel of Ēᵀ (Ē: the edges projected to the polygon's plane,
Eq. (10) of the paper); the local stiffness is K_f = dᵀ M_f d with the cyclic coboundary
d. It equals the cotan stiffness on triangles, for every λ (the stabilization vanishes
there: the kernel of Ēᵀ is spanned by the constants, which d annihilates). Mass: diagonal, Σ_f |a_f| / deg(f) per vertex.
"""

from __future__ import annotations

import numpy as np

from polyfem.elements.base import Element, Param, register
from polyfem.elements.batches import BlockBatch, DiagonalBatch
from polyfem.elements.polygon import (add_cyclic_laplacian, centred_corners, diagonal_polygon_mass, nxt, polygon_areas,
                                      prv, signed_squares, vector_area_cm)


def aw11_blocks(x: np.ndarray, lam: float):
    """Local AW11 stiffness (m, k, k) and polygon areas (m,) of polygons ``x`` (m, k, D).

    Corner-major closed form: with C Cᵀ = I − Q Qᵀ (Q an orthonormal basis of the columns
    of Ē, by Gram–Schmidt), K_f = Σ_c z_c z_cᵀ / |a_f| + λ (dᵀd − Σ_r (dᵀq_r)(dᵀq_r)ᵀ),
    z = dᵀB, i.e. z_j = ½(x_{j−1} − x_{j+1}). The result is the (m, k, k) view of a
    (k, k, m) array."""
    cs, _ = centred_corners(x)
    E = [nxt(c) - c for c in cs]
    a = vector_area_cm(cs)
    area = np.sqrt(a[0] ** 2 + a[1] ** 2 + a[2] ** 2)
    if len(cs) == 2:
        Ep = E  # planar: the plane's own frame
    else:
        n = [ac / area for ac in a]
        e0n = sum(E[c][0] * n[c] for c in range(3))
        t1 = [E[c][0] - e0n * n[c] for c in range(3)]
        t1n = np.sqrt(sum(t * t for t in t1))
        t1 = [t / t1n for t in t1]
        t2 = [n[1] * t1[2] - n[2] * t1[1], n[2] * t1[0] - n[0] * t1[2], n[0] * t1[1] - n[1] * t1[0]]
        Ep = [sum(E[c] * t[c] for c in range(3)) for t in (t1, t2)]
    q0 = Ep[0] / np.sqrt((Ep[0] * Ep[0]).sum(axis=0))
    r = Ep[1] - (q0 * Ep[1]).sum(axis=0) * q0
    q1 = r / np.sqrt((r * r).sum(axis=0))
    s = 1.0 / np.sqrt(area)
    sl = np.sqrt(lam)
    vs = [0.5 * (prv(c) - nxt(c)) * s for c in cs] + [(prv(q) - q) * sl for q in (q0, q1)]
    K = signed_squares(vs, [1.0] * len(cs) + [-1.0, -1.0])
    return add_cyclic_laplacian(K, lam).transpose(2, 0, 1), area


@register
class AW11(Element):
    """Alexa–Wardetzky polygon Laplacian on planar and surface meshes: stiffness and its
    diagonal polygon mass."""

    name = "aw11"

    summary = "the polygon Laplacian of Alexa & Wardetzky (a projection and a stabilization)"
    kinds = ("planar", "surface")
    operators = ("stiffness", "mass")
    parameters = {"lam": Param(float, 1.0, "stabilization weight λ ≥ 0", yaml="lambda", minimum=0.0)}
    paper = "Alexa & Wardetzky 2011, Discrete Laplacians on general polygonal meshes"

    def _blocks(self, mesh):
        """[(rows, block, K (m, k, k), area (m,))] per face degree."""
        return [(rows, block) + aw11_blocks(np.take(mesh.points, block, axis=0), self.params["lam"])
                for k, (rows, block) in mesh.faces.groups().items()]

    def local_stiffness(self, mesh):
        return [BlockBatch(block, rows, K) for rows, block, K, _ in self._blocks(mesh)]

    def local_lumped_mass(self, mesh):
        return [DiagonalBatch(block, rows, diagonal_polygon_mass(polygon_areas(np.take(mesh.points, block, axis=0)), k))
                for k, (rows, block) in mesh.faces.groups().items()]

    def local_mass(self, mesh):
        # the method defines no consistent mass: its diagonal polygon mass is the mass
        return [BlockBatch(b.dofs, b.cells, b.diagonal[:, :, None] * np.eye(b.k)) for b in self.lumped_batches(mesh)]
