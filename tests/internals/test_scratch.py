"""Internals of the sparse kernels: the scratch pool of the COO route (reuse without
aliasing, thread safety, alignment, the unpooled route of large assemblies)."""

from concurrent.futures import ThreadPoolExecutor

import numpy as np
import scipy.sparse as sp

import polyfem.sparse as sparse
from polyfem.sparse import SCRATCH_POOL, scatter, scratch_views


def coo_sum(d, b, n):
    """scipy's COO sum of the blocks b (m, k, k) at the DoFs d (m, k): the oracle."""
    k = d.shape[1]
    return sp.coo_matrix((b.ravel(), (np.repeat(d.ravel(), k), np.tile(d, k).ravel())), shape=(n, n)).tocsr()


def test_scatter_reuses_scratch_without_aliasing_its_results():
    # a large assembly, then a small one in its scratch buffer: both correct, and neither
    # result shares memory with the pooled scratch
    rng = np.random.default_rng(2)
    out = []
    for m, n in ((400, 60), (7, 9)):
        d = np.stack([rng.choice(n, 4, replace=False) for _ in range(m)])
        b = rng.normal(size=(m, 4, 4))
        K = scatter([d], [b], n)
        ref = coo_sum(d, b, n)
        out.append((K, ref))
    assert SCRATCH_POOL
    for K, ref in out:
        assert abs(K - ref).max() <= 1e-13
        assert not any(np.shares_memory(K.data, s) or np.shares_memory(K.indices, s) for s in SCRATCH_POOL)


def test_concurrent_scatters_do_not_share_scratch():
    rng = np.random.default_rng(3)
    jobs = []
    for j in range(8):
        m, n = 2000 + 300 * j, 500
        d = np.stack([rng.choice(n, 5, replace=False) for _ in range(m)])
        jobs.append((d, rng.normal(size=(m, 5, 5)), n))
    refs = [coo_sum(d, b, n) for d, b, n in jobs]
    with ThreadPoolExecutor(4) as pool:
        for _ in range(3):
            out = list(pool.map(lambda a: scatter([a[0]], [a[1]], a[2]), jobs))
            assert all(abs(K - r).max() <= 1e-12 for K, r in zip(out, refs))


def test_scratch_views_are_aligned_for_an_odd_triplet_count():
    buf = np.empty(9 * 28, dtype=np.uint8)
    assert all(v.flags.aligned and len(v) == 9 for v in scratch_views(buf, 9, (np.float64, np.float64, np.int32, np.int32, np.int32)))


def test_scatter_too_large_for_the_scratch_pool(monkeypatch):
    # the route of large assemblies (K's arrays computed in fresh arrays, nothing pooled)
    monkeypatch.setattr(sparse, "SCRATCH_MAX_BYTES", 0)
    rng = np.random.default_rng(4)
    d = np.stack([rng.choice(40, 3, replace=False) for _ in range(101)])  # T odd
    b = rng.normal(size=(101, 3, 3))
    K = scatter([d], [b], 40)
    ref = coo_sum(d, b, 40)
    assert K.has_canonical_format and np.array_equal(K.indices, ref.indices) and abs(K - ref).max() <= 1e-13
