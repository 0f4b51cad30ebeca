"""``problem: eigen``: the smallest eigenpairs of K x = λ M x
(:class:`polyfem.problems.eigen.Eigen`), compared with the analytic spectra of the sphere,
the square, the cube and the ball."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from polyfem.cases.problem_types.linear import BOUNDARY_KEYS, LinearType
from polyfem.lazy import lazy_module

# loaded when first used (start-up time of the command)
distributed_eigen = lazy_module("polyfem.problems.distributed_eigen")
eigen = lazy_module("polyfem.problems.eigen")


class EigenType(LinearType):
    name = "eigen"
    summary = "K x = λ M x: the smallest eigenpairs, against the analytic spectrum where it is known"
    keys = {"n_eigen": (int | None, Field(None, ge=1, le=1000)),
            "mass": (Literal["lumped", "consistent"] | None, None), **BOUNDARY_KEYS}
    outputs = ("mode_i", "solution")

    def check(self, case) -> None:
        if "boundary" in case.model_fields_set:
            b = case.boundary
            if not isinstance(b.dirichlet, str) or b.neumann or b.constraint:
                raise ValueError("problem eigen takes boundary: {dirichlet: all} (u = 0 on the whole boundary) "
                                 "or {dirichlet: none} (natural boundary); parts, neumann and constraint do not apply")

    def build(self, case):
        dirichlet = "boundary" in case.model_fields_set and case.boundary.dirichlet == "all"
        return eigen.Eigen(n_eigen=case.n_eigen or 10, mass_kind=case.mass or "lumped", dirichlet=dirichlet)

    def check_level(self, case, problem, element, mesh, index: int) -> None:
        if index == 0 and case.solver.method == "petsc":
            distributed_eigen.slepc()  # the extra is installed
        super().check_level(case, problem, element, mesh, index)

    def distributed_solve(self, problem):
        return distributed_eigen.eigen_part
