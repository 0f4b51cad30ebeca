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

import numpy as np

from polyfem.lazy import lazy_module
from polyfem.mesh.xdmf import CELL_GID, GHOST, GID, OWNER, grid_xml, xdmf_document

h5py = lazy_module("h5py")  # loaded when a file is written (start-up of the polyfem command)


def write_xdmf(path, levels) -> list[str]:
    """Write ``levels`` (LevelResult) to ``path`` (``.xdmf``) and its ``.h5``; returns both
    paths."""
    path = Path(path)
    h5path = path.with_suffix(".h5")
    with h5py.File(h5path, "w") as h5:
        grids = [grid_xml(h5, f"level{i}", h5path.name, lv.mesh, lv.point_fields(), lv.cell_fields(),
                       f"level{i}_{lv.label}", time=i) for i, lv in enumerate(levels)]
    path.write_text(xdmf_document('   <Grid Name="levels" GridType="Collection" CollectionType="Temporal">\n'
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
        grid = grid_xml(h5, "piece", h5path.name, part.mesh, level.point_fields() | {GID: part.gid, OWNER: part.owner},
                     cells, f"{path.stem}_rank{part.rank}")
    piece.write_text(xdmf_document(grid))
    if not index:
        return [str(piece), str(h5path)]
    pieces = [xdmf_piece_name(path, r) for r in range(part.parts)]
    path.write_text(xdmf_document(f'   <Grid Name={quoteattr(path.stem)} GridType="Collection" CollectionType="Spatial">\n'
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
    path.write_text(xdmf_document('   <Grid Name="levels" GridType="Collection" CollectionType="Temporal">\n'
                              + levels + "   </Grid>\n", xinclude=True))
    return str(path)
