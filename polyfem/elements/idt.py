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

K_ij = −½ Σ cot of the angles opposite the intrinsic edges ij: symmetric, semi-definite,
with non-negative weights, linearly precise on planar meshes; not local (an intrinsic edge
may join vertices with no common face). The mass comes from the intrinsic triangles: the
P1 mass |T|/12 (1 + δ_ij), lumped |T|/3 per corner.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from polyfem.elements.base import OperatorElement, register
from polyfem.elements.polygon import corner_fans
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
    """Cotan Laplacian on the intrinsic Delaunay triangulation: stiffness and mass."""

    name = "idt"
    kinds = ("planar", "surface")
    no_gradient = "on the input mesh: its triangles are intrinsic"
    paper = "Bobenko & Springborn 2007; Fisher, Springborn, Schröder & Bobenko 2007 (intrinsic Delaunay)"

    def triangulation(self, mesh) -> IntrinsicTriangulation:
        def build(mesh):
            it = IntrinsicTriangulation.of_mesh(mesh)
            it.flip_to_delaunay()
            return it
        return self._memo(mesh, "idt", build)

    def operator_pair(self, mesh):
        return self.global_stiffness(mesh), self.global_mass(mesh, lumped=True)

    def global_stiffness(self, mesh):
        it = self.triangulation(mesh)
        n = mesh.n_vertices
        a = it.tris.ravel()
        b = it.tris[:, [1, 2, 0]].ravel()
        w = 0.5 * it.cotangents()  # per half-edge: half the cot opposite it
        K = sp.coo_matrix((np.r_[-w, -w], (np.r_[a, b], np.r_[b, a])), shape=(n, n)).tocsr()
        return (K - sp.diags(np.asarray(K.sum(axis=1)).ravel())).tocsr()

    def global_mass(self, mesh, lumped: bool = False):
        it = self.triangulation(mesh)
        n = mesh.n_vertices
        A = it.areas()
        if lumped:
            return sp.diags(np.bincount(it.tris.ravel(), np.repeat(A / 3.0, 3), minlength=n), format="csr")
        r = np.repeat(it.tris, 3, axis=1).ravel()
        c = np.tile(it.tris, (1, 3)).ravel()
        v = (A[:, None] / 12.0 * (np.ones((3, 3)) + np.eye(3)).ravel()[None]).ravel()
        return sp.coo_matrix((v, (r, c)), shape=(n, n)).tocsr()
