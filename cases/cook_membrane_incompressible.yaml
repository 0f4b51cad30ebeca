# Cook's membrane, nearly incompressible: plane strain, E = 250, ν = 0.4999, total shear
# F = 100. The corner displacement uy(48, 60) converges to about 7.77. Linear elements lock
# (vr stays near 2.6 at 32 x 32 cells); quadratic ones do not (vr order 2: 7.6-7.7).
name: cook_membrane_incompressible
problem: elasticity
constants: {F: 100}
mesh: {generate: quads, n: 4, levels: 4, domain: {quad: [[0, 0], [48, 44], [48, 60], [0, 44]]}}
element: {name: vr, order: 2}
material: {E: 250, nu: 0.4999, plane: strain}
boundary:
  dirichlet: [{where: "x < 1e-9", value: [0, 0]}]
  neumann: [{where: "x > 48 - 1e-9", value: [0, "F/16"]}]
probes: [{name: corner, at: [48, 60]}]
output: {dir: ../out/cook_membrane_incompressible}
