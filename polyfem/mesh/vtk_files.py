"""Reading the files VTK itself writes (pyvista, ParaView, VTK 9.x) where meshio cannot.

meshio reads VTU up to XML version 1.0 and legacy ``.vtk`` without polyhedra; VTK 9 writes
VTU version 2.2/2.3 (polyhedra in the 9.4+ face-location layout), legacy files with
polyhedra, ``.vtm`` multiblock files and structured grids. These are read here through VTK
(pyvista is a dependency) and handed to :func:`polyfem.mesh.io.from_meshio` as the same
blocks meshio would give, so that both paths build the mesh, its cell order and its tags the
same way. Cells are grouped by type in the order of their first appearance; within a type
the file's order is kept, and cell data follow their cells.
"""

from __future__ import annotations

import base64
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from polyfem.errors import MeshError
from polyfem.mesh.ragged import Ragged, spread
from polyfem.lazy import import_held

#: VTK cell type -> (meshio block type, vertex permutation VTK -> meshio or None)
#: (vtkCellType.h; VTK_PIXEL and VTK_VOXEL number their corners lexicographically, the
#: quad and hexahedron cyclically; meshio's wedge follows Gmsh, see meshio._vtk_common)
VTK_TYPES = {
    1: ("vertex", None), 3: ("line", None), 5: ("triangle", None), 8: ("quad", [0, 1, 3, 2]), 9: ("quad", None),
    10: ("tetra", None), 11: ("hexahedron", [0, 1, 3, 2, 4, 5, 7, 6]), 12: ("hexahedron", None),
    13: ("wedge", [0, 2, 1, 3, 5, 4]), 14: ("pyramid", None),
}
POLYGON, POLYHEDRON = 7, 42
#: bytes base64-encoded at a time when a VTU file is written (a multiple of 3)
B64_BLOCK = 3 << 20
#: cells whose connectivity and face streams are gathered at a time when a VTU file is written
CELL_BLOCK = 1 << 12
#: VTK types polyfem drops without a word: points and lines carry no cell of a mesh
IGNORED = {1, 2, 3, 4}
#: VTK types with a name in messages (quadratic and higher-order cells are refused)
NAMES = {2: "VTK_POLY_VERTEX", 4: "VTK_POLY_LINE", 6: "VTK_TRIANGLE_STRIP", 15: "VTK_PENTAGONAL_PRISM",
         16: "VTK_HEXAGONAL_PRISM", 21: "VTK_QUADRATIC_EDGE", 22: "VTK_QUADRATIC_TRIANGLE", 23: "VTK_QUADRATIC_QUAD",
         24: "VTK_QUADRATIC_TETRA", 25: "VTK_QUADRATIC_HEXAHEDRON", 26: "VTK_QUADRATIC_WEDGE",
         27: "VTK_QUADRATIC_PYRAMID", 68: "VTK_LAGRANGE_CURVE", 69: "VTK_LAGRANGE_TRIANGLE",
         71: "VTK_LAGRANGE_TETRAHEDRON", 72: "VTK_LAGRANGE_HEXAHEDRON"}


@dataclass
class Polyhedra:
    """A block of general polyhedra: the face loops of all its cells (``faces``, grouped by
    cell) and every cell's face count ``n_faces``."""

    faces: Ragged
    n_faces: np.ndarray

    def __len__(self) -> int:
        return len(self.n_faces)


@dataclass
class Block:
    type: str
    data: object


@dataclass
class Blocks:
    """What :func:`polyfem.mesh.io.from_meshio` reads of a ``meshio.Mesh``."""

    points: np.ndarray
    cells: list[Block]
    cell_data: dict[str, list[np.ndarray]] = field(default_factory=dict)
    field_data: dict = field(default_factory=dict)
    point_data: dict[str, np.ndarray] = field(default_factory=dict)


def read_vtk(path: Path, merge_points: bool = False) -> Blocks:
    """The cells, points and cell data of a VTK file (``.vtu``, ``.pvtu``, ``.vtk``,
    ``.vtm``, ``.vti``, ``.vtr``, ``.vts``, ``.vtp``) read by VTK. ``merge_points`` (the
    pieces of a ``.pvtu``, which repeat the points they share): ghost cells
    (``vtkGhostType``) are dropped and coincident points merged.

    Raises
    ------
    MeshError naming the file: VTK cannot read it (or reads no cells), a ``.vtm`` whose
    blocks are not meshes, cell types polyfem has no use for (strips, quadratic cells), a
    polyhedron without its faces.
    """
    pv = import_held("pyvista")  # a Ctrl-C during VTK's import would leave it half-built

    src = str(path)
    try:
        with pv.vtk_verbosity("off"):
            data = pv.read(src)
    except Exception as exc:  # VTK's readers raise many kinds, pyvista ValueError on unknown types
        raise MeshError(f"{src}: VTK cannot read it ({type(exc).__name__}: {exc})") from None
    if isinstance(data, pv.MultiBlock):
        meshes = [b for b in _leaves(data) if b is not None and b.n_cells]
        if not meshes:
            raise MeshError(f"{src}: the multiblock file has no block with cells")
        if len(meshes) > 1:
            raise MeshError(f"{src}: {len(meshes)} blocks with cells; polyfem reads a .vtm of one mesh block "
                            "(merge them in ParaView, or pyvista's MultiBlock.combine(merge_points=True))")
        data = meshes[0]
    if not isinstance(data, pv.UnstructuredGrid):
        data = data.cast_to_unstructured_grid()
    if data.n_cells == 0:
        raise MeshError(f"{src}: VTK reads no cells from it (an empty, cut-off or malformed file)")
    if merge_points and "vtkGhostType" in data.cell_data.keys():
        ghost = np.asarray(data.cell_data["vtkGhostType"]) != 0
        if ghost.any():
            data = data.extract_cells(np.flatnonzero(~ghost))
    blocks = grid_blocks(data, src)
    return _merged(blocks) if merge_points else blocks


def _merged(b: Blocks) -> Blocks:
    """The blocks with coincident points (exactly equal coordinates) merged."""
    pts, first, inv = np.unique(b.points, axis=0, return_index=True, return_inverse=True)
    inv = inv.ravel()
    if len(pts) == len(b.points):
        return b
    order = np.argsort(first)  # keep the points in the order of their first appearance
    rank = np.empty(len(order), dtype=np.int64)
    rank[order] = np.arange(len(order))
    remap = rank[inv]
    cells = [Block(c.type, Polyhedra(Ragged(remap[c.data.faces.values], c.data.faces.offsets), c.data.n_faces)
                   if isinstance(c.data, Polyhedra) else remap[np.asarray(c.data)]) for c in b.cells]
    keep = first[order]
    return Blocks(b.points[keep], cells, b.cell_data, b.field_data, {k: v[keep] for k, v in b.point_data.items()})


def _leaves(mb):
    for b in mb:
        if b is not None and hasattr(b, "n_blocks"):
            yield from _leaves(b)
        else:
            yield b


def grid_blocks(grid, src: str) -> Blocks:
    """The meshio-style blocks of a ``pyvista.UnstructuredGrid``."""
    types = np.asarray(grid.celltypes, dtype=np.int64)
    conn = np.asarray(grid.cell_connectivity, dtype=np.int64)
    offsets = np.asarray(grid.offset, dtype=np.int64) if not hasattr(grid, "cell_offsets") else \
        np.asarray(grid.cell_offsets, dtype=np.int64)
    known = set(VTK_TYPES) | {POLYGON, POLYHEDRON} | IGNORED
    bad = sorted(set(np.unique(types).tolist()) - known)
    if bad:
        t = bad[0]
        raise MeshError(f"{src}: {int((types == t).sum())} cells of VTK type {t} ({NAMES.get(t, 'unknown to polyfem')}); "
                        "polyfem reads vertices, lines, triangles, quads, polygons, tetrahedra, pyramids, wedges, "
                        "hexahedra, voxels, pixels and polyhedra (convert the others, e.g. ParaView's Tessellate or "
                        "linear cells)")
    _, first = np.unique(types, return_index=True)
    blocks, rows_of = [], []
    for t in types[np.sort(first)]:
        rows = np.flatnonzero(types == t)
        if t in (2, 4):
            continue
        if t == POLYHEDRON:
            blocks.append(Block("polyhedron", _polyhedra(grid, rows, src)))
        elif t == POLYGON:
            lengths = offsets[rows + 1] - offsets[rows]
            for k in np.unique(lengths):
                sub = rows[lengths == k]
                blocks.append(Block("polygon", conn[offsets[sub][:, None] + np.arange(k)]))
                rows_of.append(sub)
            continue
        else:
            name, perm = VTK_TYPES[int(t)]
            k = int(offsets[rows[0] + 1] - offsets[rows[0]])
            arr = conn[offsets[rows][:, None] + np.arange(k)]
            blocks.append(Block(name, arr if perm is None else arr[:, perm]))
        rows_of.append(rows)
    cell_data = {}
    for name in grid.cell_data.keys():
        vals = np.asarray(grid.cell_data[name])
        if len(vals) == len(types) and name != "vtkOriginalCellIds":
            cell_data[name] = [vals[r] for r in rows_of]
    point_data = {k: np.asarray(grid.point_data[k]) for k in grid.point_data.keys()}
    return Blocks(np.asarray(grid.points, dtype=np.float64), blocks, cell_data, point_data=point_data)


def _polyhedra(grid, rows: np.ndarray, src: str) -> Polyhedra:
    """The faces of the polyhedra ``rows`` from VTK's face arrays (the 9.4+ layout: face
    connectivity and offsets, and per cell the locations of its faces)."""
    fconn = np.asarray(grid.polyhedron_face_connectivity, dtype=np.int64)
    foff = np.asarray(grid.polyhedron_face_offsets, dtype=np.int64)
    lconn = np.asarray(grid.polyhedron_face_location_connectivity, dtype=np.int64)
    loff = np.asarray(grid.polyhedron_face_location_offsets, dtype=np.int64)
    if len(loff) < grid.n_cells + 1 or len(foff) < 2:
        raise MeshError(f"{src}: polyhedra without their faces (a VTK_POLYHEDRON cell needs its face list)")
    nf = loff[rows + 1] - loff[rows]
    empty = np.flatnonzero(nf == 0)
    if len(empty):
        raise MeshError(f"{src}: cell {int(rows[empty[0]])} is a polyhedron without faces")
    faces = lconn[spread(loff[rows], nf)]
    lengths = foff[faces + 1] - foff[faces]
    return Polyhedra(Ragged(fconn[spread(foff[faces], lengths)], np.concatenate([[0], np.cumsum(lengths)])), nf)


# ------------------------------------------------------------------ writing
#: polyfem cell type -> VTK cell type
VTK_CODES = {"tetra": 10, "pyramid": 14, "wedge": 13, "hexahedron": 12, "polyhedron": POLYHEDRON}


@dataclass
class CellStream:
    """A mesh's cells as VTK stores them, in the mesh's cell order: ``types`` (n,),
    ``connectivity`` and ``offsets`` (the end of every cell's vertex list), and for the
    polyhedra the ``faces`` stream (per polyhedron: the face count, then per face its
    vertex count and vertices) and ``faceoffsets`` (the end of each cell's part of it; −1
    for the other cells), the layout every VTK release reads."""

    types: np.ndarray
    connectivity: np.ndarray
    offsets: np.ndarray
    faces: np.ndarray | None = None
    faceoffsets: np.ndarray | None = None


def cell_stream(mesh, faces: bool = True) -> CellStream:
    """The :class:`CellStream` of a mesh: native VTK types for triangles, quads, polygons,
    tetrahedra, pyramids, wedges and hexahedra (also inside a mesh that mixes them with
    general polyhedra), VTK_POLYHEDRON for the other cells. ``faces=False`` leaves out the
    polyhedra's face stream (``faces`` and ``faceoffsets`` None)."""
    if mesh.kind != "volume":
        f = mesh.faces
        types = np.where(f.lengths == 3, 5, np.where(f.lengths == 4, 9, POLYGON)).astype(np.uint8)
        return CellStream(types, f.values.astype(np.int64), f.offsets[1:].astype(np.int64))
    ctypes = mesh.cell_types
    types = np.array([VTK_CODES[t] for t in ctypes], dtype=np.uint8) if len(ctypes) else np.zeros(0, np.uint8)
    cv = mesh.cell_vertices
    lengths = cv.lengths.astype(np.int64)
    offsets = np.cumsum(lengths)
    conn = np.empty(int(offsets[-1]) if len(offsets) else 0, dtype=np.int64)
    start = offsets - lengths
    for t in ("tetra", "pyramid", "wedge", "hexahedron"):
        cells = np.flatnonzero(ctypes == t)
        if len(cells):
            c = mesh.vtk_connectivity(cells, t)
            conn[start[cells][:, None] + np.arange(c.shape[1])] = c
    poly = np.flatnonzero(ctypes == "polyhedron")
    if len(poly) == 0:
        return CellStream(types, conn, offsets)
    sel = np.zeros(mesh.n_cells, dtype=bool)
    sel[poly] = True
    rows = np.flatnonzero(sel[cv.row_of])
    conn[rows] = cv.values[rows]
    if not faces:
        return CellStream(types, conn, offsets)
    stream = face_stream(mesh, poly)
    ends = np.full(mesh.n_cells, -1, dtype=np.int64)
    ends[poly] = np.cumsum(face_stream_lengths(mesh)[poly])
    return CellStream(types, conn, offsets, stream, ends)


def face_stream_lengths(mesh) -> np.ndarray:
    """(n_cells,) the length of every cell's VTK_POLYHEDRON face stream: its face count,
    then per face the vertex count and the vertices."""
    c = mesh.cells
    loops, _ = mesh.cell_face_loops
    items = loops.offsets[c.offsets[1:]] - loops.offsets[c.offsets[:-1]]
    return (1 + c.lengths + items).astype(np.int64)


def face_stream(mesh, cells: np.ndarray) -> np.ndarray:
    """The VTK_POLYHEDRON face streams of ``cells`` (in that order), concatenated: per cell
    its face count, then per outward face loop its vertex count and its vertices."""
    loops, _ = mesh.cell_face_loops  # cell-major: cell c's loops are rows cells.offsets[c]:[c + 1]
    nf = mesh.cells.lengths[cells].astype(np.int64)
    lr = spread(mesh.cells.offsets[cells], nf)
    ll = loops.lengths[lr].astype(np.int64)
    rank = np.repeat(np.arange(len(cells)), nf)  # the position in ``cells`` of every loop's cell
    pos = np.cumsum(ll + 1) - ll + rank  # one face-count slot per cell before its loops
    stream = np.empty(int((ll + 1).sum()) + len(cells), dtype=np.int64)
    first = np.cumsum(nf) - nf
    stream[pos[first] - 1] = nf
    stream[pos] = ll
    stream[spread(pos + 1, ll)] = loops.values[spread(loops.offsets[lr], ll)]
    return stream


def _segments(ends: np.ndarray, order: np.ndarray):
    """Indices that gather the segments (given by their ``ends``) in ``order``, and the
    new ends."""
    starts = ends - np.diff(np.concatenate([[0], ends]))
    n = (ends - starts)[order]
    idx = spread(starts[order], n)
    return idx, np.cumsum(n)


def file_order(mesh) -> np.ndarray:
    """The cell order of polyfem's VTU files: by VTK type (triangles, quads, polygons by
    degree; tetrahedra, pyramids, wedges, hexahedra, then polyhedra by vertex count), the
    mesh's order kept within a group: the blocks meshio regroups a file into, so that
    meshio's reader keeps the cell data with their cells."""
    if mesh.kind != "volume":
        return np.argsort(mesh.faces.lengths, kind="stable")
    t = mesh.cell_types
    rank = np.select([t == k for k in ("tetra", "pyramid", "wedge", "hexahedron")], [0, 1, 2, 3], 4)
    return np.lexsort((np.where(rank == 4, mesh.cell_vertices.lengths, 0), rank))


def _points3(mesh) -> np.ndarray:
    return mesh.points if mesh.dim == 3 else np.column_stack([mesh.points, np.zeros(mesh.n_vertices)])


@dataclass
class _Layout:
    """The dtype and shape of an array written in pieces."""

    dtype: np.dtype
    shape: tuple


class _Base64:
    """Base64 of a byte sequence handed over in pieces, written to a binary file as it
    comes: encoded in blocks of a multiple of 3 bytes, whose codes concatenate to the code
    of the whole (no padding inside), so that no array is ever copied whole."""

    def __init__(self, f):
        self.f, self.rest = f, b""

    def write(self, data) -> None:
        mv = memoryview(data).cast("B")
        i = 0
        if self.rest:
            i = min(3 - len(self.rest), len(mv))
            self.rest += bytes(mv[:i])
            if len(self.rest) < 3:
                return
            self.f.write(base64.b64encode(self.rest))
        full = i + (len(mv) - i) // 3 * 3
        for s in range(i, full, B64_BLOCK):
            self.f.write(base64.b64encode(mv[s:min(s + B64_BLOCK, full)]))
        self.rest = bytes(mv[full:])

    def close(self) -> None:
        if self.rest:
            self.f.write(base64.b64encode(self.rest))
        self.rest = b""


def _little(v: np.ndarray) -> np.ndarray:
    v = np.ascontiguousarray(v)
    return v.astype(v.dtype.newbyteorder("<"), copy=False)


def _write_array(f, name: str, values, components: list[str] | None = None, pieces=None) -> None:
    """One inline binary DataArray (base64 of a UInt64 byte count and the little-endian
    values), then a newline. ``pieces``: the values as consecutive parts (an iterable of
    arrays), ``values`` then only gives their dtype and shape (any array-like object with
    ``dtype``, ``shape``: :class:`_Layout`)."""
    dtype, shape = np.dtype(values.dtype), tuple(values.shape)
    kind = {"float64": "Float64", "int64": "Int64", "uint64": "UInt64", "uint8": "UInt8"}[str(dtype)]
    ncomp = 1 if len(shape) == 1 else int(np.prod(shape[1:]))
    names = "".join(f' ComponentName{i}="{c}"' for i, c in enumerate(components or []))
    comps = f' NumberOfComponents="{ncomp}"' if len(shape) > 1 else ""  # readers keep 1D arrays 1D without it
    f.write(f'<DataArray type="{kind}" Name="{name}"{comps}{names} format="binary">'.encode())
    enc = _Base64(f)
    enc.write(np.uint64(int(np.prod(shape)) * dtype.itemsize).tobytes())
    for p in ([values] if pieces is None else pieces):
        p = _little(np.asarray(p, dtype=dtype))
        if p.size:
            enc.write(p)
    enc.close()
    f.write(b"</DataArray>\n")


@dataclass
class Written:
    """The arrays a VTU file holds, as written (their types as declared in a ``.pvtu``)."""

    point_data: dict[str, np.ndarray]
    cell_data: dict[str, np.ndarray]


def _field(name, vals, n, what):
    """A field as written: booleans and bytes as UInt8, integers as Int64 (UInt64),
    everything else Float64; 2-vectors padded to 3."""
    vals = np.asarray(vals)
    if vals.dtype.kind == "b" or vals.dtype == np.uint8:
        vals = vals.astype(np.uint8)
    elif vals.dtype.kind == "i":
        vals = vals.astype(np.int64)
    elif vals.dtype.kind == "u":
        vals = vals.astype(np.uint64)
    else:
        vals = vals.astype(np.float64)
    if len(vals) != n:
        raise MeshError(f"{what}[{name!r}] has {len(vals)} rows, the mesh has {n}")
    if vals.ndim == 2 and vals.shape[1] == 2:
        vals = np.column_stack([vals, np.zeros(len(vals))])  # ParaView wants 3-vectors
    return vals


def write_vtu(path, mesh, point_data=None, cell_data=None, component_names=None) -> Written:
    """Write a mesh and its fields as a VTU file (XML version 1.0, binary inline, 64-bit
    header), the cells in the order of :func:`file_order` with native VTK types
    (:func:`cell_stream`).

    ``component_names`` (array name -> names) become the arrays' ``ComponentName``
    attributes, as ParaView shows and its tensor filters read them (e.g. a symmetric
    tensor's XX, YY, ZZ, XY, YZ, XZ). meshio and every VTK release read the file.

    The arrays are encoded and written as they are gathered, :data:`CELL_BLOCK` cells at a
    time (connectivity and face streams in file order), so that the file never stands in
    memory whole: its text is about 1.4 times its arrays.
    """
    order = file_order(mesh)
    cs = cell_stream(mesh, faces=False)
    n = len(cs.types)
    lengths = np.diff(np.concatenate([[0], cs.offsets]))
    starts = cs.offsets - lengths
    names = component_names or {}
    pts = _points3(mesh)
    pd = {k: _field(k, v, mesh.n_vertices, "point_data") for k, v in (point_data or {}).items()}
    cd = {k: _field(k, v, mesh.n_cells, "cell_data")[order] for k, v in (cell_data or {}).items()}
    if not np.array_equal(order, np.arange(mesh.n_cells)):
        cd.setdefault("cell", order)  # polyfem's cell index of every row: read_mesh restores the order
    blocks = [order[a:a + CELL_BLOCK] for a in range(0, n, CELL_BLOCK)]
    conn = (cs.connectivity[spread(starts[b], lengths[b])] for b in blocks)
    poly = cs.types[order] == POLYHEDRON
    with open(path, "wb") as f:
        f.write(('<?xml version="1.0"?>\n'
                 '<VTKFile type="UnstructuredGrid" version="1.0" byte_order="LittleEndian" header_type="UInt64">\n'
                 f'<UnstructuredGrid>\n<Piece NumberOfPoints="{len(pts)}" NumberOfCells="{n}">\n'
                 "<PointData>\n").encode())
        for k, v in pd.items():
            _write_array(f, k, v, names.get(k))
        f.write(b"</PointData>\n<CellData>\n")
        for k, v in cd.items():
            _write_array(f, k, v, names.get(k))
        f.write(b"</CellData>\n<Points>\n")
        _write_array(f, "Points", pts)
        f.write(b"</Points>\n<Cells>\n")
        _write_array(f, "connectivity", cs.connectivity, pieces=conn)
        _write_array(f, "offsets", np.cumsum(lengths[order]))
        _write_array(f, "types", cs.types[order])
        if poly.any():
            cells = order[poly]
            ends = np.full(n, -1, dtype=np.int64)
            ends[poly] = np.cumsum(face_stream_lengths(mesh)[cells])
            faces = (face_stream(mesh, cells[a:a + CELL_BLOCK]) for a in range(0, len(cells), CELL_BLOCK))
            _write_array(f, "faces", _Layout(np.dtype(np.int64), (int(ends[poly][-1]),)), pieces=faces)
            _write_array(f, "faceoffsets", ends)
        f.write(b"</Cells>\n</Piece>\n</UnstructuredGrid>\n</VTKFile>\n")
    return Written(pd, cd)


def to_pyvista(mesh, point_data=None, cell_data=None):
    """The mesh and its fields as a ``pyvista.UnstructuredGrid`` (cells in mesh order,
    native VTK types as :func:`cell_stream`)."""
    pv = import_held("pyvista")  # a Ctrl-C during VTK's import would leave it half-built

    cs = cell_stream(mesh)
    lengths = np.diff(np.r_[0, cs.offsets])
    if cs.faces is None:
        entries = cs.connectivity
    else:  # a polyhedron's entry is its face stream, another cell's its vertices
        poly = cs.faceoffsets >= 0
        lengths[poly] = np.diff(np.r_[0, cs.faceoffsets[poly]])
        vertex_items = np.repeat(~poly, lengths)
        entries = np.empty(int(lengths.sum()), dtype=np.int64)
        entries[vertex_items] = cs.connectivity[_segments(cs.offsets, np.flatnonzero(~poly))[0]]
        entries[~vertex_items] = cs.faces
    # VTK's legacy cell array: per cell its entry's length, then the entry
    head = np.cumsum(lengths + 1) - (lengths + 1)
    cells = np.empty(int(lengths.sum()) + len(lengths), dtype=np.int64)
    cells[head] = lengths
    body = np.ones(len(cells), dtype=bool)
    body[head] = False
    cells[body] = entries
    grid = pv.UnstructuredGrid(cells, cs.types, _points3(mesh))
    for k, v in (point_data or {}).items():
        grid.point_data[k] = _field(k, v, mesh.n_vertices, "point_data")
    for k, v in (cell_data or {}).items():
        grid.cell_data[k] = _field(k, v, mesh.n_cells, "cell_data")
    return grid


def pyvista_multiblock(grid):
    """A ``.vtm`` of one block."""
    pv = import_held("pyvista")  # a Ctrl-C during VTK's import would leave it half-built

    return pv.MultiBlock([grid])
