# Mean-curvature flow (implicit fairing, Desbrun et al. 1999) of a noisy sphere: three
# steps of t = 3e-3; the VTU holds the displacement of every vertex.
name: sphere_smoothing
problem: smoothing
mesh: {generate: sphere_triangles, levels: 1, start_level: 3, perturb: 0.3}
element: cotan
geometry: {t: 3.0e-3, steps: 3}
output: {dir: ../../out/sphere_smoothing}
