"""What the linear problem types (poisson, elasticity, eigen) share: the element of a case,
boundary parts, probes, the quadratic elements' P2 output, and one level's solve (serial or
on this rank's part with ``solver.method: petsc``)."""

from __future__ import annotations

import warnings

import numpy as np

from polyfem.assembly import point_interpolation, resolve
from polyfem.cases.problem_types.base import Level, ProblemType
from polyfem.cases.specs import BoundarySpec, ProbeSpec
from polyfem.elements.base import get_element
from polyfem.errors import CaseError, ElementError
from polyfem.mesh.generate.families import FAMILIES
from polyfem.problems import BoundaryPart
from polyfem.lazy import lazy_module

# loaded when first used (start-up time of the command)
mixed = lazy_module("polyfem.mixed")
distributed = lazy_module("polyfem.problems.distributed")
results = lazy_module("polyfem.results")
ex = lazy_module("polyfem.expressions")  # loaded with the first expression (start-up time)

#: the keys of the boundary (poisson, elasticity, eigen)
BOUNDARY_KEYS = {"boundary": (BoundarySpec, BoundarySpec())}
#: the probes (poisson, elasticity)
PROBE_KEYS = {"probes": (list[ProbeSpec], [])}


def boundary_parts(spec, key: str) -> list[BoundaryPart]:
    """The ``boundary.dirichlet`` / ``neumann`` parts of a case (parsed by the problem,
    with the constants)."""
    out = []
    for i, p in enumerate(spec):
        value = None if p.value is None else (p.value if isinstance(p.value, list) else [p.value])
        out.append(BoundaryPart(p.where, value, f"{key}[{i}]", p.tag))
    return out


def boundary_args(case) -> dict:
    """The keyword arguments of Poisson and Elasticity that come from ``boundary:``."""
    b = case.boundary
    dirichlet = b.dirichlet if isinstance(b.dirichlet, str) else boundary_parts(b.dirichlet, "boundary.dirichlet")
    return dict(dirichlet=dirichlet, neumann=boundary_parts(b.neumann, "boundary.neumann"),
                rhs_mode=case.rhs_mode, constraint=b.constraint, constants=case.constants)


def listed(key: str, value) -> list[tuple[str, object, bool]]:
    """(key, expression, False) of one expression key (a list: one per component; a dict:
    one per region)."""
    if value is None:
        return []
    if isinstance(value, dict):
        return [e for k, v in value.items() for e in listed(f"{key}.{k}", v)]
    if isinstance(value, list):
        return [(f"{key}[{i}]", v, False) for i, v in enumerate(value)]
    return [(key, value, False)]


def boundary_expressions(case) -> list[tuple[str, object, bool]]:
    """The ``where`` conditions and values of the boundary parts (values may use n)."""
    out = []
    for side in ("dirichlet", "neumann"):
        parts = getattr(case.boundary, side)
        if isinstance(parts, str):
            continue
        for i, p in enumerate(parts):
            k = f"boundary.{side}[{i}]"
            if p.where is not None:
                out.append((f"{k}.where", p.where, False))
            vals = [] if p.value is None else (p.value if isinstance(p.value, list) else [p.value])
            out += [(f"{k}.value", v, True) for v in vals]
    return out


def check_probes(case, want: str, vector: bool, pressure: bool = False) -> None:
    """Names unique, the field the problem's unknown (``want``), and (for generated meshes)
    the point inside the domain; a file's mesh is checked when it is read."""
    fam = FAMILIES.get(case.mesh.generate) if case.mesh.generate else None
    names = [p.name for p in case.probes]
    for i, p in enumerate(case.probes):
        key = f"probes[{i}]"
        if names.index(p.name) != i:
            raise ValueError(f"{key}.name: {p.name!r} is used twice")
        try:
            p.resolve(ex.constants(case.constants), key)
        except CaseError as exc:
            raise ValueError(str(exc)) from None
        if p.field == "pressure" and vector:
            if not pressure:
                raise ValueError(f"{key}.field: pressure is a field of formulation: mixed")
        elif p.field is not None and p.field != want:
            raise ValueError(f"{key}.field: problem {case.problem} has the field {want!r}"
                             + (" (and 'pressure' with formulation: mixed)" if vector else "")
                             + f", not {p.field!r}")
        # a vector probe takes one reference per component, or one number (its last component)
        is_vector = vector and p.field != "pressure"
        ref = p.reference
        if isinstance(ref, list) and not is_vector:
            raise ValueError(f"{key}.reference: the {p.field or want} is a scalar field; give one number, got {ref}")
        if ref is not None and not any(ref if isinstance(ref, list) else [ref]):
            raise ValueError(f"{key}.reference: the tables give the ratio to the reference; it must not be 0")
        if fam is None or case.mesh.volume_fill is not None:
            continue
        if fam.kind == "surface":
            raise ValueError(f"{key}: probes need a planar or volume mesh; {fam.name!r} is a surface")
        dim = 2 if fam.kind == "planar" else 3
        if len(p.at) != dim:
            raise ValueError(f"{key}.at: a point of the {dim}D mesh {fam.name!r} has {dim} coordinates, got {p.at}")
        if isinstance(ref, list) and len(ref) != dim:
            raise ValueError(f"{key}.reference: the displacement of the {dim}D mesh {fam.name!r} has {dim} "
                             f"components, got {len(ref)}")
        domain = case.mesh.domain.as_dict() if hasattr(case.mesh.domain, "as_dict") else None
        if not fam.contains(np.asarray(p.at, dtype=float), domain):
            raise ValueError(f"{key}.at: {p.at} is outside the domain of the mesh")


def locate_probes(case, element, mesh):
    """(E, exact): the map from DoF values to the case's probe values on ``mesh`` (see
    :func:`polyfem.assembly.point_interpolation`); CaseError naming a probe outside the mesh."""
    pts = [p.at for p in case.probes]
    for i, x in enumerate(pts):
        if len(x) != mesh.dim:
            raise CaseError(f"probes[{i}].at: a point of this {mesh.dim}D mesh has {mesh.dim} coordinates, got {x}")
        ref = case.probes[i].reference
        if isinstance(ref, list) and len(ref) != mesh.dim:
            raise CaseError(f"probes[{i}].reference: the displacement of this {mesh.dim}D mesh has {mesh.dim} "
                            f"components, got {len(ref)}")
    try:
        return point_interpolation(mesh, element, np.asarray(pts, dtype=float))
    except ElementError as exc:
        bad = next((i for i, x in enumerate(pts) if str(list(map(float, x))) in str(exc)), None)
        where = f"probes[{bad}] ({case.probes[bad].name})" if bad is not None else "probes"
        raise CaseError(f"{where}: {exc}") from None


def part_probes(case, element, part, sol) -> dict:
    """The probes of a distributed level: every rank evaluates those inside its own cells;
    the values are shared with every rank."""
    if not getattr(case, "probes", None):
        return {}
    _, MPI = distributed.petsc()
    found = {}
    for p in case.probes:
        try:
            if p.field == "pressure":  # the mixed formulation's pressure on the part
                E = mixed.pressure_interpolation(part.mesh, element, sol.info["pressure_space"], [p.at])
                found[p.name] = float((E @ sol.info["pressure"])[0])
                continue
            E, _ = point_interpolation(part.mesh, element, np.asarray([p.at], dtype=float))
        except ElementError:
            continue
        v = E @ np.asarray(sol.u)
        found[p.name] = v[0].tolist() if v.ndim == 2 else float(v[0])
    merged = {}
    for got in MPI.COMM_WORLD.allgather(found):
        for k, v in got.items():
            merged.setdefault(k, v)
    missing = [p for p in case.probes if p.name not in merged]
    if missing:
        raise CaseError(f"probes: {missing[0].name} at {missing[0].at} is outside the mesh")
    return {p.name: merged[p.name] for p in case.probes}


def probes(case, element, mesh, sol, label) -> dict:
    """The case's probes on one level: name -> float (scalar field) or list (vector)."""
    if not getattr(case, "probes", None):
        return {}
    E, exact = locate_probes(case, element, mesh)
    if not exact and label.endswith("_0"):
        warnings.warn(f"probes: element {element.name!r} has no pointwise basis; the probes use the linear "
                      "reconstruction on the fans about the cells' vertex means", stacklevel=3)
    vals = E @ np.asarray(sol.u)
    out = {p.name: (vals[i].tolist() if vals.ndim == 2 else float(vals[i])) for i, p in enumerate(case.probes)}
    on_p = [i for i, p in enumerate(case.probes) if p.field == "pressure"]
    if on_p:  # the mixed formulation's pressure, P1 on the displacement's simplices
        Ep = mixed.pressure_interpolation(mesh, element, sol.info["pressure_space"], [case.probes[i].at for i in on_p])
        for i, v in zip(on_p, Ep @ sol.info["pressure"]):
            out[case.probes[i].name] = float(v)
    return out


def quadratic_fields(problem, element, mesh, sol) -> dict | None:
    """The solution (exact solution, error; eigen: modes) on the simplices where a quadratic
    element's function is P2, or None for the other families."""
    plot = get_element(element, mesh).plot_simplices(mesh)
    if plot is None:
        return None
    points, cell_type, cells, interp = plot
    data = {}
    modes = sol.info.get("eigenvectors")
    if modes is not None:
        for i in range(min(modes.shape[1], 12)):
            data[f"mode_{i}"] = interp @ modes[:, i]
    else:
        u = interp @ np.asarray(sol.u)
        data["displacement" if u.ndim == 2 else "solution"] = u
        if "pressure" in sol.info and len(points) == len(get_element(element, mesh).samples(mesh).points):
            data["pressure"] = mixed.sample_node_values(mesh, element, sol.info["pressure_space"], sol.info["pressure"])
        if getattr(problem, "exact", None) is not None:
            exact = np.stack([ex.evaluate(e, points, key="exact") for e in problem.exact], axis=1)
            exact = exact[:, 0] if u.ndim == 1 else exact
            data["exact"], data["error"] = exact, u - exact
    return {"points": points, "cell_type": cell_type, "cells": cells, "point_data": data}


def vertex_pressure(sol, mesh):
    """The mixed formulation's pressure at the vertices (its DoFs are the vertices), or None."""
    p = sol.info.get("pressure")
    return p if p is not None and len(p) == mesh.n_vertices else None


class LinearType(ProblemType):
    """A problem type whose problem object is a :class:`polyfem.problems.Problem`
    (Poisson, Elasticity, Eigen): the serial and the distributed solve of one level, probes
    and P2 output."""

    petsc = True

    def warn_lumped(self, case, element) -> None:
        """A lumped mass asked for explicitly where the element has none for loads: say
        which mass is used instead (one line, naming the key)."""
        if element.lumped_loads:
            return
        asked = [k for k in ("rhs_mode", "mass") if k in case.model_fields_set and getattr(case, k) == "lumped"]
        for key in asked:
            warnings.warn(f"{key}: lumped: element {element.name!r} is quadratic; its lumped mass (HRZ) is not a "
                          "quadrature of the load, so the consistent mass is used", stacklevel=4)

    def check_level(self, case, problem, element, mesh, index: int) -> None:
        if index == 0:
            self.warn_lumped(case, get_element(element, mesh))
            problem.check(mesh, element)
        else:
            resolve(mesh, element)
        if getattr(case, "probes", None):
            locate_probes(case, element, mesh)
        if case.solver.method == "petsc" and index == 0:
            distributed.check_layout(get_element(element, mesh).layout(mesh))

    def distributed_solve(self, problem):
        """The function that solves ``problem`` on this rank's part."""
        return distributed.solve_part

    def cell_data(self, problem, mesh, element, sol) -> dict:
        """Per-cell fields of a level (elasticity: the stresses)."""
        return {}

    def solve(self, case, problem, element, level: Level) -> results.LevelResult:
        mesh, part = level.mesh, level.part
        if level.index == 0:
            self.warn_lumped(case, get_element(element, mesh))
        if part is not None:
            s = case.solver
            settings = distributed.PetscSettings(s.ksp, s.pc, s.petsc_options or "", s.tol)
            sol = self.distributed_solve(problem)(problem, part, element, settings)
        else:
            sol = problem.solve(mesh, element, solver=case.solver.method, tol=case.solver.tol)
        split = part is not None and part.parts > 1
        found = part_probes(case, element, part, sol) if split else probes(case, element, mesh, sol, level.label)
        return results.LevelResult(
            label=level.label, mesh=mesh, n_dofs=sol.n_dofs, h=sol.info["h"] if split else mesh.mean_edge_length,
            u=sol.u, dof_positions=sol.dof_positions, errors=sol.errors, timings={"mesh": level.t_mesh, **sol.timings},
            exact=sol.exact, solver=sol.solver, vertex_dofs=element.layout(mesh).vertex_dofs,
            eigenvalues=sol.info.get("eigenvalues"), analytic=sol.info.get("analytic"),
            analytic_kind=sol.info.get("analytic_kind"), modes=sol.info.get("eigenvectors"),
            quadratic=None if split else quadratic_fields(problem, element, mesh, sol),
            probes=found, cell_data=self.cell_data(problem, mesh, element, sol),
            pressure=vertex_pressure(sol, mesh), ranks=sol.info.get("ranks", 1), part=part if split else None,
            iterations=sol.info.get("iterations"), residual=sol.info.get("residual"))

