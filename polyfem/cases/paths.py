"""Where a case may write: its ``name`` is a file name, its output folder a writable folder.

A case file is untrusted data (it may come with a colleague's study or a paper's supplement),
so neither key may point a run's files somewhere else: ``name`` cannot hold a separator or
``..``, and the output folder is checked before anything is solved, by ``run`` and by
``validate`` alike.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

from polyfem.errors import CaseError
from polyfem.text import clip

#: file-system trees that hold no user files
SYSTEM_ROOTS = (Path("/proc"), Path("/sys"), Path("/dev"))
_NAME = re.compile(r"\w[\w.+=-]{0,119}")


def check_name(name: str, key: str = "name") -> str:
    """``name`` if it is a plain file name (letters, digits and ``_ . + = -``, at most 120,
    not starting with a dot); CaseError otherwise."""
    if not isinstance(name, str) or not _NAME.fullmatch(name) or ".." in name:
        raise CaseError(f"{key}: {clip(name)} is not a plain file name (letters, digits, _ . + = -; no folders, no "
                        "'..'); the output folder is set by output.dir or -o")
    return name


def _existing_ancestor(path: Path) -> Path:
    p = path
    while not p.exists() and p != p.parent:
        p = p.parent
    return p


def check_output_dir(path: Path, case_file: Path | None = None, key: str = "output.dir") -> Path:
    """The absolute output folder ``path`` if a run can write there: not under /proc, /sys
    or /dev, not the case file, not an existing file, and its nearest existing ancestor a
    folder on a writable file system. CaseError naming ``key`` and the folder otherwise."""
    p = Path(os.path.abspath(path))
    real = Path(os.path.realpath(p))  # a link into /proc is /proc
    for root in SYSTEM_ROOTS:
        if any(q == root or root in q.parents for q in (p, real)):
            raise CaseError(f"{key}: {p} is under {root}, which holds no user files; choose a folder of your own")
    if case_file is not None and p == Path(os.path.abspath(case_file)):
        raise CaseError(f"{key}: {p} is the case file itself; choose a folder")
    if p.exists() and not p.is_dir():
        raise CaseError(f"{key}: {p} is a file, not a folder")
    anc = _existing_ancestor(p)
    if not anc.is_dir():
        raise CaseError(f"{key}: {p} cannot be created: {anc} is a file")
    try:
        read_only = bool(os.statvfs(anc).f_flag & os.ST_RDONLY)
    except OSError:
        read_only = False
    if read_only:
        raise CaseError(f"{key}: {p} is on a read-only file system ({anc}); choose a writable folder")
    if not os.access(anc, os.W_OK | os.X_OK):
        raise CaseError(f"{key}: {p} cannot be written: no write permission on {anc}")
    return p


def check_mesh_file(path: Path, key: str = "mesh.file") -> Path:
    """``path`` if it may be read as a mesh: not under /proc, /sys or /dev (a device or a
    kernel file is no mesh, and reading one may never end). Whether it exists and parses is
    the reader's part."""
    p = Path(os.path.abspath(path))
    real = Path(os.path.realpath(p))  # a link into /proc is /proc
    for root in SYSTEM_ROOTS:
        if any(q == root or root in q.parents for q in (p, real)):
            raise CaseError(f"{key}: {p} is under {root}, which holds no mesh files")
    return p
