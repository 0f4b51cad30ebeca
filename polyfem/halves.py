"""A symmetric sparse matrix as its two triangles, each stored in the order in which a
Gauss-Seidel sweep reads it.

A backward Gauss-Seidel sweep over a CSR matrix visits the rows from the last to the first
and so reads the arrays against the direction in which the processor prefetches them: on
the wide stencils of polyhedral elements (70–170 entries per row) pyamg's backward sweep
takes 4–5× the time of its forward sweep (docs/performance.md). The symmetric cycles of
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

#: entries of A handled per block when the halves are built (bounds the temporaries)
BLOCK = 1 << 24
#: entries per block of the transposition: its temporaries (about 24 bytes per entry) stay
#: below glibc's mmap threshold and are reused instead of mapped afresh for every block
TRANSPOSE_BLOCK = 1 << 20


class SymmetricHalves:
    """A symmetric n × n matrix A = L + D + Lᵀ as two CSR triangles.

    Attributes
    ----------
    lower : (n, n) CSR
        L + D, rows in order, sorted columns.
    upper : (n, n) CSR
        R (D + Lᵀ) R with R the reversal of the numbering: row k holds row n−1−k of A's
        upper triangle with its columns j as n−1−j (a lower triangle, sorted columns).
    diagonal : (n,)
        D, in the values' dtype.
    """

    def __init__(self, lower: sp.csr_matrix, upper: sp.csr_matrix, diagonal: np.ndarray):
        self.lower, self.upper, self.diagonal = lower, upper, diagonal
        self.shape = lower.shape
        self.dtype = lower.dtype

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
        if not A.has_canonical_format:
            if not overwrite:
                A = A.copy()
            A.sum_duplicates()
        ptr = A.indptr
        nnz = int(ptr[-1])
        ix = A.indices.dtype
        if nnz + n >= 2**31 - 1:
            raise ValueError(f"SymmetricHalves: {nnz} entries need 64-bit indices, which the sweeps do not take")
        rows = np.arange(n, dtype=ix)
        lens = np.diff(ptr)
        low_count = np.empty(n, dtype=np.int64)
        diagonal = np.empty(n, dtype=A.dtype)
        own = overwrite and _owner(A.data) is not None and _owner(A.indices) is not None
        if own:
            data, indices = _owner(A.data), _owner(A.indices)
            A.data, A.indices = np.zeros(0, dtype=A.dtype), np.zeros(0, dtype=ix)
            A.indptr = np.zeros(n + 1, dtype=ix)
        else:
            data = np.empty(nnz, dtype=A.dtype)  # room for the lower triangle, shrunk to it below
            indices = np.empty(nnz, dtype=ix)
        src_data, src_indices = (data, indices) if own else (A.data, A.indices)
        w = 0
        for r0, r1 in _row_blocks(ptr, BLOCK):
            # one pass per block: the lower entries (columns up to the row's, sorted) moved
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
            low_count[r0:r1] = on - (ptr[r0:r1] - s) + 1
            diagonal[r0:r1] = src_data[s:e][on]
            m = c <= row_of
            del row_of
            v, c = src_data[s:e][m], c[m]
            k = len(v)
            data[w:w + k], indices[w:w + k] = v, c
            w += k
        hl = w
        del A, ptr, src_data, src_indices
        low_ptr = np.zeros(n + 1, dtype=ix)
        np.cumsum(low_count, out=low_ptr[1:])
        # the upper triangle in new arrays, transposed from the lower one; then the arrays
        # that held A shrink (in place) to the lower triangle
        up_data = np.empty(hl, dtype=data.dtype)
        up_indices = np.empty(hl, dtype=ix)
        up_ptr = _transpose_reversed(data, indices, low_ptr, n, up_data, up_indices)
        arrays = [data, indices]
        del data, indices
        data, indices = _shrunk(arrays, 0, hl), _shrunk(arrays, 1, hl)
        lower = sp.csr_matrix((data, indices, low_ptr), shape=(n, n), copy=False)
        upper = sp.csr_matrix((up_data, up_indices, up_ptr), shape=(n, n), copy=False)
        lower.has_sorted_indices = upper.has_sorted_indices = True
        return cls(lower, upper, diagonal)

    def astype(self, dtype) -> "SymmetricHalves":
        """The halves with their values (and diagonal) cast to ``dtype``; the index arrays
        are shared."""
        dtype = np.dtype(dtype)
        if dtype == self.dtype:
            return self

        def cast(M):
            out = sp.csr_matrix((M.data.astype(dtype), M.indices, M.indptr), shape=M.shape, copy=False)
            out.has_sorted_indices = True
            return out

        return SymmetricHalves(cast(self.lower), cast(self.upper), self.diagonal.astype(dtype))

    # -- products --------------------------------------------------------------------------
    def upper_product(self, x: np.ndarray) -> np.ndarray:
        """Lᵀ x (the strict upper triangle), by a forward pass over ``upper``."""
        return (self.upper @ x[::-1])[::-1] - self.diagonal * x

    def lower_product(self, x: np.ndarray) -> np.ndarray:
        """L x (the strict lower triangle)."""
        return self.lower @ x - self.diagonal * x

    def __matmul__(self, x):
        x = np.asarray(x)
        if x.ndim != 1:
            return np.stack([self @ x[:, k] for k in range(x.shape[1])], axis=1)
        return self.lower @ x + (self.upper @ x[::-1])[::-1] - self.diagonal * x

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
        up = self.upper
        n = self.shape[0]
        xr = np.empty(n, dtype=self.dtype)
        for _ in range(sweeps):
            c = np.ascontiguousarray((b - self.lower_product(x))[::-1], dtype=self.dtype)
            gs(up.indptr, up.indices, up.data, xr, c, 0, n, 1)
            x[:] = xr[::-1]
        return x


def _kernel():
    from pyamg.amg_core import gauss_seidel

    return gauss_seidel


def _row_blocks(ptr: np.ndarray, block: int):
    """(r0, r1) ranges of rows holding about ``block`` entries each."""
    n = len(ptr) - 1
    r0 = 0
    while r0 < n:
        r1 = int(np.searchsorted(ptr, ptr[r0] + block, side="right")) - 1
        r1 = min(max(r1, r0 + 1), n)
        yield r0, r1
        r0 = r1


def _owner(a: np.ndarray):
    """The array that owns ``a``'s whole block (``a`` itself, or the array it views: scipy's
    constructors wrap the arrays they are given in views), or None."""
    base = a if a.base is None else a.base
    if (isinstance(base, np.ndarray) and base.base is None and base.flags.owndata and base.ndim == 1
            and base.dtype == a.dtype and base.size == a.size and base.ctypes.data == a.ctypes.data):
        return base
    return None


def _shrunk(arrays: list, i: int, k: int) -> np.ndarray:
    """The first ``k`` entries of ``arrays[i]`` (dropped from the list, so that the caller
    holds no reference that would make numpy refuse): its block shrunk in place (the freed
    tail goes back to the system), else a copy."""
    a = arrays[i]
    arrays[i] = None
    if a.base is None and a.flags.owndata:
        try:
            a.resize(k, refcheck=True)
            return a
        except ValueError:
            pass
    return a[:k].copy()


def _transpose_reversed(data, indices, low_ptr, n: int, up_data, up_indices) -> np.ndarray:
    """Write (L + D)ᵀ in reversed numbering into ``up_data`` / ``up_indices`` from the
    lower triangle (the first entries of ``data`` / ``indices``, rows ``low_ptr``); returns
    its row pointer.

    The entry (i, j) of the lower triangle is the entry (j, i) of the upper one: row j of
    the upper triangle takes, in order of i, the lower triangle's column j. Reversed, it
    is row n−1−j with column n−1−i, stored at position h − 1 − p where p is its position
    in the upper triangle in row order (h entries). The lower triangle is transposed block
    of rows by block (scipy's counting sort per block), so no temporary of all entries is
    made."""
    ix = indices.dtype
    h = len(up_data)
    col_count = np.zeros(n, dtype=np.int64)
    for r0, r1 in _row_blocks(low_ptr, BLOCK):
        col_count += np.bincount(indices[low_ptr[r0]:low_ptr[r1]], minlength=n)
    u_ptr = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(col_count, out=u_ptr[1:])
    # the reversed position of the next entry of every upper row
    last = (h - 1) - u_ptr[:-1]
    for r0, r1 in _row_blocks(low_ptr, TRANSPOSE_BLOCK):
        s, e = int(low_ptr[r0]), int(low_ptr[r1])
        # the block's columns lie in [c0, r1) (a lower triangle): its transpose costs
        # O(r1 − c0), not O(n), per block
        c0 = int(indices[s:e].min())
        blk = sp.csr_matrix((data[s:e], indices[s:e] - c0, low_ptr[r0:r1 + 1] - s), shape=(r1 - r0, r1 - c0),
                            copy=False)
        csc = blk.tocsc()  # columns j, their entries in order of row
        counts = np.diff(csc.indptr)
        dest = np.repeat(last[c0:r1] + csc.indptr[:-1], counts)
        dest -= np.arange(csc.nnz)
        last[c0:r1] -= counts
        up_data[dest] = csc.data
        up_indices[dest] = (n - 1 - r0) - csc.indices
        del csc, dest
    return (h - u_ptr[::-1]).astype(ix)
