# Timoshenko's cantilever in plane stress (Timoshenko & Goodier, Theory of Elasticity, §21;
# in the form of Augarde & Deeks 2008): L = 48, D = 12, E = 3e7, ν = 0.3, end load P = 1000.
# The exact displacement is imposed at x = 0; its tractions (the parabolic shear at x = L,
# zero on y = ±D/2) load the rest. Tip deflection uy(L, 0) = 8.900e-3.
name: cantilever_timoshenko
problem: elasticity
constants: {P: 1000, L: 48, D: 12, E: 3.0e+7, nu: 0.3, I: "D^3/12"}
mesh: {generate: quads, n: 2, levels: 4, domain: {box: [[0, -6], [48, 6]]}}
element: {name: vr, order: 2}
material: {E: 3.0e+7, nu: 0.3, plane: stress}
exact:
  - "-P*y/(6*E*I) * ((6*L - 3*x)*x + (2 + nu)*(y^2 - D^2/4))"
  - "P/(6*E*I) * (3*nu*y^2*(L - x) + (4 + 5*nu)*D^2*x/4 + (3*L - x)*x^2)"
boundary:
  dirichlet: [{where: "x < 1e-9"}]
output: {dir: ../out/cantilever_timoshenko}
