"""Unit-square polygon meshes: structured and irregular triangles, quads, Lloyd-relaxed
Voronoi polygons, concave (chevron) polygons."""

from __future__ import annotations

import math

import numpy as np

from polyfem.errors import MeshError
from polyfem.lazy import lazy_module
from polyfem.mesh.generate.common import check_n, grid_points, jitter_inside
from polyfem.mesh.mesh import Mesh, unique_rows
from polyfem.mesh.ragged import Ragged, unique

spatial = lazy_module("scipy.spatial")  # loaded on first use (start-up of the polyfem command)


def _rect_grid(n: int, extent):
    """(nx, ny), the vertex index grid idx[i, j] and the points of an n-per-unit grid of the
    rectangle [0, extent] (rounded interval counts)."""
    check_n(n)
    nx, ny = (max(1, round(n * e)) for e in extent)
    idx = np.arange((nx + 1) * (ny + 1)).reshape(nx + 1, ny + 1)
    xi, yi = np.meshgrid(np.linspace(0, extent[0], nx + 1), np.linspace(0, extent[1], ny + 1), indexing="ij")
    return nx, ny, idx, np.stack([xi.ravel(), yi.ravel()], 1)


def quad_square(n: int, jitter: float = 0.0, seed: int = 0, extent=(1.0, 1.0)) -> Mesh:
    """Unit square (or the rectangle [0, extent]) split into ``n x n`` (``n·extent``)
    quadrilaterals, interior vertices moved by up to ``jitter * h``."""
    nx, ny, idx, pts = _rect_grid(n, extent)
    a, b, c, d = (idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel(), idx[:-1, 1:].ravel())
    return Mesh(jitter_inside(pts, extent, 1.0 / n, jitter, seed), np.stack([a, b, c, d], axis=1))


PATTERNS = ("union_jack", "diagonal", "crossed")


def triangle_square(n: int, jitter: float = 0.0, seed: int = 0, pattern: str = "union_jack",
                    extent=(1.0, 1.0)) -> Mesh:
    """Unit square (or the rectangle [0, extent]) of ``n x n`` grid squares, each split into
    right triangles by ``pattern``:

    - ``union_jack``: two triangles, the diagonals alternating like a checkerboard;
    - ``diagonal``: two triangles, every diagonal from lower left to upper right (P1
      elasticity on it shows volumetric locking that the symmetric patterns hide);
    - ``crossed``: four triangles about the square's centre (criss-cross).
    """
    if pattern not in PATTERNS:
        raise MeshError(f"triangles: pattern must be one of {', '.join(PATTERNS)} (or generate: "
                        f"irregular_triangles for Delaunay triangles), got {pattern!r}")
    nx, ny, idx, pts = _rect_grid(n, extent)
    a, b, c, d = idx[:-1, :-1], idx[1:, :-1], idx[1:, 1:], idx[:-1, 1:]
    if pattern == "crossed":
        mid = len(pts) + np.arange(nx * ny).reshape(nx, ny)
        centre = pts[a.ravel()] * 0.5 + pts[c.ravel()] * 0.5
        pts = np.concatenate([pts, centre])
        tri = np.concatenate([np.stack([p, q, mid], -1).reshape(-1, 3) for p, q in ((a, b), (b, c), (c, d), (d, a))])
        return Mesh(jitter_inside(pts, extent, 1.0 / n, jitter, seed), tri)
    if pattern == "diagonal":
        alt = np.ones((nx, ny), dtype=bool)
    else:
        alt = (np.add.outer(np.arange(nx), np.arange(ny)) % 2 == 0)
    t1 = np.where(alt[..., None], np.stack([a, b, c], -1), np.stack([a, b, d], -1)).reshape(-1, 3)
    t2 = np.where(alt[..., None], np.stack([a, c, d], -1), np.stack([b, c, d], -1)).reshape(-1, 3)
    return Mesh(jitter_inside(pts, extent, 1.0 / n, jitter, seed), np.concatenate([t1, t2]))


def irregular_triangle_square(n: int, seed: int = 0, extent=(1.0, 1.0)) -> Mesh:
    """Delaunay triangulation of about ``(n+1)^2`` points: jittered interior grid points and
    randomly spaced boundary points (in the rectangle [0, extent]: ``n · extent`` grid
    intervals per side, rounded)."""

    check_n(n)
    rng = np.random.default_rng(seed)
    h = 1.0 / n
    ext = np.asarray(extent, dtype=float)
    nx, ny = (max(1, round(n * e)) for e in ext)
    tx, ty = np.linspace(0, ext[0], nx + 1)[1:-1], np.linspace(0, ext[1], ny + 1)[1:-1]
    xi, yi = np.meshgrid(tx, ty, indexing="ij")
    inner = np.stack([xi.ravel(), yi.ravel()], 1) + (rng.random((len(tx) * len(ty), 2)) - 0.5) * 0.6 * h

    def side(t, length):
        return np.sort(np.clip(t + (rng.random(len(t)) - 0.5) * 0.6 * h, 1e-3 * length, length * (1 - 1e-3)))

    sx0, sy1, sx1, sy0 = side(tx, ext[0]), side(ty, ext[1]), side(tx, ext[0]), side(ty, ext[1])
    edges = [np.stack([sx0, 0 * sx0], 1), np.stack([0 * sy1 + ext[0], sy1], 1), np.stack([sx1, 0 * sx1 + ext[1]], 1),
             np.stack([0 * sy0, sy0], 1)]
    corners = np.array([[0, 0], [ext[0], 0], [ext[0], ext[1]], [0, ext[1]]])
    pts = np.concatenate([corners, *edges, inner])
    tri = spatial.Delaunay(pts).simplices
    return Mesh(pts, tri)


def concave_square(n: int, depth: float = 0.25, all_sides: bool = False) -> Mesh:
    """Unit square tiled by ``n x n`` non-convex hexagons (chevrons).

    Each grid cell gets the midpoints of its two vertical edges as extra corners; interior
    midpoints are moved right by ``depth / n``, so every cell has a reflex corner on its left
    side. The boundary stays straight.
    """
    check_n(n)
    if not 0 < depth < 0.5:
        raise MeshError(f"concave_square: depth must lie in (0, 0.5), got {depth}")
    idx = np.arange((n + 1) ** 2).reshape(n + 1, n + 1)
    grid = grid_points(n, 2)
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


def _voronoi_regions(seeds, extent=(1.0, 1.0)):
    """Voronoi cells of ``seeds`` clipped to the unit square (or [0, extent]; mirror trick),
    as a Ragged of counter-clockwise loops into the returned vertex array."""

    m = len(seeds)
    a, b = float(extent[0]), float(extent[1])
    # mirror only the seeds near each side: their images bound the boundary cells
    for band in (min(max(a, b), 8.0 * math.sqrt(a * b / m)), max(a, b)):
        x, y = seeds[:, 0], seeds[:, 1]
        mirrored = [seeds]
        for near, img in ((x < band, np.stack([-x, y], 1)), (x > a - band, np.stack([2 * a - x, y], 1)),
                          (y < band, np.stack([x, -y], 1)), (y > b - band, np.stack([x, 2 * b - y], 1))):
            mirrored.append(img[near])
        vor = spatial.Voronoi(np.concatenate(mirrored))
        regions = [vor.regions[r] for r in vor.point_region[:m]]
        loops = Ragged.from_rows(regions)
        if not np.any(loops.values < 0):
            break
    else:
        raise MeshError("voronoi_square: an unbounded Voronoi region (seeds outside the square?)")
    ext = np.array([a, b])
    used_v = vor.vertices[unique(loops.values)]
    if np.any(used_v < -1e-9 * ext) or np.any(used_v > ext * (1 + 1e-9)):
        raise MeshError("voronoi_square: a cell left the square (seeds too close to each other?)")
    verts = np.clip(vor.vertices, 0.0, ext)
    verts[np.abs(verts) < 1e-12] = 0.0
    for k in (0, 1):
        verts[np.abs(verts[:, k] - ext[k]) < 1e-12 * ext[k], k] = ext[k]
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


def _collapse_short_edges(verts, loops: Ragged, extent, min_edge: float):
    """Merge the end points of edges shorter than ``min_edge`` times the mean edge length:
    to their mean, or to the side (corner) of the rectangle [0, extent] that one of them
    lies on; the polygons drop the repeated corner."""
    if min_edge <= 0:
        return verts, loops
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    a, b = loops.values, loops.values[loops.next_index]
    length = np.linalg.norm(verts[a] - verts[b], axis=1)
    short = length < min_edge * length.mean()
    if not short.any():
        return verts, loops
    n = len(verts)
    _, label = connected_components(coo_matrix((np.ones(int(short.sum())), (a[short], b[short])), shape=(n, n)),
                                    directed=False)
    count = np.bincount(label, minlength=n)
    new = np.stack([np.bincount(label, verts[:, k], minlength=n) for k in range(2)], 1) / np.maximum(count, 1)[:, None]
    for k in range(2):  # a merged vertex stays on the side one of its points was on
        for side in (0.0, float(extent[k])):
            on = np.abs(verts[:, k] - side) <= 1e-12 * float(extent[k])
            new[label[on], k] = side
    vals = label[loops.values]
    keep = vals != vals[loops.next_index]
    counts = np.bincount(loops.row_of[keep], minlength=len(loops))
    if counts.min() < 3:
        raise MeshError("voronoi_square: collapsing short edges left a cell with fewer than 3 corners; "
                        "lower min_edge")
    return new, Ragged(vals[keep], np.concatenate([[0], np.cumsum(counts)]))


def _polygon_centroids(verts, loops: Ragged):
    a = verts[loops.values]
    b = verts[loops.values[loops.next_index]]
    cr = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    area = np.bincount(loops.row_of, cr) / 2
    cx = np.bincount(loops.row_of, (a[:, 0] + b[:, 0]) * cr) / (6 * area)
    cy = np.bincount(loops.row_of, (a[:, 1] + b[:, 1]) * cr) / (6 * area)
    return np.stack([cx, cy], 1)


def voronoi_square(cells: int, seed: int = 0, lloyd: int = 20, extent=(1.0, 1.0), min_edge: float = 0.02) -> Mesh:
    """Voronoi polygons of ``cells`` random seeds in the unit square (or the rectangle
    [0, extent]), clipped to it, after ``lloyd`` Lloyd relaxation steps (seeds moved to
    their cells' centroids); edges shorter than ``min_edge`` times the mean edge length
    are collapsed (nearly co-circular seeds leave edges of 1e-4 h, whose quadratic edge
    DoFs make the stiffness matrix nearly singular)."""
    if cells < 2:
        raise MeshError(f"voronoi_square needs at least 2 cells, got {cells}")
    ext = np.asarray(extent, dtype=float)
    rng = np.random.default_rng(seed)
    seeds = (rng.random((cells, 2)) * 0.98 + 0.01) * ext
    for _ in range(lloyd):
        verts, loops = _voronoi_regions(seeds, ext)
        seeds = np.clip(_polygon_centroids(verts, loops), 1e-6 * ext, ext * (1 - 1e-6))
    verts, loops = _voronoi_regions(seeds, ext)
    verts, loops = _collapse_short_edges(verts, loops, ext, min_edge)
    used = unique(loops.values)
    remap = np.full(len(verts), -1)
    remap[used] = np.arange(len(used))
    return Mesh(verts[used], Ragged(remap[loops.values], loops.offsets))
