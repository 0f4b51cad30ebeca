"""The combinatorial Laplacian (graph.py), by hand on a square split by a diagonal."""

import numpy as np
import pytest

import polyfem

SQUARE = polyfem.Mesh(np.array([[0, 0], [1, 0], [1, 1], [0, 1.0]]), [[0, 1, 2], [0, 2, 3]])


def test_d_minus_a_by_hand():
    K = polyfem.stiffness(SQUARE, "graph").toarray()
    # edges 01 12 23 30 02: degrees 3 2 3 2
    ref = np.array([[3, -1, -1, -1], [-1, 2, -1, 0], [-1, -1, 3, -1], [-1, 0, -1, 2.0]])
    assert np.array_equal(K, ref)
    assert np.array_equal(polyfem.mass(SQUARE, "graph").toarray(), np.eye(4))


def test_random_walk_mass_is_the_degree_and_symmetric_kernel_is_sqrt_degree():
    M = polyfem.mass(SQUARE, "graph", normalization="random_walk").toarray()
    assert np.array_equal(np.diag(M), [3, 2, 3, 2])
    S = polyfem.stiffness(SQUARE, "graph", normalization="symmetric").toarray()
    assert np.allclose(np.diag(S), 1) and np.allclose(S[0, 1], -1 / np.sqrt(6))
    assert np.allclose(S @ np.sqrt([3, 2, 3, 2]), 0, atol=1e-15)


def test_volume_meshes_use_their_edges():
    m = polyfem.generators.hex_cube(2)
    K = polyfem.stiffness(m, "graph")
    assert K.shape == (27, 27) and K.diagonal().max() == 6 and abs(K @ np.ones(27)).max() == 0


def test_graph_has_no_gradient_and_bad_normalization_is_refused():
    with pytest.raises(polyfem.ElementError, match="normalization must be one of"):
        polyfem.stiffness(SQUARE, "graph", normalization="rw")
    with pytest.raises(polyfem.ElementError, match="provides stiffness, mass but not gradient"):
        polyfem.gradient(SQUARE, "graph")
