"""Stiffness build time per method on the benchmark meshes, against the reference C++ code.

    python scripts/bench_operators.py [--repeat 3] [--shared ../shared]

Meshes: voronoi_5 (25 600 polygons, 48 454 vertices) and quad_5 of
../shared/data/polylaplace/surface_meshes/grid (or polyfem's own generators when absent).
The reference build times (ms, same machine class) are read from
../shared/reference/timings/. Prints, per method:
- cold: the median of --repeat first builds, each on a freshly read mesh (the mesh's
  connectivity — face groups, edges, the polygon sparsity pattern — is computed inside it);
- warm: the best of --repeat later builds with the operator caches dropped (the
  connectivity is kept, as in a study that assembles several operators on one mesh);
- the reference's build time and both ratios (target <= 1).
"""

from __future__ import annotations

import argparse
import csv
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402
import polyfem  # noqa: E402
from polyfem.mesh.cache import clear_cache  # noqa: E402
from polyfem.sparse import CLIQUE_PATTERNS  # noqa: E402
from polyfem.mesh.generate import hex_cube, quad_square, voronoi_square  # noqa: E402

METHODS = [  # (label, element, params, reference column)
    ("aw11", "aw11", {"lam": 1.0}, "Alexa"),
    ("degoes20", "degoes20", {"lam": 1.0}, "deGoes"),
    ("vr (area)", "vr", {}, "Polysimple"),
    ("vr (trace)", "vr", {"virtual_vertex": "trace"}, None),
    ("vr order 2", "vr", {"order": 2}, None),
    ("diamond", "diamond", {}, "Diamond"),
    ("harmonic", "harmonic", {}, None),
    ("p1 (triangulated)", None, {}, None),
]
HARMONIC_REFERENCE_S = {"quad_5": 226.0}  # stiffness of the reference code, seconds (reference/README.md)


def reference_ms(shared: Path, name: str) -> dict:
    p = shared / "reference" / "timings" / name
    if not p.is_file():
        return {}
    with open(p) as fh:
        return {r["Method"]: float(r["Build"]) for r in csv.DictReader(fh)}


def build_ms(load, el, params, repeat):
    """(cold, warm) ms: the median of ``repeat`` first builds, each on a freshly read mesh
    (one sample is at the mercy of this machine's ±30 % noise), then the best of ``repeat``
    later builds on the last mesh."""
    colds = []
    for _ in range(repeat):
        mesh = load()
        t = time.perf_counter()
        polyfem.stiffness(mesh, el, **params)
        colds.append(time.perf_counter() - t)
    cold = float(np.median(colds))
    best = float("inf")
    for _ in range(repeat):
        clear_cache(mesh, keep=lambda key: key == CLIQUE_PATTERNS)
        t = time.perf_counter()
        polyfem.stiffness(mesh, el, **params)
        best = min(best, time.perf_counter() - t)
    return cold * 1e3, best * 1e3


def row(name, label, cold, warm, r):
    ratio = (lambda ms: f"{ms / r:6.2f}") if r else (lambda ms: "     -")
    rs = f"{r:9.1f}" if r else f"{'-':>9}"
    print(f"{name:<18} {label:<12} {cold:9.1f} {warm:9.1f} {rs} {ratio(cold)} {ratio(warm)}", flush=True)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--shared", type=Path, default=ROOT.parent / "shared")
    ap.add_argument("--quadratic-cube", type=int, default=0, metavar="CELLS",
                    help="also time vr order 2 (and vr) on a generated Voronoi cube of CELLS cells, e.g. 10000")
    a = ap.parse_args()
    grid = a.shared / "data" / "polylaplace" / "surface_meshes" / "grid"
    meshes = []
    for name, path, timing, fallback in (("voronoi_5", grid / "clean" / "voronoi_5.obj", "noharm_timings_2DVoronoi.csv",
                                          lambda: voronoi_square(25600, seed=0)),
                                         ("quad_5", grid / "quad_5.obj", "noharm_timings_2DQuad.csv", lambda: quad_square(160))):
        load = (lambda p=path: polyfem.read_mesh(p)) if path.is_file() else fallback
        meshes.append((name, load, reference_ms(a.shared, timing)))
    print(f"{'mesh':<18} {'method':<12} {'cold ms':>9} {'warm ms':>9} {'ref ms':>9} {'cold×':>6} {'warm×':>6}")
    for name, load, ref in meshes:
        for label, el, params, col in METHODS:
            if el is None:
                continue
            cold, warm = build_ms(load, el, params, 1 if el == "harmonic" else a.repeat)
            r = ref.get(col) if col else (HARMONIC_REFERENCE_S.get(name, None) and HARMONIC_REFERENCE_S[name] * 1e3 if el == "harmonic" else None)
            row(name, label, cold, warm, r)
    cubes = a.shared / "data" / "polylaplace" / "volume_meshes" / "cubes"
    for name, timing, fallback in (("cube_hexahedron_4", "noharm_timings_3DHexahedra.csv", lambda: hex_cube(16)),
                                   ("cube_voronoi_4", "noharm_timings_3DVoronoi.csv", None)):
        path = cubes / f"{name}.ovm"
        if not path.is_file() and fallback is None:
            continue
        load = (lambda p=path: polyfem.read_mesh(p)) if path.is_file() else fallback
        ref = reference_ms(a.shared, timing)
        for label, el, col in (("vr", "vr", "Polysimple"), ("diamond", "diamond", "Diamond")):
            cold, warm = build_ms(load, el, {}, a.repeat)
            row(name, label, cold, warm, ref.get(col))
    if a.quadratic_cube:
        from polyfem.mesh.generate import voronoi_cube

        cube = voronoi_cube(a.quadratic_cube, seed=1)
        for label, params in (("vr", {}), ("vr order 2", {"order": 2})):
            cold, warm = build_ms(lambda: cube, "vr", params, 1)
            row(f"voronoi_cube {a.quadratic_cube}", label, cold, warm, None)
    print("× = polyfem / reference build time (target <= 1.0; harmonic target <= 0.02, i.e. 50x faster)")


if __name__ == "__main__":
    main()
