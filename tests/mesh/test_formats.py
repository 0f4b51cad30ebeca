"""Every format read_mesh reads, written by polyfem, by VTK (pyvista) and by meshio, and read
back: points, cells, orientation and cell data (polyfem.mesh.io, polyfem.mesh.vtk_files)."""

import warnings

import meshio
import numpy as np
import pytest
import pyvista as pv

import polyfem
from polyfem.errors import MeshError
from polyfem.mesh.generate.families import generate

KINDS = {"polygons": "voronoi", "triangles": "sphere_triangles", "surface_polygons": "sphere_hexagons",
         "tets": "tets", "hexes": "hexes", "prisms": "prisms", "mixed": "mixed", "polyhedra": "voronoi_cube"}
#: format -> the kinds it holds; the others must be refused in one line naming the file
HOLDS = {
    "vtu": set(KINDS), "vtk": set(KINDS), "vtm": set(KINDS), "xdmf": set(KINDS),
    "ovm": {"tets", "hexes", "prisms", "mixed", "polyhedra"},
    "off": {"polygons", "triangles", "surface_polygons"}, "obj": {"polygons", "triangles", "surface_polygons"},
    "ply": {"polygons", "triangles", "surface_polygons"}, "stl": {"triangles"},
    "msh": {"triangles", "tets", "hexes", "prisms"}, "mesh": {"triangles", "tets", "hexes"},
    "inp": {"triangles", "tets", "hexes", "prisms"},
}
#: formats that keep cell data (so the cell order comes back through polyfem's ``cell`` array)
CELL_DATA = {"vtu", "vtk", "vtm", "xdmf"}


@pytest.fixture(scope="module")
def meshes():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return {k: generate(f, 0) for k, f in KINDS.items()}


def _signature(mesh):
    """Per cell: its centroid and its measure (volume, or area and normal), order-free."""
    if mesh.kind == "volume":
        cv = mesh.cell_vertices
        c = np.stack([np.bincount(cv.row_of, mesh.points[cv.values][:, d]) for d in range(3)], 1) / cv.lengths[:, None]
        return np.column_stack([c, mesh.cell_volumes])
    f = mesh.faces
    p = mesh.points if mesh.dim == 3 else np.column_stack([mesh.points, np.zeros(mesh.n_vertices)])
    c = np.stack([np.bincount(f.row_of, p[f.values][:, d]) for d in range(3)], 1) / f.lengths[:, None]
    a = p[f.values]
    b = p[f.values[f.next_index]]
    normal = np.stack([np.bincount(f.row_of, np.cross(a, b)[:, d]) for d in range(3)], 1) / 2  # area vector
    return np.column_stack([c, normal])


def _same_cells(a, b, ordered):
    sa, sb = _signature(a), _signature(b)
    if not ordered:
        sa, sb = sa[np.lexsort(sa[:, :3].T)], sb[np.lexsort(sb[:, :3].T)]
    return np.allclose(sa, sb, atol=1e-9)


@pytest.mark.parametrize("fmt", sorted(HOLDS))
@pytest.mark.parametrize("kind", sorted(KINDS))
def test_every_format_writes_every_kind_it_holds_and_reads_it_back(tmp_path, meshes, fmt, kind):
    m = meshes[kind]
    path = tmp_path / f"m.{fmt}"
    data = {"index": np.arange(m.n_cells) * 7, "value": np.linspace(0, 1, m.n_cells)}
    if kind not in HOLDS[fmt]:
        with pytest.raises(MeshError, match=rf"m\.{fmt}: .*(has no|holds)"):
            polyfem.write_mesh(path, m, cell_data=data if fmt in CELL_DATA else None)
        return
    polyfem.write_mesh(path, m, cell_data=data if fmt in CELL_DATA else None)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        back = polyfem.read_mesh(path)
    assert back.kind == m.kind and back.n_cells == m.n_cells and back.n_vertices == m.n_vertices
    # STL repeats every vertex and meshio sorts them when it merges; the other formats keep them
    if fmt != "stl":
        assert np.allclose(back.points, m.points)
    # the cell order comes back where the format keeps cell data, or where the writer keeps it
    ordered = fmt in CELL_DATA or fmt in ("ovm", "off", "obj") or kind in ("tets", "hexes", "prisms", "triangles")
    assert _same_cells(m, back, ordered)  # same cells, same orientation (signed area vectors, positive volumes)
    if m.kind == "volume":
        assert np.array_equal(back.cell_types, m.cell_types) or not ordered


@pytest.mark.parametrize("kind", ["mixed", "polyhedra", "polygons"])
def test_vtu_cell_data_follow_their_cells_and_types_are_native(tmp_path, meshes, kind):
    m = meshes[kind]
    vals = np.arange(m.n_cells) * 3 + 1
    polyfem.write_mesh(tmp_path / "a.vtu", m, cell_data={"v": vals, "t": np.stack([vals] * 6, 1)},
                       component_names={"t": ["XX", "YY", "ZZ", "XY", "YZ", "XZ"]})
    g = pv.read(tmp_path / "a.vtu")
    order = np.asarray(g.cell_data["cell"]) if "cell" in g.cell_data else np.arange(m.n_cells)
    assert np.array_equal(g.cell_data["v"], vals[order])
    if m.kind == "volume":
        assert np.allclose(g.compute_cell_sizes()["Volume"], m.cell_volumes[order])
        native = {"tetra": 10, "pyramid": 14, "wedge": 13, "hexahedron": 12, "polyhedron": 42}
        assert np.array_equal(g.celltypes, [native[t] for t in m.cell_types[order]])
    arr = g.GetCellData().GetArray("t")
    assert [arr.GetComponentName(i) for i in range(6)] == ["XX", "YY", "ZZ", "XY", "YZ", "XZ"]


# ------------------------------------------------------------------ files other programs write
def _pyvista_polyhedra(m):
    """A pyvista grid of polyfem's mesh built the way a pyvista user builds one (legacy cell array)."""
    return polyfem.mesh.vtk_files.to_pyvista(m)


@pytest.mark.parametrize("mode", ["binary", "ascii", "appended", "raw", "zlib", "lz4", "lzma", "none"])
@pytest.mark.parametrize("kind", ["polyhedra", "mixed", "tets", "polygons"])
def test_vtu_written_by_vtk_in_every_encoding_reads(tmp_path, meshes, mode, kind):
    """VTK 9 writes XML version 2.x with polyhedra in the face-location layout (meshio cannot
    read it), in ASCII, inline binary or appended (raw or base64) data, compressed or not."""
    import vtk

    m = meshes[kind]
    grid = _pyvista_polyhedra(m)
    grid.cell_data["index"] = np.arange(m.n_cells)
    w = vtk.vtkXMLUnstructuredGridWriter()
    w.SetFileName(str(tmp_path / "v.vtu"))
    w.SetInputData(grid)
    {"binary": w.SetDataModeToBinary, "ascii": w.SetDataModeToAscii, "appended": w.SetDataModeToAppended,
     "raw": lambda: (w.SetDataModeToAppended(), w.EncodeAppendedDataOff()),
     "zlib": w.SetCompressorTypeToZLib, "lz4": w.SetCompressorTypeToLZ4, "lzma": w.SetCompressorTypeToLZMA,
     "none": w.SetCompressorTypeToNone}[mode]()
    assert w.Write() == 1
    back = polyfem.read_mesh(tmp_path / "v.vtu")
    assert back.n_cells == m.n_cells and np.allclose(back.points, m.points)
    assert _same_cells(m, back, ordered=False)


def test_pyvista_example_polyhedron_in_vtu_and_legacy_vtk(tmp_path):
    """The reports of a new user: VTK 9's VTU version 2.3 and legacy .vtk with a polyhedron."""
    g = pv.examples.cells.Polyhedron()
    for ext in ("vtu", "vtk"):
        g.save(tmp_path / f"p.{ext}")
        m = polyfem.read_mesh(tmp_path / f"p.{ext}")
        assert m.kind == "volume" and m.n_cells == 1 and m.cell_volumes[0] > 0
        assert np.isclose(m.cell_volumes[0], g.compute_cell_sizes()["Volume"][0])


def test_structured_and_multiblock_files_read(tmp_path):
    img = pv.ImageData(dimensions=(4, 3, 3), spacing=(0.5, 1, 1))  # voxels
    img.save(tmp_path / "i.vti")
    m = polyfem.read_mesh(tmp_path / "i.vti")
    assert m.n_cells == 12 and np.allclose(m.cell_volumes, 0.5) and set(m.cell_types) == {"hexahedron"}
    pv.ImageData(dimensions=(4, 3, 1)).save(tmp_path / "p.vti")  # pixels
    assert polyfem.read_mesh(tmp_path / "p.vti").kind == "planar"
    pv.MultiBlock([pv.examples.cells.Hexahedron()]).save(tmp_path / "one.vtm")
    assert polyfem.read_mesh(tmp_path / "one.vtm").n_cells == 1
    pv.MultiBlock([pv.examples.cells.Hexahedron(), pv.examples.cells.Tetrahedron()]).save(tmp_path / "two.vtm")
    with pytest.raises(MeshError, match=r"two.vtm: 2 blocks with cells; polyfem reads a .vtm of one mesh block"):
        polyfem.read_mesh(tmp_path / "two.vtm")
    pv.Sphere().save(tmp_path / "s.vtp")
    assert polyfem.read_mesh(tmp_path / "s.vtp").kind == "surface"


def test_a_pvtu_of_pieces_written_by_vtk_is_one_mesh(tmp_path, meshes):
    """The pieces of a parallel VTK file (here three, written by VTK's XML writer with ghost
    cells as a distributed code writes them) repeat the points they share: merged."""
    m = meshes["polyhedra"]
    grid = _pyvista_polyhedra(m)
    grid.cell_data["index"] = np.arange(m.n_cells)
    part = np.arange(m.n_cells) * 3 // m.n_cells
    sources = []
    for r in range(3):
        own = np.flatnonzero(part == r)
        ghost = np.flatnonzero(part == (r + 1) % 3)[:2]  # two cells of the next piece, marked ghost
        ids = np.sort(np.concatenate([own, ghost]))  # VTK extracts cells in index order
        piece = grid.extract_cells(ids)
        piece.cell_data["vtkGhostType"] = np.isin(ids, ghost).astype(np.uint8)
        piece.save(tmp_path / f"p_{r}.vtu")
        sources.append(f'<Piece Source="p_{r}.vtu"/>')
    (tmp_path / "p.pvtu").write_text(
        '<?xml version="1.0"?><VTKFile type="PUnstructuredGrid" version="1.0"><PUnstructuredGrid GhostLevel="1">'
        '<PCellData><PDataArray type="Int64" Name="index"/><PDataArray type="UInt8" Name="vtkGhostType"/></PCellData>'
        '<PPoints><PDataArray type="Float64" NumberOfComponents="3"/></PPoints>'
        + "".join(sources) + "</PUnstructuredGrid></VTKFile>")
    back = polyfem.read_mesh(tmp_path / "p.pvtu")
    assert back.n_cells == m.n_cells and back.n_vertices == m.n_vertices
    assert _same_cells(m, back, ordered=False)
    assert len(back.boundary_faces) == len(m.boundary_faces)  # merged: no seams between the pieces


def test_meshio_written_files_read(tmp_path, meshes):
    m = meshes["polyhedra"]
    mm = polyfem.mesh.to_meshio(m)
    for ext in ("vtu", "xdmf"):
        try:
            mm.write(tmp_path / f"m.{ext}")
        except Exception:  # meshio's XDMF writer has no polyhedra
            continue
        back = polyfem.read_mesh(tmp_path / f"m.{ext}")
        assert _same_cells(m, back, ordered=False)
    t = meshes["tets"]
    for ext in ("vtu", "vtk", "msh", "xdmf", "mesh"):
        meshio.write(tmp_path / f"t.{ext}", polyfem.mesh.to_meshio(t), file_format="gmsh22" if ext == "msh" else None)
        assert _same_cells(t, polyfem.read_mesh(tmp_path / f"t.{ext}"), ordered=True), ext


def test_a_polyhedron_whose_faces_do_not_close_is_named(tmp_path):
    g = pv.examples.cells.Polyhedron()
    # drop one face of the tetrahedron: the cell is open
    faces = [3, 0, 2, 1, 3, 0, 1, 3, 3, 0, 3, 2]
    bad = pv.UnstructuredGrid(np.array([len(faces) + 1, 3, *faces]), np.array([42], np.uint8), np.asarray(g.points))
    bad.save(tmp_path / "open.vtu")
    with pytest.raises(MeshError, match=r"open.vtu: cell 0 has 3 faces; a closed polyhedron needs at least 4"):
        polyfem.read_mesh(tmp_path / "open.vtu")
    # a cube whose top face lost a corner: six faces, but an edge with one face only
    pts = np.array([[x, y, z] for z in (0, 1) for y in (0, 1) for x in (0, 1)], dtype=float)
    cube = [[0, 2, 3, 1], [4, 5, 7], [0, 1, 5, 4], [1, 3, 7, 5], [3, 2, 6, 7], [2, 0, 4, 6]]
    stream = [len(cube)] + [v for f in cube for v in (len(f), *f)]
    pv.UnstructuredGrid(np.array([len(stream), *stream]), np.array([42], np.uint8), pts).save(tmp_path / "gap.vtu")
    with pytest.raises(MeshError, match=r"gap.vtu: .*cell 0"):
        polyfem.read_mesh(tmp_path / "gap.vtu")


@pytest.mark.parametrize("version", ["0.1", "1.0", "2.0", "2.1", "2.2", "2.3"])
def test_vtu_of_every_xml_version_with_old_layout_polyhedra_reads(tmp_path, meshes, version):
    """polyfem's VTU (polyhedra as faces/faceoffsets, the layout of every VTK release) with its
    version attribute set as other writers set it: meshio reads up to 1.0, VTK the rest."""
    m = meshes["polyhedra"]
    polyfem.write_mesh(tmp_path / "a.vtu", m)
    text = (tmp_path / "a.vtu").read_text().replace('version="1.0"', f'version="{version}"', 1)
    (tmp_path / "b.vtu").write_text(text)
    back = polyfem.read_mesh(tmp_path / "b.vtu")
    assert np.allclose(back.cell_volumes, m.cell_volumes)


@pytest.mark.parametrize("header", ["UInt32", "UInt64"])
def test_vtk_writes_with_either_header_type_read(tmp_path, meshes, header):
    import vtk

    m = meshes["mixed"]
    w = vtk.vtkXMLUnstructuredGridWriter()
    w.SetFileName(str(tmp_path / "h.vtu"))
    w.SetInputData(_pyvista_polyhedra(m))
    (w.SetHeaderTypeToUInt32 if header == "UInt32" else w.SetHeaderTypeToUInt64)()
    assert w.Write() == 1
    assert _same_cells(m, polyfem.read_mesh(tmp_path / "h.vtu"), ordered=False)
