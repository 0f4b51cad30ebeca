"""Stable integer argsorts at the speed of ``np.sort``.

``np.argsort(kind="stable")`` on int64 keys is a merge sort: at 10⁷ keys it takes about
15 times as long as ``np.sort``, whose int64 path is vectorized (x86-simd-sort). Mesh
topology (edges, faces, the validation of closed cells) and the Voronoi generator group
rows by sorting, so at 10⁶ cells these sorts are a large part of a run. Here the key and
the position are packed into one int64 (``key << bits | position``) and sorted with
``np.sort``: equal keys keep their order, so the result is the stable argsort. Keys too
wide for one word are sorted digit by digit from the least significant one (an LSD radix
sort whose passes are such packed sorts), rows of several columns column by column.
"""

from __future__ import annotations

import numpy as np

#: keys plus positions must fit in the 63 value bits of an int64
_WORD = 63


def argsort(key: np.ndarray) -> np.ndarray:
    """The stable argsort of a 1-D integer array (``np.argsort(key, kind="stable")``).

    Parameters
    ----------
    key : (n,) signed or unsigned integer array

    Returns
    -------
    order : (n,) int64
        ``key[order]`` is sorted; equal keys appear in the order of their positions.
    """
    key = np.asarray(key)
    if key.ndim != 1 or key.dtype.kind not in "iu":
        raise TypeError(f"argsort needs a 1-D integer array, got {key.dtype} of shape {key.shape}")
    n = len(key)
    if n < 2:
        return np.arange(n, dtype=np.int64)
    return _passes(_offset(key), None)


def group_starts(key: np.ndarray):
    """The stable argsort of a 1-D integer array and where its runs of equal keys start.

    Returns
    -------
    order : (n,) int64
        as :func:`argsort`
    new : (n,) bool
        ``new[i]``: ``key[order[i]]`` differs from ``key[order[i - 1]]`` (``new[0]`` is True)
    """
    key = np.asarray(key)
    if key.ndim != 1 or key.dtype.kind not in "iu":
        raise TypeError(f"group_starts needs a 1-D integer array, got {key.dtype} of shape {key.shape}")
    n = len(key)
    new = np.ones(n, dtype=bool)
    if n < 2:
        return np.arange(n, dtype=np.int64), new
    k = _offset(key)
    pos_bits = max(1, int(n - 1).bit_length())
    if int(k.max()).bit_length() <= _WORD - pos_bits:
        # one pass: the sorted keys are the high bits of the packed words, no gather needed
        d = _packed_sort(k.copy(), pos_bits)
        hi = d >> np.uint64(pos_bits)
        np.not_equal(hi[1:], hi[:-1], out=new[1:])
        del hi
        d &= np.uint64((1 << pos_bits) - 1)
        return d.view(np.int64), new
    order = _passes(k, None)
    ks = key[order]
    np.not_equal(ks[1:], ks[:-1], out=new[1:])
    return order, new


def lexsort(keys) -> np.ndarray:
    """The stable argsort by several 1-D integer keys, the last one primary
    (``np.lexsort(keys)``).

    Parameters
    ----------
    keys : sequence of (n,) integer arrays (signed or unsigned, each its own dtype)

    Returns
    -------
    order : (n,) int64
    """
    keys = [np.asarray(k) for k in keys]
    if not keys or any(k.ndim != 1 or k.dtype.kind not in "iu" or len(k) != len(keys[0]) for k in keys):
        raise TypeError("lexsort needs one or more 1-D integer arrays of one length")
    n = len(keys[0])
    if n < 2:
        return np.arange(n, dtype=np.int64)
    order = None
    for k in keys:  # least significant key first (LSD)
        order = _passes(_offset(k if order is None else k[order]), order)
    return order


def lexsort_rows(a: np.ndarray) -> np.ndarray:
    """The stable argsort of the rows of a 2-D integer array in lexicographic order (the
    first column most significant): ``np.lexsort(a.T[::-1])``.

    Parameters
    ----------
    a : (n, c) integer array

    Returns
    -------
    order : (n,) int64
    """
    a = np.asarray(a)
    if a.ndim != 2 or a.dtype.kind not in "iu":
        raise TypeError(f"lexsort_rows needs a 2-D integer array, got {a.dtype} of shape {a.shape}")
    return lexsort(list(a.T[::-1]))


def float_key(x: np.ndarray) -> np.ndarray:
    """uint64 keys ordered as the floats ``x`` (-0.0 before +0.0; no NaN expected): the
    IEEE bits with the sign bit set for positive numbers and all bits flipped for
    negative ones."""
    bits = np.ascontiguousarray(x, dtype=np.float64).view(np.uint64)
    neg = (bits >> np.uint64(63)).astype(bool)
    return np.where(neg, ~bits, bits | np.uint64(1 << 63))


def _offset(key):
    """``key - key.min()`` as uint64 (no overflow for any int64 or uint64 range)."""
    if key.dtype.kind == "u":
        k = key.astype(np.uint64, copy=False)
        return k - k.min()
    k = key.astype(np.int64, copy=False)
    return k.view(np.uint64) - np.uint64(int(k.min()) & ((1 << 64) - 1))


def _passes(k: np.ndarray, order: np.ndarray | None) -> np.ndarray:
    """Stable sort of ``order`` (None: the identity) by the non-negative keys ``k``
    (aligned with ``order``): packed ``np.sort`` passes over digits of as many bits as the
    positions leave free. The work arrays are updated in place: fresh pages cost more
    than the sort itself on large arrays."""
    n = len(k)
    pos_bits = max(1, int(n - 1).bit_length())
    digit = _WORD - pos_bits
    width = max(1, int(k.max()).bit_length())
    pos = np.arange(n, dtype=np.uint64)
    mask_pos = np.uint64((1 << pos_bits) - 1)
    shift = 0
    while shift < width:
        d = k >> np.uint64(shift) if shift else k.copy()
        if shift + digit < width:
            d &= np.uint64((1 << digit) - 1)
        d = _packed_sort(d, pos_bits, pos)
        d &= mask_pos
        p = d.view(np.int64)
        order = p if order is None else order[p]
        shift += digit
        if shift < width:
            k = k[p]
    return order


def _packed_sort(d: np.ndarray, pos_bits: int, pos: np.ndarray | None = None) -> np.ndarray:
    """``d`` (uint64 digits, overwritten) packed with the positions below ``pos_bits`` and
    sorted in place: ``d << pos_bits | position``, ascending."""
    d <<= np.uint64(pos_bits)
    d |= np.arange(len(d), dtype=np.uint64) if pos is None else pos
    d.sort()
    return d
