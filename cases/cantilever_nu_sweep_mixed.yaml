# Timoshenko's cantilever in plane strain with the mixed displacement-pressure formulation,
# Poisson's ratio up to 1/2 exactly. The exact solution is the plane-stress one with
# E/(1 - nu^2) and nu/(1 - nu); its pressure is p = nu sigma_xx (sigma_zz of plane strain),
# given as exact_pressure because at nu = 1/2 it cannot be derived from lambda div u.
# The tip ratio stays 1 for every nu (cases/cantilever_nu_sweep.yaml: the displacement
# formulation of the same elements).
name: cantilever_nu_sweep_mixed
problem: elasticity
formulation: mixed
constants:
  P: 1000
  L: 48
  D: 12
  E0: 3.0e+7
  nu0: 0.3
  I: "D^3/12"
  E: "E0/(1 - nu0^2)"
  nu: "nu0/(1 - nu0)"
mesh: {generate: quads, n: 2, levels: 3, seed: 1, domain: {box: [[0, -6], [48, 6]]}}
element: {name: vr, order: 2}
material: {E: E0, nu: nu0, plane: strain}
exact:
  - "-P*y/(6*E*I) * ((6*L - 3*x)*x + (2 + nu)*(y^2 - D^2/4))"
  - "P/(6*E*I) * (3*nu*y^2*(L - x) + (4 + 5*nu)*D^2*x/4 + (3*L - x)*x^2)"
exact_pressure: "-nu0*P*(L - x)*y/I"
boundary:
  dirichlet: [{where: "x < 1e-9"}]
probes: [{name: tip, at: [48, 0], reference: [0, "P/(6*E*I) * ((4 + 5*nu)*D^2*L/4 + 2*L^3)"]}]
sweep:
  constants.nu0: [0.3, 0.49, 0.499, 0.4999, 0.5]
  mesh.generate: [quads, voronoi, triangles]
output: {dir: ../out/cantilever_nu_sweep_mixed}
