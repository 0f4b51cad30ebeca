"""Virtual vertices of polygons: the point p = Σ w_i x_i (affine weights, Σ w_i = 1) that
virtual refinement and the diamond Laplace insert into every polygon.

- ``area``: minimizes the sum of squared fan-triangle areas, minimum-norm weights (Bunge,
  Herholz, Kazhdan & Botsch 2020, "Polygon Laplacian made simple", Sec. 3.1);
- ``centroid``: the mean of the corners, w_i = 1/k;
- ``trace``: minimizes the trace of the refined stiffness (Bunge, Bukenberger, Wagner,
  Alexa & Botsch 2024, "Polygon Laplacian made robust"; :mod:`polyfem.elements.trace`).
"""

from __future__ import annotations

import numpy as np

from polyfem.elements.params import Param
from polyfem.elements.polygon import area_minimizer_weights, centroid_weights
from polyfem.elements.trace import trace_minimizer_weights
from polyfem.mesh.cache import cached

VIRTUAL_VERTEX = ("area", "centroid", "trace")
_WEIGHTS = {"area": area_minimizer_weights, "centroid": centroid_weights, "trace": trace_minimizer_weights}


def virtual_vertex_param(choices: tuple = VIRTUAL_VERTEX) -> Param:
    """The ``virtual_vertex`` parameter of a family (``choices``: the methods it supports)."""
    return Param(str, "area", "virtual vertex: " + " | ".join(choices), choices=tuple(choices))


def virtual_vertex_weights(x: np.ndarray, method: str) -> np.ndarray:
    """Affine weights of the virtual vertices.

    Parameters
    ----------
    x : (m, k, D) polygon corners
    method : "area", "centroid" or "trace"

    Returns
    -------
    (m, k) weights, each row summing to 1
    """
    if method not in _WEIGHTS:
        raise ValueError(f"unknown virtual_vertex {method!r}; choose one of {VIRTUAL_VERTEX}")
    return _WEIGHTS[method](x)


def mesh_virtual_weights(mesh, method: str, corners: dict | None = None) -> dict:
    """{degree: (m, k) weights} of every face group of ``mesh`` (``mesh.faces.groups()``),
    computed once per mesh: the trace minimizer is an iteration, and vr and diamond,
    stiffness and mass share it. ``corners``: the groups' (m, k, D) corner coordinates
    when the caller has them."""
    def build():
        return {k: virtual_vertex_weights(np.take(mesh.points, block, axis=0) if corners is None else corners[k], method)
                for k, (rows, block) in mesh.faces.groups().items()}

    return cached(mesh, ("virtual_vertex", method), build)
