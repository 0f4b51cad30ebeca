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


@pytest.mark.parametrize("package", ["polyfem.cases", "polyfem.elements", "polyfem.geometry", "polyfem.mesh",
                                     "polyfem.mesh.generate", "polyfem.problems"])
def test_every_public_name_of_a_lazy_package_loads(package):
    """The packages whose names load with their submodule: every name of ``__all__`` is
    found, is listed by ``dir`` and is the object the submodule defines."""
    import importlib

    mod = importlib.import_module(package)
    for name in mod.__all__:
        value = getattr(mod, name)
        assert name in dir(mod)
        assert not isinstance(value, type(mod)), (package, name)  # not a submodule hiding the name
    with pytest.raises(AttributeError, match="no attribute 'no_such_name'"):
        getattr(mod, "no_such_name")


def test_a_lazy_name_that_is_also_a_submodule_is_refused():
    from polyfem.lazy import lazy_names

    with pytest.raises(ValueError, match="'tetrahedralize' is also a submodule's name"):
        lazy_names("polyfem.mesh.generate", {"tetrahedralize": ["tetrahedralize"]})


def test_a_submodule_import_runs_none_of_its_siblings():
    code = ("import sys, polyfem.geometry.camera, polyfem.elements.p1, polyfem.mesh.mesh; "
            "print(sorted(m for m in sys.modules if m.startswith(('polyfem.geometry.', 'polyfem.elements.vr', "
            "'polyfem.mesh.io', 'polyfem.report'))))")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr[-500:]
    assert p.stdout.strip() == "['polyfem.geometry.camera', 'polyfem.geometry.exact_geodesics']"


def test_a_ctrl_c_inside_interrupts_held_is_raised_when_the_block_ends():
    code = """
import os, signal
from polyfem.lazy import interrupts_held
steps = []
try:
    with interrupts_held():
        os.kill(os.getpid(), signal.SIGINT)
        for _ in range(10 ** 5):
            pass
        steps.append("block finished")
except KeyboardInterrupt:
    steps.append("interrupted after")
print(steps, signal.getsignal(signal.SIGINT) is signal.default_int_handler)
"""
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr[-500:]
    assert p.stdout.strip() == "['block finished', 'interrupted after'] True"


def test_import_held_returns_the_module():
    from polyfem.lazy import import_held

    assert import_held("json") is sys.modules["json"]
    with pytest.raises(ImportError):
        import_held("no_such_module_here")
