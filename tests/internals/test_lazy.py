"""Modules imported on first use: whole for every thread, invisible until touched."""

import subprocess
import sys

import pytest

from polyfem.lazy import lazy_module


def test_a_missing_module_fails_at_once():
    with pytest.raises(ImportError, match="no_such_module_here"):
        lazy_module("no_such_module_here")


def test_an_imported_module_is_returned_itself():
    import json

    assert lazy_module("json") is json


def test_first_use_from_many_threads_at_once_sees_the_whole_module():
    # a fresh interpreter, so that the module is really first imported by the threads (with
    # the standard library's LazyLoader on Python 3.11 the second thread got a half-executed
    # module: "module 'scipy.spatial' has no attribute 'Delaunay'")
    code = """
import sys, threading
from polyfem.lazy import lazy_module
spatial = lazy_module("scipy.spatial")
assert "scipy.spatial" not in sys.modules
barrier = threading.Barrier(8)
seen = []
def touch():
    barrier.wait()
    seen.append(spatial.Delaunay.__name__)
threads = [threading.Thread(target=touch) for _ in range(8)]
for t in threads: t.start()
for t in threads: t.join()
print(seen.count("Delaunay"))
"""
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert p.returncode == 0 and p.stdout.strip() == "8", p.stderr[-500:]
