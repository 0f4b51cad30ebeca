"""Quadratic virtual refinement (vr order 2) on polyhedra with non-planar faces: the
convergence of the default (a DoF at the point of every non-planar face) against the
authors' space (``face_dofs: never``, vertex and edge DoFs only) in one run.

    python scripts/bench_warped.py [--levels 4] [--families hexes,prisms]

Problem: −Δu = f on the unit cube, u = exp(x) sin(y + z), Dirichlet data on the whole
boundary, the default solver. Meshes: jittered hexahedra, prisms and pyramids (every
interior vertex moved by up to 0.2 h per coordinate, seed 2), the jittered truncated
family (whose faces stay planar: a control), and clipped Voronoi polyhedra perturbed by 0.2
of each vertex's shortest edge. Every (family, variant) runs in a fresh process, so that
its peak resident memory is its own. Printed (Markdown, docs/reproduction.md): per level
the DoFs, the nodal RMSE and the H1 error with their rates, the assembly and solve
seconds, and the peak memory.
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

FAMILIES = {
    "hexes": {"n": 3, "jitter": 0.2}, "prisms": {"n": 3, "jitter": 0.2}, "pyramids": {"n": 3, "jitter": 0.2},
    "truncated": {"n": 2, "jitter": 0.2}, "voronoi_cube": {"n": 3, "perturb": 0.2},
}
LEVELS = {"voronoi_cube": 3}  # its level 3 has 330 000 DoFs


def one(family: str, face_dofs: str, levels: int) -> dict:
    import polyfem

    case = {"problem": "poisson", "element": {"name": "vr", "order": 2, "face_dofs": face_dofs},
            "exact": "exp(x)*sin(y + z)", "mesh": {"generate": family, "levels": levels, "seed": 2, **FAMILIES[family]}}
    r = polyfem.run(case, write=False)
    rows = []
    for lv in r.levels:
        rows.append({"dofs": lv.n_dofs, "rmse": lv.errors["rmse"], "h1": lv.errors["h1"], "h": lv.h,
                     "assembly": lv.timings.get("assembly", 0.0), "solve": lv.timings.get("solve", 0.0)})
    return {"rows": rows, "rates_rmse": list(r.rates("rmse")), "rates_h1": list(r.rates("h1")),
            "peak_gib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--levels", type=int, default=4)
    ap.add_argument("--families", default=",".join(FAMILIES))
    ap.add_argument("--one", nargs=3, help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.one:
        print(json.dumps(one(a.one[0], a.one[1], int(a.one[2]))))
        return
    print("| mesh | face DoFs | level | DoFs | RMSE | rate | H1 | rate | assembly s | solve s | peak GiB |")
    print("| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |")
    for fam in a.families.split(","):
        for fd in ("auto", "never"):
            levels = min(a.levels, LEVELS.get(fam, a.levels))
            out = subprocess.run([sys.executable, __file__, "--one", fam, fd, str(levels)], capture_output=True, text=True)
            try:
                r = json.loads(out.stdout.strip().splitlines()[-1])
            except (json.JSONDecodeError, IndexError):
                print(f"| {fam} | {fd} | failed: {(out.stderr.strip().splitlines() or ['?'])[-1][:200]} |")
                continue
            for lv, row in enumerate(r["rows"]):
                rr, rh = r["rates_rmse"][lv], r["rates_h1"][lv]
                peak = f"{r['peak_gib']:.1f}" if lv == len(r["rows"]) - 1 else ""
                print(f"| {fam} | {fd} | {lv} | {row['dofs']} | {row['rmse']:.3e} | {_rate(rr)} | {row['h1']:.3e} | "
                      f"{_rate(rh)} | {row['assembly']:.2f} | {row['solve']:.2f} | {peak} |", flush=True)


def _rate(x) -> str:
    return "" if x is None or x != x else f"{x:.2f}"

if __name__ == "__main__":
    main()
