"""A problem type from outside polyfem: -Δu + c u = f on a planar mesh, u = g on the
boundary, f and g derived from an exact solution."""

import time

import numpy as np
import scipy.sparse.linalg as spla
from pydantic import Field

import polyfem
from polyfem import expressions as ex
from polyfem.cases.problem_types import ProblemType
from polyfem.results import LevelResult


class Reaction(ProblemType):
    name = "reaction"
    summary = "-Δu + c u = f with u = exact on the boundary (a plug-in example)"
    # the schema fragment: the keys this problem adds to a case
    keys = {"exact": (str, ...), "c": (float, Field(1.0, ge=0))}
    outputs = ("solution", "exact", "error", "reaction")

    def check(self, case):
        # a key path and what to do, raised as ValueError: the schema makes it one line
        if case.c > 1e6:
            raise ValueError(f"c: {case.c} makes the mass dominate; give c <= 1e6")

    def expressions(self, case):
        return [("exact", case.exact, False)]

    def solve(self, case, problem, element, level):
        t0 = time.perf_counter()
        mesh = level.mesh
        u_exact = ex.parse(case.exact, "exact")
        f = -ex.laplacian(u_exact, mesh.dim) + case.c * u_exact
        K = polyfem.stiffness(mesh, element)
        M = polyfem.mass(mesh, element, lumped=True)
        x = polyfem.dof_positions(mesh, element)
        exact = ex.evaluate(u_exact, x, key="exact")
        b = M @ ex.evaluate(f, x, key="exact")
        fixed = mesh.boundary_vertices
        free = np.setdiff1d(np.arange(len(x)), fixed)
        A = (K + case.c * M).tocsr()
        u = exact.copy()
        u[free] = spla.spsolve(A[free][:, free].tocsc(), b[free] - A[free][:, fixed] @ exact[fixed])
        e = u - exact
        return LevelResult(label=level.label, mesh=mesh, n_dofs=len(u), h=mesh.mean_edge_length, u=u,
                           dof_positions=x, errors={"rmse": float(np.sqrt(np.mean(e**2)))},
                           timings={"mesh": level.t_mesh, "solve": time.perf_counter() - t0}, exact=exact,
                           vertex_dofs=np.arange(mesh.n_vertices),
                           extra_fields={"reaction": case.c * u})  # a point field of its own
