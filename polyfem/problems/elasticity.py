"""Linear elasticity −div σ(u) = f, σ = λ tr(ε) I + 2 μ ε (in 2D plane strain, or plane stress
with λ* = 2λμ/(λ + 2μ))."""

from __future__ import annotations

import numpy as np
import sympy

from polyfem import expressions as ex
from polyfem.assembly import MATERIAL_KEYS, cell_gradients, elasticity, energy_error, lame_parameters, law_name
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

    def _errors(self, mesh, el, U, Uex):
        """The linear problems' errors and ``energy``: sqrt(∫ σ(u − u_h) : ε(u − u_h))."""
        out = super()._errors(mesh, el, U, Uex)
        grads = [lambda pts, gi=gi: np.stack([ex.evaluate(gc, pts, key="exact gradient") for gc in gi], axis=1)
                 for gi in self.exact_gradients(mesh)]
        total = energy_error(mesh, el, U, grads, *self.lame(mesh))
        if total is not None:
            out["energy"] = float(np.sqrt(max(total, 0.0)))
        return out

    def cell_stresses(self, mesh, element, U) -> dict:
        """Cell-wise Cauchy stress of the displacement ``U`` (n, d) from its mean gradient
        over every cell (:func:`polyfem.assembly.cell_gradients`; σ is linear in ∇u, so this
        is the cell mean of σ) and its von Mises stress.

        Returns
        -------
        {"stress": (n_cells, 3) [σxx, σyy, σxy] in 2D or (n_cells, 6) [σxx, σyy, σzz, σyz,
        σxz, σxy] in 3D, "von_mises": (n_cells,)}. In plane strain σzz = λ tr ε enters the
        von Mises stress; in plane stress σzz = 0.
        """
        lam, mu = self.lame(mesh)
        G, _ = cell_gradients(mesh, element, U)  # (nc, d, c): ∂u_c/∂x_d
        grad = np.swapaxes(G, 1, 2)  # (nc, c, d): ∂u_i/∂x_j
        eps = 0.5 * (grad + np.swapaxes(grad, 1, 2))
        tr = np.trace(eps, axis1=1, axis2=2)
        d = mesh.dim
        sig = 2 * mu * eps + lam * tr[:, None, None] * np.eye(d)
        if d == 2:
            szz = lam * tr if self.material["plane"] != "stress" else np.zeros_like(tr)
            sxx, syy, sxy = sig[:, 0, 0], sig[:, 1, 1], sig[:, 0, 1]
            syz = sxz = 0.0
            voigt = np.stack([sxx, syy, sxy], axis=1)
        else:
            sxx, syy, szz = sig[:, 0, 0], sig[:, 1, 1], sig[:, 2, 2]
            syz, sxz, sxy = sig[:, 1, 2], sig[:, 0, 2], sig[:, 0, 1]
            voigt = np.stack([sxx, syy, szz, syz, sxz, sxy], axis=1)
        vm = np.sqrt(0.5 * ((sxx - syy) ** 2 + (syy - szz) ** 2 + (szz - sxx) ** 2) + 3 * (sxy**2 + syz**2 + sxz**2))
        return {"stress": voigt, "von_mises": vm}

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
