"""The polyhedral dual of a tetrahedral mesh, cut at the surface (polyfem.mesh.generate.polyhedral)."""

import warnings

import numpy as np
import pytest

import polyfem
from polyfem.errors import MeshError
from polyfem.mesh.generate import generate, polyhedral_mesh, tet_dual
from polyfem.mesh.generate.polyhedral import voronoi_polyhedra
from polyfem.mesh.tags import NO_TAG


def test_the_dual_of_one_tetrahedron_by_hand():
    """One tetrahedron: four cells, one per corner, each the corner's quarter of the tet: 3
    dual faces (its edges) and 3 quads on the surface; volumes V/4 by symmetry of a regular
    tetrahedron."""
    p = np.array([[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]], dtype=float)
    t = polyfem.Mesh(p, cells=np.array([[0, 1, 2, 3]]))
    d = tet_dual(t)
    assert d.n_cells == 4 and np.all(d.cells.lengths == 6)
    assert np.allclose(d.cell_volumes, t.cell_volumes[0] / 4)
    # vertices: the centroid, 4 face centroids, 6 edge midpoints, 4 corners
    assert d.n_vertices == 1 + 4 + 6 + 4
    assert np.allclose(d.points[0], 0) and np.allclose(sorted(map(tuple, d.points[-4:])), sorted(map(tuple, p)))
    # the dual face of an interior-less edge is the quad (midpoint, face centroid, centre, face centroid)
    assert np.all(d.faces.lengths == 4)
    kinds = d.point_data["dual_of"][:, 0]
    assert kinds.tolist() == [3] + [2] * 4 + [1] * 6 + [0] * 4


@pytest.mark.parametrize("family, level", [("tets", 2), ("ball_tets", 1)])
def test_the_dual_tiles_the_tetrahedra_and_is_conforming(family, level):
    t = generate(family, level)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # every face comes oriented: no repair
        d = tet_dual(t)
    assert d.n_cells == t.n_vertices
    assert np.all(d.cell_volumes > 0) and d.cell_volumes.sum() == pytest.approx(t.cell_volumes.sum(), rel=1e-12)
    # a conforming mesh: the dual face of every edge has the edge's two end cells, the
    # boundary is the tetrahedra's surface, three planar quads per triangle
    fc = d.face_cells
    assert ((fc >= 0).all(axis=1)).sum() == t.n_edges
    bf = d.boundary_faces
    assert len(bf) == 3 * len(t.boundary_faces)
    tri = t.points[t.faces.values.reshape(-1, 3)[t.boundary_faces]]
    surface = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1).sum()
    assert d.face_areas[bf].sum() == pytest.approx(surface, rel=1e-12)
    # the boundary quads are planar (they lie in the triangles), interior faces need not be
    assert d.info()["nonplanar_faces"] <= d.n_faces - len(bf)


def test_linear_functions_are_reproduced_on_the_dual():
    """vr and diamond on the dual reproduce a linear solution (linear precision)."""
    from polyfem.problems import Poisson

    d = tet_dual(generate("ball_tets", 1))
    for el in ("vr", "diamond"):
        s = Poisson(exact="1 + x - 2*y + 3*z").solve(d, el)
        assert s.errors["max"] < 1e-10, el


def test_vr_converges_on_duals_of_refined_tetrahedra():
    from polyfem.problems import Poisson

    pr = Poisson(exact="sin(2*x)*cos(y)*exp(z)")
    h, e = [], []
    for lv in (1, 2, 3):
        d = tet_dual(generate("ball_tets", lv))
        s = pr.solve(d, "vr")
        h.append(d.mean_edge_length)
        e.append(s.errors["l2"])
    rate = np.log(e[-2] / e[-1]) / np.log(h[-2] / h[-1])
    assert rate > 1.6, (h, e)  # measured 1.74


def test_surface_tags_become_boundary_tags_of_the_polyhedra(tmp_path):
    s = generate("sphere_triangles", 2)
    top = np.asarray(s.face_centroids)[:, 2] > 0
    s.cell_tags = np.where(top, 1, 2)
    s.tag_names = {"top": (2, 1), "bottom": (2, 2)}
    d = polyhedral_mesh(s, edge_length=0.5)
    assert d.tag_names == {"top": (2, 1), "bottom": (2, 2)}
    ft = d.facet_tags
    bf = d.boundary_faces
    assert set(np.unique(ft[bf])) == {1, 2} and np.all(ft[np.setdiff1d(np.arange(d.n_faces), bf)] == NO_TAG)
    f = d.faces
    zc = np.bincount(f.row_of, d.points[f.values][:, 2]) / f.lengths
    assert np.all(zc[bf][ft[bf] == 1] > -0.2) and np.all(zc[bf][ft[bf] == 2] < 0.2)
    # and a case selects them
    path = tmp_path / "ball.obj"
    polyfem.write_mesh(path, s)
    r = polyfem.run({"problem": "poisson", "element": "vr", "exact": "x + y + z",
                     "mesh": {"file": str(path), "polyhedral": {"edge_length": 0.5}},
                     "boundary": {"dirichlet": [{"tag": "top"}], "neumann": [{"tag": "bottom"}]}}, write=False)
    assert r.levels[0].errors["max"] < 1e-9


def test_the_dual_refuses_other_cells_and_open_surfaces():
    with pytest.raises(MeshError, match="tet_dual needs a mesh of tetrahedra"):
        tet_dual(generate("hexes", 0))
    with pytest.raises(MeshError, match="polyhedral: unknown method 'cvt'"):
        polyhedral_mesh(generate("sphere_triangles", 1), method="cvt")
    with pytest.raises(MeshError, match="voronoi polyhedra need a closed triangle surface"):
        voronoi_polyhedra(generate("voronoi", 1), 0.2)


def test_voronoi_polyhedra_of_a_sphere_approach_the_ball():
    """Seeds reflected across the tangent planes: the cells' boundary faces lie in tangent
    planes of the sphere (an outer polyhedron), the volume approaches 4π/3 as O(h²) or
    faster, linear solutions are reproduced by vr."""
    from polyfem.problems import Poisson

    s = generate("sphere_triangles", 4)
    err = []
    for h in (0.4, 0.25):
        m = voronoi_polyhedra(s, h, seed=2)
        assert np.all(m.cell_volumes > 0) and m.info()["nonplanar_faces"] == 0
        err.append(m.cell_volumes.sum() / (4 * np.pi / 3) - 1)
        f = m.faces
        bf = m.boundary_faces
        cent = np.stack([np.bincount(f.row_of, m.points[f.values][:, k]) for k in range(3)], 1) / f.lengths[:, None]
        assert np.all(np.linalg.norm(cent[bf], axis=1) > 0.97)  # on the sphere, within the sampling
        assert Poisson(exact="1 + x - 2*y + 3*z").solve(m, "vr").errors["max"] < 1e-8
    assert 0 < err[1] < err[0] * (0.25 / 0.4) ** 2


def test_voronoi_cells_take_the_surface_tags():
    s = generate("sphere_triangles", 3)
    s.cell_tags = np.where(np.asarray(s.face_centroids)[:, 0] > 0, 5, 6)
    m = polyhedral_mesh(s, 0.35, method="voronoi")
    bf = m.boundary_faces
    assert set(np.unique(m.facet_tags[bf])) == {5, 6}
