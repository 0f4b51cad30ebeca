"""Linear solvers for symmetric positive definite systems, chosen by name or ``auto``.

- ``cholmod``: sparse Cholesky of scikit-sparse (needs Debian's libsuitesparse-dev);
- ``pardiso``: Intel MKL PARDISO's sparse Cholesky through pypardiso (a dependency on
  x86-64: the wheels bring MKL), as fast as CHOLMOD on these systems
  (``scripts/bench_direct.py``, docs/performance.md);
- ``amg``: conjugate gradients preconditioned by pyamg: classical Ruge–Stüben AMG for
  scalar problems, smoothed aggregation with the rigid motions for elasticity (the fast
  choice for large 3D problems); for quadratic elements (given their vertex space) a
  p-multigrid cycle: Gauss-Seidel on the quadratic system, an AMG V-cycle on the vertex
  space (coarsened as the linear element's operator);
- ``superlu``: scipy's sparse LU, always available.

``auto`` picks AMG-CG for 3D systems above ``AMG_THRESHOLD_3D`` unknowns (and any system
above ``AMG_THRESHOLD``), else CHOLMOD when installed, else PARDISO when installed, else
SuperLU (AMG-CG instead for 3D systems above ``SUPERLU_MAX_3D`` unknowns). New backends register
with :func:`register_solver`.
"""

from __future__ import annotations

import glob
import os
import sys
import time
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from threadpoolctl import threadpool_limits

from polyfem.errors import SolverError
from polyfem.halves import SymmetricHalves
from polyfem.memory import available_memory  # noqa: F401 (re-exported: polyfem.solvers.available_memory)
from polyfem.memory import release_free_memory
from polyfem.krylov import ROUNDING, abs_row_sums, backward_error, fgmres
from polyfem.sparse import galerkin_product
from polyfem.suggest import hint

AMG_THRESHOLD_3D = 30_000
AMG_THRESHOLD = 2_000_000
AMD_ONLY = 20_000
SUPERLU_MAX_3D = 3_000
#: 2D systems up to this size go to SuperLU when CHOLMOD is not installed (docs/performance.md)
SUPERLU_SMALL = 5_000


@dataclass
class SolveInfo:
    method: str
    seconds: float = 0.0
    iterations: int | None = None
    residual: float | None = None
    extra: dict = field(default_factory=dict)
    #: seconds of the factorization or the preconditioner's setup (part of ``seconds``)
    setup: float | None = None


def _cholmod(A, b, tol, **kw):
    try:
        from sksparse.cholmod import CholmodNotPositiveDefiniteError, cholesky
    except ImportError:
        raise SolverError("solver 'cholmod' needs scikit-sparse (pip install 'polyfem[cholmod]', with Debian's libsuitesparse-dev)") from None
    # CHOLMOD's default analysis orders by AMD and, when the fill is large (3D), also by
    # METIS and keeps the better one. Below AMD_ONLY unknowns METIS's ordering takes longer
    # than the fill it saves (a 13 000-unknown 3D quadratic system: 0.39 s of ordering for a
    # factorization of 0.33 s instead of 0.50 s; docs/performance.md)
    ordering = "amd" if A.shape[0] < AMD_ONLY else "default"
    t = time.perf_counter()
    try:
        f = cholesky(A.tocsc(), ordering_method=ordering)
    except CholmodNotPositiveDefiniteError:
        raise SolverError("the system matrix is not positive definite (singular: are all components constrained?)") from None
    return f(b), {"setup": time.perf_counter() - t}


#: ‖A‖∞ ‖x‖∞ / ‖b‖∞ above this: PARDISO's solution of a singular matrix
SINGULAR = 1e15


class PardisoFactor:
    """MKL PARDISO's Cholesky factor of a symmetric positive definite ``A`` (its upper
    triangle, matrix type 2), called as ``factor(b)`` for b (n,) or (n, c). The factor
    lives in MKL's memory until this object is collected.

    Raises SolverError when A is not positive definite (PARDISO's zero pivot, error -4).
    """

    def __init__(self, A):
        try:
            from pypardiso import PyPardisoSolver
            from pypardiso.pardiso_wrapper import PyPardisoError
        except ImportError:
            raise SolverError("solver 'pardiso' needs pypardiso (pip install pypardiso; x86-64 only: it brings "
                              "Intel MKL)") from None
        self._error = PyPardisoError
        _locate_mkl()
        # size_limit_storage 0: pypardiso keeps a hash of the factorized matrix, not a copy
        self._solver = PyPardisoSolver(mtype=2, size_limit_storage=0)
        A = sp.csr_matrix(A)
        self._norm = abs_row_sums(A).max(initial=0.0)
        self._upper = sp.triu(A, format="csr")
        self._upper.sort_indices()
        try:
            self._solver.factorize(self._upper)
        except PyPardisoError as exc:
            self._solver = None
            raise SolverError("the system matrix is not positive definite (singular: are all components "
                              f"constrained?) (PARDISO: {exc.value})") from None

    def __call__(self, b):
        b = np.asarray(b, dtype=float)
        # phase 33: back-substitution with the stored factor (pypardiso's solve() would
        # first hash the whole matrix again to check that it is the factorized one)
        self._solver.set_phase(33)
        x = self._solver._call_pardiso(self._upper, np.asfortranarray(b)).reshape(b.shape)
        # PARDISO perturbs tiny pivots instead of failing: on a singular (semi-definite)
        # matrix it returns a solution of size |b| / eps. ‖A‖ ‖x‖ / ‖b‖ bounds the condition
        # number from below; beyond 1/eps the matrix is singular in double precision
        big = np.abs(x).max(initial=0.0) * self._norm
        if not np.isfinite(big) or big > SINGULAR * np.abs(b).max(initial=0.0):
            raise SolverError("the system matrix is singular (PARDISO's pivots vanish: are all components "
                              "constrained?)")
        return x

    solve = __call__

    def __del__(self):
        if getattr(self, "_solver", None) is not None:
            try:
                self._solver.free_memory(everything=True)
            except Exception:  # interpreter shutdown: MKL may be gone already
                pass


def _locate_mkl():
    """Point pypardiso at MKL's runtime library of this environment (the ``mkl`` wheel puts
    it in ``sys.prefix/lib``): without PYPARDISO_MKL_RT, every solver object looks it up
    with ``ctypes.util.find_library``, which runs ``ldconfig`` and a compiler (a fifth
    of a second per factorization)."""
    if "PYPARDISO_MKL_RT" in os.environ:
        return
    found = sorted(glob.glob(os.path.join(sys.prefix, "lib", "libmkl_rt.so*")), key=len) \
        or sorted(glob.glob(os.path.join(sys.prefix, "Library", "bin", "mkl_rt*.dll")), key=len)
    if found:
        os.environ["PYPARDISO_MKL_RT"] = found[0]


def _pardiso(A, b, tol, **kw):
    t = time.perf_counter()
    factor = PardisoFactor(A)
    setup = time.perf_counter() - t
    return factor(b), {"setup": setup}


def pardiso_available() -> bool:
    try:
        import pypardiso  # noqa: F401
    except (ImportError, OSError):  # OSError: mkl_rt not loadable
        return False
    return True


def splu(A, singular: str = "the system matrix is singular"):
    """SuperLU's factor of ``A``; SolverError ``singular`` (with SuperLU's words) for a
    singular matrix and a message of its own when the factor does not fit in memory (SuperLU
    says "out of memory" or numpy raises MemoryError: that is no statement about the matrix)."""
    try:
        return spla.splu(A.tocsc())
    except MemoryError:
        exc = "MemoryError"
    except RuntimeError as e:
        exc = str(e)
        if "memory" not in exc.lower():
            raise SolverError(f"{singular} ({exc})") from None
    raise SolverError(f"SuperLU ran out of memory factorizing the {A.shape[0]}-unknown system ({exc}); use "
                      "solver.method: amg (iterative, little memory), install CHOLMOD (pip install -e \".[cholmod]\") "
                      "or a coarser mesh") from None


def _superlu(A, b, tol, **kw):
    t = time.perf_counter()
    lu = splu(A)
    return lu.solve(b), {"setup": time.perf_counter() - t}


#: hierarchies of scalar systems with at least this many unknowns cycle in single precision
SINGLE_PRECISION_MIN = 100_000


def _fits_single(A) -> bool:
    """Whether A's largest entry is well inside float32's range (a mesh in extreme units
    could overflow it), so that the cycle may run in single precision."""
    # the largest magnitude from the extremes: np.abs(A.data) would be a copy of A's values
    big = max(float(A.data.max()), -float(A.data.min())) if A.nnz else 0.0
    return 1e-30 < big < 1e30


class VCycle:
    """One symmetric V-cycle of a pyamg hierarchy from a zero initial guess, as a CG
    preconditioner: forward Gauss-Seidel before and backward Gauss-Seidel after each
    coarse correction (the adjoint, so the cycle is symmetric), the hierarchy's coarse
    solver on the coarsest level.

    Every level's matrix is held as :class:`polyfem.halves.SymmetricHalves`: pyamg's
    backward sweep over a CSR matrix reads it from the last row to the first, against the
    processor's prefetching, and takes 3–5× its forward sweep on wide stencils; over the
    halves both sweeps read forward, and the residual after the forward sweep is one
    product with the upper triangle. pyamg's own preconditioner (``MultilevelSolver.solve``
    with one iteration) also forms the residual norm before and after the cycle: two
    products with the finest matrix that the result does not use; they are left out. With
    ``dtype=np.float32`` every level's values (the finest one's as a float32 copy sharing
    the index arrays) and the cycle's vectors are in single precision: the cycle reads
    fewer bytes, and CG, which keeps its own vectors and the product with the matrix in
    double precision, needs the same number of iterations (an approximation of A⁻¹ is all a
    preconditioner must be; docs/performance.md).

    Parameters
    ----------
    ml : pyamg.MultilevelSolver
    sweeps : int
        Gauss-Seidel sweeps before and after the coarse correction on every level.
    dtype : np.float64 or np.float32
    release : bool
        Drop ``ml``'s own matrices below the finest level once converted (their halves are
        built in their arrays; ``ml`` is unusable afterwards): both copies of the hierarchy
        are then never held at once.
    finest : SymmetricHalves, optional
        The finest matrix's halves in double precision (built by the caller, e.g. in the
        arrays of its CSR matrix); else they are built as a copy of ``ml.levels[0].A``.
    """

    def __init__(self, ml, sweeps: int = 1, dtype=np.float64, release: bool = False, finest=None):
        self.dtype = np.dtype(dtype)
        self.sweeps = sweeps
        self.levels = []
        for i, lev in enumerate(ml.levels[:-1]):
            if i == 0:
                H = finest if finest is not None else SymmetricHalves.from_csr(lev.A.tocsr().astype(float, copy=False))
                if finest is not None and release:
                    lev.A = None
            else:
                H = SymmetricHalves.from_csr(lev.A.tocsr(), overwrite=release)
            self.levels.append((H.astype(self.dtype), self._cast(lev.P), self._cast(lev.R)))
            del H
            if release:
                lev.P = lev.R = None
                lev.A = lev.A if i == 0 else None
        self.coarsest = ml.levels[-1].A
        self.coarse_solver = ml.coarse_solver
        self.shape = self.levels[0][0].shape if self.levels else self.coarsest.shape

    def _cast(self, M):
        M = M.tocsr()
        if M.dtype == self.dtype:
            return M
        # the values only: the index arrays are shared with the double-precision matrix
        return sp.csr_matrix((M.data.astype(self.dtype), M.indices, M.indptr), shape=M.shape)

    def __call__(self, r):
        b = np.asarray(r).ravel().astype(self.dtype)
        x = self._cycle(0, b) if self.levels else self._coarse(b)
        return x.astype(np.float64, copy=False)

    def _coarse(self, b):
        return np.asarray(self.coarse_solver(self.coarsest, b.astype(self.coarsest.dtype)), dtype=self.dtype).ravel()

    def _cycle(self, lvl, b):
        H, P, R = self.levels[lvl]
        x, r = H.forward(b, self.sweeps)
        rc = R @ r
        x += P @ (self._cycle(lvl + 1, rc) if lvl + 1 < len(self.levels) else self._coarse(rc))
        H.backward(x, b, self.sweeps)
        return x

    def operator(self) -> spla.LinearOperator:
        return spla.LinearOperator(self.shape, self, dtype=float)


def amg_preconditioner(A, near_null=None, coarse=None) -> spla.LinearOperator:
    """The AMG preconditioner of the SPD matrix ``A`` that ``amg`` uses: classical
    (Ruge–Stüben) AMG for scalar problems, smoothed aggregation with the rigid motions
    ``near_null`` for elasticity, and with ``coarse`` (a :class:`VertexSpace`) the
    p-multigrid cycle of quadratic elements. The cycle is symmetric (a CG preconditioner)."""
    return amg_cycle(A, near_null, coarse)[0]


def amg_cycle(A, near_null=None, coarse=None, overwrite: bool = False):
    """(the preconditioner of :func:`amg_preconditioner`, A as :class:`SymmetricHalves`).

    ``overwrite=True``: the halves are built in A's own arrays once the hierarchy exists
    (A is destroyed; only for a caller that holds the sole reference), so that the solve
    holds one copy of the finest matrix, which CG's products and the smoother share."""
    import pyamg

    if coarse is not None:
        return _p_multigrid(A, coarse, near_null, overwrite)
    # the cycle (VCycle): forward Gauss-Seidel before and backward after the coarse
    # correction keeps it symmetric (CG) at half the smoothing cost of symmetric sweeps on
    # both sides, for a few more iterations (docs/performance.md)
    if near_null is None:
        # scalar problems: classical (Ruge-Stüben) AMG; on polyhedral operators with ~70
        # entries per row it needs ~20 CG iterations where smoothed aggregation needs ~150
        ml = pyamg.ruge_stuben_solver(A, max_coarse=500)
        dtype = np.float32 if A.shape[0] >= SINGLE_PRECISION_MIN and _fits_single(A) else np.float64
    else:  # elasticity: smoothed aggregation with the rigid motions as near-null space
        # a sparse LU on the coarsest level: with six rigid modes per aggregate it can stay at
        # a few thousand unknowns, where pyamg's default dense pseudo-inverse takes seconds
        ml = pyamg.smoothed_aggregation_solver(A, B=near_null, max_coarse=500, coarse_solver="splu")
        dtype = np.float64
    # A's halves in its own arrays (overwrite): the hierarchy's finest level is A itself,
    # which the cycle reads through the halves from now on
    if len(ml.levels) > 1:
        ml.levels[0].A = None  # (no reference to A's arrays may be left for them to be reused)
    # one level (a few hundred unknowns): A is the coarse solver's matrix, kept
    H = SymmetricHalves.from_csr(A, overwrite=overwrite and len(ml.levels) > 1)
    cycle = VCycle(ml, dtype=dtype, release=True, finest=H)
    # the setup's temporaries (strength matrix, splitting, the levels' double-precision
    # values) are freed now; malloc keeps their pages in the middle of its heap otherwise
    release_free_memory()
    return cycle.operator(), H


def _amg(A, b, tol, near_null=None, maxiter=2000, coarse=None, overwrite=False, **kw):
    t = time.perf_counter()
    what = "p-multigrid CG" if coarse is not None else "AMG-CG"
    # CG on the symmetrically scaled system D^-1/2 A D^-1/2: quadratic elements on the short
    # edges of Voronoi cells have diagonal entries 10⁷× the others, and the unscaled relative
    # residual is rounding (10⁻⁵ for an exact solve) long before the solution is accurate
    # (as an operator: a scaled copy of A would double the memory of the largest matrix)
    dh = np.sqrt(A.diagonal())
    norm_K = float((abs_row_sums(A, 1.0 / dh) / dh).max(initial=0.0))
    M, H = amg_cycle(A, near_null, coarse, overwrite=overwrite)
    del A  # destroyed when overwrite: CG's products and the smoother share its halves H
    setup = time.perf_counter() - t
    its = []
    As = spla.LinearOperator(H.shape, matvec=lambda y: (H @ (np.ravel(y) / dh)) / dh, dtype=float)
    Ms = spla.LinearOperator(H.shape, matvec=lambda r: M.matvec(np.ravel(r) * dh) * dh, dtype=float)
    y, flag = spla.cg(As, b / dh, rtol=tol, maxiter=maxiter, M=Ms, callback=lambda xk: its.append(1))
    x = y / dh
    rs = b / dh - As @ y
    bs = np.linalg.norm(b / dh)
    scaled = float(np.linalg.norm(rs) / bs) if bs > 0 else 0.0
    eta = backward_error(As, y, b / dh, rs, norm_K=norm_K)
    if not np.isfinite(scaled):
        raise SolverError(f"{what} produced non-finite values (residual {scaled}): the system or its "
                          "preconditioner overflowed; try solver.method: cholmod")
    if flag != 0 and scaled > max(1e3 * tol, 1e-6) and eta > ROUNDING:
        raise SolverError(f"{what} did not converge in {maxiter} iterations (rtol {tol}; scaled residual {scaled:.1e}); "
                          "try solver.method: cholmod")
    r = H @ x - b
    bn = np.linalg.norm(b)
    residual = float(np.linalg.norm(r) / bn) if bn > 0 else float(np.linalg.norm(r))
    return x, {"iterations": len(its), "scaled_residual": scaled, "backward_error": eta, "setup": setup,
               "residual": residual}


class VertexSpace(NamedTuple):
    """The coarse level of p-multigrid for quadratic elements.

    Attributes
    ----------
    P : (n, n_c) CSR
        the free unknowns from the free vertex unknowns (the linear interpolation of the
        edge DoFs from their ends)
    rows : (n_c,)
        the unknown of each vertex unknown
    linear : (n_c, n_c) CSR, a function returning it, or None
        the same problem's operator of the linear element on the same vertices (vr order 1
        for vr order 2, P1 for P2) at the free vertex unknowns: the operator whose
        Ruge–Stüben hierarchy coarsens the vertex space (scalar problems)
    """

    P: sp.csr_matrix
    rows: np.ndarray
    linear: sp.csr_matrix | None = None


def _p_multigrid(A, coarse, near_null, overwrite=False):
    """A two-level p-multigrid cycle for quadratic elements: Gauss-Seidel sweeps on the
    quadratic system, an AMG V-cycle on the linear (vertex) space Aᶜ = Pᵀ A P.

    The vertex-space operator of quadratic virtual refinement couples all vertices of a cell
    (about 75 entries per row) and about 19 % of its off-diagonal entries are positive: AMG
    built on Aᶜ itself coarsens it badly (smoothed aggregation alone needs ~200 CG
    iterations on Aᶜ; Ruge–Stüben on Aᶜ as the coarse level, 134 of the whole system at
    3·10³ cells), and the two-level method's count then grows with
    the mesh. With an exact coarse solve it does not: 42, 43 CG iterations at 3·10³, 10⁴
    Voronoi cells. Scalar problems therefore take the Ruge–Stüben hierarchy of the linear
    element's operator (``coarse.linear``, an operator with few positive entries on which
    classical AMG works) as the hierarchy's interpolations and apply it to Aᶜ by Galerkin
    products; one V-cycle is then as good as the exact coarse solve (43, 48, 46 iterations
    at 3·10³, 10⁴, 3·10⁴ cells; docs/performance.md). This is AMG with an auxiliary
    operator for the coarsening only (as in the auxiliary-space methods of Xu 1996, Computing
    56; here the spaces coincide, the operators differ). Without ``linear``, smoothed
    aggregation with the evolution strength measure and energy-minimizing prolongation
    (Olson, Schroder, Tuminaro, SIAM J. Sci. Comput. 32(1), 2010) on Aᶜ, two V-cycles."""
    import pyamg

    coarse = VertexSpace(*coarse)
    P = coarse.P
    PT = P.T.tocsr()
    Ac = galerkin_product(A, P)
    cycles = 2
    if near_null is not None:  # elasticity: the rigid motions at the coarse (vertex) unknowns, where P is the identity.
        # Plain smoothed aggregation converges as fast there (10 CG iterations on a 23 400-
        # unknown vr order 2 system) at a tenth of the evolution/energy setup
        ml = pyamg.smoothed_aggregation_solver(Ac, B=near_null[coarse.rows], max_coarse=500, coarse_solver="splu")
    elif coarse.linear is not None:
        linear = coarse.linear() if callable(coarse.linear) else coarse.linear
        ml = galerkin_hierarchy(Ac, pyamg.ruge_stuben_solver(linear, max_coarse=500))
        del linear
        cycles = 1
    else:
        ml = pyamg.smoothed_aggregation_solver(Ac, strength="evolution", smooth=("energy", {"degree": 2}),
                                               max_coarse=500, coarse_solver="splu")
    one_level = len(ml.levels) == 1
    Hc = None
    if not one_level:  # the hierarchy's finest matrix (Aᶜ, or pyamg's copy of it) is its own
        fine, ml.levels[0].A = ml.levels[0].A, None
        if fine is not Ac:
            Ac = None
        Hc = SymmetricHalves.from_csr(fine, overwrite=True)
        del fine
    vcycle = VCycle(ml, release=True, finest=Hc)
    Ac_op = Ac if one_level else Hc
    del Ac
    # the quadratic system's halves (in A's arrays with overwrite), read by the smoother
    # and by CG: its Gauss-Seidel sweeps run forward over both triangles (VCycle)
    H = SymmetricHalves.from_csr(A, overwrite=overwrite)
    del A

    def coarse_solve(rc):
        xc = vcycle(rc)
        for _ in range(cycles - 1):
            xc += vcycle(rc - Ac_op @ xc)
        return xc

    def cycle(r):
        r = np.asarray(r, dtype=float).ravel()
        x, res = H.forward(r, 2)
        x += P @ coarse_solve(PT @ res)
        H.backward(x, r, 2)  # the adjoint: the cycle is symmetric
        return x

    return spla.LinearOperator(H.shape, cycle, dtype=float), H


def galerkin_hierarchy(A, template):
    """The multilevel solver of ``A`` with the interpolations of the pyamg solver
    ``template`` (built on another operator of the same unknowns) and the Galerkin coarse
    operators Pₗᵀ Aₗ Pₗ: forward Gauss-Seidel before, backward after the coarse correction
    (a symmetric cycle), a sparse LU on the coarsest level."""
    from pyamg.multilevel import MultilevelSolver
    from pyamg.relaxation.smoothing import change_smoothers

    levels = []
    for t in template.levels[:-1]:
        lev = MultilevelSolver.Level()
        lev.A, lev.P = A, t.P.tocsr()
        lev.R = lev.P.T.tocsr()
        levels.append(lev)
        A = (lev.R @ (A @ lev.P)).tocsr()
    last = MultilevelSolver.Level()
    last.A = A
    levels.append(last)
    ml = MultilevelSolver(levels, coarse_solver="splu")
    change_smoothers(ml, presmoother=("gauss_seidel", {"sweep": "forward"}),
                     postsmoother=("gauss_seidel", {"sweep": "backward"}))
    return ml


SOLVERS = {"cholmod": _cholmod, "pardiso": _pardiso, "amg": _amg, "superlu": _superlu}


def factorized(A: sp.spmatrix):
    """A solver of A x = b factorized once, for many right-hand sides (geometry processing:
    each handle move, each geodesic query is a back-substitution): when A is symmetric
    positive definite, CHOLMOD's Cholesky when installed, else PARDISO's, else SuperLU.
    Returns ``solve(b)`` for b (n,) or (n, c). Raises SolverError on a singular A."""
    A = A.tocsc()
    # CHOLMOD reads one triangle only: a non-symmetric A (mean value, uniform weights) goes to LU
    symmetric = abs(A - A.T).max() <= 1e-14 * abs(A).max() if A.nnz else True
    if symmetric and cholmod_available():
        from sksparse.cholmod import CholmodNotPositiveDefiniteError, cholesky

        try:
            return cholesky(A, ordering_method="amd" if A.shape[0] < AMD_ONLY else "default")
        except CholmodNotPositiveDefiniteError:
            pass  # not definite (a non-symmetric or indefinite operator): LU below
    elif symmetric and A.shape[0] > SUPERLU_SMALL and pardiso_available():
        try:
            return PardisoFactor(A)
        except SolverError:
            pass  # indefinite: LU below
    return splu(A).solve


def register_solver(name: str, fn):
    """Add a backend ``fn(A, b, tol, **kw) -> (x, info_dict)``."""
    SOLVERS[name] = fn


def cholmod_available() -> bool:
    try:
        import sksparse.cholmod  # noqa: F401
    except ImportError:
        return False
    return True


def choose(n: int, dim: int, method: str = "auto", degree: int = 1, scalar: bool = True) -> str:
    """The solver ``auto`` picks: AMG-CG for large systems (3D above AMG_THRESHOLD_3D
    unknowns, else above AMG_THRESHOLD), CHOLMOD if installed, else SuperLU, but AMG-CG for
    3D systems above SUPERLU_MAX_3D unknowns. Vector problems of quadratic elements
    (``degree`` 2, not ``scalar``: elasticity, the displacement block of the mixed form) stay
    with the direct solver ten times longer; scalar ones do not, since their p-multigrid
    cycle beats PARDISO from about 2·10⁴ 3D unknowns on (docs/performance.md)."""
    if method != "auto":
        if method not in SOLVERS:
            raise SolverError(f"unknown solver {method!r}{hint(method, list(SOLVERS) + ['auto'])} "
                              f"(available: auto, {', '.join(SOLVERS)})")
        return method
    scale = 1 if degree <= 1 or scalar else 10
    if (dim == 3 and n > scale * AMG_THRESHOLD_3D) or n > scale * AMG_THRESHOLD:
        return "amg"
    if cholmod_available():
        return "cholmod"
    # below these sizes SuperLU is as fast as PARDISO (whose call costs a few milliseconds)
    if n <= (SUPERLU_MAX_3D if dim == 3 else SUPERLU_SMALL):
        return "superlu"
    if pardiso_available():
        return "pardiso"
    # SuperLU's fill on 3D systems grows fast (3D elasticity with 13 000 unknowns: 9.6 s)
    return "amg" if dim == 3 and n > SUPERLU_MAX_3D else "superlu"


def solve(A: sp.spmatrix, b: np.ndarray, method: str = "auto", tol: float = 1e-10, dim: int = 2, near_null=None,
          degree: int = 1, coarse=None, overwrite: bool = False):
    """Solve the SPD system A x = b; returns ``(x, SolveInfo)``.

    ``coarse``: the :class:`VertexSpace` (P, rows[, linear]) of quadratic elements; ``amg``
    then runs p-multigrid CG. ``overwrite=True`` lets ``amg`` build the matrix's triangles
    (:class:`polyfem.halves.SymmetricHalves`) in A's own arrays: A is destroyed. Only for a
    caller that holds the sole reference to a CSR A.

    Raises SolverError on a singular or indefinite matrix, a non-converged iteration or a
    non-finite result.
    """
    A = A if sp.isspmatrix_csr(A) else sp.csr_matrix(A)  # the caller's object itself (overwrite)
    n = A.shape[0]
    if n == 0:
        return np.zeros(0), SolveInfo("none")
    diag = A.diagonal()
    empty = np.flatnonzero(diag <= 0)
    if len(empty):
        raise SolverError(f"unknown {empty[0]} has a {'zero' if diag[empty[0]] == 0 else 'negative'} diagonal entry: "
                          "it belongs to no element (unused vertex?) or the matrix is not positive definite")
    name = choose(n, dim, method, degree, scalar=near_null is None)
    t = time.perf_counter()
    kw = {}
    if name == "amg":
        kw["overwrite"] = overwrite
        if coarse is not None:
            kw["coarse"] = coarse
    x, extra = SOLVERS[name](A, b, tol, near_null=near_null, **kw)
    info = SolveInfo(name, time.perf_counter() - t, extra.get("iterations"))
    info.setup = extra.get("setup")
    if not np.all(np.isfinite(x)):
        raise SolverError(f"solver {name!r} returned non-finite values: the system is singular")
    if name == "amg":  # CG's tolerance is on the relative residual of the scaled system
        info.residual = extra["residual"]  # from A's halves (A itself may be destroyed)
        scaled, eta = extra["scaled_residual"], extra["backward_error"]
        info.extra.update(scaled_residual=scaled, backward_error=eta)
        if scaled > max(1e3 * tol, 1e-6) and eta > ROUNDING:
            raise SolverError(f"solver {name!r} left a relative residual of {scaled:.2e} (scaled by the diagonal): "
                              "the system is singular or badly conditioned")
        return x, info
    r = A @ x - b
    bn, res = np.linalg.norm(b), np.linalg.norm(r)
    info.residual = float(res / bn) if bn > 0 else float(res)
    # a direct solve is judged by its normwise backward error |r| / (|A| |x| + |b|) (Higham,
    # Accuracy and Stability of Numerical Algorithms, §7.1): on stiff systems (nearly
    # incompressible elasticity, quadratic elements on short edges) the relative residual
    # of an exact-to-round-off solution is eps·|A||x|/|b|, far above eps
    scale = abs_row_sums(A).max(initial=0.0) * np.abs(x).max() + np.abs(b).max()
    eta = np.abs(r).max() / scale if scale > 0 else 0.0
    info.extra["backward_error"] = float(eta)
    if eta > 1e-10:
        raise SolverError(f"solver {name!r} left a backward error of {eta:.2e} (relative residual {info.residual:.2e}): "
                          "the system is singular or badly conditioned")
    return x, info


#: ``auto`` solves a saddle-point system by one sparse LU up to this many unknowns (2D, 3D):
#: beyond, SuperLU's fill on the indefinite system outgrows the iteration (docs/locking.md)
SADDLE_DIRECT_MAX = {2: 10_000, 3: SUPERLU_MAX_3D}


def choose_saddle(n: int, dim: int, method: str = "auto", n_u: int | None = None) -> str:
    """The method :func:`solve_saddle` uses: SuperLU for small systems, then FGMRES with
    the CHOLMOD (else PARDISO) factor of the displacement block when installed (below the AMG sizes of
    :func:`choose`), else FGMRES with its AMG cycle."""
    if method != "auto":
        if method not in SOLVERS:
            raise SolverError(f"unknown solver {method!r}{hint(method, list(SOLVERS) + ['auto'])} "
                              f"(available: auto, {', '.join(SOLVERS)})")
        return method
    if n <= SADDLE_DIRECT_MAX[3 if dim == 3 else 2]:
        return "superlu"
    if choose(n_u or n, dim, "auto", degree=2, scalar=False) == "amg":
        return "amg"
    return "cholmod" if cholmod_available() else "pardiso" if pardiso_available() else "amg"


#: the Krylov vectors of the saddle-point iteration may take this many bytes (the cycle length)
FGMRES_MEMORY = 400 * 2**20
#: ``auto`` falls back from a saddle-point iteration that fails to SuperLU up to this
#: estimate of its factor's memory (and the available memory)
SUPERLU_FALLBACK_BYTES = 16 * 2**30


def superlu_bytes(n: int, dim: int) -> float:
    """A rough estimate of SuperLU's memory on a saddle-point system of n unknowns: about
    4 GB for the 35 000-unknown system of quadratic elements on Voronoi polyhedra, growing
    as n^1.6 in 3D (nested-dissection fill), n^1.2 in 2D."""
    return 4e9 * (n / 35_000) ** 1.6 if dim == 3 else 3e8 * (n / 50_000) ** 1.2


def solve_saddle(A, B, C, f, g, schur_diagonal, method: str = "auto", tol: float = 1e-10, dim: int = 2,
                 near_null=None, coarse=None, maxiter: int = 2000):
    """Solve the symmetric saddle-point system of a mixed formulation

        [A   Bᵀ] [u]   [f]
        [B  −C ] [p] = [g],

    A (n_u, n_u) SPD, B (n_p, n_u), C (n_p, n_p) symmetric positive semi-definite (zero for an
    incompressible material). Returns ``((u, p), SolveInfo)``.

    - ``superlu``: one sparse LU of the whole matrix (partial pivoting handles the zero
      block), judged by its normwise backward error;
    - ``cholmod``, ``pardiso`` and ``amg``: flexible GMRES (:func:`polyfem.krylov.fgmres`) on the
      symmetrically scaled system D⁻¹ K D⁻¹ (D² the diagonal of A and ``schur_diagonal``),
      right-preconditioned by the block upper triangle [Â Bᵀ; 0 −Ŝ]: Â the CHOLMOD (PARDISO) factor
      of A or the AMG cycle of A (:func:`amg_preconditioner`, with ``near_null`` and
      ``coarse``), Ŝ = ``schur_diagonal`` (n_p,), a diagonal spectrally equivalent to the
      Schur complement B A⁻¹ Bᵀ + C: for u–p elasticity (1/(2μ) + 1/λ) times the pressure
      mass diagonal (Silvester & Wathen 1994, SIAM J. Numer. Anal. 31(5); Elman, Silvester &
      Wathen, Finite Elements and Fast Iterative Solvers, 2014, §4.2 and §9.2). It stops on
      the true residual of the scaled system: ``tol``, or the rounding level of the
      arithmetic (a normwise backward error below :data:`polyfem.krylov.ROUNDING`).

    ``auto``: :func:`choose_saddle`; an iteration that fails is followed by SuperLU when
    its factor fits in memory (:func:`superlu_bytes`). Raises SolverError on a singular
    system, or naming what was tried and what to try next.
    """
    A, B = sp.csr_matrix(A), sp.csr_matrix(B)
    C = sp.csr_matrix(C) if C is not None else sp.csr_matrix(B.shape[:1] * 2)
    nu_, np_ = A.shape[0], B.shape[0]
    name = choose_saddle(nu_ + np_, dim, method, nu_)
    K = sp.bmat([[A, B.T], [B, -C]], format="csr")
    rhs = np.concatenate([f, g])
    t = time.perf_counter()
    if name == "superlu":
        x, info = _saddle_direct(K, rhs)
    elif name in ("cholmod", "pardiso", "amg"):
        d = np.asarray(schur_diagonal, dtype=float)
        if d.shape != (np_,) or not np.all(d > 0):
            raise SolverError("the pressure block of the preconditioner needs a positive diagonal")
        x, info = _saddle_iterative(name, K, A, B, rhs, d, tol, near_null, coarse, maxiter)
        if x is None:
            tried = info.extra["failure"]
            need, have = superlu_bytes(len(rhs), dim), available_memory()
            if method != "auto" or need > min(SUPERLU_FALLBACK_BYTES, 0.7 * have):
                more = ("" if method != "auto" else
                        f"; SuperLU would need about {need / 2**30:.0f} GiB ({have / 2**30:.0f} GiB available)")
                raise SolverError(f"{tried}{more}: try solver.tol: {max(tol * 100, 1e-8):.0e}, a coarser mesh"
                                  + (", solver.method: superlu" if method != "auto" else "")
                                  + ("" if name in ("cholmod", "pardiso") else ", or CHOLMOD (pip install -e \".[cholmod]\")"))
            x, info = _saddle_direct(K, rhs)
            info.extra["fallback_from"] = tried
            info.method = f"superlu (after {name})"
    else:
        raise SolverError(f"solver {name!r} does not solve saddle-point systems (use auto, superlu, cholmod, pardiso "
                          "or amg)")
    info.seconds = time.perf_counter() - t
    return (x[:nu_], x[nu_:]), info


def _saddle_direct(K, rhs):
    """One SuperLU factor of the saddle-point matrix, judged by its normwise backward error."""
    info = SolveInfo("superlu")
    x = splu(K, "the saddle-point system is singular: the pressure has spurious modes (the pair is not inf-sup "
                "stable on this mesh, e.g. a corner cell with every vertex clamped, docs/locking.md) or a rigid "
                "motion is free; the iteration (solver.method: cholmod or amg) solves a consistent singular "
                "system").solve(rhs)
    if not np.all(np.isfinite(x)):
        raise SolverError("solver 'superlu' returned non-finite values: the saddle-point system is singular")
    r = rhs - K @ x
    bn = np.linalg.norm(rhs)
    info.residual = float(np.linalg.norm(r) / bn) if bn > 0 else float(np.linalg.norm(r))
    err = backward_error(K, x, rhs, r)
    info.extra["backward_error"] = err
    if err > 1e-10:
        raise SolverError(f"solver 'superlu' left a backward error of {err:.2e} on the saddle-point system: it is "
                          "singular or badly conditioned")
    return x, info


def _saddle_iterative(name, K, A, B, rhs, d, tol, near_null, coarse, maxiter):
    """FGMRES on the scaled system (see :func:`solve_saddle`): (x, SolveInfo), x None when
    the iteration did not converge (``info.extra["failure"]`` says how)."""
    nu_ = A.shape[0]
    if name == "cholmod":
        try:
            from sksparse.cholmod import CholmodNotPositiveDefiniteError, cholesky
        except ImportError:
            raise SolverError("solver 'cholmod' needs scikit-sparse (pip install 'polyfem[cholmod]', with "
                              "Debian's libsuitesparse-dev)") from None
        try:
            solve_a = cholesky(A.tocsc(), ordering_method="amd" if nu_ < AMD_ONLY else "default")
        except CholmodNotPositiveDefiniteError:
            raise SolverError("the displacement block is not positive definite (a rigid motion is free)") from None
        what = "the CHOLMOD factor of the displacement block"
    elif name == "pardiso":
        try:
            solve_a = PardisoFactor(A)
        except SolverError:
            raise SolverError("the displacement block is not positive definite (a rigid motion is free)") from None
        what = "the PARDISO factor of the displacement block"
    else:
        solve_a = amg_preconditioner(A, near_null, coarse).matvec
        what = "AMG on the displacement block"
    # symmetric diagonal scaling: displacement DoFs of tiny edges (Voronoi cells) have
    # stiffness entries 10⁷× the others, and the unscaled residual is rounding long
    # before the solution is accurate
    diag_a = A.diagonal()
    if not np.all(diag_a > 0):
        raise SolverError("the displacement block has a zero or negative diagonal entry (a free DoF)")
    Dh = np.sqrt(np.concatenate([diag_a, d]))
    S = sp.diags(1.0 / Dh)
    Ks = (S @ K @ S).tocsr()
    BT = B.T.tocsr()

    def prec(r):
        r = r * Dh
        p = -r[nu_:] / d
        return np.concatenate([solve_a(r[:nu_] - BT @ p), p]) * Dh

    restart = int(np.clip(FGMRES_MEMORY // (16 * len(rhs)), 30, 150))
    # one BLAS thread in the iteration: its products are vector-sized, and the BLAS threads
    # that spin after each dot product stall the factor's OpenMP threads
    with threadpool_limits(1):
        res = fgmres(Ks, rhs / Dh, prec, tol, restart=restart, maxiter=maxiter)
    info = SolveInfo(name, iterations=res.iterations, residual=res.residual)
    info.extra.update(backward_error=res.backward_error, stopped_by=res.reason or "failure", krylov="fgmres",
                      restart=restart)
    if not res.converged or not np.all(np.isfinite(res.x)):
        info.extra["failure"] = (f"FGMRES with {what} (block-triangular, scaled) reached a relative residual of "
                                 f"{res.residual:.2e} after {res.iterations} iterations (tol {tol:g}; backward error "
                                 f"{res.backward_error:.1e})")
        return None, info
    return res.x / Dh, info
