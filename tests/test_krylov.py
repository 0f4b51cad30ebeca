"""Flexible GMRES (polyfem.krylov): the true residual, the rounding level, stagnation."""

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from polyfem.krylov import ROUNDING, backward_error, fgmres


def _saddle(scale=1e4, seed=0):
    """A 1D Laplacian block with a constraint block whose solution is ``scale``× the other."""
    n, m = 200, 20
    A = sp.diags([-np.ones(n - 1), 2 * np.ones(n), -np.ones(n - 1)], [-1, 0, 1], format="csc")
    rng = np.random.default_rng(seed)
    B = sp.random(m, n, density=0.2, random_state=1, format="csr")
    K = sp.bmat([[A, B.T], [B, -1e-8 * sp.identity(m)]], format="csr")
    x_true = np.concatenate([rng.standard_normal(n), scale * rng.standard_normal(m)])
    return K, A, B, x_true


def test_fgmres_meets_the_true_residual_on_a_badly_scaled_saddle_point_system():
    K, A, B, x_true = _saddle()
    b = K @ x_true
    n = A.shape[0]
    lu = spla.splu(A)
    schur = (B @ spla.spsolve(A, B.T.tocsc())).diagonal()
    BT = B.T.tocsr()

    def tri(r):  # the block upper triangle [A Bᵀ; 0 −S]
        p = -r[n:] / schur
        return np.concatenate([lu.solve(r[:n] - BT @ p), p])

    res = fgmres(K, b, tri, 1e-12, restart=30, maxiter=500)
    assert res.converged and res.reason == "tolerance" and res.iterations > 1
    assert np.linalg.norm(b - K @ res.x) <= 1e-12 * np.linalg.norm(b)  # the true residual, not an estimate
    assert res.residual == pytest.approx(np.linalg.norm(b - K @ res.x) / np.linalg.norm(b))
    assert np.allclose(res.x, x_true, rtol=0, atol=1e-6 * np.abs(x_true).max())


def test_fgmres_takes_a_preconditioner_that_is_not_linear():
    # flexible: a preconditioner that changes from call to call (an inner iteration)
    K, A, B, x_true = _saddle(scale=1.0)
    b = K @ x_true
    n = A.shape[0]
    schur = (B @ spla.spsolve(A, B.T.tocsc())).diagonal()
    calls = []

    def inner(r):
        calls.append(1)
        u, _ = spla.cg(A, r[:n], rtol=10.0 ** -(4 + len(calls) % 3), maxiter=500)
        return np.concatenate([u, -r[n:] / schur])

    res = fgmres(K, b, inner, 1e-10, restart=40, maxiter=400)
    assert res.converged and np.linalg.norm(b - K @ res.x) <= 1e-10 * np.linalg.norm(b)


def test_fgmres_stops_at_the_rounding_level():
    # a tolerance below what double precision can reach: it stops when the normwise
    # backward error is rounding, and says so
    rng = np.random.default_rng(3)
    Q, _ = np.linalg.qr(rng.standard_normal((80, 80)))
    K = sp.csr_matrix(Q @ np.diag(np.logspace(0, 12, 80)) @ Q.T)
    b = K @ rng.standard_normal(80)
    lu = spla.splu(sp.csc_matrix(K))
    res = fgmres(K, b, lu.solve, 1e-30, restart=20, maxiter=200)
    assert res.converged and res.reason == "rounding"
    assert res.backward_error <= ROUNDING
    assert res.backward_error == pytest.approx(backward_error(K, res.x, b, b - K @ res.x))


def test_fgmres_reports_a_stalled_iteration():
    K, A, B, x_true = _saddle()
    b = K @ x_true
    res = fgmres(K, b, lambda r: r, 1e-12, restart=5, maxiter=40)  # no preconditioner, short cycles
    assert not res.converged and res.reason == ""
    assert res.iterations <= 40 and res.residual > 1e-12
    assert res.residual == pytest.approx(np.linalg.norm(b - K @ res.x) / np.linalg.norm(b))


def test_fgmres_zero_right_hand_side():
    K, *_ = _saddle()
    res = fgmres(K, np.zeros(K.shape[0]), lambda r: r, 1e-10)
    assert res.converged and res.iterations == 0 and not res.x.any()
