"""Quadratic virtual refinement of polyhedra: Bunge, Herholz, Sorkine-Hornung, Botsch &
Kazhdan 2022, "Variational quadratic shape functions for polygons and polyhedra", Sec. 5.

Coarse DoFs: the vertices and the edge midpoints. Every face is first solved as the 2D
problem of :mod:`polyfem.elements.vr2_polygon` (its virtual point and spoke midpoints in
terms of its corners and edge midpoints), so the two cells of a face agree on it: the space
is conforming. Every cell is then refined into the tetrahedra (a, b, p_f, c) over the edges
(a, b) of its faces f, with the face points p_f and a cell point c; the cell-interior P2
nodes — c and the midpoints of its segments to the cell's vertices and face points — get
the combination that minimizes the squared gradient jump across the interior triangles
that contain c (the triangles (a, b, c) and (a, p_f, c)), the kernel member of least
Dirichlet energy where that leaves freedom, as in the authors' code. The cell point
minimizes the sum of squared volumes of those tetrahedra computed with each face's
boundary centroid (the edge-length-weighted mean of its edge midpoints), as the authors'
code does. K = Pᵀ K_P2 P and M = Pᵀ M_P2 P on the refined tetrahedra, cell by cell (the
face rows of P are shared by both cells, so no averaging is needed); on tetrahedra this is
P2. Cells are batched by (vertices, refined tetrahedra, faces, edges).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import scipy.sparse as sp

from polyfem.elements.base import DofLayout, Element, register
from polyfem.elements.batches import BlockBatch, BlockStream, DiagonalBatch, FacetBatch, GradientBatch, ValueBatch
from polyfem.elements.forms import hrz_diagonal
from polyfem.elements.lagrange import (TET_EDGES, TRI_EDGES, p2_gradient_coefficients, p2_gradients, p2_stiffness_tensor,
                                       p2_values)
from polyfem.elements.params import Param
from polyfem.elements.quadrature import (TET_DEGREE2_BARY, TET_GAUSS14_BARY, TET_GAUSS14_W, TRI_GAUSS6_BARY, TRI_GAUSS6_W)
from polyfem.elements.simplex import tet_gradients
from polyfem.elements.threads import imap_chunks, map_chunks
from polyfem.elements.virtual_vertex import virtual_vertex_param, virtual_vertex_weights
from polyfem.elements.quadratic_refinement import (LINEAR_PRECISION, constrained_polygons, fan_nodes, least_jump_rows,
                                                   non_planar, quadratic_prolongation, restricted)
from polyfem.errors import ElementError
from polyfem.mesh.cache import cached
from polyfem.memory import release_free_memory
from polyfem.spill import SpillFile, load_fields, spill_fields, spilling
from polyfem.mesh.ragged import unique


# the P2 gradients at the six edge midpoints of a tetrahedron (TET_EDGES order) in terms of
# the barycentric gradients; for the face opposite each corner: its edges, its own six P2
# nodes (corners, then edges) and the four nodes of the tet off it
EDGE_MIDPOINT_COEFFS = p2_gradient_coefficients(np.array([[0.5 * (i in e) for i in range(4)] for e in TET_EDGES]),
                                                TET_EDGES)
FACE_EDGES = {o: [q for q, e in enumerate(TET_EDGES) if o not in e] for o in range(4)}
FACE_POINT_COEFFS = {o: EDGE_MIDPOINT_COEFFS[FACE_EDGES[o]].reshape(30, 4).T for o in range(4)}  # (4, 3 points x 10)
FACE_POINT_NODES = np.array([[4 + q for q in FACE_EDGES[o]] for o in range(3)])  # (3, 3) the points' P2 nodes


def p2_tet_reference_mass() -> np.ndarray:
    """(10, 10) the P2 mass of a tetrahedron of unit volume."""
    v = p2_values(TET_GAUSS14_BARY, TET_EDGES)
    return np.einsum("q,qi,qj->ij", TET_GAUSS14_W, v, v)


FACE_CHUNK = 4096  # faces per task of the 2D solves


FACE_DOFS = ("auto", "always", "never")


@dataclass
class FaceRows:
    """The faces of one degree k and their 2D quadratic prolongations.

    Attributes
    ----------
    faces : (m,) face indices; weights : (m, k) the affine weights of their virtual points
    tail : (m, k+1, 2k+1) the values of the coarse functions (corners, edges, the face
        point; its column is zero where the face has no DoF) at the face point and the
        spokes. At the corners and edges they are the identity (Lagrange property), which is
        not stored: :meth:`fan_rows` gives the whole fan.
    tri : (m, k, 3, 3) fan triangles; area : (m, k)
    """

    faces: np.ndarray
    weights: np.ndarray
    tail: np.ndarray
    tri: np.ndarray
    area: np.ndarray

    def fan_rows(self, sel=slice(None)) -> np.ndarray:
        """(m, 3k+1, 2k+1) the values of the coarse functions at all fan nodes (corners,
        edges, face point, spokes) of the faces ``sel``."""
        tail = self.tail[sel]
        m, _, c = tail.shape
        head = np.zeros((m, c - 1, c))
        head[:, np.arange(c - 1), np.arange(c - 1)] = 1.0
        return np.concatenate([head, tail], axis=1)

    def subset(self, sel: np.ndarray) -> "FaceRows":
        return FaceRows(*(a[sel] for a in (self.faces, self.weights, self.tail, self.tri, self.area)))


@dataclass
class FaceProlongations:
    """:func:`face_prolongations` of a mesh: the faces' virtual ``points`` (nf, 3),
    ``has_dof`` (nf,) the faces with a DoF at their point, ``rows`` {degree: FaceRows} and
    the ``cell_points`` (nc, 3) (moved where a diagonal's fold needs it,
    :func:`unfolded_points`)."""

    points: np.ndarray
    has_dof: np.ndarray
    rows: dict
    cell_points: np.ndarray


def face_prolongations(mesh, method: str, linear_precision: str = "never", face_dofs: str = "auto") -> FaceProlongations:
    """The 2D quadratic prolongation of every mesh face (in its stored orientation).

    Faces with a DoF at their virtual point (``face_dofs``: auto — the non-planar faces;
    always; never) get the rows of :func:`quadratically_precise`; a non-planar quadrilateral
    then has its virtual point at the midpoint of a diagonal (:func:`unfolded_points`), where the one
    quadratic its 9 values miss vanishes on the fan.

    Returns
    -------
    FaceProlongations
    """
    f = mesh.faces
    points = np.zeros((len(f), 3))
    has_dof = np.zeros(len(f), dtype=bool)
    weights, corners = {}, {}
    for k, (faces, block) in f.groups().items():
        x = corners[k] = np.take(mesh.points, block, axis=0)
        weights[k] = virtual_vertex_weights(x, method)
        has_dof[faces] = False if face_dofs == "never" or k == 3 else True if face_dofs == "always" else non_planar(x)
        points[faces] = np.einsum("mk,mkd->md", weights[k], x)
    cpoints = cell_points(mesh)
    if has_dof.any():
        faces = f.groups()[4][0] if 4 in corners else np.zeros(0, dtype=np.int64)
        bent = np.flatnonzero(has_dof[faces] & non_planar(corners[4])) if len(faces) else faces
        wq, cpoints = unfolded_points(mesh, points, faces[bent], corners[4][bent] if len(bent) else
                                      np.zeros((0, 4, 3)), cpoints)
        if len(bent):
            ok = ~np.isnan(wq[:, 0])
            weights[4] = weights[4].copy()
            weights[4][bent[ok]] = wq[ok]
            points[faces[bent]] = np.einsum("mk,mkd->md", weights[4][bent], corners[4][bent])
    jobs = []
    for k, (faces, block) in f.groups().items():
        x, w, dof = corners[k], weights[k], has_dof[faces]
        c = constrained_polygons(x, linear_precision)
        for flag in (False, True):
            sel = np.flatnonzero(dof == flag)
            jobs += [(k, flag, sel[s:s + FACE_CHUNK], x, w, c) for s in range(0, len(sel), FACE_CHUNK)]

    def solve(job):
        k, flag, sel, x, w, c = job
        fan = quadratic_prolongation(x[sel], w[sel], c[sel], face_point=flag)  # not the fans' K and M
        P = fan.P[:, 2 * k:, :]  # the corners' and edges' rows are the identity (FaceRows)
        if not flag:
            P = np.concatenate([P, np.zeros(P.shape[:2] + (1,))], axis=2)
        return sel, (np.ascontiguousarray(P), fan.tri, fan.area)

    parts = map_chunks(solve, jobs)
    rows = {}
    for k, (faces, _) in f.groups().items():
        mine = [p for j, p in zip(jobs, parts) if j[0] == k]
        order = np.concatenate([sel for sel, _ in mine])
        arrays = [np.empty((len(faces),) + a.shape[1:]) for a in mine[0][1]]
        for a, parts_k in zip(arrays, zip(*[p for _, p in mine])):
            a[order] = np.concatenate(parts_k)
        rows[k] = FaceRows(faces, weights[k], *arrays)
    return FaceProlongations(points, has_dof, rows, cpoints)


def boundary_centroids(mesh) -> np.ndarray:
    """(nf, 3) the edge-length-weighted mean of every face's edge midpoints."""
    f = mesh.faces
    a, b = mesh.points[f.values], mesh.points[f.values[f.next_index]]
    L = np.linalg.norm(b - a, axis=1)
    num = np.stack([np.bincount(f.row_of, L * 0.5 * (a[:, i] + b[:, i]), minlength=len(f)) for i in range(3)], 1)
    return num / np.bincount(f.row_of, L, minlength=len(f))[:, None]


def cell_points(mesh) -> np.ndarray:
    """(nc, 3) the cell points: the least squares of the volumes of the tetrahedra (a, b,
    b_f, c) over the cells' face loops, with each face's boundary centroid b_f, as the
    authors' code does (once per mesh)."""
    def build():
        loops, owner = mesh.cell_face_loops
        cv = mesh.cell_vertices
        nc = mesh.n_cells
        X = mesh.points
        l = loops.row_of
        a, b = loops.values, loops.values[loops.next_index]
        face, cell = mesh.cells.values[l], owner[l]
        ref = np.stack([np.bincount(cv.row_of, X[cv.values, i], minlength=nc) for i in range(3)], 1) / cv.lengths[:, None]
        bc = boundary_centroids(mesh)
        r = ref[cell]
        A_, B_, F_ = X[a] - r, X[b] - r, bc[face] - r
        BF = np.cross(B_, F_)
        alpha = np.einsum("ij,ij->i", A_, BF) / 6.0
        beta = -(np.cross(A_, B_) + BF + np.cross(F_, A_)) / 6.0
        Q = np.zeros((nc, 3, 3))
        rhs = np.zeros((nc, 3))
        np.add.at(Q, cell, beta[:, :, None] * beta[:, None, :])
        np.add.at(rhs, cell, -alpha[:, None] * beta)
        return ref + np.linalg.solve(Q, rhs[..., None])[..., 0]

    return cached(mesh, ("vr2", "cell_points"), build)


def quad_face_weights(mesh, faces, x, c):
    """The virtual-point weights (m, 4) of non-planar quadrilateral faces with a DoF: the
    midpoint of the diagonal whose fold keeps the fan tetrahedra (x_t, x_t+1, p, c) of the
    face's cells (cell points ``c``) positive — the larger least volume; the other diagonal
    folds the face the other way.

    Returns
    -------
    weights (m, 4); score (m,) the least volume over the face's cells (/ the face's size³):
    not positive where both diagonals fold a tetrahedron inside out
    """
    cf = mesh.cells
    pos = np.full(mesh.n_faces, -1, dtype=np.int64)
    pos[faces] = np.arange(len(faces))
    pair = np.flatnonzero(pos[cf.values] >= 0)
    j, cc = pos[cf.values[pair]], c[cf.row_of[pair]]  # (face in the batch, cell point) of every cell-face
    sign = mesh.cell_face_signs[pair]  # the cell's loop runs as the stored face (+1) or reversed
    size = np.linalg.norm(x - x.mean(axis=1, keepdims=True), axis=2).max(axis=1) ** 3
    cands = np.array([[0.5, 0.0, 0.5, 0.0], [0.0, 0.5, 0.0, 0.5]])
    score = []
    for wc in cands:
        p = np.einsum("k,mkd->md", wc, x)[j]
        y = x[j] - cc[:, None]
        # 6 × the signed volumes of the tets (a, b, p, c) along the cell's loop: positive
        vol = np.einsum("mtd,mtd->mt", np.cross(y, np.roll(y, -1, axis=1)), (p - cc)[:, None]) * sign[:, None]
        least = np.full(len(x), np.inf)
        np.minimum.at(least, j, vol.min(axis=1) / size[j])
        score.append(least)
    score = np.stack(score, 1)
    pick = (score[:, 1] > score[:, 0]).astype(np.int64)
    return cands[pick], score[np.arange(len(x)), pick]


def least_tet_volumes(mesh, points, c, cells=None):
    """(n_cells,) the least signed volume of the refined tetrahedra (a, b, p_f, c) of every
    cell (of ``cells``, else of all), over the cell's size³; negative where one is inside out."""
    loops, owner = mesh.cell_face_loops
    cell = owner[loops.row_of]
    keep = slice(None) if cells is None else np.isin(cell, cells)
    cell, h = cell[keep], np.arange(len(loops.values))[keep]
    X = mesh.points
    a, b = loops.values[h], loops.values[loops.next_index[h]]
    face = mesh.cells.values[loops.row_of[h]]
    cc = c[cell]
    vol = np.einsum("md,md->m", np.cross(X[a] - cc, X[b] - cc), points[face] - cc)
    size = np.zeros(mesh.n_cells)
    np.maximum.at(size, cell, np.linalg.norm(X[a] - cc, axis=1))
    least = np.full(mesh.n_cells, np.inf)
    np.minimum.at(least, cell, vol / size[cell] ** 3)
    return least


# the trial moves of a cell point whose tetrahedra fold: 26 directions, 3 steps (× the cell's size)
_MOVES = np.array([(i, j, k) for i in (-1, 0, 1) for j in (-1, 0, 1) for k in (-1, 0, 1) if (i, j, k) != (0, 0, 0)], float)
_MOVES = np.concatenate([_MOVES / np.linalg.norm(_MOVES, axis=1, keepdims=True) * s for s in (0.05, 0.1, 0.2)])
RELOCATION_ROUNDS = 3


def unfolded_points(mesh, points, bent, x, c):
    """The virtual points of the non-planar quadrilaterals with a DoF (faces ``bent``,
    corners ``x``) and the cell points, so that no refined tetrahedron is inside out.

    A diagonal's midpoint keeps the face's fan tetrahedra positive iff the cell point sees
    both corner triangles of that diagonal from inside (:func:`quad_face_weights`). Where
    neither diagonal does for the current cell points (a flat cell against a strongly
    bent face: pyramids on a jittered grid), the cells with a folded tetrahedron move
    their point to the best of a few trial points, in up to three rounds; a face that
    still folds either way keeps its virtual vertex (its quadratics then hold in least
    squares only, :func:`polyfem.elements.quadratic_refinement.quadratically_precise`).

    Returns
    -------
    weights of the faces ``bent`` (m, 4), or None where they keep their virtual vertex;
    the cell points (nc, 3)
    """
    c = c.copy()
    for round_ in range(RELOCATION_ROUNDS + 1):
        w, score = quad_face_weights(mesh, bent, x, c)
        points = points.copy()
        points[bent] = np.einsum("mk,mkd->md", w, x)
        least = least_tet_volumes(mesh, points, c)
        bad = np.flatnonzero(least <= 0)
        if not len(bad) or round_ == RELOCATION_ROUNDS:
            break
        size = np.zeros(mesh.n_cells)
        cv = mesh.cell_vertices
        np.maximum.at(size, cv.row_of, np.linalg.norm(mesh.points[cv.values] - c[cv.row_of], axis=1))
        best, where = least[bad], c[bad]
        for d in _MOVES:
            trial = c.copy()
            trial[bad] = c[bad] + size[bad, None] * d
            got = least_tet_volumes(mesh, points, trial, bad)[bad]
            better = got > best
            best, where = np.where(better, got, best), np.where(better[:, None], trial[bad], where)
        c[bad] = where
    return np.where((score > 0)[:, None], w, np.nan), c


class _Refinement:
    """The refined tetrahedra of all cells and the global ids of their P2 nodes.

    Node spaces (global ids): vertices | edges | face points (those that are DoFs first, in
    face order: the DoFs are the nodes below ``base["fmid"]``, their ids their DoF numbers)
    | face spokes (one per stored face corner) | cell points | cell-vertex segments (one
    per entry of ``mesh.cell_vertices``) | cell-face segments (one per cell-face loop)."""

    def __init__(self, mesh, face_points, has_dof, cpoints):
        loops, owner = mesh.cell_face_loops
        f, cv = mesh.faces, mesh.cell_vertices
        nv, ne, nf, nc = mesh.n_vertices, mesh.n_edges, mesh.n_faces, mesh.n_cells
        nw = int(has_dof.sum())
        self.base = {"edge": nv, "fpoint": nv + ne, "fmid": nv + ne + nw, "spoke": nv + ne + nf,
                     "cpoint": nv + ne + nf + len(f.values)}
        self.fpoint = np.empty(nf, dtype=np.int64)  # the node id of every face's point
        self.fpoint[np.argsort(~has_dof, kind="stable")] = nv + ne + np.arange(nf)
        self.has_dof = has_dof
        self.base["cvseg"] = self.base["cpoint"] + nc
        self.base["cfseg"] = self.base["cvseg"] + len(cv.values)
        l = loops.row_of
        a, b = loops.values, loops.values[loops.next_index]
        face = mesh.cells.values[l]
        cell = owner[l]
        k = loops.lengths[l]
        j = loops.position
        rev = mesh.cell_face_signs[l] < 0
        sa = np.where(rev, k - 1 - j, j)  # stored position of a in its face
        jb = loops.position[loops.next_index]
        sb = np.where(rev, k - 1 - jb, jb)
        keys = cv.row_of.astype(np.int64) * nv + cv.values
        pa = np.searchsorted(keys, cell.astype(np.int64) * nv + a)
        pb = np.searchsorted(keys, cell.astype(np.int64) * nv + b)
        B = self.base
        # P2 nodes of the tetrahedron (a, b, p_f, c): corners, then TET_EDGES
        nodes = np.stack([a, b, self.fpoint[face], B["cpoint"] + cell,
                          B["edge"] + mesh.edge_index(a, b), B["spoke"] + f.offsets[face] + sb,
                          B["spoke"] + f.offsets[face] + sa, B["cvseg"] + pa, B["cvseg"] + pb, B["cfseg"] + l], axis=1)
        # kept for the mesh's lifetime (10 ids per refined tet): int32 where the ids fit
        small = B["cfseg"] + len(loops.values) < 2**31
        self.nodes = nodes.astype(np.int32) if small else nodes
        self.cell = cell.astype(np.int32) if small else cell
        self.face = face.astype(np.int32) if small else face
        self.points, self.face_points, self.cell_points = mesh.points, face_points, cpoints

    def corners(self, tets: np.ndarray) -> np.ndarray:
        """(..., 4, 3) the corners (a, b, face point, cell point) of the refined tets
        ``tets`` (computed, not kept: they would take more than the node ids)."""
        nd = self.nodes[tets]
        return np.stack([self.points[nd[..., 0]], self.points[nd[..., 1]], self.face_points[self.face[tets]],
                         self.cell_points[self.cell[tets]]], axis=-2)


class RefinementContext(NamedTuple):
    """What every cell chunk of a mesh shares: the refinement (node numbering, virtual
    points), the face rows by degree (faces, spoke rows, their coarse columns) and the lookup
    from a (face, degree) pair to its row."""

    ref: object
    face_row: dict
    lookup: object


@dataclass
class CellChunk:
    """One chunk of cells of one signature, as kept per mesh (the prolongation and the tet
    geometry are rebuilt from it when asked: kept, they would be most of the memory).

    Attributes
    ----------
    cells : (m,) cell indices
    tets : (m, T) the cells' refined tetrahedra
    dofs : (m, nb) coarse DoFs (vertices, edges, the face points that are DoFs)
    local : (m, T, 10) the tets' P2 nodes in the cell's local node order
    X : (m, nfine, nb) the fine nodes' rows (the jump minimizer)
    K, M : (m, nb, nb) stiffness and mass blocks, or None on a mesh whose blocks are
        computed when assembled (more than KEEP_BLOCKS_BYTES of them)
    glob : (m, N) global node ids in local order
    """

    cells: np.ndarray
    tets: np.ndarray
    dofs: np.ndarray
    local: np.ndarray
    X: np.ndarray
    K: np.ndarray
    M: np.ndarray
    glob: np.ndarray


@dataclass
class ExpandedChunk:
    """A :class:`CellChunk` with its prolongation P (m, N, nb) and the geometry of its tets:
    corners x (m, T, 4, 3), barycentric gradients G (m, T, 3, 4), volumes vol (m, T)."""

    chunk: CellChunk
    P: np.ndarray
    x: np.ndarray
    G: np.ndarray
    vol: np.ndarray


CELL_CHUNK_ENTRIES = 1_000_000  # entries of one chunk's (m, N, N) arrays


def _cell_groups(mesh, ref: _Refinement):
    """Cells batched by (vertices, refined tets, faces, edges): (cells, their tets (m, T))."""
    cv = mesh.cell_vertices
    ntet = np.bincount(ref.cell, minlength=mesh.n_cells)
    pairs = unique(ref.cell.astype(np.int64) * (mesh.n_edges + 1) + (ref.nodes[:, 4] - ref.base["edge"]))
    ce = np.bincount(pairs // (mesh.n_edges + 1), minlength=mesh.n_cells)  # edges per cell
    cf = mesh.cells
    nwf = np.bincount(cf.row_of, ref.has_dof[cf.values].astype(float), minlength=mesh.n_cells).round().astype(np.int64)  # faces with a DoF
    sig = np.stack([cv.lengths, ntet, cf.lengths, ce, nwf], 1)
    usig, ginv = np.unique(sig, axis=0, return_inverse=True)
    ginv = ginv.ravel()
    tet_start = np.concatenate([[0], np.cumsum(ntet)])  # the tets are cell-major (one per loop half-edge)
    for g, (kc, T, nfc, nec, nw) in enumerate(usig):
        group = np.flatnonzero(ginv == g)
        N = 2 * kc + 2 * nfc + T + nec + 1
        # chunks of cells: the (m, N, N) work arrays of a chunk stay in cache
        step = max(1, CELL_CHUNK_ENTRIES // (N * N))
        for s0 in range(0, len(group), step):
            cells = group[s0:s0 + step]
            tets = tet_start[cells][:, None] + np.arange(T)
            yield cells, tets, int(kc), int(T), int(nfc), int(nec), int(nw)


@register
class QuadraticVirtualRefinementPolyhedron(Element):
    """Quadratic virtual refinement of polyhedral cells (``vr`` with ``order: 2``): vertex
    and edge-midpoint DoFs; all operators."""

    name = "vr"
    kinds = ("volume",)
    selects = {"order": 2}
    parameters = {
        "virtual_vertex": virtual_vertex_param(("area", "centroid", "trace")),
        "order": Param(int, 2, "polynomial order: 1 (linear) | 2 (quadratic)", choices=(2,)),
        "linear_precision": Param(str, "never", "hard partition-of-unity and linear-precision constraints on the "
                                  "faces without a DoF: never (the authors' default) | auto (non-planar faces) | always",
                                  choices=LINEAR_PRECISION),
        "face_dofs": Param(str, "auto", "a DoF at the virtual point of a face, whose spokes then reproduce the "
                           "quadratics: auto (non-planar faces; planar ones keep the authors' space) | always | never",
                           choices=FACE_DOFS),
    }
    lumped_loads = False
    degree = 2
    paper = ("Bunge, Herholz, Sorkine-Hornung, Botsch & Kazhdan 2022, Variational quadratic shape functions "
             "for polygons and polyhedra (Sec. 5)")

    def dof_layout(self, mesh) -> DofLayout:
        """The vertices, the edge midpoints (``mesh.edges`` order), then the points of the
        faces with a DoF (in face order; ``entity_dim`` 2, ``entity`` the face)."""
        fp = self._faces(mesh)
        points, has_dof = fp.points, fp.has_dof
        base = DofLayout.vertices_and_edges(mesh)
        faces = np.flatnonzero(has_dof)
        if not len(faces):
            return base
        nv, ne, n = mesh.n_vertices, mesh.n_edges, base.n_dofs + len(faces)
        e = mesh.edges
        fr, fc, fv = [], [], []
        f = mesh.faces
        dof_of = np.full(mesh.n_faces, -1, dtype=np.int64)
        dof_of[faces] = base.n_dofs + np.arange(len(faces))
        for k, r in fp.rows.items():
            fs, w = r.faces, r.weights
            sel = np.flatnonzero(has_dof[fs])
            fr.append(np.repeat(dof_of[fs[sel]], k))
            fc.append(f.values[f.offsets[fs[sel]][:, None] + np.arange(k)].ravel())
            fv.append(w[sel].ravel())
        r = np.concatenate([np.arange(nv), np.repeat(nv + np.arange(ne), 2)] + fr)
        c = np.concatenate([np.arange(nv), e.ravel()] + fc)
        v = np.concatenate([np.ones(nv), np.full(2 * ne, 0.5)] + fv)
        interp = sp.csr_matrix((v, (r, c)), shape=(n, nv))
        interp.eliminate_zeros()
        return DofLayout(n, np.concatenate([base.positions, points[faces]]),
                         np.concatenate([base.entity_dim, np.full(len(faces), 2, dtype=np.int64)]),
                         np.concatenate([base.entity, faces]), interpolation=interp)

    def pressure_pair(self):
        """vr order 2 – vr order 1 on the same virtual points (:mod:`polyfem.mixed`)."""
        return self.linear_pair()

    def linear_pair(self):
        return "vr", {"order": 1, "virtual_vertex": self.params["virtual_vertex"]}

    def _faces(self, mesh):
        return self._memo(mesh, "faces", lambda mesh: face_prolongations(mesh, self.params["virtual_vertex"],
                                                                         self.params["linear_precision"],
                                                                         self.params["face_dofs"]))

    def _context(self, mesh) -> RefinementContext:
        """The :class:`RefinementContext` of the mesh, once per mesh."""
        return self._memo(mesh, "context", self._build_context)

    def _build_context(self, mesh):
        fp = self._faces(mesh)
        has_dof = fp.has_dof
        ref = _Refinement(mesh, fp.points, has_dof, fp.cell_points)
        f = mesh.faces
        nv = mesh.n_vertices
        # face-level rows: the face point and spokes of every face in terms of its corners,
        # edges and point (−1 where the point is not a DoF: its column is zero)
        face_row = {}  # degree -> (faces, P rows of the face nodes (m, k+1, 2k+1), coarse global ids (m, 2k+1))
        for k, r in fp.rows.items():
            faces = r.faces
            block = f.values[f.offsets[faces][:, None] + np.arange(k)]
            edges = mesh.face_edges[f.offsets[faces][:, None] + np.arange(k)]
            point = np.where(has_dof[faces], ref.fpoint[faces], -1)
            face_row[k] = (faces, r.tail, np.concatenate([block, nv + edges, point[:, None]], axis=1))
        return RefinementContext(ref, face_row, _face_row_lookup(face_row, ref, f))

    def _compact(self, mesh) -> list[CellChunk]:
        """The chunks of cells (kept per mesh, :class:`CellChunk`). The prolongation and the
        tet geometry are rebuilt from them when asked (:meth:`_cells`)."""
        return self._memo(mesh, "cells", self._build)

    def _cells(self, mesh):
        """Per chunk an :class:`ExpandedChunk`. Kept per mesh when they take at most
        EXPANDED_CACHE_BYTES (a run's errors, outputs and probes then do not rebuild them),
        else rebuilt chunk by chunk on every call."""
        chunks = self._compact(mesh)
        size = sum(np.prod(c.glob.shape) * (c.X.shape[2] + 1) + np.prod(c.tets.shape) * 25 for c in chunks) * 8
        if size <= EXPANDED_CACHE_BYTES:
            return self._memo(mesh, "expanded", lambda mesh: list(self._expand(mesh, chunks)))
        return self._expand(mesh, chunks)

    def _expand(self, mesh, chunks):
        ctx = self._context(mesh)
        for c in chunks:
            c = load_fields(c)
            x, G, vol = _tet_geometry(ctx.ref, c.tets)
            yield ExpandedChunk(c, _prolongation(ctx, c.glob, c.X), x, G, vol)

    def _build(self, mesh):
        ctx = self._context(mesh)
        groups = list(_cell_groups(mesh, ctx.ref))
        # the stiffness and mass blocks of a large mesh would take more than its assembled
        # matrices: they are computed again, chunk by chunk, when assembled (BlockStream)
        nbytes = sum(len(cells) * (kc + nec + nw) ** 2 * 8 for cells, _, kc, _, _, nec, nw in groups)
        keep = nbytes <= KEEP_BLOCKS_BYTES
        # the kept arrays: X (m, 1 + kc + nfc, nb), glob (m, N), tets and local (m, T, 11) int32
        kept = sum(len(cells) * ((1 + kc + nfc) * (kc + nec + nw) + 2 * kc + 2 * nfc + T + nec + 1 + 5.5 * T) * 8
                   for cells, _, kc, T, nfc, nec, nw in groups)
        if keep or kept <= SPILL_CHUNKS_BYTES or not spilling():
            chunks = map_chunks(lambda job: _cell_chunk(ctx, keep, *job), groups)
        else:
            chunks = _spilled(imap_chunks(lambda job: _cell_chunk(ctx, keep, *job), groups))
        # the threads' freed work arrays stay in their malloc arenas otherwise
        release_free_memory()
        return chunks

    def _streamed(self, mesh, which: str):
        """A :class:`BlockStream` of the stiffness ("K") or mass ("M") blocks of a mesh whose
        chunks keep none, else None."""
        chunks = self._compact(mesh)
        if all(c.K is not None for c in chunks):
            return None
        ctx = self._context(mesh)

        def batches():
            blocks = imap_chunks(lambda c: _chunk_blocks(ctx, load_fields(c), which), chunks)
            return (BlockBatch(c.dofs, c.cells, b) for c, b in zip(chunks, blocks))

        return BlockStream([c.dofs for c in chunks], batches)

    def stiffness_batches(self, mesh):
        return self._streamed(mesh, "K") or super().stiffness_batches(mesh)

    def mass_batches(self, mesh):
        return self._streamed(mesh, "M") or super().mass_batches(mesh)

    def _rule(self, mesh, bary, weights, with_values):
        out = []
        for e in self._cells(mesh):
            cells, dofs, local, Pc, x, G, vol = e.chunk.cells, e.chunk.dofs, e.chunk.local, e.P, e.x, e.G, e.vol
            m, T = vol.shape
            r, nb = len(bary), Pc.shape[2]
            Pt = np.take_along_axis(Pc[:, None, :, :], local[:, :, :, None], axis=2)  # (m, T, 10, nb)
            if not with_values:
                g = p2_gradients(bary, G.reshape(m * T, 3, 4), TET_EDGES).reshape(m, T, r * 3, 10)
                grad = np.matmul(g, Pt).reshape(m, T * r, 3, nb)
            w = (vol[:, :, None] * weights[None, None, :]).reshape(m, T * r)
            pts = np.einsum("qc,mtcd->mtqd", bary, x).reshape(m, T * r, 3)
            if with_values:
                # no gradients at the 14 value points: (m, 14 T, 3, nb) would be the largest
                # array of a study; the H1 error uses the gradient rule instead
                vals = np.matmul(p2_values(bary, TET_EDGES)[None, None], Pt).reshape(m, T * r, nb)
                out.append(ValueBatch(dofs, cells, values=vals, weights=w, points=pts))
            else:
                out.append(GradientBatch(dofs, cells, grad=grad, weights=w, points=pts))
        return out

    def field_gradients(self, mesh, U, keep=None):
        """At the degree-2 points of the refined tets, from the fine-node values P u of
        every cell (never the per-DoF gradients, which would be (m, 4 T, 3, nb)); ``keep``:
        the cells counted (as in :meth:`Element.field_gradients`)."""
        C2 = p2_gradient_coefficients(TET_DEGREE2_BARY, TET_EDGES).transpose(1, 0, 2).reshape(10, 16)
        for e in self._cells(mesh):
            cells, dofs, local, Pc, x, G, vol = e.chunk.cells, e.chunk.dofs, e.chunk.local, e.P, e.x, e.G, e.vol
            m, T = vol.shape
            uf = np.matmul(Pc, U[dofs])  # (m, N, c)
            ut = uf[np.arange(m)[:, None, None], local]  # (m, T, 10, c)
            c = ut.shape[3]
            # Σ_j C[q, j, b] u_j per tet, then the barycentric gradients: two small products
            wq = (np.swapaxes(ut, 2, 3).reshape(-1, 10) @ C2).reshape(m, T, c, 4, 4)
            g = np.matmul(wq, np.swapaxes(G, 2, 3)[:, :, None])  # (m, T, c, 4, 3)
            g = np.moveaxis(g, 2, 4).reshape(m, 4 * T, 3, c)
            w = np.repeat(vol / 4.0, 4, axis=1)
            if keep is not None:
                w = w * keep[cells][:, None]
            pts = np.einsum("qb,mtbd->mtqd", TET_DEGREE2_BARY, x).reshape(m, 4 * T, 3)
            yield w, pts, g

    def local_gradients(self, mesh):
        return self._rule(mesh, TET_DEGREE2_BARY, np.full(4, 0.25), with_values=False)

    def local_values(self, mesh):
        return self._rule(mesh, TET_GAUSS14_BARY, TET_GAUSS14_W, with_values=True)

    def local_stiffness(self, mesh):
        return self._blocks(mesh, "K")

    def local_mass(self, mesh):
        return self._blocks(mesh, "M")

    def _blocks(self, mesh, which: str) -> list[BlockBatch]:
        """The kept stiffness ("K") or mass ("M") blocks, else computed chunk by chunk."""
        ctx = self._context(mesh)
        return [BlockBatch(c.dofs, c.cells, kept if (kept := getattr(c, which)) is not None else
                           _chunk_blocks(ctx, load_fields(c), which)) for c in self._compact(mesh)]

    def local_lumped_mass(self, mesh):
        """The HRZ diagonal of every cell's mass (row sums of a quadratic mass are not a
        usable lumping)."""
        return [DiagonalBatch(b.dofs, b.cells, hrz_diagonal(b.blocks)) for b in self.mass_batches(mesh)]

    def plot_simplex_cells(self, mesh):
        # from the cached chunks: the tets per cell, without rebuilding the prolongation
        return np.concatenate([np.repeat(c.cells, c.tets.shape[1]) for c in self._compact(mesh)])

    def plot_simplices(self, mesh):
        """The refined tetrahedra (P2 on each): the DoFs, then the face, spoke, cell and
        segment nodes as extra points (a face's nodes once, though two cells have them)."""
        n = self.layout(mesh).n_dofs
        i, j = np.array(TET_EDGES).T
        ids, pos, tets, rows = [], [], [], []
        for e in self._cells(mesh):
            dofs, local, Pc, x, vol, glob = e.chunk.dofs, e.chunk.local, e.P, e.x, e.vol, e.chunk.glob
            m, T = vol.shape
            nb = dofs.shape[1]
            # positions of the tets' P2 nodes: corners, then the midpoints of TET_EDGES
            p10 = np.concatenate([x, 0.5 * (x[:, :, i] + x[:, :, j])], axis=2)  # (m, T, 10, 3)
            g10 = np.take_along_axis(glob, local.reshape(m, -1), axis=1)
            ids.append(g10.ravel())
            pos.append(p10.reshape(-1, 3))
            tets.append(g10.reshape(-1, 10))
            rows.append((glob[:, nb:].ravel(), np.repeat(dofs, glob.shape[1] - nb, axis=0), Pc[:, nb:, :].reshape(-1, nb)))
        ids = np.concatenate(ids)
        uniq, first = np.unique(ids, return_index=True)
        points = np.concatenate(pos)[first]  # every node once, in id order (the DoFs first)
        plot_of = np.full(int(uniq.max()) + 1, -1, dtype=np.int64)
        plot_of[uniq] = np.arange(len(uniq))
        # one interpolation row per fine node: a face node's rows are equal in its two cells
        taken = np.zeros(len(plot_of), dtype=bool)
        r, c, v = [np.arange(n)], [np.arange(n)], [np.ones(n)]
        for fine, cols, vals in rows:
            cand = np.flatnonzero(~taken[fine])
            keep = cand[_first_occurrence(fine[cand])]
            taken[fine[keep]] = True
            r.append(np.repeat(plot_of[fine[keep]], cols.shape[1]))
            c.append(cols[keep].ravel())
            v.append(vals[keep].ravel())
        I = sp.csr_matrix((np.concatenate(v), (np.concatenate(r), np.concatenate(c))), shape=(len(uniq), n))
        return points, "tetra10", plot_of[np.concatenate(tets)], I

    def local_facets(self, mesh):
        """Neumann data on the boundary faces with their 2D quadratic bases (the exact trace)."""
        fp = self._faces(mesh)
        ref = self._context(mesh).ref
        f = mesh.faces
        loops = mesh.boundary_face_loops
        bf = mesh.boundary_faces
        outward = np.zeros(len(f))
        # +1 where the stored face runs as the outward boundary loop (a reversed row starts at
        # its last corner)
        outward[bf] = np.where(loops.values[loops.offsets[:-1]] == f.values[f.offsets[bf]], 1.0, -1.0)
        onb = np.zeros(len(f), dtype=bool)
        onb[bf] = True
        out = []
        vals6 = p2_values(TRI_GAUSS6_BARY, TRI_EDGES)
        for (k, with_dof), r in _split_by_dof(fp):
            faces, tri, area = r.faces, r.tri, r.area
            sel = np.flatnonzero(onb[faces])
            if not len(sel):
                continue
            P = r.fan_rows(sel)
            fs = faces[sel]
            m = len(sel)
            C = 2 * k + with_dof
            block = f.values[f.offsets[fs][:, None] + np.arange(k)]
            edges = mesh.face_edges[f.offsets[fs][:, None] + np.arange(k)]
            dofs = np.concatenate([block, mesh.n_vertices + edges] + [ref.fpoint[fs][:, None]] * with_dof, axis=1)
            Pt = P[:, fan_nodes(k).ravel(), :C].reshape(m, k, 6, C)
            vals = np.matmul(vals6[None, None], Pt).reshape(m, k * len(TRI_GAUSS6_W), C)
            t = tri[sel]
            nrm = np.cross(t[:, :, 1] - t[:, :, 0], t[:, :, 2] - t[:, :, 0])
            nrm = nrm / np.linalg.norm(nrm, axis=2, keepdims=True) * outward[fs][:, None, None]
            pts = np.einsum("qc,mtcd->mtqd", TRI_GAUSS6_BARY, t).reshape(m, -1, 3)
            w = (area[sel][:, :, None] * TRI_GAUSS6_W[None, None, :]).reshape(m, -1)
            out.append(FacetBatch(dofs, fs, values=vals, weights=w, points=pts,
                                  normals=np.repeat(nrm, len(TRI_GAUSS6_W), axis=1)))
        return out


def _split_by_dof(fp: FaceProlongations):
    """The face groups of :func:`face_prolongations` split into the faces without and with a
    DoF: ((k, 0 | 1), FaceRows) pairs."""
    for k, r in fp.rows.items():
        for flag in (0, 1):
            sel = np.flatnonzero(fp.has_dof[r.faces] == bool(flag))
            if len(sel):
                yield (k, flag), r.subset(sel)


# the expanded chunks (prolongations, tet geometry) of a mesh are kept up to this size
EXPANDED_CACHE_BYTES = 256 * 2**20
# the stiffness and mass blocks of a mesh are kept up to this size (each)
KEEP_BLOCKS_BYTES = 256 * 2**20
# the cell chunks of a mesh whose blocks are not kept are written to a temporary file
# (polyfem.spill) when they take more than this: the assembly, errors and outputs read them
# one chunk at a time, so they are never all in memory
SPILL_CHUNKS_BYTES = 512 * 2**20
# the arrays of a chunk that go to the file (cells and dofs stay: the matrix pattern reads them)
SPILLED_FIELDS = ("tets", "local", "X", "glob")
TET_MASS = p2_tet_reference_mass()
TET_STIFFNESS = p2_stiffness_tensor(TET_DEGREE2_BARY, np.full(4, 0.25), TET_EDGES)


def _cell_chunk(ctx, keep_blocks, cells, tets, kc, T, nfc, nec, nw):
    """The prolongation and (``keep_blocks``) the cell blocks of one chunk of cells of one
    signature (see :meth:`QuadraticVirtualRefinementPolyhedron._build`); ``nw`` faces of
    each cell have a DoF at their point."""
    ref, face_row, lookup = ctx
    m = len(cells)
    nodes = ref.nodes[tets]  # (m, T, 10) global node ids
    nb = kc + nec + nw
    nmid = nfc - nw + T
    nfine = 1 + kc + nfc
    N = nb + nmid + nfine
    # local numbering: base (vertices; edges and the face points that are DoFs), middle
    # (the other face points, spokes), fine
    # the category of a node id: how many category starts it has passed (the starts increase)
    starts = np.array([ref.base[k] for k in ("edge", "fmid", "spoke", "cpoint", "cvseg", "cfseg")])
    cat = np.searchsorted(starts, nodes, side="right")
    key = cat.astype(np.int64) << 40 | nodes.astype(np.int64)
    flat = key.reshape(m, -1)
    srt = np.sort(flat, axis=1)
    uniq_mask = np.ones_like(srt, dtype=bool)
    uniq_mask[:, 1:] = srt[:, 1:] != srt[:, :-1]
    if not np.all(uniq_mask.sum(axis=1) == N):
        bad = int(cells[np.flatnonzero(uniq_mask.sum(axis=1) != N)[0]])
        raise ElementError(f"element 'vr' order 2: cell {bad} is not a closed polyhedron of genus 0 "
                           "(its vertices, edges and faces do not satisfy Euler's formula)")
    ulist = srt[uniq_mask].reshape(m, N)  # every cell has N distinct nodes, sorted by category
    local = _rowwise_searchsorted(ulist, flat).reshape(m, T, 10)
    glob = ulist & ((1 << 40) - 1)  # (m, N) global ids in local order
    dofs = glob[:, :nb].copy()  # vertices, edges (nv + edge id), face points (their DoF numbers)
    x, G, vol = _tet_geometry(ref, tets)
    S = np.matmul(np.swapaxes(G, 2, 3), G)  # (m, T, 4, 4)
    # every tet's 10 P2 nodes in terms of the reduced nodes (its face's corners and
    # edges, whose face rows give the face point and spokes, and its 4 fine nodes):
    # the energies are reduced tet by tet, never as (m, N, N) arrays
    Q, cols, k = _tet_maps(nodes, local, glob, nb, nmid, face_row, lookup)
    C = nb + nfine
    Kt = _tet_stiffness(S, vol)
    if keep_blocks:
        Kr, Mr = _reduced([Kt, vol[:, :, None, None] * TET_MASS], Q, cols, k, C)
    else:
        Kr, = _reduced([Kt], Q, cols, k, C)
    del Kt
    JP = _jump_rows(nodes, S, vol, Q, cols, C)
    Er = np.matmul(np.swapaxes(JP, 1, 2), JP)
    X = least_jump_rows(Er, Kr, nb)
    # the cell blocks Pᵀ K P = [I; X]ᵀ K_r [I; X], the same for M
    K = M = None
    if keep_blocks:
        IX = _identity_over(X)
        K, M = restricted(IX, Kr, nb), restricted(IX, Mr, nb)
    return CellChunk(cells, tets.astype(np.int32), dofs, local.astype(np.int32), X, K, M, glob)


def _spilled(chunks) -> list[CellChunk]:
    """The chunks with their SPILLED_FIELDS in a temporary file, written as they come (read
    back by :func:`polyfem.spill.load_fields`); those that cannot be written (no room on
    the disk) stay in memory."""
    out, file = [], None
    try:
        file = SpillFile()
    except OSError:
        pass
    for c in chunks:
        if file is not None:
            try:
                c = spill_fields(c, file, SPILLED_FIELDS)
            except OSError:
                file = None
        out.append(c)
    return out


def _tet_stiffness(S, vol):
    """(m, T, 10, 10) the Dirichlet energy of the P2 tets, in their local nodes, from the
    Gram matrices S (m, T, 4, 4) of their barycentric gradients."""
    m, T = vol.shape
    return (S.reshape(m * T, 16) @ TET_STIFFNESS).reshape(m, T, 10, 10) * vol[:, :, None, None]


def _identity_over(X):
    """[I; X] (m, nb + nfine, nb): the reduced nodes' values of the coarse functions."""
    m, _, nb = X.shape
    return np.concatenate([np.broadcast_to(np.eye(nb), (m, nb, nb)), X], axis=1)


def _chunk_blocks(ctx, c: CellChunk, which: str) -> np.ndarray:
    """The stiffness (``which`` "K") or mass ("M") blocks (m, nb, nb) of a kept chunk,
    recomputed from its node maps and fine rows X (the least-jump solve is not repeated)."""
    ref, face_row, lookup = ctx
    m, nb = c.dofs.shape
    nfine = c.X.shape[1]
    nodes = ref.nodes[c.tets]
    local = c.local.astype(np.int64)
    Q, cols, k = _tet_maps(nodes, local, c.glob, nb, c.glob.shape[1] - nb - nfine, face_row, lookup)
    _, G, vol = _tet_geometry(ref, c.tets)
    if which == "K":
        tet = _tet_stiffness(np.matmul(np.swapaxes(G, 2, 3), G), vol)
    else:
        tet = vol[:, :, None, None] * TET_MASS
    R, = _reduced([tet], Q, cols, k, nb + nfine)
    return restricted(_identity_over(c.X), R, nb)


def _tet_geometry(ref, tets):
    """Corners (m, T, 4, 3), barycentric gradients (m, T, 3, 4) and volumes (m, T) of the
    refined tets ``tets`` (m, T)."""
    m, T = tets.shape
    x = ref.corners(tets)
    G, vol = tet_gradients(x.reshape(m * T, 4, 3))
    return x, G.reshape(m, T, 3, 4), vol.reshape(m, T)


def _prolongation(ctx, glob, X):
    """(m, N, nb) the values of a chunk's coarse basis functions at all its local nodes:
    identity, the face rows of the middle nodes, the fine rows X (m, nfine, nb)."""
    _, face_row, lookup = ctx
    m, N = glob.shape
    nfine, nb = X.shape[1:]
    Pm = _middle_rows(glob, nb, N - nb - nfine, face_row, lookup)
    return np.concatenate([np.broadcast_to(np.eye(nb), (m, nb, nb)), Pm, X], axis=1)


def _jump_rows(nodes, S, vol, Q, cols, C):
    """(m, R, C) the normal-derivative jumps across the interior triangles that contain
    the cell point, in the reduced nodes, one row per quadrature point, scaled by
    √weight: the jump energy is Jᵀ J. The triangles are the tets' faces opposite
    corners 0, 1, 2, each shared by two tets of the cell; the jump of P2 functions is
    linear on a triangle, so the midpoints of its edges (weights area / 3) integrate its
    square exactly.

    ``S`` (m, T, 4, 4) is the Gram matrix of each tet's barycentric gradients: with the
    outward normal n = −∇λ_o / |∇λ_o| of the face opposite corner o, ∂φ_j/∂n =
    −Σ_c C_jc S_co / √S_oo, and the face's area is 3 |T| √S_oo."""
    m, T = nodes.shape[:2]
    # d[o, cell, tet, point, node]: the normal derivatives on face o of every tet, then
    # in the tet's reduced nodes
    g = np.sqrt(S[:, :, (0, 1, 2), (0, 1, 2)])  # (m, T, 3)
    d = np.stack([(S[:, :, :, o].reshape(m * T, 4) @ FACE_POINT_COEFFS[o]).reshape(m, T, 3, 10)
                  for o in (0, 1, 2)]) * (-1.0 / np.moveaxis(g, 2, 0))[..., None, None]
    dq = np.matmul(d, Q[None])  # (3, m, T, 3, W)
    # the points of a face sorted by the global id of their P2 node, so that the two tets
    # of a triangle list them in the same order; two edges name a triangle
    pk = np.moveaxis(nodes[:, :, FACE_POINT_NODES], 2, 0)  # (3, m, T, 3)
    po = np.argsort(pk, axis=3)
    pk = np.take_along_axis(pk, po, axis=3).astype(np.int64)
    keys = np.moveaxis(pk[..., 0] << 32 | pk[..., 1], 0, 1).reshape(m, 3 * T)  # row o T + t
    order = np.argsort(keys, axis=1, kind="stable")
    A, B = order[:, 0::2], order[:, 1::2]  # (m, ntri): the rows o T + t of the two tets
    ntri = A.shape[1]
    R = 3 * ntri
    cell = np.arange(m)[:, None]
    rows = (cell[:, :, None] * R + 3 * np.arange(ntri)[None, :, None] + np.arange(3)) * (C + 1)  # (m, ntri, 3)
    w = np.sqrt(vol[cell, A % T] * g[cell, A % T, A // T])[..., None, None]  # √(area / 3)
    # the jump is the sum of the two tets' derivatives; within one side every (row,
    # column) is written once, so each side is an assignment (no accumulating scatter),
    # with the padding columns sent to a dummy column C
    cpad = np.where(cols < 0, C, cols)
    J = np.zeros((2, m * R * (C + 1)))
    for s, side in enumerate((A, B)):
        o, t = np.divmod(side, T)
        pts = po[o, cell, t]  # (m, ntri, 3)
        J[s, rows[..., None] + cpad[cell, t][:, :, None, :]] = \
            dq[o[..., None], cell[:, :, None], t[..., None], pts] * w  # (m, ntri, 3, W)
    return (J[0] + J[1]).reshape(m, R, C + 1)[:, :, :C]


def _first_occurrence(values: np.ndarray) -> np.ndarray:
    """Boolean mask of the first occurrence of every value."""
    mask = np.zeros(len(values), dtype=bool)
    mask[np.unique(values, return_index=True)[1]] = True
    return mask


def _rowwise_searchsorted(sorted_rows: np.ndarray, values: np.ndarray) -> np.ndarray:
    """np.searchsorted per row of (m, N) sorted rows for (m, n) values, by offsetting rows."""
    m, N = sorted_rows.shape
    span = (sorted_rows.max() + 1) if sorted_rows.size else 1
    off = (np.arange(m, dtype=np.int64) * span)[:, None]
    return np.searchsorted((sorted_rows + off).ravel(), (values + off).ravel()).reshape(values.shape) - \
        (np.arange(m) * N)[:, None]


def _tet_maps(nodes, local, glob, nb, nmid, face_row, lookup):
    """Every tet's P2 nodes in terms of its reduced nodes.

    The reduced nodes of a cell are its base nodes (vertices, edges, face points with a
    DoF) and its fine nodes (cell point, segments): local index ``i`` for base, ``i − nmid``
    for fine. A tet (a, b, p_f, c) has the base nodes a, b, ab, the face point p_f and the
    spokes at a and b (rows of face f's 2D solve, on f's corners, edges and point) and 4
    fine nodes.

    Returns
    -------
    Q : (m, T, 10, W) the tet's node values from W = 2 k_max + 5 reduced values: face f's
        corners, edges and point (padded to the cell group's largest face), then c, ac, bc,
        p_f c
    cols : (m, T, W) the reduced index of every column (−1 on the padding and on the point
        of a face without a DoF, whose columns are zero)
    k : (m, T) the degree of every tet's face
    """
    degree, flat = lookup
    m, T = nodes.shape[:2]
    k = degree[nodes[:, :, 2]]  # the degree of every tet's face
    kmax = int(k.max())
    F = 2 * kmax + 1
    W = F + 4
    Q = np.zeros((m, T, 10, W))
    coarse_ids = np.full((m, T, F), -1, dtype=np.int64)
    for kk in np.unique(k):
        _, rowsP, coarse = face_row[int(kk)]
        ci, ti = np.nonzero(k == kk)
        cols_k = np.r_[0:2 * kk, F - 1]  # the face's corners and edges, its point in the last face column
        for node in (2, 5, 6):  # face point, spoke at b, spoke at a
            fi, ri = np.divmod(flat[nodes[ci, ti, node]], kk + 1)
            Q[ci[:, None], ti[:, None], node, cols_k] = rowsP[fi, ri]
        coarse_ids[ci[:, None], ti[:, None], cols_k] = coarse[flat[nodes[ci, ti, 2]] // (kk + 1)]
    ci, ti = np.indices((m, T))
    for node in (0, 1, 4):  # a, b, ab: their place among the face's corners and edges
        Q[ci, ti, node, np.argmax(coarse_ids == nodes[:, :, node, None], axis=2)] = 1.0
    cols = np.zeros((m, T, W), dtype=np.int64)
    for j, node in enumerate((3, 7, 8, 9)):
        Q[:, :, node, F + j] = 1.0
        cols[:, :, F + j] = local[:, :, node] - nmid
    found = _rowwise_searchsorted(glob[:, :nb], np.maximum(coarse_ids, 0).reshape(m, -1)).reshape(m, T, F)
    cols[:, :, :F] = np.where(coarse_ids >= 0, found, -1)
    return Q, cols, k


def _reduced(blocks: list[np.ndarray], Q: np.ndarray, cols: np.ndarray, k: np.ndarray, C: int) -> list[np.ndarray]:
    """Σ over the tets of Qᵀ B Q for each list entry's (m, T, 10, 10) tet blocks B, at the
    reduced nodes: (m, C, C) each. Tets are taken by face degree (k (m, T)), so that the
    columns padded to the largest face of the group cost nothing. Only the upper triangle
    of every tet's block is summed (half its diagonal), into A with Σ = A + Aᵀ."""
    m = Q.shape[0]
    F = Q.shape[3] - 4
    degrees = np.unique(k)
    idx, vals = [], [[] for _ in blocks]
    for kk in degrees:
        keep = np.r_[0:2 * kk, F - 1:F + 4]  # the face's corners, edges and point, the fine nodes
        if len(degrees) == 1:  # every tet of the chunk: views, no gathers
            ci = np.repeat(np.arange(m), Q.shape[1])
            q, c = Q.reshape(-1, 10, Q.shape[3]), cols.reshape(-1, cols.shape[2])
            if 2 * kk + 1 != F:
                q, c = q[:, :, keep], c[:, keep]
            bs = [b.reshape(-1, 10, 10) for b in blocks]
        else:
            ci, ti = np.nonzero(k == kk)
            q, c = Q[ci, ti][:, :, keep], cols[ci, ti][:, keep]
            bs = [b[ci, ti] for b in blocks]
        iu, ju = np.triu_indices(q.shape[2])
        c = np.maximum(c, 0)  # the padding's values are zero: any column will do
        idx.append(((ci * C)[:, None] + c[:, iu]) * C + c[:, ju])
        half = np.where(iu == ju, 0.5, 1.0)
        qt = np.swapaxes(q, 1, 2)
        for v, b in zip(vals, bs):
            v.append(np.matmul(qt, np.matmul(b, q))[:, iu, ju] * half)
    idx = idx[0].ravel() if len(idx) == 1 else np.concatenate([i.ravel() for i in idx])
    out = []
    for v in vals:
        A = np.bincount(idx, v[0].ravel() if len(v) == 1 else np.concatenate([x.ravel() for x in v]),
                        minlength=m * C * C).reshape(m, C, C)
        out.append(A + np.swapaxes(A, 1, 2))
    return out


def _face_row_lookup(face_row, ref, f):
    """For every face-level fine node id (face points, spokes): its face degree and its flat
    index (face within the degree's arrays, fine row), built once per mesh."""
    n = ref.base["cpoint"]
    degree = np.zeros(n, dtype=np.int64)
    flat = np.full(n, -1, dtype=np.int64)
    for k, (faces, _, _) in face_row.items():
        fine_ids = np.concatenate([ref.fpoint[faces][:, None],
                                   ref.base["spoke"] + f.offsets[faces][:, None] + np.arange(k)], axis=1)  # (F, k+1)
        degree[fine_ids.ravel()] = k
        flat[fine_ids.ravel()] = np.arange(fine_ids.size)
    return degree, flat


def _middle_rows(glob, nb, nmid, face_row, lookup):
    """(m, nmid, nb): the face points and spokes of every cell (local middle nodes) in terms
    of the cell's vertices and edges (local base nodes), from the faces' 2D solves."""
    degree, flat = lookup
    m = len(glob)
    Pm = np.zeros((m, nmid, nb + 1))  # a last, dummy column for the point of a face without a DoF
    base_ids = glob[:, :nb]  # global ids: vertices, nv + edge, face points with a DoF (ascending)
    mid_ids = glob[:, nb:nb + nmid]
    deg = degree[mid_ids]
    for k in np.unique(deg):
        _, rowsP, coarse = face_row[int(k)]
        ci, mi = np.nonzero(deg == k)
        fi, ri = np.divmod(flat[mid_ids[ci, mi]], k + 1)  # face within the degree, fine row
        # the face's coarse nodes (vertices, nv + edges, its point) are node ids of the fine space too
        cf = coarse[fi]
        cols = np.where(cf >= 0, _rowwise_searchsorted(base_ids[ci], np.maximum(cf, 0)), nb)
        Pm[ci[:, None], mi[:, None], cols] = rowsP[fi, ri]  # one row per (cell, node): no sums
    return Pm[:, :, :nb]
