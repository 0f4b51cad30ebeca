import warnings

import meshio
import numpy as np
import pytest

from polyfem import Mesh, MeshError, read_mesh, write_mesh
from polyfem.mesh.generate import concave_square, hex_cube, tet_cube, triangle_sphere, voronoi_square
from polyfem.mesh.io import read_ovm


def _same_polygons(a, b):
    assert a.kind == b.kind and a.n_faces == b.n_faces
    assert np.allclose(a.points, b.points)
    assert a.faces.values.tolist() == b.faces.values.tolist()


@pytest.mark.parametrize("ext", ["obj", "off", "vtu", "vtk"])
def test_polygon_roundtrip(tmp_path, ext):
    m = voronoi_square(30, seed=4, lloyd=3)
    write_mesh(tmp_path / f"m.{ext}", m)
    _same_polygons(m, read_mesh(tmp_path / f"m.{ext}"))


def test_surface_roundtrip_with_data(tmp_path):
    m = triangle_sphere(1)
    write_mesh(tmp_path / "s.vtu", m, point_data={"u": m.points[:, 0]}, cell_data={"a": m.face_areas})
    r = meshio.read(tmp_path / "s.vtu")
    assert np.allclose(r.point_data["u"], m.points[:, 0])
    assert np.allclose(np.concatenate(r.cell_data["a"]), m.face_areas)
    _same_polygons(m, read_mesh(tmp_path / "s.vtu"))


def test_mixed_degree_order_is_kept(tmp_path):
    m = concave_square(2)
    f = [[0, 1, 2], [0, 2, 3, 4]]
    pts = np.array([[0, 0], [1, 0], [1, 1], [0.5, 1.2], [0, 1.0]])
    m = Mesh(pts, f)
    write_mesh(tmp_path / "m.vtu", m, cell_data={"id": np.arange(2)})
    back = read_mesh(tmp_path / "m.vtu")
    assert back.faces.to_list() == m.faces.to_list()


@pytest.mark.parametrize("make", [lambda: tet_cube(2), lambda: hex_cube(2)])
def test_volume_vtu_roundtrip(tmp_path, make):
    m = make()
    write_mesh(tmp_path / "v.vtu", m, point_data={"x": m.points[:, 0]})
    back = read_mesh(tmp_path / "v.vtu")
    assert back.kind == "volume" and back.n_cells == m.n_cells
    assert back.cell_volumes.sum() == pytest.approx(1.0)
    assert sorted(back.cell_types.tolist()) == sorted(m.cell_types.tolist())


def test_polyhedron_cells_written_as_vtk_polyhedron(tmp_path):
    hexes = hex_cube(1)
    loops, _ = hexes.cell_face_loops
    # a cube with one face split in two triangles: a general 7-face polyhedron
    faces = [loops[i].tolist() for i in range(6)]
    q = faces.pop(0)
    faces += [[q[0], q[1], q[2]], [q[0], q[2], q[3]]]
    m = Mesh(hexes.points, cells=[faces])
    assert m.cell_types[0] == "polyhedron"
    write_mesh(tmp_path / "p.vtu", m)
    r = meshio.read(tmp_path / "p.vtu")
    assert r.cells[0].type.startswith("polyhedron")
    back = read_mesh(tmp_path / "p.vtu")
    assert back.cells.lengths.tolist() == [7] and back.cell_volumes[0] == pytest.approx(1.0)


OVM = """OVM ASCII
Vertices
4
0 0 0
1 0 0
0 1 0
0 0 1
Edges
6
0 1
1 2
2 0
0 3
1 3
2 3
Faces
4
3 0 2 4
3 0 8 7
3 2 10 9
3 4 6 11
Polyhedra
1
4 0 3 5 7
"""


def test_ovm_reader(tmp_path):
    p = tmp_path / "t.ovm"
    p.write_text(OVM)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        m = read_ovm(p)
    assert m.kind == "volume" and m.cell_volumes[0] == pytest.approx(1 / 6)
    assert m.tets is not None


@pytest.mark.parametrize(
    "text, match",
    [
        ("hello", "not an OVM ASCII file"),
        (OVM.replace("Edges\n6", "Edges\n7"), "section 'Edges'"),
        (OVM.replace("3 0 2 4", "3 0 2 99"), "face 0 has a bad half-edge list"),
        (OVM.replace("4 0 3 5 7", "4 0 3 5 70"), "polyhedron 0 has a bad half-face list"),
        (OVM.replace("0 0 1\n", "0 0 x\n"), "bad number in section 'Vertices'"),
    ],
)
def test_broken_ovm_files_are_named(tmp_path, text, match):
    p = tmp_path / "bad.ovm"
    p.write_text(text)
    with pytest.raises(MeshError, match=match) as e:
        read_mesh(p)
    assert "bad.ovm" in str(e.value)


def test_broken_and_missing_files(tmp_path):
    with pytest.raises(MeshError, match="no such mesh file"):
        read_mesh(tmp_path / "nope.obj")
    p = tmp_path / "bad.obj"
    p.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n")
    with pytest.raises(MeshError, match="bad.obj"):
        read_mesh(p)
    q = tmp_path / "junk.vtu"
    q.write_text("<not xml")
    with pytest.raises(MeshError, match="junk.vtu"):
        read_mesh(q)
    r = tmp_path / "x.unknownext"
    r.write_text("1 2 3")
    with pytest.raises(MeshError, match="x.unknownext"):
        read_mesh(r)


def test_every_benchmark_mesh_loads(polylaplace):
    files = sorted(p for p in polylaplace.rglob("*") if p.suffix in (".obj", ".off", ".ovm"))
    assert len(files) > 100
    for f in files:
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # the files are consistently oriented
            m = read_mesh(f)
        assert m.n_vertices > 0
        if m.kind == "volume":
            assert np.all(m.cell_volumes > 0)
            if "cubes" in f.parts:
                lo, hi = m.bounding_box()
                assert m.cell_volumes.sum() == pytest.approx(np.prod(hi - lo), rel=1e-2)
        elif "grid" in f.parts:
            # a few Voronoi files have tiny gaps along the boundary (area 0.9999)
            lo, hi = m.bounding_box()
            assert m.kind == "planar" and m.face_areas.sum() == pytest.approx(np.prod(hi - lo), rel=1e-2)
        else:
            assert m.kind == "surface" and len(m.boundary_vertices) == 0


def test_polyhedra_of_mixed_vertex_counts_keep_their_cell_data(tmp_path):
    """meshio regroups VTK polyhedra by vertex count: the cell data must follow."""
    from polyfem.mesh.generate import mixed_cube

    m = mixed_cube(3)  # tetrahedra (4 vertices), polyhedra (8), pyramids (5), in that order
    vol = m.cell_volumes
    write_mesh(tmp_path / "mixed.vtu", m, cell_data={"volume": vol})
    import pyvista as pv

    r = pv.read(tmp_path / "mixed.vtu")  # meshio cannot read polyhedra beside other cells
    ids = np.asarray(r.cell_data["cell"]).astype(int)
    assert sorted(ids) == list(range(m.n_cells))
    assert np.allclose(r.cell_data["volume"], vol[ids])
    assert np.allclose(r.compute_cell_sizes()["Volume"], vol[ids])
    assert set(np.unique(r.celltypes)) == {10, 14, 42}  # native tetrahedra and pyramids beside the polyhedra
    nverts = [r.get_cell(i).n_points for i in range(r.n_cells)]
    assert np.array_equal(nverts, m.cell_vertices.lengths[ids])
    back = read_mesh(tmp_path / "mixed.vtu")
    assert np.allclose(back.cell_volumes, vol) and np.array_equal(back.cell_types, m.cell_types)


SQUARE_OBJ = """# two triangles with texture coordinates and normals
mtllib square.mtl
o square
v 0 0 0
v 1 0 0
v 1 1 0
v 0 1 0
vt 0 0
vt 1 0
vt 1 1
vt 0 1
vn 0 0 1
g top
usemtl paper
s off
f 1/1/1 2/2/1 3/3/1
f -4/-4/1 -2/-2/1 -1/-1/1
"""


def test_obj_with_texture_coordinates_normals_groups(tmp_path):
    p = tmp_path / "square.obj"
    p.write_text(SQUARE_OBJ)
    m = read_mesh(p)
    assert m.kind == "planar" and m.n_faces == 2 and m.faces.values.tolist() == [0, 1, 2, 0, 2, 3]
    assert np.allclose(m.point_data["obj:vt"], [[0, 0], [1, 0], [1, 1], [0, 1]])
    out = tmp_path / "square.vtu"
    write_mesh(out, m)
    assert np.allclose(meshio.read(out).point_data["obj:vt"][:, :2], m.point_data["obj:vt"])
    p.write_text(SQUARE_OBJ.replace("f 1/1/1 2/2/1", "f 1//1 2//1").replace("/-4/1", "//1").replace("/-2/1", "//1")
                 .replace("/-1/1", "//1").replace("3/3/1", "3//1"))
    assert read_mesh(p).n_faces == 2


def test_obj_seams_drop_the_texture_coordinates_with_a_warning(tmp_path):
    p = tmp_path / "seam.obj"
    p.write_text(SQUARE_OBJ.replace("f -4/-4/1", "f -4/-3/1"))  # vertex 1 with two texture coordinates
    with pytest.warns(UserWarning, match="seam.obj: texture coordinates dropped"):
        m = read_mesh(p)
    assert "obj:vt" not in m.point_data


def test_obj_unreferenced_vertices_are_dropped_and_numbered(tmp_path):
    p = tmp_path / "extra.obj"
    p.write_text("v 9 9 9\nv 0 0 0\nv 1 0 0\nv 8 8 8\nv 0 1 0\nf 2 3 5\n")
    with pytest.warns(UserWarning, match=r"extra.obj: dropped 2 vertices that no face uses \(first: vertex 1"):
        m = read_mesh(p)
    assert m.n_vertices == 3 and m.point_data["source_vertex"].tolist() == [1, 2, 4]
    assert np.allclose(m.points, [[0, 0], [1, 0], [0, 1]])


@pytest.mark.parametrize("text,match", [
    ("v 0 0 0\nv 1 0\nv 0 1 0\nf 1 2 3\n", r"bad.obj:2: a vertex needs 3 coordinates"),
    ("v 0 0 0\nv 1 0 x\nv 0 1 0\nf 1 2 3\n", r"bad.obj:2: a vertex coordinate is not a number"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n", r"bad.obj:4: vertex index 9 is out of range \(the file has 3"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 0\n", r"bad.obj:4: vertex index 0 is out of range"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2\n", r"bad.obj:4: a face needs at least 3 vertices, got 2"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 a\n", r"bad.obj:4: vertex index 'a' is not an integer"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/5 2/1 3/1\nvt 0 0\n", r"bad.obj:4: texture coordinate index 5 is out of range"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\ncstype bspline\nf 1 2 3\n", r"bad.obj:4: unsupported OBJ statement 'cstype'"),
    ("# nothing\n", r"bad.obj: the file has no faces \(0 vertices\)"),
    ("", r"bad.obj: the file has no faces"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 3\nf 2 4 3\nf 2 4", r"bad.obj:7: a face needs at least 3 vertices"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 3\nf 1 2 3\n", r"bad.obj:5: faces \[0, 1\] overlap.*\(lines 5, 6\)"),
    ("v 0 0 0\nv 1 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3 4\n", r"bad.obj:5: face 0 has a zero-length edge: vertices 2 and 3 of the file"),
])
def test_broken_obj_files_name_the_line(tmp_path, text, match):
    p = tmp_path / "bad.obj"
    p.write_text(text)
    with pytest.raises(MeshError, match=match):
        read_mesh(p)


def test_faces_with_coincident_vertices_are_refused():
    with pytest.raises(MeshError, match=r"face 0 has a zero-length edge: vertices 1 and 2 are at the same point"):
        Mesh(np.array([[0, 0], [1, 0], [1, 0], [1.5, 1], [0, 1.0]]), [[0, 1, 2, 3, 4]])
    with pytest.raises(MeshError, match=r"face 0 is pinched at a point: vertices 2 and 5"):
        Mesh(np.array([[0, 0], [2, 0], [1, 1], [2, 2], [0, 2], [1, 1.0]]), [[0, 1, 2, 3, 4, 5]])
    # merely close vertices (1e-6 of the face) are legal
    Mesh(np.array([[0, 0], [1, 0], [1, 1e-6], [1.5, 1], [0, 1.0]]), [[0, 1, 2, 3, 4]])


def test_non_manifold_vertices():
    """Two triangles that share only vertex 0 (a bowtie): vertex 0 has two fans."""
    m = Mesh(np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [-1, 0, 1.0]]), [[0, 1, 2], [0, 3, 4]])
    assert m.non_manifold_vertices.tolist() == [0]
    assert m.info()["non_manifold_vertices"] == 1 and m.info()["non_manifold_vertex_ids"] == [0]
    assert len(triangle_sphere(2).non_manifold_vertices) == 0
    assert len(voronoi_square(4).non_manifold_vertices) == 0


def test_real_models_read(models):
    """The shared models: Spot's OBJ files (faces `f a/b`, texture seams), the scanned
    bunny's unused vertices, the cow's pinched vertex."""
    for name, n_faces in (("spot_triangulated", 5856), ("spot_quadrangulated", 2928), ("spot_control_mesh", 180)):
        with pytest.warns(UserWarning, match="texture coordinates dropped"):
            m = read_mesh(models / f"{name}.obj")
        assert m.n_vertices == {"spot_control_mesh": 188}.get(name, 2930) and m.n_faces == n_faces
        assert len(m.non_manifold_vertices) == 0
    with pytest.warns(UserWarning, match="dropped 1113 vertices"):
        bunny = read_mesh(models / "stanford-bunny.obj")
    assert bunny.n_vertices == 34834 and len(bunny.point_data["source_vertex"]) == 34834
    assert len(bunny.boundary_edges) == 223
    with pytest.warns(UserWarning, match="1 non-manifold vertex"):
        cow = read_mesh(models / "cow.obj")
    assert cow.non_manifold_vertices.tolist() == [253]
    assert cow.info()["euler_characteristic"] == 1


def test_vtu_groups_polygons_by_degree_and_keeps_the_order(tmp_path):
    m = voronoi_square(200, seed=2)
    write_mesh(tmp_path / "v.vtu", m, cell_data={"id": np.arange(m.n_faces)})
    r = meshio.read(tmp_path / "v.vtu")
    degrees = np.unique(m.faces.lengths)
    assert len(r.cells) == len(degrees)  # one block per degree
    assert [b.data.shape[1] for b in r.cells] == degrees.tolist()
    assert np.array_equal(np.concatenate(r.cell_data["id"]), np.concatenate(r.cell_data["cell"]))
    _same_polygons(m, read_mesh(tmp_path / "v.vtu"))


def test_vtu_writes_native_cells_of_mixed_meshes(tmp_path):
    """Tetrahedra, pyramids and hexahedra in one mesh: VTK's own cell types, positively
    oriented (VTK's volumes equal polyfem's), the cell order restored on reading."""
    from polyfem.mesh.generate import generate

    g = generate("mixed", 1)  # its tetrahedra, pyramids and hexahedra (without its general polyhedra)
    loops, _ = g.cell_face_loops
    keep = np.flatnonzero(g.cell_types != "polyhedron")
    m = Mesh(g.points, cells=[[loops[j].tolist() for j in range(g.cells.offsets[c], g.cells.offsets[c + 1])]
                              for c in keep])
    write_mesh(tmp_path / "mixed.vtu", m, cell_data={"volume": m.cell_volumes})
    r = meshio.read(tmp_path / "mixed.vtu")
    assert sorted(b.type for b in r.cells) == ["hexahedron", "pyramid", "tetra"]
    ids = np.concatenate(r.cell_data["cell"]).astype(int)
    pv = pytest.importorskip("pyvista")
    vtk_volume = pv.from_meshio(r).compute_cell_sizes()["Volume"]
    assert np.allclose(vtk_volume, m.cell_volumes[ids])
    back = read_mesh(tmp_path / "mixed.vtu")
    assert np.allclose(back.cell_volumes, m.cell_volumes) and list(back.cell_types) == list(m.cell_types)
    for fam in ("prisms", "pyramids", "ball_hexes"):
        g = generate(fam, 1)
        write_mesh(tmp_path / f"{fam}.vtu", g)
        assert np.allclose(pv.read(tmp_path / f"{fam}.vtu").compute_cell_sizes()["Volume"], g.cell_volumes), fam


def test_obj_fast_and_careful_readers_agree(tmp_path):
    """A plain file takes the array parser, one with a relative index the line-by-line one:
    the same mesh and texture coordinates either way."""
    plain = SQUARE_OBJ.replace("f -4/-4/1 -2/-2/1 -1/-1/1", "f 1/1/1 3/3/1 4/4/1")
    (tmp_path / "a.obj").write_text(plain)
    (tmp_path / "b.obj").write_text(SQUARE_OBJ)
    a, b = read_mesh(tmp_path / "a.obj"), read_mesh(tmp_path / "b.obj")
    _same_polygons(a, b)
    assert np.allclose(a.point_data["obj:vt"], b.point_data["obj:vt"])
    m = voronoi_square(50, seed=3)
    write_mesh(tmp_path / "v.obj", m)
    _same_polygons(m, read_mesh(tmp_path / "v.obj"))


def test_a_pvtu_that_polyfem_did_not_write_is_refused_in_one_line(tmp_path):
    write_mesh(tmp_path / "a_rank0.vtu", hex_cube(2))
    index = tmp_path / "a.pvtu"
    index.write_text('<?xml version="1.0"?><VTKFile type="PUnstructuredGrid"><PUnstructuredGrid GhostLevel="1">'
                     '<Piece Source="a_rank0.vtu"/><Piece Source="a_rank1.vtu"/></PUnstructuredGrid></VTKFile>')
    with pytest.raises(MeshError, match=r"a_rank1.vtu: piece file missing \(named by .*a.pvtu\)"):
        read_mesh(index)
    index.write_text('<?xml version="1.0"?><VTKFile type="PUnstructuredGrid"><PUnstructuredGrid>'
                     '<Piece Source="gone.vtu"/></PUnstructuredGrid></VTKFile>')
    with pytest.raises(MeshError, match="gone.vtu: piece file missing"):
        read_mesh(index)
    index.write_text("<VTKFile><Unstructured")
    with pytest.raises(MeshError, match="a.pvtu: not a valid .pvtu file"):
        read_mesh(index)


def test_a_vtu_polyhedron_with_too_few_faces_is_named(tmp_path):
    """VTU polyhedra go straight into face-loop arrays; a cell of 3 faces is refused by index."""
    pts = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]])
    tet = [np.array(f) for f in ([0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2])]
    good = meshio.Mesh(pts, [("polyhedron4", [tet, tet[:3]])])
    good.write(tmp_path / "p.vtu")
    with pytest.raises(MeshError, match="p.vtu: cell 1 has 3 faces; a closed polyhedron needs at least 4"):
        read_mesh(tmp_path / "p.vtu")
    meshio.Mesh(pts, [("polyhedron4", [tet])]).write(tmp_path / "q.vtu")
    m = read_mesh(tmp_path / "q.vtu")
    assert m.n_cells == 1 and np.isclose(m.cell_volumes[0], 1 / 6)


def test_unknown_vtk_cell_types_are_named_not_dropped(tmp_path):
    """meshio skips the cells it does not know with a printed note: the mesh would be another
    mesh without a word. polyfem names the type and the count."""
    import pyvista as pv

    pts = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1.0], [1, 1, 1]])
    meshio.Mesh(pts, [("tetra", np.array([[0, 1, 2, 3], [1, 2, 3, 4]]))]).write(tmp_path / "a.vtu", binary=False)
    text = (tmp_path / "a.vtu").read_text()
    i = text.index('Name="types"')
    j = text.index("</DataArray>", i)
    (tmp_path / "b.vtu").write_text(text[:i] + text[i:j].replace("10\n10", "10\n99") + text[j:])
    with pytest.raises(MeshError, match=r"b.vtu: cells of VTK type 99 \(1 cell\) that meshio cannot read"):
        read_mesh(tmp_path / "b.vtu")
    grid = pv.ImageData(dimensions=(3, 3, 3)).cast_to_unstructured_grid()  # voxels: VTK reads them as hexahedra
    grid.save(tmp_path / "v.vtu")
    v = read_mesh(tmp_path / "v.vtu")
    assert v.n_cells == 8 and np.allclose(v.cell_volumes, 1.0) and set(v.cell_types) == {"hexahedron"}
    strip = pv.UnstructuredGrid(np.array([4, 0, 1, 2, 3]), np.array([6], np.uint8), pts[:4].astype(float))
    strip.save(tmp_path / "s.vtu")
    with pytest.raises(MeshError, match=r"s.vtu: cells of VTK type 6 \(VTK_TRIANGLE_STRIP\) \(1 cell\)"):
        read_mesh(tmp_path / "s.vtu")
    assert read_mesh(tmp_path / "a.vtu").n_cells == 2  # the wrapper is gone after the read


def test_a_truncated_vtu_says_where_it_breaks_off(tmp_path):
    write_mesh(tmp_path / "full.vtu", tet_cube(2))
    data = (tmp_path / "full.vtu").read_bytes()
    (tmp_path / "cut.vtu").write_bytes(data[: len(data) // 2])
    with pytest.raises(MeshError, match=r"cut.vtu: not a valid mesh file \(the XML is cut off or malformed: .*line \d+"):
        read_mesh(tmp_path / "cut.vtu")


def test_vtu_written_in_blocks_is_the_file_written_whole(tmp_path, monkeypatch):
    """The writer encodes its arrays piece by piece (connectivity and face streams a block
    of cells at a time, base64 a block of bytes at a time): every blocking gives the bytes
    of one whole-array encoding, and each DataArray decodes to its array."""
    import base64
    import re

    from polyfem.mesh import vtk_files
    from polyfem.mesh.generate import generate, voronoi_cube

    for name, m in (("vor", voronoi_cube(200, seed=4, lloyd=1)), ("mixed", generate("mixed", 1)),
                    ("tri", voronoi_square(40, seed=1))):
        u = np.random.default_rng(1).random((m.n_vertices, 3))
        files = []
        for b64, cells in ((3 << 20, 1 << 12), (3, 1), (6, 7), (9, 1000)):
            monkeypatch.setattr(vtk_files, "B64_BLOCK", b64)
            monkeypatch.setattr(vtk_files, "CELL_BLOCK", cells)
            path = tmp_path / f"{name}_{b64}_{cells}.vtu"
            write_mesh(path, m, point_data={"u": u})
            files.append(path.read_bytes())
        assert all(f == files[0] for f in files[1:]), name
        text = files[0].decode("ascii")
        arrays = dict(re.findall(r'Name="(\w+)"[^>]*format="binary">([^<]*)</DataArray>', text))
        raw = base64.b64decode(arrays["Points"])
        pts = np.column_stack([m.points, np.zeros(m.n_vertices)]) if m.dim == 2 else m.points
        assert int(np.frombuffer(raw[:8], np.uint64)[0]) == pts.nbytes
        assert np.array_equal(np.frombuffer(raw[8:], "<f8").reshape(-1, 3), pts)
        assert np.array_equal(np.frombuffer(base64.b64decode(arrays["u"])[8:], "<f8").reshape(-1, 3), u)
        if m.kind == "volume":  # the polyhedra's face streams, in the file's cell order
            order = vtk_files.file_order(m)
            poly = order[m.cell_types[order] == "polyhedron"]
            faces = np.frombuffer(base64.b64decode(arrays["faces"])[8:], "<i8")
            assert np.array_equal(faces, vtk_files.face_stream(m, poly)) and len(poly)
        back = read_mesh(tmp_path / f"{name}_3_1.vtu")
        assert back.n_cells == m.n_cells and np.allclose(back.points[:, : m.dim], m.points)
