"""Closed surface meshes: the unit sphere (subdivided icosahedra, closed or a cap,
cube-sphere quads and chevrons, Goldberg hexagons, spherical Voronoi cells) and a torus."""

from __future__ import annotations

import numpy as np

from polyfem.errors import MeshError
from polyfem.lazy import lazy_module
from polyfem.mesh.generate.common import check_n
from polyfem.mesh.generate.square import concave_square, quad_square
from polyfem.mesh.mesh import Mesh, unique_rows
from polyfem.mesh.ragged import Ragged, unique

spatial = lazy_module("scipy.spatial")  # loaded on first use (start-up of the polyfem command)


_ICO_PHI = (1 + 5**0.5) / 2


def triangle_sphere(level: int = 2, cap: float | None = None) -> Mesh:
    """Unit sphere: an icosahedron subdivided ``level`` times (20 * 4^level triangles),
    vertices projected to the sphere. With ``cap``, only the faces whose centroid has
    z > cap are kept (an open surface with a boundary circle)."""
    if level < 0:
        raise MeshError(f"triangle_sphere: level must be >= 0, got {level}")
    p = _ICO_PHI
    v = np.array(
        [[-1, p, 0], [1, p, 0], [-1, -p, 0], [1, -p, 0], [0, -1, p], [0, 1, p],
         [0, -1, -p], [0, 1, -p], [p, 0, -1], [p, 0, 1], [-p, 0, -1], [-p, 0, 1]], dtype=float)
    f = np.array(
        [[0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11], [1, 5, 9], [5, 11, 4], [11, 10, 2],
         [10, 7, 6], [7, 1, 8], [3, 9, 4], [3, 4, 2], [3, 2, 6], [3, 6, 8], [3, 8, 9], [4, 9, 5],
         [2, 4, 11], [6, 2, 10], [8, 6, 7], [9, 8, 1]])
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    for _ in range(level):
        e = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
        key = np.sort(e, axis=1)
        first, inv, _ = unique_rows(key)
        mids = v[key[first, 0]] + v[key[first, 1]]
        mids /= np.linalg.norm(mids, axis=1, keepdims=True)
        m = inv.reshape(3, -1).T + len(v)  # midpoints of edges 01, 12, 20
        v = np.concatenate([v, mids])
        f = np.concatenate([
            np.stack([f[:, 0], m[:, 0], m[:, 2]], 1), np.stack([f[:, 1], m[:, 1], m[:, 0]], 1),
            np.stack([f[:, 2], m[:, 2], m[:, 1]], 1), m])
    if cap is not None:
        f = f[v[f].mean(axis=1)[:, 2] > cap]
        used = unique(f)
        remap = np.full(len(v), -1)
        remap[used] = np.arange(len(used))
        v, f = v[used], remap[f]
    return Mesh(v, f)


# ----------------------------------------------------------------------------- spheres
_CUBE_FACES = [  # origin, du, dv with du x dv pointing out of the cube
    ((-1, -1, 1), (2, 0, 0), (0, 2, 0)), ((-1, -1, -1), (0, 2, 0), (2, 0, 0)),
    ((1, -1, -1), (0, 2, 0), (0, 0, 2)), ((-1, -1, -1), (0, 0, 2), (0, 2, 0)),
    ((-1, 1, -1), (0, 0, 2), (2, 0, 0)), ((-1, -1, -1), (2, 0, 0), (0, 0, 2)),
]


def _merge_vertices(points, faces: Ragged, tol=1e-9):
    key = np.round(points / tol).astype(np.int64)
    first, inv, _ = unique_rows(key)
    return points[first], Ragged(inv[faces.values], faces.offsets)


def _cube_sphere(planar: Mesh) -> Mesh:
    """Map a mesh of the unit square onto the six faces of a cube and project it to the
    unit sphere (equal-angle map); shared cube edges are merged."""
    uv = planar.points
    t = np.tan(np.pi / 4 * (2 * uv - 1))  # equal-angle: even cells
    uv = (t + 1) / 2
    pts, rows = [], []
    base = 0
    for o, du, dv in _CUBE_FACES:
        p = np.asarray(o, float) + uv[:, :1] * np.asarray(du, float) + uv[:, 1:] * np.asarray(dv, float)
        pts.append(p)
        rows.append(Ragged(planar.faces.values + base, planar.faces.offsets))
        base += len(p)
    P = np.concatenate(pts)
    vals = np.concatenate([r.values for r in rows])
    lens = np.concatenate([r.lengths for r in rows])
    off = np.zeros(len(lens) + 1, dtype=np.int64)
    np.cumsum(lens, out=off[1:])
    P, faces = _merge_vertices(P, Ragged(vals, off))
    used = unique(faces.values)
    remap = np.full(len(P), -1)
    remap[used] = np.arange(len(used))
    P = P[used]
    P /= np.linalg.norm(P, axis=1, keepdims=True)
    return Mesh(P, Ragged(remap[faces.values], faces.offsets))


def quad_sphere(n: int) -> Mesh:
    """Unit sphere of 6 n² quadrilaterals (equal-angle cube sphere)."""
    check_n(n)
    return _cube_sphere(quad_square(n))


def concave_sphere(n: int, depth: float = 0.25) -> Mesh:
    """Unit sphere of 6 n² non-convex hexagons: the chevrons of :func:`concave_square` on
    every cube face, projected."""
    check_n(n)
    return _cube_sphere(concave_square(n, depth, all_sides=True))


def hex_sphere(level: int = 2) -> Mesh:
    """Unit sphere of hexagons and 12 pentagons: the dual of ``triangle_sphere(level)``
    (a Goldberg polyhedron), projected."""
    tri = triangle_sphere(level)
    f = tri.faces.values.reshape(-1, 3)
    c = tri.points[f].mean(axis=1)
    c /= np.linalg.norm(c, axis=1, keepdims=True)
    # the faces around every vertex, sorted counter-clockwise seen from outside
    v = f.ravel()
    face = np.repeat(np.arange(len(f)), 3)
    nrm = tri.points[v]
    ref = np.where(np.abs(nrm[:, 2:3]) < 0.9, np.array([[0, 0, 1.0]]), np.array([[1.0, 0, 0]]))
    e1 = np.cross(ref, nrm)
    e1 /= np.linalg.norm(e1, axis=1, keepdims=True)
    e2 = np.cross(nrm, e1)
    d = c[face] - tri.points[v]
    ang = np.arctan2(np.einsum("ij,ij->i", d, e2), np.einsum("ij,ij->i", d, e1))
    order = np.lexsort((ang, v))
    counts = np.bincount(v, minlength=tri.n_vertices)
    off = np.zeros(tri.n_vertices + 1, dtype=np.int64)
    np.cumsum(counts, out=off[1:])
    return Mesh(c, Ragged(face[order], off))


def voronoi_sphere(cells: int, seed: int = 0, lloyd: int = 10) -> Mesh:
    """Unit sphere of the spherical Voronoi cells of ``cells`` random points, after ``lloyd``
    relaxation steps (points moved to their cells' normalized vertex means)."""

    if cells < 4:
        raise MeshError(f"voronoi_sphere needs at least 4 cells, got {cells}")
    rng = np.random.default_rng(seed)
    p = rng.normal(size=(cells, 3))
    p /= np.linalg.norm(p, axis=1, keepdims=True)
    for it in range(lloyd + 1):
        sv = spatial.SphericalVoronoi(p, radius=1.0, threshold=1e-10)
        sv.sort_vertices_of_regions()
        loops = Ragged.from_rows(sv.regions)
        if it == lloyd:
            break
        c = np.stack([np.bincount(loops.row_of, sv.vertices[loops.values, i]) for i in range(3)], 1)
        p = c / np.linalg.norm(c, axis=1, keepdims=True)
    verts, loops = _merge_vertices(sv.vertices, loops, tol=1e-10)
    keep = loops.values != loops.values[loops.next_index]
    counts = np.bincount(loops.row_of[keep], minlength=len(loops))
    off = np.zeros(len(loops) + 1, dtype=np.int64)
    np.cumsum(counts, out=off[1:])
    verts = verts / np.linalg.norm(verts, axis=1, keepdims=True)
    loops = Ragged(loops.values[keep], off)
    # orient every cell counter-clockwise seen from outside (vector area along the centre)
    a = verts[loops.values]
    b = verts[loops.values[loops.next_index]]
    cr = np.cross(a, b)
    va = np.stack([np.bincount(loops.row_of, cr[:, i], minlength=len(loops)) for i in range(3)], 1)
    cen = np.stack([np.bincount(loops.row_of, a[:, i], minlength=len(loops)) for i in range(3)], 1)
    return Mesh(verts, loops.reversed_rows(np.einsum("ij,ij->i", va, cen) < 0))


def torus_surface(n: int, major: float = 1.0, minor: float = 0.4) -> Mesh:
    """Closed triangulated torus (genus 1) about the z axis: 3n x n grid quads in the
    (around, tube) angles, each split in two (6 n² triangles)."""
    check_n(n)
    if not 0 < minor < major:
        raise MeshError(f"torus_surface: need 0 < minor < major, got minor={minor}, major={major}")
    if n < 3:
        raise MeshError(f"torus_surface needs n >= 3, got {n}")
    nu, nv = 3 * n, n
    u, v = np.meshgrid(np.arange(nu) * 2 * np.pi / nu, np.arange(nv) * 2 * np.pi / nv, indexing="ij")
    rr = major + minor * np.cos(v)
    pts = np.stack([rr * np.cos(u), rr * np.sin(u), minor * np.sin(v)], axis=-1).reshape(-1, 3)
    i, j = np.meshgrid(np.arange(nu), np.arange(nv), indexing="ij")
    a = i * nv + j
    b = ((i + 1) % nu) * nv + j
    c = ((i + 1) % nu) * nv + (j + 1) % nv
    d = i * nv + (j + 1) % nv
    tri = np.concatenate([np.stack([a, b, c], -1).reshape(-1, 3), np.stack([a, c, d], -1).reshape(-1, 3)])
    return Mesh(pts, faces=tri)
