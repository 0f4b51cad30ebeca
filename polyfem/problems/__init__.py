"""Problems: Poisson and linear elasticity (the eigenproblem is :mod:`polyfem.problems.eigen`).

What a case's ``problem:`` names is a problem type (:mod:`polyfem.cases.problem_types`),
which builds these."""

from polyfem.lazy import lazy_names

# each name loads with its submodule when first used (start-up time)
__getattr__, __dir__ = lazy_names(__name__, {
    "base": ["BoundaryPart", "LinearProblem", "Problem", "Solution"],
    "elasticity": ["Elasticity"],
    "poisson": ["Poisson"],
})

__all__ = ["BoundaryPart", "LinearProblem", "Problem", "Solution", "Poisson", "Elasticity"]
