# Linear elasticity on clipped Voronoi polyhedra of the unit cube (12, 96, 768 cells) with
# the vr element (its 3x3-block cell condensation): a manufactured displacement, clamped on
# the side x = 0, exact tractions on the other five sides.
name: elasticity_voronoi_cube
problem: elasticity
mesh: {generate: voronoi_cube, cells: 12, levels: 3, seed: 1}
element: vr
material: {E: 10.0, nu: 0.3}
exact: ["0.1*sin(y)*z", "0.05*x*x", "0.02*x*y*z"]
boundary:
  dirichlet: [{where: "x < 1e-9"}]
output: {dir: ../out/elasticity_voronoi_cube}
