"""The 3D Voronoi diagram built from Delaunay tetrahedra (polyfem.mesh.generate.voronoi3d)
against scipy's Qhull Voronoi, and its slabs on threads against one tetrahedralization."""

import numpy as np
import pytest
from scipy.spatial import Voronoi

from polyfem.errors import MeshError
from polyfem.mesh.generate import truncated_octahedra_cube, voronoi_cube
from polyfem.mesh.generate import voronoi3d
from polyfem.mesh.generate.cube import mirror_images
from polyfem.mesh.mesh import Mesh
from polyfem.mesh.ragged import Ragged


def _rows(a):
    return {tuple(r) for r in np.round(a, 9).tolist()}


def test_a_single_cell_is_the_bisector_box():
    """One seed in the middle of its 6 mirror images: the cell is the cube [0, 1]³ around
    it (8 vertices, 6 square faces), a hand-checkable case."""
    seed = np.array([[0.5, 0.5, 0.5]])
    images = np.array([[-0.5, 0.5, 0.5], [1.5, 0.5, 0.5], [0.5, -0.5, 0.5], [0.5, 1.5, 0.5], [0.5, 0.5, -0.5],
                       [0.5, 0.5, 1.5]])
    far = 10 * np.array([[1, 1, 1], [-1, 1, 1], [1, -1, 1], [1, 1, -1], [-1, -1, 1], [-1, 1, -1], [1, -1, -1],
                         [-1, -1, -1]], dtype=float)
    d = voronoi3d.voronoi_diagram(np.concatenate([seed, images, far]), 1)
    m = voronoi3d.voronoi_cells(d)
    assert m.n_cells == 1 and m.n_vertices == 8
    assert _rows(m.points) == _rows(np.array(np.meshgrid([0, 1], [0, 1], [0, 1])).reshape(3, -1).T)
    assert np.isclose(m.cell_volumes.sum(), 1.0)
    loops, _ = m.cell_face_loops
    assert sorted(loops.lengths.tolist()) == [4] * 6


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_diagram_has_qhulls_vertices_and_ridges(seed):
    p = np.random.default_rng(seed).random((400, 3))
    allp = mirror_images(p)
    d = voronoi3d.voronoi_diagram(allp, len(p))
    vor = Voronoi(allp)
    own = np.sort(np.asarray(vor.ridge_points), axis=1)

    def faces(pairs, loops, verts):
        # a ridge whose vertices coincide (cospherical images: a diagonal of Qhull's
        # triangulation, or a merged facet) has no area: only ridges of 3+ distinct vertices
        return {tuple(pr) for pr, r in zip(pairs.tolist(), loops) if len(_rows(verts[list(r)])) >= 3}

    seeds = (own < len(p)).any(axis=1)
    want = faces(own[seeds], [vor.ridge_vertices[i] for i in np.flatnonzero(seeds)], vor.vertices)
    assert faces(d.pairs, d.ridges, d.vertices) == want
    # every seed's cell has Qhull's vertices
    for i in (0, 17, 399):
        assert _rows(d.vertices[d.regions[i]]) == _rows(vor.vertices[vor.regions[vor.point_region[i]]])


def test_the_meshes_are_qhulls_cells():
    """voronoi_cube built through the Delaunay tetrahedra has the cells of scipy's Voronoi
    (the same vertices, every cell's volume)."""
    m = voronoi_cube(300, seed=3, lloyd=0)
    rng = np.random.default_rng(3)
    p = rng.random((300, 3)) * 0.96 + 0.02
    p = p[voronoi3d.morton_order(p, 0.0, 1.0)]
    vor = Voronoi(mirror_images(p))
    v = np.clip(vor.vertices, 0, 1)
    assert _rows(m.points) == _rows(np.concatenate([v[vor.regions[vor.point_region[i]]] for i in range(300)]))
    assert np.isclose(m.cell_volumes.sum(), 1.0, atol=1e-12)


def test_slabs_on_threads_give_the_same_cells(monkeypatch):
    a = voronoi_cube(3000, seed=5, lloyd=1)
    monkeypatch.setattr(voronoi3d, "SLAB_MIN", 500)
    monkeypatch.setattr(voronoi3d, "SLAB_POINTS", 1200)
    calls = []
    slab = voronoi3d._slab_tets
    monkeypatch.setattr(voronoi3d, "_slab_tets", lambda *a: calls.append(a[2]) or slab(*a))
    b = voronoi_cube(3000, seed=5, lloyd=1)
    assert calls and min(calls) >= 2
    assert _rows(a.points) == _rows(b.points)
    assert np.allclose(np.sort(a.cell_volumes), np.sort(b.cell_volumes), rtol=1e-12, atol=0)


def test_a_lattice_merges_its_cospherical_vertices():
    """A body-centred cubic lattice: Qhull's triangulated output has flat tetrahedra and
    many tetrahedra per Voronoi vertex; the truncated octahedra still come out whole."""
    m = truncated_octahedra_cube(3)
    assert m.n_cells == 27 + 64 and np.isclose(m.cell_volumes.sum(), 1.0)
    loops, owner = m.cell_face_loops
    # cell 13 is the seed at the cube's centre (the 3³ cell centres come first)
    assert sorted(loops.lengths[owner == 13].tolist()) == [4] * 6 + [6] * 8  # a truncated octahedron
    assert np.isclose(m.cell_volumes[13], 1 / 54)


def test_an_unbounded_cell_is_an_error():
    p = np.random.default_rng(0).random((50, 3))
    with pytest.raises(MeshError, match="reaches infinity"):
        voronoi3d.voronoi_diagram(p, 50)


def _from_loops(monkeypatch, make, *args):
    """The mesh the generator gave before it built meshes from the distinct faces: every
    cell's face loops through the full validation."""
    with monkeypatch.context() as m:
        m.setattr(Mesh, "from_oriented_faces", classmethod(lambda cls, *a, **k: None))
        return make(*args)


@pytest.mark.parametrize("make, args", [(voronoi_cube, (40, 0, 0)), (voronoi_cube, (1500, 2, 2)),
                                        (truncated_octahedra_cube, (3,))])
def test_the_mesh_of_the_distinct_faces_is_the_validated_mesh(monkeypatch, make, args):
    """Mesh.from_oriented_faces numbers, orients and stores the faces as the full
    validation of the cells' loops does: the same arrays, the same volumes."""
    new, old = make(*args), _from_loops(monkeypatch, make, *args)
    assert np.array_equal(new.points, old.points)
    for a, b in ((new.faces, old.faces), (new.cells, old.cells)):
        assert np.array_equal(a.values, b.values) and np.array_equal(a.offsets, b.offsets)
    assert np.array_equal(new.cell_face_signs, old.cell_face_signs)
    assert np.allclose(new.cell_volumes, old.cell_volumes, rtol=1e-13, atol=0)
    assert np.isclose(new.cell_volumes.sum(), 1.0)


def _cube_faces():
    """The unit cube as 6 distinct faces, oriented out of it."""
    pts = np.array([[x, y, z] for z in (0, 1) for y in (0, 1) for x in (0, 1)], dtype=float)
    loops = [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]]
    return pts, Ragged.from_rows(loops)


def test_the_oriented_faces_are_checked():
    pts, faces = _cube_faces()
    one = Ragged(np.arange(6), np.array([0, 6]))
    good = Mesh.from_oriented_faces(pts, faces, one, np.ones(6))
    assert good is not None and np.isclose(good.cell_volumes[0], 1.0)
    ref = Mesh(pts, cells=np.array([[0, 1, 3, 2, 4, 5, 7, 6]]))
    assert np.isclose(ref.cell_volumes[0], good.cell_volumes[0])
    flipped = np.ones(6)
    flipped[2] = -1  # one face pointing in: not consistently oriented
    assert Mesh.from_oriented_faces(pts, faces, one, flipped) is None
    assert Mesh.from_oriented_faces(pts, faces, one, -np.ones(6)) is None  # inverted: negative volume
    open_cell = Ragged(np.arange(5), np.array([0, 5]))
    assert Mesh.from_oriented_faces(pts, faces, open_cell, np.ones(5)) is None
    thrice = Ragged(np.r_[np.arange(6), 0, 0], np.array([0, 6, 7, 8]))
    assert Mesh.from_oriented_faces(pts, faces, thrice, np.ones(8)) is None
    repeated = Ragged.from_rows([[0, 2, 3, 2], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]])
    assert Mesh.from_oriented_faces(pts, repeated, one, np.ones(6)) is None
    squashed = pts.copy()
    squashed[1] = squashed[0]  # a zero-length edge
    assert Mesh.from_oriented_faces(squashed, faces, one, np.ones(6)) is None


def test_a_diagram_that_fails_the_face_checks_goes_through_the_full_validation(monkeypatch):
    """One ridge oriented the wrong way: the distinct-face checks refuse it, and the cells'
    loops go through the full validation, which repairs the orientation and says so."""
    oriented = voronoi3d._oriented

    def one_flipped(*args):
        loops = oriented(*args)
        flip = np.zeros(len(loops), dtype=bool)
        flip[0] = True
        return loops.reversed_rows(flip)

    monkeypatch.setattr(voronoi3d, "_oriented", one_flipped)
    with pytest.warns(UserWarning, match="re-oriented faces of"):
        mesh = voronoi_cube(60, seed=3, lloyd=1)
    assert mesh.n_cells == 60 and np.isclose(mesh.cell_volumes.sum(), 1.0)
