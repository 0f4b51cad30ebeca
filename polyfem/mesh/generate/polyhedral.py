"""Polyhedral meshes of a user's geometry: the dual of a tetrahedral mesh of a closed surface.

The dual has one polyhedron per vertex of the tetrahedral mesh (the tetrahedra of the
volume inside the surface come from fTetWild, :func:`~polyfem.mesh.generate.tetrahedralize`).
Its faces are the duals of the edges: around an interior edge ab the loop through the
centroids of the tetrahedra at the edge (in the order they turn about a → b), around a
boundary edge the same chain closed on the surface by the centroids of the two boundary
triangles at the edge and the edge's midpoint. The cells of boundary vertices are cut at
the surface: every boundary triangle abc adds three planar quadrilaterals (a, m_ab, c_abc,
m_ca) to the cells of its corners. The cells tile the volume of the tetrahedral mesh, their
union's boundary is its surface, and two cells share the dual face of their edge (a
conforming mesh). Interior dual faces are in general not planar, boundary faces are.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from polyfem.errors import MeshError
from polyfem.mesh.generate.tetrahedralize import tetrahedralize
from polyfem.mesh.io import read_mesh
from polyfem.mesh.mesh import CellLoops, Mesh
from polyfem.mesh.ragged import Ragged
from polyfem.mesh.tags import NO_TAG, set_facet_tags

# the six edges and, per edge, the two other vertices of a tetrahedron (a, b, c, d)
_EDGES = np.array([[0, 1], [0, 2], [0, 3], [1, 2], [1, 3], [2, 3]])
_OTHER = np.array([[2, 3], [1, 3], [1, 2], [0, 3], [0, 2], [0, 1]])


def _spread(starts: np.ndarray, counts: np.ndarray) -> np.ndarray:
    """starts[i] + 0..counts[i]-1 for every i, concatenated."""
    return np.repeat(starts, counts) + (np.arange(counts.sum()) - np.repeat(np.cumsum(counts) - counts, counts))


def tet_dual(tets: Mesh, facet_tags: np.ndarray | None = None) -> Mesh:
    """The polyhedral dual of a tetrahedral mesh (see the module docstring).

    Parameters
    ----------
    tets : Mesh
        A volume mesh of tetrahedra whose boundary is a manifold surface.
    facet_tags : (n_faces,) int array, optional
        Tags of the tetrahedral mesh's faces; the boundary quadrilaterals of the dual take
        the tag of the triangle they lie in.

    Returns
    -------
    Mesh
        One cell per vertex of ``tets`` (cell i is the dual of vertex i); its vertices are
        the tetrahedra's centroids, then the boundary triangles' centroids, the boundary
        edges' midpoints and the boundary vertices. ``point_data["dual_of"]`` gives, per
        vertex, the tetrahedron, triangle, edge or vertex of ``tets`` it comes from as
        ``(dimension, index)`` rows (3: a tetrahedron, 2: a face, 1: an edge, 0: a vertex).
    """
    if tets.kind != "volume" or np.any(tets.cell_types != "tetra"):
        raise MeshError("tet_dual needs a mesh of tetrahedra")
    p = tets.points
    T = tets.cell_vertices.values.reshape(-1, 4)
    nT, nv = len(T), tets.n_vertices
    # (edge, tet) incidences: the edge id and the tet's two other vertices
    a, b = T[:, _EDGES[:, 0]].ravel(), T[:, _EDGES[:, 1]].ravel()
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    c, d = T[:, _OTHER[:, 0]].ravel(), T[:, _OTHER[:, 1]].ravel()
    tet = np.repeat(np.arange(nT), 6)
    edge = tets.edge_index(lo, hi)
    ne = tets.n_edges
    # the angle of every tet's centroid (and of its two faces' third vertices) about lo -> hi
    axis = p[tets.edges[:, 1]] - p[tets.edges[:, 0]]
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    ref = np.where(np.abs(axis[:, [0]]) < 0.9, np.array([[1.0, 0, 0]]), np.array([[0, 1.0, 0]]))
    r1 = np.cross(axis, ref)
    r1 /= np.linalg.norm(r1, axis=1, keepdims=True)
    r2 = np.cross(axis, r1)
    centroid = p[T].mean(axis=1)

    def angle(x, e):
        w = x - p[tets.edges[e, 0]]
        return np.arctan2(np.einsum("ij,ij->i", w, r2[e]), np.einsum("ij,ij->i", w, r1[e]))

    ang = angle(centroid[tet], edge)
    # the boundary triangles at the edge, and where the chain of a boundary edge starts: at
    # the tet whose boundary face lies clockwise of its centroid
    nf = tets.n_faces
    on_b = np.zeros(nf, dtype=bool)
    on_b[tets.boundary_faces] = True
    fkey = _face_ids(tets)
    f_c, f_d = fkey(lo, hi, c), fkey(lo, hi, d)  # the faces (lo, hi, c) and (lo, hi, d) of the tet

    def wrap(x):
        return (x + np.pi) % (2 * np.pi) - np.pi

    cw_c = wrap(angle(p[c], edge) - ang) < 0  # face (lo, hi, c) is on the clockwise side
    cw_face = np.where(cw_c, f_c, f_d)
    ccw_face = np.where(cw_c, f_d, f_c)
    first = on_b[cw_face]
    # order the tets about every edge; a boundary edge's chain from its first tet
    order = np.lexsort((ang, edge))
    e_s = edge[order]
    start = np.r_[0, np.flatnonzero(np.diff(e_s)) + 1]
    count = np.diff(np.r_[start, len(e_s)])
    seg = np.repeat(np.arange(len(start)), count)
    rank = np.arange(len(e_s)) - start[seg]
    boundary_edge = np.zeros(ne, dtype=bool)
    boundary_edge[e_s[start]] = np.add.reduceat(first[order], start) > 0
    f_rank = np.zeros(len(start), dtype=np.int64)
    fsel = np.flatnonzero(first[order])
    f_rank[seg[fsel]] = rank[fsel]
    rot = (rank - f_rank[seg]) % count[seg]
    order = order[np.lexsort((rot, e_s))]
    # vertices of the dual: tet centroids, boundary face centroids, boundary edge midpoints,
    # boundary vertices
    bfaces = tets.boundary_faces
    bf_id = np.full(nf, -1, dtype=np.int64)
    bf_id[bfaces] = nT + np.arange(len(bfaces))
    bedges = np.flatnonzero(boundary_edge)
    be_id = np.full(ne, -1, dtype=np.int64)
    be_id[bedges] = nT + len(bfaces) + np.arange(len(bedges))
    bverts = np.unique(tets.edges[bedges])
    bv_id = np.full(nv, -1, dtype=np.int64)
    bv_id[bverts] = nT + len(bfaces) + len(bedges) + np.arange(len(bverts))
    floops = tets.faces.values.reshape(-1, 3)
    pts = np.concatenate([centroid, p[floops[bfaces]].mean(axis=1), p[tets.edges[bedges]].mean(axis=1), p[bverts]])
    # the dual faces of the edges: per edge its tets in order; boundary edges add
    # (midpoint, first triangle centroid) before and (last triangle centroid) after
    e_o = edge[order]
    estart = np.r_[0, np.flatnonzero(np.diff(e_o)) + 1]
    ecount = np.diff(np.r_[estart, len(e_o)])
    eid = e_o[estart]
    isb = boundary_edge[eid]
    extra = np.where(isb, 3, 0)
    length = ecount + extra
    loop_off = np.r_[0, np.cumsum(length)]
    vals = np.empty(loop_off[-1], dtype=np.int64)
    body = np.repeat(loop_off[:-1] + np.where(isb, 2, 0), ecount) + (np.arange(len(e_o)) - np.repeat(estart, ecount))
    vals[body] = tet[order]
    bi = np.flatnonzero(isb)
    vals[loop_off[bi]] = be_id[eid[bi]]
    vals[loop_off[bi] + 1] = bf_id[cw_face[order][estart[bi]]]
    vals[loop_off[bi + 1] - 1] = bf_id[ccw_face[order][estart[bi] + ecount[bi] - 1]]
    if np.any(vals < 0):
        raise MeshError("tet_dual: the boundary of the tetrahedral mesh is not a manifold surface (an edge with more "
                        "than two boundary triangles)")
    loops = Ragged(vals, loop_off)
    ends = tets.edges[eid]
    # boundary quadrilaterals: per boundary triangle (u, v, w) and corner u:
    # (u, m_uv, c, m_wu), in the triangle's outward orientation
    bl = floops[bfaces]
    sign = _outward(tets)[bfaces]
    bl = np.where(sign[:, None] > 0, bl, bl[:, ::-1])
    quads, qcell, qtri = [], [], []
    for k in range(3):
        u, v, w = bl[:, k], bl[:, (k + 1) % 3], bl[:, (k + 2) % 3]
        quads.append(np.stack([bv_id[u], be_id[tets.edge_index(u, v)], bf_id[bfaces], be_id[tets.edge_index(w, u)]], 1))
        qcell.append(u)
        qtri.append(bfaces)
    quads, qcell, qtri = np.concatenate(quads), np.concatenate(qcell), np.concatenate(qtri)
    if np.any(quads < 0):
        raise MeshError("tet_dual: a boundary triangle's edge is not a boundary edge (the surface is not manifold)")
    # every dual face of an edge (lo, hi) turns about lo -> hi: outward for lo, inward for hi
    faces = Ragged(np.concatenate([loops.values, loops.reversed_rows(np.ones(len(loops), bool)).values,
                                   quads.ravel()]),
                   np.r_[0, np.cumsum(np.concatenate([loops.lengths, loops.lengths, np.full(len(quads), 4)]))])
    owner = np.concatenate([ends[:, 0], ends[:, 1], qcell])
    by = np.argsort(owner, kind="stable")
    dual = Mesh(pts, cells=CellLoops(Mesh._subset(faces, by), owner[by]), source=tets.source)
    dual.point_data["dual_of"] = np.concatenate([
        np.column_stack([np.full(nT, 3), np.arange(nT)]), np.column_stack([np.full(len(bfaces), 2), bfaces]),
        np.column_stack([np.full(len(bedges), 1), bedges]), np.column_stack([np.zeros(len(bverts), int), bverts])])
    if facet_tags is not None:
        _carry_tags(dual, quads, facet_tags[qtri])
    return dual


def _face_ids(tets: Mesh):
    """A function (a, b, c) -> the id of the triangle {a, b, c} of the mesh."""
    f = np.sort(tets.faces.values.reshape(-1, 3), axis=1)
    n = np.int64(tets.n_vertices)
    key = (f[:, 0] * n + f[:, 1]) * n + f[:, 2]
    order = np.argsort(key)
    keys = key[order]

    def lookup(a, b, c):
        s = np.sort(np.stack([a, b, c], 1), axis=1)
        k = (s[:, 0] * n + s[:, 1]) * n + s[:, 2]
        pos = np.minimum(np.searchsorted(keys, k), len(keys) - 1)
        return np.where(keys[pos] == k, order[pos], -1)

    return lookup


def _outward(tets: Mesh) -> np.ndarray:
    """(n_faces,) +1 where a boundary face's stored loop points out of the mesh, −1 else."""
    out = np.zeros(tets.n_faces, dtype=np.int64)
    sel = np.isin(tets.cells.values, tets.boundary_faces)
    out[tets.cells.values[sel]] = tets.cell_face_signs[sel]
    return out


def _carry_tags(dual: Mesh, quads: np.ndarray, tags: np.ndarray) -> None:
    """The boundary quadrilaterals' tags as the dual's facet tags."""
    keep = tags != NO_TAG
    if not keep.any():
        return
    set_facet_tags(dual, Ragged(quads[keep].ravel(), np.arange(0, 4 * keep.sum() + 1, 4)), tags[keep],
                   "the surface's tags")


def polyhedral_mesh(surface, edge_length: float | None = None, method: str = "dual", **opts) -> Mesh:
    """A polyhedral mesh of the volume inside a closed triangle surface.

    Parameters
    ----------
    surface : Mesh, path or (points, triangles)
        A closed triangle surface (see :func:`~polyfem.mesh.generate.tetrahedralize`).
    edge_length : float, optional
        The tetrahedra's target edge length (absolute; default 5 % of the bounding-box
        diagonal); the polyhedra are about twice as wide.
    method : "dual"
        The dual of the tetrahedral mesh, cut at the surface (:func:`tet_dual`).
    **opts
        Passed to fTetWild.

    Returns
    -------
    Mesh
        The polyhedra; the cell tags of the surface (e.g. OBJ groups) become the boundary
        tags of the faces that lie in the tagged triangles (the nearest surface triangle of
        every boundary triangle of the tetrahedra), with the surface's tag names.

    Examples
    --------
    >>> from polyfem.mesh.generate import generate
    >>> from polyfem.mesh.generate.polyhedral import polyhedral_mesh
    >>> cells = polyhedral_mesh(generate("sphere_triangles", 2), edge_length=0.3)
    >>> bool(abs(cells.cell_volumes.sum() - 4 / 3 * 3.14159) < 0.3)
    True
    """
    if method != "dual":
        raise MeshError(f"polyhedral: unknown method {method!r} (available: dual)")
    if isinstance(surface, (str, Path)):
        surface = read_mesh(surface)
    tets = tetrahedralize(surface, edge_length=edge_length, **opts)
    tags = None
    if isinstance(surface, Mesh) and surface.cell_tags is not None:
        tags = _surface_tags(surface, tets)
    dual = tet_dual(tets, tags)
    if isinstance(surface, Mesh):
        dual.tag_names = {n: (2, i) for n, (d, i) in surface.tag_names.items() if d == 2}
        dual.source = surface.source
    return dual


def _surface_tags(surface: Mesh, tets: Mesh) -> np.ndarray:
    """(n_faces,) of ``tets``: on its boundary triangles the cell tag of the nearest
    triangle of ``surface`` (by centroid; fTetWild keeps the surface within its envelope)."""
    out = np.full(tets.n_faces, NO_TAG, dtype=np.int64)
    bf = tets.boundary_faces
    mine = tets.points[tets.faces.values.reshape(-1, 3)[bf]].mean(axis=1)
    f = surface.faces
    theirs = np.stack([np.bincount(f.row_of, surface.points[f.values][:, k]) for k in range(3)], 1) / f.lengths[:, None]
    _, nearest = cKDTree(theirs).query(mine)
    out[bf] = surface.cell_tags[nearest]
    return out
