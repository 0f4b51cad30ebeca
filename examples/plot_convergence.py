"""
The course's convergence study
==============================

Every polygon element of the course on the same sequence of non-convex (chevron) meshes:
nodal RMSE against h, with the rates the tables of the course report (2 for the linear
elements). The full reproduction of the published tables is ``scripts/reproduce_course.py``
(docs/reproduction.md).
"""

import matplotlib.pyplot as plt

import polyfem

elements = ["p1", "aw11", "degoes20", "vr", {"name": "vr", "virtual_vertex": "trace"}, "diamond", "harmonic"]
study = {"problem": "poisson", "exact": "sin(pi*x)*sinh(y)", "mesh": {"generate": "concave", "n": 4, "levels": 4}}
fig, ax = plt.subplots(figsize=(6.5, 4.5))
for el in elements:
    if el == "p1":
        case = {**study, "mesh": {"generate": "irregular_triangles", "n": 4, "levels": 4, "seed": 1}}
        label = "p1 (triangles)"
    else:
        case = {**study, "element": el}
        label = el if isinstance(el, str) else "vr, trace point"
    r = polyfem.run({**case, "element": el}, write=False)
    h = [lv.h for lv in r.levels]
    rmse = [lv.errors["rmse"] for lv in r.levels]
    ax.loglog(h, rmse, "o-", label=f"{label}: rate {r.rates('rmse')[-1]:.2f}")
ax.set_xlabel("mean edge length h")
ax.set_ylabel("nodal RMSE")
ax.legend(fontsize=8)
ax.grid(True, which="both", alpha=0.3)
fig.tight_layout()
