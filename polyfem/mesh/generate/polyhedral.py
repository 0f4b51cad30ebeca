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

from polyfem.errors import MeshError
from polyfem.lazy import import_held, lazy_module
from polyfem.mesh.generate.tetrahedralize import tetrahedralize
from polyfem.mesh.generate.voronoi3d import voronoi_cells, voronoi_diagram
from polyfem.mesh.io import read_mesh
from polyfem.mesh.mesh import CellLoops, Mesh
from polyfem.mesh.ragged import Ragged, spread
from polyfem.mesh.tags import NO_TAG, set_facet_tags

spatial = lazy_module("scipy.spatial")  # loaded on first use (start-up of the polyfem command)

# the six edges and, per edge, the two other vertices of a tetrahedron (a, b, c, d)
_EDGES = np.array([[0, 1], [0, 2], [0, 3], [1, 2], [1, 3], [2, 3]])
_OTHER = np.array([[2, 3], [1, 3], [1, 2], [0, 3], [0, 2], [0, 1]])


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
    body = spread(loop_off[:-1] + np.where(isb, 2, 0), ecount)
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


def polyhedral_mesh(surface, edge_length: float | None = None, method: str = "dual", seed: int = 0, **opts) -> Mesh:
    """A polyhedral mesh of the volume inside a closed triangle surface.

    Parameters
    ----------
    surface : Mesh, path or (points, triangles)
        A closed triangle surface (see :func:`~polyfem.mesh.generate.tetrahedralize`).
    edge_length : float, optional
        ``dual``: the tetrahedra's target edge length (absolute; default 5 % of the
        bounding-box diagonal); the polyhedra are about twice as wide. ``voronoi``: the
        cells' mean width (required).
    method : "dual" or "voronoi"
        The dual of the tetrahedral mesh, cut at the surface (:func:`tet_dual`), or Voronoi
        cells of seeds inside, bounded by the surface's tangent planes
        (:func:`voronoi_polyhedra`).
    seed : int
        ``voronoi``: the random seed of the seeds.
    **opts
        ``dual``: passed to fTetWild (``simplify``, ``epsilon``, ...).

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
    if method not in ("dual", "voronoi"):
        raise MeshError(f"polyhedral: unknown method {method!r} (available: dual, voronoi)")
    if isinstance(surface, (str, Path)):
        surface = read_mesh(surface)
    if method == "voronoi":
        if edge_length is None or not isinstance(surface, Mesh):
            raise MeshError("polyhedral: method voronoi needs a surface Mesh and the cell size (edge_length)")
        cells = voronoi_polyhedra(surface, edge_length, seed=seed)
        if surface.cell_tags is not None:
            cells.facet_tags = _surface_tags(surface, cells)
        cells.tag_names = {n: (2, i) for n, (d, i) in surface.tag_names.items() if d == 2}
        cells.source = surface.source
        return cells
    tets = tetrahedralize(surface, edge_length=edge_length, **opts)
    tags = None
    if isinstance(surface, Mesh) and surface.cell_tags is not None:
        tags = _surface_tags(surface, tets)
    dual = tet_dual(tets, tags)
    if isinstance(surface, Mesh):
        dual.tag_names = {n: (2, i) for n, (d, i) in surface.tag_names.items() if d == 2}
        dual.source = surface.source
    return dual


def _surface_tags(surface: Mesh, mesh: Mesh) -> np.ndarray:
    """(n_faces,) of a volume ``mesh``: on its boundary faces the cell tag of the surface
    face whose centroid is nearest to theirs (fTetWild keeps the surface within its
    envelope; Voronoi cells end in its tangent planes), untagged elsewhere."""
    out = np.full(mesh.n_faces, NO_TAG, dtype=np.int64)
    bf = mesh.boundary_faces
    _, nearest = spatial.cKDTree(surface.face_centroids).query(mesh.face_centroids[bf])
    out[bf] = surface.cell_tags[nearest]
    return out


def voronoi_polyhedra(surface: Mesh, size: float, seed: int = 0, lloyd: int = 5) -> Mesh:
    """Voronoi polyhedra of seeds inside a closed triangle surface, bounded by the surface's
    tangent planes: every seed near the surface is reflected across the tangent plane at its
    nearest surface point, so that the bisector between a seed and its image — a face of its
    cell — is that plane (the reflection construction of PolyMesher, Talischi, Paulino,
    Pereira & Menezes 2012, in 3D). The cells' boundary faces approximate the surface to
    O(size²) where it is smooth; features thinner than the cell size are not resolved.

    Parameters
    ----------
    surface : Mesh
        A closed, consistently oriented triangle surface.
    size : float
        The cells' mean width: about volume / size³ seeds.
    seed : int
        Random seed of the initial points.
    lloyd : int
        Lloyd steps (every seed moved to the mean of its cell's Voronoi vertices).

    Returns
    -------
    Mesh
        The cells; their boundary faces lie in the tangent planes (``boundary_faces``).
    """
    pv = import_held("pyvista")  # a Ctrl-C during VTK's import would leave it half-built

    if surface.kind != "surface" or np.any(surface.face_degrees != 3) or len(surface.boundary_vertices):
        raise MeshError("voronoi polyhedra need a closed triangle surface")
    tri = surface.faces.values.reshape(-1, 3)
    p = surface.points
    x = p[tri]
    cr = np.cross(x[:, 1] - x[:, 0], x[:, 2] - x[:, 0])
    volume = np.einsum("ij,ij->i", x[:, 0], cr).sum() / 6
    if volume < 0:  # inward: flip to outward normals
        tri, cr, volume = tri[:, ::-1], -cr, -volume
    poly = pv.PolyData(np.asarray(p), np.column_stack([np.full(len(tri), 3), tri]).ravel())
    rng = np.random.default_rng(seed)

    def distance(q):  # signed distance to the surface, negative inside
        d = pv.PolyData(np.asarray(q, dtype=float)).compute_implicit_distance(poly)["implicit_distance"]
        return np.asarray(d)

    # surface samples with their outward normals: the nearest one stands for the closest point
    area = 0.5 * np.linalg.norm(cr, axis=1)
    k = np.maximum(1, np.ceil(area / (size / 6) ** 2).astype(np.int64))
    owner = np.repeat(np.arange(len(tri)), k)
    u, v = rng.random(len(owner)), rng.random(len(owner))
    flip = u + v > 1
    u, v = np.where(flip, 1 - u, u), np.where(flip, 1 - v, v)
    xs = x[owner]
    samples = xs[:, 0] + u[:, None] * (xs[:, 1] - xs[:, 0]) + v[:, None] * (xs[:, 2] - xs[:, 0])
    normals = (cr / np.linalg.norm(cr, axis=1, keepdims=True))[owner]
    tree = spatial.cKDTree(samples)
    lo, hi = p.min(axis=0), p.max(axis=0)
    n = max(2, int(round(volume / size**3)))
    seeds = np.zeros((0, 3))
    while len(seeds) < n:  # rejection sampling of the interior, away from the surface
        cand = lo + rng.random((4 * n, 3)) * (hi - lo)
        seeds = np.concatenate([seeds, cand[distance(cand) < -0.25 * size]])[:n]
    # far images bound the diagram; no cell may reach them
    g = np.arange(lo.min() - 6 * size, hi.max() + 6 * size + 1e-12, 3 * size)
    guard = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    guard = guard[distance(guard) > 4 * size]
    for step in range(lloyd + 1):
        d = distance(seeds)
        near = np.flatnonzero(d > -2.5 * size)
        _, j = tree.query(seeds[near])
        s_n = normals[j]
        off = np.einsum("ij,ij->i", seeds[near] - samples[j], s_n)
        images = seeds[near] - 2 * off[:, None] * s_n
        images = images[distance(images) > 0]  # an image inside (a thin part) would cut the interior
        allp = np.concatenate([seeds, images, guard])
        diagram = voronoi_diagram(allp, len(seeds))
        if step == lloyd:
            break
        moved = diagram.cell_means()
        ok = (distance(moved) < -0.1 * size) & np.isfinite(moved).all(axis=1)
        seeds = np.where(ok[:, None], moved, seeds)
    own = diagram.pairs
    reach = (own[:, 0] < len(seeds)) & (own[:, 1] >= len(seeds) + len(images)) | \
            (own[:, 1] < len(seeds)) & (own[:, 0] >= len(seeds) + len(images))
    if reach.any():
        raise MeshError(f"voronoi polyhedra: a cell reaches past the surface (the surface has parts thinner than the "
                        f"cell size {size:g}); use a smaller size or method: dual")
    return voronoi_cells(diagram)
