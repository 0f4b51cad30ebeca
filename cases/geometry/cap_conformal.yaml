# The spectral conformal parameterization (Mullen et al. 2008) of a geodesic disk of radius
# 1.2 cut out of a quad-meshed sphere,
# with the diamond element: a free boundary, no pinned vertex; the table reports the
# fold-overs, the median angle distortion σ1/σ2 and the spread of the area ratio.
name: cap_conformal
problem: parameterization
mesh: {generate: sphere_quads, levels: 2, start_level: 3}
element: diamond
geometry: {method: spectral, patch: {source: 0, radius: 1.2}}
output: {dir: ../../out/cap_conformal}
