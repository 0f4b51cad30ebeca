"""Reproduce the course's reference tables and write "polyfem vs reference" (CSV, Markdown, plots).

    python scripts/reproduce_course.py [--levels 5] [--tables franke2d_voronoi.csv ...]
                                       [--methods vr diamond ...] [--shared ../shared] [--out out/reproduce]
                                       [--conditions] [--own] [--quadratic]

Protocol and reference numbers: ../shared/reference/README.md.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from polyfem.benchmarks.course import (  # noqa: E402
    TABLES, condition_numbers, own_family_rates, own_rates_markdown, own_volume_rates, quadratic_family_rates,
    quadratic_rows, reproduce, write_report)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--levels", type=int, default=5, help="largest mesh level (default 5)")
    ap.add_argument("--tables", nargs="*", default=list(TABLES), choices=list(TABLES))
    ap.add_argument("--methods", nargs="*", help="element names to run (default: all)")
    ap.add_argument("--shared", type=Path, default=ROOT.parent / "shared")
    ap.add_argument("--out", type=Path, default=ROOT / "out" / "reproduce")
    ap.add_argument("--conditions", action="store_true", help="also condition numbers on the Voronoi family")
    ap.add_argument("--own", action="store_true", help="also rates on polyfem's own generated families")
    ap.add_argument("--quadratic", action="store_true", help="also vr order 2 against the authors' code (Voronoi family) "
                                                             "and its rates on the grid families")
    a = ap.parse_args()
    if not (a.shared / "reference").is_dir():
        sys.exit(f"no reference data at {a.shared / 'reference'} (pass --shared)")

    def show(r):
        flag = "ok " if r.ok else "OFF"
        print(f"{flag} {r.table:34s} {Path(r.mesh).name:16s} {r.method:18s} ref {r.reference:.5e} "
              f"polyfem {r.ours:.5e} {r.rel:+.3%} ({r.seconds:.2f} s)", flush=True)

    rows = reproduce(a.shared, a.tables, a.levels, a.methods, progress=show)
    if a.quadratic:
        rows += quadratic_rows(a.shared, a.levels, progress=show)
    conds = None
    if a.conditions:
        import polyfem

        conds = {}
        for lv in range(1, min(a.levels, 4) + 1):
            mesh = polyfem.read_mesh(a.shared / f"data/polylaplace/surface_meshes/grid/clean/voronoi_{lv}.obj")
            for el, kw in (("aw11", {"lam": 1.0}), ("degoes20", {"lam": 1.0}), ("vr", {}), ("vr", {"order": 2}),
                           ("diamond", {}), ("harmonic", {})):
                conds[(f"voronoi_{lv}", f"{el} {kw}")] = condition_numbers(mesh, el, **kw)
                print("cond", lv, el, conds[(f"voronoi_{lv}", f"{el} {kw}")], flush=True)
    files = write_report(rows, a.out, conds)
    if a.own:
        own = own_family_rates(a.shared, levels=min(a.levels, 4))
        md = a.out / "polyfem_vs_reference.md"
        md.write_text(md.read_text() + "\n" + own_rates_markdown(own))
        own3 = own_volume_rates(a.shared, levels=3)
        md.write_text(md.read_text() + "\n" + own_rates_markdown(own3, "3D Franke, unit cube"))
        for r in own + own3:
            print("own", r["family"], r["method"], [f"{x:.2f}" for x in r["rates"]], "reference", [f"{x:.2f}" for x in r["reference_rates"]])
    if a.quadratic:
        quad = quadratic_family_rates(a.shared, levels=min(a.levels, 4))
        md = a.out / "polyfem_vs_reference.md"
        md.write_text(md.read_text() + "\n" + own_rates_markdown(quad, "vr order 2, Franke, grid families"))
        for r in quad:
            print("quadratic", r["family"], [f"{x:.2f}" for x in r["rates"]])
    print(f"\n{sum(r.ok for r in rows)} of {len(rows)} within tolerance; wrote {len(files)} files to {a.out}")


if __name__ == "__main__":
    main()
