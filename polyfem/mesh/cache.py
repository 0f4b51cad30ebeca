"""Per-mesh caches: derived data (face groups, virtual points, local batches, sparsity
patterns) kept with a mesh and dropped with it.

A mesh is immutable once built, so anything computed from it can be kept for its lifetime.
Every layer above the mesh stores such data here under a key of its own instead of keeping a
module-level dictionary: one place to look, one function to drop it (benchmarks time cold
builds by clearing it).
"""

from __future__ import annotations

import weakref
from contextlib import contextmanager
from typing import Any, Callable, Hashable

_STORE: "weakref.WeakKeyDictionary[Any, dict]" = weakref.WeakKeyDictionary()


def mesh_cache(mesh) -> dict:
    """The cache dictionary of ``mesh`` (created on first use, freed with the mesh)."""
    try:
        return _STORE[mesh]
    except KeyError:
        return _STORE.setdefault(mesh, {})


def cached(mesh, key: Hashable, build: Callable[[], Any]):
    """The value stored under ``key`` for ``mesh``, computed by ``build()`` on first use.

    Parameters
    ----------
    mesh : Mesh
    key : hashable
        Unique to what is stored, e.g. ``("virtual_vertex", "area")``.
    build : callable
        Called without arguments when the key is missing.
    """
    store = mesh_cache(mesh)
    if key not in store:
        store[key] = build()
    return store[key]


def forget(mesh, value) -> bool:
    """Drop the entries of ``mesh``'s cache that hold ``value`` itself (by identity): a caller
    that is done with a large cached object frees it when nothing else refers to it. Returns
    whether any entry held it."""
    store = _STORE.get(mesh, {})
    keys = [k for k, v in store.items() if v is value]
    for k in keys:
        del store[k]
    return bool(keys)


@contextmanager
def transient(mesh):
    """Inside the block, what is cached for ``mesh`` under new keys is dropped at its end: a
    computation whose by-products are not worth keeping (the linear operator that only
    coarsens a quadratic element's solver) leaves the cache as it found it. Entries that
    existed before are kept, even if the block used them."""
    store = mesh_cache(mesh)
    before = set(store)
    try:
        yield
    finally:
        for key in [k for k in store if k not in before]:
            del store[key]


def clear_cache(mesh=None, keep: Callable[[Hashable], bool] | None = None) -> None:
    """Drop what is cached for ``mesh`` (every mesh when None), except the keys for which
    ``keep(key)`` is true."""
    stores = [_STORE.get(mesh, {})] if mesh is not None else list(_STORE.values())
    for store in stores:
        for key in [k for k in store if keep is None or not keep(k)]:
            del store[key]
