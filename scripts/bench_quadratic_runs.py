"""Whole Franke runs with quadratic virtual refinement on the course's cubes, side by side
with the authors' FrankeTest3D (Bunge et al. 2022, github.com/mkazhdan/VariationalPolyShapeFunctions).

    python scripts/bench_quadratic_runs.py [--reference-bin PATH/FrankeTest3D] [--rounds 3]
                                           [--meshes cube_hexahedron_4 cube_voronoi_4]

A run is the whole job of the reference's driver: read the OVM mesh, build the operators,
the load M · (−Δf) and the Dirichlet values, solve by sparse Cholesky, compute the nodal
RMSE. polyfem runs it in a fresh Python process (``vr`` with ``order: 2``, the protocol of
../shared/reference/README.md, "Quadratic virtual refinement"); printed per mesh:
- polyfem: the best of --rounds of read → errors inside the process, and of the process's
  wall time (which adds the interpreter and the imports of numpy, scipy and sympy);
- reference: the best of --rounds of the executable's wall time (rounds alternate with
  polyfem's), and the ratios reference / polyfem (the target is >= 10 on the run).
Without --reference-bin only polyfem is timed. The reference's driver uses its own Franke
function (with a typo in two exponents, see the reference README), so its RMSE differs.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

CHILD = """
import json, sys, time
t0 = time.perf_counter()
import polyfem
from polyfem.benchmarks.course import FRANKE_3D
from polyfem.problems import Poisson
t1 = time.perf_counter()
mesh = polyfem.read_mesh(sys.argv[1])
sol = Poisson(exact=FRANKE_3D, rhs_mode="lumped").solve(mesh, polyfem.get_element("vr", order=2))
t2 = time.perf_counter()
print(json.dumps({"imports": t1 - t0, "run": t2 - t1, "n": sol.n_dofs, "rmse": sol.errors["rmse"], **sol.timings}))
"""


def polyfem_run(path: Path) -> dict:
    t = time.perf_counter()
    out = subprocess.run([sys.executable, "-c", CHILD, str(path)], capture_output=True, text=True, check=True,
                         cwd=ROOT)
    r = json.loads(out.stdout.strip().splitlines()[-1])
    r["process"] = time.perf_counter() - t
    return r


def reference_run(binary: Path, path: Path) -> dict:
    t = time.perf_counter()
    out = subprocess.run([str(binary), "--in", str(path)], capture_output=True, text=True)
    sec = time.perf_counter() - t
    if out.returncode != 0:
        raise SystemExit(f"{binary} failed on {path}: {out.stderr.strip()[-300:]}")
    nums = re.findall(r"[Rr][Mm][Ss]\S*\s*[:=]?\s*([0-9.eE+-]+)", out.stdout)
    return {"process": sec, "rmse": float(nums[-1]) if nums else float("nan")}


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--reference-bin", type=Path, help="the authors' FrankeTest3D executable")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--shared", type=Path, default=ROOT.parent / "shared")
    ap.add_argument("--meshes", nargs="*", default=["cube_hexahedron_4", "cube_voronoi_4"])
    a = ap.parse_args()
    if a.reference_bin and not (a.reference_bin.is_file() and os.access(a.reference_bin, os.X_OK)):
        raise SystemExit(f"--reference-bin {a.reference_bin}: not an executable file (build FrankeTest3D from "
                         "github.com/mkazhdan/VariationalPolyShapeFunctions)")
    cubes = a.shared / "data" / "polylaplace" / "volume_meshes" / "cubes"
    print(f"{'mesh':<18} {'DoFs':>7} {'run s':>7} {'process s':>9} {'assembly':>8} {'solve':>6} "
          f"{'ref s':>7} {'ref/run':>7} {'ref/proc':>8}  rmse (polyfem, reference)")
    for name in a.meshes:
        path = cubes / f"{name}.ovm"
        if not path.is_file():
            print(f"{name:<18} (not in {cubes})")
            continue
        ours, ref = [], []
        for _ in range(a.rounds):
            ours.append(polyfem_run(path))
            if a.reference_bin:
                ref.append(reference_run(a.reference_bin, path))
        best = min(ours, key=lambda r: r["run"])
        proc = min(r["process"] for r in ours)
        line = (f"{name:<18} {best['n']:>7} {best['run']:>7.2f} {proc:>9.2f} {best['assembly']:>8.2f} "
                f"{best['solve']:>6.2f}")
        if ref:
            rs = min(r["process"] for r in ref)
            line += f" {rs:>7.2f} {rs / best['run']:>7.1f} {rs / proc:>8.1f}  {best['rmse']:.4e}, {ref[0]['rmse']:.4e}"
        else:
            line += f" {'-':>7} {'-':>7} {'-':>8}  {best['rmse']:.4e}"
        print(line, flush=True)


if __name__ == "__main__":
    main()
