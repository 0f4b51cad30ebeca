"""YAML cases: the schema, the problem types, loading, validation, levels and the runner."""

from polyfem.cases.problem_types import ProblemType, problem_types, register_problem  # (a submodule's name)
from polyfem.lazy import lazy_names

# each name loads with its submodule when first used (start-up time)
__getattr__, __dir__ = lazy_names(__name__, {
    "runner": ["LevelResult", "Result", "build_element", "build_problem", "load_case", "mesh_levels", "run"],
    "schema": ["Case", "parse_case"],
})

__all__ = ["Case", "parse_case", "run", "Result", "LevelResult", "load_case", "build_problem", "build_element",
           "mesh_levels", "ProblemType", "problem_types", "register_problem"]
