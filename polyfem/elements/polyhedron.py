"""Virtual refinement of polyhedra (Bunge, Herholz, Kazhdan & Botsch 2020, Sec. 5; the
course's linear virtual refinement of polyhedral cells).

Every face gets a virtual point p_f (affine weights minimizing the squared fan-triangle
areas, as for polygons), every cell a virtual point c minimizing the sum of squared
volumes of the refined tetrahedra (a, b, p_f, c) over the edges (a, b) of its faces. The
weights of c are affine over the cell's face points and vertices (two-step prolongation
P = P_c P_f); as in the reference code, one point (here the cell's vertex of largest
index) takes 1 − Σ of the others, which are the minimum-norm solution. This reproduces
the reference's 3D Franke errors exactly on symmetric cells, but makes the operator of a
non-symmetric cell depend on the vertex numbering. The P1 operators of the refined
tetrahedra are restricted to the vertex values through P.
"""

from __future__ import annotations

from functools import cached_property

import numpy as np

from polyfem.elements.base import Batch
from polyfem.elements.p1 import _TET_BARY, tet_gradients
from polyfem.elements.polygon import virtual_vertex_weights
from polyfem.mesh.ragged import Ragged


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
        import scipy.sparse as sp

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
        for c0, c1, h0, h1 in _cell_chunks(mesh, loops):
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
        gorder = np.argsort(ginv.ravel(), kind="stable")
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
        for c0, c1, h0, h1 in _cell_chunks(mesh, loops):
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
    from polyfem.elements.facets import linear_facet_batches

    return linear_facet_batches(mesh, layout, boundary_loop_weights(mesh, volume_virtual_points(mesh, method)))


def volume_virtual_points(mesh, method: str = "area") -> VolumePoints:
    from polyfem.elements.base import _CACHE

    per_mesh = _CACHE.setdefault(mesh, {})
    key = ("volume_points", method)
    if key not in per_mesh:
        per_mesh[key] = VolumePoints(mesh, method)
    return per_mesh[key]


def _face_rows(mesh, vp, cells, kc, nf):
    """(m, nf, kc) the face weights of the cells' loops over their sorted vertex lists."""
    loops, cv = vp.loops, mesh.cell_vertices
    li = mesh.cells.offsets[cells][:, None] + np.arange(nf)
    out = np.zeros((len(cells), nf, kc))
    lo, ln = loops.offsets[li], loops.lengths[li]
    for j in range(int(ln.max())):  # over the positions of a face loop
        has = j < ln
        pos = np.where(has, lo + j, 0)
        col = vp.pa[pos] - cv.offsets[cells][:, None]
        mi, fi = np.nonzero(has)
        out[mi, fi, col[has]] += vp.wf[pos[has]]
    return out


def volume_vr_batches(mesh, method: str = "area") -> list[Batch]:
    vp = volume_virtual_points(mesh, method)
    loops, owner = vp.loops, vp.owner
    X = mesh.points
    nv = mesh.n_vertices
    cv = mesh.cell_vertices
    a = loops.values
    b = loops.values[loops.next_index]
    cell_of = owner[loops.row_of]
    # local indices of the tet corners a, b within each cell's vertex list
    la = np.searchsorted(vp.keys, cell_of * nv + a) - cv.offsets[cell_of]
    lb = np.searchsorted(vp.keys, cell_of * nv + b) - cv.offsets[cell_of]
    ntet = np.bincount(cell_of, minlength=mesh.n_cells)
    tet_start = np.concatenate([[0], np.cumsum(ntet)[:-1]])  # flat entries are cell-major
    out = []
    for g in vp.groups:
        cells, kc, T = g["cells"], g["kc"], g["T"]
        m = len(cells)
        idx = tet_start[cells][:, None] + np.arange(T)  # (m, T) refined tetrahedra
        li = loops.row_of[idx]  # the loop (face of the cell) of every tetrahedron
        Wf = np.take_along_axis(_face_rows(mesh, vp, cells, kc, g["nf"]),
                                (li - mesh.cells.offsets[cells][:, None])[:, :, None], axis=1)
        cpt = vp.cell_points[cells]
        corners = np.stack([X[a[idx]], X[b[idx]], vp.pf_loop[li], np.broadcast_to(cpt[:, None], (m, T, 3))], axis=2)
        grad_t, vol = tet_gradients(corners.reshape(m * T, 4, 3))
        grad_t = grad_t.reshape(m, T, 3, 4)
        vol = vol.reshape(m, T)
        eye = np.eye(kc)
        Pc = np.broadcast_to(vp.wc[cv.offsets[cells][:, None] + np.arange(kc)][:, None, :], (m, T, kc))
        rows = np.stack([eye[la[idx]], eye[lb[idx]], Wf, Pc], axis=2)  # (m, T, 4, kc) prolongated corners
        grad = np.einsum("mtdc,mtck->mtdk", grad_t, rows)
        vals = np.einsum("rc,mtck->mtrk", _TET_BARY, rows).reshape(m, 4 * T, kc)
        pts = np.einsum("rc,mtcd->mtrd", _TET_BARY, corners).reshape(m, 4 * T, 3)
        out.append(Batch(dofs=g["verts"], cells=cells, weights=vol, points=corners.mean(axis=2), grad=grad,
                         vweights=np.repeat(vol / 4.0, 4, axis=1), vpoints=pts, values=vals,
                         vgrad=np.repeat(grad, 4, axis=1)))
    return out


def volume_diamond_operators(mesh, method: str = "area"):
    """The diamond Laplace on polyhedra (Bunge, Botsch & Alexa 2021, Sec. 4), assembled
    with sparse products.

    Every face f and edge (A, B) of f spans the double tetrahedron with base (A, B, T_f) and
    tips at the virtual points C0, C1 of the two cells (one tip on the boundary). Its gradient
    is the volume-weighted mean of the P1 gradients of the tetrahedra (C0, C1, X, Y) around
    the axis C0 C1 (on the boundary: the gradient of the tetrahedron (C0, A, B, T_f)); with
    the prolongation P onto vertices, face and cell points, K = Pᵀ Ĝᵀ V Ĝ P. The mass lumps
    each diamond on its nodes (half its volume on each tip, a third on A, B, T_f; a boundary
    face point takes the missing tip's half) and is halved, as every diamond is counted
    twice: M = ½ Pᵀ M◇ P.

    Returns a :class:`VolumeDiamond`: Ĝ (3·nd, nv + nf + nc) the gradient on the refined
    nodes (G = Ĝ P), the diamond volumes, centres (nd, 3) and the face of every diamond;
    K and M are formed on first use.
    """
    import scipy.sparse as sp

    vp = volume_virtual_points(mesh, method)
    pf, pc, P = vp.face_points, vp.cell_points, vp.P
    f = mesh.faces
    nv, nf, nc = mesh.n_vertices, mesh.n_faces, mesh.n_cells
    X = mesh.points
    fc = mesh.face_cells
    nd = len(f.values)  # one diamond per (face, edge of the face)
    nxt = f.next_index
    N = nv + nf + nc
    # node indices in the refined space: C0, C1 (or T_f), A, B, T_f
    nodes = np.empty((nd, 5), dtype=np.int32 if N < 2**31 - 1 else np.int64)
    grad = np.empty((nd, 3, 5))
    dvol = np.empty(nd)
    centres = np.empty((nd, 3))
    boundary = np.empty(nd, dtype=bool)
    # chunks of diamonds: whole-mesh temporaries of 10⁶-10⁷ rows cost more in page faults
    # than in arithmetic (see CHUNK)
    for s0 in range(0, nd, CHUNK):
        s1 = min(nd, s0 + CHUNK)
        a, b, face = f.values[s0:s1], f.values[nxt[s0:s1]], f.row_of[s0:s1]
        c0, c1 = fc[face, 0], fc[face, 1]
        interior = c1 >= 0
        boundary[s0:s1] = ~interior
        nodes[s0:s1] = np.stack([nv + nf + c0, np.where(interior, nv + nf + np.maximum(c1, 0), nv + face),
                                 a, b, nv + face], axis=1)
        A, B, T, C0 = X[a], X[b], pf[face], pc[c0]
        C1 = np.where(interior[:, None], pc[np.maximum(c1, 0)], T)
        g, det = _diamond_gradients(C0, C1, A, B, T, interior)
        grad[s0:s1] = g / det[:, None, None]
        # diamond volumes for the metric: the two tetrahedra on the base (A, B, T_f)
        BA, TAc = B - A, np.cross(T - A, C0 - A)
        vK = np.abs(np.einsum("ij,ij->i", BA, TAc)) / 6.0
        vL = np.abs(np.einsum("ij,ij->i", BA, np.cross(T - A, C1 - A))) / 6.0
        dvol[s0:s1] = vK + np.where(interior, vL, 0.0)
        centres[s0:s1] = (C0 + C1 + A + B + T) / 5.0
    # Ĝ directly in CSR form: three rows per diamond on its five nodes; a boundary diamond
    # has four (its second tip is the face point, whose column it already has)
    keep = np.ones((nd, 3, 5), dtype=bool)
    keep[boundary, :, 1] = False
    counts = np.where(boundary, 4, 5).repeat(3)
    indptr = np.zeros(3 * nd + 1, dtype=np.int64)
    np.cumsum(counts, out=indptr[1:])
    Gh = sp.csr_matrix((grad[keep], np.broadcast_to(nodes[:, None, :], (nd, 3, 5))[keep], indptr), shape=(3 * nd, N))
    n0, n1, a, b, t = nodes.T
    md = (np.bincount(n0, dvol / 2, N) + np.bincount(n1, dvol / 2, N) + np.bincount(a, dvol / 3, N)
          + np.bincount(b, dvol / 3, N) + np.bincount(t, dvol / 3, N))
    return VolumeDiamond(Gh, dvol, centres, f.row_of, P, md)


def _diamond_gradients(C0, C1, A, B, T, interior):
    """Unnormalized gradients (m, 3, 5) on the nodes (C0, C1, A, B, T) and the normalizer:
    Σ adj(R_t) D_t / Σ det(R_t) over the tetrahedra (C0, C1, X, Y) around the axis
    (boundary: (C0, M, X, Y) around the base mean M), the divergence theorem on the diamond.
    With R = [r0; r1; r2] = D_t · pts, adj(R) has the columns r1×r2, r2×r0, r0×r1, and
    adj(R) D_t spreads them onto the five nodes."""
    m = len(A)
    g = np.zeros((m, 3, 5))
    det = np.zeros(m)
    ii, bi = np.flatnonzero(interior), np.flatnonzero(~interior)
    gi, gb = np.zeros((len(ii), 3, 5)), np.zeros((len(bi), 3, 5))
    di, db = np.zeros(len(ii)), np.zeros(len(bi))
    Pi = {0: C0[ii], 1: C1[ii], 2: A[ii], 3: B[ii], 4: T[ii]}
    Pb = {0: C0[bi], 2: A[bi], 3: B[bi], 4: T[bi]}
    Mb = (Pb[2] + Pb[3] + Pb[4]) / 3.0
    for j1, j2 in ((2, 3), (3, 4), (4, 2)):
        r0, r1, r2 = Pi[1] - Pi[0], Pi[j1] - Pi[0], Pi[j2] - Pi[0]
        c0, c1, c2 = np.cross(r1, r2), np.cross(r2, r0), np.cross(r0, r1)
        gi[:, :, 0] -= c0 + c1 + c2
        gi[:, :, 1] += c0
        gi[:, :, j1] += c1
        gi[:, :, j2] += c2
        di += np.einsum("ij,ij->i", r0, c0)
        r0, r1, r2 = Mb - Pb[0], Pb[j1] - Mb, Pb[j2] - Mb
        c0, c1, c2 = np.cross(r1, r2), np.cross(r2, r0), np.cross(r0, r1)
        gb[:, :, 0] -= c0
        gb[:, :, 2:] += ((c0 - c1 - c2) / 3.0)[:, :, None]
        gb[:, :, j1] += c1
        gb[:, :, j2] += c2
        db += np.einsum("ij,ij->i", r0, c0)
    g[ii], det[ii] = gi, di
    g[bi], det[bi] = gb, db
    return g, det


class VolumeDiamond:
    """The polyhedral diamond operators of :func:`volume_diamond_operators`: ``Gh``,
    ``weights`` (diamond volumes), ``centres``, ``faces``, ``P``; ``K`` and ``M`` are
    computed on first use (a Poisson solve needs both, an eigen- or gradient study not)."""

    def __init__(self, Gh, weights, centres, faces, P, lumped_nodes):
        self.Gh, self.weights, self.centres, self.faces, self.P = Gh, weights, centres, faces, P
        self._md = lumped_nodes

    @cached_property
    def PT(self):
        return self.P.T.tocsr()

    @cached_property
    def K(self):
        """K = Pᵀ (Ĝᵀ V Ĝ) P: the product in the refined node space first (5 nodes per
        diamond); forming G = Ĝ P first would give ~60 entries per row and 50x the flops."""
        from polyfem.assembly import restrict, scale_columns

        GhT = scale_columns(self.Gh.T.tocsr(), np.repeat(self.weights, 3))
        return restrict(GhT @ self.Gh, self.P, self.PT)

    @cached_property
    def M(self):
        """M = ½ Pᵀ M◇ P (M◇ diagonal on the refined nodes)."""
        from polyfem.assembly import scale_columns

        M = scale_columns(self.PT, 0.5 * self._md) @ self.P
        M.sort_indices()
        return M


# refined tetrahedra per chunk: the temporaries of a chunk (about a MB) stay in cache and are
# reused from malloc's pools; whole-mesh temporaries of 10⁷ rows are fresh mappings whose page
# faults cost more than the arithmetic (10× slower per cell at 10⁵ cells on this machine
# class). 25k-150k measured: 50k is within noise of the best at 10³, 10⁴ and 10⁵ cells.
CHUNK = 50_000


def _cell_chunks(mesh, loops, target: int | None = None):
    """Contiguous cell ranges (c0, c1) and their half-edge ranges (h0, h1), about ``target``
    refined tetrahedra each (one per half-edge of the cell-face loops, cell-major)."""
    target = target or CHUNK
    he = loops.offsets[mesh.cells.offsets]
    cuts = np.unique(np.concatenate([[0], np.searchsorted(he, np.arange(target, he[-1], target)), [mesh.n_cells]]))
    for c0, c1 in zip(cuts[:-1], cuts[1:]):
        yield int(c0), int(c1), int(he[c0]), int(he[c1])


class _Chunk:
    """The refined tetrahedra (a, b, face point, cell point) of the half-edges h0:h1."""

    def __init__(self, mesh, vp: "VolumePoints", c0, c1, h0, h1):
        loops = vp.loops
        self.c0, self.c1, self.h0, self.h1 = c0, c1, h0, h1
        self.a = loops.values[h0:h1]
        self.nxt = loops.next_index[h0:h1] - h0
        self.lrow = loops.row_of[h0:h1]
        self.cell = vp.owner[self.lrow]
        self.corners = np.stack([mesh.points[self.a], mesh.points[self.a[self.nxt]], vp.pf_loop[self.lrow],
                                 vp.cell_points[self.cell]], axis=1)

    def nodes(self, mesh):
        """(T, 4) indices in the refined node space: vertices, face points, cell points."""
        nv, nf = mesh.n_vertices, mesh.n_faces
        return np.stack([self.a, self.a[self.nxt], nv + mesh.cells.values[self.lrow], nv + nf + self.cell], axis=1)

    def volumes(self):
        x = self.corners
        return np.abs(np.einsum("ij,ij->i", x[:, 1] - x[:, 0], np.cross(x[:, 2] - x[:, 0], x[:, 3] - x[:, 0]))) / 6.0


def _pairs(ch: _Chunk, operator: str, lmbda: float = 0.0, mu: float = 0.0) -> np.ndarray:
    """(T, 4, 4, d, d) local P1 blocks of the chunk's tetrahedra between corners p, q: the
    stiffness or consistent mass (d = 1), or linear elasticity (d = 3, the form of
    :func:`polyfem.assembly.elasticity_blocks`)."""
    if operator == "mass":
        return (ch.volumes()[:, None, None] / 20.0 * (np.ones((4, 4)) + np.eye(4)))[..., None, None]
    # n_p = det · ∇φ_p (the doubled area vector of the face opposite p), so that
    # V ∇φ_p·∇φ_q = n_p·n_q / (36 V) = n_p·n_q / (6 |det|)
    x = np.moveaxis(ch.corners, 0, -1)  # (4, 3, T): components contiguous
    e1, e2, e3 = x[1] - x[0], x[2] - x[0], x[3] - x[0]
    n1, n2, n3 = _cross3(e2, e3), _cross3(e3, e1), _cross3(e1, e2)
    det = (e1 * n1).sum(axis=0)
    n = np.stack([-(n1 + n2 + n3), n1, n2, n3])  # (4, 3, T)
    scale = 1.0 / (6.0 * np.abs(det))
    if operator == "stiffness":
        return (np.einsum("pdt,qdt->tpq", n, n) * scale[:, None, None])[..., None, None]
    from polyfem.assembly import elasticity_blocks

    # the shared elasticity form, one point per tet: (T, 12, 12) with DoF p·3 + i -> (T, p, q, i, j)
    b = Batch(dofs=np.zeros((len(det), 4), dtype=np.int64), cells=np.zeros(len(det), dtype=np.int64),
              weights=(np.abs(det) / 6.0)[:, None], grad=np.transpose(n / det, (2, 1, 0))[:, None])
    return np.transpose(elasticity_blocks(b, lmbda, mu).reshape(-1, 4, 3, 4, 3), (0, 1, 3, 2, 4))


def _cross3(a, b):
    """Cross product of (3, T) arrays (components first: contiguous, no temporaries of np.cross)."""
    return np.stack([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def _tr(x):
    """Swap the two trailing (block) axes."""
    return np.swapaxes(x, -1, -2)


def _condense_chunk(mesh, vp, ch: _Chunk, S: np.ndarray, boff, dest, data, indices):
    """Pᵀ A_ref P restricted to the cells c0:c1 (blocks d x d per node pair, A_ref symmetric:
    S_qp = S_pqᵀ): their dense blocks, written row by row to the CSR arrays (``dest``: where
    every block row goes); see :func:`_condensed`."""
    loops, owner = vp.loops, vp.owner
    cv = mesh.cell_vertices
    kc, cvo = cv.lengths, cv.offsets
    d = S.shape[-1]
    c0, c1, h0, h1 = ch.c0, ch.c1, ch.h0, ch.h1
    b0 = boff[c0]
    pa = vp.pa[h0:h1]  # flat positions in the cell vertex lists
    pb = pa[ch.nxt]
    la, lb = pa - cvo[ch.cell], pb - cvo[ch.cell]
    kd, base = (kc[ch.cell] * d)[:, None, None], (boff[ch.cell] - b0)[:, None, None]
    di = np.arange(d)
    Lc = np.zeros(boff[c1] - b0)

    def at(loc_r, loc_c, kdim, start):
        """Flat local indices (.., d, d) of the blocks (row node, column node)."""
        return start + (loc_r[..., None, None] * d + di[:, None]) * kdim + loc_c[..., None, None] * d + di

    # (i) the edge terms between vertices; np.add.at is fast on these cell-local indices
    loc = (la, lb)
    for p in (0, 1):
        for q_ in (0, 1):
            np.add.at(Lc, at(loc[p], loc[q_], kd, base), S[:, p, q_])
    # (ii) the face terms, per loop length: s_ff w wᵀ + Q w + w Qᵀ
    l0, l1 = mesh.cells.offsets[c0], mesh.cells.offsets[c1]
    wf = vp.wf[h0:h1]
    q = S[:, 0, 2].copy()
    np.add.at(q, ch.nxt, S[:, 1, 2])
    sff = np.zeros((l1 - l0, d, d))
    scf = np.zeros((l1 - l0, d, d))
    np.add.at(sff, ch.lrow - l0, S[:, 2, 2])
    np.add.at(scf, ch.lrow - l0, S[:, 2, 3])
    lens, offs = loops.lengths[l0:l1], loops.offsets[l0:l1] - h0
    for n in np.unique(lens):
        r = np.flatnonzero(lens == n)
        pos = offs[r][:, None] + np.arange(n)
        c = owner[l0 + r]
        lp = pa[pos] - cvo[c][:, None]
        wl, ql = wf[pos], q[pos]  # (m, n), (m, n, d, d)
        blk = (sff[r][:, None, None] * (wl[:, :, None] * wl[:, None, :])[..., None, None]
               + ql[:, :, None] * wl[:, None, :, None, None] + wl[:, :, None, None, None] * _tr(ql)[:, None, :])
        np.add.at(Lc, at(lp[:, :, None], lp[:, None, :], (kc[c] * d)[:, None, None, None, None],
                         (boff[c] - b0)[:, None, None, None, None]), blk)
    # (iii) the rank-two cell term, per vertex count: h wcᵀ + wc hᵀ
    f0, f1 = cvo[c0], cvo[c1]
    h = np.zeros((f1 - f0, d, d))
    np.add.at(h, pa - f0, S[:, 0, 3] + scf[ch.lrow - l0] * wf[:, None, None])
    np.add.at(h, pb - f0, S[:, 1, 3])
    scc = np.zeros((c1 - c0, d, d))
    np.add.at(scc, ch.cell - c0, S[:, 3, 3])
    wc = vp.wc[f0:f1]
    h += 0.5 * scc[cv.row_of[f0:f1] - c0] * wc[:, None, None]
    kcc = kc[c0:c1]
    for k in np.unique(kcc):
        cs = c0 + np.flatnonzero(kcc == k)
        e = cvo[cs][:, None] + np.arange(k) - f0  # (m, k)
        blk = h[e][:, :, None] * wc[e][:, None, :, None, None] + wc[e][:, :, None, None, None] * _tr(h[e])[:, None, :]
        ii = (boff[cs] - b0)[:, None] + np.arange((k * d) ** 2)  # the cells' blocks, row-major (y, i, z, j)
        Lc[ii] += np.transpose(blk, (0, 1, 3, 2, 4)).reshape(len(cs), -1)
        # block row (y, i) -> CSR row v_y·d + i, its k·d entries contiguous
        rows = (e + f0)[:, :, None] * d + di  # (m, k, d) positions in dest
        to = (dest[rows][..., None] + np.arange(k * d)).reshape(len(cs), -1)
        data[to] = Lc[ii]
        cols = (cv.values[e + f0][:, :, None] * d + di).reshape(len(cs), 1, k * d)
        indices[to] = np.broadcast_to(cols, (len(cs), k * d, k * d)).reshape(len(cs), -1)


def _condensed(mesh, vp: "VolumePoints", operator: str, lmbda: float = 0.0, mu: float = 0.0):
    """Pᵀ A_ref P for the P1 stiffness, consistent mass or elasticity A_ref of the refined
    tetrahedra, summed cell by cell without forming A_ref (nor the product).

    With the prolongation rows e_a, e_b, w_f (face weights) and w_c (cell weights), and the
    local blocks S of the tetrahedra (a, b, face point, cell point), the block of a cell is
    the sum of (i) the edge terms S_ab between vertices, (ii) per face loop
    s_ff w_f w_fᵀ + q w_fᵀ + w_f qᵀ with s_ff = Σ S_ff, q = Σ (S_af e_a + S_bf e_b), and
    (iii) the rank-two cell term h' w_cᵀ + w_c h'ᵀ with h' = Σ (S_ac e_a + S_bc e_b + S_fc w_f)
    + ½ s_cc w_c (for elasticity every S is a 3x3 block and the products are Kronecker
    products with the weights; DoFs interleaved). Every cell gives one dense block over its
    vertices.
    """
    import scipy.sparse as sp

    d = 3 if operator == "elasticity" else 1
    nv = mesh.n_vertices
    cv = mesh.cell_vertices
    kc = cv.lengths.astype(np.int64)
    boff = np.concatenate([[0], np.cumsum((kc * d) ** 2)])
    # the rows of all cell blocks in CSR order (by DoF, then cell): written in place, so that
    # no COO triplets are sorted by row; the duplicates within a row are summed at the end
    brow = (cv.values[:, None] * d + np.arange(d)).ravel()
    blen = np.repeat(kc[cv.row_of] * d, d)
    order = np.argsort(brow, kind="stable")
    dest = np.empty(len(order), dtype=np.int64)
    dest[order] = np.concatenate([[0], np.cumsum(blen[order])[:-1]])
    n = int(boff[-1])
    idt = np.int32 if n < 2**31 - 1 else np.int64
    indptr = np.zeros(nv * d + 1, dtype=idt)
    np.cumsum(np.bincount(brow, blen, minlength=nv * d).astype(idt), out=indptr[1:])
    data, indices = np.empty(n), np.empty(n, dtype=idt)
    for rng in _cell_chunks(mesh, vp.loops, CHUNK // (4 if d > 1 else 1)):
        ch = _Chunk(mesh, vp, *rng)
        _condense_chunk(mesh, vp, ch, _pairs(ch, operator, lmbda, mu), boff, dest, data, indices)
    out = sp.csr_matrix((data, indices, indptr), shape=(nv * d, nv * d))
    out.has_canonical_format = False
    out.sum_duplicates()
    return out


def _refined_gradient(mesh, vp, u):
    """(T·3,) the gradient of the prolongated u on every refined tetrahedron, chunk by chunk."""
    ur = vp.P @ u
    out = []
    for rng in _cell_chunks(mesh, vp.loops):
        ch = _Chunk(mesh, vp, *rng)
        grad, _ = tet_gradients(ch.corners)
        out.append(np.einsum("mdc,mc->md", grad, ur[ch.nodes(mesh)]).ravel())
    return np.concatenate(out)


def volume_mass_norms(mesh, method: str, U: np.ndarray) -> np.ndarray:
    """(c,) uᵀ M u for the columns of U (n, c), M = Pᵀ M_ref P the consistent vr mass: the P1
    tet mass (|t|/20)(Σ u_i² + (Σ u_i)²) of the prolongated values, chunk by chunk."""
    vp = volume_virtual_points(mesh, method)
    U = np.asarray(U, dtype=float).reshape(mesh.n_vertices, -1)
    ur = vp.P @ U
    out = np.zeros(U.shape[1])
    for rng in _cell_chunks(mesh, vp.loops):
        ch = _Chunk(mesh, vp, *rng)
        v = ur[ch.nodes(mesh)]  # (T, 4, c)
        out += np.einsum("t,tc->c", ch.volumes() / 20.0, (v**2).sum(axis=1) + v.sum(axis=1) ** 2)
    return out


def volume_vr_operators(mesh, method: str = "area", operator: str = "stiffness"):
    """Stiffness, consistent or lumped mass, or gradient of polyhedral virtual refinement:
    the P1 operators of the refined tetrahedra (a, b, face point, cell point) over the nodes
    vertices + face points + cell points, restricted by the prolongation: K = Pᵀ K_ref P,
    M = Pᵀ M_ref P, G = G_ref P. Equal to the quadrature batches (tested), but assembled
    cell by cell in chunks (see :func:`_condensed`), in memory linear in the mesh size; the
    gradient is applied without forming G_ref P unless its matrix is asked for."""
    import scipy.sparse as sp

    vp = volume_virtual_points(mesh, method)
    nv, nf, nc = mesh.n_vertices, mesh.n_faces, mesh.n_cells
    P = vp.P
    if operator in ("stiffness", "mass"):
        return _condensed(mesh, vp, operator)
    if operator == "lumped":
        # row sums of Pᵀ M_ref P = Pᵀ (M_ref 1), as P reproduces constants; M_ref 1 = vol/4 per corner
        md = np.zeros(nv + nf + nc)
        for rng in _cell_chunks(mesh, vp.loops):
            ch = _Chunk(mesh, vp, *rng)
            np.add.at(md, ch.nodes(mesh).ravel(), np.repeat(ch.volumes() / 4.0, 4))
        return P.T @ md
    if operator == "gradient":
        from polyfem.assembly import GradientOperator

        vol, centres, cells = [], [], []
        for rng in _cell_chunks(mesh, vp.loops):
            ch = _Chunk(mesh, vp, *rng)
            vol.append(ch.volumes())
            centres.append(ch.corners.mean(axis=1))
            cells.append(ch.cell)

        def build():
            nodes = np.concatenate([_Chunk(mesh, vp, *rng).nodes(mesh) for rng in _cell_chunks(mesh, vp.loops)])
            X = np.concatenate([mesh.points, vp.face_points, vp.cell_points])
            grad, _ = tet_gradients(X[nodes])
            T = len(nodes)
            r = np.broadcast_to((np.arange(T)[:, None] * 3 + np.arange(3))[:, :, None], (T, 3, 4)).ravel()
            c = np.broadcast_to(nodes[:, None, :], (T, 3, 4)).ravel()
            return (sp.coo_matrix((grad.ravel(), (r, c)), shape=(3 * T, nv + nf + nc)).tocsr() @ P).tocsr()

        # one point per refined tetrahedron: the gradient is constant there
        return GradientOperator(None, np.concatenate(vol), np.concatenate(centres), np.concatenate(cells), 3,
                                matvec=lambda u: _refined_gradient(mesh, vp, u), build=build, n_dofs=nv)
    raise ValueError(f"unknown operator {operator!r}")
