"""de Goes, Butts & Desbrun 2020, "Discrete differential operators on polygonal meshes".

Per polygon with vector area a_f (|a_f| = A_f, normal n_f), edge vectors E, midpoints B and
vertex mean c_f: the sharp operator U_f = (1/A_f) [n_f]× (B − c_f)ᵀ, the flat operator
V_f = E (I − n_f n_fᵀ), the projection P_f = I − V_f U_f and the inner product
M_f = A_f U_fᵀU_f + λ P_fᵀP_f on edge differences (Sec. 4); the per-face gradient is
G_f = U_f d (equal to (1/A_f) Σ_i ½(u_i + u_{i+1}) e_i × n_f) and K_f = dᵀ M_f d.
``polyfem.gradient`` returns G_f with weights A_f; note that then K = GᵀWG + λ (P d)ᵀ(P d).
Mass: the diagonal polygon mass, as AW11.
"""

from __future__ import annotations

import numpy as np

from polyfem.elements.base import Element, Param, register
from polyfem.elements.batches import BlockBatch, DiagonalBatch, GradientBatch
from polyfem.elements.polygon import (add_cyclic_laplacian, centred_corners, diagonal_polygon_mass, nxt, polygon_areas,
                                      prv, signed_squares, vector_area_cm)


def degoes_blocks(x: np.ndarray, lam: float):
    """Local stiffness (m, k, k), gradient (m, D, k), areas (m,) and centroids (m, D).

    Corner-major closed form: with centred corners the sharp operator gives the per-face
    gradient column G_j = n × z_j / A, z_j = ½(x_{j−1} − x_{j+1}); with V the flat edges
    and Y = dᵀV (Y_j = V_{j−1} − V_j), (P d)ᵀ(P d) = dᵀd − (Y G + Gᵀ Yᵀ) + Gᵀ VᵀV G, so
    K = Gᵀ (A I + λ VᵀV) G − λ Σ_c (G_c Y_cᵀ + Y_c G_cᵀ) + λ dᵀd. The first term is taken
    through the Cholesky factor of A I + λ VᵀV and the second as a difference of squares
    (scaled by √A, so that both factors have the same size), which makes the blocks
    exactly symmetric. K is the (m, k, k) view of a (k, k, m) array."""
    cs, c = centred_corners(x)
    D = len(cs)
    a = vector_area_cm(cs)
    area = np.sqrt(a[0] ** 2 + a[1] ** 2 + a[2] ** 2)
    n = [ac / area for ac in a]
    E = [nxt(q) - q for q in cs]
    z = [0.5 * (prv(q) - nxt(q)) for q in cs]
    if D == 2:  # n = (0, 0, ±1)
        G = [-n[2] * z[1] / area, n[2] * z[0] / area]
        V = E
    else:
        G = [(n[1] * z[2] - n[2] * z[1]) / area, (n[2] * z[0] - n[0] * z[2]) / area,
             (n[0] * z[1] - n[1] * z[0]) / area]
        en = sum(E[i] * n[i] for i in range(3))
        V = [E[i] - en * n[i] for i in range(3)]
    Y = [prv(v) - v for v in V]
    # C = A I + λ VᵀV (D x D, SPD) = Rᵀ R, R upper triangular (Cholesky in closed form)
    C = {(i, j): lam * (V[i] * V[j]).sum(axis=0) + (area if i == j else 0.0) for i in range(D) for j in range(i, D)}
    r00 = np.sqrt(C[0, 0])
    r01 = C[0, 1] / r00
    r11 = np.sqrt(C[1, 1] - r01 * r01)
    if D == 2:
        RG = [r00 * G[0] + r01 * G[1], r11 * G[1]]
    else:
        r02 = C[0, 2] / r00
        r12 = (C[1, 2] - r01 * r02) / r11
        r22 = np.sqrt(C[2, 2] - r02 * r02 - r12 * r12)
        RG = [r00 * G[0] + r01 * G[1] + r02 * G[2], r11 * G[1] + r12 * G[2], r22 * G[2]]
    t = np.sqrt(area)
    h = np.sqrt(0.5 * lam)
    vs, signs = list(RG), [1.0] * D
    for g, y in zip(G, Y):  # −λ(g yᵀ + y gᵀ) = (λ/2)[(tg − y/t)² − (tg + y/t)²]
        vs += [h * (t * g - y / t), h * (t * g + y / t)]
        signs += [1.0, -1.0]
    K = add_cyclic_laplacian(signed_squares(vs, signs), lam).transpose(2, 0, 1)
    Gm = np.ascontiguousarray(np.stack(G).transpose(2, 0, 1))  # (m, D, k)
    return K, Gm, area, c


@register
class DeGoes20(Element):
    """de Goes et al. polygon Laplacian on planar and surface meshes: stiffness, per-face
    gradient, polygon mass."""

    name = "degoes20"

    summary = "the discrete differential operators of de Goes, Butts & Desbrun (polygons)"
    kinds = ("planar", "surface")
    operators = ("stiffness", "mass", "gradient")
    parameters = {"lam": Param(float, 1.0, "stabilization weight λ ≥ 0", yaml="lambda", minimum=0.0)}
    paper = "de Goes, Butts & Desbrun 2020, Discrete differential operators on polygonal meshes"

    def _blocks(self, mesh):
        """[(rows, block, K, G, area, centroid)] per face degree (:func:`degoes_blocks`)."""
        return self._memo(mesh, "blocks", lambda mesh: [
            (rows, block) + degoes_blocks(np.take(mesh.points, block, axis=0), self.params["lam"])
            for k, (rows, block) in mesh.faces.groups().items()])

    def local_stiffness(self, mesh):
        return [BlockBatch(block, rows, K) for rows, block, K, _, _, _ in self._blocks(mesh)]

    def local_gradients(self, mesh):
        d = mesh.dim
        return [GradientBatch(block, rows, grad=G[:, None, :d, :], weights=area[:, None], points=c[:, None, :d])
                for rows, block, _, G, area, c in self._blocks(mesh)]

    def local_lumped_mass(self, mesh):
        return [DiagonalBatch(block, rows, diagonal_polygon_mass(polygon_areas(np.take(mesh.points, block, axis=0)), k))
                for k, (rows, block) in mesh.faces.groups().items()]

    def local_mass(self, mesh):
        # the method defines no consistent mass: its diagonal polygon mass is the mass
        return [BlockBatch(b.dofs, b.cells, b.diagonal[:, :, None] * np.eye(b.k)) for b in self.lumped_batches(mesh)]
