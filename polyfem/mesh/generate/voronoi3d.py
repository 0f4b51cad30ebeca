"""Voronoi diagrams in 3D from a Delaunay tetrahedralization, as array operations.

``scipy.spatial.Voronoi`` returns its ridges and regions as Python lists of lists: for
10⁵ seeds they take more memory than the tetrahedralization itself, and reading them is
a Python loop. Here the diagram is built from ``scipy.spatial.Delaunay``'s arrays: the
Voronoi vertices are the tetrahedra's circumcentres, the face between seeds i and j is
the ring of circumcentres of the tetrahedra around the Delaunay edge (i, j), put in
cyclic order by their angle about the edge (a Voronoi face is a convex polygon in the
bisector plane, so the angle about its vertices' centroid orders it). Large point sets
are tetrahedralized in overlapping slabs on several threads (Qhull releases the GIL);
each kept tetrahedron's circumsphere is checked to lie inside its slab, so the slabs'
tetrahedra are Delaunay tetrahedra of the whole set.

Cospherical seeds (lattices) make Qhull's triangulated output contain flat tetrahedra
whose circumcentre is undefined: those point sets take scipy's ``Voronoi``, which merges
them into one vertex.
"""

from __future__ import annotations

import os
from functools import cached_property
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from polyfem import sorting
from polyfem.errors import MeshError
from polyfem.lazy import lazy_module
from polyfem.memory import release_free_memory
from polyfem.mesh.cells import fan_cross, unique_rows
from polyfem.mesh.mesh import CellLoops, Mesh
from polyfem.mesh.ragged import Ragged, spread

spatial = lazy_module("scipy.spatial")  # loaded on first use (start-up of the polyfem command)

#: point sets of at least twice this size are tetrahedralized in slabs on threads, each
#: of about SLAB_POINTS points (at least one slab per thread)
SLAB_MIN = 20_000
SLAB_POINTS = 250_000
#: the slabs overlap by this many mean seed spacings (doubled once when a circumsphere
#: leaves its slab)
BAND = 4.0
#: a tetrahedron whose volume is below this fraction of its longest edge cubed is flat
FLAT = 1e-10
#: the 6 edges of a tetrahedron, as pairs of its local vertices
TET_EDGES = np.array([(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)])


class Diagram:
    """The Voronoi diagram of ``points`` whose first ``cells`` points are the seeds (the
    others are images that bound the seeds' cells), from its Delaunay tetrahedra.

    Attributes
    ----------
    points : (n, 3) float
    cells : int
    tets : (m, 4) int
        the non-flat Delaunay tetrahedra with at least one seed.
    vertices : (m, 3) float
        the Voronoi vertices: row t is the circumcentre of ``tets[t]``.
    regions : Ragged
        row i < cells: the Voronoi vertices of seed i's cell (unordered, with repeats
        when several tetrahedra share a circumcentre).
    """

    def __init__(self, points, cells, tets):
        self.points, self.cells, self.tets = points, cells, tets
        self.vertices = _circumcentres(points, tets)
        seed = tets.ravel()
        at = np.flatnonzero(seed < cells)
        o = sorting.argsort(seed[at])
        self.regions = Ragged(at[o] // 4, np.concatenate([[0], np.cumsum(np.bincount(seed[at], minlength=cells))]))

    def cell_means(self, clip=None) -> np.ndarray:
        """(cells, 3): the mean of every seed's distinct Voronoi vertices (clipped to the
        box [0, clip] when given): the Lloyd step of the course's generators. Tetrahedra
        of cospherical seeds share a circumcentre; it counts once, as in Qhull's diagram."""
        v = self.vertices if clip is None else np.clip(self.vertices, 0.0, clip)
        r = self.regions
        _, merged, _ = unique_rows(np.round(v / 1e-9).astype(np.int64))
        first, _, _ = unique_rows(np.stack([r.row_of, merged[r.values]], 1))
        row, val = r.row_of[first], r.values[first]
        count = np.bincount(row, minlength=self.cells)
        return np.stack([np.bincount(row, v[val, k], minlength=self.cells) for k in range(3)], 1) \
            / np.maximum(count, 1)[:, None]

    @cached_property
    def _ridges(self):
        tets, points, cells = self.tets, self.points, self.cells
        # every (edge, tetrahedron) incidence of an edge with a seed
        ends = np.sort(tets[:, TET_EDGES], axis=2).reshape(-1, 2)
        tet_of = np.repeat(np.arange(len(tets)), 6)
        keep = ends[:, 0] < cells
        ends, tet_of = ends[keep], tet_of[keep]
        first, edge_of, counts = unique_rows(ends)
        pairs = ends[first]
        # cyclic order about the edge: angle in a frame normal to it, about the ring's centroid
        c = self.vertices[tet_of]
        mid = np.stack([np.bincount(edge_of, c[:, k], minlength=len(pairs)) for k in range(3)], 1) / counts[:, None]
        axis = points[pairs[:, 1]] - points[pairs[:, 0]]
        u = np.cross(axis, np.eye(3)[np.argmin(np.abs(axis), axis=1)])
        u /= np.linalg.norm(u, axis=1)[:, None]
        w = np.cross(axis / np.linalg.norm(axis, axis=1)[:, None], u)
        d = c - mid[edge_of]
        angle = np.arctan2(np.einsum("ij,ij->i", d, w[edge_of]), np.einsum("ij,ij->i", d, u[edge_of]))
        order = sorting.lexsort((sorting.float_key(angle), edge_of))
        return pairs, Ragged(tet_of[order], np.concatenate([[0], np.cumsum(counts)]))

    @property
    def pairs(self) -> np.ndarray:
        """(r, 2): the two points of every ridge with a seed, first < second."""
        return self._ridges[0]

    @property
    def ridges(self) -> Ragged:
        """Row r: the Voronoi vertices of ridge r in cyclic order (indices into ``vertices``)."""
        return self._ridges[1]


def voronoi_diagram(points: np.ndarray, cells: int, threads: int | None = None) -> Diagram:
    """The Voronoi diagram of ``points`` (n, 3) around its first ``cells`` points.

    Raises MeshError when a seed's cell is unbounded (the seed is on the convex hull of
    the points: too few images around the seeds)."""
    points = np.ascontiguousarray(points, dtype=float)
    threads = threads or min(os.cpu_count() or 1, 4)
    tets = None
    if len(points) >= 2 * SLAB_MIN and threads > 1:
        slabs = max(threads, int(round(len(points) / SLAB_POINTS)))
        for band in (BAND, 2 * BAND):
            tets = _slab_tets(points, cells, slabs, threads, band)
            if tets is not None:
                break
        release_free_memory()  # the slab threads' malloc arenas: no other thread reuses them
    if tets is None:
        order = morton_order(points)
        tri = spatial.Delaunay(points[order])
        tets = order[tri.simplices]
        if (_hull_vertices(tri, tets) < cells).any():
            raise MeshError("Voronoi cells: a cell reaches infinity (too few images around the seeds)")
        tets = tets[(tets < cells).any(axis=1)]
        tets = tets[~_flat(points, tets)]
    return Diagram(points, cells, tets)


def morton_order(points, lo=None, hi=None) -> np.ndarray:
    """Permutation sorting ``points`` along a Z-order (Morton) curve of the box [lo, hi]
    (default their bounding box). Qhull walks to each new point from the last one (fewer
    steps when they are close); cells numbered along it have neighbours close in memory."""
    lo = points.min(axis=0) if lo is None else lo
    hi = points.max(axis=0) if hi is None else hi
    q = np.clip(((points - lo) / np.maximum(hi - lo, 1e-300) * 1024).astype(np.int64), 0, 1023)
    code = np.zeros(len(points), dtype=np.int64)
    for bit in range(10):
        for ax in range(3):
            code |= ((q[:, ax] >> bit) & 1) << (3 * bit + ax)
    return sorting.argsort(code)


def _slab_tets(points, cells, slabs, threads, band):
    """The tetrahedra at the seeds from ``slabs`` overlapping slabs along the longest axis,
    or None when a slab's overlap is too thin (a circumsphere leaves its slab, or a seed
    is on its hull)."""
    seeds = points[:cells]
    ax = int(np.argmax(np.ptp(seeds, axis=0)))
    cuts = np.quantile(seeds[:, ax], np.linspace(0, 1, slabs + 1))
    cuts[0], cuts[-1] = -np.inf, np.inf
    band = band * (np.prod(np.maximum(np.ptp(seeds, axis=0), 1e-300)) / cells) ** (1 / 3)
    x = points[:, ax]
    owner = np.searchsorted(cuts[1:-1], seeds[:, ax], side="right")

    def one(k):
        lo, hi = cuts[k] - band, cuts[k + 1] + band
        ids = np.flatnonzero((x >= lo) & (x <= hi))
        ids = ids[morton_order(points[ids])]
        tri = spatial.Delaunay(points[ids])
        hull = ids[_hull_vertices(tri, tri.simplices)]
        if (owner[hull[hull < cells]] == k).any():
            return None
        t = ids[tri.simplices]
        t = t[(t < cells).any(axis=1)]
        t = t[~_flat(points, t)]
        c = _circumcentres(points, t)
        # a tetrahedron is kept by the slab holding its circumcentre: the tetrahedra of
        # cospherical seeds (one circumcentre) all come from one slab's triangulation
        mine = (c[:, ax] >= cuts[k]) & (c[:, ax] < cuts[k + 1])
        t, c = t[mine], c[mine]
        r = np.linalg.norm(points[t[:, 0]] - c, axis=1)
        inside = ((c[:, ax] - r > lo) | (k == 0)) & ((c[:, ax] + r < hi) | (k == slabs - 1))
        return t if inside.all() else None

    with ThreadPoolExecutor(threads) as ex:
        parts = list(ex.map(one, range(slabs)))
    return None if any(p is None for p in parts) else np.concatenate(parts)


def _hull_vertices(tri, tets):
    """The vertices of the convex hull's faces (the faces without a neighbour)."""
    faces = np.flatnonzero((tri.neighbors == -1).ravel())
    local = np.array([[1, 2, 3], [0, 2, 3], [0, 1, 3], [0, 1, 2]])
    return np.unique(np.take_along_axis(tets[faces // 4], local[faces % 4], axis=1))


def _circumcentres(points, tets):
    a = points[tets[:, 0]]
    u, v, w = (points[tets[:, k]] - a for k in (1, 2, 3))
    vw, wu, uv = np.cross(v, w), np.cross(w, u), np.cross(u, v)
    det = 2.0 * np.einsum("ij,ij->i", u, vw)
    with np.errstate(divide="ignore", invalid="ignore"):
        return a + (np.einsum("i,ij->ij", np.einsum("ij,ij->i", u, u), vw) + np.einsum("i,ij->ij", np.einsum("ij,ij->i", v, v), wu)
                    + np.einsum("i,ij->ij", np.einsum("ij,ij->i", w, w), uv)) / det[:, None]


def _flat(points, tets):
    a = points[tets[:, 0]]
    u, v, w = (points[tets[:, k]] - a for k in (1, 2, 3))
    vol = np.abs(np.einsum("ij,ij->i", u, np.cross(v, w)))
    longest = np.max([np.einsum("ij,ij->i", e, e) for e in (u, v, w, v - u, w - u, w - v)], axis=0) ** 1.5
    return vol <= FLAT * longest


def voronoi_cells(diagram: Diagram, verts: np.ndarray | None = None) -> Mesh:
    """The seeds' Voronoi cells of ``diagram`` as a volume mesh, with the Voronoi vertices
    at ``verts`` (default the diagram's; clipped ones for a box). A face between a seed
    and an image is a boundary face. Coincident vertices (cospherical seeds) are merged;
    faces left with fewer than 3 vertices are dropped.

    Every ridge is one face, oriented out of its first seed's cell, so the mesh is built
    from the distinct faces (:meth:`Mesh.from_oriented_faces`); a diagram that fails its
    checks is given to the full validation as every cell's face loops, which names the
    defect."""
    # each step in its own function: its temporaries are freed before the next one (at
    # 10⁶ cells a half-edge array is 100 MB)
    verts, loops, pairs = _ridge_loops(diagram, diagram.vertices if verts is None else verts)
    fwd = _oriented(diagram.points, verts, loops, pairs)
    ridge, cell, reverse = _occurrences(pairs, diagram.cells)
    values, offsets = _occurrence_loops(fwd, ridge, reverse)
    used = _first_appearance(values)  # vertices numbered cell by cell: local in memory
    remap = np.full(len(verts), -1)
    remap[used] = np.arange(len(used))
    coff = np.concatenate([[0], np.cumsum(np.bincount(cell, minlength=diagram.cells))])
    mesh = Mesh.from_oriented_faces(verts[used], Ragged(remap[fwd.values], fwd.offsets), Ragged(ridge, coff),
                                    np.where(reverse, -1, 1))
    if mesh is None:
        mesh = Mesh(verts[used], cells=CellLoops(Ragged(remap[values], offsets), cell))
    release_free_memory()  # the generation's temporaries: a third of its peak stays resident otherwise
    return mesh


def _oriented(points, verts, loops, pairs) -> Ragged:
    """Every ridge loop oriented from its first point towards its second (Newell normal):
    outward for the cell of ``pairs[:, 0]``."""
    nrm = fan_cross(verts, loops, np.zeros((len(loops), 3)))
    flip = np.einsum("rd,rd->r", nrm, points[pairs[:, 1]] - points[pairs[:, 0]]) < 0
    return loops.reversed_rows(flip)


def _occurrences(pairs, cells):
    """Every ridge as a face of each of its (one or two) seeds' cells, grouped by cell:
    (ridge, cell, reversed?) per occurrence; within a cell, the ridges of its first seed
    side, then those of its second, each in ridge order."""
    side = [np.flatnonzero(pairs[:, k] < cells) for k in (0, 1)]
    ridge = np.concatenate(side)
    cell = np.concatenate([pairs[side[0], 0], pairs[side[1], 1]])
    reverse = np.concatenate([np.zeros(len(side[0]), dtype=bool), np.ones(len(side[1]), dtype=bool)])
    order = sorting.argsort(cell)
    return ridge[order], cell[order], reverse[order]


def _occurrence_loops(fwd: Ragged, ridge, reverse):
    """The loops of the occurrences, reversed where the cell is the ridge's second seed:
    (values, offsets)."""
    lengths = fwd.lengths[ridge]
    offsets = np.zeros(len(ridge) + 1, dtype=np.int64)
    np.cumsum(lengths, out=offsets[1:])
    src = spread(fwd.offsets[ridge], lengths)
    back = np.repeat(reverse, lengths)  # the reversed rows read from their other end
    src[back] = np.repeat(2 * fwd.offsets[ridge] + lengths - 1, lengths)[back] - src[back]
    return fwd.values[src], offsets


def _ridge_loops(diagram, verts):
    """The distinct Voronoi vertices and every ridge's loop of 3 or more of them."""
    # coincident Voronoi vertices (cospherical seeds, e.g. a lattice) are merged
    first, inv, _ = unique_rows(np.round(verts / 1e-9).astype(np.int64))
    verts = verts[first]
    ridges = Ragged(inv[diagram.ridges.values], diagram.ridges.offsets)
    # drop repeated vertices left by the merge (consecutive in the loop, cyclically)
    vals = ridges.values
    kept = vals != vals[ridges.next_index]
    row = ridges.row_of
    counts = np.bincount(row[kept], minlength=len(ridges))
    good = counts >= 3
    kept &= good[row]
    return verts, Ragged(vals[kept], np.concatenate([[0], np.cumsum(counts[good])])), diagram.pairs[good]


def _first_appearance(values: np.ndarray) -> np.ndarray:
    """The distinct values in the order of their first occurrence."""
    order = sorting.argsort(values)
    s = values[order]
    new = np.r_[True, s[1:] != s[:-1]]
    return s[new][sorting.argsort(order[new])]
