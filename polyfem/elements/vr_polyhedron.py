"""Virtual refinement of polyhedra: Bunge, Herholz, Kazhdan & Botsch 2020, Sec. 5 (the
course's linear virtual refinement of polyhedral cells).

With the face and cell virtual points of :mod:`polyfem.elements.polyhedron`, every cell is
refined into the tetrahedra (a, b, p_f, c) over the edges (a, b) of its faces f, and the P1
operators of the refined tetrahedra are restricted to the vertex values through the
two-step prolongation P: K = Pᵀ K_ref P, M = Pᵀ M_ref P, G = G_ref P. The operators are
condensed cell by cell in closed form (edge, face-loop and rank-two cell-point terms) in
chunks of refined tetrahedra, in memory linear in the mesh; on tetrahedra this is P1.
"""

from __future__ import annotations

import weakref

import numpy as np
import scipy.sparse as sp

from polyfem import sorting
from polyfem.elements.base import AssembledElement, register
from polyfem.elements.batches import GradientBatch, ValueBatch
from polyfem.elements.forms import elasticity_form
from polyfem.elements.params import Param
from polyfem.elements.polyhedron import CHUNK, VolumePoints, cell_chunks, virtual_point_facet_batches, volume_virtual_points
from polyfem.elements.quadrature import TET_DEGREE2_BARY
from polyfem.elements.sampling import polyhedron_fans
from polyfem.elements.simplex import tet_gradients
from polyfem.elements.virtual_vertex import virtual_vertex_param
from polyfem.sparse import GradientOperator, summed_csr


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


def volume_vr_batches(mesh, method: str = "area") -> list[tuple[GradientBatch, ValueBatch]]:
    """The refined tetrahedra of every group of cells of equal (vertices, tetrahedra, faces)
    as local batches over the cells' sorted vertex lists: gradients (one point per refined
    tetrahedron) and values (the degree-2 rule of each tetrahedron). The condensed
    operators equal their assembly (tested)."""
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
        vals = np.einsum("rc,mtck->mtrk", TET_DEGREE2_BARY, rows).reshape(m, 4 * T, kc)
        pts = np.einsum("rc,mtcd->mtrd", TET_DEGREE2_BARY, corners).reshape(m, 4 * T, 3)
        out.append((GradientBatch(g["verts"], cells, grad=grad, weights=vol, points=corners.mean(axis=2)),
                    ValueBatch(g["verts"], cells, values=vals, weights=np.repeat(vol / 4.0, 4, axis=1), points=pts,
                               grad=np.repeat(grad, 4, axis=1))))
    return out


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
    :func:`polyfem.elements.forms.elasticity_form`)."""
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
    # the shared elasticity form, one point per tet: (T, 12, 12) with DoF p·3 + i -> (T, p, q, i, j)
    lam, mu_ = (np.asarray(v)[ch.cell] if np.ndim(v) else v for v in (lmbda, mu))  # per-cell materials
    blocks = elasticity_form((np.abs(det) / 6.0)[:, None], np.transpose(n / det, (2, 1, 0))[:, None], lam, mu_)
    return np.transpose(blocks.reshape(-1, 4, 3, 4, 3), (0, 1, 3, 2, 4))


def _cross3(a, b):
    """Cross product of (3, T) arrays (components first: contiguous, no temporaries of np.cross)."""
    return np.stack([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def _tr(x):
    """Swap the two trailing (block) axes."""
    return np.swapaxes(x, -1, -2)


def _condense_chunk(mesh, vp, ch: _Chunk, S: np.ndarray, boff, dest, data, indices):
    """Pᵀ A_ref P restricted to the cells c0:c1 (blocks d x d per node pair, A_ref symmetric:
    S_qp = S_pqᵀ): their dense blocks, written row by row to the CSR arrays (``dest``: where
    every block row goes); see :func:`condensed`."""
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


def condensed(mesh, vp: "VolumePoints", operator: str, lmbda: float = 0.0, mu: float = 0.0):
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
    d = 3 if operator == "elasticity" else 1
    nv = mesh.n_vertices
    cv = mesh.cell_vertices
    kc = cv.lengths.astype(np.int64)
    boff = np.concatenate([[0], np.cumsum((kc * d) ** 2)])
    # the rows of all cell blocks in CSR order (by DoF, then cell): written in place, so that
    # no COO triplets are sorted by row; the duplicates within a row are summed at the end
    brow = (cv.values[:, None] * d + np.arange(d)).ravel()
    blen = np.repeat(kc[cv.row_of] * d, d)
    order = sorting.argsort(brow)
    dest = np.empty(len(order), dtype=np.int64)
    dest[order] = np.concatenate([[0], np.cumsum(blen[order])[:-1]])
    n = int(boff[-1])
    idt = np.int32 if n < 2**31 - 1 else np.int64
    indptr = np.zeros(nv * d + 1, dtype=idt)
    np.cumsum(np.bincount(brow, blen, minlength=nv * d).astype(idt), out=indptr[1:])
    data, indices = np.empty(n), np.empty(n, dtype=idt)
    for rng in cell_chunks(mesh, vp.loops, CHUNK // (4 if d > 1 else 1)):
        ch = _Chunk(mesh, vp, *rng)
        _condense_chunk(mesh, vp, ch, _pairs(ch, operator, lmbda, mu), boff, dest, data, indices)
    return summed_csr(data, indices, indptr, (nv * d, nv * d))


def _rule_chunks(mesh, vp):
    """Per chunk of cells: (chunk, volumes, centroids, cells) of the refined tetrahedra, the
    one-point rule of the vr gradient (constant on each of them)."""
    for rng in cell_chunks(mesh, vp.loops):
        ch = _Chunk(mesh, vp, *rng)
        yield ch, ch.volumes(), ch.corners.mean(axis=1), ch.cell


def _gradient_blocks(mesh, vp, U):
    """Per chunk of cells: (volumes, centroids, cells, gradients (T, 3, c)) of the refined
    tetrahedra for the columns of U (n, c)."""
    ur = vp.P @ np.asarray(U, dtype=float).reshape(mesh.n_vertices, -1)
    for ch, vol, centres, cells in _rule_chunks(mesh, vp):
        grad, _ = tet_gradients(ch.corners)
        yield vol, centres, cells, np.einsum("mdk,mkc->mdc", grad, ur[ch.nodes(mesh)])


class _RefinedGradient(GradientOperator):
    """The vr gradient operator, its one point per refined tetrahedron (weights, points,
    cells) gathered on first use: the error norms read it chunk by chunk (``blocks``). It
    refers to its mesh weakly: it lives in that mesh's cache, which is freed with the mesh."""

    def __init__(self, mesh, vp):
        self._mesh, self._vp, self._rule = weakref.ref(mesh), vp, None
        super().__init__(None, None, None, None, 3, matvec=self._apply, build=self._matrix, n_dofs=mesh.n_vertices,
                         blocks=self._blocks)

    def _apply(self, u):
        return _refined_gradient(self._mesh(), self._vp, u)

    def _matrix(self):
        return _gradient_matrix(self._mesh(), self._vp)

    def _blocks(self, U):
        return _gradient_blocks(self._mesh(), self._vp, U)

    def _gathered(self):
        if self._rule is None:
            parts = [r[1:] for r in _rule_chunks(self._mesh(), self._vp)]
            self._rule = tuple(np.concatenate(x) for x in zip(*parts))
        return self._rule

    # the dataclass's __init__ assigns these fields: the setters ignore it
    weights = property(lambda self: self._gathered()[0], lambda self, v: None)
    points = property(lambda self: self._gathered()[1], lambda self, v: None)
    cells = property(lambda self: self._gathered()[2], lambda self, v: None)


def _gradient_matrix(mesh, vp):
    """G_ref P as a matrix: rows 3t..3t+2 the gradient on refined tetrahedron t."""
    nv, nf, nc = mesh.n_vertices, mesh.n_faces, mesh.n_cells
    nodes = np.concatenate([_Chunk(mesh, vp, *rng).nodes(mesh) for rng in cell_chunks(mesh, vp.loops)])
    X = np.concatenate([mesh.points, vp.face_points, vp.cell_points])
    grad, _ = tet_gradients(X[nodes])
    T = len(nodes)
    r = np.broadcast_to((np.arange(T)[:, None] * 3 + np.arange(3))[:, :, None], (T, 3, 4)).ravel()
    c = np.broadcast_to(nodes[:, None, :], (T, 3, 4)).ravel()
    return (sp.coo_matrix((grad.ravel(), (r, c)), shape=(3 * T, nv + nf + nc)).tocsr() @ vp.P).tocsr()


def _refined_gradient(mesh, vp, u):
    """(T·3,) the gradient of the prolongated u on every refined tetrahedron, chunk by chunk."""
    ur = vp.P @ u
    out = []
    for rng in cell_chunks(mesh, vp.loops):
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
    for rng in cell_chunks(mesh, vp.loops):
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
    vp = volume_virtual_points(mesh, method)
    nv, nf, nc = mesh.n_vertices, mesh.n_faces, mesh.n_cells
    P = vp.P
    if operator in ("stiffness", "mass"):
        return condensed(mesh, vp, operator)
    if operator == "lumped":
        # row sums of Pᵀ M_ref P = Pᵀ (M_ref 1), as P reproduces constants; M_ref 1 = vol/4 per corner
        md = np.zeros(nv + nf + nc)
        for rng in cell_chunks(mesh, vp.loops):
            ch = _Chunk(mesh, vp, *rng)
            np.add.at(md, ch.nodes(mesh).ravel(), np.repeat(ch.volumes() / 4.0, 4))
        return P.T @ md
    if operator == "gradient":
        return _RefinedGradient(mesh, vp)
    raise ValueError(f"unknown operator {operator!r}")


@register
class VirtualRefinementPolyhedron(AssembledElement):
    """Virtual refinement (linear) of polyhedral cells (any mix of tetrahedra, hexahedra,
    pyramids, prisms and general polyhedra): all operators, condensed cell by cell."""

    name = "vr"
    kinds = ("volume",)
    parameters = {"virtual_vertex": virtual_vertex_param(),
                  "order": Param(int, 1, "polynomial order: 1 (linear) | 2 (quadratic)", choices=(1, 2))}
    paper = "Bunge, Herholz, Kazhdan & Botsch 2020, Polygon Laplacian made simple (Sec. 5, polyhedra)"

    @property
    def method(self) -> str:
        return self.params["virtual_vertex"]

    def _operator(self, mesh, operator):
        return self._memo(mesh, operator, lambda mesh: volume_vr_operators(mesh, self.method, operator))

    def global_stiffness(self, mesh):
        return self._operator(mesh, "stiffness")

    def sample_simplices(self, mesh):
        """The refined tetrahedra (cell point, face point, edge), on which the function is
        P1 with the prolongation's face and cell values (exact samples)."""
        vp = volume_virtual_points(mesh, self.method)
        nv = mesh.n_vertices
        return polyhedron_fans(mesh, self.layout(mesh), vp.face_points, vp.cell_points, vp.P[nv:])

    def global_mass(self, mesh, lumped=False):
        # lumped: the row-lumped Galerkin mass, without the consistent one
        if lumped:
            return self._memo(mesh, "lumped_matrix", lambda mesh: sp.diags(volume_vr_operators(mesh, self.method, "lumped")).tocsr())
        return self._operator(mesh, "mass")

    def global_gradient(self, mesh):
        return self._operator(mesh, "gradient")

    def global_elasticity(self, mesh, lmbda, mu):
        return condensed(mesh, volume_virtual_points(mesh, self.method), "elasticity", lmbda, mu)

    def mass_norms(self, mesh, U):
        return volume_mass_norms(mesh, self.method, U)

    def _batches(self, mesh):
        return self._memo(mesh, "batches", lambda mesh: volume_vr_batches(mesh, self.method))

    def local_gradients(self, mesh):
        return [g for g, _ in self._batches(mesh)]

    def local_values(self, mesh):
        return [v for _, v in self._batches(mesh)]

    def local_facets(self, mesh):
        return virtual_point_facet_batches(mesh, self.layout(mesh), self.method)
