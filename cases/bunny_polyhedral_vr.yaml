# Poisson inside the Stanford bunny (../shared/data/models, beside the project) meshed with
# polyhedra of its own surface: the scan's holes closed, 95 % of its triangles removed, the
# dual of its fTetWild tetrahedra cut at the surface (mesh.polyhedral). vr, Dirichlet data
# of the exact solution on the whole surface; the target edge length shrinks by 0.625 per
# level. fTetWild simplifies the surface within 1 % of its size (epsilon: 0.01).
name: bunny_polyhedral_vr
problem: poisson
mesh:
  file: ../../shared/data/models/stanford-bunny.obj
  levels: 3
  polyhedral: {edge_length: 0.016, ratio: 0.625, fill_holes: true, decimate: 0.95, simplify: true, epsilon: 0.01}
element: vr
constants: {k: 20}
exact: "sin(k*x)*exp(k*y/2)*cos(k*z)"
rhs_mode: consistent
output: {dir: ../out/bunny_polyhedral_vr, view: [1, 0.6, 1], up: [0, 1, 0]}
