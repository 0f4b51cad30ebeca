"""Poisson problem −Δu = f (planar, surface: Laplace–Beltrami, volume)."""

from __future__ import annotations


from polyfem.assembly import stiffness
from polyfem.errors import CaseError
from polyfem.problems.base import PROBLEM_KEYS, LinearProblem
from polyfem.lazy import lazy_module
from polyfem.suggest import hint

ex = lazy_module("polyfem.expressions")  # loaded with the first expression (start-up time)
sympy = lazy_module("sympy")  # loaded with the first expression (start-up time)


class Poisson(LinearProblem):
    """−Δu = f with Dirichlet data on boundary parts and Neumann data (∂u/∂n) elsewhere.

    Parameters
    ----------
    exact : sympy expression or str, optional
        Manufactured solution; f = −Δu, Dirichlet values and fluxes are derived from it.
    rhs : sympy expression or str, or dict, optional
        The source f; a dict maps cell tags (names or ids) to the source of their region
        (loaded as ∫ f φ over the region's cells; cells of no listed region: 0).
        f when there is no exact solution.
    dirichlet : "all", "none" or list of BoundaryPart
    neumann : list of BoundaryPart (value: the flux ∂u/∂n, may use nx, ny, nz)
    rhs_mode : "lumped" (lumped mass × f at the DoFs) or "consistent" (∫ f φ)
    constraint : "mean" to solve problems without Dirichlet data (closed surfaces)
    constants : mapping name -> number, optional
        Names usable in every expression (:func:`polyfem.expressions.constants`).
    surface : implicit function φ (φ = 0 is the surface) for exact solutions on surface
        meshes: f = −Δ_Γ u.
    """

    def __init__(self, exact=None, rhs=None, constants=None, **kw):
        unknown = [k for k in kw if k not in PROBLEM_KEYS]
        if unknown:
            raise CaseError(f"Poisson: unknown keyword {unknown[0]!r}{hint(unknown[0], PROBLEM_KEYS)}")
        consts = ex.constants(constants)
        exact = None if exact is None else [ex.parse(exact, "exact", constants=consts, condition=False)]
        regions = None
        if isinstance(rhs, dict):  # a source per cell tag: {tag: expression}
            if exact is not None:
                raise CaseError("rhs: a source per region goes without an exact solution")
            regions = {k: [ex.parse(v, f"rhs.{k}", constants=consts, condition=False)] for k, v in rhs.items()}
            rhs = None
        source = None if rhs is None else ex.parse(rhs, "rhs", constants=consts, condition=False)
        if exact is None and source is None:
            source = sympy.Integer(0)
        surface = kw.pop("surface", None)
        surface = None if surface is None else ex.parse(surface, "surface", constants=consts, condition=False)
        super().__init__(exact=exact, source=source, surface=surface, constants=consts, **kw)
        self.source_regions = regions

    def operator(self, mesh, element):
        return stiffness(mesh, element)

    def sources(self, mesh):
        if self.exact is None:
            return [self.source]
        u = self.exact[0]
        if mesh.kind == "surface":
            if self.surface is None:
                raise CaseError("an exact solution on a surface mesh needs `surface:` (an implicit function "
                                "such as 'x^2 + y^2 + z^2 - 1') to derive f = -Δ_Γ u")
            return [-ex.laplace_beltrami(u, self.surface)]
        return [-ex.laplacian(u, mesh.dim)]

    def fluxes(self, mesh):
        g = self.exact_gradients(mesh)[0]
        nrm = (ex.NX, ex.NY, ex.NZ)
        return [sum(gi * nrm[i] for i, gi in enumerate(g))]
