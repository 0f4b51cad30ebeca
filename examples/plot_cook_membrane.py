"""
Cook's membrane
===============

The tapered cantilever of Cook (1974) in plane strain, nearly incompressible (ν = 0.4999),
E = 250, a total shear of 100 on its right end: the vertical displacement of the upper
right corner against the value 7.77 the mixed formulations converge to. The displacement
formulation with linear ``vr`` locks; quadratic ``vr`` with the linear pressure of ``vr``
(the mixed u–p formulation) does not. The cases are ``cases/cook_membrane*.yaml``.
"""

import matplotlib.pyplot as plt

import polyfem
from _show import show

base = {"problem": "elasticity", "constants": {"F": 100},
        "mesh": {"generate": "quads", "n": 2, "levels": 4, "domain": {"quad": [[0, 0], [48, 44], [48, 60], [0, 44]]}},
        "material": {"E": 250, "nu": 0.4999, "plane": "strain"},
        "boundary": {"dirichlet": [{"where": "x < 1e-9", "value": [0, 0]}],
                     "neumann": [{"where": "x > 48 - 1e-9", "value": [0, "F/16"]}]},
        "probes": [{"name": "corner", "at": [48, 60]}]}
runs = {"vr, displacement": {"element": "vr"},
        "vr order 2, displacement": {"element": {"name": "vr", "order": 2}},
        "vr order 2, mixed u-p": {"element": {"name": "vr", "order": 2}, "formulation": "mixed"}}
fig, ax = plt.subplots(figsize=(6.5, 4.5))
for label, change in runs.items():
    r = polyfem.run({**base, **change}, write=False)
    ax.semilogx([lv.n_dofs for lv in r.levels], [lv.probes["corner"][1] for lv in r.levels], "o-", label=label)
ax.axhline(7.77, color="k", lw=0.8, ls="--", label="7.77")
ax.set_xlabel("degrees of freedom")
ax.set_ylabel("corner displacement $u_y(48, 60)$")
ax.legend(fontsize=8)
fig.tight_layout()

# %%
# The mixed formulation's finest level (the last run):
show(r.levels[-1], title="Cook's membrane, mixed u-p")
