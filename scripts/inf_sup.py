"""The discrete inf-sup constant β_h of the mixed formulation's displacement–pressure pairs
on every mesh family under refinement (the unit square / cube, displacement clamped on the
whole boundary, pressures of zero mean; :func:`polyfem.mixed.inf_sup_constant`), with and
without the cell bubbles of the displacement (the mixed formulation's default on volume
meshes), and of the unstable equal-order P1–P1 pair for contrast.

    python scripts/inf_sup.py [--levels 3] [--max-pressure-dofs 3000] [--families hexes,voronoi_cube]

Prints a Markdown table (docs/locking.md): one row per family and pair, one column per level
(pressure DoFs in brackets). A stable pair keeps β_h bounded away from zero as h → 0. The
families whose level 2 is beyond the dense Schur complement (Voronoi polyhedra, truncated
octahedra) get a second table over intermediate sizes (``SIZES``), three of them within
reach.
"""

from __future__ import annotations

import argparse
import sys

import polyfem
from polyfem import mixed
from polyfem.errors import MeshError
from polyfem.mesh.generate import generate

VR2 = ("vr", {"order": 2})
# (family, displacement element, pressure (None: the pair's), bubbles, label)
ROWS = [
    ("triangles", ("p2", {}), None, False, "P2–P1 (Taylor–Hood)"),
    ("triangles", ("p1", {}), "p1", False, "P1–P1 (unstable)"),
    ("irregular_triangles", ("p2", {}), None, False, "P2–P1"),
    ("quads", VR2, None, False, "vr 2 – vr 1"),
    ("quads", VR2, None, True, "vr 2 + bubbles – vr 1"),
    ("voronoi", VR2, None, False, "vr 2 – vr 1"),
    ("concave", VR2, None, False, "vr 2 – vr 1"),
    ("tets", ("p2", {}), None, False, "P2–P1 (Taylor–Hood)"),
    ("ball_tets", ("p2", {}), None, False, "P2–P1 (Taylor–Hood)"),
]
for _fam in ("hexes", "ball_hexes", "pyramids", "prisms", "mixed", "truncated", "truncated_octahedra", "voronoi_cube"):
    ROWS += [(_fam, VR2, None, False, "vr 2 – vr 1"), (_fam, VR2, None, True, "vr 2 + bubbles – vr 1")]


# families whose levels grow past the dense limit: level-0 sizes in between (option, values)
SIZES = {"truncated_octahedra": ("n", (2, 3, 4, 5)), "voronoi_cube": ("cells", (12, 50, 150, 400))}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--levels", type=int, default=3)
    ap.add_argument("--max-pressure-dofs", type=int, default=3000)
    ap.add_argument("--families", default="", help="only these families (comma-separated)")
    args = ap.parse_args()
    only = set(filter(None, args.families.split(",")))
    print("| family | pair | " + " | ".join(f"level {lv}" for lv in range(args.levels)) + " |")
    print("| --- | --- |" + " ---: |" * args.levels)
    for fam, (name, params), pressure, bubbles, label in ROWS:
        if only and fam not in only:
            continue
        cells = []
        for lv in range(args.levels):
            try:
                m = generate(fam, lv)
            except MeshError as exc:  # a family that does not reach this level
                cells.append("—")
                print(f"{fam} level {lv}: {exc}", file=sys.stderr)
                continue
            cells.append(_beta(m, name, params, pressure, bubbles, args.max_pressure_dofs, ""))
        print(f"| {fam} | {label} | " + " | ".join(cells) + " |", flush=True)
    sized = [r for r in ROWS if r[0] in SIZES and (not only or r[0] in only)]
    if sized:
        print("\n| family | pair | " + " | ".join(f"size {i}" for i in range(4)) + " |")
        print("| --- | --- |" + " ---: |" * 4)
    for fam, (name, params), pressure, bubbles, label in sized:
        key, values = SIZES[fam]
        cells = []
        for v in values:
            m = generate(fam, 0, seed=1, **{key: v})
            cells.append(_beta(m, name, params, pressure, bubbles, args.max_pressure_dofs, f"{key} {v}: "))
        print(f"| {fam} | {label} | " + " | ".join(cells) + " |", flush=True)


def _beta(m, name, params, pressure, bubbles, max_dofs, label) -> str:
    """One table cell: β_h and the pressure DoFs, or "—" beyond ``max_dofs``."""
    if m.n_vertices > max_dofs:  # the pressure DoFs are the vertices
        return "—"
    el = polyfem.get_element(name, m, **params)
    beta = mixed.inf_sup_constant(m, el, pressure, max_pressure_dofs=max_dofs, bubbles=bubbles)
    return f"{beta:.4f} ({label}{m.n_vertices})"


if __name__ == "__main__":
    main()
