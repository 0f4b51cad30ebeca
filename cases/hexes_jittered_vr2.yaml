# Quadratic virtual refinement on jittered hexahedra (every interior vertex moved by up to
# 0.2 h per coordinate), whose faces are bent. With the default face_dofs: auto every bent
# face gets a DoF at its point and the nodal RMSE converges at third order, the H1 error at
# second; with face_dofs: never (the authors' space: vertex and edge DoFs only) quadratics
# are lost on the bent faces and the H1 error does not converge (docs/reproduction.md).
name: hexes_jittered_vr2
problem: poisson
mesh: {generate: hexes, n: 3, levels: 3, jitter: 0.2, seed: 2}
element: {name: vr, order: 2}
exact: "exp(x)*sin(y + z)"
sweep:
  element: [{name: vr, order: 2}, {name: vr, order: 2, face_dofs: never}]
output: {dir: ../out/hexes_jittered_vr2}
