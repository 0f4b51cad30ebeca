"""
Quadratic against linear virtual refinement
===========================================

``vr`` of order 1 and 2 (Bunge et al. 2022, vertex and edge DoFs) on Voronoi polygons:
the error per degree of freedom, and the rates 2 and 3 of the nodal error.
"""

import matplotlib.pyplot as plt

import polyfem

fig, ax = plt.subplots(figsize=(6.5, 4.5))
for order in (1, 2):
    r = polyfem.run({"problem": "poisson", "element": {"name": "vr", "order": order}, "exact": "sin(pi*x)*sinh(y)",
                     "mesh": {"generate": "voronoi", "n": 4, "levels": 4, "seed": 2}}, write=False)
    ax.loglog([lv.n_dofs for lv in r.levels], [lv.errors["h1"] for lv in r.levels], "o-",
              label=f"vr order {order}: H1 rate {r.rates('h1')[-1]:.2f}, RMSE rate {r.rates('rmse')[-1]:.2f}")
ax.set_xlabel("degrees of freedom")
ax.set_ylabel("H1 error")
ax.legend(fontsize=8)
ax.grid(True, which="both", alpha=0.3)
fig.tight_layout()
