# The geodesic ball of radius 1.2 around vertex 0 of the unit sphere (heat-method distance)
# cut out as a disk and mapped onto the unit disk with cotan weights; the table reports the
# fold-overs, the picture the checkerboard of (u, v) on the cap.
name: sphere_geodesic_cap
problem: parameterization
mesh: {generate: sphere_triangles, levels: 2, start_level: 3}
element: cotan
geometry: {patch: {source: 0, radius: 1.2}, boundary: circle}
output: {dir: ../../out/sphere_geodesic_cap}
