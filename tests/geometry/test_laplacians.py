"""Uniform and mean value Laplacians (geometry/laplacians.py), by hand on a hexagon fan,
and L = −M⁻¹K of the elements."""

import numpy as np
import pytest
import scipy.sparse as sp

import polyfem
from polyfem.geometry import laplacian, mean_value_laplacian, uniform_laplacian
from polyfem.mesh.generate import generate, perturb


def _hexagon_fan(r=None):
    t = np.arange(6) * np.pi / 3
    ring = np.c_[np.cos(t), np.sin(t)] * (1 if r is None else np.asarray(r)[:, None])
    return polyfem.Mesh(np.vstack([[0, 0], ring]), [[0, 1 + i, 1 + (i + 1) % 6] for i in range(6)])


def test_mean_value_weights_by_hand():
    L = mean_value_laplacian(_hexagon_fan()).toarray()
    assert np.allclose(L[0, 1:], 1 / 6) and np.isclose(L[0, 0], -1)
    # unequal radii: w_j = 2 tan(30°) / r_j, normalized (Floater 2003, Eq. 3.1)
    r = np.array([1, 2, 1, 0.5, 1, 1.5])
    L = mean_value_laplacian(_hexagon_fan(r)).toarray()
    assert np.allclose(L[0, 1:], (1 / r) / (1 / r).sum())


def test_mean_value_is_linearly_precise_positive_and_not_symmetric():
    m = perturb(generate("triangles", 3), 0.15, seed=1)
    L = mean_value_laplacian(m)
    inner = np.flatnonzero(~m.is_boundary_vertex)
    assert abs((L @ m.points)[inner]).max() < 1e-12
    off = L - np.diag(L.diagonal())
    assert off.min() >= 0 and abs(L @ np.ones(m.n_vertices)).max() < 1e-12
    assert abs(L - L.T).max() > 1e-3


def test_uniform_rows_are_one_over_the_degree():
    L = uniform_laplacian(_hexagon_fan()).toarray()
    assert np.allclose(L[0, 1:], 1 / 6) and np.allclose(L[1, [0, 2, 6]], 1 / 3)


def test_element_laplacian_is_minus_m_inverse_k():
    m = generate("sphere_triangles", 2)
    L = laplacian(m, "cotan")
    K, M = polyfem.stiffness(m, "p1"), polyfem.mass(m, "p1", lumped=True)
    assert abs(L + sp.diags(1 / M.diagonal()) @ K).max() < 1e-12 * abs(L).max()
    # Δ x = −2 H n on the unit sphere: L x ≈ −2 x (in the mean; cotan's pointwise error stays
    # at 0.3 at the twelve valence-5 vertices of the icosphere)
    err = np.linalg.norm(L @ m.points + 2 * m.points, axis=1)
    assert np.median(err) < 0.03 and err.max() < 0.35
    with pytest.raises(polyfem.ElementError, match="not diagonal"):
        laplacian(m, "diamond")
