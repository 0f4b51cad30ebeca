"""Problems: Poisson and linear elasticity (the eigenproblem is :mod:`polyfem.problems.eigen`).

What a case's ``problem:`` names is a problem type (:mod:`polyfem.cases.problem_types`),
which builds these."""

from polyfem.problems.base import BoundaryPart, LinearProblem, Problem, Solution
from polyfem.problems.elasticity import Elasticity
from polyfem.problems.poisson import Poisson

__all__ = ["BoundaryPart", "LinearProblem", "Problem", "Solution", "Poisson", "Elasticity"]
