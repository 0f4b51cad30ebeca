"""VTU output per level: solution, exact solution and error as point data."""

from __future__ import annotations

import meshio
import numpy as np

from polyfem.mesh.io import write_mesh

VTK_TYPES = {"tetra": 10, "hexahedron": 12, "wedge": 13, "pyramid": 14, "polyhedron": 42}


def level_fields(level) -> dict:
    """Point data of a level at the mesh vertices (DoFs that sit at vertices)."""
    vd = level.vertex_dofs
    u = np.asarray(level.u)
    pd = {}
    if level.modes is not None:
        for i in range(min(level.modes.shape[1], 12)):
            pd[f"mode_{i}"] = level.modes[vd, i]
        pd["solution"] = level.modes[vd, min(1, level.modes.shape[1] - 1)]
        return pd
    if u.ndim == 1:
        pd["solution"] = u[vd]
        if level.exact is not None:
            pd["exact"] = level.exact[vd]
            pd["error"] = u[vd] - level.exact[vd]
    else:
        if level.pressure is not None:
            pd["pressure"] = level.pressure
        pd["displacement"] = u[vd]
        pd["displacement_magnitude"] = np.linalg.norm(u[vd], axis=1)
        if level.exact is not None:
            pd["exact"] = level.exact[vd]
            pd["error"] = u[vd] - level.exact[vd]
            pd["error_magnitude"] = np.linalg.norm(pd["error"], axis=1)
    return pd


def cell_fields(mesh) -> dict:
    if mesh.kind == "volume":
        return {"cell_type": np.array([VTK_TYPES[t] for t in mesh.cell_types], dtype=np.int32),
                "volume": mesh.cell_volumes, "faces": mesh.cells.lengths.astype(np.int32)}
    return {"area": mesh.face_areas, "degree": mesh.faces.lengths.astype(np.int32)}


def write_level_vtu(path, level):
    write_mesh(path, level.mesh, point_data=level_fields(level), cell_data=cell_fields(level.mesh) | level.cell_data)


def write_quadratic_vtu(path, level):
    """The FE function of a quadratic element on its P2 simplices (VTK_QUADRATIC_TRIANGLE or
    VTK_QUADRATIC_TETRA): ParaView interpolates it quadratically inside every simplex."""
    q = level.quadratic
    pts = q["points"]
    if pts.shape[1] == 2:
        pts = np.column_stack([pts, np.zeros(len(pts))])
    meshio.write(path, meshio.Mesh(pts, [(q["cell_type"], q["cells"])], point_data=q["point_data"]))
