# Poisson convergence on clipped, Lloyd-relaxed Voronoi polyhedra of the unit cube
# (27, 216, 1728 cells) with the vr element. Generated Voronoi cubes are pre-asymptotic
# at these sizes: the nodal-error rate is about 1.5 (the H1 rate about 1).
name: voronoi_cube_vr
problem: poisson
mesh: {generate: voronoi_cube, levels: 3, seed: 1}
element: vr
exact: "sin(2*x)*exp(y)*cos(z) + x*y*z"
rhs_mode: consistent
output: {dir: ../out/voronoi_cube_vr}
