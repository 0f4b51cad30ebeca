"""Trace-minimizing virtual vertices: Bunge, Bukenberger, Wagner, Alexa & Botsch 2024,
"Polygon Laplacian made robust".

The virtual vertex p minimizes the trace of the refined (fan) stiffness,
E(p) = Σ_i (|x_i − p|² + |x_{i+1} − p|² + |x_{i+1} − x_i|²) / (4 A_i(p)), over the
polygon projected to its plane (A_i: signed fan-triangle areas; E = ∞ once a fan triangle
flips). Newton's method with a positive-definite Hessian and an Armijo line search runs on
all polygons of a batch at once, from the squared-area minimizer. The weights are the
cotan weights of p in its fan, w_i ∝ cot α_i + cot β_i (at the optimum Σ w_i (x_i − p) = 0).
Where the resulting stiffness trace would exceed that of the squared-area point, that
point is kept (the paper's fallback).

Everything runs corner-major ((k, m) arrays, see :func:`polygon.corner_major`), with the
2x2 Hessians clamped and solved in closed form.
"""

from __future__ import annotations

import numpy as np

from polyfem.elements.polygon import area_minimizer_weights, corner_major, fan_cotan_halves, nxt, polygon_frame, prv


def _fan_terms(px, py, qx, qy, L2):
    """Fan-triangle edges from the point q, signed areas A and numerators S (all (k, m))."""
    e1x, e1y = px - qx, py - qy
    e2x, e2y = nxt(e1x), nxt(e1y)
    A = 0.5 * (e1x * e2y - e1y * e2x)
    S = e1x * e1x + e1y * e1y + e2x * e2x + e2y * e2y + L2
    return e1x, e1y, e2x, e2y, A, S


def _energy(px, py, qx, qy, L2):
    """E (m,) at the points (qx, qy) (m,) of projected polygons (px, py) (k, m), with the
    squared edge lengths L2 (k, m); inf where a fan triangle flips."""
    _, _, _, _, A, S = _fan_terms(px, py, qx, qy, L2)
    with np.errstate(divide="ignore", invalid="ignore"):
        E = (S / (4.0 * A)).sum(axis=0)
    E[np.any(A <= 0, axis=0)] = np.inf
    return E


def _energy_grad_hess(px, py, qx, qy, L2):
    """E, its gradient (gx, gy) and Hessian (hxx, hxy, hyy), all (m,)."""
    e1x, e1y, e2x, e2y, A, S = _fan_terms(px, py, qx, qy, L2)
    e3x, e3y = px - nxt(px), py - nxt(py)
    ax, ay = 0.5 * e3y, -0.5 * e3x  # ∇_p A (A is linear in p)
    sx, sy = -2.0 * (e1x + e2x), -2.0 * (e1y + e2y)  # ∇_p S
    inv = 1.0 / (4.0 * A)
    c = -inv / A  # ∇ inv = c ∇A
    dx, dy = c * ax, c * ay
    t = S / (2.0 * A**3)  # ∇² inv = t ∇A ∇Aᵀ
    E = (S * inv).sum(axis=0)
    gx = (sx * inv + S * dx).sum(axis=0)
    gy = (sy * inv + S * dy).sum(axis=0)
    hxx = (4.0 * inv + 2.0 * sx * dx + t * ax * ax).sum(axis=0)
    hxy = (sx * dy + dx * sy + t * ax * ay).sum(axis=0)
    hyy = (4.0 * inv + 2.0 * sy * dy + t * ay * ay).sum(axis=0)
    return E, gx, gy, hxx, hxy, hyy


def newton_step(gx, gy, hxx, hxy, hyy, eps=1e-12):
    """d = −H⁺ g with H's eigenvalues clamped to ≥ eps·max|λ| (2x2, closed form)."""
    mean, diff = 0.5 * (hxx + hyy), 0.5 * (hxx - hyy)
    r = np.sqrt(diff * diff + hxy * hxy)
    l1, l2 = mean + r, mean - r  # l1 >= l2
    floor = eps * np.maximum(np.maximum(np.abs(l1), np.abs(l2)), 1e-300)
    l1, l2 = np.maximum(l1, floor), np.maximum(l2, floor)
    # eigenvector of l1: (cos θ, sin θ) with tan 2θ = 2 hxy / (hxx − hyy)
    th = 0.5 * np.arctan2(hxy, diff)
    cs, sn = np.cos(th), np.sin(th)
    u = cs * gx + sn * gy  # components of g in the eigenbasis
    v = -sn * gx + cs * gy
    u, v = u / l1, v / l2
    return -(cs * u - sn * v), -(sn * u + cs * v)


def cotan_weights(px, py, qx, qy):
    """(k, m) w_i ∝ cot(angle at x_{i-1} in (x_{i-1}, x_i, p)) + cot(angle at x_{i+1} in
    (x_i, x_{i+1}, p)), normalized to sum 1."""

    def cot(ux, uy, cx, cy, vx, vy):
        ax, ay, bx, by = ux - cx, uy - cy, vx - cx, vy - cy
        return (ax * bx + ay * by) / np.abs(ax * by - ay * bx)

    w = 0.5 * (cot(px, py, prv(px), prv(py), qx, qy) + cot(px, py, nxt(px), nxt(py), qx, qy))
    return w / w.sum(axis=0)


def stiffness_trace(cs, w):
    """(m,) trace of the fan stiffness Pᵀ K_fan P of corner-major corners ``cs`` (D (k, m)
    arrays) and weights w (k, m): the diagonal of :func:`vr.fan_cotan_stiffness`."""
    h0, h1, h2, g = fan_cotan_halves(cs, w)
    return (h0 + h1 + prv(h0 + h2) + 2.0 * g * w).sum(axis=0)


def trace_minimizer_weights(x: np.ndarray, max_iter: int = 200, tol: float = 1e-10) -> np.ndarray:
    """(m, k) affine weights of the trace-minimizing virtual vertices of polygons (m, k, D)."""
    m, k, _ = x.shape
    w_area = np.ascontiguousarray(area_minimizer_weights(x).T)  # (k, m)
    if x.shape[2] == 2:
        px, py = corner_major(x - x.mean(axis=1, keepdims=True))
    else:
        X, _, _, n, t1, t2 = polygon_frame(x)
        Xc = X - X.mean(axis=1, keepdims=True)
        px = np.ascontiguousarray(np.einsum("mkd,md->km", Xc, t1))
        py = np.ascontiguousarray(np.einsum("mkd,md->km", Xc, t2))
    L2 = (nxt(px) - px) ** 2 + (nxt(py) - py) ** 2
    qx, qy = (w_area * px).sum(axis=0), (w_area * py).sum(axis=0)
    active = np.isfinite(_energy(px, py, qx, qy, L2))
    for _ in range(max_iter):
        if not active.any():
            break
        idx = np.flatnonzero(active)
        Px, Py, Ls, ax, ay = px[:, idx], py[:, idx], L2[:, idx], qx[idx], qy[idx]
        E, gx, gy, hxx, hxy, hyy = _energy_grad_hess(Px, Py, ax, ay, Ls)
        dx, dy = newton_step(gx, gy, hxx, hxy, hyy)
        slope = dx * gx + dy * gy
        done = ~(-0.5 * slope > tol)
        s = np.ones(len(idx))
        accepted = np.zeros(len(idx), dtype=bool)
        for _ls in range(40):
            tx, ty = ax + s * dx, ay + s * dy
            ok = (_energy(Px, Py, tx, ty, Ls) <= E + 1e-4 * s * slope) & ~accepted & ~done
            qx[idx[ok]], qy[idx[ok]] = tx[ok], ty[ok]
            accepted |= ok
            if np.all(accepted | done):
                break
            s = np.where(accepted | done, s, 0.5 * s)
        active[idx[done | ~accepted]] = False
    w = cotan_weights(px, py, qx, qy)
    # fallback: keep the squared-area point where it gives a smaller trace beyond round-off (or
    # w is unusable); ties (triangles: every inner point gives P1) keep the trace minimizer,
    # which the diamond Laplace does depend on
    bad = ~np.all(np.isfinite(w), axis=0)
    w[:, bad] = w_area[:, bad]
    cs = corner_major(x)
    t_area = stiffness_trace(cs, w_area)
    worse = stiffness_trace(cs, w) > t_area + 1e-12 * np.abs(t_area)
    w[:, worse] = w_area[:, worse]
    return np.ascontiguousarray(w.T)
