"""VTU output per level: solution, exact solution and error as point data."""

from __future__ import annotations

from pathlib import Path

import meshio
import numpy as np

from polyfem.mesh.io import write_mesh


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
