"""Partitions of a mesh's cells (for distributed assembly) and the mesh of a set of cells.

:func:`sfc_partition` orders the cell centroids along a Morton (Z-order) space-filling curve
and cuts the order into parts of equal size: neighbouring cells mostly land in the same part,
so a part's interface with the others is small (Warren & Salmon 1993). :func:`cell_submesh`
gives the cells of one part as a mesh of their own with the map of its vertices back;
:func:`mesh_part` a part as one rank of a distributed run holds it (:class:`MeshPart`: the
part's cells, its halo, global vertex indices and owners).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from polyfem.errors import MeshError
from polyfem.mesh.mesh import Mesh

BITS = 21  # per axis: 3 × 21 = 63 bits of a Morton key


def _spread(v: np.ndarray, dims: int) -> np.ndarray:
    """The bits of v (< 2**BITS) moved to every ``dims``-th position."""
    v = v.astype(np.uint64)
    out = np.zeros_like(v)
    for bit in range(BITS):
        out |= ((v >> np.uint64(bit)) & np.uint64(1)) << np.uint64(dims * bit)
    return out


def morton_keys(points: np.ndarray) -> np.ndarray:
    """(n,) Morton keys of points (n, 2 or 3), quantized to 2**BITS steps of their box."""
    lo, hi = points.min(axis=0), points.max(axis=0)
    q = ((points - lo) / np.where(hi > lo, hi - lo, 1.0) * (2**BITS - 1)).astype(np.uint64)
    d = points.shape[1]
    key = np.zeros(len(points), dtype=np.uint64)
    for k in range(d):
        key |= _spread(q[:, k], d) << np.uint64(k)
    return key


def sfc_partition(mesh, parts: int) -> np.ndarray:
    """(n_cells,) the part of every cell (faces of polygon meshes): ``parts`` runs of the
    Morton order of the cells' vertex means, of sizes differing by at most one."""
    n = mesh.n_cells
    if parts < 1 or parts > n:
        raise MeshError(f"partition: {parts} parts of {n} cells (need 1 ≤ parts ≤ cells)")
    cv = mesh.cell_vertices  # the vertex mean of each cell: as good a key as the centroid, and cheap
    centre = np.stack([np.bincount(cv.row_of, mesh.points[cv.values, d], minlength=n) for d in range(mesh.dim)], 1)
    centre /= cv.lengths[:, None]
    order = np.argsort(morton_keys(centre), kind="stable")
    part = np.empty(n, dtype=np.int64)
    part[order] = np.arange(n) * parts // n
    return part


def cell_graph(mesh) -> tuple[np.ndarray, np.ndarray]:
    """The dual graph of the cells, (xadj, adjncy) in CSR: two cells are adjacent when they
    share a face (volume meshes) or an edge (polygon meshes)."""
    if mesh.kind == "volume":
        fc = mesh.face_cells
        pairs = fc[(fc >= 0).all(axis=1)]
    else:
        f = mesh.faces
        e = mesh.face_edges
        order = np.argsort(e, kind="stable")
        se, sf = e[order], f.row_of[order]
        two = np.flatnonzero(se[1:] == se[:-1])  # an interior edge: its two faces are adjacent in the sort
        pairs = np.stack([sf[two], sf[two + 1]], 1)
    n = mesh.n_cells
    a = np.concatenate([pairs[:, 0], pairs[:, 1]])
    b = np.concatenate([pairs[:, 1], pairs[:, 0]])
    order = np.argsort(a, kind="stable")
    xadj = np.r_[0, np.cumsum(np.bincount(a, minlength=n))]
    return xadj.astype(np.int64), b[order].astype(np.int64)


def metis():
    """The pymetis module, or a MeshError naming the extra that installs it."""
    try:
        import pymetis
    except ImportError:
        raise MeshError('solver.partition: metis needs pymetis: pip install -e ".[mpi]"') from None
    return pymetis


def metis_partition(mesh, parts: int) -> np.ndarray:
    """(n_cells,) the part of every cell by METIS (pymetis, the ``mpi`` extra): a partition of
    the cells' dual graph into ``parts`` balanced parts with few cut faces (Karypis & Kumar
    1998). Slower to compute than :func:`sfc_partition`, usually a smaller interface."""
    n = mesh.n_cells
    if parts < 1 or parts > n:
        raise MeshError(f"partition: {parts} parts of {n} cells (need 1 ≤ parts ≤ cells)")
    if parts == 1:
        return np.zeros(n, dtype=np.int64)
    pymetis = metis()
    xadj, adjncy = cell_graph(mesh)
    graph = pymetis.CSRAdjacency(xadj, adjncy) if hasattr(pymetis, "CSRAdjacency") else None
    _, membership = (pymetis.part_graph(parts, graph) if graph is not None
                     else pymetis.part_graph(parts, xadj=xadj, adjncy=adjncy))
    part = np.asarray(membership, dtype=np.int64)
    empty = np.flatnonzero(np.bincount(part, minlength=parts) == 0)
    if len(empty):
        raise MeshError(f"partition: METIS left part {int(empty[0])} of {parts} empty ({n} cells); use fewer ranks")
    return part


def cell_submesh(mesh, cells) -> tuple[Mesh, np.ndarray]:
    """The cells ``cells`` (indices or a boolean mask; faces of polygon meshes) as a mesh of
    their own: (sub-mesh, vertices), ``vertices[i]`` the input vertex of the sub-mesh's
    vertex i. Cells keep their order; the input was validated, so the sub-mesh is not
    validated again (:meth:`Mesh.of_cells`)."""
    cells = np.asarray(cells)
    if cells.dtype == bool:
        cells = np.flatnonzero(cells)
    cells = np.sort(cells)
    if len(cells) == 0:
        raise MeshError("submesh: no cell selected")
    return Mesh.of_cells(mesh, cells)


def vertex_owners(mesh, part: np.ndarray) -> np.ndarray:
    """(n_vertices,) the part owning each vertex: the lowest part among the cells at it."""
    cv = mesh.cell_vertices
    own = np.full(mesh.n_vertices, np.iinfo(np.int64).max)
    np.minimum.at(own, cv.values, np.asarray(part)[cv.row_of])
    return own


def halo(mesh, vertices: np.ndarray, cells=None) -> np.ndarray:
    """(sorted cell indices) the cells at ``vertices`` and the given ``cells``, with their
    neighbours across faces (volume meshes) or edges (polygon meshes)."""
    cv = mesh.cell_vertices
    at = np.zeros(mesh.n_vertices, dtype=bool)
    at[vertices] = True
    sel = np.zeros(mesh.n_cells, dtype=bool)
    sel[cv.row_of[at[cv.values]]] = True
    if cells is not None:
        sel[cells] = True
    if mesh.kind == "volume":
        fc = mesh.face_cells
        mine = np.zeros(mesh.n_faces, dtype=bool)
        mine[mesh.cells.values[sel[mesh.cells.row_of]]] = True
        nb = fc[mine].ravel()
    else:
        f = mesh.faces
        edges = np.zeros(mesh.n_edges, dtype=bool)
        edges[mesh.face_edges[sel[f.row_of]]] = True
        nb = f.row_of[edges[mesh.face_edges]]
    sel[nb[nb >= 0]] = True
    return np.flatnonzero(sel)


@dataclass
class MeshPart:
    """One part of a mesh cut into ``parts`` parts (one per MPI rank), as that rank holds it.

    ``mesh`` is the part's *halo*: its own cells and the cells at the vertices it owns, and
    the face (polygon meshes: edge) neighbours of those. A rank that assembles on it gets the
    rows of its own vertices' (and their edges') DoFs exactly as on the whole mesh, and the
    halo's own boundary touches none of them. Arrays are in the order of ``mesh``.

    Attributes
    ----------
    mesh : Mesh
        The halo.
    gid : (n_vertices,) int64
        The global index of every vertex.
    owner : (n_vertices,) int64
        The part owning every vertex (and the DoFs there): the lowest part among its cells.
    owned : (n_cells,) bool
        Whether a cell belongs to this part (the others are ghost cells).
    cell_gid : (n_cells,) int64
        The global index of every cell.
    rank, parts : int
        This part's number and the number of parts.
    n_global_vertices, n_global_cells : int
        Sizes of the whole mesh.
    """

    mesh: Mesh
    gid: np.ndarray
    owner: np.ndarray
    owned: np.ndarray
    cell_gid: np.ndarray
    rank: int
    parts: int
    n_global_vertices: int
    n_global_cells: int

    def lower_end(self, ends: np.ndarray) -> np.ndarray:
        """(m,) of edges ``ends`` (m, 2) (local vertices): the end with the lower global
        index, whose owner owns the edge (it holds every cell at the edge)."""
        return ends[np.arange(len(ends)), np.argmin(self.gid[ends], axis=1)]

    def owned_facets(self) -> np.ndarray:
        """(n_facets,) bool over the facets of the part's mesh (the faces of a volume mesh,
        the edges of a polygon mesh): those whose cell of lowest global index is one of the
        part's own cells. Every facet of the whole mesh is owned by one part, which holds
        all of its cells (they are at the facet's vertices): a quantity on the facets (the
        diamonds' gradients) then adds up over the parts."""
        m = self.mesh
        if m.tdim == 3:
            fc = m.face_cells
            gid = np.where(fc >= 0, self.cell_gid[np.maximum(fc, 0)], np.iinfo(np.int64).max)
            return self.owned[fc[np.arange(len(fc)), np.argmin(gid, axis=1)]]
        edge, cell = m.face_edges, m.faces.row_of  # per half-edge: its edge and its polygon
        order = np.lexsort((self.cell_gid[cell], edge))
        first = np.ones(len(order), dtype=bool)
        first[1:] = edge[order][1:] != edge[order][:-1]
        low = np.zeros(len(m.edges), dtype=np.int64)
        low[edge[order][first]] = cell[order][first]
        return self.owned[low]

    def check(self, what: str = "mesh part") -> "MeshPart":
        """Raise a MeshError when the arrays do not fit the mesh or the ownership is
        impossible (a part read from a file)."""
        m = self.mesh
        for name, arr, n in (("gid", self.gid, m.n_vertices), ("owner", self.owner, m.n_vertices),
                             ("owned", self.owned, m.n_cells), ("cell_gid", self.cell_gid, m.n_cells)):
            if np.shape(arr) != (n,):
                raise MeshError(f"{what}: {name} has {np.shape(arr)} entries for {n} "
                                f"{'vertices' if n == m.n_vertices and name in ('gid', 'owner') else 'cells'}")
        if len(self.owner) and (self.owner.min() < 0 or self.owner.max() >= self.parts):
            raise MeshError(f"{what}: a vertex owner is outside 0..{self.parts - 1}")
        if len(self.gid) and (self.gid.min() < 0 or self.gid.max() >= self.n_global_vertices):
            raise MeshError(f"{what}: a global vertex index is outside 0..{self.n_global_vertices - 1}")
        if not self.owned.any():
            raise MeshError(f"{what}: part {self.rank} has no cell of its own")
        return self


def mesh_part(mesh, part: np.ndarray, rank: int, owners: np.ndarray | None = None) -> MeshPart:
    """The part ``rank`` of ``mesh`` cut by the cell partition ``part`` ((n_cells,) part
    numbers 0..parts-1), with its halo (:class:`MeshPart`). With one part: the mesh itself.
    ``owners``: :func:`vertex_owners` of the partition, when known (every part of one cut)."""
    part = np.asarray(part, dtype=np.int64)
    parts = int(part.max()) + 1 if len(part) else 1
    vown = vertex_owners(mesh, part) if owners is None else owners
    if parts == 1:
        return MeshPart(mesh, np.arange(mesh.n_vertices), vown, np.ones(mesh.n_cells, dtype=bool),
                        np.arange(mesh.n_cells), 0, 1, mesh.n_vertices, mesh.n_cells)
    own_cells = part == rank
    # the cells at its vertices, its own cells, and their neighbours: every face of its own
    # cells then has both of its cells in the part
    cells = halo(mesh, np.flatnonzero(vown == rank), np.flatnonzero(own_cells))
    if len(cells) == 0:
        raise MeshError(f"partition: part {rank} of {parts} has no cell")
    sub, vmap = cell_submesh(mesh, cells)
    return MeshPart(sub, vmap, vown[vmap], own_cells[cells], cells, rank, parts, mesh.n_vertices, mesh.n_cells)
