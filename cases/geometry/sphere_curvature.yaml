# Mean curvature H = ½ (M⁻¹ K x)·n of the unit sphere (H = 1) with the diamond Laplacian.
name: sphere_curvature
problem: curvature
mesh: {generate: sphere_triangles, levels: 4, start_level: 1}
element: diamond
geometry: {kind: mean}
exact: "1"
output: {dir: ../../out/sphere_curvature}
