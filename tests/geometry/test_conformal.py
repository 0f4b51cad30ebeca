"""Free-boundary conformal maps: LSCM and the spectral conformal parameterization, with
any element; the conformal energy; distortion measures."""

import numpy as np
import pytest

from polyfem.errors import MeshError
from polyfem.geometry import conformal_energy, distortion, geodesic_disk, lscm, spectral_conformal
from polyfem.mesh.generate import generate


def _similarity_residual(X2, uv):
    """The largest distance of uv from the best similarity (complex affine map) of X2."""
    w = X2[:, 0] + 1j * X2[:, 1]
    z = uv[:, 0] + 1j * uv[:, 1]
    A = np.c_[w, np.ones(len(w))]
    c = np.linalg.lstsq(A, z, rcond=None)[0]
    return np.abs(A @ c - z).max() / np.abs(z).max()


@pytest.mark.parametrize("name, element", [("irregular_triangles", "p1"), ("voronoi", "diamond"), ("voronoi", "vr"),
                                           ("concave", "harmonic"), ("concave", "vr")])
def test_a_planar_mesh_maps_to_itself_up_to_a_similarity(name, element):
    m = generate(name, level=2)
    X = np.asarray(m.points)[:, :2]
    for uv in (lscm(m, element), spectral_conformal(m, element)):
        assert _similarity_residual(X, uv) < 1e-9
        D = distortion(m, uv)
        np.testing.assert_allclose(D["conformal"], 1.0, atol=1e-8)
        np.testing.assert_allclose(D["area"], 1.0, atol=1e-8)
    x = np.r_[X[:, 0], X[:, 1]]
    assert abs(x @ conformal_energy(m, element) @ x) < 1e-10  # E_C(identity) = E_D − A = 0


def test_lscm_pins_and_the_single_triangle_by_hand():
    # one right triangle: its LSCM map with two pins is the triangle itself, scaled
    from polyfem.mesh import Mesh
    m = Mesh(np.array([[0.0, 0, 0], [2, 0, 0], [0, 1, 0]]), [[0, 1, 2]])
    uv = lscm(m, pins=[0, 1], pin_uv=[[0, 0], [1, 0]])
    np.testing.assert_allclose(uv, [[0, 0], [1, 0], [0, 0.5]], atol=1e-12)
    L = conformal_energy(m).toarray()
    np.testing.assert_allclose(L, L.T)
    assert np.linalg.eigvalsh(L).min() > -1e-12  # positive semi-definite
    with pytest.raises(MeshError, match="pins must be two different"):
        lscm(m, pins=[0, 0])
    with pytest.raises(MeshError, match="no boundary"):
        lscm(generate("sphere_triangles", level=1))


def test_lscm_equals_libigl_on_a_spherical_cap():
    igl = pytest.importorskip("igl")
    sphere = generate("sphere_triangles", level=4)
    cap = geodesic_disk(sphere, 0, 1.2)[0]
    X = np.asarray(cap.points)
    uv = lscm(cap)
    b = np.array([int(np.argmin(X[:, 0])), int(np.argmax(X[:, 0]))])
    uv = lscm(cap, pins=b, pin_uv=uv[b])
    ref, Q = igl.lscm(X, cap.faces_array(), b, uv[b])
    np.testing.assert_allclose(uv, ref, atol=1e-10 * np.abs(uv).max())
    assert abs(Q - 2 * conformal_energy(cap)).max() < 1e-10 * abs(Q).max()  # igl's Q is 2 L_C


def test_conformal_maps_of_a_cap_keep_angles_and_spectral_is_pin_free():
    sphere = generate("sphere_triangles", level=4)
    cap = geodesic_disk(sphere, 0, 1.2)[0]
    for element in ("p1", "diamond"):
        for uv in (lscm(cap, element), spectral_conformal(cap, element)):
            D = distortion(cap, uv)
            assert np.median(D["conformal"]) < 1.02 and (D["area"] > 0).all()
            # a cap of a sphere: its stereographic-like map grows towards the rim
            assert D["area"].max() / D["area"].min() > 1.5
    # the spectral map does not depend on a pin choice: rotated/reflected input, same shape
    uv = spectral_conformal(cap)
    R = np.linalg.qr(np.random.default_rng(0).normal(size=(3, 3)))[0]
    from polyfem.mesh import Mesh
    uv2 = spectral_conformal(Mesh(np.asarray(cap.points) @ R.T, cap.faces))
    assert _similarity_residual(uv, uv2) < 1e-6 or _similarity_residual(uv * [1, -1], uv2) < 1e-6
