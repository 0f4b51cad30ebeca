# Floater's mean value parameterization of a spherical cap onto the unit disk; the table
# reports the fold-overs (none: a bijection).
name: cap_parameterization
problem: parameterization
mesh: {generate: sphere_triangles, levels: 3, start_level: 2, cap: 0.2}
element: mean_value
geometry: {boundary: circle}
output: {dir: ../../out/cap_parameterization}
