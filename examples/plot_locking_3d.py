"""
Volumetric locking in 3D
========================

A cantilever on [0, 10] × [0, 1]², clamped at x = 0 and sheared at x = 10, on hexahedra:
the end deflection over Timoshenko's formula as ν → 1/2. Linear ``vr`` locks; quadratic
``vr`` holds on longer, and the mixed u–p formulation holds up to ν = 0.5. The full table
(hexahedra, Voronoi polyhedra, tetrahedra) is ``cases/cantilever_3d_locking.yaml`` and
docs/locking.md; here on the coarsest mesh.
"""

import matplotlib.pyplot as plt
import polyfem

case = {"problem": "elasticity",
        "constants": {"L": 10, "E0": 1000, "nu0": 0.3, "I": "1/12", "G": "E0/(2*(1 + nu0))",
                      "kappa": "10*(1 + nu0)/(12 + 11*nu0)"},
        "mesh": {"generate": "hexes", "n": 2, "domain": {"box": [[0, 0, 0], [10, 1, 1]]}},
        "material": {"E": "E0", "nu": "nu0"},
        "boundary": {"dirichlet": [{"where": "x < 1e-9", "value": [0, 0, 0]}],
                     "neumann": [{"where": "x > L - 1e-9", "value": [0, 0, -1]}]},
        "probes": [{"name": "tip", "at": [10, 0.5, 0.5],
                    "reference": [0, 0, "-(L^3/(3*E0*I) + L/(kappa*G))"]}]}
nus = [0.3, 0.45, 0.49, 0.499, 0.4999]
runs = {"vr": {"element": "vr"}, "vr order 2": {"element": {"name": "vr", "order": 2}},
        "vr order 2, mixed u-p": {"element": {"name": "vr", "order": 2}, "formulation": "mixed"}}
fig, ax = plt.subplots(figsize=(6.5, 4.5))
for label, change in runs.items():
    ratios = []
    for nu in nus:
        r = polyfem.run({**case, **change}, write=False, overrides={"constants.nu0": nu})
        tip, ref = r.levels[0].probes["tip"][2], r.case.probes[0].reference[2]
        ratios.append(tip / ref)
    ax.semilogx([0.5 - nu for nu in nus], ratios, "o-", label=label)
ax.invert_xaxis()
ax.set_xlabel("1/2 − ν")
ax.set_ylabel("tip deflection / Timoshenko")
ax.legend(fontsize=8)
fig.tight_layout()
