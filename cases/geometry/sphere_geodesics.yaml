# Heat-method geodesic distance (Crane et al. 2013) from vertex 0 of the unit sphere, with
# the exact great-circle distance: the error converges at first order (t = h²).
problem: geodesics
name: sphere_geodesics
mesh: {generate: sphere_triangles, levels: 4}
element: cotan
constants: {a: -0.5257311121191336, b: 0.85065080835204}   # vertex 0 of every level
geometry: {sources: [0]}
exact: "acos(a*x + b*y)"
output: {dir: ../../out/sphere_geodesics}
