"""Third-party modules loaded when first used (start-up time of the ``polyfem`` command).

``lazy_module("meshio")`` returns the module object at once and runs its code at the
first attribute access (the standard library's :class:`importlib.util.LazyLoader`), so
that a module-level ``meshio = lazy_module("meshio")`` costs nothing until a file is
read. A module that is missing raises ImportError here, as a plain import would.
"""

from __future__ import annotations

import importlib.util
import sys


def lazy_module(name: str):
    """The module ``name``, its code run when an attribute is first read."""
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.find_spec(name)
    if spec is None:
        raise ImportError(f"No module named {name!r}", name=name)
    loader = importlib.util.LazyLoader(spec.loader)
    spec.loader = loader
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    loader.exec_module(module)
    parent, _, child = name.rpartition(".")
    if parent and parent in sys.modules:  # as an import would: ``scipy.spatial`` reachable from ``scipy``
        setattr(sys.modules[parent], child, module)
    return module
