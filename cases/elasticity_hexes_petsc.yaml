# Linear elasticity with virtual refinement on hexahedra, assembled and solved on PETSc
# (GAMG-CG with the six rigid-body modes as near-null space): mpirun -n 2 polyfem run this
# file. Every rank generates only its slab of the cube (and its halo), assembles the rows
# of its own DoFs and writes its own VTU piece; clamped at x = 0, exact tractions elsewhere,
# so most ranks' parts have no Dirichlet DoF of their own.
name: elasticity_hexes_petsc
problem: elasticity
mesh: {generate: hexes, n: 4, levels: 3}
element: vr
material: {E: 10.0, nu: 0.3}
exact: ["0.1*sin(y)*z", "0.05*x*x", "0.02*x*y*z"]
boundary:
  dirichlet: [{where: "x < 1e-9"}]
probes: [{name: corner, at: [1, 1, 1]}]
solver: {method: petsc, ksp: cg, pc: gamg, tol: 1.0e-10}
output: {dir: ../out/elasticity_hexes_petsc}
