# Laplace-Beltrami eigenvalues of the unit sphere (Goldberg polyhedra, virtual refinement)
# on SLEPc: run as `mpirun -n 2 polyfem run cases/sphere_eigen_petsc.yaml`. Each rank
# assembles its rows of K and M; Krylov-Schur with shift-invert, the inner solves CG/GAMG.
# The 25 smallest eigenvalues against l(l+1), as cases/sphere_eigen.yaml.
name: sphere_eigen_petsc
problem: eigen
mesh: {generate: sphere_hexagons, levels: 3, start_level: 1}
element: {name: vr, virtual_vertex: area}
n_eigen: 25
mass: lumped
solver: {method: petsc, tol: 1.0e-10}
output: {dir: ../out/sphere_eigen_petsc}
