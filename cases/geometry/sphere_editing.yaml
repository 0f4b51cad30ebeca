# As-rigid-as-possible Laplacian editing: the cap above z = 0.8 moved up by 0.3 while the
# cap below z = -0.5 stays; the picture shows the edited sphere (unmagnified).
name: sphere_editing
problem: editing
mesh: {generate: sphere_triangles, levels: 1, start_level: 3}
element: cotan
geometry: {anchors: "z < -0.5", handles: "z > 0.8", move: [0, 0, 0.3], rotations: arap}
output: {dir: ../../out/sphere_editing}
