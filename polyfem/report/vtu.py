"""VTU output per level: solution, exact solution and error as point data."""

from __future__ import annotations

from pathlib import Path

import meshio
import numpy as np

from polyfem.mesh.io import write_mesh
from polyfem.mesh.partition import cell_submesh, sfc_partition


def write_level_vtu(path, level):
    write_mesh(path, level.mesh, point_data=level.point_fields(), cell_data=level.cell_fields())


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


def write_pieces(path, level, ranks: int) -> list[str]:
    """A level solved on ``ranks`` MPI ranks: one VTU piece per rank (its cells, as the
    Morton partition of the run gave them) and the ``.pvtu`` index ``path`` that ParaView
    opens as one mesh. Returns the written paths (pieces first)."""
    path = Path(path)
    part = sfc_partition(level.mesh, ranks)
    fields, cells = level.point_fields(), level.cell_fields()
    names, arrays = [], None
    for r in range(ranks):
        sel = np.flatnonzero(part == r)
        sub, vmap = cell_submesh(level.mesh, sel)
        name = f"{path.stem}_rank{r}.vtu"
        write_mesh(path.parent / name, sub, point_data={k: np.asarray(v)[vmap] for k, v in fields.items()},
                   cell_data={k: np.asarray(v)[sel] for k, v in cells.items()})
        names.append(name)
        if arrays is None:  # the arrays as the piece holds them: names, types, components
            m = meshio.read(path.parent / name)
            arrays = ({k: np.asarray(v) for k, v in m.point_data.items()},
                      {k: np.asarray(v[0]) for k, v in m.cell_data.items()})

    def decl(data):
        return "".join(f'      <PDataArray type="{_VTK_TYPES[str(a.dtype)]}" Name="{k}" '
                       f'NumberOfComponents="{1 if a.ndim == 1 else a.shape[1]}"/>\n' for k, a in data.items())

    pieces = "".join(f'    <Piece Source="{n}"/>\n' for n in names)
    path.write_text('<?xml version="1.0"?>\n<VTKFile type="PUnstructuredGrid" version="1.0" '
                    'byte_order="LittleEndian" header_type="UInt64">\n  <PUnstructuredGrid GhostLevel="0">\n'
                    f"    <PPointData>\n{decl(arrays[0])}    </PPointData>\n"
                    f"    <PCellData>\n{decl(arrays[1])}    </PCellData>\n"
                    '    <PPoints>\n      <PDataArray type="Float64" NumberOfComponents="3"/>\n    </PPoints>\n'
                    f"{pieces}  </PUnstructuredGrid>\n</VTKFile>\n")
    return [str(path.parent / n) for n in names] + [str(path)]
