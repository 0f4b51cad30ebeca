"""Running cases: YAML -> problem, meshes (levels), element -> solves -> Result.

Writing the result's files is the reports' part (:func:`polyfem.report.write_outputs`;
:func:`polyfem.run` does both)."""

from __future__ import annotations

import time
import warnings
from pathlib import Path

import numpy as np

from polyfem import expressions as ex
from polyfem.assembly import point_interpolation, resolve
from polyfem import geometry as geo
import polyfem.cases.budget as budget
from polyfem.cases.paths import check_mesh_file
import polyfem.cases.yaml_text as yaml_text
from polyfem.cases.schema import GEOMETRY_PROBLEMS, Case, parse_case
from polyfem.cases.executors import ExecutorSpec, parse_executor, run_tasks
from polyfem.cases.sweep import children, set_key
from polyfem.elements.base import ElementSpec, get_element
from polyfem.errors import CaseError, ElementError, PolyfemError
from polyfem.mesh.generate import generate, tetrahedralize
from polyfem.mesh.distribute import read_part, scatter_part
from polyfem.mesh.generate.families import FAMILIES
from polyfem.mesh.generate.slab import SLAB_FAMILIES, slab_part
from polyfem.mesh.io import mesh_pieces, read_mesh
from polyfem.mesh.partition import mesh_part, metis, metis_partition, sfc_partition
from polyfem.mixed import pressure_interpolation, sample_node_values, uses_bubbles
from polyfem.problems import BoundaryPart, Elasticity, Poisson
from polyfem.problems import distributed, distributed_eigen, distributed_mixed
from polyfem.problems.eigen import Eigen
from polyfem.text import clip
from polyfem.results import LevelResult, Result, SweepResult, SweepRun, value_label

def load_case(case, overrides: dict | None = None) -> tuple[Case, Path, str | None]:
    """A validated case and the folder its relative paths start from; ``overrides``
    ({dotted key: value}, as ``--set material.nu=0.49``) are applied before validation."""
    data, base, source = _case_data(case)
    if isinstance(data, Case):
        if not overrides:
            return data, base, source
        data = data.raw
    if not isinstance(data, dict):
        where = f"{source}: " if source else ""
        raise CaseError(f"{where}a case must be a mapping of keys (problem:, mesh:, element:, ...), got {type(data).__name__}")
    for key, value in (overrides or {}).items():
        data = set_key(data, key, value)
    try:
        c = parse_case(data, source=source)
    except CaseError as exc:
        # the element is checked beside the schema, so that one message lists both
        raw = data.get("element")
        name, params = (raw, {}) if isinstance(raw, str) else (
            (raw.get("name"), {k: v for k, v in raw.items() if k != "name"}) if isinstance(raw, dict) else (None, {}))
        extra = _element_problem(name, params) if isinstance(name, str) and "element" not in str(exc) else None
        if extra is None:
            raise
        raise CaseError(f"{exc}\n  {extra}") from None
    where = f"{source}: " if source else ""
    # every combination of a sweep is checked here, so that run refuses what validate refuses
    # before anything is solved
    combos = [("", c)] if not c.sweep else [(", ".join(f"{k}={value_label(v)}" for k, v in values.items()),
                                             parse_case(kid)) for values, kid in children(c.raw)]
    for combo, child in combos:
        problems = case_problems(child) + _input_problems(child, base)
        prefix = where + (f"sweep combination {combo}: " if combo else "")
        if len(problems) == 1:
            raise CaseError(prefix + problems[0])
        if problems:
            raise CaseError(prefix + _problem_list(problems))
    return c, base, source


def _input_problems(c: Case, base: Path) -> list[str]:
    """The mesh files a case may not read, and (when they are fine) the first level that
    would not fit in memory (:func:`polyfem.cases.budget.check`)."""
    out = []
    for i, f in enumerate([c.mesh.file] if c.mesh.file else c.mesh.files or []):
        try:
            check_mesh_file(base / f, "mesh.file" if c.mesh.file else f"mesh.files[{i}]")
        except CaseError as exc:
            out.append(str(exc))
    if not out:
        try:
            budget.check(c)
        except CaseError as exc:
            out.append(str(exc))
    return out


def _problem_list(problems: list[str], most: int = 8) -> str:
    """"N problems:" and the first ``most`` of them, a line each."""
    more = [f"… and {len(problems) - most} more"] if len(problems) > most else []
    return f"{len(problems)} problems:\n  " + "\n  ".join(problems[:most] + more)


def _element_problem(name: str, params: dict) -> str | None:
    try:
        alias = {spec.yaml: key for key, spec in get_element(name).parameters.items() if spec.yaml}
        get_element(name, **{alias.get(k, k): v for k, v in params.items()})
    except ElementError as exc:
        return f"element: {exc}"
    return None


def _expressions(c: Case):
    """(key, expression, allow_normal) of every expression of a case, keyed as the problems
    key them."""
    def listed(key, value):
        if value is None:
            return []
        if isinstance(value, list):
            return [(f"{key}[{i}]", v, False) for i, v in enumerate(value)]
        return [(key, value, False)]

    out = listed("exact", getattr(c, "exact", None)) + listed("rhs", getattr(c, "rhs", None))
    out += listed("body_force", getattr(c, "body_force", None)) + listed("surface", getattr(c, "surface", None))
    out += listed("exact_pressure", getattr(c, "exact_pressure", None))
    b = c.boundary
    for side in ("dirichlet", "neumann"):
        parts = getattr(b, side)
        if isinstance(parts, str):
            continue
        for i, p in enumerate(parts):
            k = f"boundary.{side}[{i}]"
            if p.where is not None:
                out.append((f"{k}.where", p.where, False))
            vals = [] if p.value is None else (p.value if isinstance(p.value, list) else [p.value])
            out += [(f"{k}.value", v, True) for v in vals]
    return out


def case_problems(c: Case) -> list[str]:
    """Everything wrong with a case that needs no mesh, all at once: the element and its
    parameters, the constants and every expression; then the problem's own checks (which
    stop at the first). ``run`` and ``validate`` both start here."""
    out = []
    name, params = c.element_name_params()
    if c.problem in GEOMETRY_PROBLEMS:
        try:
            geometry_element(c)
        except PolyfemError as exc:
            out.append(str(exc))
    elif (msg := _element_problem(name, params)) is not None:
        out.append(msg)
    try:
        consts = ex.constants(c.constants)
    except PolyfemError as exc:
        out.append(str(exc))
        consts = None
    if consts is not None:
        for key, expr, normal in _expressions(c):
            try:
                ex.parse(expr, key, allow_normal=normal, constants=consts, condition=key.endswith(".where"))
            except PolyfemError as exc:
                out.append(str(exc))
    if not out and c.problem not in GEOMETRY_PROBLEMS:
        try:
            build_problem(c)
        except PolyfemError as exc:
            out.append(str(exc))
    return out


def _case_data(case):
    """(mapping or Case, base folder, source path) of a path, YAML text, dict or Case."""
    if isinstance(case, Case):
        return case, Path.cwd(), None
    if isinstance(case, dict):
        return case, Path.cwd(), None
    if isinstance(case, Path) or (isinstance(case, str) and "\n" not in case and not case.lstrip().startswith("{")
                                  and (case.endswith((".yaml", ".yml")) or Path(case).is_file())):
        path = Path(case)
        if not path.is_file():
            raise CaseError(f"{path}: no such case file")
        try:
            text = path.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise CaseError(f"{path}: cannot read the case file ({type(exc).__name__}: {clip(str(exc), 120)})") from None
        return yaml_text.load(text, str(path)), path.resolve().parent, str(path)
    if isinstance(case, str):
        return yaml_text.load(case, "case text"), Path.cwd(), None
    raise CaseError(f"a case is a path, YAML text or a dict, got {type(case).__name__}")


def _parts(spec, key, ncomp_hint):
    out = []
    for i, p in enumerate(spec):
        k = f"{key}[{i}]"
        value = None if p.value is None else (p.value if isinstance(p.value, list) else [p.value])
        out.append(BoundaryPart(p.where, value, k))  # parsed by the problem, with the constants
    return out


def build_problem(case: Case):
    """The problem object of a case (Poisson, Elasticity or Eigen)."""
    if case.problem == "eigen":
        dirichlet = "boundary" in case.model_fields_set and case.boundary.dirichlet == "all"
        return Eigen(n_eigen=case.n_eigen or 10, mass_kind=case.mass or "lumped", dirichlet=dirichlet)
    b = case.boundary
    dirichlet = b.dirichlet if isinstance(b.dirichlet, str) else _parts(b.dirichlet, "boundary.dirichlet", None)
    common = dict(dirichlet=dirichlet, neumann=_parts(b.neumann, "boundary.neumann", None),
                  rhs_mode=case.rhs_mode, constraint=b.constraint, constants=case.constants)
    if case.problem == "poisson":
        return Poisson(exact=case.exact, rhs=case.rhs, surface=case.surface, **common)
    m = case.material
    return Elasticity(exact=case.exact, body_force=case.body_force, E=m.E, nu=m.nu, lmbda=m.lmbda, mu=m.mu,
                      plane=m.plane, formulation=case.formulation,
                      exact_pressure=case.exact_pressure, bubbles=case.bubbles, **common)


def build_element(case: Case) -> ElementSpec:
    """The case's element (resolved per mesh); YAML parameter names (e.g. ``lambda``) map to
    Python ones."""
    name, params = case.element_name_params()
    try:
        alias = {spec.yaml: key for key, spec in get_element(name).parameters.items() if spec.yaml}
        return get_element(name, **{alias.get(k, k): v for k, v in params.items()})
    except ElementError as exc:
        raise CaseError(f"element: {exc}") from None


def mesh_levels(case: Case, base: Path) -> list[tuple[str, object]]:
    """(label, loader) per level of the case's mesh specification."""
    spec = case.mesh
    if spec.tetrahedralize is not None:
        ts = spec.tetrahedralize
        if spec.file is not None:
            stem = Path(spec.file).stem

            def surface(p=base / spec.file):
                mesh = read_mesh(p)
                for lv in range(spec.levels):  # the tetrahedra of every level, before fTetWild runs
                    budget.check_tetrahedralize(case, (mesh.points.min(axis=0), mesh.points.max(axis=0)), lv)
                return mesh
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
    return [(f"{fam}_{lv}", lambda lv=lv: _generated(spec, lv)) for lv in range(spec.start_level, spec.start_level + spec.levels)]


def _generated(spec, level):
    return generate(spec.generate, level, cells=spec.cells, n=spec.n, seed=spec.seed, **spec.family_options())


def _warn_lumped(case: Case, element) -> None:
    """A lumped mass asked for explicitly where the element has none for loads: say which
    mass is used instead (one line, naming the key)."""
    if element.lumped_loads:
        return
    asked = [k for k, v in (("rhs_mode", case.rhs_mode), ("mass", case.mass))
             if k in case.model_fields_set and v == "lumped"]
    for key in asked:
        warnings.warn(f"{key}: lumped: element {element.name!r} is quadratic; its lumped mass (HRZ) is not a "
                      "quadrature of the load, so the consistent mass is used", stacklevel=3)


def _quadratic_fields(problem, element, mesh, sol) -> dict | None:
    """The solution (exact solution, error; eigen: modes) on the simplices where a quadratic
    element's function is P2, or None for the other families."""
    plot = get_element(element, mesh).plot_simplices(mesh)
    if plot is None:
        return None
    points, cell_type, cells, interp = plot
    data = {}
    modes = sol.info.get("eigenvectors")
    if modes is not None:
        for i in range(min(modes.shape[1], 12)):
            data[f"mode_{i}"] = interp @ modes[:, i]
    else:
        u = interp @ np.asarray(sol.u)
        data["solution"] = u
        if "pressure" in sol.info and len(points) == len(get_element(element, mesh).samples(mesh).points):
            data["pressure"] = sample_node_values(mesh, element, sol.info["pressure_space"], sol.info["pressure"])
        if getattr(problem, "exact", None) is not None:
            exact = np.stack([ex.evaluate(e, points, key="exact") for e in problem.exact], axis=1)
            exact = exact[:, 0] if u.ndim == 1 else exact
            data["exact"], data["error"] = exact, u - exact
    return {"points": points, "cell_type": cell_type, "cells": cells, "point_data": data}


def _vertex_pressure(sol, mesh):
    """The mixed formulation's pressure at the vertices (its DoFs are the vertices), or None."""
    p = sol.info.get("pressure")
    return p if p is not None and len(p) == mesh.n_vertices else None


def locate_probes(case: Case, element, mesh):
    """(E, exact): the map from DoF values to the case's probe values on ``mesh`` (see
    :func:`polyfem.assembly.point_interpolation`); CaseError naming a probe outside the mesh."""
    pts = [p.at for p in case.probes]
    for i, x in enumerate(pts):
        if len(x) != mesh.dim:
            raise CaseError(f"probes[{i}].at: a point of this {mesh.dim}D mesh has {mesh.dim} coordinates, got {x}")
        ref = case.probes[i].reference
        if isinstance(ref, list) and len(ref) != mesh.dim:
            raise CaseError(f"probes[{i}].reference: the displacement of this {mesh.dim}D mesh has {mesh.dim} "
                            f"components, got {len(ref)}")
    try:
        return point_interpolation(mesh, element, np.asarray(pts, dtype=float))
    except ElementError as exc:
        bad = next((i for i, x in enumerate(pts) if str(list(map(float, x))) in str(exc)), None)
        where = f"probes[{bad}] ({case.probes[bad].name})" if bad is not None else "probes"
        raise CaseError(f"{where}: {exc}") from None


def _level_part(c: Case, base: Path, i: int, load):
    """This rank's part of level ``i`` (solver.method: petsc). ``partition: auto``: the grid
    families (unit cube, jittered or not) generated per rank (:func:`~polyfem.mesh.generate.slab.slab_part`), the pieces
    of a distributed run (``.pvtu`` or ``.xdmf`` index) read per rank, any other mesh loaded on rank 0, cut along the
    Morton curve and scattered; ``morton`` / ``metis``: every mesh loaded on rank 0, cut so
    and scattered. On one rank: the whole mesh."""
    _, MPI = distributed.petsc()
    comm = MPI.COMM_WORLD
    size, spec, how = comm.Get_size(), c.mesh, c.solver.partition
    if size == 1:
        mesh = load()
        return mesh_part(mesh, np.zeros(mesh.n_cells, dtype=np.int64), 0)
    cut = metis_partition if how == "metis" else sfc_partition
    options = spec.family_options()
    if how == "auto" and spec.generate in SLAB_FAMILIES and spec.tetrahedralize is None and set(options) <= {"jitter"}:
        n = FAMILIES[spec.generate].size_at(spec.start_level + i, spec.cells, spec.n)
        if size <= n:
            return slab_part(spec.generate, n, comm.Get_rank(), size, jitter=options.get("jitter", 0.0),
                             seed=spec.seed)
    if how == "auto" and spec.file is not None and spec.tetrahedralize is None \
            and Path(spec.file).suffix.lower() in (".pvtu", ".xdmf") and mesh_pieces(base / spec.file):
        return read_part(base / spec.file, comm)
    return scatter_part(comm, load, partition=cut)


def _part_probes(case: Case, element, part, sol) -> dict:
    """The probes of a distributed level: every rank evaluates those inside its own cells;
    the values are shared with every rank."""
    if not case.probes:
        return {}
    _, MPI = distributed.petsc()
    found = {}
    for p in case.probes:
        try:
            if p.field == "pressure":  # the mixed formulation's pressure on the part
                E = pressure_interpolation(part.mesh, element, sol.info["pressure_space"], [p.at])
                found[p.name] = float((E @ sol.info["pressure"])[0])
                continue
            E, _ = point_interpolation(part.mesh, element, np.asarray([p.at], dtype=float))
        except ElementError:
            continue
        v = E @ np.asarray(sol.u)
        found[p.name] = v[0].tolist() if v.ndim == 2 else float(v[0])
    merged = {}
    for got in MPI.COMM_WORLD.allgather(found):
        for k, v in got.items():
            merged.setdefault(k, v)
    missing = [p for p in case.probes if p.name not in merged]
    if missing:
        raise CaseError(f"probes: {missing[0].name} at {missing[0].at} is outside the mesh")
    return {p.name: merged[p.name] for p in case.probes}


def _probes(case: Case, element, mesh, sol, label) -> dict:
    """The case's probes on one level: name -> float (scalar field) or list (vector)."""
    if not case.probes:
        return {}
    E, exact = locate_probes(case, element, mesh)
    if not exact and label.endswith("_0"):
        warnings.warn(f"probes: element {element.name!r} has no pointwise basis; the probes use the linear "
                      "reconstruction on the fans about the cells' vertex means", stacklevel=3)
    vals = E @ np.asarray(sol.u)
    out = {p.name: (vals[i].tolist() if vals.ndim == 2 else float(vals[i])) for i, p in enumerate(case.probes)}
    on_p = [i for i, p in enumerate(case.probes) if p.field == "pressure"]
    if on_p:  # the mixed formulation's pressure, P1 on the displacement's simplices
        Ep = pressure_interpolation(mesh, element, sol.info["pressure_space"], [case.probes[i].at for i in on_p])
        for i, v in zip(on_p, Ep @ sol.info["pressure"]):
            out[case.probes[i].name] = float(v)
    return out


def run(case, outdir=None, progress=None, overrides: dict | None = None, jobs: int | None = None,
        executor: str | None = None, on_start=None) -> Result | SweepResult:
    """Run a case (or, with ``sweep:``, every combination of the swept values).

    Parameters
    ----------
    case : path, YAML text, dict or Case
    outdir : str or Path, optional
        Where the files of the result belong (see Returns).
    progress : callable(done, total, label), optional
    overrides : {dotted key: value}, optional
        Case keys to replace, e.g. ``{"material.nu": 0.49}``.
    jobs, executor : where a sweep's combinations run: ``jobs`` local worker processes
        (default 1: in this process), or ``executor="dask:HOST:PORT"``, a Dask scheduler
        (:mod:`polyfem.cases.executors`); refused for a case without ``sweep:``.
    on_start : callable(case, name, outdir), optional
        Called once the case is checked and before anything is built (the caller opens the
        output folder there, so that a folder it cannot use is refused before the solve).

    Returns
    -------
    Result with ``levels`` (mesh, n_dofs, h, u, dof_positions, errors, timings, probes) and
    ``outdir``: where its files belong (``outdir``, else the case's ``output.dir``
    relative to the case file, else None); for a sweep a :class:`SweepResult` (one
    Result per combination, the combined table). Nothing is written here.
    """
    spec = parse_executor(executor, jobs)
    c, base, source = load_case(case, overrides)
    name = c.name or (Path(source).stem if source else "case")
    out = outdir if outdir is not None else (None if c.output.dir is None else (base / c.output.dir).resolve())
    if spec.kind != "serial" and not c.sweep:
        raise CaseError("jobs / executor: the case has no sweep: (its levels depend on one another); they run the "
                        "combinations of a sweep")
    if on_start is not None:
        on_start(c, name, None if out is None else Path(out))
    if c.sweep:
        result = run_sweep(c, base, name, progress, spec)
    else:
        result = run_in(c, base, name, progress)
    result.outdir = None if out is None else Path(out)
    return result


def check_case(case, overrides: dict | None = None) -> list[str]:
    """``polyfem validate``: everything ``run`` checks, without solving. Every mesh file of
    every level is read and validated and the element resolved on it; on the first level
    (the only one of a generated family, and of each sweep combination) the problem is
    assembled and constrained (:meth:`~polyfem.problems.base.LinearProblem.check`) and the
    probes located.

    Returns
    -------
    The labels of the checked levels (for the message)

    Raises
    ------
    PolyfemError naming the level (and the sweep combination) and the key, as ``run`` would
    """
    c, base, _ = load_case(case, overrides)
    if c.sweep:
        checked = []
        for values, child in children(c.raw):
            combo = ", ".join(f"{k}={value_label(v)}" for k, v in values.items())
            try:
                checked += _check_one(parse_case(child), base)
            except PolyfemError as exc:
                raise type(exc)(f"sweep combination {combo}: {exc}") from None
        return checked
    return _check_one(c, base)


def _check_one(c: Case, base: Path) -> list[str]:
    if c.problem in GEOMETRY_PROBLEMS:  # validate = the first level's field (cheap), every file read
        element = geometry_element(c)
        checked = []
        for i, (label, load) in enumerate(mesh_levels(c, base)):
            if i > 0 and not (c.mesh.files and c.mesh.tetrahedralize is None):
                break
            mesh = load()
            if i == 0:
                try:
                    geometry_level(c, mesh, element)
                except PolyfemError as exc:
                    raise type(exc)(f"{label}: {exc}") from None
            checked.append(label)
        return checked
    problem = build_problem(c)
    element = build_element(c)
    if c.solver.method == "petsc":
        distributed.petsc()  # the extra is installed
        if c.problem == "eigen":
            distributed_eigen.slepc()
        if c.solver.partition == "metis":
            metis()
    files = [c.mesh.file] if c.mesh.file else (c.mesh.files or [])
    levels = mesh_levels(c, base)
    checked = []
    problems: list[PolyfemError] = []  # every level's problems, all reported (run stops at the first)
    for i, (label, load) in enumerate(levels):
        if i > 0 and (not files or c.mesh.tetrahedralize is not None):
            break  # generated (and tetrahedralized) levels differ in size only
        try:
            mesh = load()  # a file's errors name the file (as in run)
        except PolyfemError as exc:
            problems.append(exc)
            continue
        steps = [lambda: (_warn_lumped(c, get_element(element, mesh)), problem.check(mesh, element))] if i == 0 \
            else [lambda: resolve(mesh, element)]
        if c.probes:
            steps.append(lambda: locate_probes(c, element, mesh))
        if c.solver.method == "petsc" and i == 0:
            steps.append(lambda: distributed.check_layout(get_element(element, mesh).layout(mesh)))
        for step in steps:
            try:
                step()
            except PolyfemError as exc:
                problems.append(type(exc)(f"{label}: {exc}"))
        checked.append(label)
    if len(problems) == 1:
        raise problems[0]
    if problems:
        raise CaseError(_problem_list([str(p) for p in problems]))
    return checked


def sweep_task(child: dict, base: str, name: str) -> Result:
    """One sweep combination, as a task of an executor (a module-level function, so that
    worker processes and Dask workers can import it)."""
    return run_in(parse_case(child), Path(base), name)


def run_sweep(c: Case, base: Path, name: str, progress=None, executor: ExecutorSpec | None = None) -> SweepResult:
    """Every combination of the case's ``sweep:``, on ``executor`` (default: in this
    process); a failing one is kept with its message, the others complete."""
    kids = children(c.raw)
    spec = executor or ExecutorSpec("serial")
    finished = []

    def done(i):
        finished.append(i)
        if progress:
            values = kids[i][0]
            progress(len(finished), len(kids), ", ".join(f"{k}={value_label(v)}" for k, v in values.items()))

    if progress:
        progress(0, len(kids), f"{len(kids)} combinations on {spec.describe()}")
    rerun: list[int] = []
    outcomes = run_tasks(sweep_task, [(child, str(base), name) for _, child in kids], spec, done, rerun)
    runs = [SweepRun(values, result, error) for (values, _), (result, error) in zip(kids, outcomes)]
    if progress:
        progress(len(kids), len(kids), "done")
    # a worker that died (killed, crashed) is reported even when its combination then completed
    return SweepResult(name=name, keys=list(c.sweep), runs=runs, died=[kids[i][0] for i in rerun])


def run_in(c: Case, base: Path, name: str, progress=None) -> Result:
    """Run one validated case whose relative paths start at ``base``; its warnings are
    kept in ``result.warnings`` (once each) and passed on."""
    result = Result(case=c, name=name)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            (_run_geometry_levels if c.problem in GEOMETRY_PROBLEMS else _run_levels)(c, base, result, progress)
        except (PolyfemError, KeyboardInterrupt) as exc:
            # the finished levels are kept with the exception, for the caller to write
            k = len(result.levels)
            result.status = "interrupted" if isinstance(exc, KeyboardInterrupt) else "failed"
            result.failure = {"level": k, "message": str(exc) or type(exc).__name__}
            result.warnings = list(dict.fromkeys(str(w.message) for w in caught))
            exc.partial = result
            raise
        _warn_non_finite(result)
    seen = []
    for w in caught:
        msg = str(w.message)
        if msg not in seen:
            seen.append(msg)
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    result.warnings = seen
    return result


def _warn_non_finite(result: Result) -> None:
    """A NaN or infinity in a level's solution, errors or probes is said, never passed on
    silently (results.json writes them as null)."""
    for lv in result.levels:
        bad = [k for k, v in lv.errors.items() if not np.isfinite(v)]
        bad += [f"probe {k}" for k, v in lv.probes.items() if not np.all(np.isfinite(np.asarray(v, dtype=float)))]
        u = np.asarray(lv.u, dtype=float) if lv.u is not None else np.zeros(0)
        if u.size and not np.isfinite(u).all():
            bad.insert(0, f"the solution ({int((~np.isfinite(u)).sum())} values)")
        if bad:
            warnings.warn(f"{lv.label}: not finite: {', '.join(bad)}")


def _vertex_set(mesh, spec, key: str, consts) -> np.ndarray:
    """Vertex indices of a geometry key: a condition in x, y, z or a list of indices."""
    if isinstance(spec, list):
        v = np.unique(np.asarray(spec, dtype=np.int64))
        if len(v) and (v.min() < 0 or v.max() >= mesh.n_vertices):
            raise CaseError(f"{key}: vertex indices must be in [0, {mesh.n_vertices - 1}]")
    else:
        cond = ex.evaluate(ex.parse(spec, key, constants=consts, condition=True), mesh.points, key=key)
        if cond.dtype != bool:
            raise CaseError(f"{key}: {spec!r} is not a condition (use comparisons such as 'z > 0.9')")
        v = np.flatnonzero(cond)
    if len(v) == 0:
        raise CaseError(f"{key}: selects no vertex (check {spec!r})")
    return v


def geometry_level(c: Case, mesh, element) -> tuple[np.ndarray, str, dict, np.ndarray | None, object]:
    """One level of a geometry problem: (field (n,) or (n, d), its name, probes, exact, the
    mesh it lives on: the input, or the disk cut out of it by ``geometry.patch`` /
    ``fill_holes``)."""
    g, consts = c.geometry, ex.constants(c.constants)
    probes = {}
    if c.problem == "geodesics":
        u, name = geo.heat_geodesics(mesh, _vertex_set(mesh, g.sources, "geometry.sources", consts), element, t=g.t), \
            "distance"
    elif c.problem == "curvature":
        u = geo.mean_curvature(mesh, element) if g.kind == "mean" else geo.gaussian_curvature(mesh)
        name = f"{g.kind}_curvature"
    elif c.problem == "smoothing":
        u, name = geo.smooth(mesh, g.t, element, steps=g.steps, flow=g.flow).points - mesh.points, "displacement"
    elif c.problem == "editing":
        anchors = _vertex_set(mesh, g.anchors, "geometry.anchors", consts)
        handles = _vertex_set(mesh, g.handles, "geometry.handles", consts)
        if len(g.move) != mesh.dim:
            raise CaseError(f"geometry.move: the mesh is {mesh.dim}D, the translation has {len(g.move)} components")
        ed = geo.LaplacianEditor(mesh, np.setdiff1d(anchors, handles), handles, element, weights=g.weights,
                                 rotations=g.rotations)
        u, name = ed.deform(mesh.points[handles] + np.asarray(g.move)) - mesh.points, "displacement"
    else:
        if g.patch is not None:
            if g.patch.source >= mesh.n_vertices:
                raise CaseError(f"geometry.patch.source: vertex {g.patch.source} is not in the mesh "
                                f"({mesh.n_vertices} vertices)")
            mesh = geo.geodesic_disk(mesh, g.patch.source, g.patch.radius)[0]
        if g.fill_holes:
            mesh = geo.fill_holes(mesh)
        u, name = geo.parameterize(mesh, element, boundary=g.boundary), "uv"
        probes["fold_overs"] = float(geo.fold_overs(mesh, u))
    exact = None
    if c.exact is not None:
        exact = ex.evaluate(ex.parse(c.exact, "exact", constants=consts, condition=False), mesh.points, key="exact")
    return u, name, probes, exact, mesh


def _run_geometry_levels(c: Case, base: Path, result: Result, progress=None) -> Result:
    """The levels of a geometry problem into ``result``: the field per vertex, its nodal
    errors against ``exact`` (rmse, max), VTU/PNG output as for the other problems."""
    element = geometry_element(c)
    levels = mesh_levels(c, base)
    for i, (label, load) in enumerate(levels):
        if progress:
            progress(i, len(levels), label)
        t0 = time.perf_counter()
        mesh = load()
        t_mesh = time.perf_counter() - t0
        t0 = time.perf_counter()
        try:
            u, field_name, probes, exact, mesh = geometry_level(c, mesh, element)
        except PolyfemError as exc:
            raise type(exc)(f"{label}: {exc}") from None
        errors = {}
        if exact is not None:
            e = u - exact
            errors = {"rmse": float(np.sqrt(np.mean(e**2))), "max": float(np.abs(e).max())}
        result.levels.append(LevelResult(
            label=label, mesh=mesh, n_dofs=mesh.n_vertices, h=mesh.mean_edge_length, u=u,
            dof_positions=mesh.points, errors=errors, timings={"mesh": t_mesh, "solve": time.perf_counter() - t0},
            exact=exact, vertex_dofs=np.arange(mesh.n_vertices), probes=probes, field=field_name))
    if progress:
        progress(len(levels), len(levels), "done")
    return result


def geometry_element(c: Case):
    """The element of a geometry problem: an element spec, or the name of an operator
    without a weak form (uniform, mean_value; "cotan" is p1)."""
    name, params = c.element_name_params()
    if name in geo.OPERATOR_NAMES:
        if params:
            raise CaseError(f"element: {name} has no parameters")
        if c.problem not in ("editing", "parameterization"):
            raise CaseError(f"element: {name} has no weak form; problem {c.problem} needs an element (cotan/p1, "
                            "idt, vr, diamond, ...)")
        return name
    if name == "cotan":
        name = "p1"
    try:
        return get_element(name, **params)
    except ElementError as exc:
        raise CaseError(f"element: {exc}") from None


def _run_levels(c: Case, base: Path, result: Result, progress=None) -> Result:
    """The levels of a problem into ``result`` (level by level: a failing level keeps the
    finished ones)."""
    problem = build_problem(c)
    element = build_element(c)
    levels = mesh_levels(c, base)
    total = len(levels)
    for i, (label, load) in enumerate(levels):
        if progress:
            progress(i, total, label)
        t0 = time.perf_counter()
        part = _level_part(c, base, i, load) if c.solver.method == "petsc" else None
        mesh = load() if part is None else part.mesh
        t_mesh = time.perf_counter() - t0
        try:
            if i == 0:
                _warn_lumped(c, get_element(element, mesh))
            if part is not None:
                settings = distributed.PetscSettings(c.solver.ksp, c.solver.pc, c.solver.petsc_options or "",
                                                     c.solver.tol)
                solve = distributed_eigen.eigen_part if isinstance(problem, Eigen) else \
                    distributed_mixed.mixed_part if getattr(problem, "mixed", False) else distributed.solve_part
                sol = solve(problem, part, element, settings)
            else:
                sol = problem.solve(mesh, element, solver=c.solver.method, tol=c.solver.tol)
        except PolyfemError as exc:
            raise type(exc)(f"{label}: {exc}") from None
        layout = element.layout(mesh)
        if i == 0 and isinstance(problem, Elasticity):
            lam, mu = problem.lame(mesh)
            given = {k: v for k, v in problem.material.items() if v is not None and k != "plane"}
            # JSON has no infinity: an incompressible material (nu = 0.5) has lambda null
            result.material = {"law": problem.law(mesh), **given, "lambda": lam if np.isfinite(lam) else None, "mu": mu,
                               "formulation": problem.formulation,
                               **({"bubbles": uses_bubbles(mesh, problem.bubbles)} if problem.mixed else {})}
        split = part is not None and part.parts > 1
        probes = _part_probes(c, element, part, sol) if split else _probes(c, element, mesh, sol, label)
        cells = problem.cell_stresses(mesh, element, sol.u, pressure=sol.info.get("pressure")) \
            if isinstance(problem, Elasticity) else {}
        timings = {"mesh": t_mesh, **sol.timings}
        result.levels.append(LevelResult(
            label=label, mesh=mesh, n_dofs=sol.n_dofs, h=sol.info["h"] if split else mesh.mean_edge_length, u=sol.u,
            dof_positions=sol.dof_positions, errors=sol.errors, timings=timings, exact=sol.exact,
            solver=sol.solver, vertex_dofs=layout.vertex_dofs,
            eigenvalues=sol.info.get("eigenvalues"), analytic=sol.info.get("analytic"),
            analytic_kind=sol.info.get("analytic_kind"),
            modes=sol.info.get("eigenvectors"), quadratic=None if split else _quadratic_fields(problem, element, mesh, sol),
            probes=probes, cell_data=cells, pressure=_vertex_pressure(sol, mesh), ranks=sol.info.get("ranks", 1),
            part=part if split else None))
    if progress:
        progress(total, total, "done")
    return result
