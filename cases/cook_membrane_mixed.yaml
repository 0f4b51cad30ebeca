# Cook's membrane with the mixed displacement-pressure formulation: vr order 2 (P2 on
# triangles) with the linear pressure of vr order 1 (P1), plane strain, E = 250, total shear
# F = 100, at nu = 0.4999 and at nu = 0.5 exactly (incompressible). The corner displacement
# uy(48, 60) converges to about 7.77 from below on triangles, quads and Voronoi cells.
name: cook_membrane_mixed
problem: elasticity
formulation: mixed
constants: {F: 100}
mesh: {generate: quads, n: 4, levels: 4, seed: 1, domain: {quad: [[0, 0], [48, 44], [48, 60], [0, 44]]}}
element: {name: vr, order: 2}
material: {E: 250, nu: 0.5, plane: strain}
boundary:
  dirichlet: [{where: "x < 1e-9", value: [0, 0]}]
  neumann: [{where: "x > 48 - 1e-9", value: [0, "F/16"]}]
probes: [{name: corner, at: [48, 60], reference: [0, 7.77]}]
sweep:
  mesh.generate: [triangles, quads, voronoi]
  material.nu: [0.4999, 0.5]
output: {dir: ../out/cook_membrane_mixed}
