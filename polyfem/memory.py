"""The memory available, and returning freed memory to the operating system.

glibc's malloc keeps the memory that numpy frees in its arenas, one per thread that
allocated (Qhull in the Voronoi generator's slab threads has its own): after a 10⁶-cell
generation that is about 9 GB of resident memory the process no longer uses, and a later
phase cannot reuse what another thread's arena holds. ``malloc_trim`` gives the free pages
of every arena back.
"""

from __future__ import annotations

import ctypes
import functools
import os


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


def available_memory() -> float:
    """The memory available now (bytes): Linux's ``MemAvailable`` (free plus reclaimable
    caches), else the free physical pages, else inf where the system does not say."""
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return float(int(line.split()[1]) * 1024)
    except (OSError, ValueError):
        pass
    try:
        return float(os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
    except (ValueError, OSError, AttributeError):
        return float("inf")
