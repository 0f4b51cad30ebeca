"""Quadrature on boundary facets with a linear trace between vertex DoFs (Neumann data)."""

from __future__ import annotations

import numpy as np

from polyfem.elements.batches import FacetBatch
from polyfem.elements.lagrange import TRI_EDGES, p2_values
from polyfem.elements.quadrature import TRI_GAUSS6_BARY, TRI_GAUSS6_W
from polyfem.errors import ElementError

_G2 = np.array([0.5 - 0.5 / np.sqrt(3.0), 0.5 + 0.5 / np.sqrt(3.0)])  # 2-point Gauss on [0, 1]
_G3 = 0.5 + 0.5 * np.sqrt(0.6) * np.array([-1.0, 0.0, 1.0])  # 3-point Gauss on [0, 1] (degree 5)
_G3_W = np.array([5.0, 8.0, 5.0]) / 18.0


def linear_facet_batches(mesh, layout, centre_weights=None) -> list[FacetBatch]:
    """Boundary facets as :class:`FacetBatch` records: ``values`` (m, r, k), ``weights``,
    ``points`` and outward unit ``normals`` (conormals on surfaces).

    Polygonal boundary faces of volume meshes are split into the fan about the point
    c = Σ w_i x_i whose value is Σ w_i u_i: ``centre_weights`` (aligned with
    ``mesh.boundary_face_loops.values``; default the vertex mean, w_i = 1/k). With a
    family's own face virtual points this is its exact trace (vr, diamond), which makes
    Neumann loads consistent: a linear solution is then reproduced."""
    vdof = _vertex_dofs(mesh, layout)  # (not the edge table: the mesh's edges may never be needed)
    p = mesh.points
    if mesh.kind != "volume":
        edges = _boundary_edges(mesh)
        if edges is None:
            return []
        on, a, b, length, n = edges
        f = mesh.faces
        values = np.stack([1 - _G2, _G2], axis=1)  # (r=2, k=2)
        pts = p[a][:, None, :] * values[None, :, 0, None] + p[b][:, None, :] * values[None, :, 1, None]
        return [FacetBatch(
            np.stack([vdof[a], vdof[b]], 1), f.row_of[on],
            values=np.broadcast_to(values, (len(on), 2, 2)).copy(),
            weights=np.repeat(length[:, None] / 2, 2, axis=1), points=pts,
            normals=np.repeat(n[:, None, :], 2, axis=1))]
    loops = mesh.boundary_face_loops
    out = []
    bf = mesh.boundary_faces
    for k, (rows, block) in loops.groups().items():
        x = p[block]  # (m, k, 3)
        w = (np.full((len(rows), k), 1.0 / k) if centre_weights is None else
             centre_weights[loops.offsets[rows][:, None] + np.arange(k)])
        c = np.einsum("mk,mkd->md", w, x)
        # fan triangles (c, v_i, v_{i+1}), three edge-midpoint points each (degree 2 exact)
        nxt = np.roll(np.arange(k), -1)
        bary = np.zeros((k, 3, k))
        ii = np.arange(k)
        bary[ii, 0, ii] += 0.5  # midpoint of (c, v_i)
        bary[ii, 1, ii] += 0.5  # midpoint of (v_i, v_{i+1})
        bary[ii, 1, nxt] += 0.5
        bary[ii, 2, nxt] += 0.5  # midpoint of (v_{i+1}, c)
        cw = np.array([0.5, 0.0, 0.5])  # weight of the centre at the three points
        centre = np.broadcast_to(cw[None, None, :, None] * w[:, None, None, :], (len(rows), k, 3, k))
        bary = bary.reshape(1, 3 * k, k) + centre.reshape(len(rows), 3 * k, k)  # points (triangle i, point q)
        pts = np.einsum("mrk,mkd->mrd", bary, x)
        cr = np.cross(x - c[:, None], x[:, nxt] - c[:, None])  # (m, k, 3), twice triangle areas
        area = np.linalg.norm(cr, axis=2) / 2
        nrm = cr / np.maximum(2 * area, 1e-300)[..., None]
        out.append(FacetBatch(
            vdof[block], bf[rows], values=bary,
            weights=np.repeat(area / 3, 3, axis=1), points=pts,
            normals=np.repeat(nrm, 3, axis=1)))
    return out


def _vertex_dofs(mesh, layout):
    """The DoF of every vertex (−1 where there is none)."""
    vdof = np.full(mesh.n_vertices, -1, dtype=np.int64)
    sel = np.flatnonzero(layout.entity_dim == 0)
    vdof[layout.entity[sel]] = sel
    return vdof


def _dof_tables(mesh, layout):
    """The DoF of every vertex and of every edge (−1 where there is none)."""
    edof = np.full(mesh.n_edges, -1, dtype=np.int64)
    sel = np.flatnonzero(layout.entity_dim == 1)
    edof[layout.entity[sel]] = sel
    return _vertex_dofs(mesh, layout), edof


def _boundary_edges(mesh):
    """Polygon meshes: the boundary half-edges ``on``, their end vertices a, b, lengths and
    outward unit normals; None without a boundary."""
    f, p = mesh.faces, mesh.points
    on = np.flatnonzero(mesh.edge_face_counts[mesh.face_edges] == 1)
    if len(on) == 0:
        return None
    a, b = f.values[on], f.values[f.next_index][on]
    t = p[b] - p[a]
    length = np.linalg.norm(t, axis=1)
    return on, a, b, length, _edge_normals(mesh, f, on, t, length)


def _edge_normals(mesh, f, on, t, length):
    """Outward unit normals of boundary half-edges ``on`` with tangents t (conormals on surfaces)."""
    if mesh.dim == 2:
        return np.stack([t[:, 1], -t[:, 0]], 1) / length[:, None]
    n = np.cross(t, mesh.face_normals[f.row_of[on]])
    return n / np.linalg.norm(n, axis=1, keepdims=True)


def quadratic_facet_batches(mesh, layout) -> list[FacetBatch]:
    """Boundary facets with a quadratic trace through the vertex and edge-midpoint DoFs
    (P2): boundary edges with a 3-point Gauss rule (polygon meshes), boundary triangles with
    a degree-4 rule (volume meshes; every boundary face must be a triangle)."""
    vdof, edof = _dof_tables(mesh, layout)
    p = mesh.points
    if mesh.kind != "volume":
        edges = _boundary_edges(mesh)
        if edges is None:
            return []
        on, a, b, length, n = edges
        f = mesh.faces
        # 1D P2 on [0, 1]: (1 − s)(1 − 2s), s(2s − 1), 4s(1 − s) for a, b, the midpoint
        vals = np.stack([(1 - _G3) * (1 - 2 * _G3), _G3 * (2 * _G3 - 1), 4 * _G3 * (1 - _G3)], axis=1)
        pts = p[a][:, None, :] * (1 - _G3)[None, :, None] + p[b][:, None, :] * _G3[None, :, None]
        return [FacetBatch(
            np.stack([vdof[a], vdof[b], edof[mesh.face_edges[on]]], 1), f.row_of[on],
            values=np.broadcast_to(vals, (len(on), 3, 3)).copy(),
            weights=length[:, None] * _G3_W[None, :], points=pts,
            normals=np.repeat(n[:, None, :], 3, axis=1))]
    loops = mesh.boundary_face_loops
    if len(loops) and np.any(loops.lengths != 3):
        bad = int(mesh.boundary_faces[np.flatnonzero(loops.lengths != 3)[0]])
        raise ElementError(f"quadratic facets need triangular boundary faces; face {bad} is not a triangle")
    if len(loops) == 0:
        return []
    tri = loops.values.reshape(-1, 3)
    x = p[tri]
    i, j = np.array(TRI_EDGES).T
    dofs = np.concatenate([vdof[tri], edof[mesh.edge_index(tri[:, i], tri[:, j])]], axis=1)
    cr = np.cross(x[:, 1] - x[:, 0], x[:, 2] - x[:, 0])
    area = 0.5 * np.linalg.norm(cr, axis=1)
    nrm = cr / (2 * area)[:, None]
    vals = p2_values(TRI_GAUSS6_BARY, TRI_EDGES)
    m, r = len(tri), len(TRI_GAUSS6_W)
    return [FacetBatch(dofs, mesh.boundary_faces, values=np.broadcast_to(vals, (m,) + vals.shape).copy(),
                       weights=area[:, None] * TRI_GAUSS6_W[None, :], points=np.einsum("rc,mcd->mrd", TRI_GAUSS6_BARY, x),
                       normals=np.repeat(nrm[:, None, :], r, axis=1))]
