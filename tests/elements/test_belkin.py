"""Belkin, Sun & Wang's mesh Laplacian (belkin.py): Eq. (1) by hand, and its spectrum on
the unit sphere."""

import numpy as np
import scipy.sparse.linalg as spla

import polyfem
from polyfem.elements.polygon import vertex_areas
from polyfem.mesh.generate import generate


def test_equation_one_by_hand():
    rng = np.random.default_rng(0)
    m = generate("irregular_triangles", 1)
    t = 0.05
    K = polyfem.stiffness(m, "belkin", t=t, cutoff=50.0).toarray()  # no cut: the whole sum
    M = polyfem.mass(m, "belkin", t=t).toarray()
    u = rng.normal(size=m.n_vertices)
    A, X = vertex_areas(m), m.points
    p = 7
    G = np.exp(-((X - X[p]) ** 2).sum(1) / (4 * t)) / (4 * np.pi * t**2)
    ref = (A * G * (u - u[p])).sum()  # L_t u(p), Belkin et al. Eq. (1)
    assert np.isclose(-(K @ u)[p] / M[p, p], ref, rtol=1e-12)
    assert np.isclose(A.sum(), 1.0) and np.allclose(K, K.T)


def test_sphere_spectrum_and_sparsity():
    m = generate("sphere_triangles", 3)
    K, M = polyfem.stiffness(m, "belkin"), polyfem.mass(m, "belkin")
    ev = np.sort(spla.eigsh(K.tocsc(), k=4, M=M.tocsc(), sigma=-0.01, which="LM", return_eigenvectors=False))
    assert abs(ev[0]) < 1e-8 and np.allclose(ev[1:], 2.0, rtol=0.03)  # l = 1: 2
    assert K.nnz < 0.2 * m.n_vertices**2
    ev = np.linalg.eigvalsh(K.toarray())
    assert ev[0] > -1e-12 * ev[-1]
