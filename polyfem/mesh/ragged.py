"""Ragged index arrays (flat values + offsets) with groupings by row length.

Faces of a polygon mesh and cells of a polyhedral mesh have varying sizes; storing them
as one flat array plus offsets keeps every derived quantity a vectorized array
operation, and :meth:`Ragged.groups` hands out dense ``(m, k)`` blocks of rows of equal
length for batched per-element work.
"""

from __future__ import annotations

from functools import cached_property

import numpy as np

from polyfem import sorting


def spread(starts: np.ndarray, counts: np.ndarray) -> np.ndarray:
    """starts[i] + 0, 1, ..., counts[i] − 1 for every i, concatenated: the flat positions of
    rows that start at ``starts`` and have ``counts`` entries (a gather of ragged rows)."""
    counts = np.asarray(counts, dtype=np.int64)
    return np.repeat(np.asarray(starts, dtype=np.int64) - (np.cumsum(counts) - counts), counts) \
        + np.arange(int(counts.sum()))


def unique(a: np.ndarray) -> np.ndarray:
    """Sorted unique values of a 1D array: a sort and a mask (numpy 2's ``np.unique`` is much
    slower on large integer arrays of wide range)."""
    s = np.sort(np.asarray(a).ravel())
    if len(s) == 0:
        return s
    keep = np.empty(len(s), dtype=bool)
    keep[0] = True
    np.not_equal(s[1:], s[:-1], out=keep[1:])
    return s[keep]


class Ragged:
    """Rows of integers of varying length.

    Parameters
    ----------
    values : (N,) int array
        All rows concatenated.
    offsets : (n+1,) int array
        Row ``i`` is ``values[offsets[i]:offsets[i+1]]``.
    """

    __slots__ = ("values", "offsets", "__dict__")

    def __init__(self, values, offsets):
        self.values = np.ascontiguousarray(values, dtype=np.int64)
        self.offsets = np.ascontiguousarray(offsets, dtype=np.int64)

    @classmethod
    def from_rows(cls, rows) -> "Ragged":
        """Build from a list of sequences or a dense ``(m, k)`` array."""
        if isinstance(rows, np.ndarray) and rows.ndim == 2:
            m, k = rows.shape
            return cls(rows.reshape(-1), np.arange(m + 1) * k)
        rows = list(rows)
        lengths = np.fromiter((len(r) for r in rows), dtype=np.int64, count=len(rows))
        offsets = np.zeros(len(rows) + 1, dtype=np.int64)
        np.cumsum(lengths, out=offsets[1:])
        if len(rows) and lengths.sum():
            values = np.concatenate([np.asarray(r, dtype=np.int64).reshape(-1) for r in rows])
        else:
            values = np.zeros(0, dtype=np.int64)
        return cls(values, offsets)

    def __len__(self) -> int:
        return len(self.offsets) - 1

    def __getitem__(self, i) -> np.ndarray:
        return self.values[self.offsets[i] : self.offsets[i + 1]]

    def __iter__(self):
        for i in range(len(self)):
            yield self[i]

    @cached_property
    def lengths(self) -> np.ndarray:
        """(n,) length of every row."""
        return np.diff(self.offsets)

    @cached_property
    def row_of(self) -> np.ndarray:
        """(N,) the row every flat entry belongs to."""
        return np.repeat(np.arange(len(self)), self.lengths)

    @cached_property
    def position(self) -> np.ndarray:
        """(N,) position of every flat entry inside its row."""
        return np.arange(len(self.values)) - np.repeat(self.offsets[:-1], self.lengths)

    @cached_property
    def next_index(self) -> np.ndarray:
        """(N,) flat index of the cyclically next entry in the same row."""
        idx = np.arange(len(self.values)) + 1
        last = self.offsets[1:] - 1
        idx[last] = self.offsets[:-1]
        return idx

    @cached_property
    def prev_index(self) -> np.ndarray:
        """(N,) flat index of the cyclically previous entry in the same row."""
        idx = np.arange(len(self.values)) - 1
        idx[self.offsets[:-1]] = self.offsets[1:] - 1
        return idx

    def groups(self) -> dict[int, tuple[np.ndarray, np.ndarray]]:
        """``{k: (rows, block)}``: indices of the rows of length ``k`` and their (m, k) values
        (computed once; the arrays are read-only)."""
        return self._groups

    @cached_property
    def _groups(self) -> dict[int, tuple[np.ndarray, np.ndarray]]:
        out = {}
        lengths = self.lengths
        if (len(lengths) and lengths.min() == lengths.max() > 0 and self.offsets[0] == 0
                and self.offsets[-1] == len(self.values)):  # one degree (all quads, ...): views
            k = int(lengths[0])
            rows, block = np.arange(len(lengths)), self.values.reshape(-1, k)
            rows.setflags(write=False)
            block.setflags(write=False)
            return {k: (rows, block)}
        order = sorting.argsort(lengths)
        bounds = np.flatnonzero(np.diff(lengths[order])) + 1
        for rows in np.split(order, bounds) if len(order) else []:
            k = int(lengths[rows[0]])
            block = self.values[self.offsets[rows][:, None] + np.arange(k)[None, :]]
            rows.setflags(write=False)
            block.setflags(write=False)
            out[k] = (rows, block)
        return dict(sorted(out.items()))

    def to_list(self) -> list[list[int]]:
        return [r.tolist() for r in self]

    def reversed_rows(self, mask) -> "Ragged":
        """A copy with the rows selected by the boolean ``mask`` reversed in order."""
        values = self.values.copy()
        rows = np.flatnonzero(mask)
        if len(rows):
            sel = np.isin(self.row_of, rows)
            start = self.offsets[self.row_of[sel]]
            end = self.offsets[self.row_of[sel] + 1] - 1
            pos = np.flatnonzero(sel)
            values[pos] = self.values[start + end - pos]
        return Ragged(values, self.offsets)

    def __repr__(self) -> str:
        return f"Ragged({len(self)} rows, {len(self.values)} entries)"
