"""The per-mesh cache: computed once, dropped selectively, freed with the mesh."""

import gc
import weakref

import polyfem
from polyfem.mesh.cache import cached, clear_cache, mesh_cache
from polyfem.mesh.generate import quad_square
from polyfem.sparse import CLIQUE_PATTERNS


def test_cached_builds_once_and_clear_keeps_what_is_asked():
    m = quad_square(2)
    calls = []
    assert cached(m, "a", lambda: calls.append(1) or 41) == 41
    assert cached(m, "a", lambda: calls.append(1) or 42) == 41 and calls == [1]
    cached(m, "b", lambda: 2)
    clear_cache(m, keep=lambda key: key == "b")
    assert "a" not in mesh_cache(m) and mesh_cache(m)["b"] == 2
    clear_cache(m)
    assert mesh_cache(m) == {}


def test_element_caches_live_with_the_mesh():
    m = quad_square(4)
    for _ in range(3):
        polyfem.stiffness(m, "vr")
    store = mesh_cache(m)
    assert any(isinstance(k, tuple) and k[0] == "element" for k in store) and CLIQUE_PATTERNS in store
    marker = weakref.ref(cached(m, "marker", Marker))
    del m, store
    gc.collect()
    assert marker() is None  # the cache went with the mesh


class Marker:
    pass
