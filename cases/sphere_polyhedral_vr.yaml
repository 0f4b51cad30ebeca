# Poisson in the unit ball meshed with polyhedra of the ball's own surface: the dual of its
# fTetWild tetrahedra, cut at the surface (mesh.polyhedral); the target edge length of the
# tetrahedra shrinks by 0.6 per level; vr, Dirichlet data on the whole boundary.
name: sphere_polyhedral_vr
problem: poisson
mesh:
  generate: sphere_triangles
  start_level: 2
  levels: 3
  polyhedral: {edge_length: 0.4, ratio: 0.6}
element: vr
exact: "sin(2*x)*exp(y)*cos(z) + x*y*z"
rhs_mode: consistent
output: {dir: ../out/sphere_polyhedral_vr}
