"""``problem: poisson``: −Δu = f with Dirichlet, Neumann or mean-value conditions
(:class:`polyfem.problems.Poisson`)."""

from __future__ import annotations

from typing import Literal

from pydantic import StrictInt, StrictStr

from polyfem.cases.problem_types.linear import (BOUNDARY_KEYS, PROBE_KEYS, LinearType, boundary_args,
                                                boundary_expressions, check_probes, listed)
from polyfem.cases.specs import Expr
from polyfem.problems import Poisson

RHS_MODE = {"rhs_mode": (Literal["lumped", "consistent", "mass"], "lumped")}


class PoissonType(LinearType):
    name = "poisson"
    summary = "-Δu = f: Dirichlet, Neumann or mean-value boundaries, errors against an exact solution"
    keys = {"exact": (Expr | None, None), "rhs": (Expr | dict[StrictStr | StrictInt, Expr] | None, None), "surface": (str | None, None),
            **RHS_MODE, **BOUNDARY_KEYS, **PROBE_KEYS}
    outputs = ("solution", "exact", "error")

    def check(self, case) -> None:
        check_probes(case, "solution", vector=False)
        if case.exact is not None and case.rhs is not None:
            raise ValueError("give exact (f is derived from it) or rhs, not both")

    def expressions(self, case):
        return listed("exact", case.exact) + listed("rhs", case.rhs) + listed("surface", case.surface) \
            + boundary_expressions(case)

    def build(self, case):
        return Poisson(exact=case.exact, rhs=case.rhs, surface=case.surface, **boundary_args(case))
