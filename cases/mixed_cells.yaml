# A mixed-element unit cube (Kuhn tetrahedra, hexahedra, pyramids and the general polyhedra
# that join hexahedra to tetrahedra) with virtual refinement: Dirichlet data on the sides
# x = 0 and x = 1, the exact normal flux (Neumann) on the four other sides.
name: mixed_cells
problem: poisson
mesh: {generate: mixed, levels: 3}
element: vr
exact: "sin(2*x)*exp(y)*cos(z) + x*y*z"
boundary:
  dirichlet: [{where: "x < 1e-9"}, {where: "x > 1 - 1e-9"}]
  neumann: [{where: "(y < 1e-9) | (y > 1 - 1e-9) | (z < 1e-9) | (z > 1 - 1e-9)"}]
output: {dir: ../out/mixed_cells}
