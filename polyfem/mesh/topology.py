"""The connectivity of a mesh, derived once and cached: edges, face–cell incidence,
boundaries, cell vertices and types, VTK connectivity and the tetrahedra of simplicial
meshes. A mixin of :class:`polyfem.mesh.Mesh`."""

from __future__ import annotations

from functools import cached_property

import numpy as np

from polyfem import sorting
from polyfem.errors import MeshError
from polyfem.mesh.ragged import Ragged, unique
from polyfem.mesh.cells import SIGNATURES, unique_rows


class MeshTopology:
    """The topology part of :class:`polyfem.mesh.Mesh` (its attributes are set there)."""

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
        order = sorting.argsort(key)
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
        for (nf, sig), name in SIGNATURES.items():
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
