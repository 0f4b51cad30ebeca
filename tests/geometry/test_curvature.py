"""Principal curvatures and directions, the Gaussian curvature's boundary convention
(against libigl's), and ``Mesh.faces_array``."""

import numpy as np
import pytest

from polyfem.errors import ElementError, MeshError
from polyfem.geometry import gaussian_curvature, principal_curvatures, vertex_normals
from polyfem.mesh import Mesh
from polyfem.mesh.generate import generate
from polyfem.mesh.generate.sphere import torus_surface


def _torus_truth(X, R=1.0, r=0.4):
    rho = np.hypot(X[:, 0], X[:, 1])
    cosv = (rho - R) / r
    u = np.arctan2(X[:, 1], X[:, 0])
    parallel = np.stack([-np.sin(u), np.cos(u), 0 * u], 1)
    return np.full(len(X), 1 / r), cosv / (R + r * cosv), parallel


def test_principal_curvatures_of_a_torus_converge_at_second_order():
    errs = []
    for n in (16, 32):
        m = torus_surface(n, 1.0, 0.4)
        X = np.asarray(m.points)
        k1, k2, d1, d2 = principal_curvatures(m)
        e1, e2, par = _torus_truth(X)
        errs.append(max(np.abs(k1 - e1).max(), np.abs(k2 - e2).max()))
        # κ1 = 1/r around the tube; κ2 along the parallels (|cos| to the parallel ~ 1)
        assert 1 - np.abs(np.einsum("nd,nd->n", d2, par)).min() < 1e-3
        np.testing.assert_allclose(np.einsum("nd,nd->n", d1, d2), 0, atol=1e-12)
        assert (k1 >= k2).all()
    assert np.log2(errs[0] / errs[1]) == pytest.approx(2.0, abs=0.2)


def test_principal_curvatures_of_the_unit_sphere_with_any_element():
    for name in ("sphere_triangles", "sphere_quads"):
        m = generate(name, level=4 if name == "sphere_triangles" else 3)
        for element in ("p1", "diamond") if name == "sphere_triangles" else ("diamond", "vr"):
            k1, k2, d1, d2 = principal_curvatures(m, element)
            err = np.maximum(np.abs(k1 - 1), np.abs(k2 - 1))
            # cotan's H at the icosphere's valence-5 vertices is off by 0.15 (the barycentric
            # mass): pointwise maxima do not converge there; the bulk does
            assert np.median(err) < 0.006 and np.quantile(err, 0.95) < 0.03, (name, element)
            n = vertex_normals(m)
            np.testing.assert_allclose(np.einsum("nd,nd->n", d1, n), 0, atol=1e-12)  # tangent
            np.testing.assert_allclose(np.einsum("nd,nd->n", d2, n), 0, atol=1e-12)


def test_gaussian_curvature_boundary_conventions_and_libigl():
    igl = pytest.importorskip("igl")
    m = generate("sphere_triangles", level=3)
    X = np.asarray(m.points)
    keep = X[:, 2] > -0.3  # a cap: open, with a boundary
    cap, _ = Mesh.of_cells(m, np.flatnonzero(keep[m.faces_array()].all(1)))
    turning = gaussian_curvature(cap, integrated=True)
    full = gaussian_curvature(cap, integrated=True, boundary="full")
    assert turning.sum() == pytest.approx(2 * np.pi, abs=1e-9)  # a disk: χ = 1
    b = cap.is_boundary_vertex
    np.testing.assert_allclose(full - turning, np.where(b, np.pi, 0.0), atol=1e-12)
    ref = igl.gaussian_curvature(np.asarray(cap.points), cap.faces_array())
    np.testing.assert_allclose(full, ref, atol=1e-12)
    with pytest.raises(ElementError, match="boundary must be"):
        gaussian_curvature(cap, boundary="igl")


def test_faces_array():
    m = generate("sphere_triangles", level=1)
    F = m.faces_array()
    assert F.shape == (m.n_faces, 3) and F.dtype == np.int64
    assert generate("sphere_quads", level=1).faces_array().shape[1] == 4
    with pytest.raises(MeshError, match="different degrees .*with 5 corners"):
        generate("voronoi", level=1).faces_array()
