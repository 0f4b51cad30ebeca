"""The tables of what polyfem has — element families, mesh families, problem types — made
from their registries, so that README.md, docs/ and ``polyfem elements | families |
problems`` print the same thing (tests/report/test_catalog.py checks the copies).

Each table is a list of rows (dicts, one per entry, in registry order) and its Markdown;
:func:`replace_tables` rewrites the tables between ``<!-- table:NAME -->`` and
``<!-- /table:NAME -->`` markers of a Markdown file."""

from __future__ import annotations

import re

from polyfem.cases.problem_types import problem_types
from polyfem.elements.base import MESH_KINDS, OPERATORS, VARIANTS, available_elements, element_classes
from polyfem.mesh.generate.families import FAMILIES


def _params(classes) -> str:
    """The parameters of a row's classes: ``python`` / ``yaml`` (default, or the choices)."""
    seen, out = set(), []
    for cls in classes:
        for key, p in cls.parameters.items():
            if key in seen or key in getattr(cls, "selects", {}):
                continue
            seen.add(key)
            name = f"`{key}`" + (f" / `{p.yaml}`" if p.yaml else "")
            if p.choices:
                vals = ", ".join(f"`{c}`" + (" (default)" if c == p.default else "") for c in p.choices)
                out.append(f"{name}: {vals}")
            else:
                out.append(f"{name} ({p.default})" if p.default is not None else name)
    return "; ".join(out) or "—"


def element_rows() -> list[dict]:
    """One row per element name, and one per parameter-selected variant (``vr`` with
    ``order: 2``): name, summary, mesh kinds, classes (planar/surface, volume), operators,
    parameters, paper."""
    rows = []
    for name in available_elements():
        defaults = element_classes(name)
        variants = []
        for kind in MESH_KINDS:
            for c in VARIANTS.get((name, kind), []):
                if c.selects and c not in variants:
                    variants.append(c)
        groups = [("", defaults)]
        for sel in dict.fromkeys(tuple(sorted(c.selects.items())) for c in variants):
            groups.append((", ".join(f"`{k}: {v}`" for k, v in sel),
                           [c for c in variants if tuple(sorted(c.selects.items())) == sel]))
        for label, classes in groups:
            kinds = [k for k in MESH_KINDS if any(k in c.kinds for c in classes)]
            ops = [o for o in OPERATORS if any(o in c.operators for c in classes)]
            flat = next((c for c in classes if "volume" not in c.kinds or len(c.kinds) > 1), None)
            vol = next((c for c in classes if "volume" in c.kinds), None)
            rows.append({
                "name": f"`{name}`" + (f", {label}" if label else ""),
                "summary": next((c.summary for c in classes if c.summary), ""),
                "meshes": ", ".join(kinds),
                "planar_class": f"`{flat.__name__}`" if flat else "—",
                "volume_class": f"`{vol.__name__}`" if vol else "—",
                "operators": "all" if len(ops) == len(OPERATORS) else ", ".join(ops),
                "parameters": _params(classes),
                "paper": next((c.paper for c in classes if c.paper), ""),
            })
    return rows


def family_rows() -> list[dict]:
    """One row per generated mesh family: name, domain, kind, cells, options."""
    return [{"family": f"`{f.name}`", "domain": f.domain.replace("_", " "), "kind": f.kind, "cells": f.summary,
             "options": ", ".join(f"`{o}`" for o in f.options) or "—"} for f in FAMILIES.values()]


def problem_rows() -> list[dict]:
    """One row per registered problem type: name, summary, its keys, outputs, petsc."""
    return [{"problem": f"`{t.name}`", "what it solves": t.summary,
             "keys": ", ".join(f"`{k}`" for k in t.key_names()) or "—",
             "point fields": ", ".join(f"`{o}`" for o in t.outputs),
             "petsc": "yes" if t.petsc else "—"} for t in problem_types().values()]


#: table name -> (rows, {column header: row key})
TABLES = {
    "elements": (element_rows, {"name": "name", "method": "summary", "meshes": "meshes", "operators": "operators",
                                "parameters (Python / YAML)": "parameters"}),
    "element-classes": (element_rows, {"name": "name", "planar / surface class": "planar_class",
                                       "volume class": "volume_class", "operators": "operators", "paper": "paper"}),
    "families": (family_rows, {"family": "family", "domain": "domain", "kind": "kind", "cells": "cells",
                               "options": "options"}),
    "problems": (problem_rows, {"problem": "problem", "what it solves": "what it solves", "keys": "keys",
                                "point fields": "point fields", "petsc": "petsc"}),
}


def family_list() -> str:
    """The generated families in one line per mesh kind (README; the table is in
    docs/meshes.md)."""
    kinds = {}
    for f in FAMILIES.values():
        kinds.setdefault(f.kind, []).append(f"`{f.name}`")
    return "\n".join(f"- {kind}: {', '.join(names)}" for kind, names in kinds.items())


def markdown(table: str) -> str:
    """The Markdown of one of :data:`TABLES` (no trailing newline), or of ``family-list``."""
    if table == "family-list":
        return family_list()
    rows_of, columns = TABLES[table]
    lines = ["| " + " | ".join(columns) + " |", "| " + " | ".join("---" for _ in columns) + " |"]
    for row in rows_of():
        lines.append("| " + " | ".join(str(row[k]).replace("|", "\\|") for k in columns.values()) + " |")
    return "\n".join(lines)


_MARKED = re.compile(r"(<!-- table:([\w-]+) -->\n)(.*?)(\n<!-- /table:\2 -->)", re.S)


def marked_tables(text: str) -> dict[str, str]:
    """The tables between markers in ``text``: name -> its current Markdown."""
    return {m.group(2): m.group(3) for m in _MARKED.finditer(text)}


def replace_tables(text: str) -> str:
    """``text`` with every marked table made anew from the registries."""
    return _MARKED.sub(lambda m: m.group(1) + markdown(m.group(2)) + m.group(4), text)


__all__ = ["TABLES", "element_rows", "family_rows", "problem_rows", "markdown", "marked_tables", "replace_tables"]
