"""Parameterization. Harmonic maps of a disk-like surface (Tutte 1963 with uniform weights;
Eck, DeRose, Duchamp, Hoppe, Lounsbery & Stuetzle 1995 and Floater 1997 with cotan or
mean value weights): the boundary loop is pinned to the unit circle (or square) by arc
length and the interior solves L u = 0 for each coordinate. Convex boundary and positive
weights (uniform, mean value; cotan on a Delaunay mesh) give a bijection (Tutte, Floater);
``fold_overs`` counts the faces that a parameterization turns over.

Free-boundary conformal maps of surfaces with boundary (:func:`lscm`,
:func:`spectral_conformal`) minimize the conformal energy of :func:`conformal_energy`;
:func:`distortion` measures angle and area distortion per face.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import eigsh

from polyfem.errors import MeshError
from polyfem.geometry.laplacians import OPERATOR_NAMES, laplacian, vertex_element
from polyfem.geometry.patches import boundary_loops
from polyfem.assembly import stiffness
from polyfem.solvers import factorized


def boundary_loop(mesh) -> np.ndarray:
    """The vertices of the mesh's single boundary loop, in order (MeshError unless the
    boundary is one loop: a disk)."""
    if mesh.kind == "volume":
        raise MeshError("parameterize: a disk-like surface or planar mesh is parameterized, got a volume mesh")
    try:
        loops = boundary_loops(mesh)
    except MeshError as exc:
        raise MeshError(f"parameterize: {str(exc).removeprefix('boundary loops: ')}") from None
    if not loops:
        raise MeshError("parameterize: the mesh has no boundary (a closed surface): cut it open first "
                        "(geometry.patch: in a case, polyfem.geometry.geodesic_disk in Python)")
    if len(loops) > 1:
        raise MeshError(f"parameterize: the boundary has {len(loops)} loops (of {', '.join(str(len(lp)) for lp in loops[:4])}"
                        f"{', ...' if len(loops) > 4 else ''} edges): the mesh is not a disk; fill the other holes "
                        "(geometry.fill_holes: true in a case, polyfem.geometry.fill_holes in Python)")
    return loops[0]


def parameterize(mesh, element="p1", boundary: str = "circle") -> np.ndarray:
    """(n, 2) UV coordinates of a disk-like mesh.

    Parameters
    ----------
    element : "uniform" (Tutte), "mean_value" (Floater), "cotan" / "p1" or any element with
        a stiffness on the vertices (its K rows are the weights)
    boundary : "circle" or "square" (the loop by arc length)
    """
    if boundary not in ("circle", "square"):
        raise MeshError(f"parameterize: boundary must be 'circle' or 'square', got {boundary!r}")
    loop = boundary_loop(mesh)
    X = mesh.points
    seg = np.linalg.norm(X[np.roll(loop, -1)] - X[loop], axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)[:-1]]) / seg.sum()
    if boundary == "circle":
        uvb = np.c_[np.cos(2 * np.pi * s), np.sin(2 * np.pi * s)]
    else:
        q = 4 * s
        side, r = np.floor(q).astype(int) % 4, q - np.floor(q)
        corners = np.array([[0, 0], [1, 0], [1, 1], [0, 1.0]])
        uvb = corners[side] * (1 - r[:, None]) + corners[(side + 1) % 4] * r[:, None]
    A = laplacian(mesh, element) if element in OPERATOR_NAMES else stiffness(mesh, vertex_element(
        mesh, element, "parameterize"))
    A = A.tocsr()
    n = mesh.n_vertices
    inner = np.setdiff1d(np.arange(n), loop)
    uv = np.zeros((n, 2))
    uv[loop] = uvb
    solve = factorized(A[inner][:, inner].tocsc())
    uv[inner] = solve(-(A[inner][:, loop] @ uvb))
    return uv


def fold_overs(mesh, uv: np.ndarray) -> int:
    """The number of faces whose parameterized area has the opposite sign of the majority
    (a bijective map has none)."""
    f = mesh.faces
    P = uv[f.values]
    Q = uv[f.values[f.next_index]]
    cross = P[:, 0] * Q[:, 1] - P[:, 1] * Q[:, 0]
    area = np.bincount(f.row_of, cross, minlength=len(f))
    sign = 1.0 if (area > 0).sum() >= (area < 0).sum() else -1.0
    return int((sign * area <= 0).sum())


def _conformal_mesh(mesh, what: str) -> list[np.ndarray]:
    if mesh.kind != "surface" and mesh.kind != "planar":
        raise MeshError(f"{what}: a surface or planar mesh is parameterized, got a {mesh.kind} mesh")
    try:
        loops = boundary_loops(mesh)
    except MeshError as exc:
        raise MeshError(f"{what}: {str(exc).removeprefix('boundary loops: ')}") from None
    if not loops:
        raise MeshError(f"{what}: the mesh has no boundary (a closed surface): cut it open first "
                        "(polyfem.geometry.geodesic_disk, or geometry.patch: in a case)")
    return loops


def conformal_energy(mesh, element="p1", **params) -> sp.csr_matrix:
    """(2n, 2n) matrix L_C of the discrete conformal energy E_C(u, v) = xᵀ L_C x, x = [u; v]:

        E_C = E_D − A = ½ (uᵀ K u + vᵀ K v) − ½ Σ_(i→j on the boundary) (u_i v_j − u_j v_i),

    the Dirichlet energy minus the signed area of the map (Hutchinson 1991; Desbrun, Meyer &
    Alliez 2002, Sec. 3; Mullen, Tong, Alliez & Desbrun 2008, Eq. 2). K is the stiffness of
    ``element`` (cotan gives LSCM's energy, Lévy, Petitjean, Ray & Maillot 2002; a polygon
    element gives it on polygon meshes). E_C ≥ 0, zero exactly for conformal maps; with an
    element of linear precision a planar mesh's identity map has E_C = 0. Boundary loops
    are oriented with the mesh on their left, so holes count with their sign.
    """
    loops = _conformal_mesh(mesh, "conformal_energy")
    n = mesh.n_vertices
    K = stiffness(mesh, vertex_element(mesh, element, "conformal parameterization", **params)).tocsr()
    i = np.concatenate(loops)
    j = np.concatenate([np.roll(lp, -1) for lp in loops])
    q = 0.25 * np.ones(len(i))
    # xᵀ A x = ½ Σ (u_i v_j − u_j v_i): each term split over the two symmetric entries
    rows = np.concatenate([i, n + j, j, n + i])
    cols = np.concatenate([n + j, i, n + i, j])
    A = sp.csr_matrix((np.concatenate([q, q, -q, -q]), (rows, cols)), shape=(2 * n, 2 * n))
    return (0.5 * sp.block_diag([K, K]) - A).tocsr()


def _far_pair(X: np.ndarray, candidates: np.ndarray) -> tuple[int, int]:
    """Two of ``candidates`` far apart (two sweeps of the farthest point)."""
    a = candidates[np.argmax(np.linalg.norm(X[candidates] - X[candidates[0]], axis=1))]
    b = candidates[np.argmax(np.linalg.norm(X[candidates] - X[a], axis=1))]
    return int(a), int(b)


def lscm(mesh, element="p1", pins=None, pin_uv=None, **params) -> np.ndarray:
    """(n, 2) least-squares conformal map with a free boundary (Lévy et al. 2002): the
    minimizer of :func:`conformal_energy` with two vertices pinned.

    Parameters
    ----------
    mesh : a surface (or planar) mesh with at least one boundary loop
    element : "cotan" / "p1" (LSCM proper, as ``igl.lscm``) or any element with a stiffness
        (diamond, vr, harmonic, ... on polygon meshes)
    pins : two vertex indices (default: two boundary vertices far apart)
    pin_uv : (2, 2) their positions (default (0, 0) and (d, 0), d their distance in 3D, so
        that the map keeps the surface's size)

    Returns
    -------
    uv : (n, 2), row i the vertex i's parameter
    """
    loops = _conformal_mesh(mesh, "lscm")
    X = np.asarray(mesh.points, dtype=float)
    n = mesh.n_vertices
    if pins is None:
        pins = _far_pair(X, np.concatenate(loops))
    pins = np.asarray(pins, dtype=np.int64).ravel()
    if pins.shape != (2,) or pins.min() < 0 or pins.max() >= n or pins[0] == pins[1]:
        raise MeshError(f"lscm: pins must be two different vertex indices in [0, {n - 1}], got {pins.tolist()}")
    if pin_uv is None:
        pin_uv = np.array([[0.0, 0.0], [np.linalg.norm(X[pins[1]] - X[pins[0]]), 0.0]])
    pin_uv = np.asarray(pin_uv, dtype=float)
    if pin_uv.shape != (2, 2) or not np.isfinite(pin_uv).all() or np.allclose(pin_uv[0], pin_uv[1]):
        raise MeshError("lscm: pin_uv must be two different finite (u, v) positions, shape (2, 2)")
    L = conformal_energy(mesh, element, **params)
    fixed = np.r_[pins, n + pins]
    free = np.setdiff1d(np.arange(2 * n), fixed)
    xf = pin_uv.T.ravel()  # u of both pins, then v
    x = np.zeros(2 * n)
    x[fixed] = xf
    x[free] = factorized(L[free][:, free].tocsc())(-(L[free][:, fixed] @ xf))
    return np.c_[x[:n], x[n:]]


def spectral_conformal(mesh, element="p1", **params) -> np.ndarray:
    """(n, 2) spectral conformal parameterization (Mullen, Tong, Alliez & Desbrun 2008):
    the minimizer of :func:`conformal_energy` under xᵀ B x = 1 and B-orthogonality to the
    constant maps, B the lumped mass of the boundary curve (half the adjacent boundary edge
    lengths at each boundary vertex, for u and v): the eigenvector of L_C x = λ B x after the
    two zero eigenvalues of the translations (Eq. 4–6). No vertex is pinned, so no pin
    choice distorts the map. Scaled so that its area is the surface's, centred at 0.

    Parameters
    ----------
    element : "cotan" / "p1" or any element with a stiffness (as :func:`lscm`)
    """
    loops = _conformal_mesh(mesh, "spectral_conformal")
    X = np.asarray(mesh.points, dtype=float)
    n = mesh.n_vertices
    L = conformal_energy(mesh, element, **params)
    b = np.zeros(n)
    for lp in loops:
        seg = np.linalg.norm(X[np.roll(lp, -1)] - X[lp], axis=1)
        np.add.at(b, lp, 0.5 * (seg + np.roll(seg, 1)))
    B = sp.diags(np.r_[b, b]).tocsr()
    # shift-invert just below 0: (L − σB) is positive definite and factorized once
    sigma = -1e-6 * abs(L.diagonal()).mean() / max(b.max(), 1e-300)
    vals, vecs = eigsh(L.tocsc(), k=4, M=B.tocsc(), sigma=sigma, which="LM")
    order = np.argsort(vals)
    x = vecs[:, order[2]]  # 0, 0 (translations), then the pair λ, λ (a rotation of the plane)
    uv = np.c_[x[:n], x[n:]]
    uv -= (b[:, None] * uv).sum(0) / b.sum()
    area_uv = _signed_area(mesh, uv).sum()
    if area_uv < 0:  # the orientation of the surface
        uv[:, 1] *= -1
        area_uv = -area_uv
    return uv * np.sqrt(mesh.face_areas.sum() / max(area_uv, 1e-300))


def _signed_area(mesh, uv: np.ndarray) -> np.ndarray:
    f = mesh.faces
    P, Q = uv[f.values], uv[f.values[f.next_index]]
    return 0.5 * np.bincount(f.row_of, P[:, 0] * Q[:, 1] - P[:, 1] * Q[:, 0], minlength=len(f))


def distortion(mesh, uv) -> dict:
    """Per-face distortion of a parameterization.

    The Jacobian J of each face's map from its own plane (the face's best-fit plane: the
    normal of its vector area, an orthonormal frame in it) to the (u, v) plane, fitted by
    least squares to the face's corners (exact on triangles), with singular values
    σ1 ≥ σ2.

    Returns
    -------
    dict of (m,) arrays:
        ``conformal``: σ1 / σ2 (1 for a conformal map: angles kept);
        ``area``: σ1 σ2 / (Σ parameter area / Σ face area), the area ratio normalized (1:
        every face scaled alike), negative where the face is turned over.
    """
    uv = np.asarray(uv, dtype=float)
    f = mesh.faces
    X = np.asarray(mesh.points, dtype=float)
    if X.shape[1] == 2:
        X = np.c_[X, np.zeros(len(X))]
    va = mesh.face_vector_areas if mesh.kind == "surface" else np.c_[np.zeros((len(f), 2)), mesh.face_areas]
    nrm = va / np.linalg.norm(va, axis=1, keepdims=True)
    axis = np.eye(3)[np.argmin(np.abs(nrm), axis=1)]
    t1 = axis - np.einsum("nd,nd->n", axis, nrm)[:, None] * nrm
    t1 /= np.linalg.norm(t1, axis=1, keepdims=True)
    t2 = np.cross(nrm, t1)
    J = np.zeros((len(f), 2, 2))
    for k in np.unique(f.lengths):
        rows = np.flatnonzero(f.lengths == k)
        V = f.values[f.offsets[rows][:, None] + np.arange(k)]
        P = X[V] - X[V].mean(1, keepdims=True)
        local = np.stack([np.einsum("mkd,md->mk", P, t1[rows]), np.einsum("mkd,md->mk", P, t2[rows])], -1)
        U = uv[V] - uv[V].mean(1, keepdims=True)
        # J minimizes Σ |J p − u|²: J = (Uᵀ P)(Pᵀ P)⁻¹
        J[rows] = np.einsum("mka,mkb->mab", U, local) @ np.linalg.inv(np.einsum("mka,mkb->mab", local, local))
    s = np.linalg.svd(J, compute_uv=False)
    det = np.linalg.det(J)
    scale = abs(_signed_area(mesh, uv).sum()) / mesh.face_areas.sum()
    return {"conformal": s[:, 0] / np.maximum(s[:, 1], 1e-300), "area": np.sign(det) * s[:, 0] * s[:, 1] / scale}
