# Volumetric locking in 3D: a cantilever on [0, 10] × [0, 1]², clamped at x = 0 and loaded
# by the shear traction (0, 0, −1) on its end x = 10 (total force 1), E = 1000. One sweep
# over Poisson's ratio, the element (vr, vr order 2), the cells (hexahedra, clipped Voronoi
# polyhedra, Kuhn tetrahedra, where vr is P1 and vr order 2 is P2) and the formulation. The
# probe reports the deflection uz at the centre of the end face against Timoshenko's beam
# formula with Cowper's shear coefficient, PL³/(3EI) + PL/(κGA): the fully clamped end
# also holds the cross-section's Poisson contraction, so the converged 3D deflection is
# slightly below the formula (docs/locking.md).
name: cantilever_3d_locking
problem: elasticity
constants:
  L: 10
  b: 1
  E0: 1000
  nu0: 0.3
  q: 1
  I: "b^4/12"
  A: "b^2"
  G: "E0/(2*(1 + nu0))"
  kappa: "10*(1 + nu0)/(12 + 11*nu0)"
mesh: {generate: hexes, n: 2, levels: 2, seed: 1, domain: {box: [[0, 0, 0], [10, 1, 1]]}}
element: vr
material: {E: E0, nu: nu0}
boundary:
  dirichlet: [{where: "x < 1e-9", value: [0, 0, 0]}]
  neumann: [{where: "x > L - 1e-9", value: [0, 0, "-q"]}]
probes: [{name: tip, at: [10, 0.5, 0.5], reference: [0, 0, "-(q*A*L^3/(3*E0*I) + q*A*L/(kappa*G*A))"]}]
sweep:
  constants.nu0: [0.3, 0.499, 0.4999, 0.5]
  element: [vr, {name: vr, order: 2}]
  mesh.generate: [hexes, voronoi_cube, tets]
  formulation: [displacement, mixed]
sweep_exclude:  # combinations that do not exist
  - {formulation: displacement, constants.nu0: 0.5}
  - {formulation: mixed, element: vr}
output: {dir: ../out/cantilever_3d_locking}
