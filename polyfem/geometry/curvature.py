"""Curvature from a Laplacian: the mean curvature normal Δx = −2 H n (Meyer, Desbrun,
Schröder & Barr 2003, *Discrete differential-geometry operators for triangulated
2-manifolds*, Sec. 3–4) with any operator, and the Gaussian curvature by the angle defect.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from polyfem.elements.polygon import vertex_areas
from polyfem.elements.polygon import corner_angles
from polyfem.errors import ElementError, MeshError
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


def gaussian_curvature(mesh, integrated: bool = False, boundary: str = "turning") -> np.ndarray:
    """(n,) Gaussian curvature by the angle defect, divided by the vertex area (a 1/k share
    of each face's area), or the defect itself with ``integrated=True``.

    At an interior vertex the defect is 2π − Σ corner angles. At a boundary vertex,
    ``boundary="turning"`` (default) gives π − Σ: the boundary's turning angle (its
    integrated geodesic curvature), so that the sum over all vertices is 2π χ for surfaces
    with boundary too (Gauss–Bonnet). ``boundary="full"`` gives 2π − Σ at every vertex, the
    convention of libigl's ``gaussian_curvature`` (larger by π at each boundary vertex).
    """
    _surface(mesh, "Gaussian curvature")
    if boundary not in ("turning", "full"):
        raise ElementError(f"gaussian_curvature: boundary must be 'turning' or 'full', got {boundary!r}")
    a, _, _, angle = corner_angles(mesh)
    angles = np.bincount(a, angle, minlength=mesh.n_vertices)
    full = np.full(mesh.n_vertices, 2 * np.pi)
    if boundary == "turning":
        full[mesh.is_boundary_vertex] = np.pi
    defect = full - angles
    return defect if integrated else defect / vertex_areas(mesh)


def tangent_frames(normals: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two (n, 3) unit tangents (e1, e2) with (e1, e2, n) right-handed: e1 is the unit
    projection of the coordinate axis least aligned with n."""
    n = np.asarray(normals, dtype=float)
    axis = np.eye(3)[np.argmin(np.abs(n), axis=1)]
    e1 = axis - np.einsum("nd,nd->n", axis, n)[:, None] * n
    e1 /= np.linalg.norm(e1, axis=1, keepdims=True)
    return e1, np.cross(n, e1)


def tangent_gradient_operator(X, e1, e2, i, j) -> tuple[sp.csr_matrix, np.ndarray]:
    """The least-squares gradient in tangent planes from differences along pairs.

    At each point p the gradient g_p in its frame (e1_p, e2_p) minimizes
    Σ_(i = p) w (g·t_ij − (f_j − f_p))², t_ij the projection of x_j − x_i into the frame,
    w = 1 / |t_ij|² (each neighbour's direction counts alike).

    Parameters
    ----------
    X : (n, 3) points; e1, e2 : (n, 3) tangent frames
    i, j : (m,) the pairs (i the point whose gradient uses j)

    Returns
    -------
    G : (2n, n) CSR, rows 2p and 2p + 1 the gradient at p in (e1_p, e2_p)
    degenerate : (n,) bool, points whose pairs span fewer than two directions (their rows
        are 0)
    """
    n = len(X)
    v = X[j] - X[i]
    a, b = np.einsum("nd,nd->n", v, e1[i]), np.einsum("nd,nd->n", v, e2[i])
    w = 1.0 / np.maximum(a * a + b * b, 1e-300)
    A11, A12, A22 = (np.bincount(i, w * x, minlength=n) for x in (a * a, a * b, b * b))
    det = A11 * A22 - A12 * A12
    degenerate = det <= 1e-12 * (A11 + A22) ** 2
    det = np.where(degenerate, np.inf, det)
    # g_p = A_p⁻¹ Σ w t_pj (f_j − f_p)
    ca = (A22[i] * a - A12[i] * b) * w / det[i]
    cb = (A11[i] * b - A12[i] * a) * w / det[i]
    rows = np.concatenate([2 * i, 2 * i + 1, 2 * i, 2 * i + 1])
    cols = np.concatenate([j, j, i, i])
    G = sp.csr_matrix((np.concatenate([ca, cb, -ca, -cb]), (rows, cols)), shape=(2 * n, n))
    return G, degenerate


def _face_pairs(mesh) -> tuple[np.ndarray, np.ndarray]:
    """Every ordered pair (i, j) of distinct corners of a face (batched by face degree):
    the edges of a triangle mesh, twice each; on polygons the chords across faces too."""
    f = mesh.faces
    ii, jj = [], []
    for k in np.unique(f.lengths):
        rows = np.flatnonzero(f.lengths == k)
        V = f.values[f.offsets[rows][:, None] + np.arange(k)]
        p, q = np.nonzero(~np.eye(k, dtype=bool))
        ii.append(V[:, p].ravel())
        jj.append(V[:, q].ravel())
    return np.concatenate(ii), np.concatenate(jj)


def principal_curvatures(mesh, element="p1", **params):
    """Principal curvatures and directions at every vertex, on any polygon mesh.

    The second fundamental form B is fitted, per vertex, to the normal curvatures along the
    edges to its neighbours (Meyer, Desbrun, Schröder & Barr 2003, Sec. 5.2; Taubin 1995):
    κ_ij = −2 (x_j − x_i)·n_i / ‖x_j − x_i‖² ≈ tᵀ B t, t the edge's unit direction in the
    tangent plane, least squares weighted by the edge length squared; on polygons the
    chords to the face's other corners count too (on a quad mesh the four edge directions
    alone leave the off-diagonal of B undetermined). Its eigenvectors are
    the directions and its eigenvalue gap κ1 − κ2; the mean (κ1 + κ2)/2 is H from the
    Laplacian of ``element`` (:func:`mean_curvature`). Meyer et al.'s κ = H ± √(H² − K) with
    the angle defect K is not used: near umbilics (a sphere) the root turns an O(h²) error
    of H² − K into an O(h) error of the curvatures (0.55 at the valence-5 vertices of a
    2 562-vertex icosphere, against 4e-3 here).

    Parameters
    ----------
    mesh : surface Mesh
    element : the operator of H (``"cotan"``/``"p1"`` or any element with a mass)

    Returns
    -------
    k1, k2 : (n,) κ1 ≥ κ2 (signed as :func:`mean_curvature`: positive on a sphere with
        outward normals)
    d1, d2 : (n, 3) unit principal directions of κ1 and κ2, tangent, orthogonal; at an
        umbilic (κ1 = κ2) they are the fit's, arbitrary in theory

    libigl's ``principal_curvature`` fits a quadric to a two-ring instead (Panozzo et al.
    2010); its PV1/PD1 are κ1/d1 here, same signs on a consistently oriented surface.
    docs/geometry.md compares the two.
    """
    _surface(mesh, "principal curvatures")
    n = vertex_normals(mesh)
    H = mean_curvature(mesh, element, **params)
    i, j = _face_pairs(mesh)
    X = mesh.points
    v = X[j] - X[i]
    l2 = np.einsum("nd,nd->n", v, v)
    kappa = -2 * np.einsum("nd,nd->n", v, n[i]) / l2  # positive where the surface bends away from n
    e1, e2 = tangent_frames(n)
    a, b = np.einsum("nd,nd->n", v, e1[i]), np.einsum("nd,nd->n", v, e2[i])
    t = np.hypot(a, b)
    keep = t > 0
    a, b = a / np.where(keep, t, 1), b / np.where(keep, t, 1)
    rows = np.stack([a * a, 2 * a * b, b * b], 1)  # κ = [b11, b12, b22] · rows
    w = np.where(keep, l2, 0.0)
    N = mesh.n_vertices
    A = np.stack([np.bincount(i, w * rows[:, p] * rows[:, q], minlength=N) for p in range(3) for q in range(3)],
                 1).reshape(N, 3, 3)
    r = np.stack([np.bincount(i, w * rows[:, p] * kappa, minlength=N) for p in range(3)], 1)
    A += 1e-12 * np.trace(A, axis1=1, axis2=2)[:, None, None] * np.eye(3)  # a vertex of < 3 directions
    b11, b12, b22 = np.linalg.solve(A, r[..., None])[..., 0].T
    # the eigenvector of the larger eigenvalue of [[b11, b12], [b12, b22]]: angle θ with
    # tan 2θ = 2 b12 / (b11 − b22)
    theta = 0.5 * np.arctan2(2 * b12, b11 - b22)
    half = 0.5 * np.hypot(b11 - b22, 2 * b12)  # (κ1 − κ2) / 2 of the fitted tensor
    k1, k2 = H + half, H - half
    c, s = np.cos(theta), np.sin(theta)
    d1 = c[:, None] * e1 + s[:, None] * e2
    d2 = np.cross(n, d1)
    return k1, k2, d1, d2
