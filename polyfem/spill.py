"""Arrays kept in a temporary file instead of in memory: the cached data of a large mesh
that a phase of a run does not read (the cell chunks of quadratic virtual refinement while
the matrix is assembled from them one at a time, every element's cached data while the
system is solved).

A :class:`SpillFile` is an unlinked temporary file (``tempfile.TemporaryFile``, in
``$TMPDIR``): nothing is left on disk when the process ends, however it ends. What is
written goes to the system's file cache first, whose pages the kernel writes back and
reclaims under memory pressure, so the data no longer counts against the process and can
leave the machine's memory; reading it back is a copy from that cache, or a read from disk
if it was reclaimed. Where ``$TMPDIR`` is a RAM file system (tmpfs) the data stays in
memory (outside the process).

``POLYFEM_SPILL=off`` in the environment keeps everything in memory (:func:`spilling`).

Reads and writes are positioned (``os.preadv`` / ``os.pwrite``), so threads may read the
same file at once. A file that cannot be made (no ``$TMPDIR``, no positioned writes on the
system) or a write that fails (a full disk) raises ``OSError``; the callers keep their data
in memory then.
"""

from __future__ import annotations

import io
import os
import pickle
import tempfile
import threading
import weakref
from dataclasses import dataclass, fields, replace

import numpy as np

#: the environment variable that turns spilling off (0, off, no, false)
SWITCH = "POLYFEM_SPILL"


def spilling() -> bool:
    """Whether large cached data may go to temporary files: yes unless the environment
    variable ``POLYFEM_SPILL`` is 0, off, no or false (then everything stays in memory)."""
    return os.environ.get(SWITCH, "").strip().lower() not in ("0", "off", "no", "false")


#: bytes read or written per call (macOS refuses single reads and writes of 2 GB or more)
WRITE_BYTES = 1 << 28


class SpillFile:
    """An unlinked temporary file that arrays are appended to and read back from.

    Parameters
    ----------
    directory : str, optional
        Where the file lives (default: ``tempfile.gettempdir()``, i.e. ``$TMPDIR``).
    """

    def __init__(self, directory: str | None = None):
        if not hasattr(os, "pwrite"):  # pragma: no cover - Windows: the callers keep their data in memory
            raise OSError("positioned writes (os.pwrite) are not available on this system")
        self._file = tempfile.TemporaryFile(dir=directory)
        self._fd = self._file.fileno()
        self._end = 0
        self._lock = threading.Lock()

    @property
    def nbytes(self) -> int:
        """The bytes written so far."""
        return self._end

    def write(self, data) -> int:
        """Append the bytes of ``data`` (a contiguous buffer); returns their offset."""
        view = memoryview(data).cast("B")
        with self._lock:
            offset = self._end
            self._end += view.nbytes
        done = 0
        try:
            while done < view.nbytes:
                done += os.pwrite(self._fd, view[done:done + WRITE_BYTES], offset + done)
        except OSError:
            with self._lock:  # the space is not taken when this was the last write
                if self._end == offset + view.nbytes:
                    self._end = offset
            raise
        return offset

    def read(self, offset: int, out) -> None:
        """Fill the writable buffer ``out`` with the bytes at ``offset``."""
        view = memoryview(out).cast("B")
        done = 0
        while done < view.nbytes:
            got = _pread_into(self._fd, view[done:], offset + done)
            if got <= 0:
                raise OSError(f"the spill file ends at byte {offset + done}, {view.nbytes - done} bytes short")
            done += got

    def put(self, a: np.ndarray) -> "SpilledArray":
        """Write the array ``a`` (any layout; stored C-contiguous)."""
        a = np.asarray(a)
        if not a.flags.c_contiguous:
            a = a.copy(order="C")
        return SpilledArray(self, self.write(a.reshape(-1).view(np.uint8)), a.shape, a.dtype)


def _pread_into(fd: int, view: memoryview, offset: int) -> int:
    if hasattr(os, "preadv"):
        return os.preadv(fd, [view[:WRITE_BYTES]], offset)
    data = os.pread(fd, min(view.nbytes, WRITE_BYTES), offset)  # pragma: no cover - no preadv
    view[:len(data)] = data  # pragma: no cover
    return len(data)  # pragma: no cover


@dataclass(frozen=True)
class SpilledArray:
    """An array in a :class:`SpillFile`: ``load()`` reads a fresh copy."""

    file: SpillFile
    offset: int
    shape: tuple
    dtype: np.dtype

    @property
    def nbytes(self) -> int:
        return int(np.prod(self.shape, dtype=np.int64)) * np.dtype(self.dtype).itemsize

    def load(self) -> np.ndarray:
        out = np.empty(self.shape, dtype=self.dtype)
        self.file.read(self.offset, out.reshape(-1).view(np.uint8))
        return out


def spill_fields(record, file: SpillFile, names):
    """A copy of the dataclass ``record`` whose array fields ``names`` are in ``file``
    (:class:`SpilledArray`; ``None`` fields stay None)."""
    return replace(record, **{n: file.put(getattr(record, n)) for n in names if getattr(record, n) is not None})


def load_fields(record):
    """The dataclass ``record`` with every :class:`SpilledArray` field read back (the
    record itself when it has none)."""
    spilled = {f.name: v.load() for f in fields(record) if isinstance(v := getattr(record, f.name), SpilledArray)}
    return replace(record, **spilled) if spilled else record


class Parked:
    """A picklable object written to a :class:`SpillFile`: its pickle (protocol 5) and the
    arrays it holds, out of band, so that nothing of it stays in memory. ``load()`` rebuilds
    it. The objects in ``shared`` and ``weak`` (by identity) are not written: the loaded
    object refers to the same live objects. Those of ``weak`` are held by weak reference
    only (the mesh that cached data belongs to: the parked data must not keep it alive)."""

    def __init__(self, obj, file: SpillFile, shared: dict | None = None, weak: dict | None = None):
        shared, weak = dict(shared or {}), dict(weak or {})
        buffers: list[pickle.PickleBuffer] = []
        stream = io.BytesIO()
        pickler = _Pickler(stream, {**shared, **weak}, buffers.append)
        pickler.dump(obj)
        # only the objects that ``obj`` refers to are held: holding all of ``shared`` would
        # keep alive what its owner may drop meanwhile
        self.shared = {k: v for k, v in shared.items() if k in pickler.used}
        self.weak = {k: weakref.ref(v) for k, v in weak.items()}
        self.buffers = [(file.write(b.raw()), b.raw().nbytes) for b in buffers]
        self.meta = (file.write(stream.getbuffer()), stream.getbuffer().nbytes)
        self.file = file
        self.nbytes = sum(n for _, n in self.buffers) + self.meta[1]

    def load(self):
        def read(offset, n):
            out = np.empty(n, dtype=np.uint8)
            self.file.read(offset, out)
            return out

        live = dict(self.shared)
        for k, ref in self.weak.items():
            if (obj := ref()) is None:
                raise ReferenceError(f"a parked object refers to {k!r}, which no longer exists")
            live[k] = obj
        return _Unpickler(io.BytesIO(read(*self.meta).tobytes()), live,
                          [read(o, n) for o, n in self.buffers]).load()


class _Pickler(pickle.Pickler):
    def __init__(self, stream, shared: dict, buffer_callback):
        super().__init__(stream, protocol=5, buffer_callback=buffer_callback)
        self._shared = {id(v): k for k, v in shared.items()}
        self.used: set = set()

    def persistent_id(self, obj):
        key = self._shared.get(id(obj))
        if key is not None:
            self.used.add(key)
        return key


class _Unpickler(pickle.Unpickler):
    def __init__(self, stream, shared: dict, buffers):
        super().__init__(stream, buffers=buffers)
        self._shared = shared

    def persistent_load(self, pid):
        return self._shared[pid]


class _Discard(io.RawIOBase):
    def writable(self):
        return True

    def write(self, b):
        return memoryview(b).nbytes


def out_of_band_buffers(obj, shared: dict | None = None) -> list[tuple[int, int]] | None:
    """The (address, bytes) of the contiguous arrays that pickling ``obj`` would write out
    of band (what :class:`Parked` takes out of memory), found without copying them; None
    when ``obj`` cannot be pickled (it holds a function, a weak reference, a lock, ...).
    Two objects that hold the same array list the same address."""
    found = []

    def note(b):
        raw = b.raw()
        found.append((np.frombuffer(raw, dtype=np.uint8).__array_interface__["data"][0] if raw.nbytes else 0,
                      raw.nbytes))  # a false return value: out of band, nothing is copied

    try:
        _Pickler(_Discard(), shared or {}, note).dump(obj)
    except Exception:  # whatever pickle refuses
        return None
    return found
