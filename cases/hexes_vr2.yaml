# Quadratic virtual refinement (vr, order: 2) of hexahedra: vertex and edge-midpoint DoFs,
# every face first solved as the 2D problem (so neighbouring cells agree on it), then the
# cell interior. Dirichlet data everywhere, the consistent-mass right-hand side; third-order
# nodal errors, second-order H1.
name: hexes_vr2
problem: poisson
mesh: {generate: hexes, n: 2, levels: 3}
element: {name: vr, order: 2}
exact: "sin(2*x)*exp(y - z) + x*y*z"
output: {dir: ../out/hexes_vr2}
