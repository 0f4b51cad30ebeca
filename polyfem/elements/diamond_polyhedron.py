"""The diamond Laplace on polyhedra: Bunge, Botsch & Alexa 2021, "The diamond Laplace for
polygonal and polyhedral meshes", Sec. 4 (polygons: :mod:`polyfem.elements.diamond_polygon`).

With the face and cell virtual points of :mod:`polyfem.elements.polyhedron`, every face f
and edge (A, B) of f spans a double tetrahedron (a diamond) with base (A, B, T_f) and tips
at the virtual points of the two cells; its gradient comes from the divergence theorem, and
K = Pᵀ Ĝᵀ V Ĝ P is assembled with sparse products. Only ``virtual_vertex: area`` (the
paper's and the reference's choice on polyhedra).
"""

from __future__ import annotations

from functools import cached_property

import numpy as np
import scipy.sparse as sp

from polyfem.elements.base import AssembledElement, register
from polyfem.elements.polyhedron import CHUNK, virtual_point_facet_batches, volume_virtual_points
from polyfem.elements.virtual_vertex import virtual_vertex_param
from polyfem.errors import ElementError
from polyfem.sparse import GradientOperator, elasticity_from_gradient, restrict, scale_columns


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
        diamond); forming G = Ĝ P first would give ~60 entries per row and far more flops."""
        GhT = scale_columns(self.Gh.T.tocsr(), np.repeat(self.weights, 3))
        return restrict(GhT @ self.Gh, self.P, self.PT)

    @cached_property
    def M(self):
        """M = ½ Pᵀ M◇ P (M◇ diagonal on the refined nodes)."""
        M = scale_columns(self.PT, 0.5 * self._md) @ self.P
        M.sort_indices()
        return M


@register
class DiamondPolyhedron(AssembledElement):
    """Diamond (DDFV) Laplace on polyhedral meshes: all operators, by sparse products."""

    name = "diamond"
    cell_additive = False  # a diamond spans the two cells of its face
    gradient_support = "facet"
    kinds = ("volume",)
    parameters = {"virtual_vertex": virtual_vertex_param(("area",))}
    paper = "Bunge, Botsch & Alexa 2021, The diamond Laplace for polygonal and polyhedral meshes"

    def operators_of(self, mesh) -> VolumeDiamond:
        """The :class:`VolumeDiamond` of ``mesh``, computed once per mesh."""
        return self._memo(mesh, "diamond", lambda mesh: volume_diamond_operators(mesh, self.params["virtual_vertex"]))

    def global_stiffness(self, mesh):
        return self.operators_of(mesh).K

    def global_mass(self, mesh, lumped=False):
        # M = ½ Pᵀ M◇ P, lumped on the diamonds before the prolongation: also for lumped=True
        return self.operators_of(mesh).M

    def global_gradient(self, mesh):
        ops = self.operators_of(mesh)
        Gh, P = ops.Gh, ops.P
        # one point per diamond (cells = its face); G = Ĝ P formed only when asked for
        return GradientOperator(None, ops.weights, ops.centres, ops.faces, 3, matvec=lambda u: Gh @ (P @ u),
                                build=lambda: (Gh @ P).tocsr(), n_dofs=mesh.n_vertices)

    def global_elasticity(self, mesh, lmbda, mu):
        """Elasticity of the diamond gradients on the refined nodes (five per diamond), then
        restricted by P ⊗ I₃ (as the stiffness: far fewer products than from G = Ĝ P)."""
        if np.ndim(lmbda) or np.ndim(mu):  # the refined gradients live on diamonds (face, cell pairs)
            lam, mu_ = np.atleast_1d(lmbda), np.atleast_1d(mu)
            if np.ptp(lam) or np.ptp(mu_):
                raise ElementError("element 'diamond' on polyhedra takes one material; use vr or p1 for material "
                                   "regions")
            lmbda, mu = float(lam[0]), float(mu_[0])
        ops = self.operators_of(mesh)
        P3 = sp.kron(ops.P, sp.identity(3), format="csr")
        Kref = elasticity_from_gradient(GradientOperator(ops.Gh, ops.weights, ops.centres, ops.faces, 3), lmbda, mu)
        return restrict(Kref, P3)

    def local_facets(self, mesh):
        return virtual_point_facet_batches(mesh, self.layout(mesh), self.params["virtual_vertex"])
