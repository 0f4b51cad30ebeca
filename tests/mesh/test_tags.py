"""Cell and boundary tags read from Gmsh, VTU, OBJ and OVM files (polyfem.mesh.tags), written
back, and the one-line errors of files whose tags are wrong."""

import numpy as np
import pytest
import pyvista as pv
from gmsh_models import bracket, plate_with_hole

import polyfem
from polyfem.errors import MeshError
from polyfem.mesh.generate.families import generate
from polyfem.mesh.tags import NO_TAG, tag_table


@pytest.mark.parametrize("version, binary", [(4.1, False), (4.1, True), (2.2, False), (2.2, True)])
def test_gmsh_physical_groups_are_cell_and_boundary_tags_with_names(tmp_path, version, binary):
    plate_with_hole(tmp_path / "p.msh", h=0.15, version=version, binary=binary)
    m = polyfem.read_mesh(tmp_path / "p.msh")
    assert m.tag_names == {"clamp": (1, 11), "load": (1, 12), "steel": (2, 1), "rubber": (2, 2)}
    rows = {(kind, tid, name): count for kind, tid, name, count in tag_table(m)}
    assert set(rows) == {("cell", 1, "steel"), ("cell", 2, "rubber"), ("boundary", 11, "clamp"),
                         ("boundary", 12, "load")}
    c = m.face_centroids
    assert np.all((c[m.cell_tags == 1, 0] < 1) & np.all(c[m.cell_tags == 2, 0] > 1))
    area = m.face_areas
    assert area[m.cell_tags == 1].sum() == pytest.approx(1 - np.pi * 0.04, rel=0.02)  # the hole, polygonal
    e = m.edges
    clamp = m.facet_tags == 11
    assert np.allclose(m.points[e[clamp]][..., 0], 0.0) and np.allclose(m.points[e[m.facet_tags == 12]][..., 0], 2.0)
    assert np.all(m.edge_face_counts[clamp] == 1)
    info = m.info()
    assert info["cell_tag.steel (1)"] == rows[("cell", 1, "steel")] and "boundary_tag.load (12)" in info


def test_a_gmsh_volume_model_tags_faces_and_cells(tmp_path):
    bracket(tmp_path / "b.msh")
    m = polyfem.read_mesh(tmp_path / "b.msh")
    assert set(m.cell_types) == {"tetra"}
    assert m.cell_volumes[m.cell_tags == 1].sum() == pytest.approx(1.0)
    assert m.cell_volumes[m.cell_tags == 2].sum() == pytest.approx(0.5)
    f = m.faces
    clamp = np.flatnonzero(m.facet_tags == 11)
    xs = m.points[f.values[np.isin(f.row_of, clamp)], 0]
    assert len(clamp) and np.allclose(xs, 0.0)
    assert set(clamp) <= set(m.boundary_faces.tolist())


@pytest.mark.parametrize("dim", [0, 1])
def test_a_physical_group_of_the_wrong_dimension_is_named(tmp_path, dim):
    bracket(tmp_path / "b.msh", point_group=dim == 0, line_group=dim == 1)
    with pytest.raises(MeshError, match=rf"b.msh: physical group tip \(id 2{1 + dim}\) has dimension {dim}; a 3D mesh "
                                        r"takes tags on its cells \(dimension 3\) and boundary faces \(2\)"):
        polyfem.read_mesh(tmp_path / "b.msh")


def test_a_gmsh_file_with_boundary_groups_only_says_why_it_has_no_cells(tmp_path):
    gmsh = pytest.importorskip("gmsh")
    gmsh.initialize(readConfigFiles=False)
    try:
        gmsh.option.setNumber("General.Verbosity", 0)
        gmsh.model.occ.addRectangle(0, 0, 0, 1, 1)
        gmsh.model.occ.synchronize()
        gmsh.model.addPhysicalGroup(1, [1], 5, name="bottom")  # no physical surface: Gmsh saves only lines
        gmsh.model.mesh.generate(2)
        gmsh.write(str(tmp_path / "lines.msh"))
    finally:
        gmsh.finalize()
    with pytest.raises(MeshError, match=r"lines.msh: the file has no polygons or volume cells \(Gmsh saves only the "
                                        r"elements of physical groups"):
        polyfem.read_mesh(tmp_path / "lines.msh")


def _with_cells(grid, triangles, name, cell_values, triangle_values):
    """``grid`` (tetrahedra) with ``triangles`` on the same points, an integer array ``name``."""
    cells = np.concatenate([np.asarray(grid.cells), np.column_stack([np.full(len(triangles), 3), triangles]).ravel()])
    types = np.concatenate([np.asarray(grid.celltypes), np.full(len(triangles), 5, np.uint8)])
    out = pv.UnstructuredGrid(cells, types, np.asarray(grid.points))
    out.cell_data[name] = np.concatenate([cell_values, triangle_values]).astype(np.int32)
    return out


def test_integer_cell_data_of_a_vtu_are_tags_and_boundary_cells_tag_faces(tmp_path):
    """A VTU as other codes write it: tetrahedra with a MaterialIds array, and boundary
    triangles in the same file carrying the boundary's tags."""
    m = generate("tets", 1)
    grid = polyfem.mesh.vtk_files.to_pyvista(m)
    region = (m.cell_volumes * 0 + (np.arange(m.n_cells) % 2)).astype(np.int32) + 3
    grid.cell_data["MaterialIds"] = region
    bf = m.boundary_faces
    tri = m.faces.values.reshape(-1, 3)[bf]
    x0 = np.isclose(m.points[tri][:, :, 0], 0).all(axis=1)
    both = _with_cells(grid, tri, "MaterialIds", region, np.where(x0, 7, 8))
    both.save(tmp_path / "t.vtu")
    back = polyfem.read_mesh(tmp_path / "t.vtu")
    assert back.n_cells == m.n_cells
    assert sorted(np.unique(back.cell_tags)) == [3, 4]
    assert np.count_nonzero(back.facet_tags == 7) == x0.sum() and np.count_nonzero(back.facet_tags == 8) == (~x0).sum()
    # written back: the cell tags as the VTU's "tag" array, read again as tags
    polyfem.write_mesh(tmp_path / "w.vtu", back, cell_data={"tag": back.cell_tags})
    assert np.array_equal(polyfem.read_mesh(tmp_path / "w.vtu").cell_tags, back.cell_tags)


def test_tags_of_the_wrong_type_are_refused_naming_the_array(tmp_path):
    m = generate("triangles", 0)
    polyfem.write_mesh(tmp_path / "f.vtu", m, cell_data={"region": np.linspace(0, 1, m.n_cells)})
    with pytest.raises(MeshError, match=r"f.vtu: cell data 'region' holds non-integer values \(cell 1: "):
        polyfem.read_mesh(tmp_path / "f.vtu")
    polyfem.write_mesh(tmp_path / "n.vtu", m, cell_data={"tag": -2 * np.ones(m.n_cells, dtype=int)})
    with pytest.raises(MeshError, match=r"n.vtu: cell data 'tag' has the negative tag -2 \(cell 0\)"):
        polyfem.read_mesh(tmp_path / "n.vtu")
    polyfem.write_mesh(tmp_path / "w.vtu", m, cell_data={"tag": np.arange(m.n_cells) * 2.0})  # whole numbers
    assert polyfem.read_mesh(tmp_path / "w.vtu").cell_tags.dtype == np.int64


def test_a_boundary_element_that_is_no_face_of_the_mesh_is_named(tmp_path):
    m = generate("tets", 0)
    grid = polyfem.mesh.vtk_files.to_pyvista(m)
    grid.cell_data["tag"] = np.ones(m.n_cells, dtype=np.int32)
    _with_cells(grid, np.array([[0, 1, 2]]), "tag", np.ones(m.n_cells), [9]).save(tmp_path / "s.vtu")  # no face
    with pytest.raises(MeshError, match=r"s.vtu: cell data 'tag' element 0 \(vertices \[0, 1, 2\]\) is no face of the mesh"):
        polyfem.read_mesh(tmp_path / "s.vtu")


OBJ = """v 0 0 0
v 1 0 0
v 1 1 0
v 0 1 0
v 2 0 0
v 2 1 0
g left
f 1 2 3
f 1 3 4
g right
usemtl rubber
f 2 5 6 3
"""


def test_obj_groups_are_named_cell_tags_and_write_back(tmp_path):
    (tmp_path / "g.obj").write_text(OBJ)
    m = polyfem.read_mesh(tmp_path / "g.obj")
    assert m.cell_tags.tolist() == [1, 1, 2]
    assert m.tag_names == {"left": (2, 1), "right": (2, 2)}
    polyfem.write_mesh(tmp_path / "w.obj", m)
    back = polyfem.read_mesh(tmp_path / "w.obj")
    assert back.cell_tags.tolist() == [1, 1, 2] and back.tag_names == m.tag_names
    (tmp_path / "u.obj").write_text(OBJ.replace("g left\n", "usemtl steel\n").replace("g right\n", ""))
    assert polyfem.read_mesh(tmp_path / "u.obj").tag_names == {"steel": (2, 1), "rubber": (2, 2)}  # materials


def test_ovm_cell_and_face_properties_are_tags_and_write_back(tmp_path):
    m = generate("voronoi_cube", 0)
    m.cell_tags = (np.arange(m.n_cells) % 3).astype(np.int64)
    ft = np.full(m.n_faces, NO_TAG)
    ft[m.boundary_faces[:5]] = 4
    m.facet_tags = ft
    polyfem.write_mesh(tmp_path / "t.ovm", m)
    text = (tmp_path / "t.ovm").read_text()
    assert 'CProp int "tag"' in text and 'FProp int "tag"' in text
    back = polyfem.read_mesh(tmp_path / "t.ovm")
    assert np.array_equal(back.cell_tags, m.cell_tags)
    assert np.count_nonzero(back.facet_tags == 4) == 5
    (tmp_path / "bad.ovm").write_text(text.replace('CProp int "tag"', 'CProp double "tag"', 1)
                                      .replace("\n1\n", "\n1.5\n", 1))
    with pytest.raises(MeshError, match=r"bad.ovm: .*'tag'.*non-integer"):
        polyfem.read_mesh(tmp_path / "bad.ovm")


def test_tags_survive_a_part_of_the_mesh():
    m = generate("voronoi", 1)
    m.cell_tags = np.arange(m.n_cells) % 2
    e = m.edges
    m.facet_tags = np.where(m.edge_face_counts == 1, (e[:, 0] % 3), NO_TAG)
    cells = np.arange(0, m.n_cells, 2)
    sub, used = polyfem.Mesh.of_cells(m, cells)
    assert np.array_equal(sub.cell_tags, m.cell_tags[cells])
    se = sub.edges
    assert np.array_equal(sub.facet_tags, m.facet_tags[m.edge_index(used[se[:, 0]], used[se[:, 1]])])


@pytest.mark.parametrize("ext", ["msh", "vtu", "vtk", "xdmf", "ovm"])
def test_tags_of_a_gmsh_model_survive_every_format_that_holds_them(tmp_path, ext):
    bracket(tmp_path / "b.msh")
    m = polyfem.read_mesh(tmp_path / "b.msh")
    polyfem.write_mesh(tmp_path / f"w.{ext}", m)
    back = polyfem.read_mesh(tmp_path / f"w.{ext}")
    assert np.array_equal(back.cell_tags, m.cell_tags)
    if ext in ("msh", "ovm"):  # boundary tags as Gmsh elements / OVM face properties
        assert np.array_equal(back.facet_tags, m.facet_tags)
    if ext == "msh":
        assert back.tag_names == m.tag_names
