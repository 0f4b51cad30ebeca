# Poisson convergence on clipped, Lloyd-relaxed Voronoi polyhedra of the unit cube
# (27, 216, 1728 cells) with the diamond element. Generated Voronoi cubes are pre-asymptotic
# at these sizes: the nodal-error rate is about 1.5 (the H1 rate about 1).
name: voronoi_cube_diamond
problem: poisson
mesh: {generate: voronoi_cube, levels: 3, seed: 1}
element: diamond
exact: "sin(2*x)*exp(y)*cos(z) + x*y*z"
output: {dir: ../out/voronoi_cube_diamond}
