"""The per-mesh cache: computed once, dropped selectively, freed with the mesh."""

import gc
import weakref

import pytest

import polyfem
from polyfem.mesh.cache import cached, clear_cache, forget, mesh_cache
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


def test_forget_drops_the_entries_holding_that_very_object():
    m = quad_square(2)
    a, b = [1], [1]
    cached(m, "a", lambda: a)
    cached(m, "b", lambda: b)  # equal, not the same object
    assert forget(m, a) and "a" not in mesh_cache(m) and mesh_cache(m)["b"] is b
    assert not forget(m, a) and not forget(quad_square(1), b)


@pytest.mark.parametrize("mesh, element, params", [("voronoi", "vr", {}), ("voronoi", "vr", {"order": 2}),
                                                   ("voronoi", "diamond", {}), ("voronoi", "harmonic", {}),
                                                   ("tets", "p1", {}), ("tets", "p2", {}), ("quads", "vr", {}),
                                                   ("quads", "aw11", {})])
def test_a_mesh_and_its_caches_are_freed_after_a_solve(mesh, element, params):
    # a cached object that refers back to its mesh (the key of a weak dictionary) would keep
    # the mesh, and every operator cached for it, alive for the whole process
    from polyfem.elements import get_element
    from polyfem.mesh.generate import tet_cube, voronoi_cube
    from polyfem.problems import Poisson

    m = {"voronoi": lambda: voronoi_cube(40, seed=1, lloyd=1), "tets": lambda: tet_cube(3),
         "quads": lambda: quad_square(4)}[mesh]()
    sol = Poisson(exact="sin(x)*exp(y) + x*y").solve(m, get_element(element, m, **params))
    assert sol.errors["l2"] < 0.1
    gone = weakref.ref(m)
    del m, sol
    gc.collect()
    assert gone() is None
