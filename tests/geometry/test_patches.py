"""Boundary loops, hole filling and disk patches (polyfem.geometry.patches): hand-checkable
meshes, then the real models (Spot cut to a geodesic cap, the bunny with its holes filled)
parameterized without fold-overs."""

import warnings

import numpy as np
import pytest

import polyfem
from polyfem.geometry import (boundary_loops, disk_patch, face_components, fill_holes, fold_overs, geodesic_disk,
                              heat_geodesics, parameterize, submesh)
from polyfem.mesh.generate import generate

SPHERE = generate("sphere_triangles", 3)


def _grid_with_holes():
    """A 6 × 6 grid of squares with the squares (1, 1) and (3, 3) removed: three loops."""
    n = 6
    pts = np.array([[i, j] for j in range(n + 1) for i in range(n + 1)], dtype=float)
    quads = [[j * (n + 1) + i, j * (n + 1) + i + 1, (j + 1) * (n + 1) + i + 1, (j + 1) * (n + 1) + i]
             for j in range(n) for i in range(n) if (i, j) not in ((1, 1), (3, 3))]
    return polyfem.Mesh(pts, quads)


def test_boundary_loops_of_a_grid_with_two_holes():
    m = _grid_with_holes()
    loops = boundary_loops(m)
    assert [len(lp) for lp in loops] == [24, 4, 4]
    # each loop is closed along mesh edges, the outer one counter-clockwise (mesh on the left)
    for lp in loops:
        assert (m.edge_index(lp, np.roll(lp, -1)) >= 0).all()
    outer = m.points[loops[0]]
    assert 0.5 * np.sum(outer[:, 0] * np.roll(outer[:, 1], -1) - np.roll(outer[:, 0], -1) * outer[:, 1]) == 36
    hole = m.points[loops[1]]
    assert 0.5 * np.sum(hole[:, 0] * np.roll(hole[:, 1], -1) - np.roll(hole[:, 0], -1) * hole[:, 1]) == -1
    assert boundary_loops(SPHERE) == []


def test_fill_holes_keeps_the_longest_loop_and_orients_the_fans():
    m = _grid_with_holes()
    f = fill_holes(m)
    assert f.n_vertices == m.n_vertices + 2 and f.n_faces == m.n_faces + 8
    assert [len(lp) for lp in boundary_loops(f)] == [24]
    assert np.isclose(f.face_areas.sum(), 36.0)  # the holes' area, no fold (planar: all counter-clockwise)
    assert np.allclose(f.points[m.n_vertices:], [[1.5, 1.5], [3.5, 3.5]])
    assert f.point_data["filled"].sum() == 2
    assert fill_holes(SPHERE) is SPHERE
    z = SPHERE.face_centroids[:, 2]
    holey, _ = submesh(SPHERE, np.abs(z) < 0.9)  # both polar caps cut off
    assert len(boundary_loops(holey)) == 2
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no fan re-oriented
        closed = fill_holes(holey, keep=None)
    assert boundary_loops(closed) == [] and closed.n_vertices - closed.n_edges + closed.n_faces == 2
    assert np.allclose(closed.face_vector_areas.sum(axis=0), 0, atol=1e-12)


def test_parameterize_names_the_fix_for_several_loops():
    with pytest.raises(polyfem.MeshError, match=r"3 loops \(of 24, 4, 4 edges\).*fill_holes"):
        parameterize(_grid_with_holes())
    uv = parameterize(fill_holes(_grid_with_holes()), "mean_value")
    assert fold_overs(fill_holes(_grid_with_holes()), uv) == 0


def test_submesh_and_components():
    m = _grid_with_holes()
    sub, used = submesh(m, [0, 1])
    assert sub.n_faces == 2 and sub.n_vertices == 6
    assert np.allclose(sub.points, m.points[used])
    assert (face_components(m) == 0).all()
    two, _ = submesh(m, [0, m.n_faces - 1])  # opposite corners: two components
    assert sorted(np.bincount(face_components(two))) == [1, 1]
    with pytest.raises(polyfem.MeshError, match="no face selected"):
        submesh(m, [])


def test_geodesic_disk_of_the_sphere_is_a_cap():
    d = heat_geodesics(SPHERE, [0])
    cap, used = geodesic_disk(SPHERE, 0, 1.0)
    assert len(boundary_loops(cap)) == 1
    assert (used >= 0).all() and (d[used] <= 1.0).all()
    # the spherical cap of geodesic radius 1 has area 2π(1 − cos 1); its inscribed faces less
    assert 0.8 < cap.face_areas.sum() / (2 * np.pi * (1 - np.cos(1.0))) < 1.0
    assert fold_overs(cap, parameterize(cap, "cotan")) == 0
    with pytest.raises(polyfem.MeshError, match="closed surface"):
        geodesic_disk(SPHERE, 0, 10.0)
    with pytest.raises(polyfem.MeshError, match="source must be a vertex"):
        geodesic_disk(SPHERE, SPHERE.n_vertices, 1.0)
    with pytest.raises(polyfem.MeshError, match="inside needs one flag per vertex"):
        disk_patch(SPHERE, np.ones(3, bool), 0)


@pytest.mark.parametrize("element", ["uniform", "mean_value", "cotan"])
def test_real_models_become_disks_and_map_without_fold_overs(models, element):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the bunny's unused vertices
        bunny = polyfem.read_mesh(models / "stanford-bunny.obj")
    assert [len(lp) for lp in boundary_loops(bunny)] == [80, 42, 40, 39, 22]
    disk = fill_holes(bunny)
    assert disk.n_vertices - disk.n_edges + disk.n_faces == 1
    assert fold_overs(disk, parameterize(disk, element)) == 0
    spot = polyfem.read_mesh(models / "spot_triangulated.obj")
    cap, _ = geodesic_disk(spot, 0, 0.6)
    assert len(boundary_loops(cap)) == 1 and cap.n_faces > 500
    assert fold_overs(cap, parameterize(cap, element)) == 0
