"""XDMF output (``output.format: xdmf``): the levels of a case as one temporal collection
(``NAME.xdmf``, level i at time i) with their arrays in one HDF5 file (``NAME.h5``).

XDMF keeps the heavy data binary and out of the XML, so large runs write and open fast;
ParaView and VisIt read it. meshio's XDMF writer has no polygon or polyhedron cells, so the
topology is written here as XDMF's ``Mixed`` type, every cell in mesh order (cell data
stay in mesh order):

- polygons: ``4`` triangle, ``5`` quadrilateral, else ``3, k`` polygon, then the vertices;
- volume cells: ``6`` tetrahedron, ``7`` pyramid, ``8`` wedge, ``9`` hexahedron with the
  vertices in VTK's order (:meth:`polyfem.Mesh.vtk_connectivity`), and general polyhedra as
  ``16, n_faces`` then per outward face ``k`` and its vertices.

Every grid also names (``Information`` ``polyfem_cell_offsets``) the dataset of the cells'
starts in that array, which polyfem reads back by array operations (:mod:`polyfem.mesh.xdmf`).
Point fields of two components are padded to 3-vectors (ParaView's vectors). Quadratic
fields are written at the vertices only (their P2 simplices are in the VTU output).

A distributed run writes, per level, one grid and HDF5 file per rank
(``NAME_levelI_LABEL_rankR.xdmf`` / ``.h5``, with its ghost cells) and an index
``NAME_levelI_LABEL.xdmf`` that includes them (``xi:include``); ``NAME.xdmf`` is the
temporal collection of the levels' pieces.
"""

from __future__ import annotations

from pathlib import Path
from xml.sax.saxutils import quoteattr

import h5py
import numpy as np

from polyfem.mesh.io import CELL_GID, GHOST, GID, OWNER
from polyfem.mesh.xdmf import OFFSETS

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
    return (f'      <Attribute Name={quoteattr(name)} AttributeType="{kind}" Center="{center}">\n'
            f'        <DataItem Dimensions="{dims}" {ntype} Format="HDF">{fname}:/{group}/{center.lower()}/{name}'
            "</DataItem>\n      </Attribute>\n")


def _grid(h5, g: str, h5name: str, mesh, point_fields: dict, cell_fields: dict, name: str,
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
    return (f'    <Grid Name={quoteattr(name)} GridType="Uniform">\n'
            + (f'      <Time Value="{time}"/>\n' if time is not None else "")
            + f'      <Information Name="{OFFSETS}" Value="{h5name}:/{g}/cell_starts"/>\n'
            f'      <Topology TopologyType="Mixed" NumberOfElements="{mesh.n_cells}">\n'
            f'        <DataItem Dimensions="{len(topo)}" NumberType="Int" Precision="8" Format="HDF">'
            f"{h5name}:/{g}/topology</DataItem>\n      </Topology>\n"
            '      <Geometry GeometryType="XYZ">\n'
            f'        <DataItem Dimensions="{len(pts)} 3" NumberType="Float" Precision="8" Format="HDF">'
            f"{h5name}:/{g}/points</DataItem>\n      </Geometry>\n{attrs}    </Grid>\n")


def _document(grid: str, xinclude: bool = False) -> str:
    ns = ' xmlns:xi="http://www.w3.org/2001/XInclude"' if xinclude else ""
    return f'<?xml version="1.0"?>\n<Xdmf Version="3.0"{ns}>\n  <Domain>\n{grid}  </Domain>\n</Xdmf>\n'


def write_xdmf(path, levels) -> list[str]:
    """Write ``levels`` (LevelResult) to ``path`` (``.xdmf``) and its ``.h5``; returns both
    paths."""
    path = Path(path)
    h5path = path.with_suffix(".h5")
    with h5py.File(h5path, "w") as h5:
        grids = [_grid(h5, f"level{i}", h5path.name, lv.mesh, lv.point_fields(), lv.cell_fields(),
                       f"level{i}_{lv.label}", time=i) for i, lv in enumerate(levels)]
    path.write_text(_document('   <Grid Name="levels" GridType="Collection" CollectionType="Temporal">\n'
                              + "".join(grids) + "   </Grid>\n"))
    return [str(path), str(h5path)]


def xdmf_piece_name(path, rank: int) -> str:
    """The file name of rank ``rank``'s piece of the XDMF index ``path`` (its HDF5 file has
    the same stem)."""
    return f"{Path(path).stem}_rank{rank}.xdmf"


def _includes(pieces: list[str], indent: str) -> str:
    return "".join(f'{indent}<xi:include href={quoteattr(p)} xpointer="xpointer(//Xdmf/Domain/Grid)"/>\n'
                   for p in pieces)


def write_xdmf_piece(path, level, index: bool = False) -> list[str]:
    """A distributed level (``level.part``): this rank's piece of the XDMF index ``path``,
    written by this rank as one grid and HDF5 file — its cells and its ghost cells
    (``vtkGhostType`` 1), the fields, ``polyfem_gid`` and ``polyfem_owner`` per vertex,
    ``polyfem_cell_gid`` per cell (as the VTU pieces of :func:`polyfem.report.vtu.write_piece`).
    With ``index`` (one rank does it) also the index: a spatial collection that includes
    every rank's grid (``xi:include``). Returns the written paths."""
    part = level.part
    path = Path(path)
    piece = path.parent / xdmf_piece_name(path, part.rank)
    h5path = piece.with_suffix(".h5")
    cells = level.cell_fields() | {CELL_GID: part.cell_gid, GHOST: np.where(part.owned, 0, 1)}
    with h5py.File(h5path, "w") as h5:
        grid = _grid(h5, "piece", h5path.name, part.mesh, level.point_fields() | {GID: part.gid, OWNER: part.owner},
                     cells, f"{path.stem}_rank{part.rank}")
    piece.write_text(_document(grid))
    if not index:
        return [str(piece), str(h5path)]
    pieces = [xdmf_piece_name(path, r) for r in range(part.parts)]
    path.write_text(_document(f'   <Grid Name={quoteattr(path.stem)} GridType="Collection" CollectionType="Spatial">\n'
                              + _includes(pieces, "    ") + "   </Grid>\n", xinclude=True))
    return [str(piece), str(h5path), str(path)]


def write_xdmf_pieces_collection(path, indices: list[str], parts: int) -> str:
    """The levels of a distributed run as one temporal collection ``path``: level i (time
    i) a spatial collection of the pieces of the index ``indices[i]`` (their grids included
    directly, as ParaView keeps the times only so)."""
    path = Path(path)
    levels = "".join(f'    <Grid Name={quoteattr(Path(ix).stem)} GridType="Collection" CollectionType="Spatial">\n'
                     f'      <Time Value="{i}"/>\n'
                     + _includes([xdmf_piece_name(ix, r) for r in range(parts)], "      ") + "    </Grid>\n"
                     for i, ix in enumerate(indices))
    path.write_text(_document('   <Grid Name="levels" GridType="Collection" CollectionType="Temporal">\n'
                              + levels + "   </Grid>\n", xinclude=True))
    return str(path)
