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


# parking: the large entries of a mesh's cache in a temporary file while a phase does not
# read them (polyfem.spill)

def test_parked_entries_come_back_when_asked_for():
    import numpy as np

    from polyfem.mesh.cache import park
    m = quad_square(3)
    big = np.arange(10_000.0)
    cached(m, "big", lambda: {"values": big, "mesh": m, "points": m.points})
    cached(m, "small", lambda: np.ones(3))
    cached(m, "function", lambda: [lambda: 1, np.zeros(5000)])  # cannot be pickled: stays
    cached(m, "held", lambda: [np.zeros(5000)])
    held = mesh_cache(m)["held"]  # referred to from outside the cache: stays
    assert park(m, entry_bytes=1000, total_bytes=1000) >= big.nbytes
    store = mesh_cache(m)
    assert type(store["big"]).__name__ == "_Parked" and type(store["function"]) is list and store["held"] is held
    assert isinstance(store["small"], np.ndarray)  # under entry_bytes
    back = cached(m, "big", lambda: pytest.fail("a parked entry is read back, not built again"))
    assert np.array_equal(back["values"], big) and back["values"] is not big
    assert back["mesh"] is m and back["points"] is m.points  # the mesh and its arrays by reference
    assert mesh_cache(m)["big"] is back


def test_entries_that_share_arrays_are_parked_and_read_back_together():
    import numpy as np

    from polyfem.mesh.cache import park
    m = quad_square(2)
    shared = np.arange(5000.0)
    cached(m, "a", lambda: {"x": shared, "own": np.zeros(2000)})
    cached(m, "b", lambda: [shared])
    cached(m, "c", lambda: np.ones(3000))
    park(m, entry_bytes=1, total_bytes=1)
    store = mesh_cache(m)
    assert store["a"] is store["b"] and store["c"] is not store["a"]  # one stand-in for the sharing pair
    a = cached(m, "a", None)
    assert type(mesh_cache(m)["b"]) is list and mesh_cache(m)["b"][0] is a["x"]  # shared again
    assert type(mesh_cache(m)["c"]).__name__ == "_Parked"  # not read: still parked


def test_nothing_is_parked_below_the_threshold_or_without_room(monkeypatch):
    import errno

    import numpy as np

    import polyfem.mesh.cache as C
    m = quad_square(2)
    cached(m, "a", lambda: np.ones(1000))
    assert C.park(m, entry_bytes=1, total_bytes=10**6) == 0 and isinstance(mesh_cache(m)["a"], np.ndarray)
    assert C.park(quad_square(2)) == 0  # an empty cache

    class Full:
        def __init__(self, *args):
            raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(C, "SpillFile", Full)
    assert C.park(m, entry_bytes=1, total_bytes=1) == 0 and isinstance(mesh_cache(m)["a"], np.ndarray)


@pytest.mark.parametrize("value, parks", [("off", False), ("0", False), ("False", False), ("no", False),
                                          ("", True), ("on", True), ("1", True)])
def test_polyfem_spill_off_keeps_the_cache_in_memory(monkeypatch, value, parks):
    import numpy as np

    import polyfem.mesh.cache as C
    monkeypatch.setenv("POLYFEM_SPILL", value)
    m = quad_square(2)
    cached(m, "a", lambda: np.ones(1000))
    assert (C.park(m, entry_bytes=1, total_bytes=1) > 0) == parks


@pytest.mark.parametrize("family, params, generator", [("vr", {}, "voronoi_cube"), ("vr", {"order": 2}, "voronoi_cube"),
                                                       ("p2", {}, "tets"), ("diamond", {}, "voronoi_cube")])
def test_a_solve_with_its_cache_parked_equals_one_without(monkeypatch, family, params, generator):
    """Problem.solve parks the cache before the reduction and the solve; with the thresholds
    at zero every picklable entry goes to the file, and the solution, its errors and a
    second solve on the same mesh are unchanged."""
    import numpy as np

    import polyfem.mesh.cache as C
    from polyfem.mesh.generate import generate
    from polyfem.problems import Poisson

    def run():
        mesh = generate(generator, 0, **({"n": 3} if generator == "tets" else {"cells": 60, "seed": 3}))
        el = polyfem.get_element(family, mesh, **params)
        prob = Poisson(exact="sin(2*x)*exp(y)*cos(z) + x*y*z")
        return mesh, prob.solve(mesh, el, solver="amg"), prob, el

    _, ref, _, _ = run()
    for name in ("PARK_ENTRY_BYTES", "PARK_TOTAL_BYTES", "SHED_ENTRY_BYTES", "SHED_TOTAL_BYTES"):
        monkeypatch.setattr(C, name, 0)  # the mesh's derived data dropped too
    parked = []
    real = C.park
    monkeypatch.setattr(C, "park", lambda mesh: parked.append(real(mesh)) or parked[-1])
    import polyfem.problems.base as B
    monkeypatch.setattr(B, "park", C.park)
    mesh, sol, prob, el = run()
    assert parked and parked[0] > 0
    assert np.allclose(sol.u, ref.u, rtol=0, atol=1e-12) and sol.errors == pytest.approx(ref.errors, rel=1e-9)
    again = prob.solve(mesh, el, solver="amg")
    assert np.allclose(again.u, ref.u, rtol=0, atol=1e-12)


@pytest.mark.parametrize("which", ["eigen", "mixed"])
def test_eigen_and_mixed_solves_with_their_cache_parked_are_unchanged(monkeypatch, which):
    import numpy as np

    import polyfem.mesh.cache as C
    from polyfem.mesh.generate import generate
    from polyfem.problems import Elasticity
    from polyfem.problems.eigen import Eigen

    def run():
        mesh = generate("voronoi_cube", 0, cells=40, seed=5)
        el = polyfem.get_element("vr", mesh, order=2 if which == "mixed" else 1)
        if which == "eigen":
            return Eigen(n_eigen=6, dirichlet=True).solve(mesh, el)
        return Elasticity(E=1, nu=0.3, formulation="mixed", exact=["x*y", "sin(z)", "x*x"]).solve(mesh, el)

    ref = run()
    for name in ("PARK_ENTRY_BYTES", "PARK_TOTAL_BYTES", "SHED_ENTRY_BYTES", "SHED_TOTAL_BYTES"):
        monkeypatch.setattr(C, name, 0)
    files = []
    real = C.SpillFile
    monkeypatch.setattr(C, "SpillFile", lambda: files.append(real()) or files[-1])
    got = run()
    assert files and files[0].nbytes > 0  # something was parked
    if which == "eigen":
        assert np.allclose(got.info["eigenvalues"], ref.info["eigenvalues"], rtol=1e-10)
    else:
        assert np.allclose(got.u, ref.u, rtol=0, atol=1e-10) and got.errors == pytest.approx(ref.errors, rel=1e-8)


def test_a_mesh_whose_cache_was_parked_is_freed(monkeypatch):
    """The parked entries refer to the mesh weakly: a stand-in in the mesh's cache that held
    it would keep the mesh (and everything cached for it) alive for ever."""
    import polyfem.mesh.cache as C
    from polyfem.mesh.generate import generate
    from polyfem.problems import Poisson

    monkeypatch.setattr(C, "PARK_ENTRY_BYTES", 0)
    monkeypatch.setattr(C, "PARK_TOTAL_BYTES", 0)
    mesh = generate("voronoi_cube", 0, cells=30, seed=6)
    Poisson(exact="x*y + z").solve(mesh, polyfem.get_element("vr", mesh, order=2))
    C.park(mesh)  # the errors read some entries back: park what they read again
    assert any(type(v).__name__ == "_Parked" for v in mesh_cache(mesh).values())
    ref = weakref.ref(mesh)
    del mesh
    gc.collect()
    assert ref() is None


def _voronoi(cells=80, seed=2):
    from polyfem.mesh.generate import generate

    return generate("voronoi_cube", 0, cells=cells, seed=seed)


def test_shed_drops_the_derived_mesh_data_and_it_comes_back_the_same():
    """The values of the mesh's cached properties (and of its Raggeds') go; the mesh's own
    arrays stay; each dropped item is recomputed equal when asked for again."""
    import numpy as np

    import polyfem.mesh.cache as C

    m = _voronoi()
    loops, owner = m.cell_face_loops
    before = {"loops": loops.values.copy(), "loop_offsets": loops.offsets.copy(), "owner": owner.copy(),
              "cell_vertices": m.cell_vertices.values.copy(), "edges": m.edges.copy(),
              "face_rows": m.faces.row_of.copy()}
    own = {k: vars(m)[k] for k in ("points", "faces", "cells", "cell_face_signs")}
    del loops, owner
    freed = C.shed(m, entry_bytes=0, total_bytes=0)
    assert freed > before["loops"].nbytes
    for name in ("cell_face_loops", "cell_vertices", "edges"):
        assert name not in vars(m), name
    assert "row_of" not in vars(m.faces)
    assert all(vars(m)[k] is v for k, v in own.items())  # the mesh itself is untouched
    loops, owner = m.cell_face_loops
    assert np.array_equal(loops.values, before["loops"]) and np.array_equal(loops.offsets, before["loop_offsets"])
    assert np.array_equal(owner, before["owner"]) and np.array_equal(m.edges, before["edges"])
    assert np.array_equal(m.cell_vertices.values, before["cell_vertices"])
    assert np.array_equal(m.faces.row_of, before["face_rows"])


def test_shed_keeps_what_something_outside_the_mesh_holds():
    """An item a caller (or a cache entry that stays) still holds would be freed by nobody,
    and its recomputation would be a second copy: it stays, the same object."""
    import polyfem.mesh.cache as C

    m = _voronoi()
    fl = m.cell_face_loops
    rows = m.faces.row_of
    cv = m.cell_vertices
    part = cv.values[: 5]  # a view holds the array it views
    del cv
    m.edges
    C.shed(m, entry_bytes=0, total_bytes=0)
    assert m.cell_face_loops is fl and m.faces.row_of is rows and "cell_vertices" in vars(m)
    assert "edges" not in vars(m)  # nobody held it
    del fl, rows, part
    C.shed(m, entry_bytes=0, total_bytes=0)
    assert not {"cell_face_loops", "cell_vertices"} & set(vars(m)) and "row_of" not in vars(m.faces)


def test_shed_has_thresholds_and_polyfem_spill_off_keeps_everything(monkeypatch):
    import polyfem.mesh.cache as C

    m = _voronoi()
    m.cell_face_loops, m.cell_vertices
    assert C.shed(m) == 0 and "cell_face_loops" in vars(m)  # a small mesh: below the defaults
    nbytes = m.cell_face_loops[0].values.nbytes
    assert C.shed(m, entry_bytes=0, total_bytes=100 * nbytes) == 0 and "cell_face_loops" in vars(m)
    monkeypatch.setenv("POLYFEM_SPILL", "off")
    assert C.shed(m, entry_bytes=0, total_bytes=0) == 0 and "cell_face_loops" in vars(m)
    monkeypatch.setenv("POLYFEM_SPILL", "on")
    assert C.shed(m, entry_bytes=0, total_bytes=0) > 0 and "cell_face_loops" not in vars(m)


def test_a_solve_parks_the_cache_and_sheds_the_mesh_data_it_does_not_read(monkeypatch, tmp_path):
    """During the solve (thresholds at zero) the virtual points are in the file and the
    mesh's derived topology is gone; the errors and the VTU ask for what they need again."""
    import numpy as np

    import polyfem.mesh.cache as C
    from polyfem.problems import Poisson
    import polyfem.solvers as S

    for name in ("PARK_ENTRY_BYTES", "PARK_TOTAL_BYTES", "SHED_ENTRY_BYTES", "SHED_TOTAL_BYTES"):
        monkeypatch.setattr(C, name, 0)
    m = _voronoi(120, 4)
    seen = {}
    real = S.solve

    def spy(A, b, **kw):
        seen["derived"] = set(C._derived(m))
        seen["parked"] = [type(v).__name__ for v in mesh_cache(m).values()]
        return real(A, b, **kw)

    monkeypatch.setattr(S, "solve", spy)
    sol = Poisson(exact="1 + 2*x - y + 3*z").solve(m, polyfem.get_element("vr", m), solver="amg")
    assert "_Parked" in seen["parked"]
    assert not {"cell_face_loops", "cell_vertices", "edges"} & seen["derived"], seen["derived"]
    assert sol.errors["max"] < 1e-8  # a linear solution reproduced: the errors use the recomputed data
    polyfem.write_mesh(tmp_path / "u.vtu", m, point_data={"u": sol.u})
    back = polyfem.read_mesh(tmp_path / "u.vtu")
    assert back.n_cells == m.n_cells and np.allclose(back.cell_volumes, m.cell_volumes)
