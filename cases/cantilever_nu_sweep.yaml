# Volumetric locking on Timoshenko's cantilever in plane strain: one sweep over Poisson's
# ratio, the element, the mesh family and the formulation; the table gives the tip
# deflection against the exact plane-strain value (the plane-stress solution with
# E/(1 − ν²) and ν/(1 − ν)) for every combination. Linear elements lose accuracy as
# ν → 1/2, quadratic ones do not; the mixed formulation (vr order 2 with the pressure of
# vr order 1) also runs at ν = 1/2, where the pressure p = ν σxx is given as exact_pressure.
name: cantilever_nu_sweep
problem: elasticity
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
element: vr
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
  element: [vr, {name: vr, order: 2}, diamond]
  mesh.generate: [quads, voronoi]
  formulation: [displacement, mixed]
sweep_exclude:  # combinations that do not exist
  - {formulation: displacement, constants.nu0: 0.5}
  - {formulation: mixed, element: vr}
  - {formulation: mixed, element: diamond}
output: {dir: ../out/cantilever_nu_sweep}
