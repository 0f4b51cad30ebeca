"""Building and validating a mesh: the checks of faces and cells (indices, degenerate and
coincident vertices, manifoldness, closedness), consistent orientation and its repair.
A mixin of :class:`polyfem.mesh.Mesh`; every failure is a :class:`~polyfem.errors.MeshError`
naming the face or cell."""

from __future__ import annotations

from functools import cached_property

import numpy as np
import scipy.sparse as sp

from polyfem import sorting
from polyfem.errors import MeshError
from polyfem.lazy import lazy_module
from polyfem.mesh.ragged import Ragged, spread
from polyfem.mesh.cells import CELL_FACES, NODES_TO_TYPE, REL_TOL, CellLoops, fan_cross, loop_means, unique_rows

# the graph searches are needed by surface meshes only (pinched vertices, orientation repair)
csgraph = lazy_module("scipy.sparse.csgraph")


class MeshValidation:
    """The validation part of :class:`polyfem.mesh.Mesh` (its attributes are set there)."""

    def _check_loops(self, loops: Ragged, what: str, owner=None):
        n = len(self.points)
        short = np.flatnonzero(loops.lengths < 3)
        if len(short):
            i = short[0]
            raise self._error(f"{self._name(what, i, owner)} has {loops.lengths[i]} vertices; a polygon needs at least 3")
        v = loops.values
        out = np.flatnonzero((v < 0) | (v >= n))
        if len(out):
            i = loops.row_of[out[0]]
            raise self._error(
                f"{self._name(what, i, owner)} refers to vertex {v[out[0]]}, but the mesh has {n} vertices (0..{n - 1})"
            )
        for k, (rows, block) in loops.groups().items():
            s = np.sort(block, axis=1)
            dup = np.flatnonzero(np.any(s[:, 1:] == s[:, :-1], axis=1))
            if len(dup):
                i = rows[dup[0]]
                raise self._error(f"{self._name(what, i, owner)} repeats a vertex: {loops[i].tolist()}")
        self._check_coincident(loops, what, owner)

    def _check_coincident(self, loops: Ragged, what: str, owner=None):
        """Distinct vertices of one face at the same point (a zero-length edge, or a face
        pinched at a point) make every family's cell matrices singular: refused, naming the
        face. "The same point": closer than 1e-12 of the face's longest edge."""
        for k, (rows, block) in loops.groups().items():
            step = max(1, 8_000_000 // k)  # bounded (m, k, D) temporaries
            for lo in range(0, len(rows), step):
                x = self.points[block[lo:lo + step]]  # (m, k, D)
                scale2 = np.einsum("mkd,mkd->mk", *(2 * [x - np.roll(x, -1, axis=1)])).max(axis=1)
                tol2 = 1e-24 * scale2
                # every pair (i, i + s) once: the offsets s = 1 .. k // 2 (squared distances)
                for shift in range(1, k // 2 + 1):
                    e = x - np.roll(x, -shift, axis=1)
                    close = np.einsum("mkd,mkd->mk", e, e) <= tol2[:, None]
                    hit = np.flatnonzero(close.any(axis=1))
                    if len(hit):
                        j = hit[0]
                        a = int(np.flatnonzero(close[j])[0])
                        b = (a + shift) % k
                        i = rows[lo + j]
                        kind = "has a zero-length edge" if shift == 1 else "is pinched at a point"
                        raise self._error(f"{self._name(what, i, owner)} {kind}: vertices {int(block[lo + j, a])} and "
                                          f"{int(block[lo + j, b])} are at the same point {x[j, a].tolist()} (merge "
                                          "them or remove the face)")

    @staticmethod
    def _name(what, i, owner):
        if owner is not None:
            return f"a face of cell {owner[i]}"
        return f"{what} {i}"

    def _build_polygons(self, faces):
        try:
            if isinstance(faces, Ragged):
                loops = Ragged(faces.values, faces.offsets)
            else:
                loops = Ragged.from_rows(faces if isinstance(faces, np.ndarray) else list(faces))
        except OverflowError:
            raise self._error("a face refers to a vertex index beyond 2^63 (the mesh has "
                              f"{len(self.points)} vertices)") from None
        except (TypeError, ValueError) as exc:
            raise self._error(f"faces must be a list of vertex-index sequences or an (m, k) array ({exc})") from None
        if len(loops) == 0:
            raise self._error("the mesh has no faces")
        self._check_loops(loops, "face")
        centers = loop_means(self.points, loops)
        va = fan_cross(self.points, loops, centers) * 0.5
        area = np.abs(va) if va.ndim == 1 else np.linalg.norm(va, axis=1)
        scale = self._loop_scale(loops)
        zero = np.flatnonzero(area <= REL_TOL * scale**2)
        if len(zero):
            i = zero[0]
            raise self._error(f"face {i} {loops[i].tolist()} has zero area ({len(zero)} such faces)")
        if self.kind == "planar":
            flip = va < 0
            if flip.any() and not flip.all():  # a uniformly clockwise mesh is flipped silently
                self._warn(f"re-oriented {int(flip.sum())} clockwise faces (first: face {np.flatnonzero(flip)[0]}) to counter-clockwise")
            if flip.any():
                loops = loops.reversed_rows(flip)
        self.faces = loops
        self._orient_surface()

    def _loop_scale(self, loops: Ragged):
        d = self.points[loops.values[loops.next_index]] - self.points[loops.values]
        ln = np.linalg.norm(d, axis=1)
        return np.maximum.reduceat(ln, loops.offsets[:-1]) if len(ln) else ln

    def _halfedges(self):
        f = self.faces
        return f.values, f.values[f.next_index]

    def _orient_surface(self):
        a, b = self._halfedges()
        key = np.stack([np.minimum(a, b), np.maximum(a, b)], axis=1)
        first, inv, counts = unique_rows(key)
        over = np.flatnonzero(counts > 2)
        if len(over):
            e = key[first[over[0]]]
            owners = np.unique(self.faces.row_of[inv == over[0]]).tolist()
            raise self._error(f"non-manifold edge ({e[0]}, {e[1]}) is shared by faces {owners} (the tufted Laplacian "
                              "takes such triangle soups: polyfem.tufted_laplacian(points, faces))")
        fwd = (a < b).astype(np.int64)
        s = np.bincount(inv, fwd, minlength=len(counts))
        bad = (counts == 2) & (s != 1)
        if not bad.any():
            return
        if self.kind == "planar":
            e = key[first[np.flatnonzero(bad)[0]]]
            owners = np.unique(self.faces.row_of[inv == np.flatnonzero(bad)[0]]).tolist()
            raise self._error(f"faces {owners} overlap: both run along edge ({e[0]}, {e[1]}) in the same direction")
        flip = self._orientation_flips(inv, counts)
        self._warn(f"re-oriented {int(flip.sum())} faces to a consistent orientation")
        self.faces = self.faces.reversed_rows(flip)
        a, b = self._halfedges()  # the flat order changed: regroup the half-edges
        _, inv, counts = unique_rows(np.stack([np.minimum(a, b), np.maximum(a, b)], axis=1))
        s = np.bincount(inv, (a < b).astype(np.int64), minlength=len(counts))
        if np.any((counts == 2) & (s != 1)):
            raise self._error("the surface is not orientable (for example a Moebius strip); polyfem needs orientable surfaces")

    @cached_property
    def non_manifold_vertices(self) -> np.ndarray:
        """Vertices of a polygon mesh whose faces do not form a single fan (a pinched vertex:
        two sheets touching at a point); empty for volume meshes. Its faces, connected
        through the edges at the vertex, fall into several groups.

        Returns
        -------
        (k,) vertex indices, ascending
        """
        if self.kind == "volume":
            return np.zeros(0, dtype=np.int64)
        f = self.faces
        a, b = self._halfedges()
        nxt = f.next_index  # the corner at b of the half-edge a -> b
        _, inv, counts = unique_rows(np.stack([np.minimum(a, b), np.maximum(a, b)], axis=1))
        order = sorting.argsort(inv)
        inner = np.flatnonzero(counts == 2)
        starts = np.concatenate([[0], np.cumsum(counts)])[inner]
        h0, h1 = order[starts], order[starts + 1]  # the two half-edges of an interior edge, opposite
        # at a = a[h0]: corner h0 and the corner of h1's end; at b[h0]: h0's end and corner h1
        i = np.concatenate([h0, nxt[h0]])
        j = np.concatenate([nxt[h1], h1])
        n = len(a)
        g = sp.coo_matrix((np.ones(len(i)), (i, j)), shape=(n, n))
        _, labels = csgraph.connected_components(g, directed=False)
        pairs = np.unique(a.astype(np.int64) * (int(labels.max()) + 1) + labels)  # one per (vertex, fan)
        many = np.bincount(pairs // (int(labels.max()) + 1), minlength=len(self.points)) > 1
        return np.flatnonzero(many)

    def _orientation_flips(self, inv, counts):
        """Faces to flip so that the two faces at every interior edge agree (BFS per component)."""
        nf = len(self.faces)
        a, b = self._halfedges()
        order = sorting.argsort(inv)
        inner = np.flatnonzero(counts == 2)
        starts = np.concatenate([[0], np.cumsum(counts)])[inner]
        h0, h1 = order[starts], order[starts + 1]
        f0, f1 = self.faces.row_of[h0], self.faces.row_of[h1]
        same = (a[h0] < b[h0]) == (a[h1] < b[h1])  # same direction: one of the two must flip
        g = sp.coo_matrix((same.astype(float) + 1.0, (f0, f1)), shape=(nf, nf)).tocsr()
        g = g + g.T
        ncomp, labels = csgraph.connected_components(g, directed=False)
        flip = np.zeros(nf, dtype=bool)
        rel = {}
        for x, y, s in zip(f0.tolist(), f1.tolist(), same.tolist()):
            rel[(x, y)] = rel[(y, x)] = s
        for c in range(ncomp):
            root = int(np.flatnonzero(labels == c)[0])
            nodes, pred = csgraph.breadth_first_order(g, root, directed=False, return_predecessors=True)
            for n in nodes[1:].tolist():
                p = int(pred[n])
                flip[n] = flip[p] ^ rel[(n, p)]
        return flip

    def _build_volume(self, cells):
        loops, owner = self._cell_loops(cells)
        ncell = int(owner.max()) + 1 if len(owner) else 0
        if ncell == 0:
            raise self._error("the mesh has no cells")
        self._check_loops(loops, "face", owner)
        # closedness and consistent orientation inside every cell
        a = loops.values
        b = loops.values[loops.next_index]
        cell_of_he = owner[loops.row_of]
        key = np.stack([cell_of_he, np.minimum(a, b), np.maximum(a, b)], axis=1)
        first, inv, counts = unique_rows(key)
        bad = np.flatnonzero(counts != 2)
        if len(bad):
            c, u, v = key[first[bad[0]]]
            raise self._error(
                f"cell {c} is not closed: its edge ({u}, {v}) belongs to {counts[bad[0]]} of its faces (a closed cell has 2)"
            )
        s = np.bincount(inv, (a < b).astype(np.int64), minlength=len(counts))
        incons = np.unique(key[first[s != 1], 0])
        if len(incons):
            self._warn(f"re-oriented faces of {len(incons)} cells (first: cell {incons[0]}) to a consistent orientation")
            loops = self._repair_cells(loops, owner, incons)
            a, b = loops.values, loops.values[loops.next_index]
            _, inv, counts = unique_rows(np.stack([owner[loops.row_of], np.minimum(a, b), np.maximum(a, b)], axis=1))
            still = np.bincount(inv, (a < b).astype(np.int64), minlength=len(counts)) != 1
            if still.any():
                raise self._error("a cell's faces cannot be oriented consistently (the cell surface is not orientable)")
        # signed volume; inverted cells are flipped
        vol, area = self._signed_volumes(loops, owner, ncell)
        cscale = np.bincount(owner, np.linalg.norm(area, axis=1) * 0.5, minlength=ncell)
        zero = np.flatnonzero(np.abs(vol) <= REL_TOL * cscale**1.5)
        if len(zero):
            raise self._error(f"cell {zero[0]} has zero volume ({len(zero)} such cells)")
        neg = vol < 0
        if neg.any() and not neg.all():  # uniformly inverted input is flipped silently
            self._warn(f"re-oriented {int(neg.sum())} inverted cells (first: cell {np.flatnonzero(neg)[0]})")
        if neg.any():
            loops = loops.reversed_rows(neg[owner])
            vol = np.abs(vol)
        self._dedupe_faces(loops, owner, ncell)
        self._cell_volumes = vol

    def _build_oriented(self, faces: Ragged, cells: Ragged, signs: np.ndarray) -> bool:
        """The volume mesh of distinct ``faces`` and every cell's face ids ``cells`` with
        ``signs`` (+1: the face's loop is oriented out of the cell), for a generator whose
        cells are closed and oriented by construction. The checks: face sizes, vertex
        indices, repeated and coincident vertices, every face in one or two cells (then with
        opposite signs), every cell closed and consistently oriented (through the faces'
        edges: each edge of a cell in two of its faces, traversed once each way), positive
        volumes. The faces are numbered as :meth:`_build_volume` numbers them (by size, then
        by their sorted vertices) and stored as given (a face given as it appears in the first
        cell that lists it is stored as :meth:`_build_volume` stores it). Returns False when
        a check fails (nothing is set):
        the caller then gives the cells as loops, and the full validation names the defect."""
        n = len(self.points)
        lengths = faces.lengths
        if not len(faces) or not len(cells) or lengths.min() < 3 or faces.values.min() < 0 \
                or faces.values.max() >= n or len(signs) != len(cells.values):
            return False
        try:
            self._check_coincident(faces, "face")
        except MeshError:
            return False
        # the numbering of _dedupe_faces: by size, then by the sorted vertex set
        new_id = np.empty(len(faces), dtype=np.int64)
        base = 0
        for k, (rows, block) in faces.groups().items():
            srt = np.sort(block, axis=1)
            if np.any(srt[:, 1:] == srt[:, :-1]):
                return False  # a repeated vertex
            first, inv, counts = unique_rows(srt)
            if counts.max() > 1:
                return False  # two faces on the same vertices
            new_id[rows] = base + inv
            base += len(rows)
        f, sgn = cells.values, np.asarray(signs, dtype=np.int64)
        use = np.bincount(f, minlength=len(faces))
        if use.min() < 1 or use.max() > 2 or np.any(np.bincount(f, sgn, minlength=len(faces))[use == 2] != 0):
            return False
        # closed and consistently oriented cells, through global edge ids of the faces' half-edges
        a = faces.values.astype(np.int64)
        b = a[faces.next_index]
        order, start = sorting.group_starts(np.minimum(a, b) * n + np.maximum(a, b))
        edge = np.empty(len(a), dtype=np.int64)
        edge[order] = np.cumsum(start) - 1
        ne = int(edge.max()) + 1
        fwd = a < b
        occ = np.repeat(np.arange(len(f)), lengths[f])  # every half-edge of every (cell, face)
        he = spread(faces.offsets[f], lengths[f])
        cell_of = cells.row_of[occ]
        order2, start2 = sorting.group_starts(cell_of * ne + edge[he])
        group = np.empty(len(he), dtype=np.int64)
        group[order2] = np.cumsum(start2) - 1
        del order2, start2
        ng = int(group.max()) + 1
        if np.any(np.bincount(group, minlength=ng) != 2):
            return False
        along = fwd[he] == (sgn[occ] > 0)  # the half-edge as the cell traverses it
        if np.any(np.bincount(group, along.astype(np.int64), minlength=ng) != 1):
            return False
        del occ, he, cell_of, group, along
        # volumes: as _signed_volumes, each face's vector area computed once
        ncell = len(cells)
        centers = loop_means(self.points, faces)
        area = fan_cross(self.points, faces, centers)
        owner = cells.row_of
        vol = _cell_volumes(centers[f], sgn[:, None] * area[f], owner, ncell)
        cscale = np.bincount(owner, np.linalg.norm(area, axis=1)[f] * 0.5, minlength=ncell)
        if np.any(vol <= REL_TOL * cscale**1.5):
            return False
        # stored as _dedupe_faces stores them
        perm = np.empty(len(faces), dtype=np.int64)
        perm[new_id] = np.arange(len(faces))
        self.faces = self._subset(faces, perm)
        self.cells = Ragged(new_id[f], cells.offsets)
        self.cell_face_signs = sgn
        self.cell_face_signs.setflags(write=False)
        self._cell_volumes = vol
        return True

    def _cell_loops(self, cells):
        """Turn the accepted cell inputs into one Ragged of face loops and the cell of each loop."""
        if isinstance(cells, CellLoops):
            return cells.loops, np.asarray(cells.owner, dtype=np.int64)
        if isinstance(cells, np.ndarray) and cells.ndim == 2 and cells.dtype.kind in "iu":
            k = cells.shape[1]
            if k not in (4, 8):
                raise self._error(f"a cell array must be (m, 4) tetrahedra or (m, 8) hexahedra, got (m, {k})")
            return self._typed_loops([(NODES_TO_TYPE[k], cells)])
        if isinstance(cells, (list, tuple)) and cells and all(isinstance(c, tuple) and len(c) == 2 and isinstance(c[0], str) for c in cells):
            return self._typed_loops(cells)
        rows, owner = [], []
        for ci, cell in enumerate(cells):
            cell = list(cell)
            if cell and np.isscalar(cell[0]):
                if len(cell) not in (4,):
                    raise self._error(f"cell {ci} is a list of {len(cell)} vertices; give a polyhedron as a list of faces")
                rows.extend([[cell[j] for j in f] for f in CELL_FACES["tetra"]])
                owner.extend([ci] * 4)
                continue
            if len(cell) < 4:
                raise self._error(f"cell {ci} has {len(cell)} faces; a closed polyhedron needs at least 4")
            for f in cell:
                rows.append(list(f))
                owner.append(ci)
        try:
            loops = Ragged.from_rows(rows)
        except OverflowError:
            raise self._error("a cell refers to a vertex index beyond 2^63 (the mesh has "
                              f"{len(self.points)} vertices)") from None
        except (TypeError, ValueError) as exc:
            raise self._error(f"cells must be lists of faces, each a sequence of vertex indices ({exc})") from None
        return loops, np.asarray(owner, dtype=np.int64)

    def _typed_loops(self, blocks):
        """Face loops of standard cell blocks [(type, (m, n) array), ...]."""
        loop_blocks, base = [], 0
        for ctype, arr in blocks:
            arr = np.asarray(arr, dtype=np.int64)
            if ctype not in CELL_FACES:
                raise self._error(f"unsupported cell type {ctype!r}; supported: {sorted(CELL_FACES)} and polyhedra")
            n = len(arr)
            for f in CELL_FACES[ctype]:
                loop_blocks.append((len(f), arr[:, f], base + np.arange(n)))
            base += n
        # group by degree, keep cell-major order within degree group (order does not matter)
        rows = [lb[1] for lb in loop_blocks]
        owners = np.concatenate([lb[2] for lb in loop_blocks])
        lengths = np.concatenate([np.full(len(r), r.shape[1]) for r in rows])
        offsets = np.zeros(len(lengths) + 1, dtype=np.int64)
        np.cumsum(lengths, out=offsets[1:])
        values = np.concatenate([r.reshape(-1) for r in rows])
        return Ragged(values, offsets), owners

    def _repair_cells(self, loops: Ragged, owner, cells_to_fix):
        """Make the faces of the given cells consistently oriented (BFS over the faces of each cell)."""
        flip = np.zeros(len(loops), dtype=bool)
        for c in cells_to_fix.tolist():
            ids = np.flatnonzero(owner == c)
            done = {int(ids[0]): False}
            queue = [int(ids[0])]
            edges_of = {i: loops[i].tolist() for i in ids.tolist()}
            while queue:
                i = queue.pop()
                li = edges_of[i][::-1] if done[i] else edges_of[i]
                di = {(li[t], li[(t + 1) % len(li)]) for t in range(len(li))}
                for j in ids.tolist():
                    if j in done:
                        continue
                    lj = edges_of[j]
                    dj = {(lj[t], lj[(t + 1) % len(lj)]) for t in range(len(lj))}
                    if di & dj:
                        done[j] = True
                    elif {(v, u) for u, v in dj} & di:
                        done[j] = False
                    else:
                        continue
                    queue.append(j)
            for j, f in done.items():
                flip[j] = f
        return loops.reversed_rows(flip)

    def _signed_volumes(self, loops: Ragged, owner, ncell):
        """The signed volume of every cell and twice the vector area of every face loop.

        The volume is the sum of the tetrahedra (r, c_f, x_i, x_i+1) over the faces f and
        their edges, r the mean of the cell's face centres c_f: (c_f - r) · F_f / 6 with
        F_f = Σ (x_i - c_f) × (x_i+1 - c_f) (exact for non-planar faces split into the
        triangles of their fan about c_f)."""
        centers = loop_means(self.points, loops)
        area = fan_cross(self.points, loops, centers)
        return _cell_volumes(centers, area, owner, ncell), area

    def _dedupe_faces(self, loops: Ragged, owner, ncell):
        """Store every face once; ``cell_face_signs`` is +1 where the stored loop points out of the cell."""
        face_id = np.empty(len(loops), dtype=np.int64)
        sign = np.empty(len(loops), dtype=np.int64)
        uniq_rows, base = [], 0
        for k, (rows, block) in loops.groups().items():
            s = np.sort(block, axis=1)
            first, inv, _ = unique_rows(s)
            rep = block[first]
            face_id[rows] = base + inv
            # same cyclic orientation <=> the vertex after the minimum agrees
            am = np.argmin(block, axis=1)
            nxt = block[np.arange(len(block)), (am + 1) % k]
            rb = rep[inv]
            am2 = np.argmin(rb, axis=1)
            nxt2 = rb[np.arange(len(rb)), (am2 + 1) % k]
            sign[rows] = np.where(nxt == nxt2, 1, -1)
            uniq_rows.append(rep)
            base += len(rep)
        nf = base
        lengths = np.concatenate([np.full(len(r), r.shape[1]) for r in uniq_rows])
        offsets = np.zeros(nf + 1, dtype=np.int64)
        np.cumsum(lengths, out=offsets[1:])
        self.faces = Ragged(np.concatenate([r.reshape(-1) for r in uniq_rows]), offsets)
        use = np.bincount(face_id, minlength=nf)
        over = np.flatnonzero(use > 2)
        if len(over):
            cs = np.unique(owner[face_id == over[0]]).tolist()
            raise self._error(f"non-manifold face {self.faces[over[0]].tolist()} is shared by cells {cs}")
        ssum = np.bincount(face_id, sign, minlength=nf)
        clash = np.flatnonzero((use == 2) & (ssum != 0))
        if len(clash):
            cs = np.unique(owner[face_id == clash[0]]).tolist()
            raise self._error(f"cells {cs} overlap: they lie on the same side of their shared face {self.faces[clash[0]].tolist()}")
        order = sorting.argsort(owner)  # faces of a cell keep their input order
        counts = np.bincount(owner, minlength=ncell)
        coff = np.zeros(ncell + 1, dtype=np.int64)
        np.cumsum(counts, out=coff[1:])
        self.cells = Ragged(face_id[order], coff)
        self.cell_face_signs = sign[order]
        self.cell_face_signs.setflags(write=False)

    # ------------------------------------------------------------------ connectivity


def _cell_volumes(centers, area, owner, ncell) -> np.ndarray:
    """Σ over a cell's faces of (c_f − r) · F_f / 6: ``centers`` c_f and outward vector areas
    F_f (twice the area) of every face loop of a cell, ``owner`` its cell, r the mean of the
    cell's face centres (:meth:`MeshValidation._signed_volumes`)."""
    ref = np.stack([np.bincount(owner, centers[:, i], minlength=ncell) for i in range(3)], axis=1)
    ref /= np.maximum(np.bincount(owner, minlength=ncell), 1)[:, None]
    det = np.einsum("ij,ij->i", centers - ref[owner], area) / 6.0
    return np.bincount(owner, det, minlength=ncell)
