"""Sparse kernels: local blocks -> canonical CSR, cached clique patterns, restriction
Pᵀ A P, and the gradient operator. They know no element family and no mesh kind; the
assembler (:mod:`polyfem.assembly`) and the families that build global operators directly
(:class:`polyfem.elements.base.AssembledElement`) both use them.

Index conventions: a DoF block array ``dofs`` is (m, k) (m blocks of k global indices), a
block array is (m, k, k) with ``blocks[c, i, j]`` the entry (dofs[c, i], dofs[c, j]).
"""

from __future__ import annotations

import threading
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from polyfem import sorting
from polyfem.lazy import lazy_module
from polyfem.mesh.cache import cached

csgraph = lazy_module("scipy.sparse.csgraph")  # it loads scipy.sparse.linalg (start-up time)

def _flat_blocks(blocks):
    """(corner_major, flat data) of (m, k, k) blocks: the (m, k, k) view of a C-contiguous
    (k, k, m) array (the polygon families' corner-major layout) is read in memory order."""
    blocks = np.asarray(blocks)
    if blocks.ndim == 3 and not blocks.flags.c_contiguous and blocks.transpose(1, 2, 0).flags.c_contiguous:
        return True, blocks.transpose(1, 2, 0).ravel()
    return False, blocks.ravel()


def scatter(dofs_list, blocks_list, n_rows, n_cols=None) -> sp.csr_matrix:
    """Sum local blocks (m, k, k) at their DoFs (m, k) into an (n_rows, n_cols) CSR matrix
    in canonical form (sorted indices, duplicates summed).

    A block array may also be the (m, k, k) view of a C-contiguous (k, k, m) array (the
    corner-major layout of the polygon families)."""
    n_cols = n_rows if n_cols is None else n_cols
    # int32 triplets: scipy would otherwise convert int64 indices, one more copy of each
    idx = np.int32 if max(n_rows, n_cols) < 2**31 - 1 else np.int64
    T = sum(d.shape[0] * d.shape[1] ** 2 for d in dofs_list)
    if T == 0:
        return sp.csr_matrix((n_rows, n_cols))
    if T > SCATTER_MAX_TRIPLETS:
        return _scatter_by_rows(dofs_list, blocks_list, n_rows, n_cols, T, idx)
    # the triplets of Kᵀ, written straight into preallocated arrays block by block, k
    # consecutive entries of one row of Kᵀ at a time, so that the counting sort below writes
    # them into one row (better locality than corner-major order)
    dtype = np.result_type(*[np.asarray(b).dtype for b in blocks_list])
    isz, dsz = np.dtype(idx).itemsize, np.dtype(dtype).itemsize
    # the T-sized arrays live in a reused scratch buffer and only K's nnz-sized arrays are
    # new: first touches of fresh pages are a large part of a cold build. Wider items
    # first, so that every view is aligned whatever T. An assembly too large for the pool
    # computes K's arrays in fresh cols/data arrays instead (no copy out: the peak of a
    # large COO route stays 28 B per triplet)
    pooled = T * (2 * dsz + 3 * isz) <= SCRATCH_MAX_BYTES
    if pooled:
        scratch = _scratch(T * (2 * dsz + 3 * isz))
        data, d1, rows, cols, ix1 = scratch_views(scratch, T, (dtype, dtype, idx, idx, idx))
    else:
        scratch = np.empty(T * (dsz + 2 * isz), dtype=np.uint8)
        d1, rows, ix1 = scratch_views(scratch, T, (dtype, idx, idx))
        cols, data = np.empty(T, dtype=idx), np.empty(T, dtype=dtype)
    o = 0
    for dofs, blocks in zip(dofs_list, blocks_list):
        m, k = dofs.shape
        t = m * k * k
        data[o:o + t].reshape(m, k, k)[...] = np.asarray(blocks).transpose(0, 2, 1)
        rows[o:o + t].reshape(m, k, k)[...] = dofs[:, :, None]
        cols[o:o + t].reshape(m, k, k)[...] = dofs[:, None, :]
        o += t
    try:
        return _triplets_to_csr(rows, cols, data, n_cols, n_rows, ix1, d1, copy=pooled)
    finally:
        if pooled:
            _release(scratch)


SCATTER_MAX_TRIPLETS = 50_000_000  # above: by ranges of rows (the triplets cost 28 B each)


def _scatter_by_rows(dofs_list, blocks_list, n_rows, n_cols, T, idx) -> sp.csr_matrix:
    """scatter() of a large assembly, by ranges of rows: the triplets of one
    range at a time (about SCATTER_MAX_TRIPLETS of them), so that the peak is K's own
    arrays (twice, while the ranges are joined) plus one range's triplets."""
    parts = max(2, -(-T // SCATTER_MAX_TRIPLETS))
    # ranges of about equal triplet counts: the rows' triplet counts from the blocks
    per_row = np.zeros(n_rows, dtype=np.int64)
    for d in dofs_list:
        per_row += np.bincount(d.ravel(), minlength=n_rows) * d.shape[1]
    cuts = np.searchsorted(np.cumsum(per_row), np.arange(1, parts) * (T / parts))
    edges = np.unique(np.concatenate([[0], cuts, [n_rows]]))
    indptr, indices, data = [np.zeros(1, dtype=np.int64)], [], []
    for lo, hi in zip(edges[:-1], edges[1:]):
        rows, cols, vals = [], [], []
        for dofs, blocks in zip(dofs_list, blocks_list):
            ci, li = np.nonzero((dofs >= lo) & (dofs < hi))
            k = dofs.shape[1]
            rows.append(np.repeat(dofs[ci, li] - lo, k).astype(idx))
            cols.append(dofs[ci].ravel().astype(idx))
            vals.append(np.asarray(blocks)[ci, li, :].ravel())
        rows, cols, vals = np.concatenate(rows), np.concatenate(cols), np.concatenate(vals)
        # the triplets of the range's Kᵀ: (cols, rows) in a (n_cols, hi - lo) matrix
        part = _triplets_to_csr(cols, rows, vals, n_cols, int(hi - lo), copy=True)
        del rows, cols, vals
        indptr.append(part.indptr[1:].astype(np.int64) + indptr[-1][-1])
        indices.append(part.indices)
        data.append(part.data)
    indptr = np.concatenate(indptr)
    ix = np.int32 if indptr[-1] < 2**31 - 1 and n_cols < 2**31 - 1 else np.int64
    K = sp.csr_matrix((np.concatenate(data), np.concatenate(indices).astype(ix, copy=False), indptr.astype(ix)),
                      shape=(n_rows, n_cols))
    K.has_canonical_format = True
    return K


def clique_csr(dofs_list, n: int) -> sp.csr_matrix:
    """The (n, n) CSR matrix of zeros with the pattern of the DoF blocks ``dofs_list`` (each
    row of a (m, k) array couples its k DoFs with each other), indices sorted: Cᵀ C of the
    incidence matrix C (blocks × DoFs), one sparse product that needs no triplets (the
    pattern of :func:`add_blocks`)."""
    dofs = [np.asarray(d) for d in dofs_list if d.size]
    if not dofs:
        return sp.csr_matrix((n, n))
    idx = np.int32 if n < 2**31 - 1 else np.int64
    cols = np.concatenate([d.ravel() for d in dofs]).astype(idx)
    lengths = np.concatenate([np.full(d.shape[0], d.shape[1]) for d in dofs])
    indptr = np.concatenate([[0], np.cumsum(lengths)])
    C = sp.csr_matrix((np.ones(len(cols)), cols, indptr), shape=(len(lengths), n))
    K = (C.T.tocsr() @ C).tocsr()
    del C
    K.sort_indices()
    K.data[:] = 0.0
    return K


def add_blocks(K: sp.csr_matrix, dofs: np.ndarray, blocks: np.ndarray) -> None:
    """K += the blocks (m, k, k) at their DoFs (m, k), in K's own data (K CSR with sorted
    indices whose pattern holds every pair of a block's DoFs: :func:`clique_csr`). The
    positions are found among the rows the blocks touch only (memory of the order of the
    blocks, not of K)."""
    m, k = dofs.shape
    if m == 0:
        return
    n = K.shape[1]
    rows, inv = np.unique(dofs, return_inverse=True)
    starts = K.indptr[rows].astype(np.int64)
    lengths = K.indptr[rows + 1].astype(np.int64) - starts
    offsets = np.concatenate([[0], np.cumsum(lengths)])
    at = np.repeat(starts - offsets[:-1], lengths) + np.arange(offsets[-1])  # K's positions of those rows
    keys = np.repeat(np.arange(len(rows), dtype=np.int64) * n, lengths) + K.indices[at]  # increasing
    query = (inv.reshape(m, k).astype(np.int64)[:, :, None] * n + dofs[:, None, :]).ravel()
    found = np.searchsorted(keys, query)
    if found.max(initial=0) >= len(keys) or not np.array_equal(keys[np.minimum(found, len(keys) - 1)], query):
        raise ValueError("add_blocks: a block couples DoFs outside the matrix's pattern")
    pos = at[found]
    del keys, at, found, query
    # blocks of one batch share entries (cells that share DoFs): summed first
    order = sorting.argsort(pos)
    ps = pos[order]
    first = np.flatnonzero(np.r_[True, ps[1:] != ps[:-1]])
    K.data[ps[first]] += np.add.reduceat(np.asarray(blocks).reshape(-1)[order], first)


#: rows of A per block of :func:`galerkin_product`
GALERKIN_ROWS = 1 << 17


def galerkin_product(A: sp.csr_matrix, P: sp.csr_matrix) -> sp.csr_matrix:
    """Pᵀ A P (CSR), by blocks of A's rows: A P of all rows at once, the largest
    intermediate, would have as many entries as A has rows times P's couplings (for
    quadratic virtual refinement more than A itself)."""
    A, P = A.tocsr(), P.tocsr()
    out = None
    for s in range(0, A.shape[0], GALERKIN_ROWS):
        rows = slice(s, min(s + GALERKIN_ROWS, A.shape[0]))
        part = (P[rows].T.tocsr() @ (A[rows] @ P)).tocsr()
        out = part if out is None else out + part
    return sp.csr_matrix((P.shape[1], P.shape[1])) if out is None else out.tocsr()


def scratch_views(buf: np.ndarray, n: int, dtypes) -> list[np.ndarray]:
    """Consecutive (n,) arrays of the given dtypes in the byte buffer ``buf`` (aligned if the
    dtypes come in order of decreasing item size)."""
    out, o = [], 0
    for dt in dtypes:
        size = n * np.dtype(dt).itemsize
        out.append(buf[o:o + size].view(dt))
        o += size
    return out


SCRATCH_POOL: list[np.ndarray] = []
_SCRATCH_LOCK = threading.Lock()
SCRATCH_MAX_BYTES = 64 << 20  # kept between assemblies (larger ones are allocated each time)


def _scratch(nbytes: int) -> np.ndarray:
    """A byte buffer of at least ``nbytes``: a spare one of an earlier assembly if there is
    one (taken out of the pool, so concurrent assemblies never share one), else new."""
    with _SCRATCH_LOCK:
        for i, b in enumerate(SCRATCH_POOL):
            if b.nbytes >= nbytes:
                return SCRATCH_POOL.pop(i)
    return np.empty(nbytes, dtype=np.uint8)


def _release(buf: np.ndarray) -> None:
    """Return a scratch buffer to the pool (the pool keeps at most SCRATCH_MAX_BYTES)."""
    if buf.nbytes > SCRATCH_MAX_BYTES:
        return
    with _SCRATCH_LOCK:
        SCRATCH_POOL.append(buf)
        SCRATCH_POOL.sort(key=lambda b: b.nbytes)
        while sum(b.nbytes for b in SCRATCH_POOL) > SCRATCH_MAX_BYTES:
            SCRATCH_POOL.pop(0)


def _triplets_to_csr(rows_t, cols_t, data, n_rows_t, n_cols_t, ix1=None, d1=None, copy=False) -> sp.csr_matrix:
    """The canonical CSR of K from the triplets of Kᵀ ((n_rows_t, n_cols_t) = Kᵀ's shape).

    ``cols_t`` and ``data`` are overwritten: K's indices and values are computed in them (and
    copied out to nnz-sized arrays if ``copy``, e.g. when they are scratch memory);
    ``ix1``, ``d1``: work arrays like them (allocated if not given).

    Two stable counting sorts, no comparison sort: triplets -> CSR of Kᵀ (grouped by the
    columns of K), whose transposition visits them in column order, so each row of K comes
    out with sorted columns and its duplicates adjacent (summed in the blocks' order, so
    symmetric blocks give an exactly symmetric K). scipy's ``coo.tocsr()`` instead sorts
    every row with a comparison sort."""
    try:
        from scipy.sparse._sparsetools import coo_tocsr, csr_sum_duplicates, csr_tocsc
    except ImportError:  # a scipy without these kernels: its public (row-sorting) route
        return sp.coo_matrix((data, (cols_t, rows_t)), shape=(n_cols_t, n_rows_t)).tocsr()
    T = len(data)
    idx = rows_t.dtype
    ip1 = np.empty(n_rows_t + 1, dtype=idx)
    ix1 = np.empty(T, dtype=idx) if ix1 is None else ix1
    d1 = np.empty(T, dtype=data.dtype) if d1 is None else d1
    coo_tocsr(n_rows_t, n_cols_t, T, rows_t, cols_t, data, ip1, ix1, d1)
    # the transposition writes into the triplets' buffers: memory already touched (first
    # touches of fresh pages cost more than these sorts)
    indptr, indices, values = np.empty(n_cols_t + 1, dtype=idx), cols_t, data
    csr_tocsc(n_rows_t, n_cols_t, ip1, ix1, d1, indptr, indices, values)
    del ip1, ix1, d1
    csr_sum_duplicates(n_cols_t, n_rows_t, indptr, indices, values)
    nnz = int(indptr[-1])
    if copy or 2 * nnz < T:  # (as scipy's prune: do not keep twice the memory alive through views)
        values, indices = values[:nnz].copy(), indices[:nnz].copy()
    K = sp.csr_matrix((values[:nnz], indices[:nnz], indptr), shape=(n_cols_t, n_rows_t))
    K.has_canonical_format = True  # sorted, summed: scipy would check it again row by row
    return K


PATTERN_MAX_TRIPLETS = 10_000_000  # slots 8 B per triplet; building one peaks at ~10x that
PATTERN_REQUESTS = 3  # build the pattern at the third assembly with the same DoF blocks
PATTERNS_PER_MESH = 4
CLIQUE_PATTERNS = "clique_patterns"  # their key in the mesh cache (kept when element caches are dropped)


class CliquePattern:
    """The CSR pattern of a list of DoF blocks (each row of a (m, k) block couples its k
    DoFs with each other: the polygons of a surface mesh, the diamonds of its edges) and
    the CSR slot of every local entry.

    With it, assembling the local blocks is one ``np.bincount`` into the slots instead of
    a COO sort. It depends only on the connectivity and is kept
    on the mesh. Building it costs about two COO sorts, so :func:`clique_pattern` builds it
    at the third assembly with the same blocks: a Poisson solve (stiffness and mass) costs
    what the COO route costs, and a study that reuses the mesh gains from then on.
    """

    def __init__(self, dofs_list, n: int):
        T = sum(d.shape[0] * d.shape[1] ** 2 for d in dofs_list)
        # triplets in (m, k, k) order per block; a composite key (row, col, triplet) sorts
        # them in one pass (numpy's vectorized int64 sort) when it fits in 63 bits
        rows = np.concatenate([np.repeat(d.ravel(), d.shape[1]) for d in dofs_list]).astype(np.int64)
        cols = np.concatenate([np.broadcast_to(d[:, None, :], (d.shape[0], d.shape[1], d.shape[1])).ravel()
                               for d in dofs_list]).astype(np.int64)
        key = rows * n + cols
        if n * n * max(T, 1) < 2**62:
            order = np.sort(key * T + np.arange(T)) % T
        else:
            order = sorting.argsort(key)
        ks_sorted = key[order]
        new = np.empty(T, dtype=bool)
        new[:1] = True
        np.not_equal(ks_sorted[1:], ks_sorted[:-1], out=new[1:])
        slot = np.empty(T, dtype=np.intp)
        slot[order] = np.cumsum(new) - 1
        uniq = ks_sorted[new]
        urow = uniq // n
        self.n = n
        self.indices = (uniq - urow * n).astype(np.int32)
        self.indptr = np.zeros(n + 1, dtype=np.int32)
        np.cumsum(np.bincount(urow, minlength=n), out=self.indptr[1:])
        self.slots, o = [], 0
        for d in dofs_list:
            m, k = d.shape
            self.slots.append(slot[o:o + m * k * k].reshape(m, k, k))
            o += m * k * k
        self._cm = {}

    def _slot(self, i, corner_major):
        if not corner_major:
            return self.slots[i].ravel()
        if i not in self._cm:
            self._cm[i] = np.ascontiguousarray(self.slots[i].transpose(1, 2, 0)).ravel()
        return self._cm[i]

    def assemble(self, blocks_list) -> sp.csr_matrix:
        """Sum the blocks ((m, k, k), or views of (k, k, m)), in the order of the DoF blocks,
        into CSR."""
        slots, data = [], []
        for i, blocks in enumerate(blocks_list):
            cm, flat = _flat_blocks(blocks)
            slots.append(self._slot(i, cm))
            data.append(flat)
        cat = (lambda a: a[0]) if len(slots) == 1 else np.concatenate
        vals = np.bincount(cat(slots), weights=cat(data), minlength=len(self.indices))
        A = sp.csr_matrix((vals, self.indices.copy(), self.indptr.copy()), shape=(self.n, self.n))
        A.has_sorted_indices = True
        return A


class _PatternEntry:
    def __init__(self, dofs_list, n):
        self.dofs, self.n, self.requests, self.pattern = list(dofs_list), n, 0, None

    def matches(self, dofs_list, n) -> bool:
        return n == self.n and len(dofs_list) == len(self.dofs) and all(
            a is b or (a.shape == b.shape and np.array_equal(a, b)) for a, b in zip(dofs_list, self.dofs))


def clique_pattern(mesh, dofs_list, n: int):
    """The :class:`CliquePattern` of the DoF blocks ``dofs_list`` on ``mesh`` once they have
    been assembled PATTERN_REQUESTS times (blocks equal to earlier ones, not only the same
    arrays: the diamonds are rebuilt on every call), else None. Not for more than
    PATTERN_MAX_TRIPLETS triplets: the slots take 8 bytes each."""
    if not dofs_list:
        return None
    entries = cached(mesh, CLIQUE_PATTERNS, list)
    entry = next((e for e in entries if e.matches(dofs_list, n)), None)
    if entry is None:
        entry = _PatternEntry(dofs_list, n)
        entries.append(entry)
        del entries[:-PATTERNS_PER_MESH]
    entry.requests += 1
    if entry.pattern is None and entry.requests >= PATTERN_REQUESTS and \
            sum(d.shape[0] * d.shape[1] ** 2 for d in dofs_list) <= PATTERN_MAX_TRIPLETS:
        entry.pattern = CliquePattern(entry.dofs, n)
    return entry.pattern


#: entries per block of the passes over a matrix's arrays (principal_submatrix)
BLOCK = 1 << 22


def components(A: sp.csr_matrix) -> tuple[int, np.ndarray]:
    """(count, labels) of the connected components of the graph of a structurally symmetric
    sparse matrix A. For a symmetric pattern the strongly connected components are the
    undirected ones, and scipy finds them on A's own index arrays, where its undirected
    search first builds the transpose (a copy of A's pattern and values)."""
    return csgraph.connected_components(A.tocsr(), directed=True, connection="strong")


def summed_csr(data: np.ndarray, indices: np.ndarray, indptr: np.ndarray, shape) -> sp.csr_matrix:
    """The CSR matrix of rows that may repeat a column, the repeats summed, in the arrays
    ``data`` and ``indices`` themselves (which the caller hands over): sorted and summed in
    place, then shrunk to the summed length in place (a reallocation of the block, not a
    second copy of the largest arrays of an assembly)."""
    out = sp.csr_matrix((data, indices, indptr), shape=shape)
    out.has_canonical_format = False
    out.sum_duplicates()
    nnz = out.nnz
    own = (out.data.base is data and out.indices.base is indices and data.flags.owndata and indices.flags.owndata
           and nnz < len(data))
    if not own:
        return out
    indptr = out.indptr
    del out  # its views of data and indices are the only other references
    data.resize(nnz, refcheck=False)
    indices.resize(nnz, refcheck=False)
    out = sp.csr_matrix((data, indices, indptr), shape=shape)
    out.has_canonical_format = True
    return out


def row_blocks(ptr: np.ndarray, block: int):
    """(r0, r1) ranges of consecutive rows of a CSR row pointer ``ptr`` holding about
    ``block`` entries each (at least one row each)."""
    n = len(ptr) - 1
    r0 = 0
    while r0 < n:
        r1 = int(np.searchsorted(ptr, ptr[r0] + block, side="right")) - 1
        r1 = min(max(r1, r0 + 1), n)
        yield r0, r1
        r0 = r1


def block_owner(a: np.ndarray) -> np.ndarray | None:
    """The 1-D array that owns the whole memory block of ``a`` (``a`` itself, or the array
    it views whole: scipy's sparse constructors wrap the arrays they are given in views),
    or None. Only such a block can be reused, and resized, in place."""
    base = a if a.base is None else a.base
    if (isinstance(base, np.ndarray) and base.base is None and base.flags.owndata and base.ndim == 1
            and base.dtype == a.dtype and base.size == a.size and base.ctypes.data == a.ctypes.data):
        return base
    return None


def _shrunk(views: list, i: int, k: int) -> np.ndarray:
    """The first ``k`` entries of ``views[i]`` (which is dropped from the list): the block
    that holds them shrunk in place when nothing else refers to it, else a view."""
    a = views[i]
    views[i] = None
    base = block_owner(a)
    if base is None:
        return a[:k]
    del a
    try:
        base.resize(k)  # numpy refuses while another array or name refers to the block
    except ValueError:
        return base[:k]
    return base


def principal_submatrix(A: sp.csr_matrix, idx: np.ndarray, overwrite: bool = False) -> sp.csr_matrix:
    """A[idx][:, idx] for CSR A with sorted indices and sorted ``idx``, in one pass over A's
    entries: no intermediate row slice (at 10⁸ nonzeros that slice is as large as the
    result).

    ``overwrite=True`` builds the result in A's own data and index arrays (the kept entries
    moved to the front block by block, the arrays then shrunk in place): A is destroyed, and
    at no time are both matrices in memory. Only for a caller that holds the sole reference."""
    A = A.tocsr()
    n = A.shape[0]
    ix = A.indices.dtype
    new = np.full(n, -1, dtype=ix)
    new[idx] = np.arange(len(idx), dtype=ix)
    keep_row = np.zeros(n, dtype=bool)
    keep_row[idx] = True
    nnz = A.indptr[-1]
    mask = np.empty(nnz, dtype=bool)
    rows = np.repeat(keep_row, np.diff(A.indptr))
    for s in range(0, nnz, BLOCK):
        e = min(s + BLOCK, nnz)
        np.logical_and(new[A.indices[s:e]] >= 0, rows[s:e], out=mask[s:e])
    del rows
    per_row = np.diff(_prefix_counts(mask, A.indptr))[idx]  # kept entries of every kept row
    kept = int(per_row.sum())
    indptr = np.zeros(len(idx) + 1, dtype=np.int64 if kept >= 2**31 - 1 else ix)
    np.cumsum(per_row, out=indptr[1:])
    if overwrite:
        views, ordered = [A.data, A.indices], A.has_sorted_indices
        w = 0
        for s in range(0, nnz, BLOCK):  # w <= s: every write lands on entries already read
            e = min(s + BLOCK, nnz)
            m = mask[s:e]
            v, c = views[0][s:e][m], new[views[1][s:e][m]]
            views[0][w:w + len(v)], views[1][w:w + len(v)] = v, c
            w += len(v)
        del mask
        # the destroyed A keeps empty arrays (no view into the shrunk blocks is left)
        A.data, A.indices = np.zeros(0), np.zeros(0, dtype=ix)
        A.indptr = np.zeros(n + 1, dtype=ix)
        del A
        data, indices = (_shrunk(views, i, kept) for i in range(2))
        out = sp.csr_matrix((data, indices, indptr), shape=(len(idx), len(idx)))
        out.has_sorted_indices = ordered
        return out
    out_indices = np.empty(kept, dtype=ix)
    w = 0
    for s in range(0, nnz, BLOCK):
        e = min(s + BLOCK, nnz)
        c = new[A.indices[s:e][mask[s:e]]]
        out_indices[w:w + len(c)] = c
        w += len(c)
    out = sp.csr_matrix((A.data[mask], out_indices, indptr), shape=(len(idx), len(idx)))
    out.has_sorted_indices = A.has_sorted_indices
    return out


def _prefix_counts(mask: np.ndarray, positions: np.ndarray) -> np.ndarray:
    """(len(positions),) the number of true entries of ``mask`` before each of the sorted
    ``positions``, block by block (a cumulative sum of the whole mask, or numpy's reduceat
    with a wider dtype, would make an 8-byte copy of it)."""
    out = np.empty(len(positions), dtype=np.int64)
    total, j0 = 0, 0
    for s in range(0, len(mask), BLOCK):
        e = min(s + BLOCK, len(mask))
        j1 = int(np.searchsorted(positions, e, side="left"))
        cs = np.cumsum(mask[s:e], dtype=np.int64)
        p = positions[j0:j1].astype(np.int64) - s
        out[j0:j1] = total + np.where(p > 0, cs[np.maximum(p - 1, 0)], 0)
        total += int(cs[-1])
        j0 = j1
    out[j0:] = total
    return out


def scale_columns(A: sp.csr_matrix, w: np.ndarray) -> sp.csr_matrix:
    """A · diag(w) for CSR A, by scaling its entries (no sparse product)."""
    A = A.tocsr(copy=True)
    A.data *= w[A.indices]
    return A


def restrict(A, P: sp.csr_matrix, PT: sp.csr_matrix | None = None) -> sp.csr_matrix:
    """Pᵀ A P in CSR with sorted indices (A square, P CSR; PT = Pᵀ in CSR if known).

    Every product is CSR @ CSR: with scipy, ``P.T @ X`` is a CSC @ CSR product that first
    converts X to CSC and returns CSC, i.e. two transpositions of the large matrices."""
    if PT is None:
        PT = P.T.tocsr()
    K = PT @ (sp.csr_matrix(A) @ P)
    K.sort_indices()  # row by row: cache-friendly, unlike a double transposition
    return K


def gram_product(batches, n) -> sp.csr_matrix:
    """K = Gᵀ W G as one sparse product, for local gradients of low rank (q·d ≪ k, e.g.
    diamonds): far fewer triplets than the dense (k, k) blocks.

    ``batches``: objects with ``dofs`` (m, k), ``grad`` (m, q, d, k) and ``weights`` (m, q)
    (:class:`polyfem.elements.batches.GradientBatch`); n: the number of DoFs."""
    rows, cols, data, signs = [], [], [], []
    offset = 0
    for b in batches:
        m, q, d, k = b.grad.shape
        r = (offset + np.arange(m * q)).reshape(m, q)[:, :, None, None] * d + np.arange(d)[None, None, :, None]
        rows.append(np.broadcast_to(r, (m, q, d, k)).ravel())
        cols.append(np.broadcast_to(b.dofs[:, None, None, :], (m, q, d, k)).ravel())
        data.append((b.grad * np.sqrt(np.abs(b.weights))[:, :, None, None]).ravel())
        signs.append(np.repeat(np.sign(b.weights).ravel(), d))
        offset += m * q  # quadrature points so far
    d = batches[0].grad.shape[2]
    G = sp.coo_matrix((np.concatenate(data), (np.concatenate(rows), np.concatenate(cols))), shape=(offset * d, n)).tocsr()
    s = np.concatenate(signs)
    if np.all(s >= 0):
        return (G.T.tocsr() @ G).tocsr()
    return (G.T.tocsr() @ sp.diags(s) @ G).tocsr()


@dataclass
class GradientOperator:
    """Discrete gradient at quadrature points.

    ``G`` (nq·d, n) maps DoF values to the gradient at every quadrature point (row
    ``q·d + c`` is component c at point q); ``weights`` (nq,) the quadrature weights;
    ``points`` (nq, D) the points; ``cells`` (nq,) the cell of each point. ``W`` is the
    diagonal weight matrix on the rows of G, so that K = Gᵀ W G. Unpacks as ``G, W``.
    A family may give ``matvec`` (u -> G u without the matrix) and ``build`` (the matrix,
    formed on first use of ``G``) instead of the matrix itself: on large polyhedral meshes G
    has hundreds of entries per cell.
    """

    matrix: sp.csr_matrix | None
    weights: np.ndarray
    points: np.ndarray
    cells: np.ndarray
    dim: int
    matvec: object = None
    build: object = None
    n_dofs: int | None = None
    #: optional ``blocks(U)`` for U (n, c): yields (weights (k,), points (k, D), cells (k,),
    #: gradients (k, d, c)) chunk by chunk, so that error norms need no whole-mesh arrays
    blocks: object = None

    @property
    def G(self) -> sp.csr_matrix:
        if self.matrix is None:
            self.matrix = self.build()
        return self.matrix

    @property
    def n_cols(self) -> int:
        return self.matrix.shape[1] if self.matrix is not None else self.n_dofs

    @property
    def W(self) -> sp.dia_matrix:
        return sp.diags(np.repeat(self.weights, self.dim))

    def __iter__(self):
        yield self.G
        yield self.W

    def apply(self, u: np.ndarray) -> np.ndarray:
        """(nq, d) gradient of the DoF vector ``u`` at the quadrature points."""
        if self.matrix is None and self.matvec is not None:
            return np.asarray(self.matvec(u)).reshape(-1, self.dim)
        return (self.G @ u).reshape(-1, self.dim)


def elasticity_from_gradient(op: GradientOperator, lmbda, mu) -> sp.csr_matrix:
    """Elasticity from a gradient operator, DoFs interleaved: with H = ∇u at the points
    (H_ic = ∂_c u_i), K = Σ_q w_q [λ (tr H)² + μ (H:H + H:Hᵀ)] (the form of
    :func:`elasticity_blocks`). ``lmbda``, ``mu``: numbers, or (n_cells,) arrays taken at
    every point's cell (``op.cells``)."""
    d = op.dim
    lam_q = np.asarray(lmbda, dtype=float)[op.cells] if np.ndim(lmbda) else lmbda
    mu_q = np.asarray(mu, dtype=float)[op.cells] if np.ndim(mu) else mu
    # B maps interleaved u to H: row (q·d + c)·d + i, from G's row q·d + c and component i
    B = sp.kron(op.G, sp.identity(d), format="csr")
    nq = len(op.weights)
    w = np.repeat(op.weights * mu_q, d * d)
    # S swaps (c, i) -> (i, c) within every point's d x d block
    q, c, i = np.meshgrid(np.arange(nq), np.arange(d), np.arange(d), indexing="ij")
    S = sp.coo_matrix((np.ones(nq * d * d), (((q * d + c) * d + i).ravel(), ((q * d + i) * d + c).ravel())),
                      shape=(nq * d * d, nq * d * d)).tocsr()
    diag = ((np.arange(nq)[:, None] * d + np.arange(d)) * d + np.arange(d)).ravel()  # rows with c == i
    Dv = sp.coo_matrix((np.ones(nq * d), (np.repeat(np.arange(nq), d), diag)), shape=(nq, nq * d * d)).tocsr() @ B
    BtW = scale_columns(B.T.tocsr(), w)  # CSR @ CSR products only (see restrict)
    K = (BtW @ B + BtW @ (S @ B)) + scale_columns(Dv.T.tocsr(), op.weights * lam_q) @ Dv
    return K.tocsr()
