"""One cell per family, against matrices worked out by hand.

Unit square (corners counter-clockwise from the origin) for vr, diamond and harmonic; a
regular hexagon (circumradius 1) for aw11 and degoes20; the right triangle for p1.
"""

import numpy as np
import pytest

import polyfem

SQUARE = polyfem.Mesh(np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]), [[0, 1, 2, 3]])
J = np.ones((4, 4))
ADJ = np.array([[0, 1, 0, 1], [1, 0, 1, 0], [0, 1, 0, 1], [1, 0, 1, 0]])  # corners sharing an edge


def test_p1_right_triangle():
    # cotangents 0 at the right angle, 1 at the two others: K_ij = −(cot)/2 on the edges
    tri = polyfem.Mesh(np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]), [[0, 1, 2]])
    K = polyfem.stiffness(tri, "p1").toarray()
    assert np.allclose(K, 0.5 * np.array([[2, -1, -1], [-1, 1, 0], [-1, 0, 1]]), atol=1e-15)
    M = polyfem.mass(tri, "p1").toarray()
    assert np.allclose(M, (np.ones((3, 3)) + np.eye(3)) / 24, atol=1e-15)  # |T|/12 (1 + δ_ij), |T| = 1/2
    assert np.allclose(polyfem.mass(tri, "p1", lumped=True).diagonal(), 1 / 6)


def test_vr_unit_square():
    # the squared-area point is the centre, weights 1/4; the fan triangles are right-angled at
    # the centre, so only the spokes carry cotan weight (1/2 from each of their two
    # triangles): uᵀKu = Σ_i (u_i − ū)², i.e. K = I − J/4
    K = polyfem.stiffness(SQUARE, "vr").toarray()
    assert np.allclose(K, np.eye(4) - J / 4, atol=1e-15)
    # fan mass (|t| = 1/4): corner diagonal 1/12, rim 1/48, corner-centre 1/24, centre 1/6;
    # prolongated with u_c = ū: M = A + J/32
    M = polyfem.mass(SQUARE, "vr").toarray()
    assert np.allclose(M, np.eye(4) / 12 + ADJ / 48 + J / 32, atol=1e-15)
    assert np.allclose(polyfem.mass(SQUARE, "vr", lumped=True).diagonal(), 0.25, atol=1e-15)


def test_diamond_unit_square():
    # four half diamonds (corner, corner, centre) of area 1/4 with the edge midpoint as the
    # second tip: E = Σ_e ¼ [(u_{i+1} − u_i)² + 4 (ū − (u_i + u_{i+1})/2)²], which is again
    # I − J/4 (the cycle part gives diag 1/2, neighbours −1/4; the second part diag 1/4,
    # opposite corners −1/4)
    K = polyfem.stiffness(SQUARE, "diamond").toarray()
    assert np.allclose(K, np.eye(4) - J / 4, atol=1e-15)
    # each half diamond's area in three: 1/6 per corner, 1/3 on the centre, then
    # prolongated: M = I/6 + J/48 (not diagonal: the lumped mass is this one too)
    M = polyfem.mass(SQUARE, "diamond").toarray()
    assert np.allclose(M, np.eye(4) / 6 + J / 48, atol=1e-15)
    assert np.allclose(polyfem.mass(SQUARE, "diamond", lumped=True).toarray(), M, atol=1e-15)


Q1_K = (4 * np.eye(4) - ADJ - 2 * (J - np.eye(4) - ADJ)) / 6  # bilinear: diag 2/3, edge −1/6, diagonal −1/3
Q1_M = (4 * np.eye(4) + 2 * ADJ + (J - np.eye(4) - ADJ)) / 36


@pytest.mark.parametrize("params, tol", [({}, 3e-3), ({"kernels": 16, "probes": 64, "offset": 0.5}, 1e-6)])
def test_harmonic_unit_square_is_bilinear(params, tol):
    # bilinear functions are harmonic and linear along the edges: the exact harmonic basis
    # of the square is Q1, approached by the fundamental-solution fit as it is refined
    K = polyfem.stiffness(SQUARE, "harmonic", **params).toarray()
    M = polyfem.mass(SQUARE, "harmonic", **params).toarray()
    assert abs(K - Q1_K).max() < tol
    assert abs(M - Q1_M).max() < tol / 10


@pytest.mark.parametrize("element", ["aw11", "degoes20"])
@pytest.mark.parametrize("lam", [0.5, 1.0, 2.0])
def test_polygon_laplacians_on_the_regular_hexagon(element, lam):
    # K is circulant; on the Fourier mode k of the corner values its eigenvalue is
    # area/3 = √3/2 for k = 1, 5 (linear functions, exact) and λ(2 − 2 cos(2πk/6)) for
    # k = 2, 3, 4 (only the stabilization sees them; both papers' constructions agree here)
    t = np.linspace(0, 2 * np.pi, 7)[:-1]
    hexagon = polyfem.Mesh(np.c_[np.cos(t), np.sin(t)], [list(range(6))])
    k = np.arange(6)
    mu = np.where((k == 1) | (k == 5), np.sqrt(3) / 2, lam * (2 - 2 * np.cos(2 * np.pi * k / 6)))
    c = [(mu * np.cos(2 * np.pi * k * m / 6)).sum() / 6 for m in range(6)]
    expected = np.array([[c[(i - j) % 6] for j in range(6)] for i in range(6)])
    K = polyfem.stiffness(hexagon, element, lam=lam).toarray()
    assert np.allclose(K, expected, atol=1e-14)
    # the diagonal polygon mass: |a_f| / k = (3√3/2) / 6 per corner
    assert np.allclose(polyfem.mass(hexagon, element).toarray(), np.eye(6) * np.sqrt(3) / 4, atol=1e-15)
