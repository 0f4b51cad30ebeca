# Poisson in a solid torus meshed with fTetWild (pytetwild) from the triangulated torus
# surface: the target edge length shrinks by 0.6 per level; P1 tetrahedra, Dirichlet data
# on the whole boundary. The coarsest level has edges of 0.2, four across the tube's
# diameter of 0.8: at 0.3 the coarsest mesh is pre-asymptotic and its error varies by 2x
# between fTetWild runs.
name: torus_tets
problem: poisson
mesh:
  generate: torus
  start_level: 1
  levels: 3
  tetrahedralize: {edge_length: 0.2, ratio: 0.6}
element: p1
exact: "sin(2*x)*exp(y)*cos(z) + x*y*z"
output: {dir: ../out/torus_tets}
