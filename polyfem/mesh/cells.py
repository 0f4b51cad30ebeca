"""The cell vocabulary of the mesh model shared by its rooms: the local faces of the
standard cell types (VTK order), their signatures, the volume-cell input record and the
array helpers (row grouping, fan cross products, loop means)."""

from __future__ import annotations

import numpy as np

from polyfem import sorting
from polyfem.mesh.ragged import Ragged

# Local faces of the standard cell types, VTK vertex ordering, outward for positive cells.
CELL_FACES = {
    "tetra": [[1, 2, 3], [0, 3, 2], [0, 1, 3], [0, 2, 1]],
    "hexahedron": [[0, 3, 2, 1], [4, 5, 6, 7], [0, 1, 5, 4], [1, 2, 6, 5], [2, 3, 7, 6], [3, 0, 4, 7]],
    "wedge": [[0, 1, 2], [3, 5, 4], [0, 3, 4, 1], [1, 4, 5, 2], [2, 5, 3, 0]],
    "pyramid": [[0, 3, 2, 1], [0, 1, 4], [1, 2, 4], [2, 3, 4], [3, 0, 4]],
}
NODES_TO_TYPE = {4: "tetra", 8: "hexahedron", 6: "wedge", 5: "pyramid"}
# (number of faces, sorted face degrees) -> cell type name, for reporting.
SIGNATURES = {
    (4, (3, 3, 3, 3)): "tetra",
    (6, (4, 4, 4, 4, 4, 4)): "hexahedron",
    (5, (3, 3, 4, 4, 4)): "wedge",
    (5, (3, 3, 3, 3, 4)): "pyramid",
}
REL_TOL = 1e-12


class CellLoops:
    """Volume cells as one Ragged of face loops plus the cell of every loop (fast input path)."""

    def __init__(self, loops: Ragged, owner):
        self.loops = loops
        self.owner = owner


def unique_rows(a: np.ndarray):
    """Group equal rows of an integer array.

    Returns ``first`` (index of one representative row per group, in sorted order),
    ``inverse`` (group of every row) and ``counts``.
    """
    a = np.asarray(a)
    if len(a) == 0:
        e = np.zeros(0, dtype=np.int64)
        return e, e, e
    a = a.reshape(len(a), -1)
    lo, hi = a.min(axis=0).astype(np.int64), a.max(axis=0).astype(np.int64)
    span = hi - lo + 1
    if a.dtype.kind in "iu" and np.prod(span.astype(float)) < 2.0**62:
        # one int64 key per row: one sort instead of a sort per column
        key = np.subtract(a[:, 0], lo[0], dtype=np.int64)
        for j in range(1, a.shape[1]):
            key *= span[j]
            key += a[:, j]
            key -= lo[j]
        order, new = sorting.group_starts(key)
        del key
    else:
        new = np.ones(len(a), dtype=bool)
        order = sorting.lexsort_rows(a) if a.dtype.kind in "iu" else np.lexsort(a.T[::-1])
        s = a[order]
        new[1:] = np.any(s[1:] != s[:-1], axis=1)
    ids = np.cumsum(new) - 1
    inverse = np.empty(len(a), dtype=np.int64)
    inverse[order] = ids
    counts = np.bincount(ids)
    return order[new], inverse, counts


#: half-edges per chunk of :func:`fan_cross` (its temporaries are a few (chunk, 3) arrays)
CHUNK = 1 << 20


def fan_cross(points, loops: Ragged, centers):
    """Sum over each loop of (x_i - c) x (x_{i+1} - c) (twice the vector area), computed in
    chunks of loops so that the per-half-edge temporaries stay small on large meshes."""
    out = np.zeros((len(loops),) if points.shape[1] == 2 else (len(loops), 3))
    off = loops.offsets
    start = 0
    while start < len(loops):
        stop = max(start + 1, int(np.searchsorted(off, off[start] + CHUNK, side="right")) - 1)
        stop = min(stop, len(loops))
        lo, hi = off[start], off[stop]
        vals = loops.values[lo:hi]
        nxt = loops.next_index[lo:hi] - lo
        row = loops.row_of[lo:hi] - start
        c = centers[start:stop][row]
        a = points[vals] - c
        b = points[vals[nxt]] - c
        if points.shape[1] == 2:
            out[start:stop] = np.bincount(row, a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0], minlength=stop - start)
        else:
            cr = np.cross(a, b)
            for i in range(3):
                out[start:stop, i] = np.bincount(row, cr[:, i], minlength=stop - start)
        start = stop
    return out


def loop_means(points, loops: Ragged):
    n = np.maximum(loops.lengths, 1)[:, None]
    return np.stack(
        [np.bincount(loops.row_of, points[loops.values, i], minlength=len(loops)) for i in range(points.shape[1])],
        axis=1,
    ) / n


#: the largest coordinate magnitude accepted: cubes and squared lengths stay in the float range
MAX_COORDINATE = 1e100
