"""Guards on size: the cells, unknowns and memory of every level of a case, estimated before
anything is built and checked against a memory limit.

A case file names its sizes in a few characters (``n: 1e8``, ``start_level: 40``, a box of
1e8 × 1), so ``run``, ``validate`` and ``info`` estimate every level from the family's counts
(:meth:`~polyfem.mesh.generate.families.Family.estimate`) and refuse a case whose largest
level would not fit, with the level, its estimated cells, unknowns and memory.

The memory model is a fit to peak resident sizes measured on this package's solves (P1, P2,
vr of orders 1 and 2, Poisson and elasticity, 2D and 3D; ``scripts/bench_budget.py``, docs/safety.md): a base of
200 MB, a per-cell cost (mesh, element batches) and a per-unknown cost (the sparse matrix,
the solver). It is meant to be within a factor of about 2, enough to refuse what cannot run,
not to plan a machine.

The limit is ``--max-memory`` (``POLYFEM_MAX_MEMORY``: bytes, or a number with K, M, G, T),
else the machine's available memory.
"""

from __future__ import annotations

import os
import re

import numpy as np

from polyfem.errors import CaseError
from polyfem.cases.problem_types import problem_type
from polyfem.mesh.generate.families import FAMILIES
from polyfem.memory import available_memory

BASE = 2.0e8
#: bytes per cell, by dimension
PER_CELL = {2: 2e3, 3: 5e3}
#: bytes per unknown, by (dimension, element order)
PER_UNKNOWN = {(2, 1): 5e3, (2, 2): 8e3, (3, 1): 8e3, (3, 2): 1.8e4}
#: tetrahedra per unit volume of a regular tetrahedron of edge h: 1 / (h³ / (6√2))
TETS_PER_H3 = 8.485
_UNITS = {"": 1, "B": 1, "K": 2**10, "M": 2**20, "G": 2**30, "T": 2**40}


def parse_memory(text: str, key: str = "--max-memory") -> int:
    """Bytes of a size such as ``8G``, ``500M``, ``1.5T`` or ``123456789``."""
    m = re.fullmatch(r"\s*([0-9]*\.?[0-9]+)\s*([KMGT]?)(i?B)?\s*", str(text), flags=re.I)
    if not m or float(m.group(1)) <= 0:
        raise CaseError(f"{key}: {text!r} is not a memory size (e.g. 8G, 500M)")
    return int(float(m.group(1)) * _UNITS[m.group(2).upper()])


def memory_limit() -> int:
    """``POLYFEM_MAX_MEMORY``, else the available memory (:func:`polyfem.memory.available_memory`),
    else 1/2 of RAM."""
    given = os.environ.get("POLYFEM_MAX_MEMORY")
    if given:
        return parse_memory(given, "POLYFEM_MAX_MEMORY")
    have = available_memory()
    if have < float("inf"):
        return int(have)
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") // 2
    except (ValueError, OSError, AttributeError):
        return 8 * 2**30


def _gb(b: float, about: str = "about ") -> str:
    return f"{about}{b / 2**30:.3g} GB" if b < 1e30 else "more than 1e21 GB"


def _order(case) -> int:
    name, params = case.element_name_params()
    return 2 if name == "p2" or params.get("order") == 2 else 1


def unknowns(case, cells: float, vertices: float, dim: int) -> float:
    """Unknowns of a mesh of ``cells`` and ``vertices``: a value per vertex (per component
    for elasticity, plus the pressure of the mixed formulation), and per edge for the
    quadratic elements (edges ≈ 3 per vertex in 2D, 3 per vertex + 0.7 per cell in 3D)."""
    comps, extra = problem_type(case.problem).unknowns(case, dim)
    dofs = vertices
    if _order(case) == 2:
        dofs += 3 * vertices + (0.7 * cells if dim == 3 else 0)
    return comps * dofs + extra * vertices


def memory(case, cells: float, n_unknowns: float, dim: int) -> float:
    """Estimated peak bytes of a level with ``cells`` cells and ``n_unknowns`` unknowns."""
    return BASE + PER_CELL[dim] * cells + PER_UNKNOWN[(dim, _order(case))] * n_unknowns


def estimates(case) -> list[tuple[str, float, float, float]]:
    """(level label, cells, unknowns, bytes) of every level of a generated mesh (the
    tetrahedra of a generated surface from its edge length); [] for mesh files, whose sizes
    are known only when they are read (tetrahedralized files: :func:`check_tetrahedralize`)."""
    spec = case.mesh
    if spec.generate is None:
        return []
    fam = FAMILIES[spec.generate]
    options = spec.family_options()
    domain = options.pop("domain", None)
    out = []
    if spec.volume_fill is not None:
        ts = spec.volume_fill
        dual = spec.polyhedral is not None
        for lv in range(spec.levels):
            h = ts.edge_length * ts.ratio**lv
            cells = 8.0 * TETS_PER_H3 / h**3  # the surfaces of the families fit in a box of volume 8
            # the dual's vertices are the tetrahedra's centroids (and a few on the surface)
            verts = cells if dual else cells / 6
            n = unknowns(case, cells, verts, 3)
            label = spec.polyhedral.method if dual else "tets"
            out.append((f"{spec.generate}_{label}{lv}", cells, n, memory(case, cells, n, 3)))
        return out
    dim = 3 if fam.kind == "volume" else 2
    for lv in range(spec.start_level, spec.start_level + spec.levels):
        cells, verts = fam.estimate(lv, cells=spec.cells, n=spec.n, domain=domain, **options)
        n = unknowns(case, cells, verts, dim)
        out.append((f"{spec.generate}_{lv}", cells, n, memory(case, cells, n, dim)))
    return out


def check(case, limit: int | None = None) -> None:
    """CaseError when a level of ``case`` is estimated to need more than ``limit`` bytes
    (default :func:`memory_limit`), naming the first such level and what to change."""
    limit = memory_limit() if limit is None else limit
    for label, cells, n, b in estimates(case):
        if b > limit:
            spec = case.mesh
            first = spec.start_level == 0 and label.endswith("_0")
            fix = ("a smaller n or cells" if first else "fewer levels, a lower start_level or a smaller n or cells")
            if spec.volume_fill is not None:
                key = "tetrahedralize" if spec.tetrahedralize is not None else "polyhedral"
                fix = f"a larger {key}.edge_length or fewer levels"
            raise CaseError(f"mesh: level {label} would have about {cells:.3g} cells and {n:.3g} unknowns and need "
                            f"{_gb(b)}, more than the {_gb(limit, '')} allowed (--max-memory); use {fix}")


def check_tetrahedralize(case, surface_bounds, level: int, limit: int | None = None) -> None:
    """The tetrahedra of a surface read from a file, from its bounding box: CaseError as
    :func:`check` before fTetWild is called."""
    lo, hi = (np.asarray(b, dtype=float) for b in surface_bounds)
    ts = case.mesh.volume_fill
    h = ts.edge_length * ts.ratio**level
    cells = float(np.prod(np.maximum(hi - lo, 1e-300))) * TETS_PER_H3 / h**3
    n = unknowns(case, cells, cells if case.mesh.polyhedral is not None else cells / 6, 3)
    b = memory(case, cells, n, 3)
    limit = memory_limit() if limit is None else limit
    if b > limit:
        key = "tetrahedralize" if case.mesh.tetrahedralize is not None else "polyhedral"
        raise CaseError(f"mesh.{key}: level {level} (edge length {h:.3g}) would have about {cells:.3g} "
                        f"tetrahedra and need {_gb(b)}, more than the {_gb(limit, '')} allowed (--max-memory); use a "
                        "larger edge_length or fewer levels")
