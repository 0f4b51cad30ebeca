"""polyfem.sorting: packed-key stable sorts equal numpy's stable argsort and lexsort."""

import numpy as np
import pytest

from polyfem import sorting


@pytest.mark.parametrize("span", [1, 2, 1000, 2**31, 2**45, 2**62])
@pytest.mark.parametrize("n", [0, 1, 2, 7, 5000])
def test_argsort_is_numpys_stable_argsort(n, span):
    rng = np.random.default_rng(n + span.bit_length())
    key = rng.integers(-(span // 2) - 1, span // 2 + 1, n)
    assert np.array_equal(sorting.argsort(key), np.argsort(key, kind="stable"))


def test_argsort_full_int64_and_uint64_ranges():
    key = np.array([2**63 - 1, -(2**63), 5, 0, -(2**63), 2**63 - 1])
    assert np.array_equal(sorting.argsort(key), [1, 4, 3, 2, 0, 5])
    ukey = np.array([2**64 - 1, 0, 5, 2**63, 0], dtype=np.uint64)
    assert np.array_equal(sorting.argsort(ukey), [1, 4, 2, 3, 0])
    small = np.array([3, 1, 2, 1], dtype=np.int8)
    assert np.array_equal(sorting.argsort(small), [1, 3, 2, 0])


def test_many_passes_when_positions_leave_few_bits():
    # 2^20 positions leave 43 bits per pass: a 62-bit key takes two passes, digits of the
    # low pass tie where the high digits decide
    rng = np.random.default_rng(3)
    n = 1 << 20
    key = (rng.integers(0, 4, n) << 60) | rng.integers(0, 8, n)
    assert np.array_equal(sorting.argsort(key), np.argsort(key, kind="stable"))


@pytest.mark.parametrize("shape", [(0, 3), (1, 2), (6000, 3), (6000, 1)])
def test_lexsort_rows_is_numpys_lexsort(shape):
    rng = np.random.default_rng(shape[0])
    a = rng.integers(-3, 4, shape)
    a[::7, -1] = 2**62  # one wide column
    assert np.array_equal(sorting.lexsort_rows(a), np.lexsort(a.T[::-1]))


def test_lexsort_of_keys_of_different_dtypes():
    rng = np.random.default_rng(0)
    x = rng.standard_normal(4000)
    group = rng.integers(0, 50, 4000).astype(np.int32)
    order = sorting.lexsort((sorting.float_key(x), group))
    assert np.array_equal(order, np.lexsort((x, group)))


def test_float_key_orders_as_the_floats():
    x = np.array([0.0, -1e-300, np.inf, -np.inf, 1e-300, -2.5, 2.5, 1e300, -1e300, 5e-324])
    assert np.array_equal(np.argsort(sorting.float_key(x), kind="stable"), np.argsort(x, kind="stable"))


def test_refuses_what_it_cannot_sort():
    with pytest.raises(TypeError, match="1-D integer"):
        sorting.argsort(np.zeros(3))
    with pytest.raises(TypeError, match="2-D integer"):
        sorting.lexsort_rows(np.zeros(3, dtype=int))
    with pytest.raises(TypeError, match="one length"):
        sorting.lexsort((np.zeros(3, dtype=int), np.zeros(2, dtype=int)))


@pytest.mark.parametrize("span", [1, 3, 2**40, 2**62])
def test_group_starts_marks_the_runs_of_equal_keys(span):
    rng = np.random.default_rng(span.bit_length())
    key = rng.integers(0, span, 3000)
    key[::3] = key[0]  # long runs
    order, new = sorting.group_starts(key)
    assert np.array_equal(order, np.argsort(key, kind="stable"))
    ks = key[order]
    assert np.array_equal(new, np.r_[True, ks[1:] != ks[:-1]])
    assert sorting.group_starts(np.zeros(0, dtype=int))[0].shape == (0,)
