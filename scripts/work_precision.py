"""Work-precision: nodal RMSE against the time of assembly + solve, for p1, vr (order 1),
vr order 2 and diamond, on Voronoi polygons (2D) and Voronoi polyhedra (3D).

    python scripts/work_precision.py [--levels2d 4] [--levels3d 3] [--out docs/work_precision.png]

2D: polyfem's ``voronoi`` family (256 · 4^l cells) for the polygon methods, ``irregular_triangles``
of about as many vertices for p1. 3D: ``voronoi_cube`` (27 · 8^l cells), ``tets`` for p1.
Solution ``sin(2x) exp(y) (+ cos(z))`` with Dirichlet data everywhere; each method with its
own right-hand side mass (row-lumped for the linear ones, consistent for order 2). Prints
one row per (method, level) and writes the log-log plot.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import polyfem  # noqa: E402
from polyfem.mesh.generate import generate  # noqa: E402
from polyfem.problems import Poisson  # noqa: E402

METHODS = [("p1", "p1", {}), ("vr", "vr", {}), ("vr order 2", "vr", {"order": 2}), ("diamond", "diamond", {})]


def meshes(dim: int, levels: int, method: str):
    if dim == 2:
        if method == "p1":
            return [generate("irregular_triangles", lv, n=11, seed=1) for lv in range(levels)]
        return [generate("voronoi", lv, cells=256, seed=1) for lv in range(levels)]
    if method == "p1":
        return [generate("tets", lv, n=3, seed=1) for lv in range(levels)]
    return [generate("voronoi_cube", lv, cells=27, seed=1) for lv in range(levels)]


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--levels2d", type=int, default=4)
    ap.add_argument("--levels3d", type=int, default=3)
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "work_precision.png")
    a = ap.parse_args()
    # first-call costs out of the figures (imports, compiled expressions)
    for el, params in (("p1", {}), ("vr", {}), ("vr", {"order": 2}), ("diamond", {})):
        Poisson(exact="sin(2*x)*exp(y)").solve(generate("triangles" if el == "p1" else "quads", 0), polyfem.get_element(el, **params))
        Poisson(exact="sin(2*x)*exp(y) + cos(z)").solve(generate("tets" if el == "p1" else "hexes", 0),
                                                       polyfem.get_element(el, **params))
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.2), dpi=110)
    print(f"{'dim':>3} {'method':<11} {'level':>5} {'DoFs':>8} {'rmse':>10} {'seconds':>8}")
    for ax, dim, levels, exact in ((axes[0], 2, a.levels2d, "sin(2*x)*exp(y)"),
                                   (axes[1], 3, a.levels3d, "sin(2*x)*exp(y) + cos(z)")):
        for label, el, params in METHODS:
            errs, secs = [], []
            for lv, mesh in enumerate(meshes(dim, levels, el)):
                sol = Poisson(exact=exact).solve(mesh, polyfem.get_element(el, **params))
                t = sol.timings["assembly"] + sol.timings["solve"]
                errs.append(sol.errors["rmse"])
                secs.append(t)
                print(f"{dim:>3} {label:<11} {lv:>5} {sol.n_dofs:>8} {sol.errors['rmse']:>10.3e} {t:>8.3f}", flush=True)
            ax.loglog(secs, errs, "o-", label=label)
        ax.set_xlabel("assembly + solve (s)")
        ax.set_ylabel("nodal RMSE")
        ax.set_title("Voronoi polygons (2D)" if dim == 2 else "Voronoi polyhedra (3D)")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(a.out)
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
