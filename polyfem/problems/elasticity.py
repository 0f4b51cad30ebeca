"""Linear elasticity −div σ(u) = f, σ = λ tr(ε) I + 2 μ ε (in 2D plane strain, or plane stress
with λ* = 2λμ/(λ + 2μ))."""

from __future__ import annotations

import numpy as np
import sympy

from polyfem import expressions as ex
from polyfem.assembly import MATERIAL_KEYS, elasticity, lame_parameters, law_name
from polyfem.errors import CaseError, ElementError, SolverError
from polyfem.problems.base import PROBLEM_KEYS, LinearProblem
from polyfem.suggest import hint


class Elasticity(LinearProblem):
    """Displacement problem with Dirichlet displacement and Neumann traction (σ n) parts.

    Parameters
    ----------
    exact : list of d expressions, optional
        Manufactured displacement; body force −div σ(u) and tractions are derived.
    body_force : list of d expressions, optional (without exact; default 0)
    E, nu or lmbda, mu : material
    plane : "strain" (default) or "stress": the 2D law (:func:`polyfem.lame_parameters`)
    constants : mapping name -> number, optional
        Names usable in every expression (:func:`polyfem.expressions.constants`).
    dirichlet, neumann, rhs_mode : as for :class:`~polyfem.problems.poisson.Poisson`;
        Neumann values are traction vectors (may use nx, ny, nz).
    """

    def __init__(self, exact=None, body_force=None, E=None, nu=None, lmbda=None, mu=None, plane=None,
                 constants=None, **kw):
        unknown = [k for k in kw if k not in PROBLEM_KEYS]
        if unknown:
            raise CaseError(f"Elasticity: unknown keyword {unknown[0]!r}{hint(unknown[0], MATERIAL_KEYS + PROBLEM_KEYS)}"
                            " (the material is E, nu or lmbda, mu and plane='strain' | 'stress')")
        try:
            lame_parameters(E, nu, lmbda, mu, plane=plane, dim=2)  # checks the values; the law needs the mesh
        except ElementError as exc:
            raise CaseError(str(exc)) from None
        self.material = dict(E=E, nu=nu, lmbda=lmbda, mu=mu, plane=plane)
        consts = ex.constants(constants)
        ex_ = None if exact is None else [ex.parse(e, f"exact[{i}]", constants=consts)
                                          for i, e in enumerate(_as_list(exact, "exact"))]
        bf = None if body_force is None else [ex.parse(e, f"body_force[{i}]", constants=consts)
                                              for i, e in enumerate(_as_list(body_force, "body_force"))]
        super().__init__(exact=ex_, source=bf, constants=consts, **kw)

    def lame(self, mesh) -> tuple[float, float]:
        """(λ, μ) of the law used on ``mesh`` (plane strain or stress in 2D, 3D)."""
        try:
            return lame_parameters(**self.material, dim=mesh.dim)
        except ElementError as exc:
            raise CaseError(str(exc)) from None

    def law(self, mesh) -> str:
        """'plane strain', 'plane stress' or '3D'."""
        return law_name(mesh.dim, self.material["plane"])

    @staticmethod
    def ncomp_of(mesh):
        return mesh.dim

    def _check_dim(self, mesh):
        if mesh.kind == "surface":
            raise CaseError("elasticity needs a planar (plane strain) or volume mesh, not a surface")
        self.lame(mesh)
        for name, v in (("exact", self.exact), ("body_force", self.source)):
            if v is not None and len(v) != mesh.dim:
                raise CaseError(f"{name}: a {mesh.dim}D mesh needs {mesh.dim} components, got {len(v)}")

    def operator(self, mesh, element):
        self._check_dim(mesh)
        lam, mu = self.lame(mesh)
        return elasticity(mesh, element, lmbda=lam, mu=mu)

    def sources(self, mesh):
        if self.exact is not None:
            return ex.body_force(self.exact, *self.lame(mesh))
        if self.source is not None:
            return self.source
        return [sympy.Integer(0)] * mesh.dim

    def fluxes(self, mesh):
        _, sig = ex.strain_stress(self.exact, *self.lame(mesh))
        nrm = (ex.NX, ex.NY, ex.NZ)
        d = mesh.dim
        return [sum(sig[i][j] * nrm[j] for j in range(d)) for i in range(d)]

    def near_null(self, mesh, positions, free):
        """Rigid body modes (AMG near-null space) restricted to the free DoFs."""
        return np.ascontiguousarray(self.rigid_modes(mesh, positions)[free])

    def check_kernel(self, mesh, positions, fixed, labels, ncomp):
        """A rigid motion that vanishes at every fixed DoF of a piece makes the system
        singular (e.g. a single pinned point leaves the rotation about it free)."""
        B = self.rigid_modes(mesh, positions - positions.mean(axis=0))
        for comp in range(ncomp):
            on = fixed & (labels == comp)
            s = np.linalg.svd(B[on], compute_uv=False) if on.any() else np.zeros(0)
            rank = int(np.sum(s > 1e-10 * max(1.0, s.max(initial=0.0))))
            if rank < B.shape[1]:
                dof = int(np.flatnonzero(labels == comp)[0]) // mesh.dim
                raise SolverError(
                    f"the system is singular: the Dirichlet conditions on the part of the mesh containing vertex {dof} "
                    f"fix only {rank} of the {B.shape[1]} rigid motions (translations and rotations); clamp a "
                    "boundary segment or more points so that no rigid motion is left free"
                )

    @staticmethod
    def rigid_modes(mesh, positions):
        """(n·d, 3 or 6) translations and infinitesimal rotations at the DoF positions."""
        d = mesh.dim
        n = len(positions)
        x = positions
        modes = []
        for i in range(d):
            m = np.zeros((n, d))
            m[:, i] = 1
            modes.append(m)
        rots = [(0, 1)] if d == 2 else [(0, 1), (1, 2), (0, 2)]
        for i, j in rots:
            m = np.zeros((n, d))
            m[:, i] = -x[:, j]
            m[:, j] = x[:, i]
            modes.append(m)
        return np.stack([m.reshape(-1) for m in modes], axis=1)


def _as_list(v, key):
    if isinstance(v, (list, tuple)):
        return list(v)
    raise CaseError(f"{key}: a displacement needs a list of components, e.g. ['0.1*x', '0']")
