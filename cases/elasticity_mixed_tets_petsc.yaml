# Nearly incompressible elasticity (nu = 0.4999) with the mixed u-p formulation, P2-P1
# (Taylor-Hood) on tetrahedra, assembled and solved on PETSc: mpirun -n 2 polyfem run this
# file. Every rank generates its slab of the cube and keeps its rows of [A B^T; B -C];
# MINRES with the block-diagonal preconditioner (p-multigrid with GAMG on the displacement
# block, Jacobi on the pressure mass diagonal). Free of volumetric locking: the errors
# converge at the quadratic rates.
name: elasticity_mixed_tets_petsc
problem: elasticity
formulation: mixed
mesh: {generate: tets, levels: 3, start_level: 1}
element: p2
material: {E: 1, nu: 0.4999}
exact: ["x*y*z", "y*y*x", "z*z*z"]
rhs_mode: consistent
solver: {method: petsc, tol: 1.0e-10}
output: {dir: ../out/elasticity_mixed_tets_petsc}
