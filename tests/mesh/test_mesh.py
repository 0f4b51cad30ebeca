import warnings

import numpy as np
import pytest

from polyfem import Mesh, MeshError
from polyfem.mesh.generate import hex_cube, quad_square, tet_cube, triangle_sphere
from polyfem.mesh.ragged import Ragged

SQUARE = np.array([[0, 0], [1, 0], [1, 1], [0, 1.0]])


def test_ragged_groups_and_navigation():
    r = Ragged.from_rows([[0, 1, 2], [3, 4, 5, 6], [7, 8, 9]])
    assert r.lengths.tolist() == [3, 4, 3]
    g = r.groups()
    assert g[3][0].tolist() == [0, 2] and g[3][1].tolist() == [[0, 1, 2], [7, 8, 9]]
    assert r.values[r.next_index].tolist() == [1, 2, 0, 4, 5, 6, 3, 8, 9, 7]
    assert r.reversed_rows(np.array([False, True, False]))[1].tolist() == [6, 5, 4, 3]


def test_ragged_groups_of_one_degree_are_read_only_views():
    r = Ragged.from_rows(np.arange(12).reshape(3, 4))
    (k, (rows, block)), = r.groups().items()
    assert k == 4 and rows.tolist() == [0, 1, 2] and block.tolist() == np.arange(12).reshape(3, 4).tolist()
    assert not block.flags.writeable and np.shares_memory(block, r.values) and r.values.flags.writeable
    # offsets that do not start at 0 cover part of the values: the general route
    part = Ragged(np.arange(10), np.array([2, 5, 8]))
    assert part.groups()[3][1].tolist() == [[2, 3, 4], [5, 6, 7]]


def test_unique_helpers_match_numpy():
    from polyfem.mesh.mesh import unique_rows
    from polyfem.mesh.ragged import unique

    rng = np.random.default_rng(0)
    a = rng.integers(-5, 7, size=(500, 3))
    first, inv, counts = unique_rows(a)
    ref, ref_inv, ref_counts = np.unique(a, axis=0, return_inverse=True, return_counts=True)
    assert np.array_equal(a[first], ref) and np.array_equal(inv, ref_inv.ravel()) and np.array_equal(counts, ref_counts)
    # rows whose packed key would not fit in 62 bits take the column-by-column sort
    wide = rng.integers(-5, 7, size=(500, 3)) * (2**40)
    first, inv, counts = unique_rows(wide)
    ref, ref_inv, ref_counts = np.unique(wide, axis=0, return_inverse=True, return_counts=True)
    assert np.array_equal(wide[first], ref) and np.array_equal(inv, ref_inv.ravel()) and np.array_equal(counts, ref_counts)
    first, inv, counts = unique_rows(a[:, 0])  # one column given as a 1-D array
    assert np.array_equal(a[first, 0], np.unique(a[:, 0])) and counts.sum() == len(a)
    v = rng.integers(0, 10**9, size=10_000)
    assert np.array_equal(unique(v), np.unique(v)) and len(unique(np.zeros(0, int))) == 0


def test_planar_square_of_two_triangles():
    m = Mesh(SQUARE, [[0, 1, 2], [0, 2, 3]])
    assert m.kind == "planar" and m.dim == 2 and m.tdim == 2
    assert m.n_edges == 5
    assert np.allclose(m.face_areas, 0.5)
    assert m.boundary_vertices.tolist() == [0, 1, 2, 3]
    assert len(m.boundary_edges) == 4
    assert m.mean_edge_length == pytest.approx((4 + np.sqrt(2)) / 5)
    assert np.allclose(m.face_centroids, [[2 / 3, 1 / 3], [1 / 3, 2 / 3]])


def test_z_zero_points_give_a_planar_mesh():
    m = Mesh(np.column_stack([SQUARE, np.zeros(4)]), [[0, 1, 2, 3]])
    assert m.kind == "planar" and m.points.shape == (4, 2)


def test_surface_mesh_nonplanar_polygon():
    p = np.array([[0, 0, 0], [1, 0, 0.2], [1, 1, 0], [0, 1, 0.2]])
    m = Mesh(p, [[0, 1, 2, 3]])
    assert m.kind == "surface"
    assert np.allclose(m.face_normals[0] @ [0, 0, 1], np.linalg.norm(m.face_normals[0, 2]))
    assert m.info()["nonplanar_faces"] == 1


def test_uniformly_clockwise_faces_are_flipped_silently():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        m = Mesh(SQUARE, [[0, 2, 1], [0, 3, 2]])
    assert np.all(m.face_vector_areas > 0)


def test_mixed_orientation_is_repaired_with_a_warning():
    with pytest.warns(UserWarning, match="re-oriented 1 clockwise"):
        m = Mesh(SQUARE, [[0, 1, 2], [0, 3, 2]])
    assert np.all(m.face_vector_areas > 0)


def test_surface_orientation_repair():
    s = triangle_sphere(1)
    f = s.faces.values.reshape(-1, 3).copy()
    f[::3] = f[::3, ::-1]
    with pytest.warns(UserWarning, match="consistent orientation"):
        m = Mesh(s.points, f)
    a, b = m.faces.values, m.faces.values[m.faces.next_index]
    # every directed edge now appears once
    assert len({(x, y) for x, y in zip(a.tolist(), b.tolist())}) == len(a)


@pytest.mark.parametrize(
    "points, faces, match",
    [
        (SQUARE, [[0, 1, 7]], "face 0 refers to vertex 7"),
        (SQUARE, [[0, 1]], "face 0 has 2 vertices"),
        (SQUARE, [[0, 1, 2], [0, 1, 1]], r"face 1 repeats a vertex"),
        (np.array([[0, 0], [1, 0], [2, 0.0]]), [[0, 1, 2]], "face 0 .* zero area"),
        (np.array([[0, 0], [np.nan, 0], [1, 1.0]]), [[0, 1, 2]], "vertex 1 has a non-finite"),
        (np.array([[0, 0], [1, 0], [0, 1], [1, 1], [-1, -1.0]]), [[0, 1, 2], [1, 3, 2], [0, 1, 4], [0, 2, 1]],
         "non-manifold edge"),
    ],
)
def test_invalid_polygon_meshes_name_the_defect(points, faces, match):
    with pytest.raises(MeshError, match=match):
        Mesh(points, faces)


def test_moebius_strip_is_not_orientable():
    n = 8
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    pts = []
    for ti in t:
        for s in (-0.3, 0.3):
            pts.append([(1 + s * np.cos(ti / 2)) * np.cos(ti), (1 + s * np.cos(ti / 2)) * np.sin(ti), s * np.sin(ti / 2)])
    faces = []
    for i in range(n):
        a, b = 2 * i, 2 * i + 1
        c, d = (2 * (i + 1)) % (2 * n), (2 * (i + 1) + 1) % (2 * n)
        if i == n - 1:
            c, d = d, c  # the half twist
        faces.append([a, c, d, b])
    with pytest.raises(MeshError, match="not orientable"):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            Mesh(np.array(pts), faces)


def test_error_names_the_source_file():
    with pytest.raises(MeshError, match=r"^my\.obj: face 0"):
        Mesh(SQUARE, [[0, 1, 9]], source="my.obj")


def test_tet_mesh_volumes_and_boundary():
    m = tet_cube(2)
    assert m.kind == "volume" and m.n_cells == 48
    assert m.cell_volumes.sum() == pytest.approx(1.0)
    assert np.all(m.cell_types == "tetra")
    assert m.tets is not None
    x = m.points[m.tets]
    det = np.einsum("ij,ij->i", x[:, 1] - x[:, 0], np.cross(x[:, 2] - x[:, 0], x[:, 3] - x[:, 0]))
    assert np.all(det > 0)
    assert len(m.boundary_faces) == 6 * 2 * 4
    assert len(m.boundary_vertices) == 27 - 1


def test_hex_mesh_faces_are_shared_once():
    m = hex_cube(2)
    assert m.n_faces == 36 and np.all(m.cell_types == "hexahedron")
    fc = m.face_cells
    assert (fc[:, 1] >= 0).sum() == 12  # interior faces
    assert np.allclose(m.cell_centroids[0], [0.25, 0.25, 0.25])


def test_inverted_tets_mixed_are_repaired_with_warning():
    m = tet_cube(1)
    t = m.tets.copy()
    t[0] = t[0, [0, 2, 1, 3]]
    with pytest.warns(UserWarning, match="inverted"):
        m2 = Mesh(m.points, cells=t)
    assert np.all(m2.cell_volumes > 0)


def test_polyhedron_from_face_lists_and_inconsistent_faces():
    cube = hex_cube(1)
    loops, _ = cube.cell_face_loops
    faces = [loops[i].tolist() for i in range(6)]
    faces[2] = faces[2][::-1]  # one face against the others
    with pytest.warns(UserWarning, match="consistent orientation"):
        m = Mesh(cube.points, cells=[faces])
    assert m.cell_volumes[0] == pytest.approx(1.0)
    assert m.cell_types[0] == "hexahedron"


@pytest.mark.parametrize(
    "cells, match",
    [
        ([[[0, 1, 2], [0, 1, 3], [0, 2, 3]]], "cell 0 has 3 faces"),
        ([[[0, 1, 2], [0, 1, 3], [0, 2, 3], [0, 1, 2]]], "cell 0 is not closed"),
        ([[[0, 1, 2], [0, 1, 3], [0, 2, 3], [1, 2, 9]]], "refers to vertex 9"),
    ],
)
def test_invalid_cells_name_the_cell(cells, match):
    pts = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1.0]])
    with pytest.raises(MeshError, match=match):
        Mesh(pts, cells=cells)


def test_zero_volume_cell():
    pts = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0.0]])
    with pytest.raises(MeshError, match="cell 0 has zero volume"):
        Mesh(pts, cells=np.array([[0, 1, 2, 3]]))


def test_overlapping_cells_are_refused():
    pts = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1.0], [0, 0, 0.5]])
    with pytest.raises(MeshError, match="overlap"):
        Mesh(pts, cells=np.array([[0, 1, 2, 3], [0, 1, 2, 4]]))


def test_non_manifold_face():
    pts = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1.0], [0, 0, -1], [0.2, 0.2, 1]])
    with pytest.raises(MeshError, match="non-manifold face|overlap"):
        Mesh(pts, cells=np.array([[0, 1, 2, 3], [0, 2, 1, 4], [0, 1, 2, 5]]))


def test_quality_summary_counts():
    info = quad_square(3).info()
    assert info["faces"] == 9 and info["face_degrees"] == {4: 9}
    assert info["boundary_edges"] == 12 and info["area"] == pytest.approx(1.0)
