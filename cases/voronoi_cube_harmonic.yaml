# Poisson convergence on clipped, Lloyd-relaxed Voronoi polyhedra of the unit cube
# (8, 64, 512 cells) with the harmonic element. Generated Voronoi cubes are pre-asymptotic
# at these sizes: the nodal-error rate is about 1.5 (the H1 rate about 1).
name: voronoi_cube_harmonic
problem: poisson
mesh: {generate: voronoi_cube, cells: 8, levels: 3, seed: 1}
element: harmonic
exact: "sin(2*x)*exp(y)*cos(z) + x*y*z"
rhs_mode: consistent
output: {dir: ../out/voronoi_cube_harmonic}
