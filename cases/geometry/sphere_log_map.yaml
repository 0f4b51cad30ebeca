# The logarithmic map at a vertex of a quad-meshed sphere by the vector heat method
# (Sharp, Soliman & Crane 2019) with the vr element: geodesic polar coordinates, pictured
# as a checkerboard texture beside the map itself.
name: sphere_log_map
problem: log_map
mesh: {generate: sphere_quads, levels: 1, start_level: 3}
element: vr
geometry: {sources: [0]}
output: {dir: ../../out/sphere_log_map}
