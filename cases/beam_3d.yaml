# Shear locking in 3D bending: a beam x ∈ [−10, 10], y ∈ [0, 4], z ∈ [0, 100], E = 210 000,
# ν = 0.3, clamped at z = 0 and loaded by the traction (0, 2, 0) on z = 100. The converged
# deflection is uy = 2.345675 (hexahedral reference). Linear elements on two cells across
# the thickness are far too stiff in bending; quadratic ones are within 1 %.
name: beam_3d
problem: elasticity
mesh: {generate: hexes, n: 2, levels: 1, domain: {box: [[-10, 0, 0], [10, 4, 100]]}}
element: {name: vr, order: 2}
material: {E: 210000, nu: 0.3}
boundary:
  dirichlet: [{where: "z < 1e-9", value: [0, 0, 0]}]
  neumann: [{where: "z > 100 - 1e-9", value: [0, 2, 0]}]
probes: [{name: tip, at: [0, 0, 100], reference: [0, 2.345675, 0]}]
sweep:
  element: [vr, {name: vr, order: 2}, diamond]
output: {dir: ../out/beam_3d}
