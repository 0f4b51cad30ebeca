"""Parameter sweeps: a case with ``sweep: {key: [values], ...}`` runs the cartesian product of
the swept values (dotted case keys such as ``material.nu`` or ``mesh.generate``, or
``element``), every combination a full case with its levels, gathered into one
:class:`~polyfem.results.SweepResult` (the table of every combination and level).

The runner (:func:`polyfem.cases.runner.run_sweep`) runs them; a combination that fails (a
solver error, an element that does not support the mesh) is recorded with its message and
the others complete.
"""

from __future__ import annotations

import copy
import itertools
from typing import Any

from polyfem.errors import CaseError


def set_key(data: dict, key: str, value: Any) -> dict:
    """A deep copy of the case mapping ``data`` with the dotted ``key`` set to ``value``
    (``material.nu``; missing mappings on the way are created)."""
    out = copy.deepcopy(data)
    parts = key.split(".")
    node = out
    for i, part in enumerate(parts[:-1]):
        nxt = node.get(part)
        if nxt is None:
            nxt = node[part] = {}
        elif not isinstance(nxt, dict):
            if part == "element" and isinstance(nxt, str):  # element: vr -> {name: vr, ...}
                nxt = node[part] = {"name": nxt}
            else:
                raise CaseError(f"{'.'.join(parts[:i + 1])}: is {nxt!r}, not a mapping, so {key} cannot be set")
        node = nxt
    node[parts[-1]] = value
    return out


def combinations(sweep: dict) -> list[dict]:
    """The cartesian product of a ``sweep:`` mapping, as a list of {key: value}."""
    if not isinstance(sweep, dict) or not sweep:
        raise CaseError("sweep: a mapping of case keys to lists of values, e.g. {material.nu: [0.3, 0.49]}")
    for key, values in sweep.items():
        if not isinstance(values, list) or not values:
            raise CaseError(f"sweep.{key}: a non-empty list of values, got {values!r}")
        if key == "sweep" or key.startswith("sweep."):
            raise CaseError("sweep: cannot sweep the sweep")
    keys = list(sweep)
    return [dict(zip(keys, combo)) for combo in itertools.product(*(sweep[k] for k in keys))]


def children(data: dict) -> list[tuple[dict, dict]]:
    """(values, case mapping) of every combination of ``data['sweep']``."""
    base = {k: v for k, v in data.items() if k != "sweep"}
    out = []
    for values in combinations(data["sweep"]):
        child = base
        for key, value in values.items():
            child = set_key(child, key, value)
        out.append((values, child))
    return out
