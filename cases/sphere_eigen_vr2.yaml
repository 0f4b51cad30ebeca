# Laplace-Beltrami eigenvalues on hexagon/pentagon spheres with quadratic virtual refinement
# (vr, order: 2): the 49 smallest eigenvalues against l(l+1). About 13x smaller errors than
# linear vr (cases/sphere_eigen.yaml) on the same meshes; the rate stays 2 because the flat
# polygons approximate the sphere to second order.
name: sphere_eigen_vr2
problem: eigen
mesh: {generate: sphere_hexagons, levels: 3, start_level: 1}
element: {name: vr, order: 2}
n_eigen: 49
mass: consistent
output: {dir: ../out/sphere_eigen_vr2}
