# P2 Poisson convergence study on jittered tetrahedra of the unit cube: vertex and
# edge-midpoint DoFs, Dirichlet data on two sides and the exact flux (quadratic facet
# traces) on the four others, the consistent right-hand side. Nodal and L2 errors decrease
# at third order, the H1 error at second.
name: tets_p2
problem: poisson
mesh: {generate: tets, n: 2, levels: 3, jitter: 0.15, seed: 1}
element: p2
exact: "exp(x - y)*sin(2*z) + x*y"
rhs_mode: consistent
boundary:
  dirichlet:
    - {where: "x < 1e-9"}
    - {where: "x > 1 - 1e-9"}
output: {dir: ../out/tets_p2}
