"""The pictures of docs/geometry.md, made through the case runner (what `polyfem run`
writes) on the real models of ../shared/data/models:

- Spot's manifold harmonics (eigen problem, cotan, six modes side by side);
- the bunny edited as-rigid-as-possible (its ears pulled forward), before and after;
- a geodesic cap of Spot's head and the bunny with its holes filled, each mapped onto the
  unit disk by Floater's mean value weights (checkerboard of (u, v); fold-overs printed).

    python scripts/geometry_pictures.py [--shared ../shared] [--out docs]
"""

from __future__ import annotations

import argparse
import shutil
import tempfile
import warnings
from pathlib import Path

import numpy as np

import polyfem


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--shared", type=Path, default=Path(__file__).resolve().parents[1].parent / "shared")
    ap.add_argument("--out", type=Path, default=Path(__file__).resolve().parents[1] / "docs")
    a = ap.parse_args()
    models = a.shared / "data" / "models"
    spot, bunny = models / "spot_triangulated.obj", models / "stanford-bunny.obj"
    if not spot.is_file() or not bunny.is_file():
        raise SystemExit(f"the models are not in {models}")
    warnings.simplefilter("ignore")  # the bunny's unused vertices, Spot's texture seams
    head = int(np.argmax(polyfem.read_mesh(spot).points @ np.array([0.0, 0.4, 1.0])))  # the tip of the muzzle
    side = {"view": [1.0, 0.3, 1.2], "up": [0, 1, 0]}  # both models have y up
    cases = {
        "geometry_spot_harmonics": {
            "problem": "eigen", "mesh": {"file": str(spot)}, "element": "p1", "n_eigen": 7, "mass": "lumped",
            "output": {"plot": False, **side}},
        "geometry_bunny_editing": {
            "problem": "editing", "mesh": {"file": str(bunny)}, "element": "cotan",
            "geometry": {"anchors": "y < 0.1", "handles": "y > 0.165", "move": [0, 0, 0.03], "rotations": "arap"},
            "output": {"plot": False, "view": [1.0, 0.2, 0.3], "up": [0, 1, 0]}},
        "geometry_spot_cap": {
            "problem": "parameterization", "mesh": {"file": str(spot)}, "element": "mean_value",
            "geometry": {"patch": {"source": head, "radius": 0.55}}, "output": {"plot": False}},
        "geometry_bunny_disk": {
            "problem": "parameterization", "mesh": {"file": str(bunny)}, "element": "mean_value",
            "geometry": {"fill_holes": True}, "output": {"plot": False, **side}},
    }
    a.out.mkdir(parents=True, exist_ok=True)
    for name, case in cases.items():
        with tempfile.TemporaryDirectory() as tmp:
            r = polyfem.run({"name": name, **case}, outdir=Path(tmp))
            lv = r.levels[-1]
            shutil.copy(Path(tmp) / f"{name}_solution.png", a.out / f"{name}.png")
        extra = f", fold-overs {int(lv.probes['fold_overs'])}" if "fold_overs" in lv.probes else ""
        print(f"{name}: {lv.mesh.n_vertices} vertices, {lv.mesh.n_faces} faces{extra} -> {a.out / (name + '.png')}")


if __name__ == "__main__":
    main()
