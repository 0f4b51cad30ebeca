"""Third-party modules loaded when first used (start-up time of the ``polyfem`` command).

``lazy_module("meshio")`` returns a stand-in at once and imports the module at the first
attribute access, so that a module-level ``meshio = lazy_module("meshio")`` costs nothing
until a file is read. A module that is missing raises ImportError here, as a plain import
would.

The stand-in is not put in ``sys.modules``: other code imports the module as usual, and
the first access goes through the import system's per-module lock, so that two threads
touching it at once (the Voronoi generator's slabs) both see the whole module. (The
standard library's ``LazyLoader`` hands the second thread a half-executed module on
Python 3.11.)
"""

from __future__ import annotations

import contextlib
import importlib
import importlib.util
import pkgutil
import signal
import sys
import threading
import types


class _Deferred(types.ModuleType):
    """A module's stand-in: the first attribute not found on it imports the module."""

    def __getattr__(self, attr):
        module = self.__dict__.get("_module")
        if module is None:
            module = importlib.import_module(self.__name__)
            self.__dict__["_module"] = module
        return getattr(module, attr)


def lazy_module(name: str):
    """The module ``name`` (itself if already imported), imported when an attribute is
    first read."""
    if name in sys.modules:
        return sys.modules[name]
    if importlib.util.find_spec(name) is None:  # (imports the parent package of a submodule)
        raise ImportError(f"No module named {name!r}", name=name)
    return _Deferred(name)


def lazy_names(package: str, table: dict[str, list[str]]):
    """``(__getattr__, __dir__)`` for a package whose public names load with their submodule
    (PEP 562): ``table`` maps a submodule's name (relative to ``package``) to the names it
    gives. ``import polyfem.geometry.curvature`` then runs no other submodule, and
    ``polyfem.geometry.lscm`` imports the one that defines it. A name that is also a
    submodule's name (``tetrahedralize``) must be imported eagerly: importing the submodule
    binds the module under that name on the package.

    Examples
    --------
    In a package's ``__init__.py``::

        __getattr__, __dir__ = lazy_names(__name__, {"curvature": ["mean_curvature"]})
    """
    where = {name: f"{package}.{sub}" for sub, names in table.items() for name in names}
    here = getattr(sys.modules.get(package), "__path__", None)
    submodules = set(table) | {m.name for m in pkgutil.iter_modules(here)} if here else set(table)
    clash = sorted(set(where) & submodules)
    if clash:  # importing the submodule binds its name on the package, hiding the lazy name
        raise ValueError(f"lazy_names({package!r}): {clash[0]!r} is also a submodule's name; import it eagerly")

    def __getattr__(name):
        module = where.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(module), name)
        sys.modules[package].__dict__[name] = value
        return value

    def __dir__():
        return sorted(set(sys.modules[package].__dict__) | set(where))

    return __getattr__, __dir__


@contextlib.contextmanager
def interrupts_held():
    """Inside the block a Ctrl-C (SIGINT) is held and raised as KeyboardInterrupt when the
    block ends. An extension module whose initialization is interrupted is left half-built
    (VTK's: the next import of it crashes the interpreter), so that imports of such
    modules, and the work that imports more of them on demand (pyvista's rendering), run
    inside this block. Outside the main thread (where Python runs signal handlers) it does
    nothing."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    got = []
    previous = signal.signal(signal.SIGINT, lambda sig, frame: got.append(sig))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
    if got:
        if callable(previous):
            previous(signal.SIGINT, None)  # Python's default handler raises KeyboardInterrupt
        elif previous != signal.SIG_IGN:
            raise KeyboardInterrupt


def import_held(name: str):
    """``importlib.import_module(name)`` with a Ctrl-C held until the import is done
    (:func:`interrupts_held`)."""
    module = sys.modules.get(name)
    if module is not None:
        return module
    with interrupts_held():
        return importlib.import_module(name)
