"""Exact answers on the unit sphere, the references of the tests and benchmarks of the
vector heat method: parallel transport along great circles and the logarithmic map."""

from __future__ import annotations

import numpy as np


def sphere_transport(points, source, vector) -> np.ndarray:
    """(n, 3) the tangent ``vector`` at the unit vector ``source`` carried along the great
    circle to each of ``points`` (projected onto the sphere): the rotation about
    source × q by the angle between them (the antipode keeps the vector: any circle)."""
    q = np.asarray(points, dtype=float)
    q = q / np.linalg.norm(q, axis=1, keepdims=True)
    p, v = np.asarray(source, dtype=float), np.asarray(vector, dtype=float)
    ax = np.cross(p, q)
    s = np.linalg.norm(ax, axis=1)
    ax = ax / np.where(s > 0, s, 1)[:, None]
    a = np.arctan2(s, q @ p)[:, None]
    return v * np.cos(a) + np.cross(ax, v) * np.sin(a) + ax * (ax @ v)[:, None] * (1 - np.cos(a))


def sphere_log_map(points, source, e1, e2) -> np.ndarray:
    """(n, 2) the logarithmic map at the unit vector ``source`` in the tangent frame
    (e1, e2): the great-circle distance times the initial direction of the circle."""
    q = np.asarray(points, dtype=float)
    q = q / np.linalg.norm(q, axis=1, keepdims=True)
    p = np.asarray(source, dtype=float)
    d = np.arccos(np.clip(q @ p, -1, 1))
    t = q - (q @ p)[:, None] * p
    t /= np.maximum(np.linalg.norm(t, axis=1, keepdims=True), 1e-300)
    return np.c_[d * (t @ e1), d * (t @ e2)]
