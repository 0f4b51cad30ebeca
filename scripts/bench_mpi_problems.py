"""Distributed eigenproblems (on SLEPc) and the mixed u–p formulation (solver.method: petsc)
on 1 and 2 MPI ranks against the serial path, in one run: assembly and solve seconds, and
the agreement with the serial result (eigen: the largest difference of the eigenvalues;
mixed: the largest relative difference of the errors).

    python scripts/bench_mpi_problems.py [--levels L ...] [--ranks 1 2] [--n-eigen 25] [--cases NAME ...]

Cases: Laplace–Beltrami eigenvalues of Goldberg spheres (``sphere_hexagons``, vr; serial:
ARPACK shift-invert with a sparse LU), Dirichlet eigenvalues of the hexahedral ball
(``ball_hexes``, diamond), nearly incompressible elasticity (ν = 0.4999) with P2–P1 on
tetrahedra (serial: FGMRES with the block preconditioner, CHOLMOD or AMG on the displacement
block, as ``auto`` picks). Needs the mpi extra (slepc4py) and mpirun.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import yaml

import polyfem

CASES = {
    "sphere vr": {"problem": "eigen", "mesh": {"generate": "sphere_hexagons"},
                  "element": {"name": "vr", "virtual_vertex": "area"}, "mass": "lumped", "levels": [4, 5]},
    "ball diamond": {"problem": "eigen", "mesh": {"generate": "ball_hexes"}, "element": "diamond",
                     "boundary": {"dirichlet": "all"}, "levels": [3, 4]},
    "mixed p2 tets": {"problem": "elasticity", "formulation": "mixed", "mesh": {"generate": "tets"}, "element": "p2",
                      "material": {"E": 1, "nu": 0.4999}, "exact": ["sin(x)*y*z", "y*y*x", "cos(z)*x"],
                      "rhs_mode": "consistent", "levels": [3, 4]},
}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--levels", type=int, nargs="+", help="mesh levels (default: sphere 4 5, ball 3 4)")
    ap.add_argument("--ranks", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--n-eigen", type=int, default=25)
    ap.add_argument("--cases", nargs="+", choices=list(CASES), help="a subset of the cases")
    args = ap.parse_args()
    env = {**os.environ, "OMPI_ALLOW_RUN_AS_ROOT": "1", "OMPI_ALLOW_RUN_AS_ROOT_CONFIRM": "1",
           "OMPI_MCA_rmaps_base_oversubscribe": "1", "OMP_NUM_THREADS": "1"}
    print(f"{'case':>13} {'level':>5} {'DoFs':>8} {'path':>9} {'assembly s':>10} {'solve s':>8} {'agreement':>9}")
    for name, spec in CASES.items():
        if args.cases and name not in args.cases:
            continue
        base = {k: v for k, v in spec.items() if k != "levels"}
        for level in args.levels or spec["levels"]:
            case = {**base, "mesh": {**base["mesh"], "levels": 1, "start_level": level},
                    "output": {"format": "none", "png": False, "plot": False}}
            if base["problem"] == "eigen":
                case["n_eigen"] = args.n_eigen
            serial = polyfem.run(case, write=False).levels[0]
            print(f"{name:>13} {level:>5} {serial.n_dofs:>8} {'serial':>9} {serial.timings['assembly']:>10.2f} "
                  f"{serial.timings['solve']:>8.2f} {0.0:>9.1e}")
            for ranks in args.ranks:
                with tempfile.TemporaryDirectory() as d:
                    path = Path(d) / "case.yaml"
                    path.write_text(yaml.safe_dump({**case, "name": "bench", "solver": {"method": "petsc"}}))
                    p = subprocess.run(["mpirun", "-n", str(ranks), sys.executable, "-m", "polyfem", "run", str(path),
                                        "-q", "-o", str(Path(d) / "out")], capture_output=True, text=True, env=env)
                    if p.returncode:
                        sys.exit(p.stderr[-2000:])
                    lv = json.loads((Path(d) / "out" / "results.json").read_text())["levels"][0]
                if base["problem"] == "eigen":
                    diff = np.abs(np.array(lv["eigenvalues"]) - np.array(serial.eigenvalues)).max()
                else:
                    diff = max(abs(lv["errors"][k] / v - 1) for k, v in serial.errors.items() if v)
                print(f"{name:>13} {level:>5} {lv['n_dofs']:>8} {f'{ranks} rank' + 's' * (ranks > 1):>9} "
                      f"{lv['timings']['assembly']:>10.2f} {lv['timings']['solve']:>8.2f} {diff:>9.1e}")


if __name__ == "__main__":
    main()
