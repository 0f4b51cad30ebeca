"""The tufted Laplacian of Sharp & Crane 2020, *A Laplacian for nonmanifold triangle
meshes* (SGP), through the ``robust_laplacian`` package (the authors' implementation): the
cotan Laplacian of the intrinsic Delaunay triangulation of the mesh's tufted cover, with
its lumped (diagonal) mass, after an intrinsic mollification of near-degenerate triangles
(``mollify``: the factor of the mean edge length, the package's default 1e-5).

K is symmetric, semi-definite, with non-negative edge weights (intrinsic Delaunay); on a
Delaunay triangle mesh it equals the cotan Laplacian (p1) with its lumped mass. Polygon
faces are fan-triangulated about their first corner. Only the lumped mass exists: the
consistent one is the same matrix.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from polyfem.elements.base import OperatorElement, register
from polyfem.elements.params import Param
from polyfem.elements.polygon import corner_fans
from polyfem.errors import ElementError


@register
class TuftedLaplacian(OperatorElement):
    """Sharp & Crane's tufted (intrinsic Delaunay) Laplacian: stiffness and lumped mass."""

    name = "tufted"

    summary = "the tufted cover Laplacian for non-manifold meshes (robust_laplacian)"
    kinds = ("planar", "surface")
    no_gradient = "an intrinsic operator"
    parameters = {"mollify": Param(float, 1e-5, "intrinsic mollification, a factor of the mean edge length",
                                   minimum=0.0)}
    paper = "Sharp & Crane 2020, A Laplacian for nonmanifold triangle meshes (robust_laplacian)"

    def operator_pair(self, mesh):
        try:
            import robust_laplacian
        except ImportError:
            raise ElementError("element 'tufted' needs the robust_laplacian package (pip install "
                               "robust_laplacian)") from None
        X = mesh.points if mesh.dim == 3 else np.column_stack([mesh.points, np.zeros(mesh.n_vertices)])
        K, M = robust_laplacian.mesh_laplacian(np.ascontiguousarray(X, dtype=np.float64),
                                               np.ascontiguousarray(corner_fans(mesh), dtype=np.int64),
                                               mollify_factor=float(self.params["mollify"]))
        return sp.csr_matrix(K), sp.csr_matrix(M)


def point_cloud_laplacian(points, n_neighbors: int = 30, mollify: float = 1e-5):
    """Sharp & Crane's point-cloud Laplacian (robust_laplacian): the tufted Laplacian of a
    local triangulation of each point's ``n_neighbors`` nearest neighbours.

    Parameters
    ----------
    points : (n, 3) array
    n_neighbors : neighbours per point (the package's default 30)

    Returns
    -------
    K : (n, n) CSR, symmetric positive semi-definite (the Laplacian is −M⁻¹K);
    M : (n, n) CSR diagonal mass (area per point)
    """
    try:
        import robust_laplacian
    except ImportError:
        raise ElementError("point_cloud_laplacian needs the robust_laplacian package (pip install robust_laplacian)") from None
    P = np.asarray(points, dtype=np.float64)
    if P.ndim != 2 or P.shape[1] not in (2, 3) or len(P) < 4 or not np.isfinite(P).all():
        raise ElementError(f"point_cloud_laplacian: points must be a finite (n, 3) array with n >= 4, got shape {P.shape}")
    if P.shape[1] == 2:
        P = np.column_stack([P, np.zeros(len(P))])
    if not (isinstance(n_neighbors, (int, np.integer)) and 3 <= n_neighbors < len(P)):
        raise ElementError(f"point_cloud_laplacian: n_neighbors must be an integer in [3, {len(P) - 1}], got {n_neighbors!r}")
    K, M = robust_laplacian.point_cloud_laplacian(np.ascontiguousarray(P), mollify_factor=float(mollify),
                                                  n_neighbors=int(n_neighbors))
    return sp.csr_matrix(K), sp.csr_matrix(M)


def tufted_laplacian(points, faces, mollify: float = 1e-5):
    """Sharp & Crane's tufted Laplacian of a triangle soup that :class:`polyfem.Mesh` would
    refuse: non-manifold edges and vertices, inconsistent orientation (robust_laplacian).

    Parameters
    ----------
    points : (n, 3) array
    faces : (m, 3) vertex indices (polygons: fan-triangulate them first)

    Returns
    -------
    K : (n, n) CSR, symmetric positive semi-definite; M : (n, n) CSR diagonal (lumped)
    """
    try:
        import robust_laplacian
    except ImportError:
        raise ElementError("tufted_laplacian needs the robust_laplacian package (pip install robust_laplacian)") from None
    P = np.asarray(points, dtype=np.float64)
    F = np.asarray(faces)
    if P.ndim != 2 or P.shape[1] not in (2, 3) or not np.isfinite(P).all():
        raise ElementError(f"tufted_laplacian: points must be a finite (n, 3) array, got shape {P.shape}")
    if F.ndim != 2 or F.shape[1] != 3 or not np.issubdtype(F.dtype, np.integer):
        raise ElementError(f"tufted_laplacian: faces must be an (m, 3) integer array of triangles, got {F.shape}")
    bad = np.flatnonzero((F < 0).any(axis=1) | (F >= len(P)).any(axis=1))
    if len(bad):
        raise ElementError(f"tufted_laplacian: face {bad[0]} has a vertex index outside [0, {len(P) - 1}]")
    rep = np.flatnonzero((F[:, 0] == F[:, 1]) | (F[:, 1] == F[:, 2]) | (F[:, 0] == F[:, 2]))
    if len(rep):
        raise ElementError(f"tufted_laplacian: face {rep[0]} repeats a vertex")
    if P.shape[1] == 2:
        P = np.column_stack([P, np.zeros(len(P))])
    K, M = robust_laplacian.mesh_laplacian(np.ascontiguousarray(P), np.ascontiguousarray(F, dtype=np.int64),
                                           mollify_factor=float(mollify))
    return sp.csr_matrix(K), sp.csr_matrix(M)
