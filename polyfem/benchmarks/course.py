"""Reproduction of the course's reference tables (``../shared/reference``): the harness of
``scripts/reproduce_course.py`` and of the course tests; nothing in the package imports it.

Runs every method variant of a reference CSV on the same meshes with the same protocol
(see ``shared/reference/README.md``) and compares: 2D Franke Poisson (nodal RMSE), unit
sphere eigenvalues (eig_rmse), the spherical-harmonic test, 3D Franke Poisson on the
cube families and the Dirichlet eigenvalues of the unit ball. Also reports condition
numbers of K on the interior vertices and of the pencil (K, M).
"""

from __future__ import annotations

import csv
import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import scipy.sparse.linalg as spla

import polyfem
from polyfem.errors import PolyfemError
from polyfem.mesh.generate import generate
from polyfem.problems import Poisson
from polyfem.problems.eigen import Eigen, spherical_harmonic_error

FRANKE_3D = ("3/4*exp(-((9*x-2)^2 + (9*y-2)^2 + (9*z-2)^2)/4) + 3/4*exp(-(9*x+1)^2/49 - (9*y+1)/10 - (9*z+1)/10)"
             " + 1/2*exp(-((9*x-7)^2 + (9*y-3)^2 + (9*z-5)^2)/4) - 1/5*exp(-(9*x-4)^2 - (9*y-7)^2 - (9*z-5)^2)")
FRANKE_2D = ("3/4*exp(-((9*x-2)^2 + (9*y-2)^2)/4) + 3/4*exp(-(9*x+1)^2/49 - (9*y+1)/10)"
             " + 1/2*exp(-((9*x-7)^2 + (9*y-3)^2)/4) - 1/5*exp(-(9*x-4)^2 - (9*y-7)^2)")

# reference CSV -> (test kind, tolerance)
TABLES = {
    "franke2d_voronoi.csv": ("franke", 0.01),
    "franke2d_other.csv": ("franke", 0.01),
    "franke2d_voronoi_harmonic.csv": ("franke", 0.03),
    "franke2d_voronoi_harmonic_l4.csv": ("franke", 0.03),
    "eigsphere.csv": ("eigen", 0.02),
    "eigsphere2.csv": ("eigen", 0.02),
    "shsphere.csv": ("sh", 0.02),
    "franke3d.csv": ("franke3d", 0.01),
    "eig3d.csv": ("eigen3d", 0.02),
    "franke3d_harm.csv": ("franke3d", 0.03),
}
_POINTS = {"SqAreaMin": "area", "TraceMin": "trace", "Centroid": "centroid"}
# the polyLaplace code's polygon harmonic basis: 20 sources and 80 samples per edge, sources
# 1e-3 outside (polygon radius 1), one six-point rule per triangle of the area-point fan.
# Its coarse quadrature is part of the published errors (the converged basis of our default
# parameters is 4-10 % below them at levels 3-4), so the 2D tables run with these settings.
HARMONIC_2D_REFERENCE = {"kernels": 20, "probes": 80, "offset": 1e-3, "quadrature": "area_fan", "consistent": False}


def method_element(method: str, kind: str = "franke"):
    """(element name, parameters) of a reference method name in a table of ``kind`` (see
    TABLES), or None if not covered."""
    if method.startswith("AW11_l="):
        return "aw11", {"lam": float(method[7:])}
    if method.startswith("dGBD20_l="):
        return "degoes20", {"lam": float(method[9:])}
    if method.startswith("BHKB20_") and method[7:] in _POINTS:
        return "vr", {"virtual_vertex": _POINTS[method[7:]]}
    if method.startswith("BBA21_") and method[6:] in _POINTS:
        return "diamond", {"virtual_vertex": _POINTS[method[6:]]}
    if method == "MKB08_Harmonic":
        return "harmonic", (dict(HARMONIC_2D_REFERENCE) if kind in ("franke", "eigen", "sh") else {})
    if method == "BHKB20_PolySimple":
        return "vr", {}
    if method == "BBA21_Diamond":
        return "diamond", {}
    return None


def mesh_level(path: str) -> int:
    stem = Path(path).stem
    tail = stem.rsplit("_", 1)[-1]
    return int(tail) if tail.isdigit() else 0


@dataclass
class Row:
    table: str
    mesh: str
    level: int
    method: str
    element: str
    params: dict
    reference: float
    ours: float
    tolerance: float
    seconds: float
    inv_h: float = float("nan")  # 1 / mean edge length of the mesh (the CSVs' invMEL)

    @property
    def rel(self) -> float:
        return self.ours / self.reference - 1.0

    @property
    def ok(self) -> bool:
        if math.isnan(self.reference):  # the reference code failed: so must we, with an error
            return math.isnan(self.ours)
        return abs(self.rel) <= self.tolerance


def read_table(shared: Path, name: str) -> list[dict]:
    with open(shared / "reference" / name) as fh:
        return list(csv.DictReader(fh))


def run_row(shared: Path, r: dict, kind: str):

    el, params = method_element(r["method"], kind)
    mesh = polyfem.read_mesh(shared / r["mesh"].replace("data/polylaplace", "data/polylaplace"))
    element = polyfem.get_element(el, **params)
    t = time.perf_counter()
    if math.isnan(float(r.get("error") or r.get("eig_rmse"))):
        try:
            return _measure(kind, mesh, element), time.perf_counter() - t
        except PolyfemError:
            return float("nan"), time.perf_counter() - t
    return _measure(kind, mesh, element), time.perf_counter() - t


def _measure(kind, mesh, element):

    if kind == "franke":
        return Poisson(exact=FRANKE_2D).solve(mesh, element).errors["rmse"]
    if kind == "franke3d":
        # the reference's polyhedral harmonic code loads with its consistent mass
        mode = "mass" if element.name == "harmonic" else "lumped"
        return Poisson(exact=FRANKE_3D, rhs_mode=mode).solve(mesh, element).errors["rmse"]
    if kind == "eigen":
        return Eigen(n_eigen=49, analytic="sphere").solve(mesh, element).errors["eig_rmse"]
    if kind == "eigen3d":
        mk = "consistent" if element.name == "harmonic" else "lumped"  # as the reference code
        return Eigen(n_eigen=34, analytic="ball", dirichlet=True, mass_kind=mk).solve(mesh, element).errors["eig_rmse"]
    return spherical_harmonic_error(mesh, element)


def reproduce(shared, tables=None, max_level: int = 5, methods=None, progress=None) -> list[Row]:
    """Run the reference tables up to ``max_level``; returns one Row per (mesh, method)."""
    shared = Path(shared)
    out = []
    for name in tables or TABLES:
        kind, tol = TABLES[name]
        for r in read_table(shared, name):
            spec = method_element(r["method"], kind)
            lv = mesh_level(r["mesh"])
            if spec is None or lv > max_level or (methods and spec[0] not in methods):
                continue
            ref = float(r.get("error") or r.get("eig_rmse"))
            value, sec = run_row(shared, r, kind)
            row = Row(name, r["mesh"], lv, r["method"], spec[0], spec[1], ref, value, tol, sec, float(r.get("invMEL") or "nan"))
            out.append(row)
            if progress:
                progress(row)
    return out


def condition_numbers(mesh, element, **params) -> dict:
    """cond(K) on the interior DoFs and cond of the pencil (K, M) there, M the lumped mass
    (the consistent one for quadratic elements; 2-norm, from the extreme eigenvalues)."""
    el = polyfem.get_element(element, mesh, **params)
    K = polyfem.stiffness(mesh, el)
    M = polyfem.mass(mesh, el, lumped=el.lumped_loads)
    layout = el.layout(mesh)
    inner = np.setdiff1d(np.arange(layout.n_dofs), layout.boundary_dofs(mesh))
    Ki = K[inner][:, inner].tocsc()
    Mi = M[inner][:, inner].tocsc()
    lmax = spla.eigsh(Ki, k=1, which="LA", return_eigenvectors=False)[0]
    lmin = spla.eigsh(Ki, k=1, sigma=0, which="LM", return_eigenvectors=False)[0]
    gmax = spla.eigsh(Ki, k=1, M=Mi, which="LA", return_eigenvectors=False)[0]
    gmin = spla.eigsh(Ki, k=1, M=Mi, sigma=0, which="LM", return_eigenvectors=False)[0]
    return {"cond_K": float(lmax / lmin), "cond_KM": float(gmax / gmin)}


def write_report(rows: list[Row], outdir: Path, conds=None) -> list[Path]:
    """CSV + Markdown 'polyfem vs reference' and one log-log plot per table and family."""
    outdir.mkdir(parents=True, exist_ok=True)
    files = []
    p = outdir / "polyfem_vs_reference.csv"
    with open(p, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["table", "mesh", "level", "method", "element", "params", "reference", "polyfem", "rel_diff",
                    "tolerance", "ok", "seconds"])
        for r in rows:
            w.writerow([r.table, r.mesh, r.level, r.method, r.element, r.params, f"{r.reference:.6e}",
                        f"{r.ours:.6e}", f"{r.rel:+.3e}", r.tolerance, r.ok, f"{r.seconds:.3f}"])
    files.append(p)
    lines = ["# polyfem vs reference", "",
             f"{sum(r.ok for r in rows)} of {len(rows)} within tolerance.", "",
             "| table | mesh | method | reference | polyfem | rel. diff | ok |", "|---|---|---|---:|---:|---:|---|"]
    for r in rows:
        lines.append(f"| {r.table} | {Path(r.mesh).name} | {r.method} | {r.reference:.5e} | {r.ours:.5e} | "
                     f"{r.rel:+.3%} | {'yes' if r.ok else '**no**'} |")
    if conds:
        lines += ["", "## Condition numbers", "", "| mesh | method | cond(K) interior | cond(K, M) |", "|---|---|---:|---:|"]
        for (mesh, method), c in conds.items():
            lines.append(f"| {mesh} | {method} | {c['cond_K']:.4e} | {c['cond_KM']:.4e} |")
    p = outdir / "polyfem_vs_reference.md"
    p.write_text("\n".join(lines) + "\n")
    files.append(p)
    files += _plots(rows, outdir)
    return files


def _family(mesh: str) -> str:
    stem = Path(mesh).stem
    base = stem.rsplit("_", 1)[0] if stem.rsplit("_", 1)[-1].isdigit() else stem
    return f"{Path(mesh).parent.name}_{base}"


def _plots(rows, outdir):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    files = []
    groups = {}
    for r in rows:
        groups.setdefault((r.table, _family(r.mesh)), []).append(r)
    for (table, fam), rs in groups.items():
        if len({r.level for r in rs}) < 2:
            continue
        fig, ax = plt.subplots(figsize=(6.5, 4.5), dpi=100)
        for i, method in enumerate(sorted({r.method for r in rs})):
            pts = sorted((r.inv_h, r.reference, r.ours) for r in rs if r.method == method)
            x = [p[0] for p in pts]
            color = plt.cm.tab20(i % 20)
            ax.loglog(x, [p[1] for p in pts], "o", mfc="none", color=color)
            ax.loglog(x, [p[2] for p in pts], "-", color=color, label=method)
        ax.set_xlabel("1 / mean edge length")
        ax.set_ylabel("error")
        ax.set_title(f"{fam} ({table}): lines polyfem, circles reference")
        ax.legend(fontsize=6, ncol=2)
        ax.grid(True, which="both", alpha=0.3)
        fig.tight_layout()
        p = outdir / f"{Path(table).stem}_{fam}.png"
        fig.savefig(p)
        plt.close(fig)
        files.append(p)
    return files


def rates(values, hs):
    return [math.log(values[i] / values[i + 1]) / math.log(hs[i] / hs[i + 1]) for i in range(len(values) - 1)]


OWN_FAMILIES = {  # polyfem generator -> (reference mesh family in franke2d_*.csv, generate() options)
    "voronoi": ("clean_voronoi", {"cells": 100}),
    "quads": ("grid_quad", {"n": 10}),
    "concave": ("grid_concave", {"n": 5}),
    "triangles": ("grid_triangle", {"n": 8}),
}
OWN_METHODS = [("aw11", {"lam": 1.0}, "AW11_l=1.0"), ("degoes20", {"lam": 1.0}, "dGBD20_l=1.0"),
               ("vr", {}, "BHKB20_SqAreaMin"), ("vr", {"virtual_vertex": "trace"}, "BHKB20_TraceMin"),
               ("diamond", {}, "BBA21_SqAreaMin"), ("harmonic", {}, "MKB08_Harmonic")]


def own_family_rates(shared=None, levels: int = 4) -> list[dict]:
    """Franke errors and rates on polyfem's own generated families (unit square), next to
    the rates of the reference meshes of the same family where the CSVs have them."""

    ref = {}
    if shared is not None:
        for name in ("franke2d_voronoi.csv", "franke2d_other.csv"):
            p = Path(shared) / "reference" / name
            if p.is_file():
                for r in read_table(Path(shared), name):
                    ref.setdefault((_family(r["mesh"]), r["method"]), []).append(
                        (mesh_level(r["mesh"]), float(r["invMEL"]), float(r["error"])))
    out = []
    problem = Poisson(exact=FRANKE_2D)
    for fam, (ref_fam, opts) in OWN_FAMILIES.items():
        meshes = [generate(fam, lv, seed=1, **opts) for lv in range(levels)]
        hs = [m.mean_edge_length for m in meshes]
        for el, params, method in OWN_METHODS:
            errs = [problem.solve(m, polyfem.get_element(el, **params)).errors["rmse"] for m in meshes]
            rr = sorted(ref.get((ref_fam, method), []))
            ref_rates = [math.log(rr[i][2] / rr[i + 1][2]) / math.log(rr[i + 1][1] / rr[i][1]) for i in range(len(rr) - 1)]
            out.append({"family": fam, "method": method, "element": el, "params": params, "errors": errs,
                        "rates": rates(errs, hs), "reference_rates": ref_rates})
    return out


OWN_VOLUME_FAMILIES = {  # polyfem generator -> (reference family in franke3d.csv, generate() options)
    "voronoi_cube": ("cubes_cube_voronoi", {"cells": 500, "lloyd": 2}),
    "hexes": ("cubes_cube_hexahedron", {"n": 4}),
    "pyramids": ("cubes_cube_pyramids", {"n": 2}),
    "truncated": ("cubes_cube_truncated", {"n": 2}),
}
OWN_VOLUME_METHODS = [("vr", "BHKB20_PolySimple"), ("diamond", "BBA21_Diamond")]


def own_volume_rates(shared=None, levels: int = 3, families=None) -> list[dict]:
    """3D Franke errors and rates (against the mean edge length) on polyfem's own unit-cube
    families, next to the rates of the reference's .ovm cubes of the same family
    (``franke3d.csv``, against its invMEL). Level l of voronoi_cube has 500·8^l cells."""

    ref = {}
    if shared is not None and (Path(shared) / "reference" / "franke3d.csv").is_file():
        for r in read_table(Path(shared), "franke3d.csv"):
            ref.setdefault((_family(r["mesh"]), r["method"]), []).append(
                (mesh_level(r["mesh"]), float(r["invMEL"]), float(r["error"])))
    out = []
    problem = Poisson(exact=FRANKE_3D)
    for fam, (ref_fam, opts) in OWN_VOLUME_FAMILIES.items():
        if families and fam not in families:
            continue
        meshes = [generate(fam, lv, seed=1, **opts) for lv in range(levels)]
        hs = [m.mean_edge_length for m in meshes]
        for el, method in OWN_VOLUME_METHODS:
            errs = [problem.solve(m, el).errors["rmse"] for m in meshes]
            rr = sorted(ref.get((ref_fam, method), []))
            ref_rates = [math.log(rr[i][2] / rr[i + 1][2]) / math.log(rr[i + 1][1] / rr[i][1]) for i in range(len(rr) - 1)]
            out.append({"family": fam, "method": method, "element": el, "params": {}, "errors": errs,
                        "rates": rates(errs, hs), "reference_rates": ref_rates,
                        "cells": [m.n_cells for m in meshes]})
    return out


def own_rates_markdown(rows: list[dict], title: str = "Franke, unit square") -> str:
    lines = [f"## Convergence on polyfem's own meshes ({title})", "",
             "| family | method | errors | observed rates | reference rates (same family) |", "|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['family']} | {r['method']} | {', '.join(f'{e:.2e}' for e in r['errors'])} | "
                     f"{', '.join(f'{x:.2f}' for x in r['rates'])} | {', '.join(f'{x:.2f}' for x in r['reference_rates']) or '-'} |")
    return "\n".join(lines) + "\n"


# quadratic virtual refinement (Bunge et al. 2022): the authors' current code on the Voronoi
# family (../shared/reference/README.md, "Quadratic virtual refinement"; the slides round
# these to 2.49856e-4, 1.9939e-5, 2.01787e-6, 2.2815e-7, 2.72628e-8)
QUADRATIC_VORONOI = {1: 2.498555e-4, 2: 1.993903e-5, 3: 2.017873e-6, 4: 2.281505e-7, 5: 2.726310e-8}
QUADRATIC_FAMILIES = ("quad", "concave", "str_hex", "comp_hex", "triangle")  # grid families for the rates
QUADRATIC_TOLERANCE = 0.01


def quadratic_rows(shared, max_level: int = 5, progress=None) -> list[Row]:
    """Franke errors of ``vr`` with ``order: 2`` on the Voronoi family against the authors'
    code (protocol: consistent-mass right-hand side, Dirichlet at the boundary nodes, nodal
    RMSE over vertices and edge midpoints)."""
    out = []
    element = polyfem.get_element("vr", order=2)
    for lv in range(1, max_level + 1):
        path = f"data/polylaplace/surface_meshes/grid/clean/voronoi_{lv}.obj"
        mesh = polyfem.read_mesh(Path(shared) / path)
        t = time.perf_counter()
        value = Poisson(exact=FRANKE_2D).solve(mesh, element).errors["rmse"]
        row = Row("quadratic (authors' code)", path, lv, "BHSBK22_quadratic", "vr", {"order": 2},
                  QUADRATIC_VORONOI[lv], value, QUADRATIC_TOLERANCE, time.perf_counter() - t, 1 / mesh.mean_edge_length)
        out.append(row)
        if progress:
            progress(row)
    return out


def quadratic_family_rates(shared, levels: int = 4) -> list[dict]:
    """Rates of ``vr`` order 2 (Franke, nodal RMSE against the mean edge length) on the grid
    families of ../shared/data/polylaplace/surface_meshes/grid/."""
    out = []
    element = polyfem.get_element("vr", order=2)
    for fam in QUADRATIC_FAMILIES:
        meshes = [polyfem.read_mesh(Path(shared) / f"data/polylaplace/surface_meshes/grid/{fam}_{lv}.obj")
                  for lv in range(1, levels + 1)]
        errs = [Poisson(exact=FRANKE_2D).solve(m, element).errors["rmse"] for m in meshes]
        out.append({"family": fam, "method": "vr order 2", "element": "vr", "params": {"order": 2}, "errors": errs,
                    "rates": rates(errs, [m.mean_edge_length for m in meshes]), "reference_rates": []})
    return out
