# Poisson in a solid torus meshed with fTetWild (pytetwild) from the triangulated torus
# surface: the target edge length shrinks by 0.6 per level; P1 tetrahedra, Dirichlet data
# on the whole boundary.
name: torus_tets
problem: poisson
mesh:
  generate: torus
  start_level: 1
  levels: 3
  tetrahedralize: {edge_length: 0.3, ratio: 0.6}
element: p1
exact: "sin(2*x)*exp(y)*cos(z) + x*y*z"
output: {dir: ../out/torus_tets}
