"""The property table of every Laplace–Beltrami discretization, measured
(polyfem.geometry.operator_properties and convergence_rate), not typed.

    python scripts/geometry_properties.py [--shared ../shared] [--markdown]

Meshes: a Delaunay patch (the `triangles` family), a jittered patch with obtuse triangles
(the same, interior vertices moved by 15 % of h), Spot as triangles, quads and its
non-planar polygonal control mesh, and the scanned Stanford bunny (../shared/data/models,
skipped when absent). Columns: SYM LOC LIN POS PSD per mesh (● holds, ○ fails, · does not
apply: LIN on curved surfaces, PSD for operators without a weak form) and CON, the rate of
a Dirichlet problem on the jittered patches (levels 2–5). Elements that cannot run on a
mesh (p1 on polygons) are marked "n/a".
"""

from __future__ import annotations

import argparse
import warnings
from pathlib import Path

import polyfem
from polyfem.errors import PolyfemError
from polyfem.geometry import PROPERTY_KEYS, convergence_rate, operator_properties
from polyfem.mesh.generate import generate, perturb

OPERATORS = ["mean_value", "uniform", "graph", "cotan", "idt", "tufted", "belkin", "vr", "diamond", "harmonic",
             "aw11", "degoes20"]


def mark(v) -> str:
    return "·" if v is None else ("●" if v else "○")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--shared", type=Path, default=Path(__file__).resolve().parents[1].parent / "shared")
    ap.add_argument("--markdown", action="store_true")
    a = ap.parse_args()
    warnings.simplefilter("ignore")
    meshes = {"delaunay": generate("triangles", 3), "jittered": perturb(generate("triangles", 3), 0.15, seed=1)}
    models = a.shared / "data" / "models"
    for name, f in [("spot_tri", "spot_triangulated.obj"), ("spot_quad", "spot_quadrangulated.obj"),
                    ("spot_poly", "spot_control_mesh.obj"), ("bunny", "stanford-bunny.obj")]:
        if (models / f).is_file():
            meshes[name] = polyfem.read_mesh(models / f)
    cons = [perturb(generate("triangles", lv), 0.15, seed=1) for lv in range(2, 6)]
    head = ["operator"] + [f"{m} {''.join(k[0] for k in PROPERTY_KEYS)}" for m in meshes] + ["CON"]
    rows = []
    for op in OPERATORS:
        row = [op]
        for m in meshes.values():
            try:
                p = operator_properties(m, op)
                row.append("".join(mark(p[k]) for k in PROPERTY_KEYS))
            except PolyfemError:
                row.append("n/a")
        try:
            row.append(f"{convergence_rate(cons, op):.2f}")
        except PolyfemError:
            row.append("n/a")
        rows.append(row)
        print(" | ".join(row) if a.markdown else "  ".join(f"{c:>14}" for c in row), flush=True)
    if a.markdown:
        print("| " + " | ".join(head) + " |\n|" + " --- |" * len(head))
        for r in rows:
            print("| " + " | ".join(r) + " |")


if __name__ == "__main__":
    main()
