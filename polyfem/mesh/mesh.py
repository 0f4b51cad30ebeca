"""The polyfem mesh model: planar and surface polygon meshes, polyhedral volume meshes.

Storage is made for vectorized work: faces (vertex loops) and cells (lists of faces) are
:class:`~polyfem.mesh.ragged.Ragged` arrays, and derived connectivity and geometry are
computed once, on first use, and cached.

Kinds
-----
``planar``  points (n, 2), polygon faces (counter-clockwise after validation).
``surface`` points (n, 3), polygon faces, consistently oriented; faces need be neither
            planar nor convex.
``volume``  points (n, 3), cells made of faces; every cell is closed, its faces are stored
            once and ``cell_face_signs`` tells whether a face's loop points out of a cell.
"""

from __future__ import annotations

import warnings
from functools import cached_property

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import breadth_first_order, connected_components

from polyfem.errors import MeshError
from polyfem.text import shorten_lists
from polyfem.mesh.quality import quality_summary
from polyfem.mesh.ragged import Ragged, unique

# Local faces of the standard cell types, VTK vertex ordering, outward for positive cells.
CELL_FACES = {
    "tetra": [[1, 2, 3], [0, 3, 2], [0, 1, 3], [0, 2, 1]],
    "hexahedron": [[0, 3, 2, 1], [4, 5, 6, 7], [0, 1, 5, 4], [1, 2, 6, 5], [2, 3, 7, 6], [3, 0, 4, 7]],
    "wedge": [[0, 1, 2], [3, 5, 4], [0, 3, 4, 1], [1, 4, 5, 2], [2, 5, 3, 0]],
    "pyramid": [[0, 3, 2, 1], [0, 1, 4], [1, 2, 4], [2, 3, 4], [3, 0, 4]],
}
_NODES_TO_TYPE = {4: "tetra", 8: "hexahedron", 6: "wedge", 5: "pyramid"}
# (number of faces, sorted face degrees) -> cell type name, for reporting.
_SIGNATURES = {
    (4, (3, 3, 3, 3)): "tetra",
    (6, (4, 4, 4, 4, 4, 4)): "hexahedron",
    (5, (3, 3, 4, 4, 4)): "wedge",
    (5, (3, 3, 3, 3, 4)): "pyramid",
}
_REL_TOL = 1e-12


class CellLoops:
    """Volume cells as one Ragged of face loops plus the cell of every loop (fast input path)."""

    def __init__(self, loops: Ragged, owner):
        self.loops = loops
        self.owner = owner


def unique_rows(a: np.ndarray):
    """Group equal rows of an integer array.

    Returns ``first`` (index of one representative row per group, in sorted order),
    ``inverse`` (group of every row) and ``counts``.
    """
    a = np.asarray(a)
    if len(a) == 0:
        e = np.zeros(0, dtype=np.int64)
        return e, e, e
    new = np.ones(len(a), dtype=bool)
    lo, hi = a.min(axis=0).astype(np.int64), a.max(axis=0).astype(np.int64)
    span = hi - lo + 1
    if a.dtype.kind in "iu" and np.prod(span.astype(float)) < 2.0**62:
        # one int64 key per row: a single argsort instead of a lexsort over the columns
        stride = np.concatenate([np.cumprod(span[::-1])[::-1][1:], [1]])
        key = (a.astype(np.int64) - lo) @ stride
        order = np.argsort(key, kind="stable")
        ks = key[order]
        new[1:] = ks[1:] != ks[:-1]
    else:
        order = np.lexsort(a.T[::-1])
        s = a[order]
        new[1:] = np.any(s[1:] != s[:-1], axis=1)
    ids = np.cumsum(new) - 1
    inverse = np.empty(len(a), dtype=np.int64)
    inverse[order] = ids
    counts = np.bincount(ids)
    return order[new], inverse, counts


def _fan_cross(points, loops: Ragged, centers):
    """Sum over each loop of (x_i - c) x (x_{i+1} - c) (twice the vector area)."""
    c = centers[loops.row_of]
    a = points[loops.values] - c
    b = points[loops.values[loops.next_index]] - c
    if points.shape[1] == 2:
        cr = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
        return np.bincount(loops.row_of, cr, minlength=len(loops))
    cr = np.cross(a, b)
    return np.stack([np.bincount(loops.row_of, cr[:, i], minlength=len(loops)) for i in range(3)], axis=1)


def _loop_means(points, loops: Ragged):
    n = np.maximum(loops.lengths, 1)[:, None]
    return np.stack(
        [np.bincount(loops.row_of, points[loops.values, i], minlength=len(loops)) for i in range(points.shape[1])],
        axis=1,
    ) / n


#: the largest coordinate magnitude accepted: cubes and squared lengths stay in the float range
MAX_COORDINATE = 1e100

class Mesh:
    """A polygon (planar or surface) or polyhedral volume mesh.

    Parameters
    ----------
    points : (n, 2) or (n, 3) array_like
        Vertex coordinates. 3D points whose z are all zero, given with faces, make a
        planar mesh (z is dropped).
    faces : list of index sequences or (m, k) int array, optional
        Polygons as vertex loops (planar and surface meshes).
    cells : optional
        Volume cells: an (m, 4) array of tetrahedra, an (m, 8) array of hexahedra (VTK
        order), or a list where each cell is a list of faces (vertex loops).
    source : str, optional
        File the mesh came from; named in error messages.

    Raises
    ------
    MeshError
        Indices out of range, faces with fewer than 3 or repeated vertices, non-finite
        coordinates, zero-area faces, zero-volume cells, non-manifold edges or faces,
        non-orientable surfaces, cells that are not closed. Faces or cells whose orientation
        is merely inconsistent are re-oriented with a warning.

    Examples
    --------
    >>> import polyfem
    >>> polyfem.Mesh([[0, 0], [1, 0], [1, 1], [0, 1]], [[0, 1, 2, 3]])
    Mesh(planar, 4 vertices, 1 faces)
    >>> import numpy as np
    >>> cube = polyfem.Mesh([[x, y, z] for z in (0, 1) for y in (0, 1) for x in (0, 1)],
    ...                     cells=np.array([[0, 1, 3, 2, 4, 5, 7, 6]]))  # an (m, 8) array: hexahedra
    >>> cube.kind, cube.n_cells, round(float(cube.cell_volumes[0]), 12)
    ('volume', 1, 1.0)
    >>> polyfem.Mesh([[0, 0], [1, 0], [2, 0]], [[0, 1, 2]])
    Traceback (most recent call last):
    ...
    polyfem.errors.MeshError: face 0 has zero area (its vertices are collinear or repeated)
    """

    def __init__(self, points, faces=None, cells=None, *, source: str | None = None):
        self.source = source
        #: per-vertex arrays that came with the file (e.g. ``obj:vt``, ``source_vertex``);
        #: written with the mesh
        self.point_data: dict[str, np.ndarray] = {}
        pts = np.asarray(points, dtype=np.float64)
        if pts.ndim != 2 or pts.shape[1] not in (2, 3):
            raise self._error(f"points must be an (n, 2) or (n, 3) array, got shape {pts.shape}")
        bad = np.flatnonzero(~np.isfinite(pts).all(axis=1))
        if len(bad):
            raise self._error(f"vertex {bad[0]} has a non-finite coordinate {pts[bad[0]].tolist()} ({len(bad)} such vertices)")
        if len(pts) and np.abs(pts).max() > MAX_COORDINATE:
            far = int(np.argmax(np.abs(pts).max(axis=1)))
            raise self._error(f"vertex {far} has a coordinate of {np.abs(pts[far]).max():.3g}: beyond "
                              f"{MAX_COORDINATE:.0e} the volumes and squared lengths overflow; rescale the mesh")
        if (faces is None) == (cells is None):
            raise self._error("give exactly one of faces= (polygon mesh) or cells= (volume mesh)")
        if cells is not None:
            if pts.shape[1] != 3:
                raise self._error("a volume mesh needs 3D points")
            self.kind = "volume"
            self.points = pts
            self._build_volume(cells)
        else:
            if pts.shape[1] == 3 and len(pts) and np.all(pts[:, 2] == 0.0):
                pts = pts[:, :2].copy()
            self.points = pts
            self.kind = "planar" if pts.shape[1] == 2 else "surface"
            self._build_polygons(faces)
        self.points.setflags(write=False)

    @classmethod
    def of_cells(cls, mesh: "Mesh", cells: np.ndarray) -> tuple["Mesh", np.ndarray]:
        """The cells ``cells`` (sorted indices; faces of a polygon mesh) of a mesh that is
        already valid, as a mesh of their own, without validating them again (a subset of
        valid cells is valid; orientations are kept): (sub-mesh, vertices), ``vertices[i]``
        the input vertex of the sub-mesh's vertex i."""
        out = cls.__new__(cls)
        out.source = mesh.source
        out.point_data = {}
        out.kind = mesh.kind
        if mesh.kind == "volume":
            take = np.zeros(mesh.n_cells, dtype=bool)
            take[cells] = True
            sel = take[mesh.cells.row_of]
            face_ids = mesh.cells.values[sel]
            used_f = np.zeros(mesh.n_faces, dtype=bool)  # a mask, not np.unique: linear time
            used_f[face_ids] = True
            kept = np.flatnonzero(used_f)  # the faces of the cells
        else:
            kept = cells
        f = mesh.faces
        fsel = np.zeros(mesh.n_faces, dtype=bool)
        fsel[kept] = True
        fvals = f.values[fsel[f.row_of]]
        used_v = np.zeros(mesh.n_vertices, dtype=bool)
        used_v[fvals] = True
        used = np.flatnonzero(used_v)
        vmap = np.full(mesh.n_vertices, -1)
        vmap[used] = np.arange(len(used))
        out.points = mesh.points[used]
        out.faces = Ragged(vmap[fvals], np.r_[0, np.cumsum(f.lengths[kept])])
        if mesh.kind == "volume":
            fmap = np.full(mesh.n_faces, -1)
            fmap[kept] = np.arange(len(kept))
            out.cells = Ragged(fmap[face_ids], np.r_[0, np.cumsum(mesh.cells.lengths[cells])])
            out.cell_face_signs = mesh.cell_face_signs[sel]
            out.cell_face_signs.setflags(write=False)
            out._cell_volumes = mesh.cell_volumes[cells]
        out.points.setflags(write=False)
        return out, used

    # ------------------------------------------------------------------ basics
    def _error(self, msg: str) -> MeshError:
        msg = shorten_lists(msg)
        return MeshError(f"{self.source}: {msg}" if self.source else msg)

    def _warn(self, msg: str):
        warnings.warn(f"{self.source}: {msg}" if self.source else msg, stacklevel=3)

    @property
    def dim(self) -> int:
        """Ambient dimension of the points (2 or 3)."""
        return self.points.shape[1]

    @property
    def tdim(self) -> int:
        """Topological dimension: 2 for polygon meshes, 3 for volume meshes."""
        return 3 if self.kind == "volume" else 2

    @property
    def n_vertices(self) -> int:
        return len(self.points)

    @property
    def n_faces(self) -> int:
        return len(self.faces)

    @property
    def n_cells(self) -> int:
        """Number of elements: cells of a volume mesh, faces of a polygon mesh."""
        return len(self.cells) if self.kind == "volume" else len(self.faces)

    @property
    def n_edges(self) -> int:
        return len(self.edges)

    def __repr__(self) -> str:
        extra = f", {self.n_cells} cells" if self.kind == "volume" else ""
        return f"Mesh({self.kind}, {self.n_vertices} vertices, {self.n_faces} faces{extra})"

    # ------------------------------------------------------------------ validation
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
            for lo in range(0, len(rows), max(1, 4_000_000 // (k * k))):  # bounded pairwise arrays
                x = self.points[block[lo:lo + max(1, 4_000_000 // (k * k))]]  # (m, k, D)
                d = np.linalg.norm(x[:, :, None, :] - x[:, None, :, :], axis=3)  # (m, k, k)
                scale = np.linalg.norm(x - np.roll(x, -1, axis=1), axis=2).max(axis=1)
                d[:, np.arange(k), np.arange(k)] = np.inf
                close = d <= 1e-12 * scale[:, None, None]
                hit = np.flatnonzero(close.any(axis=(1, 2)))
                if len(hit):
                    j = hit[0]
                    a, b = np.argwhere(close[j])[0]
                    i = rows[lo + j]
                    kind = "has a zero-length edge" if (b - a) % k in (1, k - 1) else "is pinched at a point"
                    raise self._error(f"{self._name(what, i, owner)} {kind}: vertices {int(block[lo + j, a])} and "
                                      f"{int(block[lo + j, b])} are at the same point {x[j, a].tolist()} (merge them "
                                      "or remove the face)")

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
        centers = _loop_means(self.points, loops)
        va = _fan_cross(self.points, loops, centers) * 0.5
        area = np.abs(va) if va.ndim == 1 else np.linalg.norm(va, axis=1)
        scale = self._loop_scale(loops)
        zero = np.flatnonzero(area <= _REL_TOL * scale**2)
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
        order = np.argsort(inv, kind="stable")
        inner = np.flatnonzero(counts == 2)
        starts = np.concatenate([[0], np.cumsum(counts)])[inner]
        h0, h1 = order[starts], order[starts + 1]  # the two half-edges of an interior edge, opposite
        # at a = a[h0]: corner h0 and the corner of h1's end; at b[h0]: h0's end and corner h1
        i = np.concatenate([h0, nxt[h0]])
        j = np.concatenate([nxt[h1], h1])
        n = len(a)
        g = sp.coo_matrix((np.ones(len(i)), (i, j)), shape=(n, n))
        _, labels = connected_components(g, directed=False)
        pairs = np.unique(a.astype(np.int64) * (int(labels.max()) + 1) + labels)  # one per (vertex, fan)
        many = np.bincount(pairs // (int(labels.max()) + 1), minlength=len(self.points)) > 1
        return np.flatnonzero(many)

    def _orientation_flips(self, inv, counts):
        """Faces to flip so that the two faces at every interior edge agree (BFS per component)."""
        nf = len(self.faces)
        a, b = self._halfedges()
        order = np.argsort(inv, kind="stable")
        inner = np.flatnonzero(counts == 2)
        starts = np.concatenate([[0], np.cumsum(counts)])[inner]
        h0, h1 = order[starts], order[starts + 1]
        f0, f1 = self.faces.row_of[h0], self.faces.row_of[h1]
        same = (a[h0] < b[h0]) == (a[h1] < b[h1])  # same direction: one of the two must flip
        g = sp.coo_matrix((same.astype(float) + 1.0, (f0, f1)), shape=(nf, nf)).tocsr()
        g = g + g.T
        ncomp, labels = connected_components(g, directed=False)
        flip = np.zeros(nf, dtype=bool)
        rel = {}
        for x, y, s in zip(f0.tolist(), f1.tolist(), same.tolist()):
            rel[(x, y)] = rel[(y, x)] = s
        for c in range(ncomp):
            root = int(np.flatnonzero(labels == c)[0])
            nodes, pred = breadth_first_order(g, root, directed=False, return_predecessors=True)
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
        vol = self._signed_volumes(loops, owner, ncell)
        cscale = np.bincount(owner, np.linalg.norm(_fan_cross(self.points, loops, _loop_means(self.points, loops)), axis=1) * 0.5, minlength=ncell)
        zero = np.flatnonzero(np.abs(vol) <= _REL_TOL * cscale**1.5)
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

    def _cell_loops(self, cells):
        """Turn the accepted cell inputs into one Ragged of face loops and the cell of each loop."""
        if isinstance(cells, CellLoops):
            return cells.loops, np.asarray(cells.owner, dtype=np.int64)
        if isinstance(cells, np.ndarray) and cells.ndim == 2 and cells.dtype.kind in "iu":
            k = cells.shape[1]
            if k not in (4, 8):
                raise self._error(f"a cell array must be (m, 4) tetrahedra or (m, 8) hexahedra, got (m, {k})")
            return self._typed_loops([(_NODES_TO_TYPE[k], cells)])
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
        ref = np.stack([np.bincount(owner, _loop_means(self.points, loops)[:, i], minlength=ncell) for i in range(3)], axis=1)
        ref /= np.bincount(owner, minlength=ncell)[:, None]
        centers = _loop_means(self.points, loops)
        r = ref[owner[loops.row_of]]
        c = centers[loops.row_of] - r
        x0 = self.points[loops.values] - r
        x1 = self.points[loops.values[loops.next_index]] - r
        det = np.einsum("ij,ij->i", c, np.cross(x0, x1)) / 6.0
        return np.bincount(owner[loops.row_of], det, minlength=ncell)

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
        order = np.argsort(owner, kind="stable")  # faces of a cell keep their input order
        counts = np.bincount(owner, minlength=ncell)
        coff = np.zeros(ncell + 1, dtype=np.int64)
        np.cumsum(counts, out=coff[1:])
        self.cells = Ragged(face_id[order], coff)
        self.cell_face_signs = sign[order]
        self.cell_face_signs.setflags(write=False)

    # ------------------------------------------------------------------ connectivity
    @cached_property
    def _edge_data(self):
        f = self.faces
        a, b = f.values, f.values[f.next_index]
        key = np.stack([np.minimum(a, b), np.maximum(a, b)], axis=1)
        first, inv, counts = unique_rows(key)
        return key[first], inv, np.where(a < b, 1, -1), counts

    @cached_property
    def edges(self) -> np.ndarray:
        """(ne, 2) unique edges, each with its smaller vertex first."""
        return self._edge_data[0]

    @property
    def face_edges(self) -> np.ndarray:
        """(N,) edge of every face half-edge (v_k, v_{k+1}), aligned with ``faces.values``."""
        return self._edge_data[1]

    @property
    def face_edge_signs(self) -> np.ndarray:
        """(N,) +1 where the half-edge runs along its edge (smaller to larger vertex), else -1."""
        return self._edge_data[2]

    @cached_property
    def _edge_keys(self):
        """Sorted keys min·nv + max of the edges and the edge of each (for :meth:`edge_index`)."""
        e = self.edges.astype(np.int64)
        key = e[:, 0] * self.n_vertices + e[:, 1]
        order = np.argsort(key, kind="stable")
        return key[order], order

    def edge_index(self, a, b) -> np.ndarray:
        """Edge ids of the vertex pairs (a[i], b[i]), in either order; -1 where no edge
        joins them. ``a``, ``b``: int arrays of one shape; the result has that shape."""
        a, b = np.asarray(a, dtype=np.int64), np.asarray(b, dtype=np.int64)
        key = np.minimum(a, b) * self.n_vertices + np.maximum(a, b)
        keys, order = self._edge_keys
        pos = np.minimum(np.searchsorted(keys, key), len(keys) - 1)
        return np.where(keys[pos] == key, order[pos], -1)

    @cached_property
    def edge_face_counts(self) -> np.ndarray:
        """(ne,) number of faces at every edge."""
        return self._edge_data[3]

    @cached_property
    def face_cells(self) -> np.ndarray:
        """(nf, 2) the cells at each face of a volume mesh, -1 where there is none."""
        self._need_volume("face_cells")
        fc = np.full((self.n_faces, 2), -1, dtype=np.int64)
        cell = self.cells.row_of
        f = self.cells.values
        out = self.cell_face_signs > 0
        fc[f[out], 0] = cell[out]
        fc[f[~out], 1] = cell[~out]
        # a face seen only from its negative side: move that cell to slot 0
        only = (fc[:, 0] < 0)
        fc[only, 0], fc[only, 1] = fc[only, 1], -1
        return fc

    @cached_property
    def boundary_faces(self) -> np.ndarray:
        """Indices of the boundary faces of a volume mesh (faces with one cell)."""
        self._need_volume("boundary_faces")
        return np.flatnonzero(np.bincount(self.cells.values, minlength=self.n_faces) == 1)

    @cached_property
    def boundary_face_loops(self) -> Ragged:
        """Boundary faces of a volume mesh as vertex loops oriented out of the domain."""
        self._need_volume("boundary_face_loops")
        bf = self.boundary_faces
        sub = Ragged.from_rows([]) if len(bf) == 0 else self._subset(self.faces, bf)
        sgn = np.zeros(self.n_faces, dtype=np.int64)
        np.add.at(sgn, self.cells.values, self.cell_face_signs)
        return sub.reversed_rows(sgn[bf] < 0)

    @staticmethod
    def _subset(r: Ragged, rows) -> Ragged:
        lengths = r.lengths[rows]
        offsets = np.zeros(len(rows) + 1, dtype=np.int64)
        np.cumsum(lengths, out=offsets[1:])
        idx = np.repeat(r.offsets[rows] - offsets[:-1], lengths) + np.arange(offsets[-1])
        return Ragged(r.values[idx], offsets)

    @cached_property
    def boundary_edges(self) -> np.ndarray:
        """Polygon meshes: (nb, 2) boundary edges oriented as in their face (domain on the left in 2D)."""
        if self.kind == "volume":
            raise MeshError("boundary_edges is for polygon meshes; a volume mesh has boundary_faces")
        f = self.faces
        on = self.edge_face_counts[self.face_edges] == 1
        return np.stack([f.values[on], f.values[f.next_index][on]], axis=1)

    @cached_property
    def boundary_facets(self) -> Ragged:
        """The boundary as facets: edges (2 vertices) of polygon meshes, outward face loops of volumes."""
        if self.kind == "volume":
            return self.boundary_face_loops
        return Ragged.from_rows(self.boundary_edges)

    @cached_property
    def boundary_vertices(self) -> np.ndarray:
        """Sorted indices of the vertices on the boundary."""
        return unique(self.boundary_facets.values)

    @cached_property
    def is_boundary_vertex(self) -> np.ndarray:
        m = np.zeros(self.n_vertices, dtype=bool)
        m[self.boundary_vertices] = True
        return m

    @cached_property
    def cell_vertices(self) -> Ragged:
        """Vertices of every element (faces of polygon meshes, cells of volume meshes), sorted."""
        if self.kind != "volume":
            return self.faces
        f = self.faces
        cell_of = np.repeat(self.cells.row_of, f.lengths[self.cells.values])
        verts = self._subset(f, self.cells.values).values
        key = unique(cell_of.astype(np.int64) * self.n_vertices + verts)  # sorted by cell, then vertex
        counts = np.bincount(key // self.n_vertices, minlength=self.n_cells)
        off = np.zeros(self.n_cells + 1, dtype=np.int64)
        np.cumsum(counts, out=off[1:])
        return Ragged(key % self.n_vertices, off)

    @cached_property
    def cell_face_loops(self) -> tuple[Ragged, np.ndarray]:
        """Volume meshes: the faces of every cell as outward loops, and the cell of every loop."""
        self._need_volume("cell_face_loops")
        sub = self._subset(self.faces, self.cells.values)
        return sub.reversed_rows(self.cell_face_signs < 0), self.cells.row_of

    @cached_property
    def cell_types(self) -> np.ndarray:
        """Volume meshes: 'tetra', 'hexahedron', 'wedge', 'pyramid' or 'polyhedron' per cell."""
        self._need_volume("cell_types")
        deg = self.faces.lengths[self.cells.values]
        nfc = self.cells.lengths
        out = np.full(self.n_cells, "polyhedron", dtype=object)
        for (nf, sig), name in _SIGNATURES.items():
            cand = np.flatnonzero(nfc == nf)
            if len(cand):
                rows = self.cells.offsets[cand][:, None] + np.arange(nf)
                ok = np.all(np.sort(deg[rows], axis=1) == np.array(sig), axis=1)
                # the topology must also match: vertex count
                nv = self.cell_vertices.lengths[cand]
                want = {"tetra": 4, "hexahedron": 8, "wedge": 6, "pyramid": 5}[name]
                out[cand[ok & (nv == want)]] = name
        return out.astype(str)

    def vtk_connectivity(self, cells: np.ndarray, ctype: str) -> np.ndarray:
        """(len(cells), n) the vertices of cells of one standard type in VTK's order
        (``tetra`` 4, ``pyramid`` 5, ``wedge`` 6, ``hexahedron`` 8; VTK's linear cell
        types): a base face ordered so that its right-hand normal points into the cell, then
        the apex (tetra, pyramid) or, per base vertex, the vertex across its edge off the
        base (wedge, hexahedron)."""
        self._need_volume("vtk_connectivity")
        cells = np.asarray(cells, dtype=np.int64)
        loops, owner = self.cell_face_loops
        nb = {"tetra": 3, "pyramid": 4, "wedge": 3, "hexahedron": 4}[ctype]
        m = len(cells)
        local = np.full(self.n_cells, -1, dtype=np.int64)
        local[cells] = np.arange(m)
        # the base: the cell's first face with nb vertices, reversed (the loops are outward)
        cand = np.flatnonzero((local[owner] >= 0) & (loops.lengths == nb))
        first = cand[np.unique(local[owner[cand]], return_index=True)[1]]  # one loop per cell, by local index
        base = loops.values[loops.offsets[first][:, None] + np.arange(nb)][:, ::-1]
        a, b = loops.values, loops.values[loops.next_index]
        ec = local[owner[loops.row_of]]
        sel = ec >= 0
        a, b, ec = a[sel], b[sel], ec[sel]
        a_in = (base[ec] == a[:, None]).any(axis=1)
        b_in = (base[ec] == b[:, None]).any(axis=1)
        if ctype in ("tetra", "pyramid"):
            apex = np.empty(m, dtype=np.int64)
            apex[ec[~b_in]] = b[~b_in]
            return np.column_stack([base, apex])
        out = np.empty((m, 2 * nb), dtype=np.int64)
        out[:, :nb] = base
        up = a_in & ~b_in  # the edges that leave the base
        for i in range(nb):
            hit = up & (a == base[ec, i])
            out[ec[hit], nb + i] = b[hit]
        return out

    @cached_property
    def tets(self) -> np.ndarray | None:
        """(m, 4) positively oriented tetrahedra if every cell is a tetrahedron, else None."""
        if self.kind != "volume" or not np.all(self.cells.lengths == 4):
            return None
        if not np.all(self.faces.lengths[self.cells.values] == 3):
            return None
        loops, _ = self.cell_face_loops
        tri = loops.values.reshape(-1, 4, 3)
        first = tri[:, 0, :]  # outward face (a, b, c) with apex d: (d, a, b, c) is positive
        f1 = tri[:, 1, :]
        in0 = (f1[:, :, None] == first[:, None, :]).any(axis=2)
        d = f1[np.arange(len(f1)), np.argmin(in0, axis=1)]
        return np.column_stack([d, first[:, 0], first[:, 1], first[:, 2]])

    # ------------------------------------------------------------------ geometry
    @cached_property
    def face_vertex_means(self) -> np.ndarray:
        """(nf, dim) mean of every face's vertices."""
        return _loop_means(self.points, self.faces)

    @cached_property
    def face_vector_areas(self) -> np.ndarray:
        """(nf, 3) vector areas of 3D faces; (nf,) signed areas of planar faces (> 0 after validation)."""
        return 0.5 * _fan_cross(self.points, self.faces, self.face_vertex_means)

    @cached_property
    def face_areas(self) -> np.ndarray:
        """(nf,) area of every face's vector area (the projected area for non-planar faces)."""
        va = self.face_vector_areas
        return np.abs(va) if va.ndim == 1 else np.linalg.norm(va, axis=1)

    @cached_property
    def face_normals(self) -> np.ndarray:
        """(nf, 3) unit normals of 3D faces (from the vector area)."""
        if self.dim == 2:
            raise MeshError("face_normals needs 3D points; planar faces have normal +z")
        return self.face_vector_areas / self.face_areas[:, None]

    @cached_property
    def face_centroids(self) -> np.ndarray:
        """(nf, dim) area-weighted centroids of the fan triangulation about the vertex mean."""
        f = self.faces
        c = self.face_vertex_means[f.row_of]
        a = self.points[f.values]
        b = self.points[f.values[f.next_index]]
        if self.dim == 2:
            w = 0.5 * ((a - c)[:, 0] * (b - c)[:, 1] - (a - c)[:, 1] * (b - c)[:, 0])
        else:
            w = 0.5 * np.linalg.norm(np.cross(a - c, b - c), axis=1)
        tc = (a + b + c) / 3.0
        wsum = np.bincount(f.row_of, w, minlength=len(f))
        out = np.stack([np.bincount(f.row_of, w * tc[:, i], minlength=len(f)) for i in range(self.dim)], axis=1)
        ok = wsum > 0
        out[ok] /= wsum[ok, None]
        out[~ok] = self.face_vertex_means[~ok]
        return out

    @property
    def cell_volumes(self) -> np.ndarray:
        """(nc,) volume of every cell (fan tetrahedra about face and cell vertex means)."""
        self._need_volume("cell_volumes")
        return self._cell_volumes

    @cached_property
    def cell_centroids(self) -> np.ndarray:
        """(nc, dim) element centroids: face centroids of polygon meshes, volume centroids of cells."""
        if self.kind != "volume":
            return self.face_centroids
        loops, owner = self.cell_face_loops
        nc = self.n_cells
        lm = _loop_means(self.points, loops)
        ref = np.stack([np.bincount(owner, lm[:, i], minlength=nc) for i in range(3)], axis=1)
        ref /= np.bincount(owner, minlength=nc)[:, None]
        cell = owner[loops.row_of]
        r = ref[cell]
        c = lm[loops.row_of]
        x0 = self.points[loops.values]
        x1 = self.points[loops.values[loops.next_index]]
        det = np.einsum("ij,ij->i", c - r, np.cross(x0 - r, x1 - r)) / 6.0
        tc = (r + c + x0 + x1) / 4.0
        out = np.stack([np.bincount(cell, det * tc[:, i], minlength=nc) for i in range(3)], axis=1)
        return out / np.bincount(cell, det, minlength=nc)[:, None]

    @cached_property
    def edge_lengths(self) -> np.ndarray:
        e = self.edges
        return np.linalg.norm(self.points[e[:, 1]] - self.points[e[:, 0]], axis=1)

    @cached_property
    def mean_edge_length(self) -> float:
        """Mean length of the unique edges: the ``h`` of convergence tables."""
        return float(self.edge_lengths.mean())

    @cached_property
    def face_degrees(self) -> np.ndarray:
        return self.faces.lengths

    def bounding_box(self) -> tuple[np.ndarray, np.ndarray]:
        return self.points.min(axis=0), self.points.max(axis=0)

    def _need_volume(self, what):
        if self.kind != "volume":
            raise MeshError(f"{what} is defined for volume meshes; this mesh is {self.kind}")

    # ------------------------------------------------------------------ summary
    def info(self) -> dict:
        """Counts, degrees, boundary and quality figures (what ``polyfem info`` prints)."""
        return quality_summary(self)

