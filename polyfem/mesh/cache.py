"""Per-mesh caches: derived data (face groups, virtual points, local batches, sparsity
patterns) kept with a mesh and dropped with it.

A mesh is immutable once built, so anything computed from it can be kept for its lifetime.
Every layer above the mesh stores such data here under a key of its own instead of keeping a
module-level dictionary: one place to look, one function to drop it (benchmarks time cold
builds by clearing it).
"""

from __future__ import annotations

import functools
import sys
import threading
import weakref
from collections import Counter
from contextlib import contextmanager
from typing import Any, Callable, Hashable

import numpy as np

from polyfem.memory import release_free_memory
from polyfem.spill import Parked, SpillFile, out_of_band_buffers, spilling

_STORE: "weakref.WeakKeyDictionary[Any, dict]" = weakref.WeakKeyDictionary()
_LOAD_LOCK = threading.Lock()

#: an entry is parked when its arrays take at least this many bytes ...
PARK_ENTRY_BYTES = 32 << 20
#: ... and the parked entries of a mesh at least this many together
PARK_TOTAL_BYTES = 256 << 20
#: a mesh's derived data is dropped by :func:`park` where an item takes at least this many bytes ...
SHED_ENTRY_BYTES = 4 << 20
#: ... and those items at least this many together
SHED_TOTAL_BYTES = 256 << 20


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
    value = store.get(key, _MISSING)
    if value is _MISSING:
        value = store[key] = build()
    elif type(value) is _Parked:
        value = value.restore(store)[key]
    return value


_MISSING = object()


class _Parked:
    """The stand-in of a parked cache entry: the entries that share arrays are parked
    together (:class:`polyfem.spill.Parked` of a dict key -> value) and read back together,
    so that they share them again."""

    def __init__(self, group: Parked):
        self.group = group
        self.loaded = None

    def restore(self, store) -> dict:
        with _LOAD_LOCK:  # two threads asking at once read it once
            if self.loaded is None:
                self.loaded = self.group.load()
                for k, v in self.loaded.items():
                    if store.get(k) is self:
                        store[k] = v
            return self.loaded


def park(mesh, entry_bytes: int | None = None, total_bytes: int | None = None) -> int:
    """Move the large entries of ``mesh``'s cache to a temporary file
    (:mod:`polyfem.spill`): a phase that does not read them (the solve, after the assembly)
    then runs without them in memory. An entry is read back when it is next asked for
    (:func:`cached`), with the entries it shares arrays with.

    Parked are the entries whose arrays take at least ``entry_bytes`` (default
    PARK_ENTRY_BYTES), when those take ``total_bytes`` (PARK_TOTAL_BYTES) together; an entry
    that cannot be pickled or that is referred to from outside the cache stays (parking it
    would free nothing), and so do all when the file cannot be written (a full disk). The
    mesh, its arrays and the entries that stay are written as references, so the entries
    read back refer to the same objects as before. The mesh's own derived data
    that nothing else holds is dropped (:func:`shed`). Returns the bytes parked.
    """
    if not spilling():
        return 0
    parked = _park_entries(mesh, entry_bytes, total_bytes)
    freed = shed(mesh)
    if parked or freed:
        # the arrays were mostly allocated by worker threads, whose malloc arenas keep
        # freed pages unless told to give them back
        release_free_memory()
    return parked


def _park_entries(mesh, entry_bytes, total_bytes) -> int:
    store = _STORE.get(mesh)
    if not store:
        return 0
    entry_bytes = PARK_ENTRY_BYTES if entry_bytes is None else entry_bytes
    total_bytes = PARK_TOTAL_BYTES if total_bytes is None else total_bytes
    live = []
    for v in vars(mesh).values():
        if isinstance(v, np.ndarray):
            live.append(v)
        elif isinstance(getattr(v, "offsets", None), np.ndarray):  # a Ragged and its arrays
            live += [v, v.offsets, v.values]
    buffers = {}
    for key in list(store):
        # an entry that something else refers to would stay in memory, and come back as a copy
        if type(store[key]) is not _Parked and sys.getrefcount(store[key]) <= 2:
            found = out_of_band_buffers(store[key], {"mesh": mesh, **_shared(live, store, key)})
            if found is not None and sum(n for _, n in found) >= entry_bytes:
                buffers[key] = found
    if sum(n for found in buffers.values() for _, n in found) < total_bytes:
        return 0
    groups = _sharing(buffers)
    try:
        file = SpillFile()
        parked = [Parked({k: store[k] for k in g}, file, _shared(live, store, g, buffers), weak={"mesh": mesh})
                  for g in groups]
    except OSError:  # no room for the file: everything stays in memory
        return 0
    for g, p in zip(groups, parked):
        stand_in = _Parked(p)
        store.update((k, stand_in) for k in g)
    return sum(p.nbytes for p in parked)


def _is_ragged(o) -> bool:
    return isinstance(getattr(o, "offsets", None), np.ndarray) and isinstance(getattr(o, "values", None), np.ndarray)


def _tracked(o) -> bool:
    return isinstance(o, (np.ndarray, tuple, list)) or _is_ragged(o)


def _children(o) -> list:
    """The arrays and containers an item of a mesh holds (tuples, lists, Raggeds and their
    cached properties, an array's base)."""
    if isinstance(o, np.ndarray):
        return [o.base] if isinstance(o.base, np.ndarray) else []
    if isinstance(o, (tuple, list)):
        return [x for x in o if _tracked(x)]
    if _is_ragged(o):
        return [o.values, o.offsets, *_children(list(vars(o).values()))]
    return []


def _derived(owner) -> list[str]:
    """The names of ``owner``'s computed cached properties (functools.cached_property)."""
    cls = type(owner)
    return [k for k in vars(owner) if isinstance(getattr(cls, k, None), functools.cached_property)]


def _reachable(mesh, skip=None) -> set:
    """The ids of the objects reachable from ``mesh``'s attributes, not through the
    attribute ``skip`` (an (owner, name) pair)."""
    seen, todo = set(), [(mesh, k) for k in vars(mesh)]
    while todo:
        owner, name = todo.pop()
        if skip is not None and owner is skip[0] and name == skip[1]:
            continue
        o = vars(owner)[name]
        stack = [o]
        while stack:
            x = stack.pop()
            if id(x) in seen or not _tracked(x):
                continue
            seen.add(id(x))
            if _is_ragged(x):
                todo += [(x, k) for k in vars(x)]  # its cached properties: attributes of their own
                stack += [x.values, x.offsets]
            else:
                stack += _children(x)
    return seen


def _graph(mesh) -> tuple[dict, Counter]:
    """Every object reachable from the mesh's attributes (id -> object), and the number of
    references to each from inside that graph: any other reference comes from outside the
    mesh. (A function of its own: no local variable of the caller holds an object.)"""
    objs, inside = {}, Counter()
    stack = [x for x in vars(mesh).values() if _tracked(x)]
    for x in stack:
        inside[id(x)] += 1
    while stack:
        x = stack.pop()
        if id(x) not in objs:
            objs[id(x)] = x
            for c in _children(x):
                inside[id(c)] += 1
                stack.append(c)
    return objs, inside


def shed(mesh, entry_bytes: int | None = None, total_bytes: int | None = None) -> int:
    """Drop the large derived data of ``mesh`` that nothing outside the mesh refers to: the
    values of its cached properties (the cells' face loops and vertex lists, the edge maps)
    and those of its Raggeds (row maps, lengths). Each is recomputed, the same, when next
    asked for; :func:`park` calls it, so that a solve runs without them in memory.

    An item is dropped when the arrays only it holds take at least ``entry_bytes``
    (SHED_ENTRY_BYTES) and those items ``total_bytes`` (SHED_TOTAL_BYTES) together, and
    when no object outside the mesh (a cache entry that stays, an element's layout, a
    caller's variable) holds any part of it: dropping that would free nothing, and the
    recomputed item would be a second copy. Nothing is dropped with ``POLYFEM_SPILL=off``.
    Returns the bytes freed.
    """
    if not spilling():
        return 0
    entry_bytes = SHED_ENTRY_BYTES if entry_bytes is None else entry_bytes
    total_bytes = SHED_TOTAL_BYTES if total_bytes is None else total_bytes
    objs, inside = _graph(mesh)
    outside = {i for i in list(objs) if sys.getrefcount(objs[i]) - 2 - inside[i] > 0}  # (the argument, objs)
    everything = _reachable(mesh)
    drop, freed, gone = [], 0, set()
    # the mesh's own items first: a Ragged inside one that is dropped goes with it (its
    # bytes counted once)
    candidates = [(mesh, k) for k in _derived(mesh)]
    candidates += [(objs[i], k) for i in list(objs) if _is_ragged(objs[i]) for k in _derived(objs[i])]
    for owner, name in candidates:
        if id(owner) in gone:
            continue
        own = everything - _reachable(mesh, skip=(owner, name))  # reachable through this item only
        if own & outside:
            continue
        nbytes = sum(objs[i].nbytes for i in own if isinstance(objs[i], np.ndarray) and objs[i].base is None)
        if nbytes >= entry_bytes:
            drop.append((owner, name))
            freed += nbytes
            gone |= own
    del objs, candidates
    if freed < total_bytes:
        return 0
    for owner, name in drop:
        vars(owner).pop(name, None)
    return freed


def _sharing(buffers: dict) -> list[list]:
    """The keys grouped so that entries holding a common array are in one group."""
    parent = {k: k for k in buffers}

    def root(k):
        while parent[k] != k:
            parent[k] = parent[parent[k]]
            k = parent[k]
        return k

    owner = {}
    for k, found in buffers.items():
        for addr, n in found:
            if n and addr in owner:
                parent[root(k)] = root(owner[addr])
            else:
                owner.setdefault(addr, k)
    groups: dict = {}
    for k in buffers:
        groups.setdefault(root(k), []).append(k)
    return list(groups.values())


def _shared(live, store, keys, parked=()):
    """What parked entries refer to by reference besides the mesh (held weakly, so that
    parked data does not keep it alive): its arrays and the entries that stay in memory
    (``keys``: the entry or entries being parked)."""
    keys = set(keys) if isinstance(keys, list) else {keys}
    return dict(enumerate([*live, *(v for k, v in store.items() if k not in keys and k not in parked)]))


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
