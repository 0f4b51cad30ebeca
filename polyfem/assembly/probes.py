"""Point location: the map from DoF values to an FE function's values at points (probes),
through the element's sample simplices (exact where the family's function is P1 or P2 there),
and the cell-mean gradients of the same simplices."""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from polyfem.assembly.operators import refuse_surface
from polyfem.elements.base import get_element
from polyfem.elements.lagrange import VTK_TET10_EDGES, VTK_TRI6_EDGES
from polyfem.errors import ElementError


def point_interpolation(mesh, element, points, **params) -> tuple[sp.csr_matrix, bool]:
    """The map from DoF values to the FE function's values at ``points``.

    Each point is located in the element's sample simplices
    (:meth:`~polyfem.elements.base.Element.sample_simplices`: where the function is P1 or
    P2) through a k-d tree of their centroids, and evaluated by the simplex's Lagrange
    basis. A point on a face shared by several cells takes the first; conforming families
    agree there.

    Parameters
    ----------
    mesh : Mesh (planar or volume)
    element : element name, spec or object
    points : (p, D) array_like

    Returns
    -------
    E : (p, n_dofs) scipy.sparse.csr_matrix
        ``E @ u`` are the values (per component for a (n, c) array).
    exact : bool
        False when the family has no pointwise basis and a linear reconstruction is used.

    Raises
    ------
    ElementError for a surface mesh or a point outside the mesh (naming the point).
    """
    refuse_surface(mesh, "point values (probes) need a planar or volume mesh, not a surface")
    pts = np.atleast_2d(np.asarray(points, dtype=float))
    d = mesh.dim
    if pts.shape[1] != d:
        raise ElementError(f"a point of a {d}D mesh has {d} coordinates, got {pts.shape[1]}")
    el = get_element(element, mesh, **params)
    S = el.samples(mesh)
    return sample_interpolation(S, pts, d), S.exact


#: ``extrapolate``: how far outside (the least barycentric coordinate) a point may lie


EXTRAPOLATE_LIMIT = 0.5


def sample_interpolation(S, pts: np.ndarray, d: int, extrapolate: bool = False) -> sp.csr_matrix:
    """(p, n_dofs) CSR: the values at the points ``pts`` (p, d) of the function that is P1 or
    P2 on the sample simplices ``S`` (:class:`~polyfem.elements.sampling.SampleSimplices`),
    located through a k-d tree of the simplex centroids (see :func:`point_interpolation`).

    ``extrapolate``: a point outside every simplex takes the linear (P1: exact for linear
    functions) extension of the nearest candidate's, up to :data:`EXTRAPOLATE_LIMIT`
    outside it. Why: a pressure on the refinement of another element (the face points of
    bent faces differ) is evaluated at points of the displacement's bent boundary faces,
    a fraction of a cell outside its own refinement."""
    from scipy.spatial import cKDTree

    corners = S.points[S.simplices[:, : d + 1]]  # (s, d+1, d)
    tree = cKDTree(corners.mean(axis=1))
    k = min(len(corners), 24)
    _, cand = tree.query(pts, k=k)
    cand = cand.reshape(len(pts), k)
    lam = barycentric(corners[cand], pts[:, None, :])  # (p, k, d+1)
    tol = 1e-9
    inside = lam.min(axis=2) >= -tol
    found = inside.any(axis=1)
    outside = np.zeros(len(pts), dtype=bool)
    if not found.all():  # the nearest centroids missed it (stretched simplices): all of them
        for i in np.flatnonzero(~found):
            lam_all = barycentric(corners, pts[i][None, :])
            ok = np.flatnonzero(lam_all.min(axis=1) >= -tol)
            if not len(ok):
                best = int(np.argmax(lam_all.min(axis=1)))
                if not extrapolate or lam_all[best].min() < -EXTRAPOLATE_LIMIT:
                    raise ElementError(f"point {pts[i].tolist()} is outside the mesh")
                ok, outside[i] = [best], True
            cand[i, 0], lam[i, 0], inside[i, 0] = ok[0], lam_all[ok[0]], True
    first = inside.argmax(axis=1)
    simplex = cand[np.arange(len(pts)), first]
    lam = lam[np.arange(len(pts)), first]
    lam = np.where(outside[:, None], lam, np.clip(lam, 0.0, 1.0))
    lam /= lam.sum(axis=1, keepdims=True)
    if S.degree == 1:
        phi = lam
    else:
        edges = TRI6_EDGES if d == 2 else TET10_EDGES
        phi = np.concatenate([lam * (2 * lam - 1), 4 * lam[:, edges[:, 0]] * lam[:, edges[:, 1]]], axis=1)
    nodes = S.simplices[simplex][:, : phi.shape[1]]
    W = sp.csr_matrix((phi.ravel(), (np.repeat(np.arange(len(pts)), nodes.shape[1]), nodes.ravel())),
                      shape=(len(pts), len(S.points)))
    return (W @ S.interp).tocsr()


def probe(mesh, element, u, points, **params) -> np.ndarray:
    """The FE function with DoF values ``u`` ((n,) or (n, c)) at ``points`` (p, D): (p,)
    or (p, c). See :func:`point_interpolation`."""
    E, _ = point_interpolation(mesh, element, points, **params)
    return E @ np.asarray(u)


def cell_gradients(mesh, element, U, **params) -> tuple[np.ndarray, bool]:
    """The mean gradient of the FE fields over every cell, from the element's sample
    simplices (:meth:`~polyfem.elements.base.Element.sample_simplices`): the gradient at each
    simplex's centroid (its mean: P2 gradients are linear) weighted by the simplex's size.

    Parameters
    ----------
    U : (n,) or (n, c) DoF values

    Returns
    -------
    G : (n_cells, d, c) the mean of ∂u_c/∂x_d over each cell (faces of a planar mesh)
    exact : bool, False for a family sampled by a linear reconstruction
    """
    refuse_surface(mesh, "cell gradients need a planar or volume mesh, not a surface")
    el = get_element(element, mesh, **params)
    S = el.samples(mesh)
    if S.cells is None:
        raise ElementError(f"element {el.name!r} does not say which cell its sample simplices belong to")
    U = np.asarray(U, dtype=float)
    U = U.reshape(len(U), -1)
    d = mesh.dim
    size, grad_lam = simplex_geometry(S, d)
    node_vals = (S.interp @ U)[S.simplices]  # (s, nodes, c)
    if S.degree == 1:
        g = np.einsum("sdi,sic->sdc", grad_lam, node_vals)
    else:  # at the centroid λ = 1/(d+1): corners (4λ − 1)∇λ_i, edges 4λ (∇λ_i + ∇λ_j)
        lam = 1.0 / (d + 1)
        edges = TRI6_EDGES if d == 2 else TET10_EDGES
        g = (4 * lam - 1) * np.einsum("sdi,sic->sdc", grad_lam, node_vals[:, : d + 1])
        ge = grad_lam[:, :, edges[:, 0]] + grad_lam[:, :, edges[:, 1]]  # (s, d, e)
        g += 4 * lam * np.einsum("sde,sec->sdc", ge, node_vals[:, d + 1:])
    nc = mesh.n_cells  # cells of a volume mesh, faces of a planar one
    vol = np.bincount(S.cells, size, minlength=nc)
    G = np.stack([np.stack([np.bincount(S.cells, size * g[:, i, c], minlength=nc) for c in range(U.shape[1])], axis=1)
                  for i in range(d)], axis=1)
    return G / np.where(vol > 0, vol, 1.0)[:, None, None], S.exact


def simplex_geometry(S, d: int) -> tuple[np.ndarray, np.ndarray]:
    """(vol (s,), grad_lam (s, d, d+1)): the size of every sample simplex of ``S`` and the
    gradients of its barycentric coordinates (column i: ∇λ_i)."""
    corners = S.points[S.simplices[:, : d + 1]]
    T = corners[:, 1:] - corners[:, :1]  # (s, d, d): rows are edge vectors
    inv = np.linalg.inv(T)  # columns: gradients of λ_1..λ_d
    grad_lam = np.concatenate([-inv.sum(axis=2, keepdims=True), inv], axis=2)
    return np.abs(np.linalg.det(T)) / (2 if d == 2 else 6), grad_lam


# VTK's edge order of the quadratic triangle and tetrahedron (the P2 sample simplices)
TRI6_EDGES = np.array(VTK_TRI6_EDGES)
TET10_EDGES = np.array(VTK_TET10_EDGES)


def barycentric(corners, x):
    """Barycentric coordinates (..., d+1) of points x (..., d) in simplices (..., d+1, d)."""
    T = np.swapaxes(corners[..., 1:, :] - corners[..., :1, :], -1, -2)  # (..., d, d)
    with np.errstate(all="ignore"):
        lam = np.linalg.solve(T, (x - corners[..., 0, :])[..., None])[..., 0]
    lam = np.nan_to_num(lam, nan=-1.0)
    return np.concatenate([1 - lam.sum(axis=-1, keepdims=True), lam], axis=-1)
