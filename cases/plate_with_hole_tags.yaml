# A plate with a hole from Gmsh (cases/meshes/plate_with_hole_*.msh, made with the gmsh
# Python package by tests/gmsh_models.py) whose physical groups name its parts: clamped on
# the curve "clamp" (x = 0), pulled down by a traction on "load" (x = 2), steel on the left
# and rubber on the right (material.regions on the physical surfaces). Plane stress, vr on
# three meshes (h = 0.2, 0.1, 0.05); the tip displacement (probe) converges.
name: plate_with_hole_tags
problem: elasticity
mesh: {files: [meshes/plate_with_hole_0.msh, meshes/plate_with_hole_1.msh, meshes/plate_with_hole_2.msh]}
element: vr
material: {plane: stress, regions: {steel: {E: 210, nu: 0.3}, rubber: {E: 1, nu: 0.45}}}
boundary:
  dirichlet: [{tag: clamp, value: [0, 0]}]
  neumann: [{tag: load, value: [0, -0.01]}]
probes: [{name: tip, at: [2, 0.5]}]
output: {dir: ../out/plate_with_hole_tags}
