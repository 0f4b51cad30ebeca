"""
Poisson on the Stanford bunny
=============================

A closed surface of the user's own: the Stanford bunny (``../shared/data/models``; where it
is absent, the torus family stands in). Its holes are closed
(``polyfem.geometry.fill_holes``), it is decimated to a tenth of its triangles (pyvista),
filled with fTetWild tetrahedra (``mesh.tetrahedralize`` of a case), then solved with
``vr``: −Δu = 1 inside, u = 0 on the surface.
"""

import tempfile
from pathlib import Path

import numpy as np
import pyvista as pv

import polyfem
from polyfem import geometry as geo
from _show import MODELS, show

bunny = MODELS / "stanford-bunny.obj"
if bunny.is_file():
    closed = geo.fill_holes(polyfem.read_mesh(bunny), keep=None)
    tri = closed.faces.values.reshape(-1, 3)
    coarse = pv.PolyData(closed.points, np.hstack([np.full((len(tri), 1), 3), tri]).ravel()).decimate(0.9)
    surface = polyfem.Mesh(np.asarray(coarse.points), coarse.faces.reshape(-1, 4)[:, 1:])
    path = Path(tempfile.mkdtemp()) / "bunny_closed.obj"
    polyfem.write_mesh(path, surface)
    extent = float((surface.points.max(axis=0) - surface.points.min(axis=0)).max())
    source, size = {"file": str(path)}, 0.05 * extent
else:
    source, size = {"generate": "torus"}, 0.25
result = polyfem.run({"problem": "poisson", "element": "vr", "rhs": 1,
                      "mesh": {**source, "tetrahedralize": {"edge_length": size}}}, write=False)
level = result.levels[0]
print(f"{level.mesh.n_cells} tetrahedra, {level.n_dofs} unknowns, max u = {level.u.max():.4g}")
show(level, title="vr Poisson, f = 1, u = 0 on the surface", view=[0.3, 0.2, 1], up=[0, 1, 0])
