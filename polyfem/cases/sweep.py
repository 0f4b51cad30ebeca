"""Parameter sweeps: a case with ``sweep: {key: [values], ...}`` runs the cartesian product of
the swept values (dotted case keys such as ``material.nu`` or ``mesh.generate``, or
``element``), every combination a full case with its levels, gathered into one
:class:`~polyfem.results.SweepResult` (the table of every combination and level).

``sweep_exclude: [{key: value, ...}, ...]`` drops the combinations that match every key of
an entry (e.g. ``{formulation: displacement, material.nu: 0.5}``): each entry's keys must be
swept and its values among the swept ones.

The runner (:func:`polyfem.cases.runner.run_sweep`) runs them; a combination that fails (a
solver error, an element that does not support the mesh) is recorded with its message and
the others complete.
"""

from __future__ import annotations

import copy
import itertools
from typing import Any

import numpy as np

from polyfem.errors import CaseError
from polyfem.suggest import hint
from polyfem.text import clip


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


#: the most combinations a sweep may have (each is a full case with its levels)
MAX_COMBINATIONS = 10_000


def combinations(sweep: dict) -> list[dict]:
    """The cartesian product of a ``sweep:`` mapping, as a list of {key: value}; the product
    is counted before it is built (at most :data:`MAX_COMBINATIONS`)."""
    if not isinstance(sweep, dict) or not sweep:
        raise CaseError("sweep: a mapping of case keys to lists of values, e.g. {material.nu: [0.3, 0.49]}")
    count = 1
    for key, values in sweep.items():
        if not isinstance(key, str) or not key or any(not part.isidentifier() for part in key.split(".")):
            raise CaseError(f"sweep: {clip(key)} is not a case key (dotted names such as material.nu)")
        if not isinstance(values, list) or not values:
            raise CaseError(f"sweep.{key}: a non-empty list of values, got {clip(values)}")
        if key == "sweep" or key.startswith("sweep."):
            raise CaseError("sweep: cannot sweep the sweep")
        count *= len(values)
    if count > MAX_COMBINATIONS:
        sizes = " x ".join(str(len(v)) for v in sweep.values())
        raise CaseError(f"sweep: {sizes} = {count} combinations, more than {MAX_COMBINATIONS}; sweep fewer values "
                        "or split the study into several cases")
    keys = list(sweep)
    return [dict(zip(keys, combo)) for combo in itertools.product(*(sweep[k] for k in keys))]


def excluded(sweep: dict, exclude) -> list[dict]:
    """The combinations of ``sweep`` without those that ``exclude`` (a list of partial
    combinations) matches; CaseError for an entry with an unswept key or a value that is not
    swept, or when nothing is left."""
    combos = combinations(sweep)
    if exclude is None:
        return combos
    if not isinstance(exclude, list):
        raise CaseError("sweep_exclude: a list of {swept key: value} mappings, e.g. "
                        "[{formulation: displacement, material.nu: 0.5}]")
    drop = np.zeros(len(combos), dtype=bool)
    for i, entry in enumerate(exclude):
        if not isinstance(entry, dict) or not entry:
            raise CaseError(f"sweep_exclude[{i}]: a mapping of swept keys to values, got {entry!r}")
        for key, value in entry.items():
            if key not in sweep:
                raise CaseError(f"sweep_exclude[{i}].{key}: not a swept key{hint(key, list(sweep))} "
                                f"(swept: {', '.join(sweep)})")
            if value not in sweep[key]:
                raise CaseError(f"sweep_exclude[{i}].{key}: {value!r} is not one of the swept values {sweep[key]!r}")
        match = np.array([all(c[k] == v for k, v in entry.items()) for c in combos])
        drop |= match
    if drop.all():
        raise CaseError("sweep_exclude: excludes every combination")
    return [c for c, d in zip(combos, drop) if not d]


def children(data: dict) -> list[tuple[dict, dict]]:
    """(values, case mapping) of every combination of ``data['sweep']`` that
    ``data['sweep_exclude']`` does not drop."""
    base = {k: v for k, v in data.items() if k not in ("sweep", "sweep_exclude")}
    if "sweep_exclude" in data and not data.get("sweep"):
        raise CaseError("sweep_exclude: goes with sweep")
    out = []
    for values in excluded(data["sweep"], data.get("sweep_exclude")):
        child = base
        for key, value in values.items():
            child = set_key(child, key, value)
        out.append((values, child))
    return out
