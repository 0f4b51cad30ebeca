"""Problem types: what a case's ``problem:`` names, one class each, in one registry
(:func:`problem_types`) that the schema, the runner, ``validate``, the CLI and the docs read.
Plug-in packages add their own through the ``polyfem.problems`` entry point group."""

from polyfem.cases.problem_types.base import (ENTRY_POINT_GROUP, Level, ProblemType, problem_type, problem_types,
                                              register_problem, unregister_problem)
from polyfem.cases.problem_types.eigen import EigenType
from polyfem.cases.problem_types.elasticity import ElasticityType
from polyfem.cases.problem_types.geometry import GEOMETRY_TYPES, GeometryType
from polyfem.cases.problem_types.linear import LinearType
from polyfem.cases.problem_types.poisson import PoissonType

for _cls in (PoissonType, ElasticityType, EigenType, *GEOMETRY_TYPES):
    register_problem(_cls)

__all__ = ["ENTRY_POINT_GROUP", "Level", "ProblemType", "LinearType", "GeometryType", "PoissonType",
           "ElasticityType", "EigenType", "problem_type", "problem_types", "register_problem", "unregister_problem"]
