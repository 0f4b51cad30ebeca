"""Returning freed memory to the operating system.

glibc's malloc keeps the memory that numpy frees in its arenas, one per thread that
allocated (Qhull in the Voronoi generator's slab threads has its own): after a 10⁶-cell
generation that is about 9 GB of resident memory the process no longer uses, and a later
phase cannot reuse what another thread's arena holds. ``malloc_trim`` gives the free pages
of every arena back.
"""

from __future__ import annotations

import ctypes
import functools


@functools.cache
def _libc():
    try:
        lib = ctypes.CDLL(None)  # the symbols the process has loaded: libc among them on Linux
    except (OSError, TypeError):  # Windows has no such handle
        return None
    return lib if hasattr(lib, "malloc_trim") else None


def release_free_memory() -> bool:
    """Give malloc's free pages back to the system (glibc; elsewhere nothing happens).
    Returns whether the allocator released any."""
    lib = _libc()
    return bool(lib.malloc_trim(0)) if lib is not None else False
