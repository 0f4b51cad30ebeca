"""Unit-cube volume meshes: structured tetrahedra, hexahedra, pyramids, prisms, the
course's truncated cubes, truncated octahedra (body-centred cubic Voronoi cells), clipped
Voronoi polyhedra, and a conforming mix of tetrahedra, hexahedra, pyramids and polyhedra."""

from __future__ import annotations

import warnings
from itertools import permutations

import numpy as np

from polyfem.errors import MeshError
from polyfem.mesh.generate.common import HEX_EDGES, HEX_FACES, check_n, grid_points, hex_rows, jitter_points
from polyfem.mesh.generate.voronoi3d import morton_order, voronoi_cells, voronoi_diagram
from polyfem.mesh.mesh import CellLoops, Mesh, unique_rows
from polyfem.mesh.ragged import Ragged


def grid_block(n: int, i0: int = 0, i1: int | None = None, kind: str = "hexahedron"):
    """The cell layers ``i0 <= i < i1`` (along x) of the unit cube's n³ grid, as
    :func:`hex_cube` (``kind="hexahedron"``) or :func:`tet_cube` (``"tetra"``) number them:
    (points, cells (local vertex indices), global cell indices, global vertex indices).
    One construction for the whole cube and for a rank's slab of it
    (:mod:`polyfem.mesh.generate.slab`), so both give the same cells."""
    i1 = n if i1 is None else i1
    m = i1 - i0
    idx = np.arange((m + 1) * (n + 1) ** 2).reshape(m + 1, n + 1, n + 1)

    def c(d):
        return idx[d[0] : m + d[0], d[1] : n + d[1], d[2] : n + d[2]].ravel()

    t = np.linspace(0.0, 1.0, n + 1)
    g = np.meshgrid(t[i0 : i1 + 1], t, t, indexing="ij")
    pts = np.stack([a.ravel() for a in g], axis=1)
    vgid = i0 * (n + 1) ** 2 + np.arange(len(pts))
    hex_ids = ((np.arange(i0, i1)[:, None] * n * n) + np.arange(n * n)[None, :]).ravel()
    if kind == "hexahedron":
        corners = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0), (0, 0, 1), (1, 0, 1), (1, 1, 1), (0, 1, 1)]
        return pts, np.stack([c(d) for d in corners], 1), hex_ids, vgid
    # Kuhn/Freudenthal: every cube cut along its main diagonal, so neighbouring cubes match
    tets = []
    for perm in permutations(range(3)):
        p0 = np.zeros(3, dtype=int)
        p1 = p0.copy()
        p1[perm[0]] = 1
        p2 = p1.copy()
        p2[perm[1]] = 1
        tets.append(np.stack([c(p0), c(p1), c(p2), c(np.ones(3, dtype=int))], 1))
    t4 = np.concatenate(tets)
    ids = np.concatenate([k * n**3 + hex_ids for k in range(6)])
    return pts, t4, ids, vgid


def orient_tets(pts: np.ndarray, t: np.ndarray) -> np.ndarray:
    """The tetrahedra ``t`` with every one positively oriented (half of the Kuhn tets are not)."""
    x = pts[t]
    det = np.einsum("ij,ij->i", x[:, 1] - x[:, 0], np.cross(x[:, 2] - x[:, 0], x[:, 3] - x[:, 0]))
    t = t.copy()
    t[det < 0] = t[det < 0][:, [0, 2, 1, 3]]
    return t


def hex_cube(n: int, jitter: float = 0.0, seed: int = 0) -> Mesh:
    """Unit cube split into ``n^3`` hexahedra (VTK order)."""
    check_n(n)
    pts, hexes, _, _ = grid_block(n)
    return Mesh(jitter_points(pts, 1.0 / n, jitter, seed), cells=hexes)


def tet_cube(n: int, jitter: float = 0.0, seed: int = 0) -> Mesh:
    """Unit cube split into ``6 n^3`` tetrahedra (Kuhn/Freudenthal: every cube cut along its
    main diagonal, so neighbouring cubes match)."""
    check_n(n)
    pts, t, _, _ = grid_block(n, kind="tetra")
    pts = jitter_points(pts, 1.0 / n, jitter, seed)
    return Mesh(pts, cells=orient_tets(pts, t))


# ----------------------------------------------------------------------------- polyhedra
PYRAMID_BASES = [[0, 3, 2, 1], [4, 5, 6, 7], [0, 1, 5, 4], [1, 2, 6, 5], [2, 3, 7, 6], [3, 0, 4, 7]]


def hex_pyramids(hexes: np.ndarray, apex: np.ndarray) -> np.ndarray:
    """The 6 pyramids of every hexahedron (rows of ``hexes``, VTK order) about its centre
    vertex ``apex``: one block per base face (cell ``f · n_hex + h``)."""
    return np.concatenate([np.column_stack([hexes[:, f[::-1]], apex]) for f in PYRAMID_BASES])


def hex_prisms(hexes: np.ndarray) -> np.ndarray:
    """The 2 triangular prisms of every hexahedron: one block per half (cell ``k · n_hex + h``)."""
    return np.concatenate([hexes[:, [0, 1, 2, 4, 5, 6]], hexes[:, [0, 2, 3, 4, 6, 7]]])


def pyramid_cube(n: int, jitter: float = 0.0, seed: int = 0) -> Mesh:
    """Unit cube: every one of the n³ hexahedra split into 6 pyramids about its centre."""
    h = hex_cube(n, jitter=jitter, seed=seed)
    hexes = hex_rows(n)
    centre = h.points[hexes].mean(axis=1)
    pts = np.concatenate([h.points, centre])
    return Mesh(pts, cells=[("pyramid", hex_pyramids(hexes, len(h.points) + np.arange(len(hexes))))])


def prism_cube(n: int, jitter: float = 0.0, seed: int = 0) -> Mesh:
    """Unit cube: every one of the n³ hexahedra split into 2 triangular prisms."""
    h = hex_cube(n, jitter=jitter, seed=seed)
    return Mesh(h.points, cells=[("wedge", hex_prisms(hex_rows(n)))])


def _clipped_voronoi(seeds: np.ndarray, extent=(1.0, 1.0, 1.0)) -> Mesh:
    """Voronoi polyhedra of ``seeds`` (inside the box [0, extent]) clipped to the box: the
    seeds are mirrored at the six sides, so the bisectors with the mirror images are the sides."""
    ext = np.asarray(extent, dtype=float)
    d = voronoi_diagram(mirror_images(seeds, extent=ext), len(seeds))
    return voronoi_cells(d, np.clip(d.vertices, 0.0, ext))


def mirror_images(p, band: float | None = None, extent=(1.0, 1.0, 1.0)) -> np.ndarray:
    """The seeds and their mirror images at the six sides of the unit cube (seeds on a side
    are their own image: not repeated). Only seeds within ``band`` of a side are mirrored
    (default: 4 mean seed spacings), the others' cells cannot reach it."""
    ext = np.asarray(extent, dtype=float)
    if band is None:
        band = 4.0 * (np.prod(ext) / len(p)) ** (1 / 3)
    out = [p]
    for ax in range(3):
        for side in (0.0, 2.0 * ext[ax]):
            near = np.abs(p[:, ax] - side / 2) < band
            q = p[near].copy()
            q[:, ax] = side - q[:, ax]
            out.append(q[np.abs(q[:, ax] - p[near, ax]) > 1e-12])
    return np.concatenate(out)


def voronoi_cube(cells: int, seed: int = 0, lloyd: int = 5, extent=(1.0, 1.0, 1.0)) -> Mesh:
    """Voronoi polyhedra of ``cells`` random seeds in the unit cube (or the box [0, extent]),
    clipped to it (seeds mirrored at the six sides), after ``lloyd`` relaxation steps (each
    seed moved to the mean of its clipped cell's Voronoi vertices)."""

    if cells < 2:
        raise MeshError(f"voronoi_cube needs at least 2 cells, got {cells}")
    ext = np.asarray(extent, dtype=float)
    rng = np.random.default_rng(seed)
    p = (rng.random((cells, 3)) * 0.96 + 0.02) * ext
    for _ in range(lloyd):
        p = voronoi_diagram(mirror_images(p, extent=ext), cells).cell_means(clip=ext)
    return _clipped_voronoi(p[morton_order(p, 0.0, ext.max())], ext)


def truncated_cube(n: int, jitter: float = 0.0, seed: int = 0) -> Mesh:
    """Unit cube of n³ hexahedra, each with its 8 corners cut off at the edge midpoints: a
    cuboctahedron (8 triangles, 6 squares) and 8 corner tetrahedra per hexahedron (the
    course's ``cube_truncated`` family: 72 cells, 81 vertices at n = 2)."""
    h = hex_cube(n, jitter=jitter, seed=seed)
    hexes = hex_rows(n)
    ends = hexes[:, np.array(HEX_EDGES)]  # (c, 12, 2)
    key = np.sort(ends.reshape(-1, 2), axis=1)
    first, inv, _ = unique_rows(key)
    mid = len(h.points) + inv.reshape(-1, 12)  # midpoint vertex of every hex edge
    pts = np.concatenate([h.points, h.points[key[first]].mean(axis=1)])
    edge_of = {e: k for k, e in enumerate(HEX_EDGES)}
    edge_of |= {(b, a): k for (a, b), k in edge_of.items()}
    # cuboctahedron: a square per hex face (midpoints of its edges), a triangle per corner
    squares = [[edge_of[(f[i], f[(i + 1) % 4])] for i in range(4)] for f in HEX_FACES]
    corner_edges = [[k for k, e in enumerate(HEX_EDGES) if c in e] for c in range(8)]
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

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the faces are oriented by Mesh
        return Mesh(pts, cells=CellLoops(all_loops, all_owner))


def truncated_octahedra_cube(n: int) -> Mesh:
    """Unit cube of truncated octahedra: the Voronoi cells of a body-centred cubic lattice
    (the n³ cell centres and (n+1)³ corners of an n³ grid), clipped to the cube; the
    cells of the corners on the sides are cut to halves, quarters and eighths."""
    check_n(n)
    centres = (grid_points(n - 1, 3) * (n - 1) + 0.5) / n if n > 1 else np.full((1, 3), 0.5)
    corners = grid_points(n, 3)
    return _clipped_voronoi(np.concatenate([centres, corners]))


def mixed_cube(n: int) -> Mesh:
    """Unit cube of n³ grid cubes (n ≥ 3) filled with four kinds of cells: Kuhn tetrahedra
    (6 per cube) where x < 1/3, pyramids (6 per cube, about its centre) where x > 2/3,
    hexahedra in between, except that the cubes touching the tetrahedra have their quads
    on that side split into the tetrahedra's triangles: general polyhedra of 7-8 faces.
    The mesh is conforming."""
    check_n(n)
    if n < 3:
        raise MeshError(f"mixed_cube needs n >= 3 (three regions), got {n}")
    idx = np.arange((n + 1) ** 3).reshape(n + 1, n + 1, n + 1)
    pts = [grid_points(n, 3)]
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
                              for face in HEX_FACES]
                else:
                    faces = []
                    for fi, face in enumerate(HEX_FACES):
                        quad = [v[q] for q in face]
                        if fi == 5 and i > 0 and region(i - 1) == 0:  # face x = i touches the tetrahedra
                            faces += _kuhn_split(quad)
                        else:
                            faces.append(quad)
                    cells.append(faces)

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # faces are oriented by Mesh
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
