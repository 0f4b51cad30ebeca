"""``polyfem validate``: everything ``run`` checks, without solving."""

from __future__ import annotations

from pathlib import Path

from polyfem.cases.levels import checked_levels
from polyfem.cases.load import load_case, problem_list
from polyfem.cases.problem_types import problem_type
from polyfem.cases.schema import Case, parse_case
from polyfem.cases.sweep import children
from polyfem.errors import CaseError, PolyfemError
from polyfem.lazy import lazy_module

# loaded when first used (start-up time of the command)
partition = lazy_module("polyfem.mesh.partition")
distributed = lazy_module("polyfem.problems.distributed")
results = lazy_module("polyfem.results")


def check_case(case, overrides: dict | None = None) -> list[str]:
    """``polyfem validate``: everything ``run`` checks, without solving. Every mesh file of
    every level is read and validated and the element resolved on it; on the first level
    (the only one of a generated family, and of each sweep combination) the problem type
    checks what its solve would refuse
    (:meth:`~polyfem.cases.problem_types.ProblemType.check_level`: e.g. the problem
    assembled and constrained, the probes located).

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
            combo = ", ".join(f"{k}={results.value_label(v)}" for k, v in values.items())
            try:
                checked += check_one(parse_case(child), base)
            except PolyfemError as exc:
                raise type(exc)(f"sweep combination {combo}: {exc}") from None
        return checked
    return check_one(c, base)


def check_one(c: Case, base: Path) -> list[str]:
    """:func:`check_case` of one case (no sweep): every problem of every checked level is
    reported (run stops at the first)."""
    ptype = problem_type(c.problem)
    problem = ptype.build(c)
    element = ptype.element(c)
    if c.solver.method == "petsc":
        distributed.petsc()  # the extra is installed
        if c.solver.partition == "metis":
            partition.metis()
    checked = []
    problems: list[PolyfemError] = []
    for i, (label, load) in enumerate(checked_levels(c, base)):
        try:
            mesh = load()  # a file's errors name the file (as in run)
        except PolyfemError as exc:
            problems.append(exc)
            continue
        try:
            ptype.check_level(c, problem, element, mesh, i)
        except PolyfemError as exc:
            problems.append(type(exc)(f"{label}: {exc}"))
        checked.append(label)
    if len(problems) == 1:
        raise problems[0]
    if problems:
        raise CaseError(problem_list([str(p) for p in problems]))
    return checked
