"""Curvature, smoothing, heat geodesics, parameterization, manifold harmonics and Laplacian
editing (polyfem.geometry), each against an exact answer."""

import numpy as np
import pytest

import polyfem
from polyfem.geometry import (LaplacianEditor, eigenfunctions, fold_overs, gaussian_curvature, heat_geodesics,
                              heat_kernel_signature, mean_curvature, parameterize, smooth)
from polyfem.mesh.generate import generate, perturb

SPHERE = generate("sphere_triangles", 3)


def _cap(z0=0.2):
    m = SPHERE
    f = m.faces.values.reshape(-1, 3)
    fk = f[np.all(m.points[f, 2] > z0, axis=1)]
    used = np.unique(fk)
    remap = np.full(m.n_vertices, -1)
    remap[used] = np.arange(len(used))
    return polyfem.Mesh(m.points[used], remap[fk])


@pytest.mark.parametrize("element", ["cotan", "idt", "vr", "diamond"])
def test_mean_curvature_of_the_unit_sphere_is_one(element):
    H = mean_curvature(SPHERE, element)
    assert np.median(H) == pytest.approx(1.0, abs=0.01) and H.min() > 0.95


def test_mean_curvature_sign_follows_the_normals():
    flipped = polyfem.Mesh(SPHERE.points, SPHERE.faces.values.reshape(-1, 3)[:, ::-1])
    assert np.median(mean_curvature(flipped)) == pytest.approx(-1.0, abs=0.01)


def test_gauss_bonnet_and_sphere_curvature():
    assert gaussian_curvature(SPHERE, integrated=True).sum() == pytest.approx(4 * np.pi, rel=1e-12)
    assert np.median(gaussian_curvature(SPHERE)) == pytest.approx(1.0, abs=0.01)
    cap = _cap()
    # a disk: Σ defect = 2π χ = 2π (interior defects plus boundary turning)
    assert gaussian_curvature(cap, integrated=True).sum() == pytest.approx(2 * np.pi, rel=1e-12)


def test_smoothing_shrinks_a_noisy_sphere_towards_the_smooth_one():
    rng = np.random.default_rng(0)
    noisy = polyfem.Mesh(SPHERE.points * (1 + 0.03 * rng.normal(size=(SPHERE.n_vertices, 1))),
                         SPHERE.faces.values.reshape(-1, 3))
    sm = smooth(noisy, t=3e-3, steps=3)  # h² ≈ 1e-2
    r0, r1 = np.linalg.norm(noisy.points, axis=1), np.linalg.norm(sm.points, axis=1)
    assert r1.std() < 0.5 * r0.std() and sm.n_faces == noisy.n_faces
    with pytest.raises(polyfem.ElementError, match="t must be a positive number"):
        smooth(noisy, t=-1)
    cap = _cap()
    moved = smooth(cap, t=1e-2)
    b = cap.is_boundary_vertex
    assert np.array_equal(moved.points[b], cap.points[b])  # fixed boundary


@pytest.mark.parametrize("element", ["cotan", "idt", "diamond"])
def test_heat_geodesics_on_the_sphere_converge(element):
    errs = []
    for level in (2, 3, 4):
        m = generate("sphere_triangles", level)
        exact = np.arccos(np.clip(m.points @ m.points[0], -1, 1))
        d = heat_geodesics(m, [0], element)
        errs.append(np.mean(np.abs(d - exact)) / np.pi)
    assert errs[-1] < 5e-3 and errs[2] < errs[1] < errs[0]
    assert d[0] == 0


def test_heat_geodesics_refuse_bad_sources_and_gradient_free_elements():
    with pytest.raises(polyfem.ElementError, match="sources must be vertex indices"):
        heat_geodesics(SPHERE, [SPHERE.n_vertices])
    with pytest.raises(polyfem.ElementError, match="needs a gradient"):
        heat_geodesics(SPHERE, [0], "graph")


@pytest.mark.parametrize("element", ["uniform", "mean_value", "cotan"])
def test_parameterizations_of_a_disk_are_bijective(element):
    cap = _cap()
    uv = parameterize(cap, element)
    assert fold_overs(cap, uv) == 0
    b = cap.is_boundary_vertex
    assert np.allclose(np.linalg.norm(uv[b], axis=1), 1.0)
    sq = parameterize(cap, element, boundary="square")
    assert fold_overs(cap, sq) == 0 and np.allclose(sq.min(0), 0) and np.allclose(sq.max(0), 1)
    with pytest.raises(polyfem.MeshError, match="no boundary"):
        parameterize(SPHERE)


def test_manifold_harmonics_of_the_sphere():
    lam, phi = eigenfunctions(SPHERE, 9)
    assert abs(lam[0]) < 1e-8 and np.allclose(lam[1:4], 2, rtol=0.01) and np.allclose(lam[4:9], 6, rtol=0.01)
    M = polyfem.mass(SPHERE, "p1", lumped=True)
    assert np.allclose(phi.T @ (M @ phi), np.eye(9), atol=1e-10)
    h = heat_kernel_signature(SPHERE, [0.5, 1.0], k=30)
    # homogeneous on the sphere: Σ_l (2l+1)/(4π) e^{−l(l+1)t} (truncated at l = 4 here)
    assert h.shape == (SPHERE.n_vertices, 2) and h[:, 1].std() < 1e-3 * h[:, 1].mean()
    ref = sum((2 * l + 1) / (4 * np.pi) * np.exp(-l * (l + 1) * 1.0) for l in range(5))
    assert np.median(h[:, 1]) == pytest.approx(ref, rel=0.02) and np.all(h[:, 0] > h[:, 1])


@pytest.mark.parametrize("element, weights, rotations", [("cotan", None, "none"), ("uniform", None, "none"),
                                                         ("mean_value", 5.0, "none"), ("cotan", None, "arap")])
def test_laplacian_editing(element, weights, rotations):
    m = perturb(generate("sphere_triangles", 3), 0.1, seed=2)
    X = m.points
    anchors = np.flatnonzero(X[:, 2] < -0.5)
    handles = np.flatnonzero(X[:, 2] > 0.8)
    ed = LaplacianEditor(m, anchors, handles, element, weights=weights, rotations=rotations)
    assert abs(ed.deform(X[handles]) - X).max() < 1e-9  # no edit: the mesh
    shift = np.array([0.1, -0.2, 0.3])
    if weights is None:  # a rigid translation of every constraint translates the mesh
        ed_all = LaplacianEditor(m, [], np.r_[anchors, handles], element, rotations=rotations)
        allc = np.r_[anchors, handles]  # the positions in the order of the handles given
        assert abs(ed_all.deform(X[allc] + shift) - (X + shift)).max() < 1e-8
    Y = ed.deform(X[handles] + shift)
    tol = 1e-12 if weights is None else 1e-2
    assert abs(Y[anchors] - X[anchors]).max() <= tol  # anchors stay put
    assert abs(Y[handles] - X[handles] - shift).max() <= max(tol, 1e-12)
    with pytest.raises(polyfem.ElementError, match="both an anchor and a handle"):
        LaplacianEditor(m, [0, 1], [1])


def test_editing_keeps_the_callers_order_of_handles():
    m = generate("sphere_triangles", 2)
    X = m.points
    anchors = np.flatnonzero(X[:, 2] < -0.5)
    handles = np.flatnonzero(X[:, 2] > 0.8)[::-1].copy()  # descending: not the sorted order
    target = X[handles] + np.outer(np.arange(len(handles)), [0.01, 0, 0])  # a different move per handle
    Y = LaplacianEditor(m, anchors, handles).deform(target)
    assert abs(Y[handles] - target).max() < 1e-12  # each position on the vertex it was given for
    with pytest.raises(polyfem.ElementError, match="handles lists vertex .* more than once"):
        LaplacianEditor(m, anchors, np.r_[handles, handles[:1]])


def test_editing_with_geodesic_weights_and_a_region_of_interest():
    m = generate("sphere_triangles", 3)
    X = m.points
    handles = np.flatnonzero(X[:, 2] > 0.8)
    roi = np.flatnonzero(X[:, 2] > 0.0)
    ed = LaplacianEditor(m, [], handles, roi=roi, weights="geodesic")
    assert len(ed.anchors) == m.n_vertices - len(roi)
    Y = ed.deform(X[handles] + [0, 0, 0.2])
    assert abs(Y[X[:, 2] < -0.1] - X[X[:, 2] < -0.1]).max() < 1e-2  # outside the region: (softly) fixed
    assert abs(ed.deform(X[handles]) - X).max() < 1e-9
    with pytest.raises(polyfem.ElementError, match="weights must be"):
        LaplacianEditor(m, [0], handles, weights="far")


@pytest.mark.parametrize("element", ["degoes20", "vr", "diamond", "harmonic"])
def test_heat_geodesics_with_polygon_elements_on_quads(element):
    m = generate("sphere_quads", 3)
    exact = np.arccos(np.clip(m.points @ m.points[0], -1, 1))
    assert np.mean(np.abs(heat_geodesics(m, [0], element) - exact)) / np.pi < 0.025


def test_volume_meshes_are_refused_by_smoothing_and_parameterization():
    cube = polyfem.generators.hex_cube(2)
    with pytest.raises(polyfem.ElementError, match="smooth: a surface or planar mesh"):
        smooth(cube, t=0.1)
    with pytest.raises(polyfem.MeshError, match="parameterize: a disk-like surface"):
        parameterize(cube)
    with pytest.raises(polyfem.MeshError, match="mean curvature needs a surface mesh"):
        mean_curvature(cube)


def test_smoothing_time_in_units_of_the_edges_is_scale_invariant():
    from polyfem.mesh import Mesh
    noisy = perturb(generate("sphere_triangles", level=3), 0.3, seed=1)
    big = Mesh(100.0 * np.asarray(noisy.points), noisy.faces)
    a = smooth(noisy, t=0.5, t_unit="h2", steps=2)
    b = smooth(big, t=0.5, t_unit="h2", steps=2)
    np.testing.assert_allclose(100.0 * np.asarray(a.points), b.points, rtol=1e-9, atol=1e-9)
    h = noisy.mean_edge_length
    np.testing.assert_allclose(a.points, smooth(noisy, t=0.5 * h * h, steps=2).points, atol=1e-12)
    with pytest.raises(polyfem.ElementError, match="t_unit must be"):
        smooth(noisy, t=1.0, t_unit="edges")
