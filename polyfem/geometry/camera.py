"""A default camera for a surface from its principal axes, so that a scanned or modelled
object is seen from its broad side and upright whatever axis its file calls up."""

from __future__ import annotations

import numpy as np


def principal_camera(points, weights=None) -> tuple[np.ndarray, np.ndarray]:
    """The direction towards the camera and the picture's up direction of ``points``.

    The object's frame is its file's coordinate axes, unless its principal axes (of the
    covariance) enclose it in a box of less than 0.7 times the volume — an object stored
    rotated. In that frame the camera looks along the axis of least spread (the broad side
    faces it) and up is the axis of middle spread, so that the longest extent runs across the
    (wide) picture; when the two larger spreads differ by less than 25 % (Spot, the bunny)
    the one closer to the file's y axis is up, the convention of OBJ and PLY models. Signs:
    up points along the positive file axis it is closest to, and the camera sits on the
    positive side of the file axis closest to the view direction.

    Parameters
    ----------
    points : (n, 3) array
    weights : optional (n,) non-negative weights (vertex areas), default uniform

    Returns
    -------
    view : (3,) unit vector from the object towards the camera
    up : (3,) unit vector, orthogonal to ``view``
    """
    X = np.asarray(points, dtype=float)
    if X.ndim != 2 or X.shape[1] != 3 or len(X) < 3 or not np.isfinite(X).all():
        raise ValueError(f"principal_camera: points must be a finite (n >= 3, 3) array, got shape {X.shape}")
    w = np.ones(len(X)) if weights is None else np.asarray(weights, dtype=float)
    c = (w[:, None] * X).sum(0) / w.sum()
    Y = X - c
    cov = (w[:, None, None] * Y[:, :, None] * Y[:, None, :]).sum(0) / w.sum()
    _, vec = np.linalg.eigh(cov)
    frame = np.eye(3)
    if np.prod(np.ptp(Y @ vec, axis=0)) < 0.7 * np.prod(np.ptp(Y, axis=0)):
        frame = vec
    spread = np.einsum("ij,jk,ki->i", frame.T, cov, frame)
    order = np.argsort(spread)  # ascending
    view, mid, big = frame[:, order[0]], frame[:, order[1]], frame[:, order[2]]
    up = mid
    if spread[order[2]] < 1.25 * spread[order[1]] and abs(big[1]) > abs(mid[1]):
        up = big
    up = up * np.sign(up[np.argmax(np.abs(up))])
    view = view * np.sign(view[np.argmax(np.abs(view))])
    return view / np.linalg.norm(view), up / np.linalg.norm(up)
