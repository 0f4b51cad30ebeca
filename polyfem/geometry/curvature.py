"""Curvature from a Laplacian: the mean curvature normal Δx = −2 H n (Meyer, Desbrun,
Schröder & Barr 2003, *Discrete differential-geometry operators for triangulated
2-manifolds*, Sec. 3–4) with any operator, and the Gaussian curvature by the angle defect.
"""

from __future__ import annotations

import numpy as np

from polyfem.elements.polygon import vertex_areas
from polyfem.elements.polygon import corner_angles
from polyfem.errors import MeshError
from polyfem.geometry.laplacians import weak_pair


def _surface(mesh, what: str):
    if mesh.kind != "surface":
        raise MeshError(f"{what} needs a surface mesh (points in 3D), got a {mesh.kind} mesh")


def vertex_normals(mesh) -> np.ndarray:
    """(n, 3) unit normals: the sum of the vector areas of the faces at each vertex (the
    faces' orientation: outward on a consistently oriented closed surface)."""
    _surface(mesh, "vertex normals")
    f = mesh.faces
    va = mesh.face_vector_areas
    n = np.stack([np.bincount(f.values, np.repeat(va[:, d], f.lengths), minlength=mesh.n_vertices) for d in range(3)], 1)
    norm = np.linalg.norm(n, axis=1, keepdims=True)
    return n / np.where(norm > 0, norm, 1.0)


def mean_curvature_normal(mesh, element="p1", **params) -> np.ndarray:
    """(n, 3) H n = −½ Δx = ½ M⁻¹ K x with the element's stiffness and lumped mass (its
    consistent mass where the lumped one is not diagonal)."""
    _surface(mesh, "mean curvature")
    K, solve_mass = weak_pair(mesh, element, "mean_curvature", **params)
    return 0.5 * solve_mass(K @ mesh.points)


def mean_curvature(mesh, element="p1", **params) -> np.ndarray:
    """(n,) signed mean curvature H = (H n)·n, positive on a sphere with outward normals
    (H = 1/r: the mean of the principal curvatures). ``element``: "cotan" (p1), any
    element with a stiffness and a mass."""
    return np.einsum("nd,nd->n", mean_curvature_normal(mesh, element, **params), vertex_normals(mesh))


def gaussian_curvature(mesh, integrated: bool = False) -> np.ndarray:
    """(n,) Gaussian curvature by the angle defect: 2π − Σ corner angles at an interior
    vertex, π − Σ at a boundary vertex, divided by the vertex area (a 1/k share of each
    face's area), or the defect itself with ``integrated=True`` (Σ = 2π χ, Gauss–Bonnet)."""
    _surface(mesh, "Gaussian curvature")
    a, _, _, angle = corner_angles(mesh)
    angles = np.bincount(a, angle, minlength=mesh.n_vertices)
    defect = np.where(mesh.is_boundary_vertex, np.pi, 2 * np.pi) - angles
    return defect if integrated else defect / vertex_areas(mesh)
