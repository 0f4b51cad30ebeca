"""Linear elasticity −div σ(u) = f, σ = λ tr(ε) I + 2 μ ε (in 2D plane strain, or plane stress
with λ* = 2λμ/(λ + 2μ))."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from polyfem.assembly import (MATERIAL_KEYS, cell_gradients, elasticity, elasticity_by_cell, energy_error, lame_parameters, law_name,
                              resolve)
from polyfem.errors import CaseError, ElementError, SolverError
from polyfem.mixed import (bubble_blocks, bubble_load, cell_bubbles, cell_means, condense_bubbles, divergence,
                           pressure_mass, pressure_space, uses_bubbles)
from polyfem.mesh.cache import park
from polyfem.problems.base import PROBLEM_KEYS, LinearProblem, Solution, vertex_space, warn_zero_data
from polyfem.problems.tagged import cell_regions
from polyfem.solvers import solve_saddle
from polyfem.sparse import principal_submatrix
from polyfem.lazy import lazy_module
from polyfem.suggest import hint

ex = lazy_module("polyfem.expressions")  # loaded with the first expression (start-up time)
sympy = lazy_module("sympy")  # loaded with the first expression (start-up time)


@dataclass
class MixedSystem:
    """The mixed (u–p) system of :meth:`Elasticity.mixed_system`, before the solve:

        [A   Bᵀ] [u]   [b ]
        [B  −C ] [p] = [g0]

    with ``u`` the Dirichlet values at the ``fixed`` DoFs (interleaved displacement DoFs),
    ``P`` the :class:`~polyfem.mixed.PressureSpace`, ``Mp`` its mass, ``red`` the condensed
    bubbles (:class:`~polyfem.mixed.Condensed`, or None), ``inv_lam`` = 1/λ (0 at λ = inf)
    and ``mu``."""

    A: object
    B: object
    C: object
    b: np.ndarray
    g0: np.ndarray
    u: np.ndarray
    fixed: np.ndarray
    P: object
    Mp: object
    red: object
    inv_lam: float
    mu: float

FORMULATIONS = ("displacement", "mixed")


#: the names of the stress components (2D and 3D), in the order of :meth:`Elasticity.cell_stresses`
STRESS_COMPONENTS = {2: ["XX", "YY", "XY"], 3: ["XX", "YY", "ZZ", "XY", "YZ", "XZ"]}


class Elasticity(LinearProblem):
    source_key = "body_force"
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
    formulation : "displacement" (default) or "mixed"
        "mixed": displacement u and pressure p = λ div u as unknowns (u–p), with the
        quadratic element's stable pair (:mod:`polyfem.mixed`): free of volumetric locking
        and valid at ν = 1/2 (λ = inf). The pressure is ``solution.info["pressure"]``.
    exact_pressure : expression, optional
        The pressure p = λ div u of ``exact`` (checked against it where λ is finite); needed
        by the mixed formulation at ν = 1/2, where it cannot be derived (σ = 2μ ε(u) + p I
        gives the body force and tractions).
    bubbles : bool, optional
        With the mixed formulation: enrich the displacement with the cell bubbles of
        :func:`polyfem.mixed.cell_bubbles` (polygons and polyhedra; condensed cell by
        cell), which make the pair stable where cells have all or all but one vertex
        clamped. Default: on volume meshes, where the pair without them has spurious or
        weak pressure modes (docs/locking.md), off on planar ones, where it is stable and
        the bubbles cost displacement accuracy. The outputs are the quadratic element's
        part of the displacement (the bubbles vanish at its DoFs);
        ``solution.info["bubbles"]`` holds their coefficients (n_bubbles, d).
    dirichlet, neumann, rhs_mode : as for :class:`~polyfem.problems.poisson.Poisson`;
        Neumann values are traction vectors (may use nx, ny, nz).
    """

    def __init__(self, exact=None, body_force=None, E=None, nu=None, lmbda=None, mu=None, plane=None,
                 constants=None, formulation=None, exact_pressure=None, bubbles=None, regions=None, **kw):
        unknown = [k for k in kw if k not in PROBLEM_KEYS]
        if unknown:
            keys = MATERIAL_KEYS + PROBLEM_KEYS + ("formulation", "bubbles")
            raise CaseError(f"Elasticity: unknown keyword {unknown[0]!r}{hint(unknown[0], keys)}"
                            " (the material is E, nu or lmbda, mu and plane='strain' | 'stress')")
        if formulation not in (None,) + FORMULATIONS:
            raise CaseError(f"formulation must be 'displacement' or 'mixed', got {formulation!r}"
                            f"{hint(str(formulation), FORMULATIONS)}")
        self.formulation = formulation or "displacement"
        if bubbles is not None and self.formulation != "mixed":
            raise CaseError("bubbles: enrich the displacement of formulation: mixed (not of the displacement formulation)")
        if bubbles not in (None, True, False):
            raise CaseError(f"bubbles must be true or false, got {bubbles!r}")
        self.bubbles = bubbles
        #: cell tag (name or id) -> dict(E, nu, lmbda, mu): the material of tagged regions
        self.regions = dict(regions) if regions else None
        has_default = any(v is not None for v in (E, nu, lmbda, mu))
        if self.regions is not None:
            if exact is not None or self.mixed:
                raise CaseError("material.regions: " + ("an exact solution needs one material (give body_force and "
                                                        "boundary values instead)" if exact is not None else
                                                        "formulation: mixed takes one material"))
            for name, r in self.regions.items():
                try:
                    lame_parameters(**r, plane=plane, dim=2)
                except ElementError as exc:
                    raise CaseError(f"material.regions.{name}: {str(exc).removeprefix('material: ')}") from None
        try:  # checks the values; the law needs the mesh
            lam = lame_parameters(E, nu, lmbda, mu, plane=plane, dim=2, incompressible=self.mixed)[0] \
                if has_default or self.regions is None else 0.0
        except ElementError as exc:
            raise CaseError(str(exc)) from None
        if exact_pressure is not None and exact is None:
            raise CaseError("exact_pressure: goes with an exact displacement (its pressure)")
        if math.isinf(lam) and exact is not None and exact_pressure is None and plane != "stress":
            raise CaseError("material: nu = 0.5 with an exact displacement: the pressure of an incompressible solution "
                            "is not derived from it; give exact_pressure, use nu < 0.5, or body_force instead of exact")
        self.material = dict(E=E, nu=nu, lmbda=lmbda, mu=mu, plane=plane)
        consts = ex.constants(constants)
        ex_ = None if exact is None else [ex.parse(e, f"exact[{i}]", constants=consts, condition=False)
                                          for i, e in enumerate(_as_list(exact, "exact"))]
        regions_f = None
        if isinstance(body_force, dict):  # a body force per cell tag: {tag: [components]}
            regions_f = {k: [ex.parse(e, f"body_force.{k}[{i}]", constants=consts, condition=False)
                             for i, e in enumerate(_as_list(v, f"body_force.{k}"))] for k, v in body_force.items()}
            body_force = None
        bf = None if body_force is None else [ex.parse(e, f"body_force[{i}]", constants=consts, condition=False)
                                              for i, e in enumerate(_as_list(body_force, "body_force"))]
        super().__init__(exact=ex_, source=bf, constants=consts, **kw)
        self.source_regions = regions_f
        self.exact_pressure = None if exact_pressure is None else ex.parse(exact_pressure, "exact_pressure",
                                                                           constants=consts, condition=False)
        if self.exact_pressure is not None:  # before a mesh exists (validate): a cloud about the origin
            d = len(self.exact)
            pts = np.random.default_rng(0).uniform(-1.0, 1.0, (64, d)) * np.logspace(-1, 2, 64)[:, None]
            self._check_exact_pressure(d, pts, skip_undefined=True)

    @property
    def mixed(self) -> bool:
        return self.formulation == "mixed"

    def lame(self, mesh) -> tuple[float, float]:
        """(λ, μ) of the law used on ``mesh`` (plane strain or stress in 2D, 3D); λ = inf for
        an incompressible material (ν = 1/2, mixed formulation)."""
        try:
            return lame_parameters(**self.material, dim=mesh.dim, incompressible=self.mixed)
        except ElementError as exc:
            raise CaseError(str(exc)) from None

    def cell_lame(self, mesh) -> tuple[np.ndarray, np.ndarray]:
        """(λ, μ) of every cell (n_cells,): the material of its region (``regions``), the
        other cells the case's E, nu (or lmbda, mu)."""
        plane = self.material["plane"]
        has_default = any(self.material[k] is not None for k in ("E", "nu", "lmbda", "mu"))
        owner = cell_regions(mesh, self.regions, "material.regions", has_default)
        pairs = [lame_parameters(**r, plane=plane, dim=mesh.dim) for r in self.regions.values()]
        pairs.append(lame_parameters(**self.material, dim=mesh.dim) if has_default else (0.0, 0.0))
        table = np.array(pairs)  # row −1: the other cells
        return table[owner, 0], table[owner, 1]

    def law(self, mesh) -> str:
        """'plane strain', 'plane stress' or '3D'."""
        return law_name(mesh.dim, self.material["plane"])

    @staticmethod
    def ncomp_of(mesh):
        return mesh.dim

    def _check_dim(self, mesh):
        if mesh.kind == "surface":
            raise CaseError("elasticity needs a planar (plane strain) or volume mesh, not a surface")
        if self.regions is None:
            self.lame(mesh)
        for name, v in (("exact", self.exact), ("body_force", self.source)):
            if v is not None and len(v) != mesh.dim:
                raise CaseError(f"{name}: a {mesh.dim}D mesh needs {mesh.dim} components, got {len(v)}")

    def operator(self, mesh, element):
        self._check_dim(mesh)
        if self.regions is not None:
            try:
                return elasticity_by_cell(mesh, element, *self.cell_lame(mesh))
            except ElementError as exc:
                raise CaseError(str(exc)) from None
        lam, mu = self.lame(mesh)
        return elasticity(mesh, element, lmbda=lam, mu=mu)

    def sources(self, mesh):
        if self.exact is not None:
            return ex.body_force(self.exact, *self.lame(mesh), pressure=self.exact_pressure)
        if self.source is not None:
            return self.source
        return [sympy.Integer(0)] * mesh.dim

    def pressure_of_exact(self, mesh):
        """The exact pressure: ``exact_pressure``, else λ div u of the exact displacement
        (None without an exact solution or at λ = inf without ``exact_pressure``)."""
        if self.exact_pressure is not None:
            return self.exact_pressure
        lam, _ = self.lame(mesh)
        if self.exact is None or math.isinf(lam):
            return None
        return lam * self._exact_divergence(mesh.dim)

    def _exact_divergence(self, dim):
        return sum(sympy.diff(self.exact[i], ex.COORDS[i]) for i in range(dim))

    def fluxes(self, mesh):
        _, sig = ex.strain_stress(self.exact, *self.lame(mesh), pressure=self.exact_pressure)
        nrm = (ex.NX, ex.NY, ex.NZ)
        d = mesh.dim
        return [sum(sig[i][j] * nrm[j] for j in range(d)) for i in range(d)]

    def gradient_errors(self, mesh, el, U, keep=None, pressure_error=None) -> dict:
        """The linear problems' squared norms and ``energy``: ∫ σ(u − u_h) : ε(u − u_h); for
        the mixed formulation (``pressure_error`` = ‖p − p_h‖²) the energy of the u–p form,
        ∫ 2μ ε(u − u_h) : ε(u − u_h) + ‖p − p_h‖² / λ, which stays bounded as λ → inf."""
        out = super().gradient_errors(mesh, el, U, keep=keep)
        grads = self.exact_gradient_functions(mesh)
        lam, mu = self.lame(mesh)
        if pressure_error is None:
            total = energy_error(mesh, el, U, grads, lam, mu, keep=keep)
        else:
            total = energy_error(mesh, el, U, grads, 0.0, mu, keep=keep)
            if total is not None and not math.isinf(lam):
                total += pressure_error / lam
        if total is not None:
            out["energy"] = total
        return out

    # -- the mixed (u–p) formulation --------------------------------------------------------
    def solve(self, mesh, element, solver: str = "auto", tol: float = 1e-10, dry: bool = False) -> Solution | None:
        if not self.mixed:
            self._check_exact_pressure(mesh.dim, mesh.points)
            return super().solve(mesh, element, solver=solver, tol=tol, dry=dry)
        return self._solve_mixed(mesh, resolve(mesh, element), solver, tol, dry)

    def _solve_mixed(self, mesh, el, solver, tol, dry=False) -> Solution | None:
        """Find (u, p) with 2μ (ε(u), ε(v)) + (p, div v) = ℓ(v) and (div u, q) − (p, q)/λ = 0
        for all (v, q) (e.g. Boffi, Brezzi & Fortin 2013, §8.12; Hughes, The Finite Element
        Method, §4.3), so that σ = 2μ ε(u) + p I. At λ = inf the pressure block vanishes and
        p is fixed up to a constant when the whole boundary is clamped: it is then pinned at
        one DoF and shifted to zero mean (to the exact pressure's mean when there is one)."""
        c = mesh.dim
        timings = {}
        t0 = time.perf_counter()
        ms = self.mixed_system(mesh, el)
        A, B, C, b, g0, u, fixed, P, Mp, red, inv_lam, mu = (ms.A, ms.B, ms.C, ms.b, ms.g0, ms.u, ms.fixed, ms.P,
                                                              ms.Mp, ms.red, ms.inv_lam, ms.mu)
        layout = el.layout(mesh)
        n, pos = layout.n_dofs, layout.positions
        free = np.flatnonzero(~fixed)
        timings["assembly"] = time.perf_counter() - t0
        warn_zero_data(b, u, fixed)
        t1 = time.perf_counter()
        ud = np.where(fixed, u, 0.0)
        Bf = B[:, free].tocsr()
        g = g0 - B @ ud
        keep = np.arange(P.n)
        m1 = np.asarray(Mp.sum(axis=1)).ravel()
        pinned = inv_lam == 0.0 and self._pressure_free_constant(Bf)
        if pinned:
            # the constant pressure is in the kernel: the boundary data must keep the volume
            flux = g.sum()
            if abs(flux) > 1e-9 * max(np.abs(g).sum(), 1e-300) and abs(flux) > 1e-12 * m1.sum():
                raise SolverError(f"the prescribed displacements change the volume of the incompressible body "
                                  f"(∫ u·n = {-flux:.3g} over the boundary): no solution with nu = 0.5")
            keep = keep[1:]
            Bf, C, g = Bf[keep], C[keep][:, keep], g[keep]
        if dry:  # validate: everything above is what run checks before the solve
            return None
        Af = principal_submatrix(A, free)
        f = b[free] - (A @ ud)[free]
        schur = (0.5 / mu + inv_lam) * Mp.diagonal()[keep]
        park(mesh)  # the mesh's cache waits in a file during the solve (LinearProblem.solve)
        (x, p), info = solve_saddle(Af, Bf, C, f, g, schur, method=solver, tol=tol, dim=mesh.tdim,
                                    near_null=self.near_null(mesh, pos, free), coarse=vertex_space(mesh, layout, c, free))
        u[free] = x
        pressure = np.zeros(P.n)
        pressure[keep] = p
        p_exact = self.pressure_of_exact(mesh)
        p_nodal = None if p_exact is None else ex.evaluate(p_exact, P.positions, key="exact_pressure")
        if pinned:  # the mean of the exact pressure, else zero
            want = 0.0 if p_nodal is None else (m1 @ p_nodal) / m1.sum()
            pressure += want - (m1 @ pressure) / m1.sum()
        bubble_values = np.zeros(0) if red is None else red.bubbles(u, pressure)
        timings["solve"] = time.perf_counter() - t1
        U = u.reshape(n, c)
        sol = Solution(U, n * c + P.n, pos, timings=timings, solver=f"{info.method} (u-p)", n_dirichlet=int(fixed.sum()),
                       info={"iterations": info.iterations, "residual": info.residual, "pressure": pressure,
                             "pressure_space": P, "pressure_dofs": P.n, "bubbles": bubble_values.reshape(-1, c)})
        if self.exact is not None:
            sol.exact = self._nodal_exact(pos, c)
            e = pressure - p_nodal
            ep = max(float(e @ (Mp @ e)), 0.0)
            sol.errors = self._errors(mesh, el, U, sol.exact.reshape(n, c), pressure_error=ep)
            sol.errors["pressure_l2"] = float(np.sqrt(ep))
        return sol

    def mixed_system(self, mesh, el, part: bool = False) -> "MixedSystem":
        """The u–p system of the mixed formulation on ``mesh`` before the solve: the
        deviatoric block A, the divergence B, C = M_p/λ, the loads, the cell bubbles
        condensed, the boundary conditions. ``part`` (a rank's part of a distributed mesh):
        a part may have no Dirichlet DoF of its own (the whole system is checked by the
        distributed solve)."""
        self._check_dim(mesh)
        self._check_exact_pressure(mesh.dim, mesh.points)
        lam, mu = self.lame(mesh)
        inv_lam = 0.0 if math.isinf(lam) else 1.0 / lam
        c = mesh.dim
        try:
            P = pressure_space(mesh, el)
        except ElementError as exc:
            raise CaseError(str(exc)) from None
        A = elasticity(mesh, el, lmbda=0.0, mu=mu)  # the deviatoric part 2μ ε : ε
        B = divergence(mesh, el, P)
        Mp = pressure_mass(mesh, el, P)
        C = (Mp * inv_lam).tocsr()
        layout = el.layout(mesh)
        b = self._load(mesh, el, layout, c)
        g0 = np.zeros(P.n)
        red = self._condensed_bubbles(mesh, el, P, mu, A, B, C, b)
        if red is not None:
            A, B, C, b, g0 = red.A, red.B, red.C, red.f, red.g
        b, u, fixed, _, _ = self._constrain(mesh, el, layout, c, A, b, check=not part)
        return MixedSystem(A, B, C, b, g0, u, fixed, P, Mp, red, inv_lam, mu)

    def _condensed_bubbles(self, mesh, el, P, mu, A, B, C, b):
        """The system with the element's cell bubbles condensed (:mod:`polyfem.mixed`), or
        None without bubbles (Taylor–Hood, or ``bubbles=False``)."""
        if not self.mixed or not uses_bubbles(mesh, self.bubbles) or el.samples(mesh).degree != 2:
            return None
        bb = cell_bubbles(mesh, el)
        if bb.n == 0:
            return None
        A_ub, A_bb, B_b = bubble_blocks(mesh, el, bb, P, mu=mu)
        sources = self.sources(mesh)
        if all(fi == 0 for fi in sources):
            f_b = np.zeros(bb.n * mesh.dim)
        else:
            f_b = bubble_load(mesh, el, bb, lambda pts: np.stack([ex.evaluate(fi, pts, key="body_force")
                                                                  for fi in sources], axis=1))
        return condense_bubbles(A, B, C, b, A_ub, A_bb, B_b, f_b)

    def _check_exact_pressure(self, dim, positions, skip_undefined=False):
        """A given exact pressure must be λ div u where λ is finite (else the manufactured
        problem has no solution of this formulation); ``skip_undefined``: points where an
        expression is not finite are left out (a cloud that may leave the domain)."""
        if self.exact_pressure is None:
            return
        try:
            lam, _ = lame_parameters(**self.material, dim=dim, incompressible=self.mixed)
        except ElementError as exc:
            raise CaseError(str(exc)) from None
        if self.exact_pressure is None or math.isinf(lam):
            return
        div = self._exact_divergence(dim)
        if skip_undefined:
            cols = [positions[:, i] if i < dim else np.zeros(len(positions)) for i in range(3)] + [0.0] * 3
            with np.errstate(all="ignore"):
                a = np.broadcast_to(np.asarray(ex.compiled(self.exact_pressure)(*cols), dtype=float), (len(positions),))
                b = lam * np.broadcast_to(np.asarray(ex.compiled(div)(*cols), dtype=float), (len(positions),))
            ok = np.isfinite(a) & np.isfinite(b)
            if not ok.any():
                return
            positions, a, b = positions[ok], a[ok], b[ok]
        else:
            a = ex.evaluate(self.exact_pressure, positions, key="exact_pressure")
            b = lam * ex.evaluate(div, positions, key="exact")
        if np.abs(a - b).max() > 1e-8 * max(np.abs(b).max(), np.abs(a).max(), 1e-300):
            i = int(np.argmax(np.abs(a - b)))
            raise CaseError(f"exact_pressure: {a[i]:.6g} at {np.round(positions[i], 6).tolist()} differs from "
                            f"lambda div u = {b[i]:.6g} of the exact displacement (lambda = {lam:.6g})")

    @staticmethod
    def _pressure_free_constant(Bf) -> bool:
        """Whether a constant pressure does no work on the free displacements (∫ div v = 0 for
        every free v: the whole boundary is clamped)."""
        # against the largest column: a column of round-off (a DoF whose divergence moments
        # vanish by symmetry) has a sum as large as its own size
        col = np.asarray(abs(Bf).sum(axis=0)).ravel()
        w = np.abs(np.asarray(Bf.sum(axis=0)).ravel())
        return bool(len(w) == 0 or np.all(w <= 1e-10 * max(col.max(), 1e-300)))

    def cell_stresses(self, mesh, element, U, pressure=None) -> dict:
        """Cell-wise Cauchy stress of the displacement ``U`` (n, d) from its mean gradient
        over every cell (:func:`polyfem.assembly.cell_gradients`; σ is linear in ∇u, so this
        is the cell mean of σ) and its von Mises stress. With the mixed formulation's
        ``pressure`` (:attr:`Solution.info`), σ = 2μ ε(u) + p I with the cell mean of p, and
        the result has ``pressure`` too.

        Returns
        -------
        {"stress": (n_cells, 3) [σxx, σyy, σxy] in 2D or (n_cells, 6) [σxx, σyy, σzz, σxy,
        σyz, σxz] in 3D (VTK's order of a symmetric tensor, as ParaView reads it; the names
        are :data:`STRESS_COMPONENTS`), "von_mises": (n_cells,)}. In plane strain σzz = λ tr ε enters the
        von Mises stress; in plane stress σzz = 0.
        """
        lam, mu = self.cell_lame(mesh) if self.regions is not None else self.lame(mesh)
        mu = np.reshape(mu, (-1, 1, 1)) if np.ndim(mu) else mu
        G, _ = cell_gradients(mesh, element, U)  # (nc, d, c): ∂u_c/∂x_d
        grad = np.swapaxes(G, 1, 2)  # (nc, c, d): ∂u_i/∂x_j
        eps = 0.5 * (grad + np.swapaxes(grad, 1, 2))
        tr = np.trace(eps, axis1=1, axis2=2)
        d = mesh.dim
        if pressure is not None:
            el = resolve(mesh, element)
            pm = cell_means(mesh, el, pressure_space(mesh, el), pressure)
        else:
            pm = lam * tr
        sig = 2 * mu * eps + pm[:, None, None] * np.eye(d)
        if d == 2:
            szz = pm if self.material["plane"] != "stress" else np.zeros_like(tr)
            sxx, syy, sxy = sig[:, 0, 0], sig[:, 1, 1], sig[:, 0, 1]
            syz = sxz = 0.0
            voigt = np.stack([sxx, syy, sxy], axis=1)
        else:
            sxx, syy, szz = sig[:, 0, 0], sig[:, 1, 1], sig[:, 2, 2]
            syz, sxz, sxy = sig[:, 1, 2], sig[:, 0, 2], sig[:, 0, 1]
            voigt = np.stack([sxx, syy, szz, sxy, syz, sxz], axis=1)  # VTK's symmetric-tensor order
        vm = np.sqrt(0.5 * ((sxx - syy) ** 2 + (syy - szz) ** 2 + (szz - sxx) ** 2) + 3 * (sxy**2 + syz**2 + sxz**2))
        out = {"stress": voigt, "von_mises": vm}
        if pressure is not None:
            out["pressure"] = pm
        return out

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
