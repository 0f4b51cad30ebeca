"""polyfem.spill: arrays and picklable objects in an unlinked temporary file."""

import errno
import os
import threading
import tracemalloc
from dataclasses import dataclass

import numpy as np
import pytest

import polyfem.spill as S
from polyfem.spill import Parked, SpillFile, SpilledArray, load_fields, out_of_band_buffers, spill_fields


@pytest.mark.parametrize("a", [np.arange(12.0).reshape(3, 4), np.arange(30, dtype=np.int32).reshape(2, 3, 5)[:, ::2],
                               np.zeros((0, 7)), np.array(3.5), np.asfortranarray(np.arange(6.0).reshape(2, 3)),
                               np.array([True, False, True])])
def test_an_array_reads_back_equal(a):
    f = SpillFile()
    s = f.put(a)
    assert isinstance(s, SpilledArray) and s.shape == a.shape and s.dtype == a.dtype and s.nbytes == a.nbytes
    b = s.load()
    assert b.dtype == a.dtype and np.array_equal(a, b) and b.flags.writeable and b.flags.c_contiguous
    assert s.load() is not b  # a fresh copy every time


def test_arrays_are_appended_and_large_ones_are_written_in_parts(monkeypatch):
    monkeypatch.setattr(S, "WRITE_BYTES", 1000)
    f = SpillFile()
    rng = np.random.default_rng(0)
    arrays = [rng.random(n) for n in (1, 999, 5000, 0, 12345)]
    handles = [f.put(a) for a in arrays]
    assert f.nbytes == sum(a.nbytes for a in arrays)
    assert [h.offset for h in handles] == list(np.cumsum([0] + [a.nbytes for a in arrays[:-1]]))
    for a, h in zip(reversed(arrays), reversed(handles)):
        assert np.array_equal(h.load(), a)


def test_threads_read_at_once():
    f = SpillFile()
    arrays = [np.full(100_000, float(i)) for i in range(8)]
    handles = [f.put(a) for a in arrays]
    bad = []

    def read(i):
        for _ in range(20):
            if not np.array_equal(handles[i].load(), arrays[i]):
                bad.append(i)

    threads = [threading.Thread(target=read, args=(i,)) for i in range(8)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not bad


def test_a_failed_write_raises_and_takes_no_room(monkeypatch):
    f = SpillFile()
    f.put(np.ones(10))

    def full(*args):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(os, "pwrite", full)
    with pytest.raises(OSError):
        f.put(np.ones(100))
    assert f.nbytes == 80


def test_reading_past_the_end_is_an_error():
    f = SpillFile()
    h = f.put(np.ones(4))
    with pytest.raises(OSError, match="short"):
        SpilledArray(h.file, h.offset, (8,), h.dtype).load()


@dataclass
class Record:
    a: np.ndarray
    b: np.ndarray
    c: object
    n: int


def test_fields_of_a_record_go_to_the_file_and_come_back():
    f = SpillFile()
    r = Record(np.arange(5.0), np.eye(3), None, 7)
    s = spill_fields(r, f, ("a", "b", "c"))
    assert isinstance(s.a, SpilledArray) and isinstance(s.b, SpilledArray) and s.c is None and s.n == 7
    assert r.a is not None and isinstance(r.a, np.ndarray)  # the original is not changed
    back = load_fields(s)
    assert np.array_equal(back.a, r.a) and np.array_equal(back.b, r.b) and back.n == 7
    assert load_fields(r) is r  # nothing spilled: the record itself


class Holder:
    def __init__(self, big, view, mesh):
        self.big, self.view, self.mesh = big, view, mesh
        self.table = {"again": big, "strided": big[::3]}


def test_a_parked_object_comes_back_whole_and_shares_what_it_shared():
    f = SpillFile()
    mesh = object()  # stands for the live mesh: written as a reference
    big = np.arange(1000.0)
    h = Holder(big, big[10:20], mesh)
    p = Parked(h, f, {0: mesh})
    assert f.nbytes >= big.nbytes and p.nbytes == f.nbytes
    back = p.load()
    assert back.mesh is mesh
    assert np.array_equal(back.big, big) and back.table["again"] is back.big  # one array, as before
    assert np.array_equal(back.view, big[10:20]) and np.array_equal(back.table["strided"], big[::3])
    back.big[0] = -1.0
    assert big[0] == 0.0  # a copy, not the original


def test_parking_takes_the_arrays_out_of_memory():
    f = SpillFile()
    tracemalloc.start()
    try:
        data = {"x": np.random.default_rng(1).random(2_000_000), "y": np.ones((500, 400))}
        before = tracemalloc.get_traced_memory()[0]
        p = Parked(data, f)
        del data
        after = tracemalloc.get_traced_memory()[0]
    finally:
        tracemalloc.stop()
    assert before - after > 0.9 * (16e6 + 1.6e6)
    back = p.load()
    assert back["y"].shape == (500, 400) and np.all(back["y"] == 1.0)


def test_out_of_band_buffers_names_the_arrays_and_refuses_what_cannot_be_pickled():
    a = np.arange(100.0)
    found = out_of_band_buffers({"p": a, "q": [a, 3]})
    assert found == [(a.ctypes.data, 800)]  # written once
    other = out_of_band_buffers((np.ones(3), a))
    assert other[1] == found[0]  # another object holding the same array names the same address
    assert out_of_band_buffers({"f": lambda: 1}) is None
    assert out_of_band_buffers({"t": threading.Lock()}) is None
    assert out_of_band_buffers((1, "two")) == []


def test_a_weakly_shared_object_is_not_kept_alive():
    import gc
    import weakref

    class Owner:
        pass

    owner = Owner()
    f = SpillFile()
    p = Parked({"owner": owner, "x": np.ones(10)}, f, weak={"owner": owner})
    assert p.load()["owner"] is owner
    ref = weakref.ref(owner)
    del owner
    gc.collect()
    assert ref() is None
    with pytest.raises(ReferenceError, match="owner"):
        p.load()


def test_parked_holds_only_the_shared_objects_it_refers_to():
    """A shared object the parked data does not refer to is not kept alive by it: its owner
    may drop it meanwhile (the mesh's derived data, polyfem.mesh.cache.shed)."""
    import weakref

    f = SpillFile()
    used, unused = np.arange(10.0), np.arange(20.0)
    gone = weakref.ref(unused)
    p = Parked({"a": used, "b": np.ones(3)}, f, shared={"used": used, "unused": unused})
    assert set(p.shared) == {"used"}
    del unused
    assert gone() is None
    back = p.load()
    assert back["a"] is used and np.array_equal(back["b"], np.ones(3))
