"""Cotan Laplacian of the intrinsic Delaunay triangulation (iDT): Bobenko & Springborn
2007, *A discrete Laplace–Beltrami operator for simplicial surfaces*; Fisher, Springborn,
Schröder & Bobenko 2007, *An algorithm for the construction of intrinsic Delaunay
triangulations with applications to digital geometry processing*.

The mesh (polygons fan-triangulated) is kept as edge lengths only, and Lawson flips make
every interior edge Delaunay (the two angles opposite it sum to at most π, i.e.
cot α + cot β ≥ 0); the surface's intrinsic metric is unchanged. A flip of the edge ij
between the triangles (i, j, k) and (j, i, l) lays both out in the plane and replaces ij by
the geodesic kl. The flips run in rounds: each round flips a set of non-Delaunay edges no
two of which share a triangle (the most violating first), all at once on arrays of
half-edges, until none is left. The triangulation is then connected through ``twin``
half-edges only (an intrinsic triangulation may join two vertices by several edges).

With ``refine: true`` the intrinsic Delaunay triangulation is then refined (Sharp,
Soliman & Crane 2019, :mod:`polyfem.elements.idt_refine`) until its angles are at least
``min_angle``: the inserted vertices are DoFs of their own (after the mesh vertices), each
at a traced point of the surface, with its host face (or boundary edge) and its linear
interpolation from the mesh vertices.

K_ij = −½ Σ cot of the angles opposite the intrinsic edges ij: symmetric, semi-definite,
with non-negative weights, linearly precise on planar meshes; not local (an intrinsic edge
may join vertices with no common face). The mass comes from the intrinsic triangles: the
P1 mass |T|/12 (1 + δ_ij), lumped |T|/3 per corner.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

import warnings

from polyfem.elements.base import DofLayout, OperatorElement, register
from polyfem.elements.batches import FacetBatch
from polyfem.elements.facets import linear_facet_batches
from polyfem.elements.idt_refine import refine_intrinsic
from polyfem.elements.params import Param
from polyfem.elements.polygon import corner_fan_faces, corner_fans
from polyfem.elements.simplex import triangle_gradients
from polyfem.errors import ElementError

MAX_ROUNDS = 10_000


class IntrinsicTriangulation:
    """Triangles by their corners (nt, 3) and the length of every half-edge h = 3 t + s
    (from corner s to corner s + 1 of triangle t), with ``twin`` (−1 on the boundary)."""

    def __init__(self, tris: np.ndarray, lengths: np.ndarray, twin: np.ndarray):
        self.tris, self.length, self.twin = tris, lengths, twin

    @classmethod
    def of_mesh(cls, mesh) -> "IntrinsicTriangulation":
        T = corner_fans(mesh)
        X = mesh.points
        a = T.ravel()
        b = T[:, [1, 2, 0]].ravel()
        L = np.linalg.norm(X[b] - X[a], axis=1)
        n = mesh.n_vertices
        key = a * n + b
        rkey = b * n + a
        order = np.argsort(key)
        pos = np.searchsorted(key, rkey, sorter=order)
        pos = np.minimum(pos, len(key) - 1)
        hit = key[order[pos]] == rkey
        twin = np.where(hit, order[pos], -1)
        return cls(T.copy(), L, twin)

    def cotangents(self) -> np.ndarray:
        """cot of the angle opposite every half-edge (3 nt,)."""
        L = self.length.reshape(-1, 3)
        a, b, c = L[:, 0], L[:, 1], L[:, 2]
        s = 0.5 * (a + b + c)
        area = np.sqrt(np.maximum(s * (s - a) * (s - b) * (s - c), 0.0))
        # opposite side 0 (corner 2): sides 1, 2 adjacent, etc.
        cot = np.stack([(b**2 + c**2 - a**2), (c**2 + a**2 - b**2), (a**2 + b**2 - c**2)], 1) / (4 * area[:, None])
        return cot.ravel()

    def areas(self) -> np.ndarray:
        L = self.length.reshape(-1, 3)
        a, b, c = L[:, 0], L[:, 1], L[:, 2]
        s = 0.5 * (a + b + c)
        return np.sqrt(np.maximum(s * (s - a) * (s - b) * (s - c), 0.0))

    def layout(self) -> np.ndarray:
        """(nt, 3, 2) every triangle laid out in the plane from its lengths (corner 0 at the
        origin, corner 1 on the x axis)."""
        L = self.length.reshape(-1, 3)
        l01, l12, l20 = L[:, 0], L[:, 1], L[:, 2]
        x2 = (l01**2 + l20**2 - l12**2) / (2 * l01)
        y2 = np.sqrt(np.maximum(l20**2 - x2**2, 0.0))
        out = np.zeros((len(L), 3, 2))
        out[:, 1, 0] = l01
        out[:, 2, 0], out[:, 2, 1] = x2, y2
        return out

    def gradient(self, n: int):
        """The P1 gradient on the intrinsic triangles, each in its own planar frame:
        (G (2 nt, n) CSR, weights (nt,) areas) with K = Gᵀ diag(w ⊗ 1₂) G."""
        grad, area = triangle_gradients(self.layout())  # (nt, 2, 3)
        nt = len(area)
        rows = (2 * np.arange(nt)[:, None, None] + np.arange(2)[None, :, None]) + np.zeros((1, 1, 3), dtype=np.int64)
        cols = np.broadcast_to(self.tris[:, None, :], grad.shape)
        G = sp.coo_matrix((grad.ravel(), (rows.ravel(), cols.ravel())), shape=(2 * nt, n)).tocsr()
        return G, area

    def flip_to_delaunay(self) -> int:
        """Lawson flips in rounds until every interior edge is Delaunay; returns the flips."""
        total = 0
        for _ in range(MAX_ROUNDS):
            cot = self.cotangents()
            h = np.flatnonzero(self.twin >= 0)
            h = h[h < self.twin[h]]  # each interior edge once
            violation = cot[h] + cot[self.twin[h]]
            scale = np.abs(cot[h]) + np.abs(cot[self.twin[h]]) + 1.0
            bad = violation < -1e-12 * scale
            if not bad.any():
                return total
            h = h[bad][np.argsort(violation[bad])]  # most violating first
            t1, t2 = h // 3, self.twin[h] // 3
            ok = t1 != t2
            h, t1, t2 = h[ok], t1[ok], t2[ok]
            # one flip per triangle: an edge is taken if it comes first for both triangles
            rank = np.arange(len(h))
            first = np.full(len(self.tris), len(h))
            np.minimum.at(first, t1, rank)
            np.minimum.at(first, t2, rank)
            take = (first[t1] == rank) & (first[t2] == rank)
            self._flip(h[take])
            total += int(take.sum())
        raise ElementError(f"element 'idt': no intrinsic Delaunay triangulation after {MAX_ROUNDS} rounds of flips")

    def _flip(self, h: np.ndarray):
        g = self.twin[h]
        t1, a = h // 3, h % 3
        t2, b = g // 3, g % 3
        T = self.tris
        i, j, k = T[t1, a], T[t1, (a + 1) % 3], T[t1, (a + 2) % 3]
        l = T[t2, (b + 2) % 3]
        h1, h2 = 3 * t1 + (a + 1) % 3, 3 * t1 + (a + 2) % 3  # j -> k, k -> i
        g1, g2 = 3 * t2 + (b + 1) % 3, 3 * t2 + (b + 2) % 3  # i -> l, l -> j
        L = self.length
        Lij, Ljk, Lki, Lil, Llj = L[h], L[h1], L[h2], L[g1], L[g2]
        # lay out i = (0, 0), j = (Lij, 0), k above, l below; the new edge is |k − l|
        kx = (Lij**2 + Lki**2 - Ljk**2) / (2 * Lij)
        ky = np.sqrt(np.maximum(Lki**2 - kx**2, 0.0))
        lx = (Lij**2 + Lil**2 - Llj**2) / (2 * Lij)
        ly = -np.sqrt(np.maximum(Lil**2 - lx**2, 0.0))
        Lkl = np.hypot(kx - lx, ky - ly)
        # new triangles: t1 = (k, i, l), t2 = (l, j, k); old half-edges move to new slots
        moved = np.arange(len(L))
        n1, n2 = 3 * t1, 3 * t2
        old = np.concatenate([h2, g1, g2, h1])
        new = np.concatenate([n1, n1 + 1, n2, n2 + 1])
        moved[old] = new
        twin_old = self.twin.copy()
        length_old = L.copy()
        T[t1] = np.stack([k, i, l], 1)
        T[t2] = np.stack([l, j, k], 1)
        self.length[new] = length_old[old]
        self.length[n1 + 2] = Lkl
        self.length[n2 + 2] = Lkl
        outer = twin_old[old]
        self.twin[new] = np.where(outer >= 0, moved[np.maximum(outer, 0)], -1)
        hit = outer >= 0
        self.twin[moved[outer[hit]]] = new[hit]
        self.twin[n1 + 2] = n2 + 2
        self.twin[n2 + 2] = n1 + 2


@register
class IntrinsicDelaunayLaplacian(OperatorElement):
    """Cotan Laplacian on the intrinsic Delaunay triangulation: stiffness and mass, on the
    mesh vertices, or with ``refine`` on the vertices of its Delaunay refinement."""

    name = "idt"

    summary = "the cotan Laplacian of the intrinsic Delaunay triangulation"
    kinds = ("planar", "surface")
    no_gradient = "on the input mesh: its triangles are intrinsic"
    paper = "Bobenko & Springborn 2007; Fisher, Springborn, Schröder & Bobenko 2007 (intrinsic Delaunay)"
    parameters = {
        "refine": Param(bool, False, "intrinsic Delaunay refinement (Sharp, Soliman & Crane 2019): new vertices "
                        "are DoFs"),
        "min_angle": Param(float, 25.0, "refine: the smallest angle wanted, in degrees (Chew's refinement ends for "
                           "at most 30)", minimum=1.0, maximum=30.0),
        "max_insertions": Param(int, None, "refine: at most this many new vertices (default: ten times the mesh's)",
                                maximum=10**7),
    }

    def triangulation(self, mesh) -> IntrinsicTriangulation:
        """The intrinsic Delaunay triangulation (refined with ``refine``) over the DoFs."""
        return self._memo(mesh, "idt", self._build)[0]

    def refinement(self, mesh):
        """The :class:`~polyfem.elements.idt_refine.Refined` data (None without ``refine``)."""
        return self._memo(mesh, "idt", self._build)[1]

    def _build(self, mesh):
        it = IntrinsicTriangulation.of_mesh(mesh)
        if not self.params["refine"]:
            it.flip_to_delaunay()
            return it, None
        angle = float(self.params["min_angle"])
        cap = self.params["max_insertions"] or 10 * mesh.n_vertices
        r = refine_intrinsic(it.tris, it.length, it.twin, mesh.n_vertices, angle, cap)
        if r.limited:
            warnings.warn(f"element 'idt': refinement stopped at max_insertions = {cap} new vertices with triangles "
                          f"below {angle:g} degrees left", stacklevel=4)
        return IntrinsicTriangulation(r.tris, r.length, r.twin), r

    def dof_layout(self, mesh) -> DofLayout:
        r = self.refinement(mesh)
        if r is None:
            return DofLayout.vertices(mesh)
        fans = corner_fans(mesh)
        corners = fans[r.host]  # (k, 3) mesh vertices of each new vertex's host triangle
        pos = np.einsum("ij,ijk->ik", r.bary, mesh.points[corners])
        nv, k = mesh.n_vertices, len(r.host)
        entity = corner_fan_faces(mesh)[r.host]
        if r.on_boundary.any():
            # a boundary vertex lies on the host's boundary edge: the corners with weight
            b = np.flatnonzero(r.on_boundary)
            keep = np.argsort(r.bary[b], axis=1)[:, 1:]
            ends = np.take_along_axis(corners[b], keep, axis=1)
            entity[b] = mesh.edge_index(ends[:, 0], ends[:, 1])
        rows = np.r_[np.arange(nv), np.repeat(nv + np.arange(k), 3)]
        cols = np.r_[np.arange(nv), corners.ravel()]
        vals = np.r_[np.ones(nv), r.bary.ravel()]
        weights = sp.csr_matrix((vals, (rows, cols)), shape=(nv + k, nv))
        return DofLayout(nv + k, np.vstack([mesh.points, pos]),
                         np.r_[np.zeros(nv, dtype=np.int64), np.where(r.on_boundary, 1, 2)],
                         np.r_[np.arange(nv), entity], interpolation=weights)

    def local_facets(self, mesh) -> list[FacetBatch]:
        """Neumann facets: refined, the boundary edges' pieces between their DoFs (each on
        its mesh boundary edge, with that edge's face and outward normal)."""
        r = self.refinement(mesh)
        if r is None:
            return super().local_facets(mesh)
        whole = linear_facet_batches(mesh, DofLayout.vertices(mesh))
        if not whole:
            return []
        B = whole[0]
        row_of_edge = np.full(mesh.n_edges, -1)
        row_of_edge[mesh.edge_index(B.dofs[:, 0], B.dofs[:, 1])] = np.arange(B.m)
        layout = self.layout(mesh)
        nv = mesh.n_vertices
        bh = np.flatnonzero(r.twin < 0)
        a, b = r.tris.ravel()[bh], r.tris[:, [1, 2, 0]].ravel()[bh]
        edge = np.where(a >= nv, layout.entity[a], np.where(b >= nv, layout.entity[b], mesh.edge_index(a, b)))
        rows = row_of_edge[edge]
        X = layout.positions
        pts = X[a][:, None, :] * B.values[0, None, :, 0, None] + X[b][:, None, :] * B.values[0, None, :, 1, None]
        length = np.linalg.norm(X[b] - X[a], axis=1)
        return [FacetBatch(np.stack([a, b], 1), B.cells[rows], values=B.values[rows], points=pts,
                           weights=np.repeat(length[:, None] / 2, 2, axis=1), normals=B.normals[rows])]

    def operator_pair(self, mesh):
        return self.global_stiffness(mesh), self.global_mass(mesh, lumped=True)

    def global_stiffness(self, mesh):
        it = self.triangulation(mesh)
        n = self.layout(mesh).n_dofs
        a = it.tris.ravel()
        b = it.tris[:, [1, 2, 0]].ravel()
        w = 0.5 * it.cotangents()  # per half-edge: half the cot opposite it
        K = sp.coo_matrix((np.r_[-w, -w], (np.r_[a, b], np.r_[b, a])), shape=(n, n)).tocsr()
        return (K - sp.diags(np.asarray(K.sum(axis=1)).ravel())).tocsr()

    def global_mass(self, mesh, lumped: bool = False):
        it = self.triangulation(mesh)
        n = self.layout(mesh).n_dofs
        A = it.areas()
        if lumped:
            return sp.diags(np.bincount(it.tris.ravel(), np.repeat(A / 3.0, 3), minlength=n), format="csr")
        r = np.repeat(it.tris, 3, axis=1).ravel()
        c = np.tile(it.tris, (1, 3)).ravel()
        v = (A[:, None] / 12.0 * (np.ones((3, 3)) + np.eye(3)).ravel()[None]).ravel()
        return sp.coo_matrix((v, (r, c)), shape=(n, n)).tocsr()
