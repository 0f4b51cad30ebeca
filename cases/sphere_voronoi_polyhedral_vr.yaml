# Poisson in the unit ball meshed with Voronoi polyhedra of its own surface: Lloyd-relaxed
# seeds inside, bounded by the surface's tangent planes (mesh.polyhedral, method: voronoi;
# the seeds near the surface reflected across them). Cell width 0.3, 0.2, 0.13; vr,
# Dirichlet data on the whole boundary. Pre-asymptotic at these sizes, as the Voronoi cubes:
# nodal-error rates 1.5-2.2, H1 rate 1.1.
name: sphere_voronoi_polyhedral_vr
problem: poisson
mesh:
  generate: sphere_triangles
  start_level: 4
  levels: 3
  seed: 1
  polyhedral: {method: voronoi, edge_length: 0.3, ratio: 0.667}
element: vr
exact: "sin(2*x)*exp(y)*cos(z) + x*y*z"
rhs_mode: consistent
output: {dir: ../out/sphere_voronoi_polyhedral_vr}
