"""Typed batch records: what an element family hands to the assembler.

A batch holds ``m`` cells (or diamonds, or boundary facets) with the same number ``k`` of
local DoFs, as stacked arrays. Each record type carries one kind of local data, and its
shapes are checked once, when it is built, so that a family with a wrong shape fails at its
own line and not deep inside an ``einsum``:

=================  ====================================================================
record             arrays (index order)
=================  ====================================================================
GradientBatch      ``grad`` (m, q, d, k): ∂φ_j/∂x_c at point p is ``grad[cell, p, c, j]``;
                   ``weights`` (m, q); ``points`` (m, q, D). Then K = Gᵀ W G.
ValueBatch         ``values`` (m, r, k): φ_j at point p; ``weights`` (m, r); ``points``
                   (m, r, D); optional ``grad`` (m, r, d, k) at the same points (H1 errors).
BlockBatch         ``blocks`` (m, k, k): local matrices (stiffness, mass, a lumped mass that
                   is not diagonal); ``blocks[cell, i, j]`` couples dofs[cell, i] and
                   dofs[cell, j]. May be the (m, k, k) view of a (k, k, m) array.
DiagonalBatch      ``diagonal`` (m, k): a diagonal local matrix (a lumped mass).
BlockStream        a sequence of BlockBatch computed one at a time when iterated (blocks
                   as large as the assembled matrix are never all in memory).
FacetBatch         boundary facets: ``values``, ``weights``, ``points`` as ValueBatch and
                   outward unit ``normals`` (m, r, D) (conormals on surfaces).
=================  ====================================================================

Every record has ``dofs`` (m, k) global DoF indices and ``cells`` (m,) the index of the
mesh entity each row belongs to (cell, edge of a diamond, boundary face). ``D`` is the
ambient dimension of the mesh points, ``d`` that of the gradients (``d == D``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from polyfem.errors import ElementError


def _check(record: str, name: str, a, shape: tuple) -> None:
    """Raise when ``a`` does not have ``shape`` (None entries match any length)."""
    s = np.shape(a)
    if len(s) != len(shape) or any(want is not None and got != want for got, want in zip(s, shape)):
        want = "(" + ", ".join("·" if w is None else str(w) for w in shape) + ")"
        raise ElementError(f"{record}: {name} has shape {s}, expected {want}")


@dataclass(frozen=True, eq=False)
class _Cells:
    dofs: np.ndarray
    cells: np.ndarray

    def __post_init__(self):
        _check(type(self).__name__, "dofs", self.dofs, (None, None))
        _check(type(self).__name__, "cells", self.cells, (self.m,))

    @property
    def m(self) -> int:
        """Number of cells in the batch."""
        return self.dofs.shape[0]

    @property
    def k(self) -> int:
        """Number of local DoFs per cell."""
        return self.dofs.shape[1]


@dataclass(frozen=True, eq=False)
class GradientBatch(_Cells):
    """Basis gradients ``grad`` (m, q, d, k) at ``points`` (m, q, D) with ``weights`` (m, q)."""

    grad: np.ndarray
    weights: np.ndarray
    points: np.ndarray | None = None

    def __post_init__(self):
        super().__post_init__()
        m, k = self.dofs.shape
        _check("GradientBatch", "grad", self.grad, (m, None, None, k))
        q = self.grad.shape[1]
        _check("GradientBatch", "weights", self.weights, (m, q))
        if self.points is not None:
            _check("GradientBatch", "points", self.points, (m, q, None))

    @property
    def q(self) -> int:
        return self.grad.shape[1]

    @property
    def d(self) -> int:
        return self.grad.shape[2]


@dataclass(frozen=True, eq=False)
class ValueBatch(_Cells):
    """Basis ``values`` (m, r, k) at ``points`` (m, r, D) with ``weights`` (m, r); optional
    ``grad`` (m, r, d, k) at the same points."""

    values: np.ndarray
    weights: np.ndarray
    points: np.ndarray
    grad: np.ndarray | None = None

    def __post_init__(self):
        super().__post_init__()
        name = type(self).__name__
        m, k = self.dofs.shape
        _check(name, "values", self.values, (m, None, k))
        r = self.values.shape[1]
        _check(name, "weights", self.weights, (m, r))
        _check(name, "points", self.points, (m, r, None))
        if self.grad is not None:
            _check(name, "grad", self.grad, (m, r, None, k))

    @property
    def r(self) -> int:
        return self.values.shape[1]


@dataclass(frozen=True, eq=False)
class FacetBatch(ValueBatch):
    """Boundary facets: value quadrature (as :class:`ValueBatch`) and outward unit
    ``normals`` (m, r, D) at the points."""

    normals: np.ndarray | None = None

    def __post_init__(self):
        super().__post_init__()
        if self.normals is None:
            raise ElementError("FacetBatch: normals are required")
        _check("FacetBatch", "normals", self.normals, np.shape(self.points))


@dataclass(frozen=True, eq=False)
class BlockBatch(_Cells):
    """Local matrices ``blocks`` (m, k, k)."""

    blocks: np.ndarray

    def __post_init__(self):
        super().__post_init__()
        m, k = self.dofs.shape
        _check("BlockBatch", "blocks", self.blocks, (m, k, k))


@dataclass(frozen=True, eq=False)
class DiagonalBatch(_Cells):
    """A diagonal local matrix ``diagonal`` (m, k)."""

    diagonal: np.ndarray

    def __post_init__(self):
        super().__post_init__()
        _check("DiagonalBatch", "diagonal", self.diagonal, self.dofs.shape)


class BlockStream(Sequence):
    """BlockBatch records computed when iterated, in order, for a family whose blocks would
    take as much memory as the assembled matrix (quadratic virtual refinement of
    polyhedra): the assembler adds each into a preallocated pattern and drops it.

    Parameters
    ----------
    dofs : list of (m, k) arrays
        The DoFs of every batch, known without computing the blocks (the pattern).
    batches : callable
        ``batches()`` yields the BlockBatch records, one per entry of ``dofs``, in order.
    """

    def __init__(self, dofs: list, batches):
        self.dofs = dofs
        self._batches = batches

    def __len__(self) -> int:
        return len(self.dofs)

    def __iter__(self):
        for d, b in zip(self.dofs, self._batches(), strict=True):
            if b.dofs is not d and not np.array_equal(b.dofs, d):
                raise ValueError("BlockStream: a batch's DoFs differ from the announced ones")
            yield b

    def __getitem__(self, i):
        """Batch ``i``, computed with all batches before it (iterate instead)."""
        if not -len(self) <= i < len(self):
            raise IndexError(f"BlockStream index {i} out of range ({len(self)} batches)")
        i %= len(self)
        for j, b in enumerate(self):
            if j == i:
                return b
