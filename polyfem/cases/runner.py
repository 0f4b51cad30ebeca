"""Running cases: YAML -> problem, meshes (levels), element -> solves -> Result (+ files)."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from polyfem import expressions as ex
from polyfem.cases.schema import Case, parse_case
from polyfem.elements.base import get_element
from polyfem.errors import CaseError, ElementError, PolyfemError
from polyfem.mesh.generate import FAMILIES, generate
from polyfem.mesh.io import read_mesh
from polyfem.problems import BoundaryPart, Elasticity, Poisson
from polyfem.problems.eigen import Eigen

ERROR_KEYS = ("rmse", "l2", "h1", "max", "eig_rmse", "eig_max_rel")


@dataclass
class LevelResult:
    """One mesh of a case: the solution at the DoFs and its errors and timings."""

    label: str
    mesh: object
    n_dofs: int
    h: float
    u: np.ndarray
    dof_positions: np.ndarray
    errors: dict
    timings: dict
    exact: np.ndarray | None = None
    solver: str = ""
    vertex_dofs: np.ndarray | None = None
    eigenvalues: list | None = None
    analytic: list | None = None
    analytic_kind: str | None = None
    modes: np.ndarray | None = None

    def to_dict(self) -> dict:
        extra = {}
        if self.eigenvalues is not None:
            extra["eigenvalues"] = [float(v) for v in self.eigenvalues]
            if self.analytic is not None:
                extra["analytic_eigenvalues"] = [float(v) for v in self.analytic]
        return extra | {
            "label": self.label,
            "n_vertices": int(self.mesh.n_vertices),
            "n_cells": int(self.mesh.n_cells),
            "n_dofs": int(self.n_dofs),
            "h": float(self.h),
            "errors": {k: float(v) for k, v in self.errors.items()},
            "timings": {k: float(v) for k, v in self.timings.items()},
            "solver": self.solver,
        }


@dataclass
class Result:
    """All levels of a case; ``rates(key)`` are the observed convergence orders in h."""

    case: Case
    name: str
    levels: list[LevelResult] = field(default_factory=list)
    outdir: Path | None = None
    files: list[str] = field(default_factory=list)

    def rates(self, key: str) -> list[float | None]:
        out = [None]
        for a, b in zip(self.levels[:-1], self.levels[1:]):
            ea, eb = a.errors.get(key), b.errors.get(key)
            if ea and eb and ea > 0 and eb > 0 and a.h != b.h and math.isfinite(ea) and math.isfinite(eb):
                out.append(math.log(ea / eb) / math.log(a.h / b.h))
            else:
                out.append(None)
        return out

    def table(self, markdown: bool = False) -> str:
        from polyfem.report.tables import convergence_table

        return convergence_table(self, markdown=markdown)

    def to_dict(self) -> dict:
        keys = [k for k in ERROR_KEYS if any(k in lv.errors for lv in self.levels)]
        return {
            "name": self.name,
            "problem": self.case.problem,
            "element": self.case.element_name_params()[0],
            "element_params": self.case.element_name_params()[1],
            "case": self.case.model_dump(mode="json", by_alias=True, exclude_none=True),
            "levels": [lv.to_dict() for lv in self.levels],
            "rates": {k: self.rates(k) for k in keys},
            "files": list(self.files),
        }


def load_case(case) -> tuple[Case, Path, str | None]:
    """A validated case and the folder its relative paths start from."""
    if isinstance(case, Case):
        return case, Path.cwd(), None
    if isinstance(case, dict):
        return parse_case(case), Path.cwd(), None
    if isinstance(case, Path) or (isinstance(case, str) and "\n" not in case and not case.lstrip().startswith("{")
                                  and (case.endswith((".yaml", ".yml")) or Path(case).is_file())):
        path = Path(case)
        if not path.is_file():
            raise CaseError(f"{path}: no such case file")
        try:
            data = yaml.safe_load(path.read_text())
        except yaml.YAMLError as exc:
            raise CaseError(f"{path}: not valid YAML ({_yaml_where(exc)})") from None
        return parse_case(data, source=str(path)), path.resolve().parent, str(path)
    if isinstance(case, str):
        try:
            data = yaml.safe_load(case)
        except yaml.YAMLError as exc:
            raise CaseError(f"case text is not valid YAML ({_yaml_where(exc)})") from None
        return parse_case(data), Path.cwd(), None
    raise CaseError(f"a case is a path, YAML text or a dict, got {type(case).__name__}")


def _yaml_where(exc) -> str:
    mark = getattr(exc, "problem_mark", None)
    what = getattr(exc, "problem", None) or str(exc)
    return f"line {mark.line + 1}, column {mark.column + 1}: {what}" if mark else what


def _parts(spec, key, ncomp_hint):
    out = []
    for i, p in enumerate(spec):
        k = f"{key}[{i}]"
        where = None if p.where is None else ex.parse(p.where, f"{k}.where")
        value = None
        if p.value is not None:
            vals = p.value if isinstance(p.value, list) else [p.value]
            value = [ex.parse(v, f"{k}.value", allow_normal=True) for v in vals]
        out.append(BoundaryPart(where, value, k))
    return out


def build_problem(case: Case):
    """The problem object of a case (Poisson, Elasticity or Eigen)."""
    if case.problem == "eigen":
        dirichlet = "boundary" in case.model_fields_set and case.boundary.dirichlet == "all"
        return Eigen(n_eigen=case.n_eigen or 10, mass_kind=case.mass or "lumped", dirichlet=dirichlet)
    b = case.boundary
    dirichlet = b.dirichlet if isinstance(b.dirichlet, str) else _parts(b.dirichlet, "boundary.dirichlet", None)
    common = dict(dirichlet=dirichlet, neumann=_parts(b.neumann, "boundary.neumann", None),
                  rhs_mode=case.rhs_mode, constraint=b.constraint)
    if case.problem == "poisson":
        return Poisson(exact=case.exact, rhs=case.rhs, surface=case.surface, **common)
    m = case.material
    return Elasticity(exact=case.exact, body_force=case.body_force, E=m.E, nu=m.nu, lmbda=m.lmbda, mu=m.mu, **common)


def build_element(case: Case):
    """The element object; YAML parameter names (e.g. ``lambda``) map to Python ones."""
    name, params = case.element_name_params()
    try:
        cls = get_element(name).__class__
        alias = {spec.yaml: key for key, spec in cls.parameters.items() if spec.yaml}
        return get_element(name, **{alias.get(k, k): v for k, v in params.items()})
    except ElementError as exc:
        raise CaseError(f"element: {exc}") from None


def mesh_levels(case: Case, base: Path) -> list[tuple[str, object]]:
    """(label, loader) per level of the case's mesh specification."""
    spec = case.mesh
    if spec.tetrahedralize is not None:
        from polyfem.mesh.generate import tetrahedralize

        ts = spec.tetrahedralize
        if spec.file is not None:
            stem, surface = Path(spec.file).stem, (lambda p=base / spec.file: read_mesh(p))
        else:
            stem = f"{spec.generate}_{spec.start_level}"
            surface = (lambda: _generated(spec, spec.start_level))
        return [(f"{stem}_tets{lv}", lambda lv=lv: tetrahedralize(surface(), edge_length=ts.edge_length * ts.ratio**lv))
                for lv in range(spec.levels)]
    if spec.file is not None:
        path = base / spec.file
        return [(Path(spec.file).stem, lambda p=path: read_mesh(p))]
    if spec.files is not None:
        return [(Path(f).stem, lambda p=base / f: read_mesh(p)) for f in spec.files]
    fam = spec.generate
    if fam not in FAMILIES:
        from polyfem.suggest import hint

        raise CaseError(f"mesh.generate: unknown family {fam!r}{hint(fam, FAMILIES)} (available: {', '.join(FAMILIES)})")
    domain = FAMILIES[fam][0]
    if spec.domain is not None and spec.domain != domain:
        raise CaseError(f"mesh.domain: family {fam!r} meshes the {domain}, not {spec.domain!r}")
    return [(f"{fam}_{lv}", lambda lv=lv: _generated(spec, lv)) for lv in range(spec.start_level, spec.start_level + spec.levels)]


def _generated(spec, level):
    fam = spec.generate
    if fam not in FAMILIES:
        from polyfem.suggest import hint

        raise CaseError(f"mesh.generate: unknown family {fam!r}{hint(fam, FAMILIES)} (available: {', '.join(FAMILIES)})")
    opts = {k: getattr(spec, k) for k in ("jitter", "depth", "lloyd", "cap", "core", "perturb") if getattr(spec, k) is not None}
    return generate(fam, level, cells=spec.cells, n=spec.n, seed=spec.seed, **opts)


def run(case, outdir=None, progress=None) -> Result:
    """Run a case.

    Parameters
    ----------
    case : path, YAML text, dict or Case
    outdir : str or Path, optional
        Where to write results.json, one .vtu per level and PNGs; defaults to the case's
        ``output.dir`` (relative to the case file); without either, nothing is written.
    progress : callable(done, total, label), optional

    Returns
    -------
    Result with ``levels`` (mesh, n_dofs, h, u, dof_positions, errors, timings).
    """
    c, base, source = load_case(case)
    name = c.name or (Path(source).stem if source else "case")
    problem = build_problem(c)
    element = build_element(c)
    levels = mesh_levels(c, base)
    result = Result(case=c, name=name)
    total = len(levels)
    for i, (label, load) in enumerate(levels):
        if progress:
            progress(i, total, label)
        t0 = time.perf_counter()
        mesh = load()
        t_mesh = time.perf_counter() - t0
        try:
            sol = problem.solve(mesh, element, solver=c.solver.method, tol=c.solver.tol)
        except PolyfemError as exc:
            raise type(exc)(f"{label}: {exc}") from None
        layout = element.layout(mesh)
        timings = {"mesh": t_mesh, **sol.timings}
        result.levels.append(LevelResult(
            label=label, mesh=mesh, n_dofs=sol.n_dofs, h=mesh.mean_edge_length, u=sol.u,
            dof_positions=sol.dof_positions, errors=sol.errors, timings=timings, exact=sol.exact,
            solver=sol.solver, vertex_dofs=layout.vertex_dofs,
            eigenvalues=sol.info.get("eigenvalues"), analytic=sol.info.get("analytic"),
            analytic_kind=sol.info.get("analytic_kind"),
            modes=sol.info.get("eigenvectors")))
    if progress:
        progress(total, total, "done")
    out = outdir if outdir is not None else (None if c.output.dir is None else (base / c.output.dir).resolve())
    if out is not None:
        from polyfem.report import write_outputs

        result.outdir = Path(out)
        result.files = write_outputs(result, Path(out))
    return result
