"""
Geodesics and editing on Spot
=============================

Heat-method geodesic distance (Crane, Weischedel & Wardetzky 2013) from one vertex of
Keenan Crane's cow Spot (``../shared/data/models``; where it is absent, a sphere stands in),
with the virtual-refinement Laplacian on its quadrilateral mesh, then a Laplacian edit: the vertices
within a geodesic radius of the source move up, the far half stays anchored.
"""


import numpy as np

import polyfem
from _show import MODELS, show_fields
from polyfem import geometry as geo
from polyfem.mesh.generate import generate

spot = MODELS / "spot_quadrangulated.obj"
mesh = polyfem.read_mesh(spot) if spot.is_file() else generate("sphere_quads", 3)
source = int(np.argmax(mesh.points[:, 1]))
d = geo.heat_geodesics(mesh, [source], "vr")
handles = np.flatnonzero(d < 0.15 * d.max())
anchors = np.flatnonzero(d > 0.5 * d.max())
editor = geo.LaplacianEditor(mesh, anchors, handles, "vr")
moved = editor.deform(mesh.points[handles] + [0, 0.15 * np.ptp(mesh.points[:, 1]), 0])

show_fields(mesh, {"geodesic distance": (None, d),
                   "edited: displacement": (moved, np.linalg.norm(moved - mesh.points, axis=1))}, view=(1, 0.2, 0.6))
