# Franke Poisson convergence with the harmonic basis built as the course's reference code
# builds it (polyLaplace): 20 sources and 80 samples per edge, sources 0.001 outside the
# polygon (radius 1), one six-point degree-3 rule per triangle of the fan about the
# squared-area point. These are the settings with which polyfem reproduces the course's
# harmonic Franke table (scripts/reproduce_course.py); voronoi_harmonic.yaml runs polyfem's
# default, converged quadrature, whose errors are slightly smaller.
name: voronoi_harmonic_reference
problem: poisson
mesh: {generate: voronoi, cells: 100, levels: 3, seed: 1}
element: {name: harmonic, kernels: 20, probes: 80, offset: 0.001, quadrature: area_fan, consistent: false}
exact: "3/4*exp(-((9*x-2)^2 + (9*y-2)^2)/4) + 3/4*exp(-(9*x+1)^2/49 - (9*y+1)/10) + 1/2*exp(-((9*x-7)^2 + (9*y-3)^2)/4) - 1/5*exp(-(9*x-4)^2 - (9*y-7)^2)"
rhs_mode: lumped
boundary: {dirichlet: all}
output: {dir: ../out/voronoi_harmonic_reference}
