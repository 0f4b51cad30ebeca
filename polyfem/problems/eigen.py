"""Generalized eigenproblem K u = λ M u of the Laplacian (−Δu = λu).

The mass is the element's lumped mass by default (the pairing of the reference tests:
row-lumped Galerkin for vr/harmonic, the diagonal polygon mass for aw11/degoes20,
Pᵀ M◇ P for diamond), or its consistent mass. On the unit sphere the computed
eigenvalues are compared with l(l+1) (multiplicity 2l+1): ``eig_rmse`` =
sqrt(Σ_{i≥1} (λ_i − λ_i^exact)² / n), the protocol of the course's sphere tests.

With ``dirichlet=True`` the boundary DoFs are removed (u = 0 there). On the unit ball the
eigenvalues are then compared with the squared zeros of the spherical Bessel functions
j_l (multiplicity 2l+1): ``eig_rmse`` = sqrt(Σ_i (λ_i − λ_i^exact)² / n), the protocol of
the course's ball test (``eig3d.csv``, 34 eigenvalues).
"""

from __future__ import annotations

import warnings

import time

import numpy as np
import scipy.sparse.linalg as spla

from polyfem.assembly import mass, resolve, stiffness
from polyfem.errors import CaseError, SolverError
from polyfem.lazy import lazy_module
from polyfem.mesh.cache import park
from polyfem.problems.base import Problem, Solution

# the exact eigenvalues of the ball only: loaded on first use (start-up of the polyfem command)
optimize = lazy_module("scipy.optimize")
special = lazy_module("scipy.special")


def sphere_eigenvalues(n: int) -> np.ndarray:
    """The n smallest eigenvalues of −Δ on the unit sphere: l(l+1), each 2l+1 times."""
    out = []
    band = 0
    while len(out) < n:
        out += [band * (band + 1)] * (2 * band + 1)
        band += 1
    return np.array(out[:n], dtype=float)


def ball_eigenvalues(n: int) -> np.ndarray:
    """The n smallest Dirichlet eigenvalues of −Δ on the unit ball: z², z a zero of the
    spherical Bessel function j_l, each 2l+1 times."""
    vals: list[float] = []
    xmax = 10.0
    while True:
        vals = []
        x = np.linspace(1e-6, xmax, int(200 * xmax))
        for band in range(int(xmax) + 1):
            f = special.spherical_jn(band, x)
            for i in np.flatnonzero(np.sign(f[:-1]) * np.sign(f[1:]) < 0):
                z = optimize.brentq(lambda t: special.spherical_jn(band, t), x[i], x[i + 1], xtol=1e-14)
                vals += [z * z] * (2 * band + 1)
        vals.sort()
        # every eigenvalue below xmax² is found; make sure the n-th one is among them
        if len(vals) >= n and vals[n - 1] < (xmax - 1.0) ** 2:
            return np.array(vals[:n])
        xmax *= 1.5


BALL_TOL = 0.06
SPHERE_TOL = 1e-3


def ball_radii(radii: np.ndarray, tol: float = BALL_TOL) -> bool:
    """Whether the radii of all boundary vertices of a volume mesh make it the unit ball:
    each within ``tol`` of 1, their mean within tol/3 (the course's hexahedral ball is
    polyhedral: its boundary radii are 0.95–1.05)."""
    return bool(len(radii) and np.all(np.abs(radii - 1) < tol) and abs(radii.mean() - 1) < tol / 3)


def is_unit_ball(mesh, tol=BALL_TOL) -> bool:
    """A volume mesh whose boundary vertices lie within ``tol`` of the unit sphere."""
    if mesh.kind != "volume" or len(mesh.boundary_vertices) == 0:
        return False
    return ball_radii(np.linalg.norm(mesh.points[mesh.boundary_vertices], axis=1), tol)


def is_unit_sphere(mesh, tol=SPHERE_TOL) -> bool:
    return (mesh.kind == "surface" and len(mesh.boundary_vertices) == 0
            and np.all(np.abs(np.linalg.norm(mesh.points, axis=1) - 1) < tol))


def spherical_harmonic_y32(points: np.ndarray) -> np.ndarray:
    """The real, orthonormal spherical harmonic of degree 3, order 2 (pole along y, as in
    the reference code): √2·15·sqrt(7/(480π))·y(z² − x²) at the normalized points."""
    p = points / np.linalg.norm(points, axis=1, keepdims=True)
    x, y, z = p.T
    return np.sqrt(2.0) * 15.0 * np.sqrt(7.0 / (480.0 * np.pi)) * y * (z * z - x * x)


def spherical_harmonic_error(mesh, element, **params) -> float:
    """The course's SH test: e = Y − M⁻¹KY / 12 for Y = Y₃² at the DoFs, error
    sqrt(eᵀMe / n) with the lumped mass (the consistent one for quadratic elements)."""
    el = resolve(mesh, element, None, **params)
    K = stiffness(mesh, el)
    M = mass(mesh, el, lumped=el.lumped_loads)
    Y = spherical_harmonic_y32(el.layout(mesh).positions)
    e = Y - spla.spsolve(M.tocsc(), K @ Y) / 12.0
    return float(np.sqrt(e @ (M @ e) / len(Y)))


class Eigen(Problem):
    """The smallest ``n_eigen`` eigenpairs; compared with the analytic spectrum on the unit sphere.

    Parameters
    ----------
    n_eigen : number of eigenvalues (including the zero one on closed surfaces)
    mass_kind : "lumped" (default) or "consistent"
    analytic : "auto" (unit sphere, or unit ball with Dirichlet, detected), "sphere", "ball" or None
    dirichlet : remove the boundary DoFs (u = 0 on the boundary); False = natural boundary
    """

    def __init__(self, n_eigen: int = 10, mass_kind: str = "lumped", analytic: str | None = "auto",
                 dirichlet: bool = False):
        if n_eigen < 1:
            raise CaseError(f"n_eigen must be positive, got {n_eigen}")
        if mass_kind not in ("lumped", "consistent"):
            raise CaseError(f"mass must be 'lumped' or 'consistent', got {mass_kind!r}")
        self.n_eigen = int(n_eigen)
        self.mass_kind = mass_kind
        if analytic not in ("auto", "sphere", "ball", None):
            raise CaseError(f"analytic must be 'auto', 'sphere', 'ball' or None, got {analytic!r}")
        self.analytic = analytic
        self.dirichlet = bool(dirichlet)

    def solve(self, mesh, element, solver: str = "auto", tol: float = 1e-10, dry: bool = False) -> Solution | None:
        el = resolve(mesh, element)
        t0 = time.perf_counter()
        K = stiffness(mesh, el)
        M = mass(mesh, el, lumped=self.mass_kind == "lumped" and el.lumped_loads)
        t1 = time.perf_counter()
        layout = el.layout(mesh)
        n_all = K.shape[0]
        free = np.arange(n_all)
        if self.dirichlet:
            bd = layout.boundary_dofs(mesh)
            if len(bd) == 0:
                raise CaseError("boundary.dirichlet: the mesh has no boundary (closed surface); use dirichlet: none")
            free = np.setdiff1d(free, bd)
            K = K[free][:, free]
            M = M[free][:, free]
        d = M.diagonal()
        if np.any(d <= 0):
            bad = int(np.flatnonzero(d <= 0)[0])
            raise SolverError(
                f"the {self.mass_kind} mass of element {el.name!r} is not positive definite (entry {bad} is {d[bad]:.3e}; "
                "negative virtual-vertex weights can do this): use another virtual_vertex or mass: consistent")
        n = K.shape[0]
        k = min(self.n_eigen, n - 1)
        if k < 1:
            raise SolverError("the mesh has too few DoFs for an eigenproblem")
        if k < self.n_eigen:
            warnings.warn(f"n_eigen: {self.n_eigen} eigenpairs asked, the system has {n} free DoFs: computing {k}")
        if dry:
            return None
        # shift-invert just below zero: K is singular on closed surfaces
        shift = -1e-3 * abs(K.diagonal()).mean() / abs(M.diagonal()).mean()
        # a few more than asked, and a generous Krylov space: eigenvalues of the sphere come in
        # clusters of 2l+1 and a cluster at the cut must not lose a member
        kk = min(n - 1, k + 8)
        ncv = min(n, max(2 * kk + 1, 5 * k))
        park(mesh)  # the mesh's cache waits in a file during the solve (LinearProblem.solve)
        try:
            vals, vecs = spla.eigsh(K.tocsc(), k=kk, M=M.tocsc(), sigma=shift, which="LM", ncv=ncv, tol=max(tol, 1e-12))
        except (RuntimeError, spla.ArpackError) as exc:
            raise SolverError(f"the eigensolver failed ({exc}); is the mass matrix positive definite?") from None
        order = np.argsort(vals)[:k]
        vals, vecs = vals[order], vecs[:, order]
        if self.dirichlet:
            full = np.zeros((n_all, vecs.shape[1]))
            full[free] = vecs
            vecs = full
        sol = Solution(vecs[:, 0], n_all, layout.positions, timings={"assembly": t1 - t0, "solve": time.perf_counter() - t1},
                       solver="arpack shift-invert")
        sol.info["eigenvalues"] = vals.tolist()
        sol.info["eigenvectors"] = vecs
        sol.n_dirichlet = n_all - len(free)
        return self.compare(sol, vals, is_unit_sphere(mesh), self.dirichlet and is_unit_ball(mesh))

    def compare(self, sol: Solution, vals: np.ndarray, sphere: bool, ball: bool) -> Solution:
        """The eigenvalues ``vals`` against the analytic spectrum (``analytic``, or with
        ``auto`` the one the mesh was detected as: ``sphere`` the unit sphere, ``ball`` the
        unit ball with Dirichlet boundary): ``analytic`` and the errors in ``sol``."""
        ball = self.analytic == "ball" or (self.analytic == "auto" and ball)
        if ball:
            if not self.dirichlet:
                raise CaseError("the unit-ball spectrum is the Dirichlet one: set boundary: {dirichlet: all}")
            exact = ball_eigenvalues(len(vals))
            sol.info["analytic"] = exact.tolist()
            sol.info["analytic_kind"] = "ball"
            sol.errors = {"eig_rmse": float(np.sqrt(np.mean((vals - exact) ** 2))),
                          "eig_max_rel": float(np.max(np.abs(vals - exact) / exact))}
            return sol
        use = self.analytic == "sphere" or (self.analytic == "auto" and not self.dirichlet and sphere)
        if use:
            sol.info["analytic_kind"] = "sphere"
            exact = sphere_eigenvalues(len(vals))
            sol.info["analytic"] = exact.tolist()
            sol.errors = {"eig_rmse": float(np.sqrt(np.sum((vals[1:] - exact[1:]) ** 2) / len(vals))),
                          "eig_max_rel": float(np.max(np.abs(vals[1:] - exact[1:]) / exact[1:])) if len(vals) > 1 else 0.0}
        return sol
