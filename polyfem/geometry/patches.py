"""Disk-like patches of surfaces, for parameterization: the boundary loops of a mesh, holes
filled by fans, a patch cut out by faces (a geodesic ball, a condition), the sub-mesh with
its vertex map.

A scanned model such as the Stanford bunny is a sphere with holes; filling all holes but one
makes it a disk that a harmonic map can flatten (the filled faces are parameterized too and
can be dropped afterwards by their index, ``mesh.n_faces`` onwards).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from polyfem.errors import MeshError
from polyfem.geometry.geodesics import heat_geodesics
from polyfem.mesh import Mesh
from polyfem.mesh.holes import boundary_loops, fill_holes
from polyfem.mesh.partition import cell_submesh


def submesh(mesh, faces) -> tuple[Mesh, np.ndarray]:
    """The faces ``faces`` (indices or a boolean mask) of a surface or planar mesh as a mesh
    of their own: (sub-mesh, vertices) with ``vertices[i]`` the input vertex of the sub-mesh's
    vertex i (:func:`polyfem.mesh.partition.cell_submesh`)."""
    if mesh.kind == "volume":
        raise MeshError("submesh: a surface or planar mesh is needed, got a volume mesh")
    faces = np.asarray(faces)
    if (faces.dtype == bool and not faces.any()) or faces.size == 0:
        raise MeshError("submesh: no face selected")
    return cell_submesh(mesh, faces)


def face_components(mesh) -> np.ndarray:
    """The connected component of every face (faces joined through shared edges)."""
    fe = mesh.face_edges  # (nnz,) edge of every face corner, as mesh.faces
    f = mesh.faces
    inc = sp.coo_matrix((np.ones(len(fe)), (f.row_of, fe)), shape=(len(f), mesh.n_edges)).tocsr()
    _, comp = connected_components(inc @ inc.T, directed=False)
    return comp


def disk_patch(mesh, inside: np.ndarray, seed: int) -> tuple[Mesh, np.ndarray]:
    """A disk cut out of a surface: the faces all of whose vertices are ``inside`` (a boolean
    per vertex, e.g. a geodesic ball), the component holding vertex ``seed``, the holes in it
    filled (its longest boundary loop stays). Returns (patch, vertices) as :func:`submesh`;
    filled vertices map to −1.

    Raises MeshError when the patch is empty or has no boundary (``inside`` is everything)."""
    inside = np.asarray(inside, dtype=bool)
    if inside.shape != (mesh.n_vertices,):
        raise MeshError(f"disk_patch: inside needs one flag per vertex ({mesh.n_vertices}), got {inside.shape}")
    f = mesh.faces
    full = np.bincount(f.row_of, ~inside[f.values], minlength=len(f)) == 0
    if not full.any():
        raise MeshError("disk_patch: no face has all its vertices inside")
    sub, used = submesh(mesh, full)
    comp = face_components(sub)
    local = np.flatnonzero(used == seed)
    if len(local) == 0:
        raise MeshError(f"disk_patch: the seed vertex {seed} is on no face inside the patch")
    fs = sub.faces
    c = comp[fs.row_of[np.flatnonzero(fs.values == local[0])[0]]]
    sub2, used2 = submesh(sub, comp == c)
    loops = boundary_loops(sub2)
    if not loops:
        raise MeshError("disk_patch: the patch is a closed surface (every vertex is inside): choose a smaller one")
    filled = fill_holes(sub2, keep=0)
    return filled, np.r_[used[used2], np.full(filled.n_vertices - sub2.n_vertices, -1)]


def geodesic_disk(mesh, source: int, radius: float, element=None) -> tuple[Mesh, np.ndarray]:
    """The geodesic ball of ``radius`` around vertex ``source`` (heat-method distance, with
    ``element``: default p1 on triangles, vr on other polygons) as a disk: :func:`disk_patch`."""
    if not 0 <= source < mesh.n_vertices:
        raise MeshError(f"geodesic_disk: source must be a vertex index in [0, {mesh.n_vertices - 1}], got {source}")
    if element is None:
        element = "p1" if (mesh.faces.lengths == 3).all() else "vr"
    d = heat_geodesics(mesh, [source], element)
    return disk_patch(mesh, d <= radius, source)
