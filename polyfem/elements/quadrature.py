"""Quadrature rules on the reference triangle and tetrahedron (barycentric points, weights
summing to 1). Pure data and numpy: every family and geometry module may import this.

Index order: ``*_BARY`` arrays are (number of points, number of corners); ``*_W`` (number
of points,).
"""

from __future__ import annotations

import functools

import numpy as np

# degree 2, the three edge midpoints of a triangle (weights 1/3 each)
TRI_MIDPOINTS_BARY = np.array([[0.5, 0.5, 0.0], [0.0, 0.5, 0.5], [0.5, 0.0, 0.5]])

# degree 2, four points of a tetrahedron (weights 1/4 each)
_A, _B = 0.5854101966249685, 0.1381966011250105
TET_DEGREE2_BARY = np.full((4, 4), _B) + np.eye(4) * (_A - _B)

# degree 4, six-point Gauss rule on a triangle (Dunavant)
_GA, _GB = 0.445948490915965, 0.091576213509771
_GWA, _GWB = 0.223381589678011, 0.109951743655322
TRI_GAUSS6_BARY = np.array([[_GA, _GA, 1 - 2 * _GA], [_GA, 1 - 2 * _GA, _GA], [1 - 2 * _GA, _GA, _GA],
                            [_GB, _GB, 1 - 2 * _GB], [_GB, 1 - 2 * _GB, _GB], [1 - 2 * _GB, _GB, _GB]])
TRI_GAUSS6_W = np.array([_GWA] * 3 + [_GWB] * 3)

# degree 3, six points with weights 1/6: the rule of the polyLaplace harmonic code
_S6 = np.array([0.659027622374092, 0.231933368553031, 0.109039009072877])
TRI_S6_BARY = np.array([_S6[list(p)] for p in ((0, 1, 2), (0, 2, 1), (1, 0, 2), (1, 2, 0), (2, 0, 1), (2, 1, 0))])
TRI_S6_W = np.full(6, 1 / 6)


def subdivided_rule(s: int):
    """The degree-4 Gauss rule on a triangle split into s² similar parts.

    Returns
    -------
    bary : (6 s², 3) barycentric points; weights : (6 s²,) summing to 1
    """
    pts, wts = [], []
    for i in range(s):
        for j in range(s - i):
            corners = [np.array([i, j]), np.array([i + 1, j]), np.array([i, j + 1])]  # upward sub-triangle
            tris = [corners]
            if i + j < s - 1:
                tris.append([np.array([i + 1, j]), np.array([i + 1, j + 1]), np.array([i, j + 1])])
            for t in tris:
                uv = np.array(t, dtype=float) / s  # (3, 2) in (λ1, λ2) of the big triangle
                sub = TRI_GAUSS6_BARY @ uv
                pts.append(np.column_stack([1 - sub.sum(axis=1), sub]))
                wts.append(TRI_GAUSS6_W / s**2)
    return np.concatenate(pts), np.concatenate(wts)


@functools.lru_cache(maxsize=64)
def graded_rule(s: int, levels: int):
    """:func:`subdivided_rule` graded towards the edge (1, 2) of the triangle (0, 1, 2).

    The triangle is cut into strips parallel to that edge at the fractions
    t = ½, ¾, …, 1 − 2^-levels of the way from corner 0 (a triangle, then ``levels``
    trapezoids of two triangles each), and every piece carries the s²-subdivided rule. For
    the thin fan triangles of a polygon of many sides (base b, height H ≫ b) the last strip
    is about as wide as the base, so functions that vary on the scale of b near the base
    (harmonic bases of short edges) are resolved. ``levels = 0`` is the plain rule.

    Returns
    -------
    bary : (6 s² (2 levels + 1), 3) barycentric points; weights : (same,) summing to 1
    """
    b0, w0 = subdivided_rule(s)
    if levels <= 0:
        return b0, w0  # (cached: read-only use)
    t = np.concatenate([[0.0], 1.0 - 0.5 ** np.arange(1, levels + 1), [1.0]])

    def side(tt, corner):  # barycentric point at fraction tt from corner 0 towards corner
        p = np.array([1.0 - tt, 0.0, 0.0])
        p[corner] = tt
        return p

    pieces = [np.array([[1.0, 0, 0], side(t[1], 1), side(t[1], 2)])]
    for lo, hi in zip(t[1:-1], t[2:]):
        a1, b1, a2, b2 = side(lo, 1), side(lo, 2), side(hi, 1), side(hi, 2)
        pieces += [np.array([a1, a2, b2]), np.array([a1, b2, b1])]
    bary = np.concatenate([b0 @ V for V in pieces])
    w = np.concatenate([w0 * abs(np.linalg.det(V)) for V in pieces])
    return bary, w


def _tet14():
    """Positive 14-point degree-5 rule on the tetrahedron."""
    a1, a2, b3 = 0.3108859192633006, 0.0927352503108912, 0.0455037041256496
    w1, w2, w3 = 0.1126879257180162, 0.0734930431163619, 0.0425460207770812
    pts, wts = [], []
    for a, w in ((a1, w1), (a2, w2)):
        for i in range(4):
            p = np.full(4, a)
            p[i] = 1 - 3 * a
            pts.append(p)
            wts.append(w)
    for i in range(4):
        for j in range(i + 1, 4):
            p = np.full(4, 0.5 - b3)
            p[[i, j]] = b3
            pts.append(p)
            wts.append(w3)
    return np.array(pts), np.array(wts)


TET_GAUSS14_BARY, TET_GAUSS14_W = _tet14()
