"""Running cases: YAML -> problem type, meshes (levels), element -> solves -> Result.

The stages live in their own modules: :mod:`~polyfem.cases.load` (a case and everything
wrong with it that needs no mesh), :mod:`~polyfem.cases.check` (``validate``),
:mod:`~polyfem.cases.levels` (the meshes and the level loop); the problem types
(:mod:`polyfem.cases.problem_types`) build and solve. Writing the result's files is the
reports' part (:func:`polyfem.report.write_outputs`; :func:`polyfem.run` does both)."""

from __future__ import annotations

import warnings
from pathlib import Path

from polyfem.cases.check import check_case
from polyfem.cases.executors import ExecutorSpec, parse_executor, run_tasks
from polyfem.cases.levels import mesh_levels, run_levels, warn_non_finite
from polyfem.cases.load import load_case
from polyfem.cases.problem_types import problem_type
from polyfem.cases.schema import Case, parse_case
from polyfem.cases.sweep import children
from polyfem.errors import CaseError, PolyfemError
from polyfem.results import LevelResult, Result, SweepResult, SweepRun, value_label


def build_problem(case: Case):
    """The problem object of a case (its problem type's :meth:`build`)."""
    return problem_type(case.problem).build(case)


def build_element(case: Case):
    """The case's element (its problem type's :meth:`element`); YAML parameter names
    (e.g. ``lambda``) map to Python ones."""
    return problem_type(case.problem).element(case)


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
            run_levels(c, base, result, progress)
        except (PolyfemError, KeyboardInterrupt) as exc:
            # the finished levels are kept with the exception, for the caller to write
            k = len(result.levels)
            result.status = "interrupted" if isinstance(exc, KeyboardInterrupt) else "failed"
            result.failure = {"level": k, "message": str(exc) or type(exc).__name__}
            result.warnings = list(dict.fromkeys(str(w.message) for w in caught))
            exc.partial = result
            raise
        warn_non_finite(result)
    seen = []
    for w in caught:
        msg = str(w.message)
        if msg not in seen:
            seen.append(msg)
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    result.warnings = seen
    return result


__all__ = ["run", "run_in", "run_sweep", "sweep_task", "build_problem", "build_element", "check_case",
           "load_case", "mesh_levels", "Result", "LevelResult"]
