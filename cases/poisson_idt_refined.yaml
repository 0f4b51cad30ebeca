# Poisson on jittered triangles with the cotan Laplacian of the refined intrinsic Delaunay
# triangulation (idt, refine: true): triangles are refined until their angles are at least
# 25°, the inserted vertices are DoFs of their own.
name: poisson_idt_refined
problem: poisson
mesh: {generate: triangles, levels: 4, perturb: 0.3}
element: {name: idt, refine: true, min_angle: 25}
exact: "sin(x)*exp(y)"
output: {dir: ../out/poisson_idt_refined}
