"""Shared machinery of the linear problems (Poisson: 1 component, elasticity: d).

A problem owns its data as sympy expressions; :meth:`LinearProblem.solve` assembles the
operator of any element family, builds the load (lumped or consistent source, Neumann
facets), eliminates Dirichlet DoFs symmetrically, solves, and measures errors against
the exact solution when there is one. DoFs of vector problems are interleaved per node.
"""

from __future__ import annotations

import sys
import time
import warnings
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from polyfem.assembly import gradient_error, load_vector, mass, mass_norms, mass_product, resolve
from polyfem.errors import CaseError, ElementError, SolverError
from polyfem.lazy import lazy_module
from polyfem.elements import get_element
from polyfem.mesh.cache import forget, park, transient
from polyfem.problems.tagged import cell_regions, tag_ids, tagged_dofs, tagged_facets
from polyfem.sparse import components, principal_submatrix

solvers = lazy_module("polyfem.solvers")  # loaded with the first solve (start-up time of validate)
ex = lazy_module("polyfem.expressions")  # loaded with the first expression (start-up time)
sympy = lazy_module("sympy")  # loaded with the first expression (start-up time)


@dataclass
class BoundaryPart:
    """A part of the boundary: ``where`` (sympy boolean of x, y, z; None = everywhere) and
    ``value`` (list of per-component expressions; None = from the exact solution, or 0)."""

    where: object = None
    value: list | None = None
    key: str = "boundary"
    #: mesh tags (names or ids, see :mod:`polyfem.mesh.tags`) that select the part's
    #: facets; with ``where`` both must hold
    tag: object = None


def warn_zero_data(b, u, fixed) -> None:
    """A problem without a source, a load or a non-zero boundary value has u = 0: say so
    (a case that forgot its ``exact`` or ``rhs`` runs, and would print a table of zeros)."""
    if not np.any(b) and not np.any(u[fixed]):
        warnings.warn("the problem's data are all zero (no exact solution, source, load or non-zero boundary value): "
                      "the solution is u = 0", stacklevel=3)


@dataclass
class Solution:
    """One solve: DoF values ``u`` ((n,) or (n, d)), errors and timings (seconds)."""

    u: np.ndarray
    n_dofs: int
    dof_positions: np.ndarray
    errors: dict = field(default_factory=dict)
    timings: dict = field(default_factory=dict)
    exact: np.ndarray | None = None
    solver: str = ""
    n_dirichlet: int = 0
    info: dict = field(default_factory=dict)


def _where_mask(part: BoundaryPart, points, normals=None):
    if part.where is None:
        return np.ones(len(points), dtype=bool)
    v = ex.evaluate(part.where, points, normals, key=f"{part.key}.where")
    if v.dtype != bool:
        raise CaseError(f"{part.key}.where: {part.where} is not a condition (use comparisons such as 'x < 1e-9')")
    return v


def vertex_space(mesh, layout, c, free, linear=None) -> solvers.VertexSpace | None:
    """(P, rows) of the free unknowns of a quadratic layout from its free vertex unknowns (the
    coarse space of p-multigrid, :class:`polyfem.solvers.VertexSpace`); None for vertex
    layouts. ``linear``: a function returning the linear element's operator (vertex order) of
    a scalar problem, called only if the AMG solver runs."""
    V = layout.vertex_interpolation(mesh)
    if V is None:
        return None
    if c > 1:  # unknowns interleaved by component
        V = sp.kron(V, sp.identity(c), format="csr")
    vdof = layout.vertex_dofs  # the DoF of every vertex
    fine_of_coarse = (vdof[:, None] * c + np.arange(c)).ravel()
    pos = np.full(layout.n_dofs * c, -1)
    pos[free] = np.arange(len(free))
    keep = np.flatnonzero(pos[fine_of_coarse] >= 0)  # vertex unknowns that are free
    at_free = None
    if linear is not None and c == 1:  # keep: the free vertices
        at_free = lambda: linear()[keep][:, keep].tocsr()  # noqa: E731 (called only if AMG runs)
    return solvers.VertexSpace(V[free][:, keep].tocsr(), pos[fine_of_coarse[keep]], at_free)


# an operator of this many nonzeros (about 120 MB) is dropped from the mesh's cache once its
# Dirichlet-reduced copy exists: at 10⁶ cells the two side by side are a fifth of the machine
RELEASE_NNZ = 10_000_000

PROBLEM_KEYS = ("dirichlet", "neumann", "rhs_mode", "constraint", "surface")


def _parsed_parts(parts, key, constants):
    """Boundary parts with their ``where`` and ``value`` as sympy (strings and numbers are
    parsed with the constants)."""
    if isinstance(parts, (str, dict, BoundaryPart)) or \
            not all(all(hasattr(p, a) for a in ("where", "value", "key")) for p in parts):
        raise CaseError(f"{key}: expected a list of polyfem.problems.BoundaryPart(where, value), e.g. "
                        f"[BoundaryPart(where='x < 1e-9')] (got {type(parts).__name__}); in a case file "
                        f"`{key}:` takes a list of {{where:, value:}} entries")
    out = []
    for i, p in enumerate(parts):
        k = p.key if p.key != "boundary" else f"{key}[{i}]"
        where = p.where if p.where is None or isinstance(p.where, sympy.Basic) else ex.parse(p.where, f"{k}.where",
                                                                                               constants=constants,
                                                                                               condition=True)
        value = p.value
        if value is not None:
            vals = value if isinstance(value, (list, tuple)) else [value]
            value = [v if isinstance(v, sympy.Basic) else ex.parse(v, f"{k}.value", allow_normal=True, constants=constants,
                                                                    condition=False)
                     for v in vals]
        out.append(BoundaryPart(where, value, k, getattr(p, "tag", None)))
    return out


class Problem:
    """What every problem object offers: :meth:`check` (everything :meth:`solve` refuses,
    without solving: ``polyfem validate``) and :meth:`solve` (one mesh -> a
    :class:`Solution`). :class:`LinearProblem` (Poisson, Elasticity) and
    :class:`~polyfem.problems.eigen.Eigen` derive from it; the problem types of
    :mod:`polyfem.cases.problem_types` call only these two."""

    def check(self, mesh, element) -> None:
        """Everything :meth:`solve` checks, without the solve: the element on the mesh, the
        operators and loads assembled, the boundary conditions applied and every piece of
        the system constrained (``polyfem validate`` runs it on a case's first level).
        Raises what :meth:`solve` would raise before solving."""
        self.solve(mesh, element, dry=True)

    def solve(self, mesh, element, solver: str = "auto", tol: float = 1e-10, dry: bool = False) -> Solution | None:
        """The solution on ``mesh`` with ``element`` (``dry``: check only, return None)."""
        raise NotImplementedError


class LinearProblem(Problem):
    """Base class of K u = f problems; subclasses define ``ncomp``, ``operator``,
    ``sources``, ``fluxes``."""

    operator_name = "stiffness"
    #: the case key of the source (in messages)
    source_key = "rhs"

    def __init__(self, exact=None, source=None, dirichlet="all", neumann=(), rhs_mode="lumped",
                 constraint=None, surface=None, constants=None):
        if rhs_mode not in ("lumped", "consistent", "mass"):
            raise CaseError(f"rhs_mode must be 'lumped', 'consistent' or 'mass', got {rhs_mode!r}")
        if constraint not in (None, "mean"):
            raise CaseError(f"constraint must be 'mean' or absent, got {constraint!r}")
        consts = constants if constants and all(isinstance(v, sympy.Basic) for v in constants.values()) \
            else ex.constants(constants)
        self.constants = consts  # name -> sympy number, substituted into every expression
        self.exact = exact  # list of sympy expressions (one per component) or None
        self.source = source
        if isinstance(dirichlet, str):
            if dirichlet not in ("all", "none"):
                raise CaseError(f"dirichlet: 'all', 'none' or a list of BoundaryPart(where, value), got {dirichlet!r} "
                                "(a condition goes in BoundaryPart(where=...))")
        elif dirichlet is not None:
            dirichlet = _parsed_parts(dirichlet, "dirichlet", consts)
        self.dirichlet = dirichlet
        self.neumann = _parsed_parts(neumann, "neumann", consts)
        self.rhs_mode = rhs_mode
        self.constraint = constraint
        self.surface = surface
        #: cell tag (name or id) -> per-component source expressions of that region; their
        #: loads ∫ f φ are added over the region's cells (beside ``sources``)
        self.source_regions = None

    # -- hooks ----------------------------------------------------------------------------
    ncomp_of = staticmethod(lambda mesh: 1)

    def operator(self, mesh, element):  # pragma: no cover - abstract
        raise NotImplementedError

    def sources(self, mesh) -> list:
        """Per-component source expressions f (right-hand side of the strong form)."""
        raise NotImplementedError

    def fluxes(self, mesh) -> list:
        """Per-component Neumann data of the exact solution, in x, y, z, nx, ny, nz."""
        raise NotImplementedError

    def exact_gradients(self, mesh) -> list:
        """Per-component gradients of the exact solution (tangential on surfaces)."""
        dim = mesh.dim
        if mesh.kind == "surface" and self.surface is not None:
            return [ex.tangential_gradient(u, self.surface) for u in self.exact]
        return [ex.gradient(u, dim) for u in self.exact]

    def near_null(self, mesh, positions, free):
        return None

    def check_kernel(self, mesh, positions, fixed, labels, ncomp):
        """Raise when the Dirichlet DoFs leave a null mode of the operator free (hook)."""

    # -- the solve ------------------------------------------------------------------------
    def system(self, mesh, el, part: bool = False):
        """The system before the solve: (K, b with the Neumann load, u with the Dirichlet
        values, fixed mask, shift (the mean constraint's correction, or None), free DoFs),
        unknowns interleaved by component. On a part of a mesh (a rank's cells and their
        halo) the rows of DoFs whose cells are all in the part are those of the whole mesh;
        ``part=True`` then leaves out the check that every piece has a Dirichlet DoF (a part
        may have none; the whole system is checked by the distributed solve) and the mean
        constraint (shift None)."""
        c = self.ncomp_of(mesh)
        K = self.operator(mesh, el)
        layout = el.layout(mesh)
        b = self._load(mesh, el, layout, c)
        b, u, fixed, shift, free = self._constrain(mesh, el, layout, c, K, b, check=not part)
        return K, b, u, fixed, shift, free

    def errors(self, mesh, el, U: np.ndarray, **gradient_args) -> tuple[np.ndarray, dict]:
        """(nodal exact values, errors) of a solution U (n, c) or (n,) against ``exact``;
        ``gradient_args`` go to :meth:`gradient_errors`."""
        layout = el.layout(mesh)
        c = self.ncomp_of(mesh)
        n = layout.n_dofs
        exact = self._nodal_exact(layout.positions, c)
        return exact, self._errors(mesh, el, np.asarray(U).reshape(n, c), exact.reshape(n, c), **gradient_args)

    def nodal_exact(self, mesh, el) -> np.ndarray:
        """(n_dofs, c) the exact solution at the DoF positions of ``el`` on ``mesh``."""
        layout = el.layout(mesh)
        c = self.ncomp_of(mesh)
        return self._nodal_exact(layout.positions, c).reshape(layout.n_dofs, c)

    def solve(self, mesh, element, solver: str = "auto", tol: float = 1e-10, dry: bool = False) -> Solution | None:
        el = resolve(mesh, element)
        c = self.ncomp_of(mesh)
        timings = {}
        t0 = time.perf_counter()
        layout = el.layout(mesh)
        n = layout.n_dofs
        pos = layout.positions
        K, b, u, fixed, shift, free = self.system(mesh, el)
        timings["assembly"] = time.perf_counter() - t0
        warn_zero_data(b, u, fixed)
        if dry:
            return None
        t1 = time.perf_counter()
        rhs = b[free] - (K @ np.where(fixed, u, 0.0))[free]  # the fixed columns by one product, not a slice
        # a large K is dropped from the mesh's cache (rebuilt if asked for again): the solve
        # needs A only, and when nothing else refers to K (its arrays neither), A is built in
        # K's own arrays, so that the two are never side by side in memory
        sole = K.nnz >= RELEASE_NNZ
        if sole:
            forget(mesh, K)  # the families that cache their assembled matrix
            sole = (sp.isspmatrix_csr(K) and sys.getrefcount(K) == 2 and sys.getrefcount(K.data) == 2
                    and sys.getrefcount(K.indices) == 2)
        # what the mesh's cache holds (the element's virtual points and cell data) is not read
        # by the reduction and the solve: a large cache waits in a temporary file
        # (polyfem.spill) until the errors and outputs ask for it
        park(mesh)
        A = principal_submatrix(K, free, overwrite=sole)
        del K
        x, info = solvers.solve(A, rhs, method=solver, tol=tol, dim=mesh.tdim, near_null=self.near_null(mesh, pos, free),
                               degree=el.degree, coarse=vertex_space(mesh, layout, c, free, self.linear_operator(mesh, el)),
                               overwrite=True)  # A is this call's own (built in K's arrays, or a new matrix)
        u[free] = x
        timings["solve"] = time.perf_counter() - t1
        if info.setup is not None:  # the factorization or AMG setup, part of the solve
            timings["solver_setup"] = info.setup
        if shift is not None:
            u = shift(u)
        U = u.reshape(n, c) if c > 1 else u
        sol = Solution(U, n * c, pos, timings=timings, solver=info.method, n_dirichlet=int(fixed.sum()),
                       info={"iterations": info.iterations, "residual": info.residual})
        if self.exact is not None:
            sol.exact, sol.errors = self.errors(mesh, el, u)
        return sol

    def linear_operator(self, mesh, el):
        """For a quadratic ``el`` with a linear pair (:meth:`Element.linear_pair`): a function
        returning this problem's operator of the linear element on ``mesh`` in vertex order,
        which coarsens the p-multigrid solver's vertex space. It leaves the mesh's cache as it
        was (the operator and the linear element's data are not kept). None otherwise."""
        pair = el.linear_pair()
        if pair is None:
            return None

        def build():
            with transient(mesh):
                lin = get_element(pair[0], mesh, **pair[1])
                K = self.operator(mesh, lin)
                vd = lin.layout(mesh).vertex_dofs
            return K if np.array_equal(vd, np.arange(len(vd))) else K[vd][:, vd]

        return build

    def _constrain(self, mesh, el, layout, c, K, b, check: bool = True):
        """The boundary conditions of the operator ``K`` and load ``b``: the Neumann load
        added, the Dirichlet values set, every piece checked to be constrained.

        Returns (b, u with the Dirichlet values, fixed mask, shift (the mean constraint's
        correction, or None), free DoF indices)."""
        fixed, ufix = self._dirichlet(mesh, layout, c, check=check)
        b = b + self._neumann(mesh, el, layout, c, fixed, check=check)
        u = np.zeros(layout.n_dofs * c)
        u[fixed] = ufix[fixed]
        if not check:
            return b, u, fixed, None, np.flatnonzero(~fixed)
        fixed, shift = self._check_constrained(K, fixed, mesh, b, el, c, layout)
        return b, u, fixed, shift, np.flatnonzero(~fixed)

    def _nodal_exact(self, pos, c):
        vals = np.stack([ex.evaluate(e, pos, key="exact") for e in self.exact], axis=1)
        return vals if c > 1 else vals[:, 0]

    def _load(self, mesh, el, layout, c):
        n = layout.n_dofs
        f = self.sources(mesh)
        b = np.zeros((n, c))
        if self.source_regions is not None:
            b += self._region_loads(mesh, el, n, c, self.source_key)
        for i, fi in enumerate(f):
            if fi == 0:
                continue
            if self.rhs_mode in ("lumped", "mass"):  # (lumped or consistent) mass x nodal source
                b[:, i] = mass_product(mesh, el, ex.evaluate(fi, layout.positions, key="rhs"),
                                       lumped=self.rhs_mode == "lumped" and el.lumped_loads)
            else:
                try:
                    b[:, i] = load_vector(mesh, el, lambda pts, fi=fi: ex.evaluate(fi, pts, key="rhs"))
                except ElementError as exc:
                    raise CaseError(str(exc)) from None
        return b.reshape(-1)

    def _region_loads(self, mesh, el, n, c, key: str = "rhs"):
        """∫ f_r φ over the cells of every region r of ``source_regions`` (the consistent load:
        a nodal source has no single value where regions meet)."""
        owner = cell_regions(mesh, self.source_regions, key, default=True)
        b = np.zeros((n, c))
        for j, (name, values) in enumerate(self.source_regions.items()):
            if len(values) != c:
                raise CaseError(f"{key}.{name}: needs {c} component(s), got {len(values)}")
            for i, fi in enumerate(values):
                if fi != 0:
                    try:
                        b[:, i] += load_vector(mesh, el, lambda pts, fi=fi: ex.evaluate(fi, pts, key=f"{key}.{name}"),
                                               cells=owner == j)
                    except ElementError as exc:
                        raise CaseError(str(exc)) from None
        return b

    def _dirichlet(self, mesh, layout, c, check: bool = True):
        """Boolean mask of fixed DoFs (interleaved) and their values. ``check=False`` (a
        rank's part): a part that selects nothing here is no error."""
        n = layout.n_dofs
        fixed = np.zeros(n * c, dtype=bool)
        vals = np.zeros(n * c)
        parts = self._dirichlet_parts()
        if not parts:
            return fixed, vals
        bd = layout.boundary_dofs(mesh)
        if len(bd) == 0 and parts and check:
            raise CaseError("boundary.dirichlet: the mesh has no boundary (closed surface); use dirichlet: none "
                            "with constraint: mean")
        pos = layout.positions[bd]
        for part in parts:
            mask = _where_mask(part, pos)
            if part.tag is not None:  # a rank's part (check=False) may have none of the tagged facets
                mask &= tagged_dofs(mesh, layout, tag_ids(mesh, part.tag, part.key, require=check), part.key,
                                    require=check)[bd]
            sel = bd[mask]
            if len(sel) == 0 and check:
                what = " and ".join(([f"the condition {part.where}"] if part.where is not None else [])
                                    + ([f"the tag {part.tag!r}"] if part.tag is not None else []))
                raise CaseError(f"{part.key}: selects no boundary DoF (check {what})")
            if part.value is None:
                values = self.exact if self.exact is not None else [sympy.Integer(0)] * c
            else:
                values = part.value
            if len(values) != c:
                raise CaseError(f"{part.key}.value: needs {c} component(s), got {len(values)}")
            for i in range(c):
                idx = sel * c + i
                fixed[idx] = True
                vals[idx] = ex.evaluate(values[i], layout.positions[sel], key=f"{part.key}.value")
        return fixed, vals

    def _dirichlet_parts(self):
        if self.dirichlet in ("none", None):
            return []
        if self.dirichlet == "all":
            return [BoundaryPart(None, None, "boundary.dirichlet")]
        return list(self.dirichlet)

    def _neumann(self, mesh, el, layout, c, fixed, check: bool = True):
        """Neumann load: explicit parts (selected at facet centroids), then (with an exact
        solution) the exact flux on the other facets."""
        n = layout.n_dofs
        b = np.zeros((n, c))
        fb = el.boundary_batches(mesh)
        if not fb:
            return b.reshape(-1)
        exact_flux = self.fluxes(mesh) if self.exact is not None else None
        # a facet whose DoFs are all fixed adds nothing that survives the elimination
        open_dof = ~fixed.reshape(n, c).all(axis=1)
        for bt in fb:
            m, r = bt.weights.shape
            cent = np.einsum("mr,mrd->md", bt.weights, bt.points) / bt.weights.sum(axis=1, keepdims=True)
            # Dirichlet claims no facet: what a facet adds to fixed DoFs is dropped by the
            # elimination, and a facet between a fixed and a free DoF is a Neumann facet
            claimed = np.zeros(m, dtype=bool)
            pts = bt.points.reshape(m * r, -1)
            nrm = bt.normals.reshape(m * r, -1)
            for part in self.neumann:
                sel = _where_mask(part, cent) & ~claimed
                if part.tag is not None:
                    sel &= tagged_facets(mesh, bt, cent, tag_ids(mesh, part.tag, part.key, require=check), part.key,
                                         require=check)
                if part.value is None and exact_flux is None:
                    raise CaseError(f"{part.key}: needs a value (there is no exact solution to derive it from)")
                values = exact_flux if part.value is None else part.value
                if len(values) != c:
                    raise CaseError(f"{part.key}.value: needs {c} component(s), got {len(values)}")
                self._add_facets(b, bt, sel, values, pts, nrm, n, part.key)
                claimed |= sel
            if exact_flux is not None:
                self._add_facets(b, bt, ~claimed & open_dof[bt.dofs].any(axis=1), exact_flux, pts, nrm, n, "exact flux")
        return b.reshape(-1)

    @staticmethod
    def _add_facets(b, bt, sel, values, pts, nrm, n, key):
        if not sel.any():
            return
        m, r = bt.weights.shape
        for i, g in enumerate(values):
            gv = ex.evaluate(g, pts, nrm, key=f"{key}.value").reshape(m, r)
            loc = np.einsum("mr,mr,mrk->mk", bt.weights[sel], gv[sel], bt.values[sel])
            b[:, i] += np.bincount(bt.dofs[sel].ravel(), loc.ravel(), minlength=n)

    def _check_constrained(self, K, fixed, mesh, b, el, c, layout):
        """Every connected piece of the system needs a Dirichlet DoF; with ``constraint:
        mean`` a free piece is pinned at one DoF and the solution shifted to the mean of the
        exact solution (0 without one)."""
        unused = np.flatnonzero(K.diagonal() == 0)
        if len(unused):
            v = int(unused[0]) // c
            raise SolverError(f"vertex {v} (at {np.round(layout.positions[v], 6).tolist()}) is used by no element "
                              f"({len(unused) // c} such vertices): remove unused vertices from the mesh")
        ncomp, labels = components(K)
        has = np.bincount(labels, fixed.astype(np.int64), minlength=ncomp) > 0
        if has.all():
            self.check_kernel(mesh, layout.positions, fixed, labels, ncomp)
            return fixed, None
        if self.constraint != "mean" or c != 1:
            bad = int(np.flatnonzero(~has)[0])
            dof = int(np.flatnonzero(labels == bad)[0])
            raise SolverError(
                f"the system is singular: the part of the mesh containing DoF {dof // c} "
                f"(at {np.round(layout.positions[dof // c], 6).tolist()}) has no Dirichlet condition, so the "
                "solution is fixed only up to a constant" + (" or rigid motion" if c > 1 else "")
                + ". Add a Dirichlet boundary part there" + (", or set constraint: mean" if c == 1 else "") + "."
            )
        fixed = fixed.copy()
        w = np.asarray(mass(mesh, el, lumped=True).sum(axis=1)).ravel()
        pins = []
        for comp in np.flatnonzero(~has):
            idx = np.flatnonzero(labels == comp)
            # make the load compatible (sum zero on the piece), as the continuous problem requires
            b[idx] -= w[idx] * b[idx].sum() / w[idx].sum()
            fixed[idx[0]] = True
            pins.append(idx)
        target = None
        if self.exact is not None:
            target = ex.evaluate(self.exact[0], layout.positions, key="exact")

        def shift(u):
            for idx in pins:
                want = (w[idx] @ target[idx]) / w[idx].sum() if target is not None else 0.0
                u[idx] += want - (w[idx] @ u[idx]) / w[idx].sum()
            return u

        return fixed, shift

    def _errors(self, mesh, el, U, Uex, **gradient_args):
        """rmse (nodal, all DoFs), l2 (nodal error in the consistent mass norm), max (nodal),
        and the norms of :meth:`gradient_errors`."""
        e = U - Uex
        pointwise = np.sqrt((e**2).sum(axis=1))
        out = {"rmse": float(np.sqrt(np.mean(pointwise**2))), "max": float(pointwise.max())}
        norms = mass_norms(mesh, el, e)  # without assembling M where the family can
        if norms is not None:
            out["l2"] = float(np.sqrt(max(norms.sum(), 0.0)))
        out |= {k: float(np.sqrt(max(v, 0.0))) for k, v in self.gradient_errors(mesh, el, U, **gradient_args).items()}
        return out

    def exact_gradient_functions(self, mesh) -> list:
        """One callable per component: (N, D) points -> (N, D) the exact solution's gradient."""
        return [lambda pts, gi=gi: np.stack([ex.evaluate(gc, pts, key="exact gradient") for gc in gi], axis=1)
                for gi in self.exact_gradients(mesh)]

    def gradient_errors(self, mesh, el, U, keep: np.ndarray | None = None) -> dict:
        """The squared error norms by the element's gradient quadrature: ``h1`` (Σ ∫ |∇(u −
        u_h)|²); none for families without basis gradients (aw11).

        Parameters
        ----------
        U : (n, c) DoF values
        keep : optional boolean mask over the entities of ``el.gradient_support`` (cells or
            facets): the integrals over their points only (one rank's share)
        """
        total = gradient_error(mesh, el, U, self.exact_gradient_functions(mesh), keep=keep)
        return {} if total is None else {"h1": total}
