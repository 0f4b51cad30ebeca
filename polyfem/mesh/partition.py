"""Partitions of a mesh's cells (for distributed assembly) and the mesh of a set of cells.

:func:`sfc_partition` orders the cell centroids along a Morton (Z-order) space-filling curve
and cuts the order into parts of equal size: neighbouring cells mostly land in the same part,
so a part's interface with the others is small (Warren & Salmon 1993). :func:`cell_submesh`
gives the cells of one part as a mesh of their own with the map of its vertices back.
"""

from __future__ import annotations

import numpy as np

from polyfem.errors import MeshError
from polyfem.mesh.mesh import Mesh

BITS = 21  # per axis: 3 × 21 = 63 bits of a Morton key


def _spread(v: np.ndarray, dims: int) -> np.ndarray:
    """The bits of v (< 2**BITS) moved to every ``dims``-th position."""
    v = v.astype(np.uint64)
    out = np.zeros_like(v)
    for bit in range(BITS):
        out |= ((v >> np.uint64(bit)) & np.uint64(1)) << np.uint64(dims * bit)
    return out


def morton_keys(points: np.ndarray) -> np.ndarray:
    """(n,) Morton keys of points (n, 2 or 3), quantized to 2**BITS steps of their box."""
    lo, hi = points.min(axis=0), points.max(axis=0)
    q = ((points - lo) / np.where(hi > lo, hi - lo, 1.0) * (2**BITS - 1)).astype(np.uint64)
    d = points.shape[1]
    key = np.zeros(len(points), dtype=np.uint64)
    for k in range(d):
        key |= _spread(q[:, k], d) << np.uint64(k)
    return key


def sfc_partition(mesh, parts: int) -> np.ndarray:
    """(n_cells,) the part of every cell (faces of polygon meshes): ``parts`` runs of the
    Morton order of the cells' vertex means, of sizes differing by at most one."""
    n = mesh.n_cells
    if parts < 1 or parts > n:
        raise MeshError(f"partition: {parts} parts of {n} cells (need 1 ≤ parts ≤ cells)")
    cv = mesh.cell_vertices  # the vertex mean of each cell: as good a key as the centroid, and cheap
    centre = np.stack([np.bincount(cv.row_of, mesh.points[cv.values, d], minlength=n) for d in range(mesh.dim)], 1)
    centre /= cv.lengths[:, None]
    order = np.argsort(morton_keys(centre), kind="stable")
    part = np.empty(n, dtype=np.int64)
    part[order] = np.arange(n) * parts // n
    return part


def cell_submesh(mesh, cells) -> tuple[Mesh, np.ndarray]:
    """The cells ``cells`` (indices or a boolean mask; faces of polygon meshes) as a mesh of
    their own: (sub-mesh, vertices), ``vertices[i]`` the input vertex of the sub-mesh's
    vertex i. Cells keep their order; the input was validated, so the sub-mesh is not
    validated again (:meth:`Mesh.of_cells`)."""
    cells = np.asarray(cells)
    if cells.dtype == bool:
        cells = np.flatnonzero(cells)
    cells = np.sort(cells)
    if len(cells) == 0:
        raise MeshError("submesh: no cell selected")
    return Mesh.of_cells(mesh, cells)
