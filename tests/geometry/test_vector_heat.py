"""The vector heat method: transport and the log map, on triangle and polygon meshes,
against the sphere's exact Levi-Civita transport and potpourri3d."""

import numpy as np
import pytest

from polyfem.errors import ElementError
from polyfem.geometry import VectorHeat, heat_geodesics, log_map, transport_vector
from polyfem.geometry.sphere_exact import sphere_log_map, sphere_transport
from polyfem.mesh.generate import generate


def _errors(mesh, element):
    """Mean |error| of the transport of e1 and of the log map over the hemisphere around a
    generic source (nearer the cut locus, paths that differ by O(h) enclose O(h) area:
    transport there is ill-conditioned on any mesh)."""
    X = np.asarray(mesh.points)
    d = np.array([0.3, 0.2, 0.93]) / np.linalg.norm([0.3, 0.2, 0.93])
    src = int(np.argmax(X @ d))
    p = X[src] / np.linalg.norm(X[src])
    vh = VectorHeat(mesh, element)
    near = np.arccos(np.clip(X @ p / np.linalg.norm(X, axis=1), -1, 1)) < 0.5 * np.pi
    T = vh.transport([src], [vh.e1[src]])
    L = vh.log_map(src)
    et = np.linalg.norm(T - sphere_transport(X, p, vh.e1[src]), axis=1)[near].mean()
    el = np.linalg.norm(L - sphere_log_map(X, p, vh.e1[src], vh.e2[src]), axis=1)[near].mean()
    return et, el


@pytest.mark.parametrize("name, element, levels, transport, log", [
    ("sphere_triangles", "p1", (2, 3), 1.2e-2, 2.5e-2),
    ("sphere_quads", "vr", (2, 3), 4e-3, 1.5e-2),
    ("sphere_quads", "diamond", (2, 3), 8e-3, 3.5e-2),
    ("sphere_concave", "harmonic", (2, 3), 1.2e-2, 3.5e-2),
])
def test_transport_and_log_map_on_the_sphere_converge(name, element, levels, transport, log):
    (e0, l0), (e1, l1) = (_errors(generate(name, level=lv), element) for lv in levels)
    assert e1 < transport and l1 < log
    assert e1 < 0.75 * e0 and l1 < l0


def test_voronoi_polygons():
    et, el = _errors(generate("sphere_voronoi", level=2), "diamond")
    assert et < 2e-2 and el < 2.5e-2


def test_a_plane_transports_by_the_identity_and_the_log_map_is_the_offset():
    m = generate("irregular_triangles", level=4)
    X = np.c_[np.asarray(m.points), np.zeros(m.n_vertices)]
    vh = VectorHeat(m)
    s = int(np.argmin(np.linalg.norm(X[:, :2] - 0.5, axis=1)))
    v = np.array([0.3, -0.4, 0.0])
    np.testing.assert_allclose(vh.transport([s], [v]), np.broadcast_to(v, X.shape), atol=1e-12)
    L = vh.log_map(s)
    off = np.c_[(X - X[s]) @ vh.e1[s], (X - X[s]) @ vh.e2[s]]
    # the radius is the heat-method distance (biased near the boundary); the direction is
    # the offset's
    np.testing.assert_allclose(np.linalg.norm(L, axis=1), heat_geodesics(m, [s]), atol=1e-12)
    z = (L[:, 0] + 1j * L[:, 1]) * np.conj(off[:, 0] + 1j * off[:, 1])
    r = np.linalg.norm(off, axis=1)
    inner = (r > 0) & (r < 0.3)  # the boundary 0.5 away bends the heat method's isolines
    assert np.abs(np.angle(z[inner])).mean() < 0.03
    C = vh.connection
    assert abs(C - C.conj().T).max() < 1e-12  # Hermitian


def test_two_sources_interpolate_magnitudes_and_errors_are_named():
    m = generate("sphere_triangles", level=3)
    vh = VectorHeat(m)
    a, b = 0, int(np.argmin(np.asarray(m.points) @ np.asarray(m.points)[0]))  # antipodes
    T = vh.transport([a, b], [vh.e1[a], 3 * vh.e1[b]])
    mag = np.linalg.norm(T, axis=1)
    assert mag[a] == pytest.approx(1, abs=0.05) and mag[b] == pytest.approx(3, abs=0.15)
    assert 1.5 < np.median(mag) < 2.5  # the equator: half way
    with pytest.raises(ElementError, match="normal to the surface"):
        vh.transport([a], [vh.normals[a]])
    with pytest.raises(ElementError, match="sources must be distinct"):
        vh.transport([a, a], [vh.e1[a], vh.e1[a]])
    with pytest.raises(ElementError, match="a surface or planar mesh"):
        VectorHeat(generate("tets", level=1))
    assert transport_vector(m, 0, vh.e1[0]).shape == (m.n_vertices, 3) and log_map(m, 0).shape == (m.n_vertices, 2)


def test_side_by_side_with_potpourri3d():
    pp3d = pytest.importorskip("potpourri3d")
    m = generate("sphere_triangles", level=4)
    X = np.asarray(m.points)
    d = np.array([0.3, 0.2, 0.93]) / np.linalg.norm([0.3, 0.2, 0.93])
    src = int(np.argmax(X @ d))
    p = X[src]
    s = pp3d.MeshVectorHeatSolver(X, m.faces_array())
    bx, by, _ = s.get_tangent_frames()
    vh = VectorHeat(m)
    v = vh.e1[src]
    Tp = s.transport_tangent_vector(src, [v @ bx[src], v @ by[src]])
    T3 = Tp[:, :1] * bx + Tp[:, 1:] * by
    near = np.arccos(np.clip(X @ p, -1, 1)) < 0.5 * np.pi
    exact = sphere_transport(X, p, v)
    ours = np.linalg.norm(vh.transport([src], [v]) - exact, axis=1)[near].mean()
    theirs = np.linalg.norm(T3 - exact, axis=1)[near].mean()
    # extrinsic chord directions against its intrinsic (rescaled) angles: within 3x
    assert ours < 3.0 * theirs
    assert np.linalg.norm(vh.transport([src], [v]) - T3, axis=1)[near].max() < 0.02
