"""Construction helpers shared by the generators (grids, jitter, hexahedron rows and
faces), and :func:`perturb`."""

from __future__ import annotations

import numpy as np

from polyfem.errors import MeshError
from polyfem.mesh.mesh import CellLoops, Mesh


def grid_points(n: int, dim: int) -> np.ndarray:
    t = np.linspace(0.0, 1.0, n + 1)
    g = np.meshgrid(*([t] * dim), indexing="ij")
    return np.stack([c.ravel() for c in g], axis=1)


def jitter_points(points, h, amount, seed):
    """Move interior points by up to ``amount * h`` in each coordinate."""
    if amount <= 0:
        return points
    rng = np.random.default_rng(seed)
    p = points.copy()
    interior = np.all((p > 1e-12) & (p < 1 - 1e-12), axis=1)
    p[interior] += (rng.random((interior.sum(), p.shape[1])) - 0.5) * 2 * amount * h
    return p


def jitter_inside(points, extent, h, amount, seed):
    """Move the points strictly inside the box [0, extent] by up to ``amount * h`` per
    coordinate (as :func:`jitter_points` does for the unit square or cube)."""
    if amount <= 0:
        return points
    ext = np.asarray(extent, dtype=float)
    p = points.copy()
    inner = np.all((p > 1e-12 * ext) & (p < ext * (1 - 1e-12)), axis=1)
    p[inner] += (np.random.default_rng(seed).random((int(inner.sum()), p.shape[1])) - 0.5) * 2 * amount * h
    return p


def check_n(n):
    if int(n) != n or n < 1:
        raise MeshError(f"the subdivision count n must be a positive integer, got {n}")


def hex_rows(n):
    idx = np.arange((n + 1) ** 3).reshape(n + 1, n + 1, n + 1)

    def c(di, dj, dk):
        return idx[di : n + di, dj : n + dj, dk : n + dk].ravel()

    return np.stack([c(0, 0, 0), c(1, 0, 0), c(1, 1, 0), c(0, 1, 0), c(0, 0, 1), c(1, 0, 1), c(1, 1, 1), c(0, 1, 1)], 1)


HEX_EDGES = [(0, 1), (1, 2), (2, 3), (3, 0), (4, 5), (5, 6), (6, 7), (7, 4), (0, 4), (1, 5), (2, 6), (3, 7)]


HEX_FACES = [(0, 3, 2, 1), (4, 5, 6, 7), (0, 1, 5, 4), (1, 2, 6, 5), (2, 3, 7, 6), (3, 0, 4, 7)]


def perturb(mesh: Mesh, amount: float, seed: int = 0) -> Mesh:
    """The same mesh with every interior vertex moved randomly by up to ``amount`` times
    its shortest edge per coordinate (faces become non-planar; boundary fixed).

    The shortest edge at the vertex, not a mean length: Voronoi meshes have edges a
    thousand times shorter than their mean, and moving their ends by a fraction of the
    mean folds faces and turns cells inside out."""
    if not 0 <= amount < 0.5:
        raise MeshError(f"perturb: amount must be in [0, 0.5), got {amount}")
    rng = np.random.default_rng(seed)
    p = mesh.points.copy()
    inner = ~mesh.is_boundary_vertex
    e = mesh.edges
    length = np.linalg.norm(p[e[:, 0]] - p[e[:, 1]], axis=1)
    local = np.full(len(p), np.inf)
    np.minimum.at(local, e.ravel(), np.repeat(length, 2))
    p[inner] += (rng.random((int(inner.sum()), p.shape[1])) - 0.5) * 2 * amount * local[inner, None]
    if mesh.kind == "volume":
        loops, owner = mesh.cell_face_loops
        return Mesh(p, cells=CellLoops(loops, owner))
    return Mesh(p, faces=mesh.faces)
