"""The ``polyfem`` command. ``polyfem --version`` answers before the commands' modules
(cases, elements, solvers, report writers) are loaded; every other command runs
:func:`polyfem.commands.main`."""

from __future__ import annotations

import sys
from importlib import import_module

from polyfem import __version__


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv == ["--version"]:
        print(f"polyfem {__version__}")
        return 0
    return import_module("polyfem.commands").main(argv)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
