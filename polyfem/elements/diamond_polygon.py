"""The diamond Laplace: Bunge, Botsch & Alexa 2021, "The diamond Laplace for polygonal and
polyhedral meshes" (discrete duality finite volumes, DDFV).

Every polygon gets a virtual point T_f = Σ w_i x_i (``virtual_vertex`` as for ``vr``).
Every edge (F1, F2) with adjacent faces f, g spans the diamond (F1, T_f, F2, T_g); a
boundary edge spans the half diamond (F1, T_f, F2) with its midpoint in place of T_g. In
an intrinsic 2D frame of the triangle (F1, F2, T_f) the diamond gradient ĝ solves
ĝ·(F2 − F1) = u_F2 − u_F1 and ĝ·(T_f − T_g) = u_Tf − u_Tg (exact for linear functions);
with the prolongation P of the virtual points and M◇ the diamond areas,
K = Pᵀ Ĝᵀ M◇ Ĝ P (Sec. 3 of the paper). The mass lumps every diamond's area in four equal
parts on F1, F2, T_f, T_g (a half diamond in three, the midpoint dropped) and is then
prolongated, M = Pᵀ M◇ P; it is not diagonal, and it is what ``mass(..., lumped=True)``
returns too (the pairing of the reference code).
"""

from __future__ import annotations

import warnings

import numpy as np

from polyfem.elements.base import Element, register
from polyfem.elements.batches import BlockBatch, GradientBatch, ValueBatch
from polyfem.elements.polygon import as3d
from polyfem.elements.virtual_vertex import mesh_virtual_weights, virtual_vertex_param
from polyfem.mesh.ragged import unique


def face_virtual_points(mesh, method):
    """Per-face weights aligned with ``mesh.faces.values`` and the points (nf, D)."""
    f = mesh.faces
    w = np.zeros(len(f.values))
    pts = np.zeros((len(f), mesh.dim))
    weights = mesh_virtual_weights(mesh, method)
    for k, (rows, block) in f.groups().items():
        x = np.take(mesh.points, block, axis=0)
        wk = weights[k]
        w[f.offsets[rows][:, None] + np.arange(k)] = wk
        pts[rows] = np.einsum("mk,mkd->md", wk, x)
    return w, pts


def edge_faces(mesh):
    """Per edge: one half-edge h0 (flat index), its face, and the opposite half-edge (−1 on the boundary)."""
    inv = mesh.face_edges
    order = np.argsort(inv, kind="stable")
    counts = mesh.edge_face_counts
    start = np.concatenate([[0], np.cumsum(counts)[:-1]])
    h0 = order[start]
    h1 = np.where(counts == 2, order[np.minimum(start + 1, len(order) - 1)], -1)
    return h0, h1


def diamond_batches(mesh, method, full=True) -> list:
    """Per (kf, kg) degree pair of the two faces of an edge: the diamonds' GradientBatch
    (``full=False``), or (GradientBatch, ValueBatch, BlockBatch of the lumped-then-prolongated
    mass) (``full=True``). Local DoFs: the corners of f, then those of g other than the
    edge's two vertices."""
    f = mesh.faces
    w, T = face_virtual_points(mesh, method)
    h0, h1 = edge_faces(mesh)
    F1i = f.values[h0]
    F2i = f.values[f.next_index[h0]]
    fa = f.row_of[h0]
    interior = h1 >= 0
    fb = np.where(interior, f.row_of[np.maximum(h1, 0)], -1)
    kf = f.lengths[fa]
    kg = np.where(interior, f.lengths[np.maximum(fb, 0)], 0)
    P3 = as3d(mesh.points)
    T3 = as3d(T)
    out = []
    base = int(f.lengths.max()) + 1 if len(f.lengths) else 1  # kg may exceed max(kf)
    for key in unique(kf * base + kg):  # (kf, kg) degree pairs; a sort of the composite key, not np.unique(axis=0)
        a, b = int(key // base), int(key % base)
        sel = np.flatnonzero((kf == a) & (kg == b))
        out.append(_diamond_group(mesh, sel, F1i[sel], F2i[sel], fa[sel], fb[sel] if b else None, a, b, w, P3, T3,
                                  h0[sel], h1[sel], full))
    return out


def _diamond_group(mesh, edges, F1i, F2i, fa, fb, ka, kb, w, P3, T3, h0, h1, full=True):
    f = mesh.faces
    m = len(edges)
    F1, F2 = P3[F1i], P3[F2i]
    Tf = T3[fa]
    L = np.linalg.norm(F2 - F1, axis=1)
    e2 = (F2 - F1) / L[:, None]
    nrm = np.cross(Tf - F2, F2 - F1)
    nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
    e1 = np.cross(nrm, e2)
    t2 = np.stack([np.einsum("md,md->m", Tf - F1, e1), np.einsum("md,md->m", Tf - F1, e2)], 1)
    if fb is not None:
        Tg = T3[fb]
        t1 = np.stack([np.einsum("md,md->m", Tg - F1, e1), np.einsum("md,md->m", Tg - F1, e2)], 1)
    else:
        Tg = 0.5 * (F1 + F2)
        t1 = np.stack([np.zeros(m), 0.5 * L], 1)
    # ĝ·(0, L) = δ_F, ĝ·(t2 − t1) = δ_T, solved in the frame (e1, e2)
    dt = t2 - t1
    # a folded diamond whose T_g projects onto the line through T_f parallel to the edge
    # (two faces at the angle where that happens) has no gradient in this frame: as in the
    # reference code (DiamondLaplace_2D.cpp, |denom| < 1e-8) it gets none, with a warning;
    # a merely thin diamond (both points near the edge) keeps its gradient
    flat = np.abs(dt[:, 0]) <= 1e-8 * (np.abs(t1[:, 0]) + np.abs(t2[:, 0]))  # thin (not folded) diamonds pass
    if flat.any():
        warnings.warn(f"diamond: {int(flat.sum())} diamond(s) fold onto their edge's direction (first: edge "
                      f"{int(edges[np.flatnonzero(flat)[0]])}); they get no gradient, as in the reference code")
    det = np.where(flat, 1.0, -L * dt[:, 0])
    cF = np.stack([dt[:, 1], -dt[:, 0]], 1) / det[:, None]
    cT = np.stack([-L, np.zeros(m)], 1) / det[:, None]
    cF[flat] = 0.0
    cT[flat] = 0.0
    dim = mesh.dim
    cF3 = (cF[:, :1] * e1 + cF[:, 1:] * e2)[:, :dim]
    cT3 = (cT[:, :1] * e1 + cT[:, 1:] * e2)[:, :dim]
    # local DoFs: the corners of f in order (F1 at i0, F2 at i0 + 1), then the corners of g
    # other than F1 and F2 (g runs F2 -> F1 at its position i1)
    rows = np.arange(m)
    i0 = h0 - f.offsets[fa]
    i0n = (i0 + 1) % ka
    fidx = f.offsets[fa][:, None] + np.arange(ka)
    fw, fv = w[fidx], f.values[fidx]
    k = ka + max(kb - 2, 0)
    grad = np.zeros((m, dim, k))
    grad[:, :, :ka] = cT3[:, :, None] * fw[:, None, :]
    grad[rows, :, i0] -= cF3
    grad[rows, :, i0n] += cF3
    if not full:  # stiffness only: the gradient part of the diamond, K = Ĝᵀ M◇ Ĝ
        if kb:
            i1 = h1 - f.offsets[fb]
            gidx = f.offsets[fb][:, None] + (i1[:, None] + np.arange(kb)) % kb
            gw = w[gidx]
            dofs = np.concatenate([fv, f.values[gidx][:, 2:]], axis=1)
            grad[:, :, ka:] = -cT3[:, :, None] * gw[:, None, 2:]
            grad[rows, :, i0n] -= cT3 * gw[:, :1]
            grad[rows, :, i0] -= cT3 * gw[:, 1:2]
        else:
            dofs = fv
            grad[rows, :, i0] -= 0.5 * cT3
            grad[rows, :, i0n] -= 0.5 * cT3
        area = 0.5 * L * (t1[:, 0] - t2[:, 0])
        centre = (0.25 * (F1 + F2 + Tf + Tg))[:, :dim]
        return GradientBatch(dofs, edges, grad=grad[:, None], weights=area[:, None], points=centre[:, None, :])
    nodes = np.zeros((m, 4 if kb else 3, k))
    nodes[rows, 0, i0] = 1
    nodes[rows, 1, i0n] = 1
    nodes[:, 2, :ka] = fw
    area_f = 0.5 * np.linalg.norm(np.cross(F2 - F1, Tf - F1), axis=1)
    if kb:
        i1 = h1 - f.offsets[fb]
        gpos = (i1[:, None] + np.arange(kb)) % kb  # g from F2: F2, F1, then the others
        gidx = f.offsets[fb][:, None] + gpos
        gw, gv = w[gidx], f.values[gidx]
        dofs = np.concatenate([fv, gv[:, 2:]], axis=1)
        grad[:, :, ka:] = -cT3[:, :, None] * gw[:, None, 2:]
        grad[rows, :, i0n] -= cT3 * gw[:, :1]  # g's weight of F2
        grad[rows, :, i0] -= cT3 * gw[:, 1:2]  # g's weight of F1
        nodes[:, 3, ka:] = gw[:, 2:]
        nodes[rows, 3, i0n] += gw[:, 0]
        nodes[rows, 3, i0] += gw[:, 1]
        area_g = 0.5 * np.linalg.norm(np.cross(F2 - F1, Tg - F1), axis=1)
        node_mass = np.repeat(((area_f + area_g) / 4.0)[:, None], 4, axis=1)
        node_pts = np.stack([F1, F2, Tf, Tg], 1)[..., :dim]
    else:
        dofs = fv
        grad[rows, :, i0] -= 0.5 * cT3
        grad[rows, :, i0n] -= 0.5 * cT3
        node_mass = np.repeat((area_f / 3.0)[:, None], 3, axis=1)
        node_pts = np.stack([F1, F2, Tf], 1)[..., :dim]
    # signed diamond area in the frame (the part on T_g's side counts negative if it folds over)
    dia_area = 0.5 * L * (t1[:, 0] - t2[:, 0])
    centre = (0.25 * (F1 + F2 + Tf + Tg))[:, :dim]
    mass = np.einsum("mr,mri,mrj->mij", node_mass, nodes, nodes)
    return (GradientBatch(dofs, edges, grad=grad[:, None], weights=dia_area[:, None], points=centre[:, None, :]),
            # the gradient is constant on a diamond: the corner rule integrates H1 errors
            ValueBatch(dofs, edges, values=nodes, weights=node_mass, points=node_pts,
                       grad=np.repeat(grad[:, None], node_mass.shape[1], axis=1)),
            BlockBatch(dofs, edges, mass))


@register
class DiamondPolygon(Element):
    """Diamond (DDFV) Laplace on planar and surface polygon meshes: all operators."""

    name = "diamond"

    summary = "the diamond Laplace (DDFV): gradients on the diamonds of the facets"
    cell_additive = False  # a diamond spans the two cells of its face
    gradient_support = "facet"
    kinds = ("planar", "surface")
    parameters = {"virtual_vertex": virtual_vertex_param()}
    paper = "Bunge, Botsch & Alexa 2021, The diamond Laplace for polygonal and polyhedral meshes"

    def _full(self, mesh):
        return self._memo(mesh, "diamonds", lambda mesh: diamond_batches(mesh, self.params["virtual_vertex"]))

    def local_gradients(self, mesh):
        return diamond_batches(mesh, self.params["virtual_vertex"], full=False)

    def local_values(self, mesh):
        return [v for _, v, _ in self._full(mesh)]

    def local_mass(self, mesh):
        return [b for _, _, b in self._full(mesh)]

    def local_lumped_mass(self, mesh):
        # lumped on the diamonds' nodes, then prolongated: not diagonal (the reference's pairing)
        return self.mass_batches(mesh)
