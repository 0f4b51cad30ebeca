# Quadratic virtual refinement (vr, order: 2; Bunge et al. 2022) on Lloyd-relaxed Voronoi
# polygons of the unit square: vertex and edge-midpoint DoFs, the Franke-type solution
# below with Dirichlet data everywhere and the consistent-mass right-hand side. The nodal
# error decreases at third order (the linear methods: second).
name: voronoi_vr2
problem: poisson
mesh: {generate: voronoi, cells: 64, levels: 4, seed: 1}
element: {name: vr, order: 2}
exact: "3/4*exp(-((9*x-2)^2 + (9*y-2)^2)/4) + 1/2*exp(-((9*x-7)^2 + (9*y-3)^2)/4) - 1/5*exp(-(9*x-4)^2 - (9*y-7)^2)"
output: {dir: ../out/voronoi_vr2}
