"""VTU output per level: solution, exact solution and error as point data; a distributed
level as one piece per rank and a ``.pvtu`` index."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from polyfem.lazy import lazy_module
from polyfem.mesh.io import CELL_GID, GHOST, GID, OWNER, write_mesh

meshio = lazy_module("meshio")  # loaded when a file is written (start-up of the polyfem command)


def write_level_vtu(path, level):
    write_mesh(path, level.mesh, point_data=level.point_fields(), cell_data=level.cell_fields(),
               component_names=level.component_names())


def write_quadratic_vtu(path, level):
    """The FE function of a quadratic element on its P2 simplices (VTK_QUADRATIC_TRIANGLE or
    VTK_QUADRATIC_TETRA): ParaView interpolates it quadratically inside every simplex."""
    q = level.quadratic
    pts = q["points"]
    if pts.shape[1] == 2:
        pts = np.column_stack([pts, np.zeros(len(pts))])
    meshio.write(path, meshio.Mesh(pts, [(q["cell_type"], q["cells"])], point_data=q["point_data"]))


def write_pvd(path, files: list[str]):
    """A ParaView collection of the levels' VTU files (``timestep`` = level index): ParaView
    opens the study as one item and steps through the levels."""
    rows = "\n".join(f'    <DataSet timestep="{i}" group="" part="0" file="{f}"/>' for i, f in enumerate(files))
    Path(path).write_text('<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1">\n  <Collection>\n'
                          f"{rows}\n  </Collection>\n</VTKFile>\n")


_VTK_TYPES = {"float64": "Float64", "float32": "Float32", "int64": "Int64", "int32": "Int32", "uint8": "UInt8",
              "int8": "Int8", "uint32": "UInt32", "uint64": "UInt64"}


def piece_name(path, rank: int) -> str:
    """The file name of rank ``rank``'s piece of the ``.pvtu`` index ``path``."""
    return f"{Path(path).stem}_rank{rank}.vtu"


def write_piece(path, level, index: bool = False) -> list[str]:
    """A distributed level (``level.part``): this rank's piece of the ``.pvtu`` index
    ``path``, written by this rank: its cells and its ghost cells (``vtkGhostType`` 1:
    ParaView hides them), the fields, and the arrays that make the pieces a distributed
    mesh again (:func:`polyfem.mesh.distribute.read_part`): ``polyfem_gid`` and
    ``polyfem_owner`` per vertex, ``polyfem_cell_gid`` per cell. With ``index`` (one rank
    does it) also the ``.pvtu`` index of all ranks' pieces, its arrays declared as this
    piece holds them. Returns the written paths."""
    part = level.part
    path = Path(path)
    out = path.parent / piece_name(path, part.rank)
    cells = level.cell_fields() | {CELL_GID: part.cell_gid, GHOST: np.where(part.owned, 0, 1).astype(np.uint8)}
    m = write_mesh(out, part.mesh, point_data=level.point_fields() | {GID: part.gid, OWNER: part.owner},
                   cell_data=cells, component_names=level.component_names())
    if not index:
        return [str(out)]

    def decl(data):
        return "".join(f'      <PDataArray type="{_VTK_TYPES[str(a.dtype)]}" Name="{k}" '
                       f'NumberOfComponents="{1 if a.ndim == 1 else a.shape[1]}"/>\n' for k, a in data.items())

    point_arrays = {k: np.asarray(v) for k, v in m.point_data.items()}
    cell_arrays = {k: np.asarray(v) for k, v in m.cell_data.items()}
    pieces = "".join(f'    <Piece Source="{piece_name(path, r)}"/>\n' for r in range(part.parts))
    path.write_text('<?xml version="1.0"?>\n<VTKFile type="PUnstructuredGrid" version="1.0" '
                    'byte_order="LittleEndian" header_type="UInt64">\n  <PUnstructuredGrid GhostLevel="1">\n'
                    f"    <PPointData>\n{decl(point_arrays)}    </PPointData>\n"
                    f"    <PCellData>\n{decl(cell_arrays)}    </PCellData>\n"
                    '    <PPoints>\n      <PDataArray type="Float64" NumberOfComponents="3"/>\n    </PPoints>\n'
                    f"{pieces}  </PUnstructuredGrid>\n</VTKFile>\n")
    return [str(out), str(path)]
