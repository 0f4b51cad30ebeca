# Dirichlet eigenvalues of the unit ball on cube-sphere hexahedra with the diamond Laplace:
# the 34 smallest against the squared zeros of the spherical Bessel functions, the
# course's ball test (eig3d.csv).
name: ball_eigen
problem: eigen
mesh: {generate: ball_hexes, levels: 3, start_level: 1}
element: diamond
boundary: {dirichlet: all}
n_eigen: 34
output: {dir: ../out/ball_eigen}
