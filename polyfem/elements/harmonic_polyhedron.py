"""Harmonic basis functions on polyhedra (Martin, Kaufmann, Botsch, Wicke & Gross 2008,
Sec. 4–5): the volume case of :mod:`polyfem.elements.harmonic_polygon`.

The basis function φ_i of cell corner i is harmonic in the cell; on every face it equals
the 2D harmonic basis function of i on that face (zero on faces without i), so
neighbouring cells agree on shared faces. It is approximated by fundamental solutions,
φ_i(x) ≈ Σ_j c_ij / |x − s_j| + a_i·x + b_i, fitted in the least-squares sense to

- the face bases at their quadrature points (computed once per mesh face, in the face's
  best-fit plane, by the 2D method),
- the hat functions at ``probes − 1`` points per edge and at the vertices.

Sources s_j sit ``offset`` (cell radius = 1) outside the cell: along the outward normal
of every face at its centre and at the midpoints between centre and corners, along the
mean normal of the two faces at ``kernels`` points per edge, and along the vertex normal
at every vertex. Stiffness and mass are integrated on the tetrahedra (cell centre, face
centre, edge) with a positive 14-point degree-5 rule (signed tetrahedra when a cell is
not star-shaped about its vertex mean).

Cells are batched by their vertex count; within a batch the probes, sources and
quadrature points are padded (zero rows, unit diagonal, zero weights), so the fit is one
stacked solve per chunk of cells and no Python loop runs over cells.
"""

from __future__ import annotations

import numpy as np

from polyfem.elements.base import Element, Param, register
from polyfem.elements.batches import GradientBatch, ValueBatch
from polyfem.elements.harmonic_basis import (HARMONIC_PARAMETERS, check_degree, correct_gradients, harmonic_local,
                                             reproduce_linear)
from polyfem.elements.quadrature import TET_GAUSS14_BARY as TET_BARY
from polyfem.elements.quadrature import TET_GAUSS14_W as TET_W
from polyfem.elements.threads import map_chunks
from polyfem.errors import ElementError
from polyfem.mesh.mesh import unique_rows

RIDGE = 1e-7  # relative Tikhonov weight on the (unit-norm scaled) source columns


def _face_samples(mesh, params):
    """Face basis values at the quadrature points of every mesh face (2D harmonic method).

    Returns ``spts`` (S, 3) sample points, ``soff`` (nf+1,) sample offsets per face, the
    values as flat entries: ``eoff`` (nf+1,) per face, ``evert`` global vertex, ``eval``
    value, ``esamp`` global sample index (face-major, then sample, then corner), and
    ``share`` (len(faces.values),): ∫_f φ_i / |f| of every face corner, in the order of
    ``mesh.faces.values``."""
    faces = mesh.faces
    check_degree(faces)
    q_of = 6 * faces.lengths  # one degree-4 triangle rule per fan triangle (no subdivision)
    soff = np.concatenate([[0], np.cumsum(q_of)])
    e_of = q_of * faces.lengths
    eoff = np.concatenate([[0], np.cumsum(e_of)])
    spts = np.zeros((soff[-1], 3))
    evert = np.zeros(eoff[-1], dtype=np.int64)
    evalue = np.zeros(eoff[-1])
    esamp = np.zeros(eoff[-1], dtype=np.int64)
    share = np.zeros(len(faces.values))
    for k, (rows, block) in faces.groups().items():
        q = 6 * k
        chunk = max(1, 200_000 // (q * k * int(params["kernels"]) + 1))
        for s in range(0, len(rows), chunk):
            r, b = rows[s:s + chunk], block[s:s + chunk]
            _, w, vals, _ = harmonic_local(np.take(mesh.points, b, axis=0), int(params["kernels"]), int(params["probes"]),
                                           params["offset"], 1, 3, correct=bool(params["consistent"]), graded=False)
            share[faces.offsets[r][:, None] + np.arange(k)] = np.einsum("mq,mqk->mk", w, vals) / w.sum(1)[:, None]
            # the sample where the face basis interpolates the corners: Σ φ_i x_i (it is the
            # quadrature point lifted off the best-fit plane of a non-planar face), so that
            # linear functions are matched exactly
            pts = vals @ np.take(mesh.points, b, axis=0)
            sidx = soff[r][:, None] + np.arange(q)  # (m, q)
            spts[sidx] = pts
            eidx = eoff[r][:, None, None] + (np.arange(q)[:, None] * k + np.arange(k))[None]  # (m, q, k)
            evalue[eidx] = vals
            evert[eidx] = np.broadcast_to(b[:, None, :], vals.shape)
            esamp[eidx] = np.broadcast_to(sidx[:, :, None], vals.shape)
    return spts, soff, eoff, evert, evalue, esamp, share


def _boundary_integrals(mesh, loops, lrow, a, b, fmean, share):
    """∮ φ_i n dA of every corner of every outward cell-face loop: (len(loops.values), 3).

    Each face contributes its vector area (over the fan about its vertex mean, the surface
    the cell's quadrature tetrahedra close) times the share ∫_f φ_i / |f| of its 2D basis.
    On a non-planar face those shares do not place the first moment ∮ x ⊗ n of the fan
    exactly, so the minimal change per face that restores Σ_i G_i = ∮ n and
    Σ_i x_i ⊗ G_i = ∮ x ⊗ n follows; then every cell satisfies Σ_i g_i = 0 and
    Σ_i x_i ⊗ g_i = |cell| I, as the corrected gradients need (Talischi et al. 2015), and the
    two cells of a face get opposite contributions (they cancel at interior vertices)."""
    X = mesh.points
    nl = len(loops)
    rel_a, rel_b = X[a] - fmean[lrow], X[b] - fmean[lrow]
    Nt = 0.5 * np.cross(rel_a, rel_b)  # fan triangles (mean, a, b)
    N = np.stack([np.bincount(lrow, Nt[:, d], minlength=nl) for d in range(3)], 1)
    mom = ((rel_a + rel_b) / 3.0)[:, :, None] * Nt[:, None, :]  # Σ_t (centroid − mean) ⊗ N_t
    M = np.stack([np.bincount(lrow, mom[:, i, j], minlength=nl) for i in range(3) for j in range(3)], 1).reshape(nl, 3, 3)
    faces = mesh.faces
    nv = mesh.n_vertices
    fkey = np.repeat(np.arange(len(faces)), faces.lengths) * nv + faces.values
    order = np.argsort(fkey)
    face_id = mesh.cells.values
    at = order[np.searchsorted(fkey, face_id[lrow] * nv + a, sorter=order)]
    G = N[lrow] * share[at][:, None]
    for k, (rows, _) in loops.groups().items():
        ent = loops.offsets[rows][:, None] + np.arange(k)  # (n, k) flat entries
        Y = rel_a[ent]
        rad = np.linalg.norm(Y, axis=2).max(axis=1)
        Wt = np.concatenate([np.ones((len(rows), 1, k)), np.transpose(Y, (0, 2, 1)) / rad[:, None, None]], axis=1)
        Gl = G[ent]
        R = np.concatenate([N[rows][:, None] - Gl.sum(1, keepdims=True),
                            (M[rows] - np.einsum("nkd,nke->nde", Y, Gl)) / rad[:, None, None]], axis=1)  # (n, 4, 3)
        # planar faces: Wt has rank 3 and R vanishes to round-off in the dropped direction
        G[ent] = Gl + np.linalg.pinv(Wt, rcond=1e-10) @ R
    return G


def _pad(rows: np.ndarray, m: int):
    """Position of every flat entry within its row and the padded length (rows of m)."""
    counts = np.bincount(rows, minlength=m)
    start = np.concatenate([[0], np.cumsum(counts)[:-1]])
    order = np.argsort(rows, kind="stable")
    pos = np.empty(len(rows), dtype=np.int64)
    pos[order] = np.arange(len(rows)) - np.repeat(start, counts)
    return pos, (int(counts.max()) if len(counts) else 0)


def _ranges(starts, counts):
    """Concatenated aranges start[i] .. start[i] + counts[i]."""
    return np.repeat(starts - np.cumsum(counts) + counts, counts) + np.arange(counts.sum())


class _Flat:
    """Flat, cell-owned arrays of probes, sources and quadrature points of a volume mesh."""

    def __init__(self, mesh, params):
        X = mesh.points
        nv = mesh.n_vertices
        nc = mesh.n_cells
        cv = mesh.cell_vertices
        self.cv = cv
        self._nv = nv
        self.keys = np.repeat(np.arange(nc), cv.lengths) * nv + cv.values
        # the faces are sampled densely by their quadrature points: a quarter of the 2D edge
        # probes suffices along the edges
        nke, npe, off = int(params["kernels"]), max(2, int(params["probes"]) // 4), float(params["cell_offset"])
        spts, soff, eoff, evert, evalue, esamp, share = _face_samples(mesh, params)
        loops, owner = mesh.cell_face_loops  # outward loops, cell-major
        a = loops.values
        b = a[loops.next_index]
        lrow = loops.row_of
        lcell = np.asarray(owner)  # cell of every loop
        hcell = lcell[lrow]  # cell of every half-edge
        nl = len(loops)
        fmean = np.stack([np.bincount(lrow, X[a, d], minlength=nl) for d in range(3)], 1) / loops.lengths[:, None]
        cr = np.cross(X[a] - fmean[lrow], X[b] - fmean[lrow])
        varea = 0.5 * np.stack([np.bincount(lrow, cr[:, d], minlength=nl) for d in range(3)], 1)
        fnorm = varea / np.linalg.norm(varea, axis=1, keepdims=True)
        face_id = mesh.cells.values  # the mesh face of every cell-face loop
        vcell = np.repeat(np.arange(nc), cv.lengths)
        self.centre = np.stack([np.bincount(vcell, X[cv.values, d], minlength=nc) for d in range(3)], 1) / cv.lengths[:, None]
        self.radius = np.zeros(nc)
        np.maximum.at(self.radius, vcell, np.linalg.norm(X[cv.values] - self.centre[vcell], axis=1))

        # probes on the faces: the face samples, with the face bases' values
        fq = soff[face_id + 1] - soff[face_id]
        samp = _ranges(soff[face_id], fq)
        self.pf_cell = np.repeat(lcell, fq)
        self.pf_pts = spts[samp]
        fe = eoff[face_id + 1] - eoff[face_id]
        ent = _ranges(eoff[face_id], fe)
        e_loop = np.repeat(np.arange(nl), fe)
        self.ef_probe = (np.cumsum(fq) - fq)[e_loop] + (esamp[ent] - soff[face_id][e_loop])
        self.ef_local = self.local(lcell[e_loop], evert[ent])
        self.ef_val = evalue[ent]
        # probes on the edges (hat values) and at the vertices
        he = a < b  # every edge of a closed cell once
        ec, ea, eb = hcell[he], a[he], b[he]
        tp = np.arange(1, npe) / npe
        t = np.tile(tp, len(ec))
        self.pe_cell = np.repeat(ec, len(tp))
        self.pe_pts = X[np.repeat(ea, len(tp))] * (1 - t)[:, None] + X[np.repeat(eb, len(tp))] * t[:, None]
        self.pe_a = np.repeat(self.local(ec, ea), len(tp))
        self.pe_b = np.repeat(self.local(ec, eb), len(tp))
        self.pe_t = t
        # sources: off the face centres and centre-corner midpoints (face normal), off the
        # edges (mean normal of the two faces) and off the vertices (sum of area vectors)
        _, inv, _ = unique_rows(np.stack([hcell, np.minimum(a, b), np.maximum(a, b)], 1))
        en = np.zeros((int(inv.max()) + 1, 3))
        np.add.at(en, inv, fnorm[lrow])
        en = en[inv[he]]
        en /= np.linalg.norm(en, axis=1, keepdims=True)
        vn = np.zeros((len(self.keys), 3))
        np.add.at(vn, np.searchsorted(self.keys, hcell * nv + a), varea[lrow])
        vn /= np.linalg.norm(vn, axis=1, keepdims=True)
        tk = np.tile((np.arange(nke) + 0.5) / nke, len(ec))
        s_cell = np.concatenate([lcell, hcell, np.repeat(ec, nke), vcell])
        s_base = np.concatenate([fmean, 0.5 * (fmean[lrow] + X[a]),
                                 X[np.repeat(ea, nke)] * (1 - tk)[:, None] + X[np.repeat(eb, nke)] * tk[:, None],
                                 X[cv.values]])
        s_dir = np.concatenate([fnorm, fnorm[lrow], np.repeat(en, nke, axis=0), vn])
        self.s_cell = s_cell
        self.s_pts = s_base + off * self.radius[s_cell, None] * s_dir
        # quadrature: tetrahedra (cell centre, face centre, a, b), 14 points each
        tet = np.stack([self.centre[hcell], fmean[lrow], X[a], X[b]], axis=1)
        vol = np.einsum("hd,hd->h", np.cross(tet[:, 2] - tet[:, 0], tet[:, 3] - tet[:, 0]), tet[:, 1] - tet[:, 0]) / 6.0
        # signed cones over the closed, outward cell surface integrate exactly over the cell
        # even where the cell is not star-shaped about its centre (negative tetrahedra then
        # cancel the overlap), as long as the integrand is smooth there: the sources are
        # offset·radius away
        self.q_cell = np.repeat(hcell, len(TET_W))
        self.q_pts = np.einsum("qc,hcd->hqd", TET_BARY, tet).reshape(-1, 3)
        self.q_w = (vol[:, None] * TET_W[None]).reshape(-1)
        self.consistent = bool(params["consistent"])
        if self.consistent:  # ∮ φ_i n of every cell corner, for the gradient correction
            G = _boundary_integrals(mesh, loops, lrow, a, b, fmean, share)
            at = np.searchsorted(self.keys, hcell * nv + a)
            self.g = np.stack([np.bincount(at, G[:, d], minlength=len(self.keys)) for d in range(3)], 1)
        self.own_pf = _Owned(self.pf_cell, nc)
        self.scratch = np.zeros(len(self.pf_cell), dtype=np.int64)
        self.own_ef = _Owned(lcell[e_loop], nc)
        self.own_pe = _Owned(self.pe_cell, nc)
        self.own_s = _Owned(self.s_cell, nc)
        self.own_q = _Owned(self.q_cell, nc)

    def local(self, cell, vert):
        """Index of ``vert`` in the sorted vertex list of ``cell``."""
        return np.searchsorted(self.keys, cell * self._nv + vert) - self.cv.offsets[cell]


class _Owned:
    """Entries owned by cells: selects the entries of a set of cells in O(selected)."""

    def __init__(self, owner: np.ndarray, n_cells: int):
        self.order = np.argsort(owner, kind="stable")
        counts = np.bincount(owner, minlength=n_cells)
        self.start = np.concatenate([[0], np.cumsum(counts)[:-1]])
        self.counts = counts

    def rows(self, cells: np.ndarray):
        """Indices of the entries of ``cells`` and the row (position in ``cells``) of each."""
        c = self.counts[cells]
        return self.order[_ranges(self.start[cells], c)], np.repeat(np.arange(len(cells)), c)


def _fit(fl: _Flat, mesh, cells: np.ndarray, k: int):
    """Fit the basis of ``cells`` (all with k vertices) and evaluate it at their quadrature points."""
    m = len(cells)
    c0, R = fl.centre[cells], fl.radius[cells]
    cv = fl.cv
    dofs = cv.values[cv.offsets[cells][:, None] + np.arange(k)]

    def padded(owned, pts):
        idx, r = owned.rows(cells)
        pos, L = _pad(r, m)
        P = np.zeros((m, L, 3))
        P[r, pos] = (pts[idx] - c0[r]) / R[r, None]
        mask = np.zeros((m, L))
        mask[r, pos] = 1.0
        return idx, r, pos, P, mask

    # probes: face samples, edge samples, vertices (values: face bases, hats, identity)
    fi, fr, fpos, Pf, Mf = padded(fl.own_pf, fl.pf_pts)
    probe_pos = fl.scratch  # only the entries of these cells are written and read
    probe_pos[fi] = fpos
    ei, er = fl.own_ef.rows(cells)
    Bf = np.zeros((m, Pf.shape[1], k))
    np.add.at(Bf, (er, probe_pos[fl.ef_probe[ei]], fl.ef_local[ei]), fl.ef_val[ei])
    gi, gr, gpos, Pe, Me = padded(fl.own_pe, fl.pe_pts)
    Be = np.zeros((m, Pe.shape[1], k))
    np.add.at(Be, (gr, gpos, fl.pe_a[gi]), 1 - fl.pe_t[gi])
    np.add.at(Be, (gr, gpos, fl.pe_b[gi]), fl.pe_t[gi])
    Pv = (np.take(mesh.points, dofs, axis=0) - c0[:, None]) / R[:, None, None]
    probes = np.concatenate([Pf, Pe, Pv], axis=1)
    pmask = np.concatenate([Mf, Me, np.ones((m, k))], axis=1)
    B = np.concatenate([Bf, Be, np.broadcast_to(np.eye(k), (m, k, k))], axis=1) * pmask[..., None]
    # sources
    _, _, _, S, smask = padded(fl.own_s, fl.s_pts)
    S[smask == 0] = 10.0  # far away; their columns are zeroed below
    ns = S.shape[1]

    ss = np.einsum("msd,msd->ms", S, S)

    def inv_r(pts):
        """1/|p − s_j| for points (m, p, 3), via one batched matmul."""
        r2 = pts @ np.transpose(S, (0, 2, 1))
        r2 *= -2.0
        r2 += np.einsum("mpd,mpd->mp", pts, pts)[:, :, None]
        r2 += ss[:, None, :]
        np.maximum(r2, 1e-300, out=r2)
        return np.reciprocal(np.sqrt(r2, out=r2), out=r2)

    A = np.concatenate([inv_r(probes) * smask[:, None, :], probes, np.ones(probes.shape[:2] + (1,))], axis=2)
    A *= pmask[..., None]
    # least squares by QR of the column-scaled matrix (normal equations would square its
    # condition number), with a tiny ridge on the source coefficients only: nearly
    # coincident sources (short edges) stay harmless, and linear data are still matched
    # exactly (their fit has no source part). A padded source gets coefficient 0.
    cn = np.linalg.norm(A, axis=1)
    cn[cn == 0] = 1.0
    A = A / cn[:, None, :]
    extra = np.zeros((m, ns, ns + 4))
    extra[:, np.arange(ns), np.arange(ns)] = np.where(smask == 0, 1.0, RIDGE)
    A = np.concatenate([A, extra], axis=1)
    B = np.concatenate([B, np.zeros((m, ns, k))], axis=1)
    Qm, Rm = np.linalg.qr(A)
    coef = np.linalg.solve(Rm, np.transpose(Qm, (0, 2, 1)) @ B) / cn[..., None]  # (m, ns + 4, k)
    if fl.consistent:
        coef = reproduce_linear(coef, Pv, ns)
    # quadrature points
    qi, qr, qpos, Q, qmask = padded(fl.own_q, fl.q_pts)
    W = np.zeros(qmask.shape)
    W[qr, qpos] = fl.q_w[qi]
    ir = inv_r(Q)
    ir *= smask[:, None, :]
    C = coef[:, :ns]
    lin = coef[:, ns:ns + 3]  # (m, 3, k)
    vals = ir @ C + Q @ lin + coef[:, None, ns + 3]
    # ∇ 1/|x − s| = −(x − s)/|x − s|³; in world coordinates ∇ = ∇' / R
    ir3 = ir * ir * ir
    IC = ir3 @ C  # (m, q, k)
    ICs = ir3 @ (C[:, :, None, :] * S[:, :, :, None]).reshape(m, ns, 3 * k)  # (m, q, 3k)
    grad = ICs.reshape(m, -1, 3, k) - Q[..., None] * IC[:, :, None, :] + lin[:, None]
    grad /= R[:, None, None, None]
    if fl.consistent:
        g = fl.g[cv.offsets[cells][:, None] + np.arange(k)]  # (m, k, 3)
        grad = correct_gradients(grad, W, np.transpose(g, (0, 2, 1)))
    if not (np.isfinite(grad).all() and np.isfinite(vals).all()):
        raise np.linalg.LinAlgError("the fitted basis is not finite")  # reported by the element
    pts = c0[:, None] + R[:, None, None] * Q
    return dofs, cells, pts, W, vals, grad


def harmonic_volume_basis(mesh, params, chunk_entries: int = 1_000_000) -> list[tuple]:
    """The polyhedral harmonic basis at the quadrature points: per chunk of cells of one
    vertex count, (dofs (m, k), cells (m,), points (m, q, 3), weights (m, q), values
    (m, q, k), gradients (m, q, 3, k))."""
    fl = _Flat(mesh, params)
    nq = np.bincount(fl.q_cell, minlength=mesh.n_cells)
    ns = np.bincount(fl.s_cell, minlength=mesh.n_cells)
    jobs = []
    nvc = fl.cv.lengths
    for k in np.unique(nvc):
        cells = np.flatnonzero(nvc == k)
        step = max(1, chunk_entries // int(nq[cells].max() * ns[cells].max() * 3))
        jobs += [(cells[s:s + step], int(k)) for s in range(0, len(cells), step)]
    return map_chunks(lambda job: _fit(fl, mesh, *job), jobs)


@register
class HarmonicPolyhedron(Element):
    """Harmonic basis functions on polyhedra (fitted to the faces' 2D harmonic bases): all
    operators."""

    name = "harmonic"
    kinds = ("volume",)
    parameters = {
        **HARMONIC_PARAMETERS,
        "quadrature": Param(str, "subdivided", "polygon quadrature only (the cells are integrated on tetrahedra)",
                            choices=("subdivided", "area_fan")),
        "cell_offset": Param(float, 0.5, "distance of the sources from the cell boundary (cell radius = 1)"),
    }
    paper = "Martin, Kaufmann, Botsch, Wicke & Gross 2008, Polyhedral finite elements using harmonic basis functions"

    def __init__(self, **params):
        super().__init__(**params)
        if self.params["quadrature"] != "subdivided":
            raise ElementError("element 'harmonic': quadrature: area_fan is a polygon quadrature; on volume "
                               "meshes the cells are integrated on tetrahedra (leave quadrature: subdivided)")

    def _basis(self, mesh):
        return self._memo(mesh, "basis", lambda mesh: harmonic_volume_basis(mesh, self.params))

    def local_gradients(self, mesh):
        return [GradientBatch(b, r, grad=grad, weights=w, points=pts) for b, r, pts, w, vals, grad in self._basis(mesh)]

    def local_values(self, mesh):
        return [ValueBatch(b, r, values=vals, weights=w, points=pts, grad=grad) for b, r, pts, w, vals, grad in self._basis(mesh)]
