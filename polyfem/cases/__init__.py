"""YAML cases: the schema, the problem types, loading, validation, levels and the runner."""

from polyfem.cases.problem_types import ProblemType, problem_types, register_problem
from polyfem.cases.runner import LevelResult, Result, build_element, build_problem, load_case, mesh_levels, run
from polyfem.cases.schema import Case, parse_case

__all__ = ["Case", "parse_case", "run", "Result", "LevelResult", "load_case", "build_problem", "build_element",
           "mesh_levels", "ProblemType", "problem_types", "register_problem"]
