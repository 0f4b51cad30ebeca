"""The mixed u–p formulation on every 3D family with the default solver (``auto``): does it
solve, how, in how many iterations, how long and with how much memory.

    python scripts/bench_mixed_3d.py [--max-unknowns 200000] [--families hexes,voronoi_cube]

Problem: the unit cube clamped at x = 0 under the shear traction (0, 0, −0.1) on x = 1,
E = 1, ν = 0.3, 0.499, 0.4999, 0.5 (cell bubbles as by default); vr order 2 with the vr
order 1 pressure on polyhedra, P2–P1 on tetrahedra. Every (mesh, ν) runs in a fresh
process, so that its peak resident memory is its own. Printed (Markdown, docs/locking.md):
the unknowns, then per ν the method, the iterations, the solve seconds, the relative
residual reached and the peak memory; a failure prints its message.
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

FAMILIES = {  # family: (generator options, element)
    "voronoi_cube": ({}, {"name": "vr", "order": 2}),
    "hexes": ({}, {"name": "vr", "order": 2}),
    "hexes_jittered": ({"jitter": 0.2}, {"name": "vr", "order": 2}),
    "prisms": ({}, {"name": "vr", "order": 2}),
    "pyramids": ({}, {"name": "vr", "order": 2}),
    "truncated": ({}, {"name": "vr", "order": 2}),
    "truncated_octahedra": ({}, {"name": "vr", "order": 2}),
    "tets": ({}, "p2"),
}
NUS = (0.3, 0.499, 0.4999, 0.5)


def one(family: str, level: int, nu: float) -> dict:
    """Solve one case in this process: a JSON-able summary."""
    import polyfem
    from polyfem.mesh.generate import generate
    from polyfem.problems import BoundaryPart, Elasticity

    opts, element = FAMILIES[family]
    mesh = generate(family.replace("_jittered", ""), level, seed=1, **opts)
    el = polyfem.get_element(element if isinstance(element, str) else element["name"], mesh,
                             **({} if isinstance(element, str) else {k: v for k, v in element.items() if k != "name"}))
    prob = Elasticity(E=1.0, nu=nu, formulation="mixed", dirichlet=[BoundaryPart("x < 1e-9", [0, 0, 0])],
                      neumann=[BoundaryPart("x > 1 - 1e-9", [0, 0, -0.1])])
    t = time.perf_counter()
    try:
        s = prob.solve(mesh, el)
    except polyfem.SolverError as exc:
        return {"failed": str(exc), "seconds": time.perf_counter() - t}
    return {"unknowns": int(s.n_dofs), "method": s.solver, "iterations": s.info.get("iterations"),
            "residual": s.info.get("residual"), "solve": s.timings["solve"], "assembly": s.timings.get("assembly"),
            "tip": float(abs(s.u[:, 2]).max()), "peak_gib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20}


def estimate(family: str, level: int) -> int:
    """The unknowns of a level from the mesh alone (no element built)."""
    from polyfem.mesh.generate import generate

    opts, element = FAMILIES[family]
    m = generate(family.replace("_jittered", ""), level, seed=1, **opts)
    return 3 * (m.n_vertices + m.n_edges) + m.n_vertices


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--max-unknowns", type=int, default=200_000)
    ap.add_argument("--families", default=",".join(FAMILIES))
    ap.add_argument("--one", nargs=3, help=argparse.SUPPRESS)  # family level nu: the child process
    a = ap.parse_args()
    if a.one:
        print(json.dumps(one(a.one[0], int(a.one[1]), float(a.one[2]))))
        return
    print("| mesh | unknowns | " + " | ".join(f"ν = {nu}" for nu in NUS) + " |")
    print("| --- | ---: |" + " --- |" * len(NUS))
    for family in a.families.split(","):
        level = 0
        while estimate(family, level) <= a.max_unknowns:
            cells, n = [], None
            for nu in NUS:
                out = subprocess.run([sys.executable, __file__, "--one", family, str(level), str(nu)],
                                     capture_output=True, text=True)
                try:
                    r = json.loads(out.stdout.strip().splitlines()[-1])
                except (json.JSONDecodeError, IndexError):
                    r = {"failed": (out.stderr.strip().splitlines() or ["no output"])[-1]}
                if "failed" in r:
                    cells.append(f"**failed**: {r['failed'][:160]}")
                    continue
                n = r["unknowns"]
                cells.append(f"{r['method']}, {r['iterations'] if r['iterations'] is not None else '—'} its, "
                             f"{r['solve']:.1f} s, res {r['residual']:.0e}, {r['peak_gib']:.1f} GiB")
            print(f"| {family} {level} | {n or '?'} | " + " | ".join(cells) + " |", flush=True)
            level += 1


if __name__ == "__main__":
    main()
