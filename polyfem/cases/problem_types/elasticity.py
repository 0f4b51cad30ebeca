"""``problem: elasticity``: linear elasticity, plane strain, plane stress or 3D, in the
displacement or the mixed u–p formulation (:class:`polyfem.problems.Elasticity`)."""

from __future__ import annotations

from typing import Literal

from pydantic import StrictInt, StrictStr

import numpy as np

from polyfem.cases.problem_types.linear import (BOUNDARY_KEYS, PROBE_KEYS, LinearType, boundary_args,
                                                boundary_expressions, check_probes, listed)
from polyfem.cases.problem_types.poisson import RHS_MODE
from polyfem.cases.specs import Expr, MaterialSpec
from polyfem.elements.base import get_element
from polyfem.errors import ElementError, ExpressionError
from polyfem.mesh.generate.families import FAMILIES
from polyfem.lazy import lazy_module

# loaded when first used (start-up time of the command)
mixed = lazy_module("polyfem.mixed")
elasticity = lazy_module("polyfem.problems.elasticity")
distributed_mixed = lazy_module("polyfem.problems.distributed_mixed")
ex = lazy_module("polyfem.expressions")  # loaded with the first expression (start-up time)


class ElasticityType(LinearType):
    name = "elasticity"
    summary = "linear elasticity: plane strain / stress or 3D, displacement or mixed u–p formulation"
    keys = {"exact": (list[Expr] | Expr | None, None), "body_force": (list[Expr] | dict[StrictStr | StrictInt, list[Expr]] | None, None), **RHS_MODE,
            "material": (MaterialSpec | None, None),
            "formulation": (Literal["displacement", "mixed"], "displacement"),
            "exact_pressure": (Expr | None, None), "bubbles": (bool | None, None), **BOUNDARY_KEYS, **PROBE_KEYS}
    outputs = ("displacement", "displacement_magnitude", "exact", "error", "error_magnitude", "pressure")

    def check(self, case) -> None:
        check_probes(case, "displacement", vector=True, pressure=case.formulation == "mixed")
        m = case.material
        if m is None:
            raise ValueError("problem elasticity needs material: {E: ..., nu: ...}")
        try:
            m.resolve(ex.constants(case.constants))
        except ExpressionError as exc:
            raise ValueError(str(exc)) from None
        if m.nu == 0.5 and m.plane != "stress" and case.formulation != "mixed":
            raise ValueError("material: nu = 0.5 (incompressible) needs plane: stress or formulation: mixed")
        if m.nu == 0.5 and case.formulation == "mixed" and case.exact is not None \
                and m.plane != "stress" and case.exact_pressure is None:
            raise ValueError("material: nu = 0.5 with an exact displacement: the pressure of an incompressible "
                             "solution is not derived from it; give exact_pressure, use nu < 0.5, or body_force "
                             "instead of exact")
        if m.regions is not None and case.exact is not None:
            raise ValueError("material.regions: an exact solution needs one material (give body_force and boundary "
                             "values instead)")
        if m.regions is not None and case.formulation == "mixed":
            raise ValueError("material.regions: formulation: mixed takes one material")
        if case.exact_pressure is not None and case.exact is None:
            raise ValueError("exact_pressure: goes with an exact displacement (its pressure)")
        if case.exact is not None and not isinstance(case.exact, list):
            raise ValueError("exact: an elasticity solution is a list of components, e.g. ['0.1*x*y', '0']")
        fam = FAMILIES.get(case.mesh.generate) if case.mesh.generate else None
        if case.formulation == "mixed":
            self._check_pair(case, fam)
        elif case.bubbles is not None:
            raise ValueError("bubbles: enrich the displacement of formulation: mixed (not of the displacement "
                             "formulation)")
        if m.plane is not None and fam is not None and fam.kind == "volume":
            raise ValueError(f"material.plane: {m.plane} applies to 2D meshes; family "
                             f"{fam.name!r} is a volume mesh (the 3D law)")

    @staticmethod
    def _check_pair(case, fam):
        """formulation: mixed needs an element with a u–p pair on the mesh's kind."""
        name, params = case.element_name_params()
        try:
            spec = get_element(name)
            alias = {p.yaml: k for k, p in spec.parameters.items() if p.yaml}
            mixed.check_pair(name, {alias.get(k, k): v for k, v in params.items()},
                       None if fam is None or case.mesh.volume_fill is not None else (fam.kind,))
        except ElementError as exc:
            raise ValueError(f"element: {exc}") from None

    def expressions(self, case):
        return listed("exact", case.exact) + listed("body_force", case.body_force) \
            + listed("exact_pressure", case.exact_pressure) + boundary_expressions(case)

    def build(self, case):
        m = case.material
        regions = None if m.regions is None else {k: r.lame_args() for k, r in m.regions.items()}
        return elasticity.Elasticity(exact=case.exact, body_force=case.body_force, E=m.E, nu=m.nu, lmbda=m.lmbda, mu=m.mu,
                          plane=m.plane, formulation=case.formulation, exact_pressure=case.exact_pressure,
                          bubbles=case.bubbles, regions=regions, **boundary_args(case))

    def distributed_solve(self, problem):
        return distributed_mixed.mixed_part if problem.mixed else super().distributed_solve(problem)

    def cell_data(self, problem, mesh, element, sol) -> dict:
        return problem.cell_stresses(mesh, element, sol.u, pressure=sol.info.get("pressure"))

    def describe(self, case, problem, mesh) -> dict:
        if problem.regions is not None:
            lam, mu = problem.cell_lame(mesh)
            return {"law": problem.law(mesh), "regions": {str(k): dict(v) for k, v in problem.regions.items()},
                    "lambda": [float(lam.min()), float(lam.max())], "mu": [float(mu.min()), float(mu.max())],
                    "formulation": problem.formulation}
        lam, mu = problem.lame(mesh)
        given = {k: v for k, v in problem.material.items() if v is not None and k != "plane"}
        # JSON has no infinity: an incompressible material (nu = 0.5) has lambda null
        return {"law": problem.law(mesh), **given, "lambda": lam if np.isfinite(lam) else None, "mu": mu,
                "formulation": problem.formulation,
                **({"bubbles": mixed.uses_bubbles(mesh, problem.bubbles)} if problem.mixed else {})}

    def unknowns(self, case, dim: int) -> tuple[int, int]:
        return dim, (1 if case.formulation == "mixed" else 0)
