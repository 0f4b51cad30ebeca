"""The polygon clique pattern: from the third assembly on a mesh, assembly goes through
cached CSR slots and must give exactly the matrix of the COO route."""

import numpy as np
import pytest
import scipy.sparse as sp

import polyfem
from polyfem.mesh.cache import clear_cache, mesh_cache
from polyfem.sparse import CLIQUE_PATTERNS, CliquePattern, scatter
from polyfem.mesh.generate import (concave_square, irregular_triangle_square, triangle_sphere, voronoi_sphere,
                                   voronoi_square)


@pytest.mark.parametrize("make", [lambda: voronoi_square(300, seed=3, lloyd=2), lambda: concave_square(6),
                                  lambda: voronoi_sphere(200)])
@pytest.mark.parametrize("el", ["vr", "aw11", "degoes20", "harmonic", "p1", "diamond"])
def test_assembly_through_the_pattern_equals_the_coo_route(make, el):
    mesh = make()
    if el == "p1":  # triangle meshes of the same kinds
        mesh = irregular_triangle_square(8) if mesh.kind == "planar" else triangle_sphere(2)
    K1 = polyfem.stiffness(mesh, el)
    M1 = polyfem.mass(mesh, el)
    assert not built(mesh)  # stiffness + mass: the COO route
    drop_element_caches(mesh)
    K2 = polyfem.stiffness(mesh, el)
    M2 = polyfem.mass(mesh, el)
    assert abs(M1 - M2).max() <= 1e-15 * abs(M2).max()
    assert built(mesh)
    K1 = K1.sorted_indices()  # the diamond's sparse product leaves rows unsorted
    assert K2.has_canonical_format and K1.nnz == K2.nnz
    assert np.array_equal(K1.indptr, K2.indptr) and np.array_equal(K1.indices, K2.indices)
    assert abs(K1 - K2).max() <= 1e-15 * abs(K1).max()
    drop_element_caches(mesh)
    assert abs(polyfem.mass(mesh, el) - M2).max() <= 1e-15 * abs(M2).max()


def built(mesh):
    return any(e.pattern is not None for e in mesh_cache(mesh).get(CLIQUE_PATTERNS, []))


def drop_element_caches(mesh):
    """Drop everything but the clique patterns (the local batches are computed again)."""
    clear_cache(mesh, keep=lambda key: key == CLIQUE_PATTERNS)


def test_diamond_uses_dense_blocks_through_the_pattern_equal_to_the_sparse_product():
    # the diamond's rank-2 gradients: Gᵀ W G as a sparse product, later through the pattern
    mesh = voronoi_square(300, seed=3, lloyd=2)
    Ks = []
    for _ in range(4):
        drop_element_caches(mesh)
        Ks.append(polyfem.stiffness(mesh, "diamond"))
    assert built(mesh)
    for K in Ks[1:]:
        assert abs(K - Ks[0]).max() <= 1e-14 * abs(Ks[0]).max()
    assert (Ks[-1] != Ks[-1].T).nnz == 0 or abs(Ks[-1] - Ks[-1].T).max() <= 1e-15 * abs(Ks[-1]).max()


def test_pattern_sums_shared_entries_of_both_block_layouts():
    # two triangles sharing an edge, blocks given row-major for one group and corner-major
    # (the view of a (k, k, m) array) for the other: same matrix as scatter()
    mesh = polyfem.Mesh(np.array([[0, 0], [1, 0], [1, 1], [0, 1], [2, 0.5]]), [[0, 1, 2, 3], [1, 4, 2]])
    groups = mesh.faces.groups()
    pat = CliquePattern([groups[3][1], groups[4][1]], 5)
    rng = np.random.default_rng(0)
    B4 = rng.standard_normal((1, 4, 4))
    B3 = np.ascontiguousarray(rng.standard_normal((3, 3, 1))).transpose(2, 0, 1)
    A = pat.assemble([B3, B4])
    ref = scatter([groups[3][1], groups[4][1]], [np.ascontiguousarray(B3), B4], 5)
    assert np.array_equal(A.toarray(), ref.toarray())
    assert A[1, 2] == pytest.approx(B4[0, 1, 2] + B3[0, 0, 2])


@pytest.mark.parametrize("n_cols", [None, 9])
def test_scatter_is_canonical_and_equals_scipys_coo_sum(n_cols):
    # random blocks (not symmetric) on overlapping DoF cliques of two degrees, one group given
    # corner-major: the two counting sorts must give scipy's canonical COO sum, and K itself
    # (not Kᵀ), also for a rectangular shape
    rng = np.random.default_rng(1)
    d3 = rng.permuted(np.tile(np.arange(7), (5, 1)), axis=1)[:, :3]
    d4 = rng.permuted(np.tile(np.arange(7), (4, 1)), axis=1)[:, :4]
    b3 = rng.normal(size=(5, 3, 3))
    b4 = np.ascontiguousarray(rng.normal(size=(4, 4, 4)).transpose(1, 2, 0)).transpose(2, 0, 1)
    K = scatter([d3, d4], [b3, b4], 7, n_cols)
    rows = np.concatenate([np.repeat(d.ravel(), d.shape[1]) for d in (d3, d4)])
    cols = np.concatenate([np.broadcast_to(d[:, None, :], (len(d),) + (d.shape[1],) * 2).ravel() for d in (d3, d4)])
    ref = sp.coo_matrix((np.concatenate([b3.ravel(), b4.ravel()]), (rows, cols)), shape=(7, n_cols or 7)).tocsr()
    assert K.shape == ref.shape and K.has_canonical_format
    assert np.array_equal(K.indptr, ref.indptr) and np.array_equal(K.indices, ref.indices)
    assert np.allclose(K.data, ref.data, rtol=1e-14, atol=1e-14)
    assert np.all(np.diff(K.indices[K.indptr[0]:K.indptr[1]]) > 0)


def test_scatter_of_symmetric_blocks_is_exactly_symmetric():
    # duplicates are summed in the blocks' order for (i, j) and for (j, i) alike
    mesh = voronoi_square(300, seed=3, lloyd=2)
    K = polyfem.stiffness(mesh, "vr")
    assert (K != K.T).nnz == 0


def coo_sum(d, b, n):
    """scipy's COO sum of the blocks b (m, k, k) at the DoFs d (m, k): the oracle."""
    k = d.shape[1]
    return sp.coo_matrix((b.ravel(), (np.repeat(d.ravel(), k), np.tile(d, k).ravel())), shape=(n, n)).tocsr()


def test_scatter_by_ranges_of_rows_equals_one_pass(monkeypatch):
    # a large assembly goes by ranges of rows: the same canonical CSR
    import polyfem.sparse as S

    rng = np.random.default_rng(3)
    dofs = [rng.integers(0, 400, size=(300, 6)), rng.integers(0, 400, size=(100, 9))]
    blocks = [rng.normal(size=(300, 6, 6)), rng.normal(size=(100, 9, 9))]
    one = S.scatter(dofs, blocks, 400)
    monkeypatch.setattr(S, "SCATTER_MAX_TRIPLETS", 3000)
    ranged = S.scatter(dofs, blocks, 400)
    assert ranged.has_canonical_format and abs(ranged - one).max() < 1e-12
    assert np.array_equal(ranged.indptr, one.indptr) and np.array_equal(ranged.indices, one.indices)


def test_principal_submatrix_equals_two_slices():
    from polyfem.sparse import principal_submatrix

    rng = np.random.default_rng(5)
    A = sp.random(300, 300, density=0.05, random_state=6, format="csr")
    A.sort_indices()
    idx = np.sort(rng.choice(300, 170, replace=False))
    B = principal_submatrix(A, idx)
    assert B.shape == (170, 170) and abs(B - A[idx][:, idx]).max() == 0
    assert np.array_equal(B.indices, A[idx][:, idx].sorted_indices().indices)


@pytest.mark.parametrize("block", [3, 1 << 22])
def test_principal_submatrix_in_place_equals_the_copy_and_shrinks_the_arrays(monkeypatch, block):
    import polyfem.sparse as ps

    monkeypatch.setattr(ps, "BLOCK", block)  # blocks smaller than a row, and one block
    rng = np.random.default_rng(7)
    for t in range(40):
        n = int(rng.integers(1, 40))
        A = sp.random(n, n, density=rng.random(), random_state=t, format="csr")
        A.sort_indices()
        idx = np.flatnonzero(rng.random(n) < 0.6)
        want = A[idx][:, idx]
        copy = ps.principal_submatrix(A, idx)
        B = sp.csr_matrix((A.data.copy(), A.indices.copy(), A.indptr.copy()), shape=A.shape)  # arrays of its own
        block = B.data.ctypes.data
        inplace = ps.principal_submatrix(B, idx, overwrite=True)
        for got in (copy, inplace):
            got.check_format(full_check=True)
            assert got.shape == want.shape and np.array_equal(got.indptr, want.indptr)
            assert np.array_equal(got.indices, want.indices) and np.array_equal(got.data, want.data)
        # the result lives in B's own block, shrunk in place; B is left empty, not dangling
        held = inplace.data if inplace.data.base is None else inplace.data.base
        assert held.size == want.nnz and (want.nnz == 0 or inplace.data.ctypes.data == block)
        assert B.nnz == 0 and len(B.data) == 0


def test_summed_csr_sums_the_repeats_and_keeps_no_unsummed_tail():
    from polyfem.sparse import summed_csr

    rng = np.random.default_rng(8)
    n, m = 50, 2000
    r, c, v = rng.integers(0, n, m), rng.integers(0, n, m), rng.random(m)
    order = np.argsort(r, kind="stable")  # rows grouped, columns in any order and repeated
    indptr = np.concatenate([[0], np.cumsum(np.bincount(r, minlength=n))]).astype(np.int32)
    data, indices = v[order].copy(), c[order].astype(np.int32)
    out = summed_csr(data, indices, indptr, (n, n))
    want = sp.coo_matrix((v, (r, c)), shape=(n, n)).tocsr()
    assert out.has_canonical_format and out.nnz == want.nnz < m
    assert len(out.data) == out.nnz and len(out.indices) == out.nnz  # shrunk, not a view of the m entries
    assert abs(out - want).max() < 1e-14


def test_components_of_a_symmetric_matrix_are_the_undirected_ones():
    from scipy.sparse.csgraph import connected_components

    from polyfem.sparse import components

    rng = np.random.default_rng(9)
    n = 300
    r, c = rng.integers(0, n, 250), rng.integers(0, n, 250)
    A = sp.coo_matrix((np.ones(250), (r, c)), shape=(n, n)).tocsr()
    A = (A + A.T).tocsr()
    k, labels = components(A)
    k0, labels0 = connected_components(A, directed=False)
    assert k == k0 > 1
    # the same partition, whatever the labels
    assert len({(a, b) for a, b in zip(labels, labels0)}) == k


def test_blocks_added_into_the_clique_pattern_equal_scatter():
    """clique_csr + add_blocks batch by batch (the streamed assembly) gives scatter's matrix:
    the same pattern (sorted), the same values, shared DoFs within and across batches."""
    from polyfem.sparse import add_blocks, clique_csr

    rng = np.random.default_rng(5)
    n = 40
    dofs = [np.array([rng.choice(n, 5, replace=False) for _ in range(30)]),
            np.array([rng.choice(n, 3, replace=False) for _ in range(25)])]
    blocks = [rng.normal(size=(len(d), d.shape[1], d.shape[1])) for d in dofs]
    ref = scatter(dofs, blocks, n)
    K = clique_csr(dofs, n)
    assert K.nnz == ref.nnz and K.has_sorted_indices and not K.data.any()
    for d, b in zip(dofs, blocks):
        add_blocks(K, d, b)
    assert np.array_equal(K.indptr, ref.indptr) and np.array_equal(K.indices, ref.indices)
    assert np.allclose(K.data, ref.data, rtol=0, atol=1e-13)
    # a block outside the pattern is refused, not written elsewhere
    with pytest.raises(ValueError, match="outside the matrix's pattern"):
        add_blocks(clique_csr(dofs[1:], n), dofs[0][:1], blocks[0][:1])


def test_imap_chunks_keeps_the_order_and_runs_ahead_boundedly():
    """Results in job order; at most two per thread computed ahead of the consumer."""
    import os
    import threading
    import time

    from polyfem.elements.threads import imap_chunks

    started = [0]
    lock = threading.Lock()

    def work(i):
        with lock:
            started[0] += 1
        time.sleep(0.001 * (i % 3))
        return i * i

    done, ahead = [], []
    for r in imap_chunks(work, range(40)):
        done.append(r)
        with lock:
            ahead.append(started[0] - len(done))
        time.sleep(0.002)
    assert done == [i * i for i in range(40)]
    workers = min(40, os.cpu_count() or 1)
    assert max(ahead) <= 2 * workers


def test_galerkin_product_by_row_blocks(monkeypatch):
    import polyfem.sparse as ps

    rng = np.random.default_rng(2)
    A = sp.random(300, 300, density=0.05, random_state=3, format="csr")
    A = (A + A.T).tocsr()
    P = sp.random(300, 40, density=0.08, random_state=4, format="csr")
    monkeypatch.setattr(ps, "GALERKIN_ROWS", 64)  # five blocks, the last one short
    G = ps.galerkin_product(A, P)
    assert G.shape == (40, 40) and sp.isspmatrix_csr(G)
    assert abs(G - (P.T @ A @ P)).max() < 1e-13
    x = rng.normal(size=40)
    assert np.allclose(G @ x, P.T @ (A @ (P @ x)))
