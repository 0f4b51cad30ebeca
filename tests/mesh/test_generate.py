import numpy as np
import pytest

from polyfem import MeshError
from polyfem.mesh.generate import (
    FAMILIES, generate, hex_ball, hex_sphere, perturb, tetrahedralize, triangle_sphere, truncated_cube,
    truncated_octahedra_cube, voronoi_cube, voronoi_sphere, voronoi_square)


@pytest.mark.parametrize("family", sorted(FAMILIES))
def test_every_family_by_level(family):
    a, b = generate(family, 0, seed=3), generate(family, 1, seed=3)
    assert b.n_cells > 3 * a.n_cells  # each level halves h
    assert b.mean_edge_length < 0.6 * a.mean_edge_length
    again = generate(family, 1, seed=3)
    assert np.array_equal(again.points, b.points)  # deterministic by seed
    domain = FAMILIES[family].domain
    if domain == "unit_square":
        assert a.face_areas.sum() == pytest.approx(1.0)
        assert np.allclose(a.bounding_box()[0], 0) and np.allclose(a.bounding_box()[1], 1)
    elif domain == "unit_cube":
        assert a.cell_volumes.sum() == pytest.approx(1.0)
    elif domain == "torus":
        assert len(b.boundary_vertices) == 0
        assert a.face_areas.sum() < b.face_areas.sum() < 4 * np.pi**2 * 0.4
    elif domain == "unit_ball":
        assert np.allclose(np.linalg.norm(b.points[b.boundary_vertices], axis=1), 1.0)
        assert a.cell_volumes.sum() < b.cell_volumes.sum() < 4 / 3 * np.pi
    else:
        assert np.allclose(np.linalg.norm(a.points, axis=1), 1.0)
        if "cap" not in family:
            assert len(b.boundary_vertices) == 0


def test_voronoi_is_convex_and_relaxed():
    m = voronoi_square(200, seed=4, lloyd=30)
    info = m.info()
    assert info["nonconvex_faces"] == 0
    assert 5.5 < np.mean(m.faces.lengths) < 6.2  # Lloyd-relaxed cells are mostly hexagons


def test_seed_changes_voronoi():
    assert not np.array_equal(voronoi_square(50, seed=1).points.shape, voronoi_square(50, seed=2).points.shape) or \
        not np.allclose(voronoi_square(50, seed=1).points[:10], voronoi_square(50, seed=2).points[:10])


def test_concave_family_is_nonconvex():
    m = generate("concave", 1)
    assert m.info()["nonconvex_faces"] > 0.5 * m.n_faces
    s = generate("sphere_concave", 1)
    assert s.info()["nonconvex_faces"] > 0.5 * s.n_faces


def test_sphere_counts_match_the_benchmark_families():
    assert (hex_sphere(1).n_vertices, hex_sphere(1).n_faces) == (80, 42)  # hex_1 of the reference
    assert (hex_sphere(3).n_vertices, hex_sphere(3).n_faces) == (1280, 642)  # hex_3
    v = voronoi_sphere(64, seed=0)
    assert v.n_faces == 64 and v.n_vertices == 2 * 64 - 4  # Euler: V - E + F = 2 with degree-3 vertices


@pytest.mark.parametrize("bad", [{"family": "voronoy"}, {"family": "quads", "level": -1}])
def test_bad_generator_input(bad):
    with pytest.raises(MeshError, match="unknown mesh family 'voronoy'; did you mean 'voronoi'|level must be >= 0"):
        generate(bad.pop("family"), **bad)


def test_truncated_is_the_course_family(polylaplace):
    m = truncated_cube(2)
    assert (m.n_vertices, m.n_faces, m.n_cells) == (81, 244, 72)
    assert m.info()["cell_types"] == {"polyhedron": 8, "tetra": 64}
    ref = __import__("polyfem").read_mesh(polylaplace / "volume_meshes" / "cubes" / "cube_truncated_2.ovm")
    from scipy.spatial import cKDTree

    d, _ = cKDTree(m.points).query(ref.points - ref.points.min(axis=0))
    assert d.max() < 1e-12  # the same vertices (the OVM cube starts at its minimum corner)


def test_truncated_octahedra_inside():
    m = truncated_octahedra_cube(4)
    loops, owner = m.cell_face_loops
    nf = np.bincount(owner)
    inner = np.flatnonzero(nf == 14)
    assert len(inner) >= 27  # the cells of the interior lattice points and centres away from the sides
    degs = np.array([sorted(loops.lengths[owner == c]) for c in inner[:5]])
    assert np.all(degs == [4] * 6 + [6] * 8)  # 6 squares, 8 hexagons
    assert m.cell_volumes.sum() == pytest.approx(1.0)


def test_ball_converges_to_the_ball():
    v = [hex_ball(n).cell_volumes.sum() for n in (2, 4, 8)]
    err = np.abs(np.array(v) - 4 / 3 * np.pi)
    assert err[2] < err[1] / 3 < err[0] / 9


@pytest.mark.filterwarnings("error")  # no cell re-oriented: none inverted by the map
def test_ball_tets_at_every_level_no_tetrahedron_inverts():
    from polyfem.mesh.generate.ball import mirrored_kuhn

    for level in range(5):
        m = generate("ball_tets", level)
        X = m.points[m.tets]
        vol = np.linalg.det(X[:, 1:] - X[:, :1]) / 6
        assert m.n_cells == 48 * 8 ** level and vol.min() > 0.05 * vol.max()
    assert vol.sum() == pytest.approx(4 / 3 * np.pi, rel=2e-3)
    # the grid before the map: conforming (each interior face twice), mirrored in every octant
    pts, tets = mirrored_kuhn(2)
    assert len(pts) == 5 ** 3 and np.allclose(np.sort(pts[:, 0]), -np.sort(-pts[:, 0])[::-1])
    faces = np.sort(np.concatenate([tets[:, [1, 2, 3]], tets[:, [0, 2, 3]], tets[:, [0, 1, 3]], tets[:, [0, 1, 2]]]), 1)
    _, count = np.unique(faces, axis=0, return_counts=True)
    assert set(count) == {1, 2} and (count == 1).sum() == 6 * 4 * 4 * 2  # the cube's boundary triangles


def test_perturb_makes_nonplanar_faces_and_keeps_the_boundary():
    m = voronoi_cube(40, seed=1)
    p = perturb(m, 0.2, seed=2)
    assert p.info()["nonplanar_faces"] > 0.5 * m.n_faces and m.info()["nonplanar_faces"] == 0
    assert np.array_equal(p.points[p.boundary_vertices], m.points[m.boundary_vertices])
    assert p.n_cells == m.n_cells and p.cell_volumes.sum() == pytest.approx(1.0)
    q = generate("hexes", 1, perturb=0.2)
    assert q.info()["nonplanar_faces"] > 0
    with pytest.raises(MeshError, match="amount"):
        perturb(m, 0.7)


def test_tetrahedralize_a_closed_surface():
    s = triangle_sphere(2)
    t = tetrahedralize(s, edge_length=0.3, num_threads=1)
    assert t.info()["cell_types"] == {"tetra": t.n_cells} and t.n_cells > 100
    enclosed = np.abs(np.einsum("ij,ij->i", s.points[s.faces.values.reshape(-1, 3)[:, 0]], s.face_vector_areas)).sum() / 3
    assert t.cell_volumes.sum() == pytest.approx(enclosed, rel=0.02)
    with pytest.raises(MeshError, match="not closed"):
        tetrahedralize(generate("sphere_triangles", 1, cap=0.5))
    with pytest.raises(MeshError, match="triangles"):
        tetrahedralize(generate("sphere_quads", 0))
