# Poisson with virtual refinement on Voronoi polyhedra, assembled and solved on PETSc
# (GAMG-CG, tolerance on the true residual): mpirun -n 2 polyfem run this file. Every rank
# assembles the rows of its own DoFs from its part of the cells (and their halo) with the
# same element code as the serial path. Rank 0 generates the mesh, cuts it by METIS
# (partition: metis; the default cuts it along a Morton curve) and sends every rank its part.
name: poisson_voronoi_petsc
problem: poisson
mesh: {generate: voronoi_cube, levels: 3}
element: vr
exact: "sin(x)*exp(y)*z"
solver: {method: petsc, ksp: cg, pc: auto, tol: 1.0e-10, partition: metis}
output: {dir: ../out/poisson_voronoi_petsc}
