"""A rank's part of a structured cube mesh, generated without the rest of the mesh.

The ``hexes``, ``tets``, ``prisms`` and ``pyramids`` families are grids of n³ cubes (each
cube one hexahedron, 6 Kuhn tetrahedra, 2 prisms, or 6 pyramids about a centre vertex).
Part r of N takes the cube layers ``i`` (along x) with ``i * N // n == r``; a vertex belongs to the lowest part among its
cells, which is the part of the layer below it. A rank generates its layers, one more below
and two more above (the cells at its vertices and their face neighbours: the halo of
:class:`~polyfem.mesh.partition.MeshPart`) with the construction of the whole cube
(:func:`~polyfem.mesh.generate.cube.grid_block`), so its cells, vertex coordinates and
global indices are those of the serial mesh. Memory and time per rank scale with n³/N;
with ``jitter``, every rank also draws the random moves of all interior vertices (the
serial generator's draws, in its order: 24 bytes per vertex of the whole mesh) and keeps
those of its own.
"""

from __future__ import annotations

import numpy as np

from polyfem.errors import MeshError
from polyfem.mesh.generate.cube import grid_block, hex_prisms, hex_pyramids, orient_tets
from polyfem.mesh.mesh import Mesh
from polyfem.mesh.partition import MeshPart

#: family -> its cells per grid cube
SLAB_FAMILIES = {"hexes": 1, "tets": 6, "prisms": 2, "pyramids": 6}


def slab_layers(n: int, parts: int, rank: int) -> tuple[int, int]:
    """The cube layers [lo, hi) of part ``rank``: those with ``i * parts // n == rank``."""
    lo = -(-rank * n // parts)
    hi = -(-(rank + 1) * n // parts)
    return lo, hi


def slab_jitter(points: np.ndarray, gid: np.ndarray, n: int, amount: float, seed: int) -> np.ndarray:
    """The slab's grid ``points`` (global indices ``gid``) moved as
    :func:`~polyfem.mesh.generate.common.jitter_points` moves the whole cube's: the same
    draws, the k-th to the k-th interior vertex in global order."""
    if amount <= 0:
        return points
    m = n + 1
    g = np.arange(m**3)
    i, j, k = g // (m * m), (g // m) % m, g % m
    interior = (i > 0) & (i < n) & (j > 0) & (j < n) & (k > 0) & (k < n)
    rank_of = np.cumsum(interior) - 1  # the interior vertex's row in the draws
    draws = np.random.default_rng(seed).random((int(interior.sum()), 3))
    p = points.copy()
    inner = interior[gid]
    p[inner] += (draws[rank_of[gid[inner]]] - 0.5) * 2 * amount * (1.0 / n)  # as jitter_points rounds
    return p


def slab_part(family: str, n: int, rank: int, parts: int, jitter: float = 0.0, seed: int = 0) -> MeshPart:
    """Part ``rank`` of ``parts`` of the family's mesh with n subdivisions per side (the
    unit cube, interior vertices moved by up to ``jitter`` · h as the family's generator
    does with ``seed``), with its halo.

    Parameters
    ----------
    family : str
        One of :data:`SLAB_FAMILIES`.
    n : int
        Subdivisions per side; at least ``parts`` (every part one layer or more).
    rank, parts : int
        This part and the number of parts.

    Returns
    -------
    MeshPart
        Vertices and cells numbered as in the whole mesh (``gid``, ``cell_gid``).
    """
    if family not in SLAB_FAMILIES:
        raise MeshError(f"slab parts: family {family!r} is not a grid family ({', '.join(SLAB_FAMILIES)})")
    if not 1 <= parts <= n:
        raise MeshError(f"slab parts: {parts} parts of {n} cube layers (need 1 ≤ parts ≤ n)")
    lo, hi = slab_layers(n, parts, rank)
    # its vertex layers are lo+1..hi: their cells (layers lo..hi) and their face neighbours
    a, b = max(lo - 1, 0), min(hi + 2, n)
    per = SLAB_FAMILIES[family]
    pts, cells, cgid, vgid = grid_block(n, a, b, "tetra" if family == "tets" else "hexahedron")
    pts = slab_jitter(pts, vgid, n, jitter, seed)
    layer_v = a + np.arange(b - a + 1).repeat((n + 1) ** 2)  # the x layer of every grid vertex
    owner = np.maximum(layer_v - 1, 0) * parts // n
    hex_gid = cgid[: len(cgid) // per] if family == "tets" else cgid
    # a family's cells come in ``per`` blocks of all cubes each (as the whole-cube generators)
    cgid = np.concatenate([k * n**3 + hex_gid for k in range(per)])
    if family == "tets":
        blocks = orient_tets(pts, cells)
    elif family == "prisms":
        blocks = [("wedge", hex_prisms(cells))]
    elif family == "pyramids":  # a centre vertex per cube, numbered after the grid (as pyramid_cube)
        apex = len(pts) + np.arange(len(cells))
        pts = np.concatenate([pts, pts[cells].mean(axis=1)])
        vgid = np.concatenate([vgid, (n + 1) ** 3 + hex_gid])
        owner = np.concatenate([owner, (hex_gid // (n * n)) * parts // n])
        blocks = [("pyramid", hex_pyramids(cells, apex))]
    else:
        blocks = cells
    mesh = Mesh(pts, cells=blocks, source=f"{family} part {rank} of {parts}")
    layer_c = (cgid % n**3) // (n * n)
    n_vertices = (n + 1) ** 3 + (n**3 if family == "pyramids" else 0)
    return MeshPart(mesh, vgid, owner, layer_c * parts // n == rank, cgid, rank, parts, n_vertices,
                    n**3 * per).check()
