"""k-harmonic interpolation and deformation with any element."""

import numpy as np
import pytest
import scipy.sparse as sp

from polyfem.errors import ElementError
from polyfem.geometry import geodesic_disk, k_harmonic, k_harmonic_deformation, k_harmonic_operator
from polyfem.mesh.generate import generate


def _rings(mesh, element, count):
    """The boundary and the ``count − 1`` rings of vertices inside it (neighbours in K)."""
    Q = k_harmonic_operator(mesh, 1, element)
    ring = mesh.is_boundary_vertex.copy()
    for _ in range(count - 1):
        ring = ring | (abs(Q) @ ring.astype(float) > 0)
    return np.flatnonzero(ring)


@pytest.mark.parametrize("element", ["diamond", "vr", "harmonic"])
@pytest.mark.parametrize("k", [1, 2, 3])
def test_k_rings_fixed_reproduce_linear_functions_on_polygons(element, k):
    m = generate("voronoi", level=3)
    X = np.asarray(m.points)
    b = _rings(m, element, k)
    lin = 0.3 + 2.0 * X[:, 0] - 1.5 * X[:, 1]
    u = k_harmonic(m, b, lin[b], k, element)
    assert len(b) < m.n_vertices
    np.testing.assert_allclose(u, lin, atol=1e-7)  # Q_3 squares the condition number of K twice


def test_operator_properties_and_libigl():
    igl = pytest.importorskip("igl")
    cap = geodesic_disk(generate("sphere_triangles", level=4), 0, 1.2)[0]
    X, F = np.asarray(cap.points), cap.faces_array()
    for k in (1, 2, 3):
        Q = k_harmonic_operator(cap, k)
        assert abs(Q - Q.T).max() == 0
        assert abs(Q @ np.ones(cap.n_vertices)).max() < 1e-8 * abs(Q).max()
        assert sp.linalg.eigsh(Q, k=1, sigma=-1e-3, which="LM")[0][0] > -1e-6  # semi-definite
    L = igl.cotmatrix(X, F)
    M = igl.massmatrix(X, F, igl.MASSMATRIX_TYPE_BARYCENTRIC)
    ref = L @ sp.diags(1 / M.diagonal()) @ L
    assert abs(ref - k_harmonic_operator(cap, 2)).max() < 1e-12 * abs(ref).max()
    b = np.r_[np.flatnonzero(cap.is_boundary_vertex), 0]
    bc = np.zeros((len(b), 1))
    bc[-1] = 1
    np.testing.assert_allclose(k_harmonic(cap, b, bc, 1), igl.harmonic(X, F, b, bc, 1), atol=1e-12)
    # igl.harmonic's k >= 2 uses the Voronoi mass: close, not equal
    assert np.abs(k_harmonic(cap, b, bc, 2) - igl.harmonic(X, F, b, bc, 2)).max() < 1e-2


def test_biharmonic_deformation_is_smoother_at_the_handle_than_harmonic():
    cap = geodesic_disk(generate("sphere_triangles", level=4), 0, 1.2)[0]
    X = np.asarray(cap.points)
    fixed = np.r_[np.flatnonzero(cap.is_boundary_vertex), 0]
    T = X[fixed].copy()
    T[-1] += [0, 0, 0.3]
    lifts = []
    for k in (1, 2, 3):
        Y = k_harmonic_deformation(cap, fixed, T, k)
        np.testing.assert_allclose(Y[fixed], T, atol=1e-12)
        # the spike at the handle: its neighbours follow it closely only for k = 2
        nb = np.flatnonzero(k_harmonic_operator(cap, 1)[0].toarray().ravel())
        nb = nb[nb != 0]
        lifts.append((Y[nb, 2] - X[nb, 2]).mean() / 0.3)
    # harmonic: a logarithmic spike (0.63 of the lift one edge away); bi-, triharmonic: smooth
    assert lifts[0] < 0.7 and lifts[1] > 0.95 and lifts[2] > lifts[1]
    with pytest.raises(ElementError, match="k must be an integer"):
        k_harmonic(cap, fixed, T, k=0)
    with pytest.raises(ElementError, match="one row per fixed vertex"):
        k_harmonic(cap, fixed, T[:-1])
