"""Saddle-point solvers of the mixed u–p formulation, side by side in one run: SuperLU on
the whole system against FGMRES with the block-triangular preconditioner (CHOLMOD or AMG /
p-multigrid on the displacement block), vr order 2 with the pressure of vr order 1.

    python scripts/bench_saddle.py [--tol 1e-10] [--superlu-max 60000]

Problem: the unit square or cube clamped at x = 0 under the shear traction (0, 0.1[, 0]) at
x = 1, E = 1; the cell bubbles are the formulation's default (on volume meshes). Printed
per mesh: the unknowns, then per solver the solve seconds at ν = 0.3 and the FGMRES
iterations at ν = 0.3 / 0.5 (Markdown, docs/locking.md). SuperLU is skipped above
--superlu-max unknowns; CHOLMOD when scikit-sparse is missing.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import polyfem  # noqa: E402
from polyfem.mesh.generate import generate  # noqa: E402
from polyfem.problems import BoundaryPart, Elasticity  # noqa: E402
from polyfem.solvers import cholmod_available  # noqa: E402

MESHES = [("Voronoi polygons, level 3", "voronoi", 3), ("Voronoi polygons, level 4", "voronoi", 4),
          ("hexahedra 16³", "hexes", 3), ("Voronoi polyhedra, level 1", "voronoi_cube", 1)]


def _problem(dim: int, nu: float) -> Elasticity:
    shear = [0, 0.1] + [0] * (dim - 2)
    return Elasticity(E=1.0, nu=nu, formulation="mixed", dirichlet=[BoundaryPart("x < 1e-9", [0] * dim)],
                      neumann=[BoundaryPart("x > 1 - 1e-9", shear)])


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--tol", type=float, default=1e-10)
    ap.add_argument("--superlu-max", type=int, default=60000)
    a = ap.parse_args()
    solvers = ["superlu"] + (["cholmod"] if cholmod_available() else []) + ["amg"]
    print("| mesh | unknowns | " + " | ".join("SuperLU" if s == "superlu" else f"FGMRES + {s.upper()}"
                                             for s in solvers) + " |")
    print("| --- | ---: |" + " ---: |" * len(solvers))
    for label, fam, level in MESHES:
        mesh = generate(fam, level)
        el = polyfem.get_element("vr", mesh, order=2)
        cells = []
        n = el.layout(mesh).n_dofs * mesh.dim + mesh.n_vertices  # displacement and pressure unknowns
        for s in solvers:
            if s == "superlu" and n > a.superlu_max:
                cells.append("—")
                continue
            out = {nu: _problem(mesh.dim, nu).solve(mesh, el, solver=s, tol=a.tol) for nu in (0.3, 0.5)}
            if s == "superlu":
                cells.append(f"{out[0.3].timings['solve']:.1f} s")
            else:
                cells.append(f"{out[0.3].timings['solve']:.1f} s ({out[0.3].info['iterations']} / "
                             f"{out[0.5].info['iterations']})")
        print(f"| {label} | {n} | " + " | ".join(cells) + " |", flush=True)


if __name__ == "__main__":
    main()
