"""The harmonic basis of polygons by the method of fundamental solutions (Martin,
Kaufmann, Botsch, Wicke & Gross 2008, Sec. 4), shared by the polygon and the polyhedron
classes (a polyhedron's faces carry the 2D bases).

The basis function φ_i of corner i is harmonic in the polygon and equals the hat function
of i on its boundary (linear along every edge). It is approximated by
φ_i(x) ≈ Σ_j c_ij log|x − s_j| + a_i·x + b_i with sources s_j just outside the polygon
(``kernels`` per edge, at distance ``offset`` of the polygon's radius along the outward
edge normal), fitted in the least-squares sense to the hat functions at ``probes`` samples
per edge. Surface polygons are treated in their best-fit plane (the plane of the vector
area). Quadrature: a fan about a point of the polygon's kernel (or an ear-clipping
triangulation when there is none) with a subdivided degree-4 rule, or the reference
code's six-point rule on the fan about the squared-area point.
"""

from __future__ import annotations

import numpy as np

from polyfem.elements.params import Param
from polyfem.elements.polygon import area_minimizer_weights, polygon_frame
from polyfem.elements.quadrature import TRI_S6_BARY, TRI_S6_W, graded_rule
from polyfem.elements.trace import trace_minimizer_weights
from polyfem.errors import ElementError

QUADRATURES = ("subdivided", "area_fan")
EDGE_OFFSET = 0.5  # sources at most one edge length off their edge (see harmonic_local)
CHUNK_ENTRIES = 300_000  # work arrays of a few MB stay in cache (faster than large chunks)


def _cross2(u, v):
    return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]


def ear_clip(poly: np.ndarray) -> np.ndarray:
    """Triangles (k-2, 3) of a simple counter-clockwise polygon (k, 2) by ear clipping."""
    idx = list(range(len(poly)))
    tris = []
    guard = 0
    while len(idx) > 3 and guard < 10 * len(poly) ** 2:
        guard += 1
        n = len(idx)
        for t in range(n):
            i0, i1, i2 = idx[t - 1], idx[t], idx[(t + 1) % n]
            a, b, c = poly[i0], poly[i1], poly[i2]
            if _cross2(b - a, c - a) <= 0:
                continue
            inside = False
            for j in idx:
                if j in (i0, i1, i2):
                    continue
                p = poly[j]
                if _cross2(b - a, p - a) >= 0 and _cross2(c - b, p - b) >= 0 and _cross2(a - c, p - c) >= 0:
                    inside = True
                    break
            if not inside:
                tris.append((i0, i1, i2))
                idx.pop(t)
                break
    tris.append(tuple(idx))
    return np.array(tris)


def quadrature_triangles(P: np.ndarray, x3: np.ndarray, centre: str = "mean"):
    """Triangles (m, k, 3, 2) covering each polygon P (m, k, 2): a fan about the vertex mean
    (``centre="mean"``) or the squared-area minimizer (``"area"``), else about the
    trace-minimizing point, else an ear-clipping triangulation (padded)."""
    m, k, _ = P.shape
    nxt = np.roll(P, -1, axis=1)

    def fan(c, rows=slice(None)):
        return np.stack([np.broadcast_to(c[:, None], P[rows].shape), P[rows], nxt[rows]], axis=2)

    if centre == "area":
        c = np.einsum("mk,mkd->md", area_minimizer_weights(P), P)
    else:
        c = P.mean(axis=1)
    tris = fan(c)
    bad = np.any(_cross2(tris[:, :, 1] - tris[:, :, 0], tris[:, :, 2] - tris[:, :, 0]) <= 0, axis=1)
    if bad.any():
        w = trace_minimizer_weights(x3[bad])
        c2 = np.einsum("mk,mkd->md", w, P[bad])
        t2 = fan(c2, bad)
        still = np.any(_cross2(t2[:, :, 1] - t2[:, :, 0], t2[:, :, 2] - t2[:, :, 0]) <= 0, axis=1)
        tris[bad] = t2
        for j in np.flatnonzero(bad)[still]:
            ear = ear_clip(P[j])
            t = np.zeros((k, 3, 2))
            t[: len(ear)] = P[j][ear]
            t[len(ear):] = P[j][0]  # zero-area padding
            tris[j] = t
    return tris


def reproduce_linear(coef: np.ndarray, corners: np.ndarray, ns: int) -> np.ndarray:
    """Make a fitted basis reproduce linear functions exactly.

    ``coef`` (m, ns + D + 1, k): per cell, the coefficients of the basis function of each
    of its k corners in the ansatz Σ_j c_j G(x, s_j) + a·x + b (ns source columns, then
    the D linear columns, then the constant one); ``corners`` (m, k, D) in the fit's
    coordinates. In exact arithmetic the least-squares fit maps the hat data of a linear
    function u onto u's own polynomial part (those data are matched with no source part),
    so Σ_i φ_i = 1 and Σ_i x_i φ_i = x. The small dense solves lose that to round-off
    amplified by the condition of the source columns (relative 1e-6..1e-3 on polygons of
    many sides). The minimal change, in each cell's corner space, that restores both
    identities to round-off: C ← C − (C V − T)(VᵀV)⁻¹Vᵀ with V = [corners, 1] and T the
    coefficients of x, y(, z) and 1.
    """
    m, n, k = coef.shape
    d = corners.shape[2]
    V = np.concatenate([corners, np.ones((m, k, 1))], axis=2)  # (m, k, D + 1)
    T = np.zeros((n, d + 1))
    T[ns + np.arange(d + 1), np.arange(d + 1)] = 1.0
    R = coef @ V - T
    return coef - R @ np.linalg.solve(np.transpose(V, (0, 2, 1)) @ V, np.transpose(V, (0, 2, 1)))


def correct_gradients(grad: np.ndarray, weights: np.ndarray, exact: np.ndarray) -> np.ndarray:
    """Gradient correction for linear consistency (Talischi, Pereira, Paulino, Menezes &
    Carvalho 2015, "Gradient correction for polygonal and polyhedral finite elements",
    Sec. 3): add to every basis gradient the constant that makes its quadrature integral
    equal to ∮ φ_i n, the boundary integral of its (shared, conforming) trace.

    The quadrature of the fitted, non-polynomial basis is not exact, so ∫ ∇φ_i misses
    ∮ φ_i n by the quadrature error, and the linear patch test fails by that much. After
    the correction, K u = 0 at interior vertices for every linear u (the boundary terms of
    neighbouring cells cancel), while Σ_i ∇φ_i = 0 and Σ_i x_i ∇φ_iᵀ = I still hold
    pointwise (the exact integrals satisfy the same identities as the quadrature ones).

    ``grad`` (m, q, D, k), ``weights`` (m, q), ``exact`` (m, D, k): returns the corrected
    gradients (m, q, D, k).
    """
    vol = weights.sum(axis=1)
    miss = exact - np.einsum("mq,mqdk->mdk", weights, grad)
    return grad + (miss / vol[:, None, None])[:, None]


def grading_levels(P: np.ndarray) -> int:
    """Strips of :func:`graded_rule` for the fan triangles of polygons ``P`` (m, k, 2):
    none while their mean height is at most twice their mean base (2 |P| k / perimeter²;
    polygons of up to about twelve sides), then one more per doubling. The basis of an edge
    varies on the scale of the edge near it; a uniform rule on the thin fan triangles of a
    polygon of many sides misses that layer (the stiffness of a regular 50-gon is then
    24 % off, of a 200-gon 84 %)."""
    k = P.shape[1]
    e = np.roll(P, -1, axis=1) - P
    perimeter = np.linalg.norm(e, axis=2).sum(axis=1)
    area = 0.5 * np.abs(_cross2(P, np.roll(P, -1, axis=1)).sum(axis=1))
    aspect = float((2.0 * area * k / perimeter**2).max())
    return int(np.ceil(np.log2(aspect / 2.0))) if aspect > 2.0 else 0


MAX_DEGREE = 256  # the per-point basis of one k-gon holds ~10³ k² numbers (4 GB at k = 1000)


def check_degree(faces, what: str = "face"):
    """ElementError naming the first polygon of more than MAX_DEGREE sides."""
    big = np.flatnonzero(faces.lengths > MAX_DEGREE)
    if len(big):
        raise ElementError(f"element 'harmonic': {what} {big[0]} has {faces.lengths[big[0]]} corners; the harmonic "
                           f"basis is built for polygons of at most {MAX_DEGREE} (split it, or use vr, diamond, aw11 "
                           "or degoes20)")


def harmonic_local(x: np.ndarray, n_kernels: int, n_probes: int, offset: float, subdiv: int, dim: int,
                   quadrature: str = "subdivided", correct: bool = True, graded: bool = True):
    """Basis values and gradients at quadrature points of polygons ``x`` (m, k, D).

    ``correct``: exact linear reproduction (:func:`reproduce_linear`) and the gradient
    correction of :func:`correct_gradients` (exact linear patch test); off, the plain
    fitted basis of the reference code. Sources sit ``offset`` (polygon radius = 1) off
    their edge, but at most ``EDGE_OFFSET`` edge lengths: on polygons of many sides a
    fixed offset puts the sources of neighbouring edges much closer to each other than to
    the boundary, and the fit loses both its accuracy and its conditioning. ``graded``:
    the subdivided rule graded towards the edges on polygons of many sides
    (:func:`grading_levels`); off, 6 s² points per fan triangle whatever the shape.

    Returns points (m, q, D), weights (m, q), values (m, q, k) and gradients (m, q, D, k).
    """
    X, a, area, nrm, t1, t2 = polygon_frame(x)
    m, k, _ = X.shape
    c3 = X.mean(axis=1)
    Y = X - c3[:, None]
    scale = np.linalg.norm(Y, axis=2).max(axis=1)
    P = np.stack([np.einsum("mkd,md->mk", Y, t1), np.einsum("mkd,md->mk", Y, t2)], axis=2) / scale[:, None, None]
    A0, B0 = P, np.roll(P, -1, axis=1)
    e = B0 - A0
    out_n = np.stack([e[..., 1], -e[..., 0]], axis=2) / np.linalg.norm(e, axis=2, keepdims=True)
    tk = (np.arange(n_kernels) + 0.5) / n_kernels
    kern = (A0[:, :, None] * (1 - tk)[None, None, :, None] + B0[:, :, None] * tk[None, None, :, None]
            + np.minimum(offset, EDGE_OFFSET * np.linalg.norm(e, axis=2))[:, :, None, None] * out_n[:, :, None]
            ).reshape(m, k * n_kernels, 2)
    tp = np.arange(n_probes) / n_probes
    probes = (A0[:, :, None] * (1 - tp)[None, None, :, None] + B0[:, :, None] * tp[None, None, :, None]).reshape(m, -1, 2)
    hat = np.zeros((k, n_probes, k))
    ii = np.arange(k)
    hat[ii, :, ii] = 1 - tp
    hat[ii, :, (ii + 1) % k] = tp
    hat = hat.reshape(k * n_probes, k)

    ss = (kern**2).sum(-1)  # (m, NK)

    def inv_r2_log(pts):
        """1/|p − s_j|² and log|p − s_j| for points (m, q, 2), via one batched matmul."""
        r2 = pts @ np.transpose(kern, (0, 2, 1))
        r2 *= -2.0
        r2 += (pts**2).sum(-1)[:, :, None]
        r2 += ss[:, None, :]
        logr = np.log(r2)
        logr *= 0.5
        return np.reciprocal(r2, out=r2), logr

    _, logp = inv_r2_log(probes)
    A = np.concatenate([logp, probes, np.ones(probes.shape[:2] + (1,))], axis=2)
    # normal equations (as the reference code): small dense systems, one per polygon
    AtA = np.einsum("mpi,mpj->mij", A, A, optimize=True)
    coef = np.linalg.solve(AtA, np.einsum("mpi,pk->mik", A, hat, optimize=True))  # (m, NK + 3, k)
    nk = k * n_kernels
    if correct:
        coef = reproduce_linear(coef, P, nk)

    if quadrature == "area_fan":
        tris = quadrature_triangles(P, X, centre="area")  # (m, k, 3, 2)
        bary, wq = TRI_S6_BARY, TRI_S6_W
    else:
        tris = quadrature_triangles(P, X)
        bary, wq = graded_rule(subdiv, grading_levels(P) if graded else 0)
    qp = np.matmul(bary, tris).reshape(m, -1, 2)  # (Q, 3) @ (m, t, 3, 2)
    tarea = 0.5 * _cross2(tris[:, :, 1] - tris[:, :, 0], tris[:, :, 2] - tris[:, :, 0])
    weights = (tarea[:, :, None] * wq[None, None, :]).reshape(m, -1) * scale[:, None] ** 2
    C = coef[:, :nk]
    Cs = (C[:, :, None, :] * kern[:, :, :, None]).reshape(m, nk, 2 * k)
    vals = np.empty((m, qp.shape[1], k))
    g2 = np.empty((m, qp.shape[1], 2, k))
    step = max(1, CHUNK_ENTRIES // (m * nk))  # points per block: (m, block, sources) stays small
    for s in range(0, qp.shape[1], step):
        q = qp[:, s:s + step]
        W, L = inv_r2_log(q)
        vals[:, s:s + step] = L @ C + q @ coef[:, nk:nk + 2] + coef[:, None, nk + 2]
        # ∇ log|p − s| = (p − s)/|p − s|²
        WC = W @ C  # (m, q, k)
        WCs = W @ Cs  # (m, q, 2k)
        g2[:, s:s + step] = q[..., None] * WC[:, :, None, :] - WCs.reshape(m, -1, 2, k) + coef[:, None, nk:nk + 2, :]
    if correct:
        # ∮ φ_i n ds of the hat traces: half the outward edge normals (times length) of the two
        # edges at corner i, for a counter-clockwise polygon
        N = np.stack([e[..., 1], -e[..., 0]], axis=2)
        exact = 0.5 * np.transpose(N + np.roll(N, 1, axis=1), (0, 2, 1))  # (m, 2, k)
        g2 = correct_gradients(g2, weights / scale[:, None] ** 2, exact)
    if not (np.isfinite(g2).all() and np.isfinite(vals).all()):
        # a singular fit that numpy's solve let through (cells thinner than round-off):
        # the element reports it, naming the thinnest cell
        raise np.linalg.LinAlgError("the fitted basis is not finite")
    # back to the ambient frame
    frame = (np.stack([t1, t2], axis=1) / scale[:, None, None])[:, :, :dim]  # (m, 2, D), per unit length
    # g2 (m, q, 2, k) -> (m, q, D, k): two broadcast products (faster than einsum here)
    grad = g2[:, :, :1] * frame[:, None, 0, :, None] + g2[:, :, 1:] * frame[:, None, 1, :, None]
    pts = c3[:, None, :dim] + np.matmul(qp, frame * (scale**2)[:, None, None])
    return pts, weights, vals, grad


HARMONIC_PARAMETERS = {
    "kernels": Param(int, 4, "fundamental solutions per edge", maximum=64),
    "probes": Param(int, 16, "least-squares samples per edge", maximum=1024),
    "offset": Param(float, 0.25, "distance of the sources from the boundary (polygon radius = 1; at most half "
                    "the edge's length)", minimum=1e-12),
    "consistent": Param(bool, True, "exact linear reproduction and gradient correction (Talischi et al. 2015): "
                        "the linear patch test holds to round-off; false: the reference code's plain basis"),
}
