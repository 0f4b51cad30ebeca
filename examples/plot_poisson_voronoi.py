"""
Poisson on Voronoi polygons
===========================

The virtual-refinement element (``vr``, Bunge et al. 2020) on a Lloyd-relaxed Voronoi mesh
of the unit square: −Δu = f with the Dirichlet values and f derived from the exact
solution u = sin(πx) sinh(y).
"""

import polyfem
from _show import show

result = polyfem.run({"problem": "poisson", "element": "vr", "exact": "sin(pi*x)*sinh(y)",
                      "mesh": {"generate": "voronoi", "n": 8, "levels": 3, "seed": 1}}, write=False)
print(result.table())

# %%
# The finest level, its polygons and the solution:
show(result.levels[-1], title="vr on Voronoi polygons")
