"""Krylov iterations for the saddle-point systems of mixed formulations: flexible GMRES with
right preconditioning, judged on the true residual.

The saddle-point solver of :mod:`polyfem.solvers` runs FGMRES on the symmetrically scaled
system (Jacobi scaling of the displacement block, the Schur diagonal of the pressure
block). Right preconditioning makes the residual that GMRES minimizes the true one, and
the flexible variant (Saad 1993, SIAM J. Sci. Comput. 14(2)) accepts a preconditioner that
is not exactly linear or symmetric: an AMG cycle with a sparse-LU coarse solve, a block
triangular preconditioner. MINRES needs a symmetric positive definite preconditioner
applied exactly; with an AMG cycle on a badly scaled displacement block its recurrence
drifts from the true residual and stalls above the tolerance.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from polyfem.sparse import row_blocks

#: the normwise backward error |r|∞ / (|K|∞ |x|∞ + |b|∞) below which a residual is rounding
#: (Higham, Accuracy and Stability of Numerical Algorithms, §7.1): the iteration then has
#: the accuracy of a backward-stable direct solve, whatever the relative residual says
ROUNDING = 64 * np.finfo(float).eps


@dataclass
class KrylovResult:
    """What :func:`fgmres` did: the solution, the iterations, whether it met the tolerance
    (``reason``: "tolerance" or "rounding"), and the relative true residual it reached."""

    x: np.ndarray
    iterations: int
    converged: bool
    residual: float
    backward_error: float
    reason: str = ""


#: stored entries per block of :func:`abs_row_sums` (its temporaries are two such arrays)
ROW_BLOCK = 1 << 22


def abs_row_sums(K, scale: np.ndarray | None = None) -> np.ndarray:
    """(n,): Σ_j |K_ij| scale_j (scale default 1) of a CSR matrix, in blocks of rows, without
    the copy of K that ``abs(K).sum(axis=1)`` makes (at 10⁶ polyhedra K has 5·10⁸ entries)."""
    K = sp.csr_matrix(K)
    out = np.zeros(K.shape[0])
    ptr = K.indptr
    for start, stop in row_blocks(ptr, ROW_BLOCK):
        lo, hi = ptr[start], ptr[stop]
        v = np.abs(K.data[lo:hi])
        if scale is not None:
            v *= scale[K.indices[lo:hi]]
        rows = np.repeat(np.arange(stop - start), np.diff(ptr[start:stop + 1]))
        out[start:stop] = np.bincount(rows, v, minlength=stop - start)
    return out


def backward_error(K, x: np.ndarray, b: np.ndarray, r: np.ndarray, norm_K: float | None = None) -> float:
    """The normwise backward error |r|∞ / (|K|∞ |x|∞ + |b|∞) of x for K x = b, r = b − K x."""
    if norm_K is None:
        norm_K = float(abs_row_sums(K).max(initial=0.0))
    scale = norm_K * np.abs(x).max() + np.abs(b).max()
    return float(np.abs(r).max() / scale) if scale > 0 else 0.0


def fgmres(K, b: np.ndarray, prec, rtol: float, restart: int = 60, maxiter: int = 1000) -> KrylovResult:
    """Flexible GMRES with right preconditioning (Saad 1993): min ‖b − K x‖₂ over x in the
    span of the preconditioned Arnoldi vectors, restarted every ``restart`` steps.

    Parameters
    ----------
    K : (n, n) sparse matrix or operator with ``@``
    b : (n,) right-hand side
    prec : callable r -> an approximation of K⁻¹ r (need not be linear or symmetric)
    rtol : the tolerance of the true relative residual ‖b − K x‖₂ / ‖b‖₂
    restart, maxiter : the cycle length and the total of iterations

    Returns
    -------
    :class:`KrylovResult`. The iteration stops when the true residual meets ``rtol``, when
    the backward error is at the rounding level (:data:`ROUNDING`: a smaller residual
    does not exist in floating point), or when a cycle no longer reduces the true residual
    (converged False, unless at rounding).
    """
    n = len(b)
    x = np.zeros(n)
    bn = float(np.linalg.norm(b))
    norm_K = float(abs_row_sums(K).max(initial=0.0)) if sp.issparse(K) else None
    if bn == 0.0:
        return KrylovResult(x, 0, True, 0.0, 0.0, "tolerance")
    its, last = 0, np.inf
    V = np.empty((restart + 1, n))
    Z = np.empty((restart, n))
    while True:
        r = b - K @ x
        beta = float(np.linalg.norm(r))
        eta = backward_error(K, x, b, r, norm_K) if norm_K is not None else np.inf
        res = beta / bn
        if res <= rtol:
            return KrylovResult(x, its, True, res, eta, "tolerance")
        if eta <= ROUNDING:
            return KrylovResult(x, its, True, res, eta, "rounding")
        if its >= maxiter or beta > 0.9 * last:  # out of iterations, or a cycle that gained nothing
            return KrylovResult(x, its, False, res, eta)
        last = beta
        H = np.zeros((restart + 1, restart))
        g = np.zeros(restart + 1)
        g[0] = beta
        cs, sn = np.zeros(restart), np.zeros(restart)
        V[0] = r / beta
        j = -1
        for j in range(min(restart, maxiter - its)):
            Z[j] = prec(V[j])
            w = K @ Z[j]
            # classical Gram-Schmidt twice: orthogonal to working precision, in BLAS-2 products
            h = V[:j + 1] @ w
            w -= V[:j + 1].T @ h
            h2 = V[:j + 1] @ w
            w -= V[:j + 1].T @ h2
            H[:j + 1, j] = h + h2
            H[j + 1, j] = np.linalg.norm(w)
            breakdown = H[j + 1, j] == 0.0  # the subspace holds the solution
            if not breakdown:
                V[j + 1] = w / H[j + 1, j]
            for i in range(j):  # the earlier Givens rotations, then this column's
                H[i, j], H[i + 1, j] = cs[i] * H[i, j] + sn[i] * H[i + 1, j], -sn[i] * H[i, j] + cs[i] * H[i + 1, j]
            d = np.hypot(H[j, j], H[j + 1, j])
            cs[j], sn[j] = (H[j, j] / d, H[j + 1, j] / d) if d > 0 else (1.0, 0.0)
            H[j, j], H[j + 1, j] = d, 0.0
            g[j + 1], g[j] = -sn[j] * g[j], cs[j] * g[j]
            its += 1
            if abs(g[j + 1]) <= 0.5 * rtol * bn or breakdown:
                break
        k = j + 1
        if k == 0:
            return KrylovResult(x, its, False, res, eta)
        y = np.linalg.solve(np.triu(H[:k, :k]), g[:k]) if np.all(np.diag(H[:k, :k]) != 0) else \
            np.linalg.lstsq(np.triu(H[:k, :k]), g[:k], rcond=None)[0]
        x = x + Z[:k].T @ y
