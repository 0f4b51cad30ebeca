"""
A distributed run on PETSc
==========================

``solver.method: petsc``: each MPI rank assembles and solves its part of the mesh (here the
Voronoi cube of ``cases/poisson_voronoi_petsc.yaml``, cut by METIS, on 2 ranks under
``mpirun``); the levels are written as one ``.pvtu`` each, a piece per rank. Needs the
``mpi`` extra (``pip install -e ".[mpi]"``) and an MPI; without them this example runs the
case on the serial solver instead and says so in its title. The picture shows the rank
that owns each vertex.
"""

import importlib.util
import json
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import pyvista as pv

from _show import ROOT

case = ROOT / "cases" / "poisson_voronoi_petsc.yaml"
out = Path(tempfile.mkdtemp())
mpirun = shutil.which("mpirun")
petsc = mpirun is not None and importlib.util.find_spec("petsc4py") is not None
cmd = ([mpirun, "-n", "2"] if petsc else []) + [sys.executable, "-m", "polyfem", "-q", "run", str(case), "-o", str(out),
                                                "--set", "output.png=false"]
if not petsc:
    cmd += ["--set", "solver={method: auto}"]
proc = subprocess.run(cmd, capture_output=True, text=True)
print(proc.stdout)
if proc.returncode:
    raise RuntimeError(proc.stderr)
data = json.loads((out / "results.json").read_text())
last = data["levels"][-1]
print(f"solver: {last['solver']}, {last['n_cells']} cells, {last['n_dofs']} unknowns")
grid = pv.read(sorted(out.glob("*.pvtu" if petsc else "*.vtu"))[-1])
clipped = grid.clip(normal="x", origin=grid.center)
field = "polyfem_owner" if "polyfem_owner" in clipped.point_data else "solution"
p = pv.Plotter(off_screen=True, window_size=(800, 650))
p.add_mesh(clipped, scalars=field, show_edges=True, cmap="coolwarm" if petsc else "viridis")
p.camera_position = "iso"
image = p.screenshot(return_img=True)
p.close()
fig, ax = plt.subplots(figsize=(6.5, 5.3))
ax.imshow(image)
ax.set_axis_off()
ax.set_title("the rank of each vertex, 2 ranks on PETSc" if petsc else
             "serial solver (no mpi extra here): the solution")
fig.tight_layout()
