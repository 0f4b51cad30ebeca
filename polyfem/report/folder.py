"""A run's output folder: files appear complete or not at all, one run at a time.

- The files of a run are written into a staging folder inside the output folder
  (``.polyfem-partial-PID``) and moved to their names when all are written, ``results.json``
  (or ``sweep.json``) last: a reader that finds it finds a complete set of files, and the
  manifest lists them. Files refer to each other by name (``.pvd`` -> ``.vtu``, ``.xdmf`` ->
  ``.h5``), so the move keeps them valid.
- An interrupt (SIGINT), a full disk or any other error while writing removes the staging
  folder: no truncated file is left under a final name.
- A lock file (``.polyfem.lock``, created exclusively, holding the process id) keeps a second
  run out of a folder in use; a lock whose process is gone is stale and removed with its
  staging folder.
- A folder that holds an earlier run (a manifest) or a file this run would write (named
  after the case, ``NAME.pvd``, ``NAME_level0_….vtu``, ``sweep.csv``, …) is refused unless
  ``overwrite``; then the earlier manifest is removed when the run starts, and the files it
  lists are replaced, or removed, when the new files are moved in. Other files (the case
  file beside its outputs, say) are left alone.
"""

from __future__ import annotations

import contextlib
import errno
import json
import math
import os
import shutil
import signal
import socket
import threading
import warnings
from pathlib import Path

from polyfem.errors import OutputError
from polyfem.text import listing

LOCK = ".polyfem.lock"
STAGING = ".polyfem-partial-"
MANIFESTS = ("results.json", "sweep.json")
#: the kinds of file a run writes
OUTPUT_SUFFIXES = (".vtu", ".pvtu", ".pvd", ".xdmf", ".h5", ".png", ".json", ".csv", ".md")


#: the errors of a folder that cannot take the run's files (not of one writer)
DISK_ERRORS = (errno.ENOSPC, errno.EDQUOT, errno.EROFS, errno.EACCES)


def _os_error(exc: OSError, what: str) -> OutputError:
    cause = exc.strerror or type(exc).__name__
    hint = {errno.ENOSPC: "; free some space or choose another folder with -o",
            errno.EROFS: "; choose a writable folder with -o",
            errno.EACCES: "; choose a folder you may write with -o",
            errno.EDQUOT: "; free some space or choose another folder with -o"}.get(exc.errno, "")
    return OutputError(f"{what}: {cause}{hint}")


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


@contextlib.contextmanager
def _deferred_interrupt():
    """SIGINT held back for the duration (the moves of a commit, the removal of the staging
    folder are short and must not stop half-way); delivered when the block ends."""
    block = getattr(signal, "pthread_sigmask", None)
    if block is None or threading.current_thread() is not threading.main_thread():
        yield
        return
    old = block(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        block(signal.SIG_SETMASK, old)


def finite_json(data, where: str = "results.json") -> tuple[str, list[str]]:
    """``data`` as JSON text with every NaN and infinity replaced by null; the paths of the
    replaced values (JSON has neither)."""
    bad = []

    def clean(v, path):
        if isinstance(v, float) and not math.isfinite(v):
            bad.append(path)
            return None
        if isinstance(v, dict):
            return {k: clean(x, f"{path}.{k}" if path else str(k)) for k, x in v.items()}
        if isinstance(v, (list, tuple)):
            return [clean(x, f"{path}[{i}]") for i, x in enumerate(v)]
        return v

    return json.dumps(clean(data, ""), indent=2, allow_nan=False), bad


class RunFolder:
    """The output folder of one run (see the module docstring). Use as::

        folder = RunFolder(path, overwrite).open()     # before solving: refuses early
        ...write into folder.staging...
        folder.commit(files, manifest_name, manifest)  # or folder.abandon()
    """

    def __init__(self, path: Path, overwrite: bool = False, name: str | None = None, shared: bool = False):
        """``shared``: a process that writes its own files into a folder another process
        holds (a rank other than 0 of a distributed run): staged and moved in the same way,
        without the lock and the check of the contents."""
        self.path = Path(path)
        self.overwrite = overwrite
        self.name = name
        self.shared = shared
        self.staging = self.path / f"{STAGING}{os.getpid()}"
        self._lock = self.path / LOCK
        self._locked = False
        self._old: list[Path] = []

    def open(self) -> "RunFolder":
        try:
            self.path.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise _os_error(exc, f"cannot create the output folder {self.path}") from None
        if not self.shared:
            self._take_lock()
        try:
            if not self.shared:
                self._check_contents()
            self.staging.mkdir()
        except BaseException:
            self._release()
            raise
        return self

    def _take_lock(self):
        text = f"{os.getpid()} {socket.gethostname()}\n"
        for attempt in range(2):
            try:
                fd = os.open(self._lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
                self._locked = True
            except FileExistsError:
                pid, host = self._lock_owner()
                if attempt == 0 and pid is not None and host == socket.gethostname() and not _alive(pid):
                    warnings.warn(f"{self.path}: removed the lock and partial files of an earlier run (process {pid}) "
                                  "that ended without finishing")
                    self._lock.unlink(missing_ok=True)
                    shutil.rmtree(self.path / f"{STAGING}{pid}", ignore_errors=True)
                    continue
                who = f"process {pid} on {host}" if pid is not None else "another run"
                raise OutputError(f"{self.path}: {who} is writing into this folder ({LOCK}); wait for it, or choose "
                                  "another folder with -o") from None
            except OSError as exc:
                raise _os_error(exc, f"cannot write into the output folder {self.path}") from None
            try:
                with os.fdopen(fd, "w") as fh:
                    fh.write(text)
            except BaseException:
                self._release()
                raise
            return

    def _lock_owner(self) -> tuple[int | None, str | None]:
        try:
            pid, host = self._lock.read_text().split()[:2]
            return int(pid), host
        except (OSError, ValueError):
            return None, None

    def _ours(self, name: str) -> bool:
        """Whether a run of this case may write a file of this name."""
        stems = ("sweep",) + ((self.name,) if self.name else ())
        return name in MANIFESTS or self.name is None or (
            Path(name).suffix in OUTPUT_SUFFIXES and any(name.startswith((f"{s}.", f"{s}_")) for s in stems))

    def _check_contents(self):
        names = sorted(p.name for p in self.path.iterdir() if p.name != LOCK and not p.name.startswith(STAGING))
        clash = [n for n in names if self._ours(n)]
        if not clash:
            return
        if not self.overwrite:
            earlier = any(n in MANIFESTS for n in clash)
            what = "holds the files of an earlier run" if earlier else "holds files this run would write"
            raise OutputError(f"{self.path}: the folder {what} ({listing(clash, 4)}); pass --overwrite (Python: "
                              "overwrite=True) to replace them, or choose another folder with -o")
        listed = set()
        for m in MANIFESTS:
            try:
                listed |= {Path(f).name for f in json.loads((self.path / m).read_text()).get("files", [])}
                listed.add(m)
            except (OSError, ValueError, AttributeError):
                continue
        self._old = [self.path / n for n in names if n in listed and n not in MANIFESTS]
        # the earlier manifest goes now: from here on the folder holds no complete run until
        # this run's manifest arrives (its files are replaced or removed at the commit)
        for m in MANIFESTS:
            (self.path / m).unlink(missing_ok=True)

    def save(self, write) -> list[str]:
        """``write(staging) -> (files, manifest, data)`` into :attr:`staging`, then
        :meth:`commit`; an error (a full disk: a one-line OutputError) or an interrupt while
        writing leaves none of the files."""
        with self._or_abandon("cannot write the output files into"):
            files, manifest, data = write(self.staging)
        return self.commit(files, manifest, data)

    @contextlib.contextmanager
    def _or_abandon(self, what: str):
        """On any error or interrupt: nothing of this run is left; an OSError becomes a
        one-line OutputError ``what`` the folder."""
        try:
            yield
        except OSError as exc:
            self.abandon()
            raise _os_error(exc, f"{what} {self.path}") from None
        except BaseException:
            self.abandon()
            raise

    def commit(self, files: list[str], manifest: str | None = None, data: dict | None = None) -> list[str]:
        """Move the staged ``files`` (paths in :attr:`staging`; a name not staged is a file
        another process has moved into the folder, listed only) to the folder, then write the
        manifest ``manifest`` (``data`` with ``files``: the final paths) last. Returns the
        final paths. NaN and infinities in ``data`` become null, with a warning."""
        final = [str(self.path / Path(f).name) for f in files]
        with self._or_abandon("cannot write into"):
            if manifest is not None:
                data = dict(data or {})
                data["files"] = final + [str(self.path / manifest)]
                text, bad = finite_json(data)
                if bad:
                    warnings.warn(f"{manifest}: {len(bad)} value(s) are not finite and are written as null "
                                  f"({listing(bad, 3)})")
                with open(self.staging / manifest, "w") as fh:
                    fh.write(text)
            with _deferred_interrupt():
                new = {Path(f).name for f in files}
                for old in self._old:  # the earlier run's files this run does not write again
                    if old.name not in new:
                        old.unlink(missing_ok=True)
                for f in files:
                    if Path(f).exists():  # a staged file (the others' pieces are in place already)
                        os.replace(f, self.path / Path(f).name)
                if manifest is not None:
                    os.replace(self.staging / manifest, self.path / manifest)
                    final.append(str(self.path / manifest))
                self._close()
        return final

    def abandon(self):
        """Remove the staging folder (nothing of this run is left) and the lock."""
        self._close()

    def _close(self):
        with _deferred_interrupt():
            shutil.rmtree(self.staging, ignore_errors=True)
            self._release()

    def _release(self):
        if self._locked:
            self._lock.unlink(missing_ok=True)
            self._locked = False

