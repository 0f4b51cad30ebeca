"""Reading and writing XDMF meshes: the files polyfem writes (:mod:`polyfem.report.xdmf`, and
serial run, and the pieces of a distributed run (one XDMF grid and HDF5 file per rank,
gathered by an index of ``xi:include`` elements, as ParaView opens them).

The grid's ``Mixed`` topology lists every cell as a type code and its vertices (polygons:
``4`` triangle, ``5`` quadrilateral, ``3, k`` polygon; volumes: ``6`` tetrahedron, ``7``
pyramid, ``8`` wedge, ``9`` hexahedron in VTK's vertex order, ``16, n_faces`` then ``k`` and
the vertices of every face). Where the cells start is not in that array without a walk over
all of them; polyfem writes the starts beside it (HDF5 dataset named by the grid's
``Information`` ``polyfem_cell_offsets``), so that the topology is decoded by array
operations. XDMF files of other programs are read by meshio (:func:`polyfem.mesh.io.read_mesh`).
"""

from __future__ import annotations

import html
import warnings
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from polyfem.errors import MeshError
from polyfem.lazy import lazy_module
from polyfem.mesh.mesh import CELL_FACES, CellLoops, Mesh
from polyfem.mesh.ragged import Ragged, spread

h5py = lazy_module("h5py")  # loaded with the first XDMF file read or written

#: the grid's Information naming the HDF5 dataset of the cells' starts in the topology
OFFSETS = "polyfem_cell_offsets"
#: XDMF Mixed codes of the volume cells of fixed type -> (type, number of vertices)
VOLUME_CODES = {6: ("tetra", 4), 7: ("pyramid", 5), 8: ("wedge", 6), 9: ("hexahedron", 8)}
POLYHEDRON = 16
#: polygons: 3 (a general polygon: its size, then its vertices), 4 triangle, 5 quadrilateral
POLYGON_CODES = (3, 4, 5)
_XI = "{http://www.w3.org/2001/XInclude}include"
#: the arrays of a piece written by a distributed polyfem run (besides the fields)
GID, OWNER, CELL_GID, GHOST = "polyfem_gid", "polyfem_owner", "polyfem_cell_gid", "vtkGhostType"


def _quoted(text: str) -> str:
    """An XML attribute value in double quotes (xml.sax.saxutils.quoteattr would load
    urllib.request at start-up)."""
    return f'"{html.escape(text, quote=True)}"'


def _parse(path: Path) -> ET.Element:
    if not path.is_file():
        raise MeshError(f"{path}: no such mesh file")
    try:
        return ET.parse(path).getroot()
    except ET.ParseError as exc:
        raise MeshError(f"{path}: not a valid XDMF file ({exc})") from None


def _collection(path: Path, root: ET.Element) -> ET.Element | None:
    """The Domain's top grid."""
    domain = root.find("Domain")
    if domain is None:
        raise MeshError(f"{path}: no Domain element (not an XDMF file?)")
    return domain.find("Grid")


def xdmf_pieces(path) -> list[Path]:
    """The piece files of a distributed run's XDMF index (a spatial collection of
    ``xi:include`` elements, paths relative to the index), in rank order; [] when the file
    is no such index. A temporal collection of levels gives the pieces of its last level,
    with a warning naming it."""
    path = Path(path)
    grid = _collection(path, _parse(path))
    if grid is None:
        return []
    levels = [g for g in grid.findall("Grid") if g.get("CollectionType") == "Spatial"]
    if grid.get("CollectionType") == "Spatial":
        levels = [grid]
    if not levels:
        return []
    if len(levels) > 1:
        warnings.warn(f"{path}: {len(levels)} levels; the mesh of the last one ({levels[-1].get('Name')}) is read",
                      stacklevel=2)
    hrefs = [inc.get("href") for inc in levels[-1].findall(_XI)]
    if not hrefs or any(h is None for h in hrefs):
        raise MeshError(f"{path}: a spatial collection without xi:include pieces (or one without href)")
    return [path.parent / h for h in hrefs]


def _dataset(path: Path, ref: str, h5files: dict) -> np.ndarray:
    """The HDF5 dataset ``file.h5:/group/name`` (relative to the XDMF file)."""
    name, sep, inner = ref.strip().partition(":")
    if not sep:
        raise MeshError(f"{path}: DataItem {ref.strip()!r} is not of the form file.h5:/dataset")
    file = path.parent / name
    if file not in h5files:
        if not file.is_file():
            raise MeshError(f"{path}: its HDF5 file {file} is missing")
        h5files[file] = h5py.File(file, "r")
    try:
        return np.asarray(h5files[file][inner])
    except KeyError:
        raise MeshError(f"{path}: {file} has no dataset {inner}") from None


def _item(path: Path, element: ET.Element, what: str, h5files: dict) -> np.ndarray:
    item = element.find("DataItem")
    if item is None or item.get("Format", "XML") != "HDF":
        raise MeshError(f"{path}: {what} has no HDF DataItem (polyfem reads the XDMF files it writes)")
    return _dataset(path, item.text or "", h5files)


def uniform_grids(path) -> list[ET.Element]:
    """The Uniform grids of an XDMF file (the levels of a temporal collection, in order)."""
    path = Path(path)
    grid = _collection(path, _parse(path))
    if grid is None:
        raise MeshError(f"{path}: no Grid in the Domain")
    return [grid] if grid.get("GridType", "Uniform") == "Uniform" else \
        [g for g in grid.iter("Grid") if g.get("GridType", "Uniform") == "Uniform"]


def is_polyfem_grid(grid: ET.Element) -> bool:
    """Whether the grid carries polyfem's cell starts (and can be decoded here)."""
    return any(i.get("Name") == OFFSETS for i in grid.findall("Information"))


def read_xdmf_grid(path, grid: ET.Element | None = None):
    """(mesh, point arrays, cell arrays) of one Uniform grid written by polyfem (the only
    grid of ``path`` when ``grid`` is None), cells in the file's order.

    Raises
    ------
    MeshError
        A missing HDF5 file or dataset, a grid without polyfem's cell starts, a topology
        code polyfem does not write, or a defect the mesh validation finds.
    """
    path = Path(path)
    if grid is None:
        grids = uniform_grids(path)
        if len(grids) != 1:
            raise MeshError(f"{path}: {len(grids)} grids; one is expected here")
        grid = grids[0]
    info = next((i for i in grid.findall("Information") if i.get("Name") == OFFSETS), None)
    if info is None:
        raise MeshError(f"{path}: grid {grid.get('Name')!r} has no {OFFSETS} (not written by polyfem)")
    topo_el, geo_el = grid.find("Topology"), grid.find("Geometry")
    if topo_el is None or geo_el is None or topo_el.get("TopologyType") != "Mixed":
        raise MeshError(f"{path}: grid {grid.get('Name')!r} needs a Mixed Topology and a Geometry")
    h5files: dict = {}
    try:
        topo = _item(path, topo_el, "Topology", h5files).astype(np.int64).ravel()
        points = _item(path, geo_el, "Geometry", h5files).astype(np.float64).reshape(-1, 3)
        starts = _dataset(path, info.get("Value", ""), h5files).astype(np.int64).ravel()
        point_data, cell_data = {}, {}
        for a in grid.findall("Attribute"):
            (point_data if a.get("Center") == "Node" else cell_data)[a.get("Name")] = \
                _item(path, a, f"Attribute {a.get('Name')!r}", h5files)
    finally:
        for h in h5files.values():
            h.close()
    if len(starts) and (starts.min() < 0 or starts.max() >= len(topo)):
        raise MeshError(f"{path}: {OFFSETS} points outside the topology of {len(topo)} entries")
    codes = topo[starts]
    bad = np.flatnonzero(~np.isin(codes, list(POLYGON_CODES) + list(VOLUME_CODES) + [POLYHEDRON]))
    if len(bad):
        raise MeshError(f"{path}: cell {int(bad[0])} has the topology code {int(codes[bad[0]])}; polyfem writes "
                        "3, 4, 5 (polygons), 6, 7, 8, 9, 16 (volume cells)")
    volume = np.isin(codes, list(VOLUME_CODES) + [POLYHEDRON])
    if volume.any() and not volume.all():
        raise MeshError(f"{path}: cell {int(np.flatnonzero(volume != volume[0])[0])} is a "
                        f"{'polygon' if volume[0] else 'volume cell'} in a mesh of "
                        f"{'volume cells' if volume[0] else 'polygons'}")
    if len(starts) and not volume.any() and np.allclose(points[:, 2], 0.0):
        points = points[:, :2]
    loops = _volume_loops(path, topo, starts, codes) if volume.any() else _polygons(path, topo, starts, codes)
    mesh = Mesh(points, cells=loops, source=str(path)) if volume.any() else Mesh(points, loops, source=str(path))
    return mesh, point_data, cell_data


def _polygons(path, topo, starts, codes) -> Ragged:
    head = np.where(codes == 3, 2, 1)
    k = np.select([codes == 4, codes == 5], [3, 4], topo[np.minimum(starts + 1, len(topo) - 1)])
    _check_within(path, topo, starts + head + k, np.arange(len(codes)))
    return Ragged(topo[spread(starts + head, k)], np.concatenate([[0], np.cumsum(k)]))


def _check_within(path, topo, ends, cells):
    """Every cell's tokens end inside the topology array."""
    out = np.flatnonzero(ends > len(topo))
    if len(out):
        raise MeshError(f"{path}: cell {int(cells[out[0]])} runs past the end of the topology "
                        f"({len(topo)} entries): a wrong size in it or in {OFFSETS}")


def _volume_loops(path, topo, starts, codes) -> CellLoops:
    """The face loops of the volume cells (fixed types from :data:`CELL_FACES`,
    polyhedra walked face by face for all of them at once) with the cell of every loop."""
    values, lengths, owner = [], [], []
    for code, (t, n) in VOLUME_CODES.items():
        cells = np.flatnonzero(codes == code)
        if not len(cells):
            continue
        _check_within(path, topo, starts[cells] + 1 + n, cells)
        conn = topo[starts[cells][:, None] + 1 + np.arange(n)]
        tmpl = CELL_FACES[t]
        values.append(np.concatenate([conn[:, f] for f in tmpl], axis=1).ravel())
        lengths.append(np.tile([len(f) for f in tmpl], len(cells)))
        owner.append(np.repeat(cells, len(tmpl)))
    poly = np.flatnonzero(codes == POLYHEDRON)
    if len(poly):
        nf = topo[starts[poly] + 1]
        few = np.flatnonzero(nf < 4)
        if len(few):
            raise MeshError(f"{path}: cell {int(poly[few[0]])} has {int(nf[few[0]])} faces; a closed polyhedron "
                            "needs at least 4")
        pos = starts[poly] + 2
        face_start, face_len, face_cell, face_rank = [], [], [], []
        for j in range(int(nf.max())):  # the j-th face of every polyhedron that has one: a loop over face ranks
            live = np.flatnonzero(nf > j)
            _check_within(path, topo, pos[live] + 1, poly[live])
            k = topo[pos[live]]
            _check_within(path, topo, pos[live] + 1 + k, poly[live])
            face_start.append(pos[live] + 1)
            face_len.append(k)
            face_cell.append(poly[live])
            face_rank.append(np.full(len(live), j))
            pos[live] += 1 + k
        face_start, face_len = np.concatenate(face_start), np.concatenate(face_len)
        face_cell, face_rank = np.concatenate(face_cell), np.concatenate(face_rank)
        order = np.lexsort((face_rank, face_cell))
        face_start, face_len, face_cell = face_start[order], face_len[order], face_cell[order]
        values.append(topo[spread(face_start, face_len)])
        lengths.append(face_len)
        owner.append(face_cell)
    owner = np.concatenate(owner)
    by = np.argsort(owner, kind="stable")  # the loops grouped by cell, each cell's faces in file order
    lengths = np.concatenate(lengths)
    values = np.concatenate(values)[spread((np.cumsum(lengths) - lengths)[by], lengths[by])]
    return CellLoops(Ragged(values, np.concatenate([[0], np.cumsum(lengths[by])])), owner[by])


# ------------------------------------------------------------------ writing
XDMF_CODES = {"tetra": 6, "pyramid": 7, "wedge": 8, "hexahedron": 9}


def _rows(lengths: np.ndarray):
    """Start of every row in the flat array of rows of the given lengths, and its size."""
    starts = np.concatenate([[0], np.cumsum(lengths)[:-1]]).astype(np.int64)
    return starts, int(np.sum(lengths))


def xdmf_topology(mesh, starts: bool = False):
    """The ``Mixed`` topology array of ``mesh`` (int64), cells in mesh order; with
    ``starts`` also (n_cells,) where every cell starts in it."""
    topo, first = _topology(mesh)
    return (topo, first) if starts else topo


def _topology(mesh):
    if mesh.kind != "volume":
        f = mesh.faces
        k = f.lengths
        head = np.where(k > 4, 2, 1)
        starts, n = _rows(head + k)
        out = np.empty(n, dtype=np.int64)
        out[starts] = np.select([k == 3, k == 4], [4, 5], 3)
        big = k > 4
        out[starts[big] + 1] = k[big]
        out[np.repeat(starts + head, k) + (np.arange(len(f.values)) - np.repeat(f.offsets[:-1], k))] = f.values
        return out, starts
    types = mesh.cell_types
    loops, owner = mesh.cell_face_loops
    nfaces = mesh.cells.lengths
    lengths = np.zeros(mesh.n_cells, dtype=np.int64)
    fixed = {t: np.flatnonzero(types == t) for t in XDMF_CODES}
    for t, cells in fixed.items():
        lengths[cells] = 1 + {"tetra": 4, "pyramid": 5, "wedge": 6, "hexahedron": 8}[t]
    poly = types == "polyhedron"
    loop_len = loops.lengths + 1  # k, then the vertices
    per_cell = np.bincount(owner, weights=loop_len, minlength=mesh.n_cells).astype(np.int64)
    lengths[poly] = 2 + per_cell[poly]
    starts, n = _rows(lengths)
    out = np.empty(n, dtype=np.int64)
    for t, cells in fixed.items():
        if len(cells):
            conn = mesh.vtk_connectivity(cells, t)
            out[starts[cells]] = XDMF_CODES[t]
            out[starts[cells][:, None] + 1 + np.arange(conn.shape[1])] = conn
    if poly.any():
        pc = np.flatnonzero(poly)
        out[starts[pc]] = 16
        out[starts[pc] + 1] = nfaces[pc]
        sel = poly[owner]  # the loops of polyhedral cells, cell-major
        lid = np.flatnonzero(sel)
        ll = loop_len[lid]
        # a loop's place: its cell's start + 2 + the lengths of the cell's earlier loops
        csum = np.cumsum(ll) - ll
        first = np.concatenate([[0], np.flatnonzero(np.diff(owner[lid])) + 1])
        cell_base = np.repeat(csum[first], np.diff(np.concatenate([first, [len(lid)]])))
        lstart = starts[owner[lid]] + 2 + (csum - cell_base)
        out[lstart] = loops.lengths[lid]
        k = loops.lengths[lid]
        ent = np.repeat(loops.offsets[lid], k) + (np.arange(k.sum()) - np.repeat(np.cumsum(k) - k, k))
        out[np.repeat(lstart + 1, k) + (np.arange(k.sum()) - np.repeat(np.cumsum(k) - k, k))] = loops.values[ent]
    return out, starts


def _attribute(h5, group: str, name: str, values, center: str, fname: str) -> str:
    a = np.asarray(values)
    if a.ndim == 2 and a.shape[1] == 2 and center == "Node":
        a = np.column_stack([a, np.zeros(len(a))])
    if a.ndim == 1:
        kind, dims = "Scalar", f"{len(a)}"
    elif a.shape[1] == 3:
        kind, dims = "Vector", f"{len(a)} 3"
    elif a.shape[1] == 6:
        kind, dims = "Tensor6", f"{len(a)} 6"
    else:
        kind, dims = "Matrix", f"{a.shape[0]} {a.shape[1]}"
    if name == GHOST:  # VTK's ghost array is unsigned char (1: a ghost cell, hidden by ParaView)
        a = a.astype(np.uint8)
        ntype = 'NumberType="UChar" Precision="1"'
    elif np.issubdtype(a.dtype, np.integer):
        a = a.astype(np.int64)
        ntype = 'NumberType="Int" Precision="8"'
    else:
        a = a.astype(np.float64)
        ntype = 'NumberType="Float" Precision="8"'
    h5[f"{group}/{center.lower()}/{name}"] = a
    return (f'      <Attribute Name={_quoted(name)} AttributeType="{kind}" Center="{center}">\n'
            f'        <DataItem Dimensions="{dims}" {ntype} Format="HDF">{fname}:/{group}/{center.lower()}/{name}'
            "</DataItem>\n      </Attribute>\n")


def grid_xml(h5, g: str, h5name: str, mesh, point_fields: dict, cell_fields: dict, name: str,
          time: int | None = None) -> str:
    """Write the datasets of one mesh and its fields under group ``g`` of ``h5``; returns
    the XML of its Uniform grid (with the cells' starts as polyfem's Information, so that
    :func:`polyfem.mesh.xdmf.read_xdmf_grid` decodes the topology by array operations)."""
    pts = mesh.points if mesh.dim == 3 else np.column_stack([mesh.points, np.zeros(mesh.n_vertices)])
    topo, starts = xdmf_topology(mesh, starts=True)
    h5[f"{g}/points"] = pts.astype(np.float64)
    h5[f"{g}/topology"] = topo
    h5[f"{g}/cell_starts"] = starts.astype(np.int64)
    attrs = "".join(_attribute(h5, g, n, v, "Node", h5name) for n, v in point_fields.items())
    attrs += "".join(_attribute(h5, g, n, v, "Cell", h5name) for n, v in cell_fields.items())
    return (f'    <Grid Name={_quoted(name)} GridType="Uniform">\n'
            + (f'      <Time Value="{time}"/>\n' if time is not None else "")
            + f'      <Information Name="{OFFSETS}" Value="{h5name}:/{g}/cell_starts"/>\n'
            f'      <Topology TopologyType="Mixed" NumberOfElements="{mesh.n_cells}">\n'
            f'        <DataItem Dimensions="{len(topo)}" NumberType="Int" Precision="8" Format="HDF">'
            f"{h5name}:/{g}/topology</DataItem>\n      </Topology>\n"
            '      <Geometry GeometryType="XYZ">\n'
            f'        <DataItem Dimensions="{len(pts)} 3" NumberType="Float" Precision="8" Format="HDF">'
            f"{h5name}:/{g}/points</DataItem>\n      </Geometry>\n{attrs}    </Grid>\n")


def xdmf_document(grid: str, xinclude: bool = False) -> str:
    ns = ' xmlns:xi="http://www.w3.org/2001/XInclude"' if xinclude else ""
    return f'<?xml version="1.0"?>\n<Xdmf Version="3.0"{ns}>\n  <Domain>\n{grid}  </Domain>\n</Xdmf>\n'


def write_xdmf_mesh(path, mesh, point_data=None, cell_data=None) -> None:
    """One mesh and its fields as an XDMF grid (``path``) with its HDF5 file (same stem,
    ``.h5``): the ``Mixed`` topology above, cells in mesh order."""
    path = Path(path)
    h5path = path.with_suffix(".h5")
    with h5py.File(h5path, "w") as h5:
        grid = grid_xml(h5, "mesh", h5path.name, mesh, dict(point_data or {}), dict(cell_data or {}), path.stem)
    path.write_text(xdmf_document(grid))
