"""The tufted Laplacian and the point-cloud Laplacian through robust_laplacian (tufted.py)."""

import numpy as np
import pytest

import polyfem
from polyfem.mesh.generate import generate

robust_laplacian = pytest.importorskip("robust_laplacian")


def test_equals_cotan_with_lumped_mass_on_a_delaunay_mesh():
    m = generate("sphere_triangles", 2)  # Delaunay: the intrinsic triangulation is the mesh
    K1, M1 = polyfem.stiffness(m, "p1"), polyfem.mass(m, "p1", lumped=True)
    K, M = polyfem.stiffness(m, "tufted", mollify=0.0), polyfem.mass(m, "tufted", mollify=0.0)
    assert abs(K - K1).max() <= 1e-12 * abs(K1).max() and abs(M - M1).max() <= 1e-12 * M1.max()


def test_polygons_are_fan_triangulated():
    m = generate("voronoi", 1)
    K = polyfem.stiffness(m, "tufted")
    assert abs(K - K.T).max() == 0 and abs(K @ np.ones(m.n_vertices)).max() < 1e-12 * abs(K).max()


def test_point_cloud_laplacian():
    rng = np.random.default_rng(1)
    P = rng.normal(size=(400, 3))
    P /= np.linalg.norm(P, axis=1, keepdims=True)
    K, M = polyfem.point_cloud_laplacian(P, n_neighbors=20)
    assert K.shape == (400, 400) and abs(K - K.T).max() < 1e-12 and np.isclose(M.sum(), 4 * np.pi, rtol=0.05)
    with pytest.raises(polyfem.ElementError, match="n_neighbors must be an integer"):
        polyfem.point_cloud_laplacian(P, n_neighbors=1000)
    with pytest.raises(polyfem.ElementError, match="finite"):
        polyfem.point_cloud_laplacian(np.full((5, 3), np.nan))


def test_tufted_laplacian_of_a_non_manifold_soup():
    """Three triangles on one edge (refused by polyfem.Mesh) and a pinched vertex: the tufted
    Laplacian is still symmetric, semi-definite, with the constants in its kernel."""
    P = np.array([[0, 0, 0], [1, 0, 0], [0.5, 1, 0], [0.5, -1, 0], [0.5, 0, 1], [2, 1, 1], [2, -1, 1.0]])
    F = np.array([[0, 1, 2], [1, 0, 3], [0, 1, 4], [1, 5, 6]])
    with pytest.raises(polyfem.MeshError, match="non-manifold edge"):
        polyfem.Mesh(P, F)
    K, M = polyfem.tufted_laplacian(P, F)
    ev = np.linalg.eigvalsh(K.toarray())
    assert abs(K - K.T).max() < 1e-14 and ev[0] > -1e-12 and abs(K @ np.ones(7)).max() < 1e-12
    assert np.all(M.diagonal() > 0)
    with pytest.raises(polyfem.ElementError, match="face 1 has a vertex index outside"):
        polyfem.tufted_laplacian(P, [[0, 1, 2], [0, 1, 9]])
    with pytest.raises(polyfem.ElementError, match="face 0 repeats a vertex"):
        polyfem.tufted_laplacian(P, [[0, 0, 2]])
