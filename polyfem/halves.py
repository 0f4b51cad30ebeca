"""A symmetric sparse matrix as its two triangles, each stored in the order in which a
Gauss-Seidel sweep reads it.

A backward Gauss-Seidel sweep over a CSR matrix visits the rows from the last to the first
and so reads the arrays against the direction in which the processor prefetches them: on
the wide stencils of polyhedral elements (70–170 entries per row) pyamg's backward sweep
takes 3–5× the time of its forward sweep (docs/performance.md). The symmetric cycles of
the AMG and p-multigrid preconditioners need both. :class:`SymmetricHalves` keeps the lower
triangle in row order (forward sweeps, forward substitution) and the upper triangle in
reversed numbering (row k is row n−1−k, column j is n−1−j), which makes backward sweeps
forward sweeps over its arrays. Together they take the memory of the CSR matrix (plus one
diagonal), and :meth:`SymmetricHalves.from_csr` can build the lower one in the matrix's own
arrays.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from polyfem.sparse import block_owner, row_blocks

#: entries of A handled per block when the halves are built (bounds the temporaries)
BLOCK = 1 << 24
#: entries per block of the transposition: its temporaries (about 24 bytes per entry) stay
#: below glibc's mmap threshold and are reused instead of mapped afresh for every block ...
TRANSPOSE_BLOCK = 1 << 20
#: ... unless that makes more blocks than this: a block also costs O(its column range),
#: which for a row block of a lower triangle reaches back to the first columns
TRANSPOSE_BLOCKS = 16


class SymmetricHalves:
    """A symmetric n × n matrix A = L + D + Lᵀ as two CSR triangles.

    Attributes
    ----------
    lower : (n, n) CSR
        L + D, rows in order (columns in A's order within a row).
    parts : list of (CSR (n, n), r0, r1)
        The upper triangle R (D + Lᵀ) R, with R the reversal of the numbering: row k holds
        row n−1−k of A's upper triangle with its columns j as n−1−j (a lower triangle,
        sorted columns), in pieces of consecutive rows [r0, r1) (each piece's other rows
        empty): the first one where A's arrays had room behind the lower triangle, the last
        rows (about n entries, one stored diagonal per row more than A has room for) in
        arrays of their own.
    diagonal : (n,)
        D, in the values' dtype.
    """

    def __init__(self, lower: sp.csr_matrix, parts: list, diagonal: np.ndarray):
        self.lower, self.parts, self.diagonal = lower, parts, diagonal
        self.shape = lower.shape
        self.dtype = lower.dtype

    @property
    def upper(self) -> sp.csr_matrix:
        """The upper triangle's pieces as one CSR matrix (a copy, for checks)."""
        out = self.parts[0][0]
        for M, _, _ in self.parts[1:]:
            out = out + M
        return out.tocsr()

    @property
    def nnz(self) -> int:
        """The stored entries of A (each off-diagonal entry counted twice, as in its CSR)."""
        return 2 * self.lower.nnz - self.shape[0]

    @classmethod
    def from_csr(cls, A: sp.csr_matrix, overwrite: bool = False) -> "SymmetricHalves":
        """The halves of the symmetric CSR matrix ``A`` (every row with a stored diagonal).

        Only A's lower triangle is read: the upper one is its transpose (an entry that a
        sparse product of symmetric factors rounded to zero on one side only is left out).
        ``overwrite=True`` builds the lower triangle in A's own data and index arrays (its
        entries moved to their front block by block, the arrays then shrunk in place): A is
        destroyed, and the build holds A and the upper triangle, 1.5× A, at its peak (a
        copy: 2×). Only for a caller that holds the sole reference to A.

        Raises ValueError when a row has no or a repeated stored diagonal entry (sum the
        duplicates first).
        """
        A = A if sp.isspmatrix_csr(A) else sp.csr_matrix(A)
        n = A.shape[0]
        if A.shape != (n, n):
            raise ValueError(f"SymmetricHalves: the matrix is {A.shape[0]} × {A.shape[1]}, not square")
        if not A.has_sorted_indices and not _single_diagonals(A):
            # a repeated diagonal entry (unsummed duplicates): sum them first. Unsorted
            # columns need no sorting (pyamg's coarse operators come unsorted): the sweeps
            # and products take a row's entries in any order
            if not overwrite:
                A = A.copy()
            A.sum_duplicates()
        elif A.has_sorted_indices and not A.has_canonical_format:
            if not overwrite:
                A = A.copy()
            A.sum_duplicates()
        ordered = bool(A.has_sorted_indices)
        ptr = A.indptr
        nnz = int(ptr[-1])
        ix = A.indices.dtype
        if nnz + n >= 2**31 - 1:
            raise ValueError(f"SymmetricHalves: {nnz} entries need 64-bit indices, which the sweeps do not take")
        rows = np.arange(n, dtype=ix)
        lens = np.diff(ptr)
        low_count = np.empty(n, dtype=np.int64)
        diagonal = np.empty(n, dtype=A.dtype)
        own = overwrite and block_owner(A.data) is not None and block_owner(A.indices) is not None
        if own:
            data, indices = block_owner(A.data), block_owner(A.indices)
            A.data, A.indices = np.zeros(0, dtype=A.dtype), np.zeros(0, dtype=ix)
            A.indptr = np.zeros(n + 1, dtype=ix)
        else:
            data = np.empty(nnz, dtype=A.dtype)  # room for the lower triangle, shrunk to it below
            indices = np.empty(nnz, dtype=ix)
        src_data, src_indices = (data, indices) if own else (A.data, A.indices)
        w = 0
        for r0, r1 in row_blocks(ptr, BLOCK):
            # one pass per block: the lower entries (columns up to the row's) moved
            # to the front; in A's own arrays every write lands on entries already read
            s, e = int(ptr[r0]), int(ptr[r1])
            row_of = np.repeat(rows[r0:r1], lens[r0:r1])
            c = src_indices[s:e]
            on = np.flatnonzero(c == row_of)  # the diagonal entries, one per row
            if len(on) != r1 - r0 or not np.array_equal(row_of[on], rows[r0:r1]):
                seen = np.zeros(r1 - r0, dtype=bool)
                seen[row_of[on] - r0] = True
                bad = r0 + int(np.flatnonzero(~seen)[0]) if not seen.all() else r0
                raise ValueError(f"SymmetricHalves: row {bad} has no (or a repeated) stored diagonal entry")
            diagonal[r0:r1] = src_data[s:e][on]
            m = c <= row_of
            del row_of
            ends = np.cumsum(m, dtype=np.int64)[ptr[r0 + 1:r1 + 1] - s - 1]  # lower entries up to each row's end
            low_count[r0:r1] = np.diff(ends, prepend=0)
            v, c = src_data[s:e][m], c[m]
            k = len(v)
            data[w:w + k], indices[w:w + k] = v, c
            w += k
        hl = w
        del A, ptr, src_data, src_indices
        low_ptr = np.zeros(n + 1, dtype=ix)
        np.cumsum(low_count, out=low_ptr[1:])
        # the upper triangle, transposed from the lower one, behind it in the same arrays;
        # the rows that do not fit (about n entries: A stores its diagonal once) in arrays
        # of their own
        up_ptr = _upper_pointer(indices, low_ptr, n)
        room = len(data) - hl
        k = int(np.searchsorted(up_ptr, room, side="right")) - 1
        cut = int(up_ptr[k])
        tail_data = np.empty(hl - cut, dtype=data.dtype)
        tail_indices = np.empty(hl - cut, dtype=ix)
        _transpose_reversed(data, indices, low_ptr, n, up_ptr, [(data[hl:hl + cut], indices[hl:hl + cut], 0),
                                                                 (tail_data, tail_indices, cut)])
        lower = _csr(data[:hl], indices[:hl], low_ptr, n, ordered)
        parts = [(_csr(data[hl:hl + cut], indices[hl:hl + cut], np.minimum(up_ptr, cut).astype(ix), n), 0, k)]
        if k < n:
            parts.append((_csr(tail_data, tail_indices, np.maximum(up_ptr - cut, 0).astype(ix), n), k, n))
        return cls(lower, parts, diagonal)

    def astype(self, dtype) -> "SymmetricHalves":
        """The halves with their values (and diagonal) cast to ``dtype``; the index arrays
        are shared."""
        dtype = np.dtype(dtype)
        if dtype == self.dtype:
            return self

        def cast(M):
            return _csr(M.data.astype(dtype), M.indices, M.indptr, M.shape[0], M.has_sorted_indices)

        return SymmetricHalves(cast(self.lower), [(cast(M), r0, r1) for M, r0, r1 in self.parts],
                               self.diagonal.astype(dtype))

    # -- products --------------------------------------------------------------------------
    def _upper_reversed(self, xr: np.ndarray) -> np.ndarray:
        """R (D + Lᵀ) R xr: the product with the upper triangle in reversed numbering."""
        y = self.parts[0][0] @ xr
        for M, _, _ in self.parts[1:]:
            y += M @ xr
        return y

    def upper_product(self, x: np.ndarray) -> np.ndarray:
        """Lᵀ x (the strict upper triangle), by a forward pass over the upper triangle."""
        return self._upper_reversed(x[::-1])[::-1] - self.diagonal * x

    def lower_product(self, x: np.ndarray) -> np.ndarray:
        """L x (the strict lower triangle)."""
        return self.lower @ x - self.diagonal * x

    def __matmul__(self, x):
        x = np.asarray(x)
        if x.ndim != 1:
            return np.stack([self @ x[:, k] for k in range(x.shape[1])], axis=1)
        return self.lower @ x + self._upper_reversed(x[::-1])[::-1] - self.diagonal * x

    def matvec(self, x):
        return self @ np.ravel(x)

    def tocsr(self) -> sp.csr_matrix:
        """A as one CSR matrix (for checks; it doubles the memory)."""
        n = self.shape[0]
        up = self.upper
        rev = sp.csr_matrix((up.data[::-1], (n - 1 - up.indices)[::-1], up.nnz - up.indptr[::-1]), shape=up.shape)
        return (self.lower + rev - sp.diags(self.diagonal)).tocsr()

    # -- Gauss-Seidel ----------------------------------------------------------------------
    def forward(self, b: np.ndarray, sweeps: int = 1) -> tuple[np.ndarray, np.ndarray]:
        """``sweeps`` forward Gauss-Seidel sweeps from x = 0; returns (x, b − A x).

        The first sweep is the forward substitution (D + L) x = b, every further one
        (D + L) x' = b − Lᵀ x; the residual then is Lᵀ x − Lᵀ x' (b − L x' − D x' cancels),
        so the products with Lᵀ are all the sweeps add to the substitutions."""
        gs = _kernel()
        lo = self.lower
        n = self.shape[0]
        b = np.ascontiguousarray(b, dtype=self.dtype)
        x = np.zeros(n, dtype=self.dtype)
        gs(lo.indptr, lo.indices, lo.data, x, b, 0, n, 1)
        ux = self.upper_product(x)
        r = -ux
        for _ in range(sweeps - 1):
            gs(lo.indptr, lo.indices, lo.data, x, b - ux, 0, n, 1)
            prev, ux = ux, self.upper_product(x)
            r = prev - ux
        return x, r

    def backward(self, x: np.ndarray, b: np.ndarray, sweeps: int = 1) -> np.ndarray:
        """``sweeps`` backward Gauss-Seidel sweeps on x in place (the adjoint of
        :meth:`forward`): (D + Lᵀ) x' = b − L x, by forward substitution over ``upper`` in
        the reversed numbering."""
        gs = _kernel()
        n = self.shape[0]
        xr = np.empty(n, dtype=self.dtype)
        for _ in range(sweeps):
            c = np.ascontiguousarray((b - self.lower_product(x))[::-1], dtype=self.dtype)
            for M, r0, r1 in self.parts:  # consecutive rows: one substitution
                gs(M.indptr, M.indices, M.data, xr, c, r0, r1, 1)
            x[:] = xr[::-1]
        return x


def _kernel():
    from pyamg.amg_core import gauss_seidel

    return gauss_seidel


def _csr(data, indices, indptr, n: int, ordered: bool = True) -> sp.csr_matrix:
    """The n × n CSR matrix of these arrays, used as they are: scipy's constructor copies an
    array that views less than half of its block (to free the rest), which would copy both
    triangles out of the block that holds them."""
    M = sp.csr_matrix((n, n), dtype=data.dtype)
    M.data, M.indices, M.indptr = data, indices, indptr
    M.has_sorted_indices = ordered
    return M


def _single_diagonals(A) -> bool:
    """Whether every row of the CSR matrix A stores its diagonal entry exactly once."""
    rows = np.arange(A.shape[0], dtype=A.indices.dtype)
    lens = np.diff(A.indptr)
    count = 0
    for r0, r1 in row_blocks(A.indptr, BLOCK):
        row_of = np.repeat(rows[r0:r1], lens[r0:r1])
        on = A.indices[A.indptr[r0]:A.indptr[r1]] == row_of
        if np.count_nonzero(on) != r1 - r0 or not np.array_equal(row_of[on], rows[r0:r1]):
            return False
        count += r1 - r0
    return count == A.shape[0]


def _upper_pointer(indices, low_ptr, n: int) -> np.ndarray:
    """(n + 1,) int64: the row pointer of the upper triangle (L + D)ᵀ in reversed
    numbering, from the lower triangle's column counts."""
    col_count = np.zeros(n, dtype=np.int64)
    for r0, r1 in row_blocks(low_ptr, BLOCK):
        col_count += np.bincount(indices[low_ptr[r0]:low_ptr[r1]], minlength=n)
    # reversed row k is upper row n−1−k: its length is column n−1−k's count
    up_ptr = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(col_count[::-1], out=up_ptr[1:])
    return up_ptr


def _transpose_reversed(data, indices, low_ptr, n: int, up_ptr, targets) -> None:
    """Write (L + D)ᵀ in reversed numbering (row pointer ``up_ptr``) from the lower
    triangle (the first entries of ``data`` / ``indices``, rows ``low_ptr``) into
    ``targets``: (values, indices, p0) each, taking the positions p0… of the upper
    triangle's entries (consecutive ranges, in order).

    The entry (i, j) of the lower triangle is the entry (j, i) of the upper one, which in
    reversed numbering is row n−1−j, column n−1−i: row n−1−j takes the lower triangle's
    column j in decreasing order of i. The lower triangle is transposed block of rows by
    block (scipy's counting sort per block), from its last block to its first, so that every
    reversed row fills from its start, and no temporary of all entries is made."""
    # the next free position of every reversed row, indexed by the lower triangle's column j
    nxt = up_ptr[:-1][::-1].copy()  # row n−1−j starts at up_ptr[n−1−j]
    blocks = list(row_blocks(low_ptr, max(TRANSPOSE_BLOCK, -(-int(low_ptr[-1]) // TRANSPOSE_BLOCKS))))
    for r0, r1 in reversed(blocks):
        s, e = int(low_ptr[r0]), int(low_ptr[r1])
        # the block's columns lie in [c0, r1) (a lower triangle): its transpose costs
        # O(r1 − c0), not O(n), per block
        c0 = int(indices[s:e].min())
        blk = sp.csr_matrix((data[s:e], indices[s:e] - c0, low_ptr[r0:r1 + 1] - s), shape=(r1 - r0, r1 - c0),
                            copy=False)
        csc = blk.tocsc()  # columns j, their entries in increasing order of row
        counts = np.diff(csc.indptr)
        # within a column, the entries go in decreasing order of row: position
        # nxt[j] + (the column's end − 1 − the entry's place)
        dest = np.repeat(nxt[c0:r1] + csc.indptr[1:] - 1, counts)
        dest -= np.arange(csc.nnz)
        nxt[c0:r1] += counts
        cols = (n - 1 - r0) - csc.indices
        for values, idx, p0 in targets:
            sel = slice(None)
            if len(targets) > 1:
                p1 = p0 + len(values)
                sel = np.flatnonzero((dest >= p0) & (dest < p1))
            values[dest[sel] - p0] = csc.data[sel]
            idx[dest[sel] - p0] = cols[sel]
        del csc, dest, cols
