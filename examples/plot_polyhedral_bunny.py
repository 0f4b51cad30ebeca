"""
Poisson on polyhedra of the Stanford bunny
==========================================

A closed surface of the user's own: the Stanford bunny (``../shared/data/models``; where it
is absent, the torus family stands in). ``mesh.polyhedral`` closes the scan's holes, removes
95 % of its triangles, fills it with fTetWild tetrahedra (surface simplified within 1 % of
its size) and takes their polyhedral dual, cut at the surface; ``vr`` then solves
−Δu = 1 inside, u = 0 on the surface.
"""

import polyfem
from _show import MODELS, show

bunny = MODELS / "stanford-bunny.obj"
if bunny.is_file():
    source = {"file": str(bunny)}
    fill = {"edge_length": 0.01, "fill_holes": True, "decimate": 0.95, "simplify": True, "epsilon": 0.01}
else:
    source, fill = {"generate": "torus"}, {"edge_length": 0.25}
result = polyfem.run({"problem": "poisson", "element": "vr", "rhs": 1, "mesh": {**source, "polyhedral": fill}},
                     write=False)
level = result.levels[0]
cells = level.mesh
print(f"{cells.n_cells} polyhedra (mean {cells.cells.lengths.mean():.1f} faces), {level.n_dofs} unknowns, "
      f"max u = {level.u.max():.4g}")
show(level, title="vr Poisson on the dual polyhedra, f = 1, u = 0 on the surface", view=[1, 0.6, 1], up=[0, 1, 0])
