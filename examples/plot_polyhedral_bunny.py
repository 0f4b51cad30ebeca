"""
Poisson on the Stanford bunny
=============================

A closed surface of the user's own: the Stanford bunny (``../shared/data/models``; where it
is absent, the torus family stands in), its holes closed (``polyfem.geometry.fill_holes``),
filled with fTetWild tetrahedra (``mesh.tetrahedralize``), then ``vr`` Poisson with u = 0 on
the surface and f = 1.
"""

import tempfile
from pathlib import Path

import polyfem
from polyfem import geometry as geo
from _show import MODELS, show

bunny = MODELS / "stanford-bunny.obj"
if bunny.is_file():
    surface = geo.fill_holes(polyfem.read_mesh(bunny), keep=None)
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
show(level, title="vr Poisson, f = 1, u = 0 on the surface")
