"""Virtual points of polyhedral cells, shared by polyhedral virtual refinement
(:mod:`polyfem.elements.vr_polyhedron`) and the polyhedral diamond Laplace
(:mod:`polyfem.elements.diamond_polyhedron`); Bunge, Herholz, Kazhdan & Botsch 2020, Sec. 5
and Bunge, Botsch & Alexa 2021, Sec. 4.

Every face gets a virtual point p_f (affine weights minimizing the squared fan-triangle
areas, as for polygons), every cell a virtual point c minimizing the sum of squared
volumes of the refined tetrahedra (a, b, p_f, c) over the edges (a, b) of its faces. The
weights of c are affine over the cell's face points and vertices (two-step prolongation
P = P_c P_f); as in the reference code, one point (here the cell's vertex of largest
index) takes 1 − Σ of the others, which are the minimum-norm solution. This reproduces
the reference's 3D Franke errors exactly on symmetric cells, but makes the operator of a
non-symmetric cell depend on the vertex numbering.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from polyfem import sorting
from polyfem.elements.facets import linear_facet_batches
from polyfem.elements.virtual_vertex import virtual_vertex_weights
from polyfem.mesh.cache import cached


def cell_anchor_vertices(mesh) -> np.ndarray:
    """(ncell,) the vertex of largest index of every cell: the anchor of the affine cell
    weights (with it the reference code's 3D Franke errors are reproduced exactly on the
    hexahedral, pyramid and truncated-octahedron cubes)."""
    cv = mesh.cell_vertices
    return cv.values[cv.offsets[1:] - 1]  # cell vertex lists are sorted


def _face_weights(mesh, method: str) -> np.ndarray:
    """Weights of every mesh face's virtual point, aligned with ``mesh.faces.values``; the
    weight of a corner does not depend on the loop's orientation, so both cells of an
    interior face share its point."""
    f = mesh.faces
    wf = np.zeros(len(f.values))
    for k, (rows, block) in f.groups().items():
        for s in range(0, len(rows), 20_000):  # chunks: cache-sized temporaries
            wf[f.offsets[rows[s:s + 20_000]][:, None] + np.arange(k)] = virtual_vertex_weights(
                mesh.points[block[s:s + 20_000]], method)
    return wf


def anchored_affine_weights(X: np.ndarray, p: np.ndarray, anchor: np.ndarray) -> np.ndarray:
    """Affine weights of p over the points X (m, n, 3) in the form of the reference code:
    the point ``anchor`` (m,) of each row takes 1 − Σ of the others, which are the
    minimum-norm solution of Σ w_i (x_i − x_anchor) = p − x_anchor."""
    m, n, _ = X.shape
    xa = X[np.arange(m), anchor]
    M = X - xa[:, None]  # the anchor's row is zero: it gets no weight
    r = p - xa
    try:  # minimum norm through the 3x3 Gram matrix: w = M (MᵀM)⁻¹ r (cells span 3D)
        w = np.einsum("mki,mi->mk", M, np.linalg.solve(np.einsum("mki,mkj->mij", M, M), r[..., None])[..., 0])
    except np.linalg.LinAlgError:  # a flat cell: the pseudo-inverse
        w = np.einsum("mki,mi->mk", np.linalg.pinv(np.transpose(M, (0, 2, 1))), r)
    w[np.arange(m), anchor] = 0.0
    w[np.arange(m), anchor] = 1.0 - w.sum(axis=1)
    return w


class VolumePoints:
    """Face and cell virtual points of a volume mesh, computed once per mesh and method.

    ``face_points`` (nf, 3), ``cell_points`` (nc, 3), ``P`` the prolongation (sparse,
    (nv + nf + nc) x nv: identity on the vertices, the face weights, the two-step cell weights
    expanded onto the vertices), ``wf`` the face weights aligned with the cell-face loops, and
    per group of cells of equal (vertices, refined tetrahedra, faces) their face rows
    (m, nf, kc) and cell weights (m, kc) over the cell's sorted vertex list.
    """

    def __init__(self, mesh, method):
        loops, owner = mesh.cell_face_loops
        X = mesh.points
        nv, nf_all, ncell = mesh.n_vertices, mesh.n_faces, mesh.n_cells
        self.loops, self.owner = loops, owner
        self.wface = wface = _face_weights(mesh, method)  # aligned with mesh.faces.values
        cv = mesh.cell_vertices  # sorted vertices per cell
        self.keys = keys = cv.row_of * nv + cv.values
        ref = np.stack([np.bincount(cv.row_of, X[cv.values, i], minlength=ncell) for i in range(3)], 1) / cv.lengths[:, None]
        f = mesh.faces
        rev_face = mesh.cell_face_signs < 0  # loops reversed against their stored face
        nhe = len(loops.values)
        self.wf = wf = np.empty(nhe)  # face weights aligned with the loops
        self.pa = pa_all = np.empty(nhe, dtype=np.int64)  # flat positions in the cell vertex lists
        self.pf_loop = pf = np.empty((len(loops), 3))
        # one pass over the half-edges, chunk by chunk: the loops' weights and face points,
        # and, as the tet volume is a function of the cell point, det(A − C, B − C, F − C)/6
        # = α + β·C, the normal equations Q C = rhs of Σ (α + β·C)² per cell
        Q = np.zeros((ncell, 3, 3))
        rhs = np.zeros((ncell, 3))
        for c0, c1, h0, h1 in cell_chunks(mesh, loops):
            l0, l1 = mesh.cells.offsets[c0], mesh.cells.offsets[c1]
            lrow = loops.row_of[h0:h1]
            cell_of = owner[lrow]
            a = loops.values[h0:h1]
            j = loops.position[h0:h1]
            face = mesh.cells.values[lrow]
            wf[h0:h1] = w = wface[f.offsets[face] + np.where(rev_face[lrow], loops.lengths[lrow] - 1 - j, j)]
            pa_all[h0:h1] = np.searchsorted(keys, cell_of * nv + a)
            pf[l0:l1] = np.add.reduceat(w[:, None] * X[a], loops.offsets[l0:l1] - h0, axis=0)
            r = ref[cell_of]
            A, B, F = X[a] - r, X[a[loops.next_index[h0:h1] - h0]] - r, pf[lrow] - r
            BF = np.cross(B, F)
            alpha = np.einsum("ij,ij->i", A, BF) / 6.0
            beta = -(np.cross(A, B) + BF + np.cross(F, A)) / 6.0
            starts = np.flatnonzero(np.r_[True, cell_of[1:] != cell_of[:-1]])  # cells are contiguous
            cs = cell_of[starts]
            Q[cs] = np.add.reduceat(beta[:, :, None] * beta[:, None, :], starts, axis=0)
            rhs[cs] = -np.add.reduceat(alpha[:, None] * beta, starts, axis=0)
        C = np.linalg.solve(Q, rhs[..., None])[..., 0]
        self.cell_points = ref + C
        anchors = cell_anchor_vertices(mesh)
        ntet = np.bincount(owner, loops.lengths, minlength=ncell).astype(np.int64)
        nfc = mesh.cells.lengths
        sig = np.stack([cv.lengths, ntet, nfc], 1)
        self.groups = []
        wl = np.zeros(len(loops))  # the weight of every loop's face point in its cell point
        self.wc = np.zeros(len(cv.values))  # cell weights over the sorted cell vertex lists
        usig, ginv = np.unique(sig, axis=0, return_inverse=True)
        gorder = sorting.argsort(ginv.ravel())
        gstart = np.concatenate([[0], np.cumsum(np.bincount(ginv.ravel(), minlength=len(usig)))])
        for g_i, (kc, T, nf) in enumerate(usig):
            cells = gorder[gstart[g_i]:gstart[g_i + 1]]  # one sort for all groups: linear in the mesh
            li = mesh.cells.offsets[cells][:, None] + np.arange(nf)  # (m, nf) the cells' loops
            e = cv.offsets[cells][:, None] + np.arange(kc)
            pts_all = np.concatenate([pf[li], X[cv.values[e]]], axis=1) - ref[cells][:, None]
            anchor_col = nf + np.searchsorted(keys, cells * nv + anchors[cells]) - cv.offsets[cells]
            w_all = anchored_affine_weights(pts_all, C[cells], anchor_col)
            wl[li] = w_all[:, :nf]
            self.wc[e] = w_all[:, nf:]
            self.groups.append({"cells": cells, "kc": int(kc), "T": int(T), "nf": int(nf), "verts": cv.values[e]})
        # two-step weights: the face points' shares go to their faces' vertices
        for c0, c1, h0, h1 in cell_chunks(mesh, loops):
            f0, f1 = cv.offsets[c0], cv.offsets[c1]
            self.wc[f0:f1] += np.bincount(pa_all[h0:h1] - f0, wl[loops.row_of[h0:h1]] * wf[h0:h1], minlength=f1 - f0)
        self.face_points = np.stack([np.bincount(f.row_of, wface * X[f.values, i], minlength=nf_all)
                                     for i in range(3)], 1)
        # P row by row (vertices, faces, cells), directly in CSR form
        indptr = np.concatenate([np.arange(nv), nv + f.offsets[:-1], nv + len(f.values) + cv.offsets])
        self.P = sp.csr_matrix((np.concatenate([np.ones(nv), wface, self.wc]),
                                np.concatenate([np.arange(nv), f.values, cv.values]), indptr),
                               shape=(nv + nf_all + ncell, nv))


def boundary_loop_weights(mesh, vp: VolumePoints) -> np.ndarray:
    """The face virtual-point weights aligned with ``mesh.boundary_face_loops.values`` (the
    loops run forward or backward along their stored faces)."""
    loops, f = mesh.boundary_face_loops, mesh.faces
    face = mesh.boundary_faces[loops.row_of]
    j = loops.position
    start = f.offsets[mesh.boundary_faces]
    backward = loops.values[loops.offsets[:-1]] != f.values[start]  # a reversed row starts at its last corner
    k = loops.lengths[loops.row_of]
    return vp.wface[f.offsets[face] + np.where(backward[loops.row_of], k - 1 - j, j)]


def virtual_point_facet_batches(mesh, layout, method: str = "area"):
    """Neumann facet batches of polyhedral vr and diamond: the boundary faces split about
    their own virtual points, the exact trace of both families (so that loads are
    consistent and a linear solution is reproduced)."""
    return linear_facet_batches(mesh, layout, boundary_loop_weights(mesh, volume_virtual_points(mesh, method)))


def volume_virtual_points(mesh, method: str = "area") -> VolumePoints:
    """The :class:`VolumePoints` of ``mesh``, computed once per mesh and method."""
    return cached(mesh, ("volume_points", method), lambda: VolumePoints(mesh, method))


# refined tetrahedra per chunk: the temporaries of a chunk (about a MB) stay in cache and are
# reused from malloc's pools; whole-mesh temporaries of 10⁷ rows are fresh mappings whose page
# faults cost more than the arithmetic (scripts/bench_scaling.py measures chunk sizes)
CHUNK = 50_000


def cell_chunks(mesh, loops, target: int | None = None):
    """Contiguous cell ranges (c0, c1) and their half-edge ranges (h0, h1), about ``target``
    refined tetrahedra each (one per half-edge of the cell-face loops, cell-major)."""
    target = target or CHUNK
    he = loops.offsets[mesh.cells.offsets]
    cuts = np.unique(np.concatenate([[0], np.searchsorted(he, np.arange(target, he[-1], target)), [mesh.n_cells]]))
    for c0, c1 in zip(cuts[:-1], cuts[1:]):
        yield int(c0), int(c1), int(he[c0]), int(he[c1])


