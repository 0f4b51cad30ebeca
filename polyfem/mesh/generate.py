"""Mesh generators for the benchmark families (deterministic by seed, any level).

Unit square: structured and irregular triangles, quads, Lloyd-relaxed Voronoi polygons,
concave (chevron) polygons. Unit cube: structured tetrahedra, hexahedra, pyramids, prisms,
truncated octahedra (body-centred cubic Voronoi cells) and clipped Voronoi polyhedra.
Unit sphere: subdivided icosahedra (closed, or a cap), cube-sphere quads, chevrons,
Goldberg hexagons, spherical Voronoi cells. Unit ball: cube-sphere hexahedra, fTetWild
tetrahedra. :func:`perturb` moves interior vertices (non-planar faces), and
:func:`tetrahedralize` fills any closed triangle surface with tetrahedra (pytetwild).

:func:`generate` maps a family name and a refinement level to a mesh; each level halves
the mesh size (4x the cells in 2D, 8x in 3D).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from polyfem.errors import MeshError
from polyfem.mesh.mesh import CellLoops, Mesh, unique_rows
from polyfem.mesh.ragged import Ragged, unique


def _grid_points(n: int, dim: int) -> np.ndarray:
    t = np.linspace(0.0, 1.0, n + 1)
    g = np.meshgrid(*([t] * dim), indexing="ij")
    return np.stack([c.ravel() for c in g], axis=1)


def _jitter(points, h, amount, seed):
    """Move interior points by up to ``amount * h`` in each coordinate."""
    if amount <= 0:
        return points
    rng = np.random.default_rng(seed)
    p = points.copy()
    interior = np.all((p > 1e-12) & (p < 1 - 1e-12), axis=1)
    p[interior] += (rng.random((interior.sum(), p.shape[1])) - 0.5) * 2 * amount * h
    return p


def quad_square(n: int, jitter: float = 0.0, seed: int = 0) -> Mesh:
    """Unit square split into ``n x n`` quadrilaterals (interior vertices moved by up to
    ``jitter * h``)."""
    _check_n(n)
    idx = np.arange((n + 1) ** 2).reshape(n + 1, n + 1)  # idx[i, j]: x = i/n, y = j/n
    a = idx[:-1, :-1].ravel()
    b = idx[1:, :-1].ravel()
    c = idx[1:, 1:].ravel()
    d = idx[:-1, 1:].ravel()
    pts = _jitter(_grid_points(n, 2), 1.0 / n, jitter, seed)
    return Mesh(pts, np.stack([a, b, c, d], axis=1))


def triangle_square(n: int, jitter: float = 0.0, seed: int = 0) -> Mesh:
    """Unit square split into ``2 n^2`` right triangles (diagonals alternate direction)."""
    _check_n(n)
    idx = np.arange((n + 1) ** 2).reshape(n + 1, n + 1)
    a = idx[:-1, :-1]
    b = idx[1:, :-1]
    c = idx[1:, 1:]
    d = idx[:-1, 1:]
    alt = ((np.add.outer(np.arange(n), np.arange(n))) % 2 == 0)
    t1 = np.where(alt[..., None], np.stack([a, b, c], -1), np.stack([a, b, d], -1)).reshape(-1, 3)
    t2 = np.where(alt[..., None], np.stack([a, c, d], -1), np.stack([b, c, d], -1)).reshape(-1, 3)
    pts = _jitter(_grid_points(n, 2), 1.0 / n, jitter, seed)
    return Mesh(pts, np.concatenate([t1, t2]))


def irregular_triangle_square(n: int, seed: int = 0) -> Mesh:
    """Delaunay triangulation of about ``(n+1)^2`` points: jittered interior grid points and
    randomly spaced boundary points."""
    from scipy.spatial import Delaunay

    _check_n(n)
    rng = np.random.default_rng(seed)
    h = 1.0 / n
    t = np.linspace(0, 1, n + 1)[1:-1]
    if n > 1:
        xi, yi = np.meshgrid(t, t, indexing="ij")
        inner = np.stack([xi.ravel(), yi.ravel()], 1) + (rng.random(((n - 1) ** 2, 2)) - 0.5) * 0.6 * h
    else:
        inner = np.zeros((0, 2))
    s = np.sort(np.clip(t + (rng.random((4, n - 1)) - 0.5) * 0.6 * h, 1e-3, 1 - 1e-3), axis=1)
    z, o = np.zeros(n - 1), np.ones(n - 1)
    edges = [np.stack([s[0], z], 1), np.stack([o, s[1]], 1), np.stack([s[2], o], 1), np.stack([z, s[3]], 1)]
    corners = np.array([[0, 0], [1, 0], [1, 1], [0, 1.0]])
    pts = np.concatenate([corners, *edges, inner])
    tri = Delaunay(pts).simplices
    return Mesh(pts, tri)


def concave_square(n: int, depth: float = 0.25, all_sides: bool = False) -> Mesh:
    """Unit square tiled by ``n x n`` non-convex hexagons (chevrons).

    Each grid cell gets the midpoints of its two vertical edges as extra corners; interior
    midpoints are moved right by ``depth / n``, so every cell has a reflex corner on its left
    side. The boundary stays straight.
    """
    _check_n(n)
    if not 0 < depth < 0.5:
        raise MeshError(f"concave_square: depth must lie in (0, 0.5), got {depth}")
    idx = np.arange((n + 1) ** 2).reshape(n + 1, n + 1)
    grid = _grid_points(n, 2)
    nm = (n + 1) * n
    mid = np.arange(nm).reshape(n + 1, n) + len(grid)  # mid[i, j]: on the edge x=i/n, y in (j/n, (j+1)/n)
    ii, jj = np.meshgrid(np.arange(n + 1), np.arange(n), indexing="ij")
    mx = ii / n + np.where((ii > 0) & (ii < n), depth / n, 0.0)
    my = (jj + 0.5) / n
    pts = np.concatenate([grid, np.stack([mx.ravel(), my.ravel()], 1)])
    a = idx[:-1, :-1].ravel()
    b = idx[1:, :-1].ravel()
    c = idx[1:, 1:].ravel()
    d = idx[:-1, 1:].ravel()
    mr = mid[1:, :].ravel()
    ml = mid[:-1, :].ravel()
    if not all_sides:
        return Mesh(pts, np.stack([a, b, mr, c, d, ml], axis=1))
    # also a (straight) midpoint on the bottom and top sides: every side of the square then
    # carries the same points, so that squares can be glued along any side (cube spheres)
    xs = (np.arange(n) + 0.5) / n
    bottom = len(pts) + np.arange(n)
    top = len(pts) + n + np.arange(n)
    pts = np.concatenate([pts, np.stack([xs, np.zeros(n)], 1), np.stack([xs, np.ones(n)], 1)])
    ii, jj = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    i, j = ii.ravel(), jj.ravel()
    faces = []
    for f_a, f_b, f_mr, f_c, f_d, f_ml, fi, fj in zip(a, b, mr, c, d, ml, i, j):
        loop = [f_a] + ([bottom[fi]] if fj == 0 else []) + [f_b, f_mr, f_c] + ([top[fi]] if fj == n - 1 else []) + [f_d, f_ml]
        faces.append(loop)
    return Mesh(pts, faces)


def _voronoi_regions(seeds):
    """Voronoi cells of ``seeds`` clipped to the unit square (mirror trick), as a Ragged of
    counter-clockwise loops into the returned vertex array."""
    from scipy.spatial import Voronoi

    m = len(seeds)
    # mirror only the seeds near each side: their images bound the boundary cells
    for band in (min(1.0, 8.0 / math.sqrt(m)), 1.0):
        x, y = seeds[:, 0], seeds[:, 1]
        mirrored = [seeds]
        for near, img in ((x < band, np.stack([-x, y], 1)), (x > 1 - band, np.stack([2 - x, y], 1)),
                          (y < band, np.stack([x, -y], 1)), (y > 1 - band, np.stack([x, 2 - y], 1))):
            mirrored.append(img[near])
        vor = Voronoi(np.concatenate(mirrored))
        regions = [vor.regions[r] for r in vor.point_region[:m]]
        loops = Ragged.from_rows(regions)
        if not np.any(loops.values < 0):
            break
    else:
        raise MeshError("voronoi_square: an unbounded Voronoi region (seeds outside the square?)")
    if np.any(vor.vertices[unique(loops.values)] < -1e-9) or np.any(vor.vertices[unique(loops.values)] > 1 + 1e-9):
        raise MeshError("voronoi_square: a cell left the square (seeds too close to each other?)")
    verts = np.clip(vor.vertices, 0.0, 1.0)
    verts[np.abs(verts) < 1e-12] = 0.0
    verts[np.abs(verts - 1) < 1e-12] = 1.0
    # merge vertices that coincide up to round-off (cocircular mirrored seeds)
    key = np.round(verts / 1e-10).astype(np.int64)
    first, inv, _ = unique_rows(key)
    verts = verts[first]
    vals = inv[loops.values]
    # sort every loop counter-clockwise about its seed, then drop repeated corners
    ang = np.arctan2(verts[vals, 1] - seeds[loops.row_of, 1], verts[vals, 0] - seeds[loops.row_of, 0])
    order = np.lexsort((ang, loops.row_of))
    vals = vals[order]
    loops = Ragged(vals, loops.offsets)
    keep = vals != vals[loops.next_index]
    row = loops.row_of[keep]
    counts = np.bincount(row, minlength=m)
    off = np.zeros(m + 1, dtype=np.int64)
    np.cumsum(counts, out=off[1:])
    return verts, Ragged(vals[keep], off)


def _polygon_centroids(verts, loops: Ragged):
    a = verts[loops.values]
    b = verts[loops.values[loops.next_index]]
    cr = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    area = np.bincount(loops.row_of, cr) / 2
    cx = np.bincount(loops.row_of, (a[:, 0] + b[:, 0]) * cr) / (6 * area)
    cy = np.bincount(loops.row_of, (a[:, 1] + b[:, 1]) * cr) / (6 * area)
    return np.stack([cx, cy], 1)


def voronoi_square(cells: int, seed: int = 0, lloyd: int = 20) -> Mesh:
    """Voronoi polygons of ``cells`` random seeds in the unit square, clipped to it, after
    ``lloyd`` Lloyd relaxation steps (seeds moved to their cells' centroids)."""
    if cells < 2:
        raise MeshError(f"voronoi_square needs at least 2 cells, got {cells}")
    rng = np.random.default_rng(seed)
    seeds = rng.random((cells, 2)) * 0.98 + 0.01
    for _ in range(lloyd):
        verts, loops = _voronoi_regions(seeds)
        seeds = np.clip(_polygon_centroids(verts, loops), 1e-6, 1 - 1e-6)
    verts, loops = _voronoi_regions(seeds)
    used = unique(loops.values)
    remap = np.full(len(verts), -1)
    remap[used] = np.arange(len(used))
    return Mesh(verts[used], Ragged(remap[loops.values], loops.offsets))


def hex_cube(n: int, jitter: float = 0.0, seed: int = 0) -> Mesh:
    """Unit cube split into ``n^3`` hexahedra (VTK order)."""
    _check_n(n)
    idx = np.arange((n + 1) ** 3).reshape(n + 1, n + 1, n + 1)

    def c(di, dj, dk):
        return idx[di : n + di, dj : n + dj, dk : n + dk].ravel()

    hexes = np.stack([c(0, 0, 0), c(1, 0, 0), c(1, 1, 0), c(0, 1, 0), c(0, 0, 1), c(1, 0, 1), c(1, 1, 1), c(0, 1, 1)], 1)
    pts = _jitter(_grid_points(n, 3), 1.0 / n, jitter, seed)
    return Mesh(pts, cells=hexes)


def tet_cube(n: int, jitter: float = 0.0, seed: int = 0) -> Mesh:
    """Unit cube split into ``6 n^3`` tetrahedra (Kuhn/Freudenthal: every cube cut along its
    main diagonal, so neighbouring cubes match)."""
    _check_n(n)
    idx = np.arange((n + 1) ** 3).reshape(n + 1, n + 1, n + 1)

    def c(d):
        return idx[d[0] : n + d[0], d[1] : n + d[1], d[2] : n + d[2]].ravel()

    tets = []
    from itertools import permutations

    for perm in permutations(range(3)):
        p0 = np.zeros(3, dtype=int)
        p1 = p0.copy()
        p1[perm[0]] = 1
        p2 = p1.copy()
        p2[perm[1]] = 1
        tets.append(np.stack([c(p0), c(p1), c(p2), c(np.ones(3, dtype=int))], 1))
    pts = _jitter(_grid_points(n, 3), 1.0 / n, jitter, seed)
    t = np.concatenate(tets)
    # make every tetrahedron positively oriented (half of the Kuhn tets are not)
    x = pts[t]
    det = np.einsum("ij,ij->i", x[:, 1] - x[:, 0], np.cross(x[:, 2] - x[:, 0], x[:, 3] - x[:, 0]))
    t[det < 0] = t[det < 0][:, [0, 2, 1, 3]]
    return Mesh(pts, cells=t)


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


def _check_n(n):
    if int(n) != n or n < 1:
        raise MeshError(f"the subdivision count n must be a positive integer, got {n}")


# family name -> (domain, dimension of growth, builder(n_or_cells, seed, **opts), cells per n)
FAMILIES = {
    "triangles": ("unit_square", 2, lambda n, seed, **o: triangle_square(n, seed=seed, **o), lambda c: math.sqrt(c / 2)),
    "irregular_triangles": ("unit_square", 2, lambda n, seed, **o: irregular_triangle_square(n, seed=seed, **o), lambda c: math.sqrt(c / 2)),
    "quads": ("unit_square", 2, lambda n, seed, **o: quad_square(n, seed=seed, **o), math.sqrt),
    "concave": ("unit_square", 2, lambda n, seed, **o: concave_square(n, **o), math.sqrt),
    "voronoi": ("unit_square", 2, None, None),
    "tets": ("unit_cube", 3, lambda n, seed, **o: tet_cube(n, seed=seed, **o), lambda c: (c / 6) ** (1 / 3)),
    "hexes": ("unit_cube", 3, lambda n, seed, **o: hex_cube(n, seed=seed, **o), lambda c: c ** (1 / 3)),
    "sphere_triangles": ("unit_sphere", 2, None, None),
}


def generate(family: str, level: int = 0, *, cells: int | None = None, n: int | None = None, seed: int = 0, **opts) -> Mesh:
    """A mesh of a benchmark family at a refinement level.

    Parameters
    ----------
    family : str
        One of ``FAMILIES``: triangles, irregular_triangles, quads, concave, voronoi (unit
        square); tets, hexes (unit cube); sphere_triangles (``cap`` in opts),
        sphere_quads, sphere_concave, sphere_hexagons, sphere_voronoi (unit sphere);
        pyramids, prisms, truncated (cuboctahedra + corner tets), truncated_octahedra,
        voronoi_cube (unit cube); ball_hexes, ball_tets (unit ball).
    level : int
        Refinement level; every level halves the mesh size.
    cells : int, optional
        Approximate number of cells at level 0 (default 16 in 2D, 8 in 3D).
    n : int, optional
        Subdivisions per side at level 0 instead of ``cells`` (structured families).
    seed : int
        Random seed (voronoi, irregular_triangles, jitter).
    opts
        Family options: ``jitter`` (triangles, quads, tets, hexes), ``depth`` (concave),
        ``lloyd`` (voronoi), ``cap`` (sphere_triangles), ``core`` (ball_hexes), and for
        every family ``perturb``: move interior vertices by up to that fraction of the mean
        edge length (:func:`perturb`; non-planar faces).
    """
    amount = opts.pop("perturb", 0.0)
    mesh = _generate(family, level, cells=cells, n=n, seed=seed, **opts)
    return perturb(mesh, amount, seed) if amount else mesh


def _generate(family, level, *, cells, n, seed, **opts) -> Mesh:
    if family not in FAMILIES:
        from polyfem.suggest import hint

        raise MeshError(f"unknown mesh family {family!r}{hint(family, FAMILIES)} (available: {', '.join(FAMILIES)})")
    if level < 0:
        raise MeshError(f"level must be >= 0, got {level}")
    _, gdim, build, per = FAMILIES[family]
    if family == "voronoi":
        c0 = cells if cells is not None else (n * n if n else 16)
        return voronoi_square(int(c0) * 4**level, seed=seed, **opts)
    if family == "sphere_triangles":
        base = 0 if cells is None else max(0, round(math.log(max(cells, 20) / 20, 4)))
        return triangle_sphere(base + level, **opts)
    if family == "sphere_hexagons":
        base = 1 if cells is None else max(0, round(math.log(max(cells, 12) / 10, 4)))
        return hex_sphere(base + level, **opts)
    if family == "voronoi_cube":
        c0 = cells if cells is not None else 27
        return voronoi_cube(int(c0) * 8**level, seed=seed, **opts)
    if family == "sphere_voronoi":
        c0 = cells if cells is not None else 64
        return voronoi_sphere(int(c0) * 4**level, seed=seed, **opts)
    if n is None:
        c0 = cells if cells is not None else (16 if gdim == 2 else 8)
        n = max(1, round(per(c0)))
    return build(int(n) * 2**level, seed, **opts)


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
    _check_n(n)
    return _cube_sphere(quad_square(n))


def concave_sphere(n: int, depth: float = 0.25) -> Mesh:
    """Unit sphere of 6 n² non-convex hexagons: the chevrons of :func:`concave_square` on
    every cube face, projected."""
    _check_n(n)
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
    from scipy.spatial import SphericalVoronoi

    if cells < 4:
        raise MeshError(f"voronoi_sphere needs at least 4 cells, got {cells}")
    rng = np.random.default_rng(seed)
    p = rng.normal(size=(cells, 3))
    p /= np.linalg.norm(p, axis=1, keepdims=True)
    for it in range(lloyd + 1):
        sv = SphericalVoronoi(p, radius=1.0, threshold=1e-10)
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


FAMILIES.update({
    "sphere_quads": ("unit_sphere", 2, lambda n, seed, **o: quad_sphere(n, **o), lambda c: math.sqrt(c / 6)),
    "sphere_concave": ("unit_sphere", 2, lambda n, seed, **o: concave_sphere(n, **o), lambda c: math.sqrt(c / 6)),
    "sphere_hexagons": ("unit_sphere", 2, None, None),
    "sphere_voronoi": ("unit_sphere", 2, None, None),
})


# ----------------------------------------------------------------------------- polyhedra
def pyramid_cube(n: int, jitter: float = 0.0, seed: int = 0) -> Mesh:
    """Unit cube: every one of the n³ hexahedra split into 6 pyramids about its centre."""
    h = hex_cube(n, jitter=jitter, seed=seed)
    hexes = _hex_rows(n)
    centre = h.points[hexes].mean(axis=1)
    pts = np.concatenate([h.points, centre])
    apex = len(h.points) + np.arange(len(hexes))
    faces = [[0, 3, 2, 1], [4, 5, 6, 7], [0, 1, 5, 4], [1, 2, 6, 5], [2, 3, 7, 6], [3, 0, 4, 7]]
    pyr = np.concatenate([np.column_stack([hexes[:, f[::-1]], apex]) for f in faces])
    return Mesh(pts, cells=[("pyramid", pyr)])


def prism_cube(n: int, jitter: float = 0.0, seed: int = 0) -> Mesh:
    """Unit cube: every one of the n³ hexahedra split into 2 triangular prisms."""
    h = hex_cube(n, jitter=jitter, seed=seed)
    x = _hex_rows(n)
    w1 = x[:, [0, 1, 2, 4, 5, 6]]
    w2 = x[:, [0, 2, 3, 4, 6, 7]]
    return Mesh(h.points, cells=[("wedge", np.concatenate([w1, w2]))])


def _hex_rows(n):
    idx = np.arange((n + 1) ** 3).reshape(n + 1, n + 1, n + 1)

    def c(di, dj, dk):
        return idx[di : n + di, dj : n + dj, dk : n + dk].ravel()

    return np.stack([c(0, 0, 0), c(1, 0, 0), c(1, 1, 0), c(0, 1, 0), c(0, 0, 1), c(1, 0, 1), c(1, 1, 1), c(0, 1, 1)], 1)


def _clipped_voronoi(seeds: np.ndarray) -> Mesh:
    """Voronoi polyhedra of ``seeds`` (inside the unit cube) clipped to the cube: the seeds
    are mirrored at the six sides, so the bisectors with the mirror images are the sides."""
    from scipy.spatial import Voronoi

    cells = len(seeds)
    allp = _mirror6(seeds)
    vor = Voronoi(allp)
    own = np.asarray(vor.ridge_points)
    keep = np.flatnonzero((own < cells).any(axis=1))
    verts = np.clip(vor.vertices, 0.0, 1.0)
    # coincident Voronoi vertices (cospherical seeds, e.g. a lattice) are merged
    first, inv, _ = unique_rows(np.round(verts / 1e-9).astype(np.int64))
    verts = verts[first]
    rv = [vor.ridge_vertices[r] for r in keep]
    lens = np.fromiter((len(r) for r in rv), dtype=np.int64, count=len(rv))
    ridges = Ragged(inv[np.fromiter((v for r in rv for v in r), dtype=np.int64, count=int(lens.sum()))],
                    np.concatenate([[0], np.cumsum(lens)]))
    # drop repeated vertices left by the merge (consecutive in the loop, cyclically)
    vals = ridges.values
    dup = vals == vals[ridges.next_index]
    row = ridges.row_of
    kept = ~dup
    counts = np.bincount(row[kept], minlength=len(lens))
    good = counts >= 3
    kept &= good[row]
    loops = Ragged(vals[kept], np.concatenate([[0], np.cumsum(counts[good])]))
    pairs = own[keep][good]
    # orient every ridge loop from its first seed towards its second (Newell normal)
    lv = verts[loops.values]
    nrm = np.stack([np.bincount(loops.row_of, np.cross(lv, lv[loops.next_index])[:, d], minlength=len(loops))
                    for d in range(3)], 1)
    flip = np.einsum("rd,rd->r", nrm, allp[pairs[:, 1]] - allp[pairs[:, 0]]) < 0
    fwd = loops.reversed_rows(flip)  # outward for pairs[:, 0]
    bwd = fwd.reversed_rows(np.ones(len(fwd), dtype=bool))  # outward for pairs[:, 1]
    # every ridge is a face of each of its (one or two) own cells
    side = [np.flatnonzero(pairs[:, k] < cells) for k in (0, 1)]
    both = Ragged(np.concatenate([Mesh._subset(fwd, side[0]).values, Mesh._subset(bwd, side[1]).values]),
                  np.concatenate([[0], np.cumsum(np.concatenate([fwd.lengths[side[0]], bwd.lengths[side[1]]]))]))
    owner = np.concatenate([pairs[side[0], 0], pairs[side[1], 1]])
    order = np.argsort(owner, kind="stable")
    sub = Mesh._subset(both, order)
    owner = owner[order]
    used = _first_appearance(sub.values)  # vertices numbered cell by cell: local in memory
    remap = np.full(len(verts), -1)
    remap[used] = np.arange(len(used))
    return Mesh(verts[used], cells=CellLoops(Ragged(remap[sub.values], sub.offsets), owner))


def _first_appearance(values: np.ndarray) -> np.ndarray:
    """The distinct values in the order of their first occurrence."""
    order = np.argsort(values, kind="stable")
    s = values[order]
    new = np.r_[True, s[1:] != s[:-1]]
    return s[new][np.argsort(order[new], kind="stable")]


def _morton_order(p: np.ndarray) -> np.ndarray:
    """Permutation sorting points of the unit cube along a Z-order (Morton) curve: cells
    numbered along it have neighbours close in memory (assembly and solver matvecs touch
    nearby rows), as mesh generators usually number them."""
    q = np.clip((p * 1024).astype(np.int64), 0, 1023)
    code = np.zeros(len(p), dtype=np.int64)
    for bit in range(10):
        for ax in range(3):
            code |= ((q[:, ax] >> bit) & 1) << (3 * bit + ax)
    return np.argsort(code, kind="stable")


def _mirror6(p, band: float | None = None):
    """The seeds and their mirror images at the six sides of the unit cube (seeds on a side
    are their own image: not repeated). Only seeds within ``band`` of a side are mirrored
    (default: 4 mean seed spacings), the others' cells cannot reach it."""
    if band is None:
        band = 4.0 * len(p) ** (-1 / 3)
    out = [p]
    for ax in range(3):
        for side in (0.0, 2.0):
            near = np.abs(p[:, ax] - side / 2) < band
            q = p[near].copy()
            q[:, ax] = side - q[:, ax]
            out.append(q[np.abs(q[:, ax] - p[near, ax]) > 1e-12])
    return np.concatenate(out)


def voronoi_cube(cells: int, seed: int = 0, lloyd: int = 5) -> Mesh:
    """Voronoi polyhedra of ``cells`` random seeds in the unit cube, clipped to it (seeds
    mirrored at the six sides), after ``lloyd`` relaxation steps (each seed moved to the
    mean of its clipped cell's Voronoi vertices)."""
    from scipy.spatial import Voronoi

    if cells < 2:
        raise MeshError(f"voronoi_cube needs at least 2 cells, got {cells}")
    rng = np.random.default_rng(seed)
    p = rng.random((cells, 3)) * 0.96 + 0.02
    for _ in range(lloyd):
        vor = Voronoi(_mirror6(p))
        verts = np.clip(vor.vertices, 0, 1)
        regs = [vor.regions[r] for r in vor.point_region[:cells]]
        lens = np.fromiter((len(r) for r in regs), dtype=np.int64, count=cells)
        flat = np.fromiter((v for r in regs for v in r), dtype=np.int64, count=int(lens.sum()))
        owner = np.repeat(np.arange(cells), lens)
        p = np.stack([np.bincount(owner, verts[flat, k], minlength=cells) for k in range(3)], 1) / lens[:, None]
    return _clipped_voronoi(p[_morton_order(p)])


_HEX_EDGES = [(0, 1), (1, 2), (2, 3), (3, 0), (4, 5), (5, 6), (6, 7), (7, 4), (0, 4), (1, 5), (2, 6), (3, 7)]
_HEX_FACES = [(0, 3, 2, 1), (4, 5, 6, 7), (0, 1, 5, 4), (1, 2, 6, 5), (2, 3, 7, 6), (3, 0, 4, 7)]


def truncated_cube(n: int, jitter: float = 0.0, seed: int = 0) -> Mesh:
    """Unit cube of n³ hexahedra, each with its 8 corners cut off at the edge midpoints: a
    cuboctahedron (8 triangles, 6 squares) and 8 corner tetrahedra per hexahedron (the
    course's ``cube_truncated`` family: 72 cells, 81 vertices at n = 2)."""
    h = hex_cube(n, jitter=jitter, seed=seed)
    hexes = _hex_rows(n)
    ends = hexes[:, np.array(_HEX_EDGES)]  # (c, 12, 2)
    key = np.sort(ends.reshape(-1, 2), axis=1)
    first, inv, _ = unique_rows(key)
    mid = len(h.points) + inv.reshape(-1, 12)  # midpoint vertex of every hex edge
    pts = np.concatenate([h.points, h.points[key[first]].mean(axis=1)])
    edge_of = {e: k for k, e in enumerate(_HEX_EDGES)}
    edge_of |= {(b, a): k for (a, b), k in edge_of.items()}
    # cuboctahedron: a square per hex face (midpoints of its edges), a triangle per corner
    squares = [[edge_of[(f[i], f[(i + 1) % 4])] for i in range(4)] for f in _HEX_FACES]
    corner_edges = [[k for k, e in enumerate(_HEX_EDGES) if c in e] for c in range(8)]
    nc = len(hexes)
    faces, owner = [], []
    for sq in squares:
        faces.append(mid[:, sq])
        owner.append(np.arange(nc))
    for ce in corner_edges:
        faces.append(np.pad(mid[:, ce], ((0, 0), (0, 1)), constant_values=-1))
        owner.append(np.arange(nc))
    # corner tetrahedra
    tets = np.concatenate([np.column_stack([hexes[:, c], mid[:, ce]]) for c, ce in enumerate(corner_edges)])
    loops = Ragged.from_rows([r[r >= 0] for blk in faces for r in blk])
    owner = np.concatenate(owner)
    order = np.argsort(owner, kind="stable")
    loops = Mesh._subset(loops, order)
    tet_faces = tets[:, [[1, 2, 3], [0, 3, 2], [0, 1, 3], [0, 2, 1]]].reshape(-1, 3)
    all_loops = Ragged(np.concatenate([loops.values, tet_faces.ravel()]),
                       np.concatenate([loops.offsets, loops.offsets[-1] + 3 * np.arange(1, len(tet_faces) + 1)]))
    all_owner = np.concatenate([owner[order], nc + np.repeat(np.arange(len(tets)), 4)])
    import warnings as _w

    with _w.catch_warnings():
        _w.simplefilter("ignore")  # the faces are oriented by Mesh
        return Mesh(pts, cells=CellLoops(all_loops, all_owner))


def truncated_octahedra_cube(n: int) -> Mesh:
    """Unit cube of truncated octahedra: the Voronoi cells of a body-centred cubic lattice
    (the n³ cell centres and (n+1)³ corners of an n³ grid), clipped to the cube; the
    cells of the corners on the sides are cut to halves, quarters and eighths."""
    _check_n(n)
    centres = (_grid_points(n - 1, 3) * (n - 1) + 0.5) / n if n > 1 else np.full((1, 3), 0.5)
    corners = _grid_points(n, 3)
    return _clipped_voronoi(np.concatenate([centres, corners]))


def _ball_map(p01: np.ndarray, core: float) -> np.ndarray:
    """Map [0, 1]³ onto the unit ball: the inner cube (half-width ``core`` of [−1, 1]³)
    is scaled by 0.9 and the outer shell blended from the cube onto the sphere."""
    if not 0 < core < 1:
        raise MeshError(f"ball meshes: core must be in (0, 1), got {core}")
    p = p01 * 2.0 - 1.0
    s = np.abs(p).max(axis=1)
    out = p * 0.9  # the inner cube shrinks to half-width 0.9·core: keeps the shell cells fat
    sh = s > core + 1e-12
    u = p[sh] / s[sh, None]
    w = u / np.linalg.norm(u, axis=1, keepdims=True)
    t = ((s[sh] - core) / (1 - core))[:, None]
    out[sh] = (1 - t) * (0.9 * core) * u + t * w
    return out


def hex_ball(n: int, core: float = 0.5) -> Mesh:
    """Unit ball of 8 n³ hexahedra: the hex grid of [−1, 1]³ mapped by a cube-sphere map
    (inner cube scaled, outer shell blended onto the sphere; boundary vertices on the unit
    sphere)."""
    _check_n(n)
    return Mesh(_ball_map(hex_cube(2 * n).points, core), cells=_hex_rows(2 * n))


def tet_ball(n: int, core: float = 0.5) -> Mesh:
    """Unit ball of 48 n³ tetrahedra: :func:`tet_cube` of [−1, 1]³ under the map of
    :func:`hex_ball` (deterministic; for unstructured tets of any surface see
    :func:`tetrahedralize`)."""
    _check_n(n)
    t = tet_cube(2 * n)
    return Mesh(_ball_map(t.points, core), cells=t.tets)


def mixed_cube(n: int) -> Mesh:
    """Unit cube of n³ grid cubes (n ≥ 3) filled with four kinds of cells: Kuhn tetrahedra
    (6 per cube) where x < 1/3, pyramids (6 per cube, about its centre) where x > 2/3,
    hexahedra in between, except that the cubes touching the tetrahedra have their quads
    on that side split into the tetrahedra's triangles: general polyhedra of 7-8 faces.
    The mesh is conforming."""
    _check_n(n)
    if n < 3:
        raise MeshError(f"mixed_cube needs n >= 3 (three regions), got {n}")
    idx = np.arange((n + 1) ** 3).reshape(n + 1, n + 1, n + 1)
    pts = [_grid_points(n, 3)]
    nextv = (n + 1) ** 3
    region = lambda i: 0 if (i + 0.5) / n < 1 / 3 else (2 if (i + 0.5) / n > 2 / 3 else 1)  # noqa: E731
    cells = []
    corners = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0), (0, 0, 1), (1, 0, 1), (1, 1, 1), (0, 1, 1)]
    for i in range(n):
        for j in range(n):
            for k in range(n):
                v = [int(idx[i + a, j + b, k + c]) for a, b, c in corners]
                r = region(i)
                if r == 0:
                    cells += _kuhn_tets(v)
                elif r == 2:
                    apex = nextv
                    nextv += 1
                    pts.append(((np.array([i, j, k]) + 0.5) / n)[None])
                    cells += [[[v[q] for q in face]] + [[v[face[t]], v[face[(t + 1) % 4]], apex] for t in range(4)]
                              for face in _HEX_FACES]
                else:
                    faces = []
                    for fi, face in enumerate(_HEX_FACES):
                        quad = [v[q] for q in face]
                        if fi == 5 and i > 0 and region(i - 1) == 0:  # face x = i touches the tetrahedra
                            faces += _kuhn_split(quad)
                        else:
                            faces.append(quad)
                    cells.append(faces)
    import warnings as _w

    with _w.catch_warnings():
        _w.simplefilter("ignore")  # faces are oriented by Mesh
        return Mesh(np.concatenate(pts), cells=cells)


def _kuhn_split(quad):
    """The two triangles of a grid quad along the diagonal through its smallest and largest
    vertex index (the Kuhn tetrahedra cut every cube face that way)."""
    lo = int(np.argmin(quad))
    q = quad[lo:] + quad[:lo]  # q[0] smallest, q[2] the opposite (largest) corner
    return [[q[0], q[1], q[2]], [q[0], q[2], q[3]]]


def _kuhn_tets(v):
    """6 tetrahedra (as face lists) of a cube with corners v (VTK order) along its main
    diagonal v[0]-v[6]."""
    from itertools import permutations

    pos = {(0, 0, 0): 0, (1, 0, 0): 1, (1, 1, 0): 2, (0, 1, 0): 3, (0, 0, 1): 4, (1, 0, 1): 5, (1, 1, 1): 6, (0, 1, 1): 7}
    out = []
    for perm in permutations(range(3)):
        p = [0, 0, 0]
        path = [tuple(p)]
        for ax in perm:
            p[ax] = 1
            path.append(tuple(p))
        t = [v[pos[c]] for c in path]
        out.append([[t[0], t[1], t[2]], [t[0], t[1], t[3]], [t[0], t[2], t[3]], [t[1], t[2], t[3]]])
    return out


def torus_surface(n: int, major: float = 1.0, minor: float = 0.4) -> Mesh:
    """Closed triangulated torus (genus 1) about the z axis: 3n x n grid quads in the
    (around, tube) angles, each split in two (6 n² triangles)."""
    _check_n(n)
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


def perturb(mesh: Mesh, amount: float, seed: int = 0) -> Mesh:
    """The same mesh with every interior vertex moved randomly by up to ``amount`` times
    the mean edge length per coordinate (faces become non-planar; boundary fixed)."""
    if not 0 <= amount < 0.5:
        raise MeshError(f"perturb: amount must be in [0, 0.5), got {amount}")
    rng = np.random.default_rng(seed)
    p = mesh.points.copy()
    inner = ~mesh.is_boundary_vertex
    p[inner] += (rng.random((int(inner.sum()), p.shape[1])) - 0.5) * 2 * amount * mesh.mean_edge_length
    if mesh.kind == "volume":
        loops, owner = mesh.cell_face_loops
        return Mesh(p, cells=CellLoops(loops, owner))
    return Mesh(p, faces=mesh.faces)


def _peel_flat_tets(v, t, rel=1e-3):
    """Remove the (nearly) flat tetrahedra fTetWild sometimes leaves on the boundary
    (volume < ``rel`` · longest edge³; its optimized tets are above 1e-2, a regular one is
    0.118), repeatedly, as peeling exposes others; flat ones inside are an error."""
    p = v[t]
    vol = np.abs(np.einsum("ij,ij->i", np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), p[:, 3] - p[:, 0])) / 6
    longest = np.max([np.linalg.norm(p[:, i] - p[:, j], axis=1) for i in range(4) for j in range(i + 1, 4)], axis=0)
    flat = vol < rel * longest**3
    keep = np.ones(len(t), dtype=bool)
    while flat[keep].any():
        tt = t[keep]
        f = np.sort(tt[:, [[1, 2, 3], [0, 3, 2], [0, 1, 3], [0, 2, 1]]].reshape(-1, 3), axis=1)
        _, inv, cnt = unique_rows(f)
        on_boundary = (cnt[inv].reshape(-1, 4) == 1).any(axis=1)
        drop = flat[keep] & on_boundary
        if not drop.any():
            raise MeshError(f"tetrahedralize: fTetWild left {int(flat[keep].sum())} flat tetrahedra inside the volume "
                            "(after 4 attempts with edge lengths 3 % apart); try another edge_length")
        keep[np.flatnonzero(keep)[drop]] = False
    return t[keep]


def tetrahedralize(surface, edge_length: float | None = None, edge_length_fac: float = 0.05, **opts) -> Mesh:
    """Tetrahedral mesh of the volume bounded by a closed triangle surface, with fTetWild
    (pytetwild). ``surface``: a surface Mesh, a mesh file, or (points, triangles).
    ``edge_length`` is the target edge length (absolute), else ``edge_length_fac`` times the
    bounding-box diagonal; ``opts`` go to ``pytetwild.tetrahedralize`` (give
    ``num_threads=1`` for a reproducible mesh: fTetWild's threads race)."""
    try:
        import pytetwild
    except ImportError as exc:  # pragma: no cover - it is a dependency
        raise MeshError("tetrahedralize needs pytetwild (pip install pytetwild)") from exc
    if isinstance(surface, (str, Path)):
        from polyfem.mesh.io import read_mesh

        surface = read_mesh(surface)
    if isinstance(surface, Mesh):
        if surface.kind != "surface":
            raise MeshError(f"tetrahedralize needs a closed surface mesh, got a {surface.kind} mesh")
        if len(surface.boundary_vertices):
            raise MeshError(f"tetrahedralize: the surface is not closed ({len(surface.boundary_vertices)} boundary vertices)")
        deg = surface.face_degrees
        if np.any(deg != 3):
            raise MeshError(f"tetrahedralize needs triangles; face {int(np.flatnonzero(deg != 3)[0])} has {int(deg[deg != 3][0])} corners")
        pts, tri = surface.points, surface.faces.values.reshape(-1, 3)
    else:
        pts, tri = surface
    pts = np.array(pts, dtype=np.float64, order="C")  # writable copies: nanobind refuses read-only arrays
    tri = np.array(tri, dtype=np.uint32, order="C")  # the compiled wrapper takes uint32 (its annotation says int32)
    # simplify=False: keep the input surface (fTetWild would coarsen it otherwise);
    # one thread: with several, fTetWild here sometimes returns a grossly over-refined mesh
    kw = {"edge_length_fac": edge_length_fac, "quiet": True, "simplify": False, "num_threads": 1} | opts
    if edge_length is not None:
        kw["edge_length_abs"] = float(edge_length)
    import contextlib
    import tempfile

    for attempt in range(4):
        # fTetWild writes a scratch file (__tracked_surface.stl) to the working directory
        with tempfile.TemporaryDirectory() as scratch, contextlib.chdir(scratch):
            v, t = pytetwild.tetrahedralize(pts, tri, **kw)
        if len(t) == 0:
            raise MeshError("tetrahedralize: fTetWild produced no tetrahedra (is the surface closed and non-degenerate?)")
        try:
            t = _peel_flat_tets(v, np.asarray(t, dtype=np.int64))
            target = kw.get("edge_length_abs") or 0.0
            if target and np.linalg.norm(v[t[:, 0]] - v[t[:, 1]], axis=1).mean() < 0.6 * target and attempt < 3:
                continue  # fTetWild here now and then over-refines far below the target: retry
            break
        except MeshError:
            if attempt == 3:
                raise
            # fTetWild occasionally leaves a flat tetrahedron inside: retry, nudging the size
            if "edge_length_abs" in kw:
                kw["edge_length_abs"] *= 0.97
            else:
                kw["edge_length_fac"] *= 0.97
    used = unique(t)
    remap = np.full(len(v), -1)
    remap[used] = np.arange(len(used))
    return Mesh(v[used], cells=remap[t].astype(np.int64))


FAMILIES.update({
    "pyramids": ("unit_cube", 3, lambda n, seed, **o: pyramid_cube(n, seed=seed, **o), lambda c: (c / 6) ** (1 / 3)),
    "prisms": ("unit_cube", 3, lambda n, seed, **o: prism_cube(n, seed=seed, **o), lambda c: (c / 2) ** (1 / 3)),
    "voronoi_cube": ("unit_cube", 3, None, None),
    "truncated": ("unit_cube", 3, lambda n, seed, **o: truncated_cube(n, seed=seed, **o), lambda c: (c / 9) ** (1 / 3)),
    "truncated_octahedra": ("unit_cube", 3, lambda n, seed, **o: truncated_octahedra_cube(n, **o), lambda c: max(1.0, (c / 2) ** (1 / 3))),
    "ball_hexes": ("unit_ball", 3, lambda n, seed, **o: hex_ball(n, **o), lambda c: (c / 8) ** (1 / 3)),
    "torus": ("torus", 2, lambda n, seed, **o: torus_surface(n, **o), lambda c: max(3.0, math.sqrt(c / 6))),
    "mixed": ("unit_cube", 3, lambda n, seed, **o: mixed_cube(max(3, n), **o), lambda c: max(3.0, c ** (1 / 3))),
    "ball_tets": ("unit_ball", 3, lambda n, seed, **o: tet_ball(n, **o), lambda c: (c / 48) ** (1 / 3)),
})
