"""The boundary loops of a polygon mesh and its holes closed by fans of triangles (a scanned
surface such as the Stanford bunny made closed before it is filled with cells, or made a disk
for a parameterization: :mod:`polyfem.geometry.patches`)."""

from __future__ import annotations

import numpy as np

from polyfem.errors import MeshError
from polyfem.mesh.mesh import Mesh
from polyfem.mesh.ragged import Ragged


def _boundary_halfedges(mesh) -> tuple[np.ndarray, np.ndarray]:
    """The boundary half-edges a → b of a polygon mesh (faces oriented consistently: no face
    has the half-edge b → a)."""
    f = mesh.faces
    a, b = f.values, f.values[f.next_index]
    n = mesh.n_vertices
    bd = ~np.isin(a * n + b, b * n + a)
    return a[bd], b[bd]


def boundary_loops(mesh) -> list[np.ndarray]:
    """Every boundary loop of a surface or planar mesh, each as its vertices in the order of
    the faces' orientation (the mesh on the left), longest loop first.

    Raises MeshError on a volume mesh and on a pinched boundary vertex (two boundary edges
    leave it), where the loops are not defined."""
    if mesh.kind == "volume":
        raise MeshError("boundary loops: a surface or planar mesh is needed, got a volume mesh")
    a, b = _boundary_halfedges(mesh)
    if len(a) == 0:
        return []
    n = mesh.n_vertices
    twice = np.flatnonzero(np.bincount(a, minlength=n) > 1)
    if len(twice):
        raise MeshError(f"boundary loops: boundary vertex {twice[0]} is pinched (two boundary edges leave it)")
    # local numbering of the boundary vertices; nxt along the loop
    verts = a
    local = np.full(n, -1)
    local[verts] = np.arange(len(verts))
    nxt = local[b]
    # label each loop by its smallest local index: pointer jumping, log2(length) rounds
    label, jump = np.arange(len(verts)), nxt.copy()
    for _ in range(int(np.ceil(np.log2(len(verts) + 1))) + 1):
        label = np.minimum(label, label[jump])
        jump = jump[jump]
    # the position in its loop: steps from the loop's root, by list ranking on the cut cycle
    root = label == np.arange(len(verts))
    succ = np.where(root[nxt], -1, nxt)  # cut each cycle before its root
    dist = (succ >= 0).astype(np.int64)
    ptr = succ.copy()
    for _ in range(int(np.ceil(np.log2(len(verts) + 1))) + 1):
        live = ptr >= 0
        dist[live] += dist[ptr[live]]
        ptr[live] = ptr[ptr[live]]
    order = np.lexsort((-dist, label))  # along each loop: farthest from its end first
    lab = label[order]
    cuts = np.flatnonzero(np.diff(lab)) + 1
    loops = [verts[o] for o in np.split(order, cuts)]
    return sorted(loops, key=len, reverse=True)


def fill_holes(mesh, keep: int | None = 0) -> Mesh:
    """The mesh with its holes closed: each boundary loop but loop ``keep`` (an index into
    :func:`boundary_loops`, longest first; None fills them all) gets a vertex at its
    centroid and a fan of triangles, oriented as the mesh.

    The result's first vertices and faces are the input's; new vertices and faces follow.
    Its ``point_data["filled"]`` is 1 at the new vertices."""
    loops = boundary_loops(mesh)
    fill = [lp for i, lp in enumerate(loops) if keep is None or i != keep]
    n = mesh.n_vertices
    if not fill:
        return mesh
    rows = [mesh.faces.values]
    offsets = [mesh.faces.offsets]
    centres, tris = [], []
    for i, lp in enumerate(fill):
        c = n + i
        centres.append(mesh.points[lp].mean(axis=0))
        # a boundary half-edge a -> b has the mesh on its left: the fan takes b -> a
        tris.append(np.c_[np.roll(lp, -1), lp, np.full(len(lp), c)])
    tris = np.concatenate(tris)
    values = np.concatenate([rows[0], tris.ravel()])
    offsets = np.concatenate([offsets[0], offsets[0][-1] + 3 * np.arange(1, len(tris) + 1)])
    out = Mesh(np.vstack([mesh.points, np.array(centres)]), Ragged(values, offsets), source=mesh.source)
    out.point_data["filled"] = np.r_[np.zeros(n), np.ones(len(fill))]
    return out


__all__ = ["boundary_loops", "fill_holes"]
