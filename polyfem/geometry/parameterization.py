"""Harmonic parameterization of a disk-like surface (Tutte 1963 with uniform weights;
Eck, DeRose, Duchamp, Hoppe, Lounsbery & Stuetzle 1995 and Floater 1997 with cotan or
mean value weights): the boundary loop is pinned to the unit circle (or square) by arc
length and the interior solves L u = 0 for each coordinate. Convex boundary and positive
weights (uniform, mean value; cotan on a Delaunay mesh) give a bijection (Tutte, Floater);
``fold_overs`` counts the faces that a parameterization turns over.
"""

from __future__ import annotations

import numpy as np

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
