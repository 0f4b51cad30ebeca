# Quadratic virtual refinement (vr, order: 2) on clipped Voronoi polyhedra of the unit cube
# (8, 64 and 512 cells): the general polyhedral case of Bunge et al. 2022, with faces of
# 3 to 9 corners. Dirichlet data everywhere, the consistent-mass right-hand side; solved
# by CG with the p-multigrid preconditioner of quadratic elements (AMG on the vertex space).
name: voronoi_cube_vr2
problem: poisson
mesh: {generate: voronoi_cube, cells: 8, levels: 3, seed: 1}
element: {name: vr, order: 2}
exact: "sin(2*x)*exp(y - z) + x*y*z"
solver: {method: amg, tol: 1.0e-10}
output: {dir: ../out/voronoi_cube_vr2}
