"""polyfem.halves: a symmetric matrix as its lower triangle in row order and its upper
triangle in reversed numbering; products and Gauss-Seidel sweeps equal those of the CSR
matrix (pyamg's sweeps as the reference)."""

import tracemalloc

import numpy as np
import pytest
import scipy.sparse as sp
from pyamg.amg_core import gauss_seidel

from polyfem import halves
from polyfem.halves import SymmetricHalves


def spd(n, density=0.3, seed=1):
    """A random sparse SPD matrix (diagonally dominant) with about density·n² entries."""
    rng = np.random.default_rng(seed)
    m = max(1, int(density * n * n / 2))
    B = sp.coo_matrix((rng.random(m), (rng.integers(0, n, m), rng.integers(0, n, m))), shape=(n, n))
    return (B + B.T + sp.identity(n) * n).tocsr()


def sweeps(A, b, k, x=None, backward=False):
    """k pyamg Gauss-Seidel sweeps on the CSR matrix A from x (default 0)."""
    n = A.shape[0]
    x = np.zeros(n) if x is None else x.copy()
    for _ in range(k):
        if backward:
            gauss_seidel(A.indptr, A.indices, A.data, x, b, n - 1, -1, -1)
        else:
            gauss_seidel(A.indptr, A.indices, A.data, x, b, 0, n, 1)
    return x


@pytest.fixture(params=[3, 1 << 24], ids=["blocks of 3 entries", "one block"])
def blocks(request, monkeypatch):
    monkeypatch.setattr(halves, "BLOCK", request.param)
    monkeypatch.setattr(halves, "TRANSPOSE_BLOCK", request.param)
    monkeypatch.setattr(halves, "TRANSPOSE_BLOCKS", 10**9)


@pytest.mark.parametrize("n", [1, 2, 7, 60])
@pytest.mark.parametrize("overwrite", [False, True])
def test_products_and_sweeps_equal_the_csr_matrix(blocks, n, overwrite):
    A = spd(n)
    rng = np.random.default_rng(n)
    x, b = rng.random(n), rng.random(n)
    H = SymmetricHalves.from_csr(A.copy(), overwrite=overwrite)
    assert H.shape == A.shape and H.nnz == A.nnz
    assert abs(H.tocsr() - A).max() == 0.0
    np.testing.assert_allclose(H @ x, A @ x, rtol=1e-14, atol=1e-13)
    np.testing.assert_array_equal(H.diagonal, A.diagonal())
    # the lower triangle in row order; the upper one is lower triangular in reversed numbering
    assert sp.triu(H.lower, 1).nnz == 0 and sp.triu(H.upper, 1).nnz == 0
    R = sp.csr_matrix(np.eye(n)[::-1])
    assert abs(R @ H.upper @ R - sp.triu(A)).max() == 0.0
    for k in (1, 2, 3):
        y, r = H.forward(b, k)
        np.testing.assert_allclose(y, sweeps(A, b, k), rtol=1e-13, atol=1e-14)
        np.testing.assert_allclose(r, b - A @ y, rtol=1e-12, atol=1e-12)  # the residual it returns
        z = H.backward(x.copy(), b, k)
        np.testing.assert_allclose(z, sweeps(A, b, k, x, backward=True), rtol=1e-13, atol=1e-14)


def test_single_precision_shares_the_index_arrays():
    A = spd(30)
    H = SymmetricHalves.from_csr(A)
    H32 = H.astype(np.float32)
    assert H32.dtype == np.float32 and H32.diagonal.dtype == np.float32
    assert np.shares_memory(H32.lower.indices, H.lower.indices)
    assert all(np.shares_memory(a[0].indices, b[0].indices) for a, b in zip(H32.parts, H.parts))
    b = np.arange(30, dtype=np.float32)
    y, r = H32.forward(b)
    assert y.dtype == np.float32
    np.testing.assert_allclose(y, sweeps(A, b.astype(float), 1), rtol=1e-5)
    assert H.astype(np.float64) is H


def owning(M):
    """M with arrays that own their blocks, as an assembled matrix has."""
    return sp.csr_matrix((M.data.copy(), M.indices.copy(), M.indptr.copy()), shape=M.shape)


def traced_peak(f):
    tracemalloc.start()
    try:
        out = f()
        return out, tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


def test_overwrite_builds_both_triangles_in_the_matrix_arrays(monkeypatch):
    """With overwrite, both triangles are built in A's arrays: the build allocates the upper
    triangle's last rows (about n entries) and blocks of temporaries only; without, arrays of
    A's size."""
    monkeypatch.setattr(halves, "BLOCK", 1 << 14)
    monkeypatch.setattr(halves, "TRANSPOSE_BLOCK", 1 << 14)
    monkeypatch.setattr(halves, "TRANSPOSE_BLOCKS", 10**9)
    ref = spd(30000, density=0.001)  # 9·10⁵ entries: the blocks' temporaries are a few % of them
    size = ref.data.nbytes + ref.indices.nbytes
    A = owning(ref)
    H, peak = traced_peak(lambda: SymmetricHalves.from_csr(A, overwrite=True))
    assert A.nnz == 0  # destroyed
    assert peak < 0.4 * size, peak / size  # (the per-row arrays: diagonal, counts, pointers)
    x = np.linspace(0, 1, 30000)
    np.testing.assert_allclose(H @ x, ref @ x, rtol=1e-14)
    B = owning(ref)
    H, peak = traced_peak(lambda: SymmetricHalves.from_csr(B))
    assert B.nnz == ref.nnz and peak > 1.0 * size, peak / size
    # arrays that view a larger block are not reused: the halves are then a copy
    V = owning(ref)
    V.data = np.r_[V.data, 0.0][:-1]
    H = SymmetricHalves.from_csr(V, overwrite=True)
    np.testing.assert_allclose(H @ x, ref @ x, rtol=1e-14)


def test_without_overwrite_the_matrix_is_kept():
    A = spd(20)
    ref = A.copy()
    SymmetricHalves.from_csr(A)
    assert abs(A - ref).max() == 0.0 and A.nnz == ref.nnz


def test_only_the_lower_triangle_is_read():
    """An entry that a sparse product rounded to zero on one side only (scipy drops exact
    zeros) is mirrored from the lower triangle."""
    A = spd(10).tolil()
    A[7, 2] = 0.0
    A[2, 7] = 1e-17
    A = A.tocsr()
    A.eliminate_zeros()
    H = SymmetricHalves.from_csr(A)
    M = H.tocsr().toarray()
    assert M[2, 7] == M[7, 2] == 0.0
    np.testing.assert_array_equal(M, np.tril(A.toarray()) + np.tril(A.toarray(), -1).T)


def test_duplicates_and_unsorted_columns_are_summed_first():
    A = spd(15)
    coo = A.tocoo()
    dup = sp.csr_matrix((np.r_[coo.data / 2, coo.data / 2], (np.r_[coo.row, coo.row], np.r_[coo.col, coo.col])),
                        shape=A.shape)
    dup.has_canonical_format = False
    H = SymmetricHalves.from_csr(dup)
    np.testing.assert_allclose(H.tocsr().toarray(), A.toarray(), rtol=1e-15)


def test_unsorted_columns_are_taken_as_they_are(blocks):
    """pyamg's coarse operators come with unsorted columns: they are not sorted (the sweeps
    and products take a row's entries in any order); a repeated diagonal entry is summed."""
    A = spd(40)
    rng = np.random.default_rng(3)
    U = A.copy()
    for i in range(40):  # shuffle every row's entries
        s, e = U.indptr[i], U.indptr[i + 1]
        p = rng.permutation(e - s)
        U.indices[s:e], U.data[s:e] = U.indices[s:e][p], U.data[s:e][p]
    U.has_sorted_indices = False
    b, x = rng.random(40), rng.random(40)
    for overwrite in (False, True):
        H = SymmetricHalves.from_csr(U.copy(), overwrite=overwrite)
        assert not H.lower.has_sorted_indices
        np.testing.assert_allclose(H @ x, A @ x, rtol=1e-14)
        np.testing.assert_allclose(H.forward(b, 2)[0], sweeps(A, b, 2), rtol=1e-13)
        np.testing.assert_allclose(H.backward(x.copy(), b, 2), sweeps(A, b, 2, x, backward=True), rtol=1e-13)
    # the diagonal of row 5 stored twice (its two halves), columns unsorted
    s5 = U.indptr[6]
    data = np.insert(U.data, s5, 0.0)
    indices = np.insert(U.indices, s5, 5)
    ptr = U.indptr.copy()
    ptr[6:] += 1
    d5 = np.flatnonzero(indices[ptr[5]:ptr[6]] == 5) + ptr[5]
    data[d5] = A[5, 5] / 2
    D = sp.csr_matrix((data, indices, ptr), shape=U.shape)
    D.has_sorted_indices = False
    H = SymmetricHalves.from_csr(D)
    np.testing.assert_allclose(H.tocsr().toarray(), A.toarray(), rtol=1e-14)


def test_bad_matrices_are_named():
    A = spd(6).tolil()
    A[4, 4] = 0.0
    A = A.tocsr()
    A.eliminate_zeros()
    with pytest.raises(ValueError, match="row 4 has no"):
        SymmetricHalves.from_csr(A)
    with pytest.raises(ValueError, match="not square"):
        SymmetricHalves.from_csr(sp.csr_matrix(np.ones((2, 3))))
