# Cook's membrane (Cook 1974): a tapered panel clamped at x = 0 and sheared by a uniform
# vertical traction of total F on x = 48. Plane stress, E = 1, ν = 1/3, F = 1: the
# vertical displacement at the mid-edge point (48, 52) converges to 23.96, at the top
# corner (48, 60) to about 25.2.
name: cook_membrane
problem: elasticity
constants: {F: 1}
mesh: {generate: voronoi, n: 4, levels: 4, seed: 1, domain: {quad: [[0, 0], [48, 44], [48, 60], [0, 44]]}}
element: {name: vr, order: 2}
material: {E: 1, nu: 0.3333333333333333, plane: stress}
boundary:
  dirichlet: [{where: "x < 1e-9", value: [0, 0]}]
  neumann: [{where: "x > 48 - 1e-9", value: [0, "F/16"]}]   # the loaded edge is 16 long
probes: [{name: mid, at: [48, 52]}, {name: corner, at: [48, 60]}]
output: {dir: ../out/cook_membrane}
