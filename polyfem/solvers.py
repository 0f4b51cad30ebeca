"""Linear solvers for symmetric positive definite systems, chosen by name or ``auto``.

- ``cholmod``: sparse Cholesky of scikit-sparse (needs Debian's libsuitesparse-dev);
- ``amg``: conjugate gradients preconditioned by pyamg: classical Ruge–Stüben AMG for
  scalar problems, smoothed aggregation with the rigid motions for elasticity (the fast
  choice for large 3D problems); for quadratic elements (given their vertex space) a
  p-multigrid cycle: Gauss-Seidel on the quadratic system, smoothed-aggregation AMG on
  the vertex space;
- ``superlu``: scipy's sparse LU, always available.

``auto`` picks AMG-CG for 3D systems above ``AMG_THRESHOLD_3D`` unknowns (and any system
above ``AMG_THRESHOLD``), else CHOLMOD when installed, else SuperLU (AMG-CG instead for 3D
systems above ``SUPERLU_MAX_3D`` unknowns). New backends register
with :func:`register_solver`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from threadpoolctl import threadpool_limits

from polyfem.errors import SolverError
from polyfem.suggest import hint

AMG_THRESHOLD_3D = 30_000
AMG_THRESHOLD = 2_000_000
AMD_ONLY = 20_000
SUPERLU_MAX_3D = 3_000


@dataclass
class SolveInfo:
    method: str
    seconds: float = 0.0
    iterations: int | None = None
    residual: float | None = None
    extra: dict = field(default_factory=dict)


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
    try:
        f = cholesky(A.tocsc(), ordering_method=ordering)
    except CholmodNotPositiveDefiniteError:
        raise SolverError("the system matrix is not positive definite (singular: are all components constrained?)") from None
    return f(b), {}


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
    return splu(A).solve(b), {}


def amg_preconditioner(A, near_null=None, coarse=None) -> spla.LinearOperator:
    """The AMG preconditioner of the SPD matrix ``A`` that ``amg`` uses: classical
    (Ruge–Stüben) AMG for scalar problems, smoothed aggregation with the rigid motions
    ``near_null`` for elasticity, and with ``coarse`` = (P, rows) the p-multigrid cycle of
    quadratic elements. The cycle is symmetric (a CG or MINRES preconditioner)."""
    import pyamg

    if coarse is not None:
        return _p_multigrid(A, coarse, near_null)
    # forward Gauss-Seidel before and backward after the coarse correction keeps the V-cycle
    # symmetric (CG) at half the smoothing cost of symmetric sweeps on both sides, for a few
    # more iterations (docs/performance.md)
    smooth = dict(presmoother=("gauss_seidel", {"sweep": "forward"}),
                  postsmoother=("gauss_seidel", {"sweep": "backward"}))
    if near_null is None:
        # scalar problems: classical (Ruge-Stüben) AMG; on polyhedral operators with ~70
        # entries per row it needs ~20 CG iterations where smoothed aggregation needs ~150
        ml = pyamg.ruge_stuben_solver(A, max_coarse=500, **smooth)
    else:  # elasticity: smoothed aggregation with the rigid motions as near-null space
        # a sparse LU on the coarsest level: with six rigid modes per aggregate it can stay at
        # a few thousand unknowns, where pyamg's default dense pseudo-inverse takes seconds
        ml = pyamg.smoothed_aggregation_solver(A, B=near_null, max_coarse=500, coarse_solver="splu", **smooth)
    return ml.aspreconditioner()


def _amg(A, b, tol, near_null=None, maxiter=2000, coarse=None, **kw):
    M = amg_preconditioner(A, near_null, coarse)
    what = "p-multigrid CG" if coarse is not None else "AMG-CG"
    its = []
    x, flag = spla.cg(A, b, rtol=tol, maxiter=maxiter, M=M, callback=lambda xk: its.append(1))
    if flag != 0:
        raise SolverError(f"{what} did not converge in {maxiter} iterations (rtol {tol}); try solver.method: cholmod")
    return x, {"iterations": len(its)}


def _p_multigrid(A, coarse, near_null):
    """A two-level p-multigrid cycle for quadratic elements: Gauss-Seidel sweeps on the
    quadratic system, two AMG V-cycles on the linear (vertex) space Pᵀ A P.

    The vertex-space operator of quadratic virtual refinement couples all vertices of a cell
    (about 70 entries per row) and has positive off-diagonal entries (about 12 %), so
    classical AMG coarsens it badly (its V-cycle, not the two-level method, made the
    iteration count grow with the mesh: with an exact coarse solve the count stays at
    20-35). Smoothed aggregation with the evolution strength measure and energy-minimizing
    prolongation (Olson, Schroder, Tuminaro, SIAM J. Sci. Comput. 32(1), 2010) keeps it
    close to that (docs/performance.md) for scalar problems."""
    import pyamg
    from pyamg.relaxation.relaxation import gauss_seidel

    P, rows = coarse
    PT = P.T.tocsr()
    Ac = (PT @ (A @ P)).tocsr()
    if near_null is None:
        ml = pyamg.smoothed_aggregation_solver(Ac, strength="evolution", smooth=("energy", {"degree": 2}),
                                               max_coarse=500, coarse_solver="splu")
    else:  # elasticity: the rigid motions at the coarse (vertex) unknowns, where P is the identity.
        # Plain smoothed aggregation converges as fast there (10 CG iterations on a 23 400-
        # unknown vr order 2 system) at a tenth of the evolution/energy setup
        ml = pyamg.smoothed_aggregation_solver(Ac, B=near_null[rows], max_coarse=500, coarse_solver="splu")

    def cycle(r):
        r = np.asarray(r, dtype=float).ravel()
        x = np.zeros_like(r)
        gauss_seidel(A, x, r, iterations=2, sweep="forward")
        x += P @ ml.solve(PT @ (r - A @ x), maxiter=2, cycle="V", tol=1e-30)
        gauss_seidel(A, x, r, iterations=2, sweep="backward")  # the adjoint: the cycle is symmetric
        return x

    return spla.LinearOperator(A.shape, cycle, dtype=float)


SOLVERS = {"cholmod": _cholmod, "amg": _amg, "superlu": _superlu}


def factorized(A: sp.spmatrix):
    """A solver of A x = b factorized once, for many right-hand sides (geometry processing:
    each handle move, each geodesic query is a back-substitution): CHOLMOD's Cholesky when
    installed and A is symmetric positive definite, else SuperLU. Returns ``solve(b)`` for b (n,)
    or (n, c). Raises SolverError on a singular A."""
    A = A.tocsc()
    # CHOLMOD reads one triangle only: a non-symmetric A (mean value, uniform weights) goes to LU
    symmetric = abs(A - A.T).max() <= 1e-14 * abs(A).max() if A.nnz else True
    if symmetric and cholmod_available():
        from sksparse.cholmod import CholmodNotPositiveDefiniteError, cholesky

        try:
            return cholesky(A, ordering_method="amd" if A.shape[0] < AMD_ONLY else "default")
        except CholmodNotPositiveDefiniteError:
            pass  # not definite (a non-symmetric or indefinite operator): LU below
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


def choose(n: int, dim: int, method: str = "auto", degree: int = 1) -> str:
    """The solver ``auto`` picks: AMG-CG for large systems (3D above AMG_THRESHOLD_3D
    unknowns, else above AMG_THRESHOLD), CHOLMOD if installed, else SuperLU, but AMG-CG for
    3D systems above SUPERLU_MAX_3D unknowns. Quadratic elements (``degree`` 2) stay with
    the direct solver ten times longer."""
    if method != "auto":
        if method not in SOLVERS:
            raise SolverError(f"unknown solver {method!r}{hint(method, list(SOLVERS) + ['auto'])} "
                              f"(available: auto, {', '.join(SOLVERS)})")
        return method
    scale = 1 if degree <= 1 else 10
    if (dim == 3 and n > scale * AMG_THRESHOLD_3D) or n > scale * AMG_THRESHOLD:
        return "amg"
    if cholmod_available():
        return "cholmod"
    # SuperLU's fill on 3D systems grows fast (3D elasticity with 13 000 unknowns: 9.6 s)
    return "amg" if dim == 3 and n > SUPERLU_MAX_3D else "superlu"


def solve(A: sp.spmatrix, b: np.ndarray, method: str = "auto", tol: float = 1e-10, dim: int = 2, near_null=None,
          degree: int = 1, coarse=None):
    """Solve the SPD system A x = b; returns ``(x, SolveInfo)``.

    ``coarse``: (P, rows) for quadratic elements, P (n, n_c) CSR the unknowns from the
    vertex unknowns and ``rows`` (n_c,) the unknown of each vertex unknown; ``amg`` then
    runs p-multigrid CG.

    Raises SolverError on a singular or indefinite matrix, a non-converged iteration or a
    non-finite result.
    """
    A = sp.csr_matrix(A)
    n = A.shape[0]
    if n == 0:
        return np.zeros(0), SolveInfo("none")
    diag = A.diagonal()
    empty = np.flatnonzero(diag <= 0)
    if len(empty):
        raise SolverError(f"unknown {empty[0]} has a {'zero' if diag[empty[0]] == 0 else 'negative'} diagonal entry: "
                          "it belongs to no element (unused vertex?) or the matrix is not positive definite")
    name = choose(n, dim, method, degree)
    t = time.perf_counter()
    kw = {"coarse": coarse} if coarse is not None and name == "amg" else {}
    x, extra = SOLVERS[name](A, b, tol, near_null=near_null, **kw)
    info = SolveInfo(name, time.perf_counter() - t, extra.get("iterations"))
    if not np.all(np.isfinite(x)):
        raise SolverError(f"solver {name!r} returned non-finite values: the system is singular")
    r = A @ x - b
    bn, res = np.linalg.norm(b), np.linalg.norm(r)
    info.residual = float(res / bn) if bn > 0 else float(res)
    if name == "amg":  # CG's tolerance is on the relative residual
        if bn > 0 and res > max(1e3 * tol, 1e-6) * bn:
            raise SolverError(f"solver {name!r} left a relative residual of {res / bn:.2e}: the system is singular "
                              "or badly conditioned")
        return x, info
    # a direct solve is judged by its normwise backward error |r| / (|A| |x| + |b|) (Higham,
    # Accuracy and Stability of Numerical Algorithms, §7.1): on stiff systems (nearly
    # incompressible elasticity, quadratic elements on short edges) the relative residual
    # of an exact-to-round-off solution is eps·|A||x|/|b|, far above eps
    scale = abs(A).sum(axis=1).max() * np.abs(x).max() + np.abs(b).max()
    eta = np.abs(r).max() / scale if scale > 0 else 0.0
    info.extra["backward_error"] = float(eta)
    if eta > 1e-10:
        raise SolverError(f"solver {name!r} left a backward error of {eta:.2e} (relative residual {info.residual:.2e}): "
                          "the system is singular or badly conditioned")
    return x, info


#: ``auto`` solves a saddle-point system by one sparse LU up to this many unknowns (2D, 3D):
#: beyond, SuperLU's fill on the indefinite system outgrows MINRES (a 49 000-unknown 2D vr
#: order 2 system: 13 s against 3-4 s; 12 000 unknowns of Voronoi polyhedra: 23 s against 4 s)
SADDLE_DIRECT_MAX = {2: 10_000, 3: SUPERLU_MAX_3D}


def choose_saddle(n: int, dim: int, method: str = "auto", n_u: int | None = None) -> str:
    """The method :func:`solve_saddle` uses: SuperLU for small systems, then MINRES with
    the CHOLMOD factor of the displacement block when installed (below the AMG sizes of
    :func:`choose`), else MINRES with its AMG cycle."""
    if method != "auto":
        if method not in SOLVERS:
            raise SolverError(f"unknown solver {method!r}{hint(method, list(SOLVERS) + ['auto'])} "
                              f"(available: auto, {', '.join(SOLVERS)})")
        return method
    if n <= SADDLE_DIRECT_MAX[3 if dim == 3 else 2]:
        return "superlu"
    return "cholmod" if choose(n_u or n, dim, "auto", degree=2) == "cholmod" else "amg"


MINRES_RESTARTS = 4  # MINRES runs on the true residual at most this often


def preconditioned_minres(K, b: np.ndarray, prec, rtol: float, maxiter: int) -> tuple[np.ndarray, int, bool]:
    """MINRES for a symmetric (indefinite) K with a symmetric positive definite
    preconditioner ``prec`` (r -> P r), stopped when the residual in the P-norm has dropped
    by ``rtol`` (Elman, Silvester & Wathen, Finite Elements and Fast Iterative Solvers,
    2014, Algorithm 4.1; Paige & Saunders 1975). scipy's ``minres`` stops instead on
    ‖r‖_P / (‖K‖ ‖x‖₂), which mixes the P-norm with the Euclidean norm of x: with a
    pressure far larger than the displacement it stops before the residual is small.

    Returns
    -------
    x, iterations, converged
    """
    n = len(b)
    x = np.zeros(n)
    v_old, v = np.zeros(n), np.asarray(b, dtype=float).copy()
    z = prec(v)
    gamma = np.sqrt(max(float(v @ z), 0.0))
    if gamma == 0.0:
        return x, 0, True
    eta, beta1, gamma_old = gamma, gamma, 1.0
    c_old = c = 1.0
    s_old = s = 0.0
    w_old, w = np.zeros(n), np.zeros(n)
    for it in range(1, maxiter + 1):
        z = z / gamma
        Az = K @ z
        delta = float(Az @ z)
        v_new = Az - (delta / gamma) * v - (gamma / gamma_old) * v_old
        z_new = prec(v_new)
        gamma_new = np.sqrt(max(float(v_new @ z_new), 0.0))
        a0 = c * delta - c_old * s * gamma
        a1 = np.hypot(a0, gamma_new)
        a2 = s * delta + c_old * c * gamma
        a3 = s_old * gamma
        c_new, s_new = a0 / a1, gamma_new / a1
        w_new = (z - a3 * w_old - a2 * w) / a1
        x += c_new * eta * w_new
        eta = -s_new * eta
        if abs(eta) <= rtol * beta1 or gamma_new == 0.0:
            return x, it, True
        v_old, v, z = v, v_new, z_new
        gamma_old, gamma = gamma, gamma_new
        c_old, c, s_old, s = c, c_new, s, s_new
        w_old, w = w, w_new
    return x, maxiter, False


def solve_saddle(A, B, C, f, g, schur_diagonal, method: str = "auto", tol: float = 1e-10, dim: int = 2,
                 near_null=None, coarse=None, maxiter: int = 5000):
    """Solve the symmetric saddle-point system of a mixed formulation

        [A   Bᵀ] [u]   [f]
        [B  −C ] [p] = [g],

    A (n_u, n_u) SPD, B (n_p, n_u), C (n_p, n_p) symmetric positive semi-definite (zero for an
    incompressible material). Returns ``((u, p), SolveInfo)``.

    - ``superlu``: one sparse LU of the whole matrix (partial pivoting handles the zero
      block), judged by its normwise backward error;
    - ``cholmod`` and ``amg``: MINRES (Paige & Saunders 1975) with the block-diagonal
      preconditioner diag(Â⁻¹, D⁻¹): Â the CHOLMOD factor of A or the AMG cycle of A
      (:func:`amg_preconditioner`, with ``near_null`` and ``coarse``), D =
      ``schur_diagonal`` (n_p,), a diagonal spectrally equivalent to the Schur complement
      B A⁻¹ Bᵀ + C: for u–p elasticity (1/(2μ) + 1/λ) times the pressure mass diagonal
      (Silvester & Wathen 1994, SIAM J. Numer. Anal. 31(5); Elman, Silvester & Wathen,
      Finite Elements and Fast Iterative Solvers, 2014, §4.2). The iteration count is
      bounded independently of the mesh and of λ for a stable pair.

    ``auto``: :func:`choose_saddle`. Raises SolverError on a singular system or an iteration
    that does not converge.
    """
    A, B = sp.csr_matrix(A), sp.csr_matrix(B)
    C = sp.csr_matrix(C) if C is not None else sp.csr_matrix(B.shape[:1] * 2)
    nu_, np_ = A.shape[0], B.shape[0]
    name = choose_saddle(nu_ + np_, dim, method, nu_)
    K = sp.bmat([[A, B.T], [B, -C]], format="csr")
    rhs = np.concatenate([f, g])
    t = time.perf_counter()
    info = SolveInfo(name)
    if name == "superlu":
        x = splu(K, "the saddle-point system is singular: the pressure has spurious modes (the pair is not inf-sup "
                    "stable on this mesh, e.g. a corner cell with every vertex clamped, docs/locking.md) or a rigid "
                    "motion is free; MINRES (solver.method: cholmod or amg) solves a consistent singular "
                    "system").solve(rhs)
    else:
        if name == "cholmod":
            try:
                from sksparse.cholmod import CholmodNotPositiveDefiniteError, cholesky
            except ImportError:
                raise SolverError("solver 'cholmod' needs scikit-sparse (pip install 'polyfem[cholmod]', with "
                                  "Debian's libsuitesparse-dev)") from None
            try:
                factor = cholesky(A.tocsc(), ordering_method="amd" if nu_ < AMD_ONLY else "default")
            except CholmodNotPositiveDefiniteError:
                raise SolverError("the displacement block is not positive definite (a rigid motion is free)") from None
            solve_a = factor
        elif name == "amg":
            Ma = amg_preconditioner(A, near_null, coarse)
            solve_a = Ma.matvec
        else:
            raise SolverError(f"solver {name!r} does not solve saddle-point systems (use auto, superlu, cholmod or amg)")
        d = np.asarray(schur_diagonal, dtype=float)
        if d.shape != (np_,) or not np.all(d > 0):
            raise SolverError("the pressure block of the preconditioner needs a positive diagonal")

        def prec(r):
            r = np.asarray(r).ravel()
            return np.concatenate([solve_a(r[:nu_]), r[nu_:] / d])

        x = np.zeros(len(rhs))
        info.iterations = 0
        # one BLAS thread in the iteration: its products are vector-sized, and the BLAS
        # threads that spin after each dot product stall the factor's OpenMP threads (a
        # CHOLMOD solve then takes 10-30x its single-thread time)
        with threadpool_limits(1):
            pb = rhs @ prec(rhs)
            # the recurrence's residual drifts from the true one on badly scaled systems (a
            # pressure 10³× the displacement near ν = 1/2): restart on the true residual
            # (iterative refinement) until that one meets the tolerance
            for _ in range(MINRES_RESTARTS):
                r = rhs - K @ x
                pr = r @ prec(r)
                if pb <= 0 or np.sqrt(max(pr, 0.0) / pb) <= tol:
                    break
                dx, its, ok = preconditioned_minres(K, r, prec, tol * np.sqrt(pb / pr), maxiter)
                x = x + dx
                info.iterations += its
                if not ok:
                    raise SolverError(f"MINRES ({name}) did not converge in {maxiter} iterations (rtol {tol}); "
                                      "try solver.method: superlu")
    info.seconds = time.perf_counter() - t
    if not np.all(np.isfinite(x)):
        raise SolverError(f"solver {name!r} returned non-finite values: the saddle-point system is singular")
    r = K @ x - rhs
    bn, res = np.linalg.norm(rhs), np.linalg.norm(r)
    info.residual = float(res / bn) if bn > 0 else float(res)
    if name == "superlu":
        scale = abs(K).sum(axis=1).max() * np.abs(x).max() + np.abs(rhs).max()
        err, limit, what = (np.abs(r).max() / scale if scale > 0 else 0.0), 1e-10, "backward error"
        info.extra["backward_error"] = float(err)
    else:  # MINRES minimizes the residual in the preconditioner's norm: the blocks' units differ
        with threadpool_limits(1):
            pr, pb = r @ prec(r), rhs @ prec(rhs)
        err, limit, what = (np.sqrt(pr / pb) if pb > 0 else np.sqrt(pr)), max(1e3 * tol, 1e-6), "preconditioned residual"
    if err > limit:
        raise SolverError(f"solver {name!r} left a {what} of {err:.2e} on the saddle-point system: it is singular or "
                          "badly conditioned")
    return (x[:nu_], x[nu_:]), info
