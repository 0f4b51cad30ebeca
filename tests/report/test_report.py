import meshio
import numpy as np
import pytest

import polyfem
from polyfem.report.png import colour_range
from polyfem.report.tables import convergence_table


def _run(case):
    return polyfem.run(case)


def test_table_and_markdown():
    r = _run({"problem": "poisson", "mesh": {"generate": "triangles", "n": 2, "levels": 3}, "exact": "x*x"})
    t = convergence_table(r)
    lines = t.splitlines()
    assert lines[0].split()[:4] == ["level", "DoFs", "h", "rmse"]
    assert len(lines) == 2 + 3
    md = r.table(markdown=True)
    assert md.startswith("| level |") and md.count("\n") == 4


def test_volume_vtu_has_cell_types_and_png(tmp_path):
    r = polyfem.run({"problem": "poisson", "mesh": {"generate": "tets", "n": 2, "levels": 1}, "exact": "x + y*z"},
                    outdir=tmp_path)
    vtu = next(tmp_path.glob("*.vtu"))
    m = meshio.read(vtu)
    assert set(np.concatenate(m.cell_data["cell_type"]).tolist()) == {10}
    assert np.isclose(np.concatenate(m.cell_data["volume"]).sum(), 1.0)
    assert np.allclose(m.point_data["solution"], r.levels[0].u)
    png = next(tmp_path.glob("*_solution.png"))
    assert png.stat().st_size > 5000


def test_elasticity_vtu_vectors(tmp_path):
    polyfem.run({"problem": "elasticity", "mesh": {"generate": "triangles", "n": 2}, "material": {"E": 1, "nu": 0.3},
                 "exact": ["0.1*x", "0.2*y*x"], "output": {"png": False}}, outdir=tmp_path)
    m = meshio.read(next(tmp_path.glob("*.vtu")))
    assert m.point_data["displacement"].shape[1] == 3  # padded for ParaView
    assert "error_magnitude" in m.point_data



@pytest.mark.parametrize("mesh, element, cell_type", [
    ({"generate": "tets", "n": 2, "levels": 1}, "p2", "tetra10"),
    ({"generate": "concave", "n": 3, "levels": 1}, {"name": "vr", "order": 2}, "triangle6"),
    ({"generate": "voronoi_cube", "cells": 8, "levels": 1}, {"name": "vr", "order": 2}, "tetra10"),
])
def test_quadratic_fields_are_written_on_their_p2_simplices(tmp_path, mesh, element, cell_type):
    exact = "x^2 - x*y + 2*y" + (" + z^2" if cell_type == "tetra10" else "")
    r = polyfem.run({"problem": "poisson", "mesh": mesh, "element": element, "exact": exact, "rhs_mode": "consistent",
                     "output": {"png": False, "plot": False}}, outdir=tmp_path)
    files = [f for f in r.files if f.endswith("_quadratic.vtu")]
    assert len(files) == 1
    m = meshio.read(files[0])
    assert [c.type for c in m.cells] == [cell_type]
    # a quadratic solution is in every space: exact at every node of the P2 simplices
    assert abs(m.point_data["error"]).max() < 1e-9
    assert abs(m.point_data["solution"] - m.point_data["exact"]).max() < 1e-9


def test_colour_range_labels_a_symmetric_middle_zero():
    lo, hi = colour_range(np.array([-0.48876543, 0.1, 0.48876544]))
    assert (lo, hi) == pytest.approx((-0.489, 0.489)) and (lo + hi) / 2 == 0.0
    assert colour_range(np.array([1.0, 1.0])) is None
    lo, hi = colour_range(np.array([3.0, 271.3]))
    assert lo <= 3.0 and hi >= 271.3 and hi == pytest.approx(272.0)


def test_levels_are_collected_in_a_pvd(tmp_path):
    import xml.etree.ElementTree as ET

    r = polyfem.run({"problem": "poisson", "name": "st", "mesh": {"generate": "quads", "levels": 3}, "element": "vr",
                     "exact": "x*y", "output": {"png": False}}, outdir=tmp_path)
    root = ET.parse(tmp_path / "st.pvd").getroot()
    files = [d.get("file") for d in root.iter("DataSet")]
    assert len(files) == 3 and all((tmp_path / f).is_file() for f in files)
    assert [int(d.get("timestep")) for d in root.iter("DataSet")] == [0, 1, 2]
    assert str(tmp_path / "st.pvd") in r.files
    pv = pytest.importorskip("pyvista")
    assert pv.get_reader(str(tmp_path / "st.pvd")).number_time_points == 3


def _png_size(path):
    import struct
    with open(path, "rb") as fh:
        head = fh.read(24)
    return struct.unpack(">II", head[16:24])  # width, height from the IHDR chunk


def test_eigenmodes_are_shown_side_by_side(tmp_path):
    """A closed surface: the constant mode 0 left out, six modes on a 3 × 2 grid; a Dirichlet
    problem shows its mode 0."""
    from polyfem.report.png import shown_modes

    r = polyfem.run({"problem": "eigen", "mesh": {"generate": "sphere_triangles", "levels": 1, "start_level": 2},
                     "n_eigen": 8, "output": {"plot": False}}, outdir=tmp_path)
    lv = r.levels[-1]
    assert shown_modes(lv) == [1, 2, 3, 4, 5, 6]
    assert _png_size(next(tmp_path.glob("*_solution.png"))) == (3 * 480, 2 * 440)
    lv.eigenvalues = [9.9, 20.2, 20.2]
    lv.modes = lv.modes[:, :3]
    assert shown_modes(lv) == [0, 1, 2]


def test_editing_is_shown_before_and_after(tmp_path):
    polyfem.run({"problem": "editing", "mesh": {"generate": "sphere_triangles", "levels": 1, "start_level": 1},
                 "element": "cotan", "geometry": {"anchors": "z < -0.5", "handles": "z > 0.8", "move": [0, 0, 0.3]},
                 "output": {"plot": False}}, outdir=tmp_path)
    w, h = _png_size(next(tmp_path.glob("*_solution.png")))
    assert (w, h) == (1600, 800)


def test_parameterization_is_shown_on_the_surface_and_in_the_plane(tmp_path):
    polyfem.run({"problem": "parameterization", "mesh": {"generate": "sphere_triangles", "levels": 1, "start_level": 2},
                 "element": "cotan", "geometry": {"patch": {"source": 0, "radius": 1.0}},
                 "output": {"plot": False, "view": [0, 0, 1], "up": [0, 1, 0]}}, outdir=tmp_path)
    assert _png_size(next(tmp_path.glob("*_solution.png"))) == (1600, 800)


@pytest.mark.parametrize("key, value", [("view", [0, 0]), ("up", [0, 0, 0])])
def test_picture_directions_are_checked(key, value):
    with pytest.raises(polyfem.CaseError, match=f"output.{key}.*non-zero direction of 3 components"):
        polyfem.run({"problem": "poisson", "mesh": {"generate": "triangles"}, "exact": "x", "output": {key: value}},
                    write=False)


def test_tables_show_only_the_timings_a_problem_has():
    r = polyfem.run({"problem": "curvature", "mesh": {"generate": "sphere_triangles", "levels": 1}, "element": "cotan"},
                    write=False)
    head = r.table().splitlines()[0].split()
    assert "assembly" not in head and "solve" in head
    r = polyfem.run({"problem": "poisson", "mesh": {"generate": "triangles", "levels": 1}, "exact": "x"}, write=False)
    head = r.table().splitlines()[0].split()
    assert head[-7:] == ["assembly", "s", "setup", "s", "solve", "s", "residual"]  # direct: no iterations
    r = polyfem.run({"problem": "poisson", "mesh": {"generate": "triangles", "levels": 1, "n": 4}, "exact": "x",
                     "solver": {"method": "amg"}}, write=False)
    assert r.table().splitlines()[0].split()[-2:] == ["its", "residual"]
    lv = r.levels[0]
    assert lv.iterations > 0 and lv.residual < 1e-9
    assert r.to_dict()["levels"][0]["iterations"] == lv.iterations


@pytest.mark.parametrize("fmt", ["pvtu", "xdmf"])
@pytest.mark.parametrize("family", ["voronoi_cube", "mixed", "voronoi"])
def test_pieces_of_a_distributed_level_are_read_back_as_the_mesh(tmp_path, family, fmt):
    """Each rank's piece (its cells and ghost cells, global indices, owners) and the index
    (.pvtu, or .xdmf including the ranks' grids): read_mesh merges the pieces into the whole
    mesh; a piece read alone is the part."""
    from polyfem.mesh.generate import generate
    from polyfem.mesh.io import read_mesh, read_piece
    from polyfem.mesh.partition import mesh_part, sfc_partition
    from polyfem.report.vtu import write_piece as write_vtu_piece
    from polyfem.report.xdmf import write_xdmf_piece
    from polyfem.results import LevelResult

    write_piece, ext = (write_vtu_piece, "vtu") if fmt == "pvtu" else (write_xdmf_piece, "xdmf")
    m = generate(family, 1)
    cut = sfc_partition(m, 3)
    path = tmp_path / f"level.{fmt}"
    for rank in range(3):
        p = mesh_part(m, cut, rank)
        u = np.sin(m.points[p.gid, 0])
        lv = LevelResult(label="x", mesh=p.mesh, n_dofs=m.n_vertices, h=1.0, u=u, dof_positions=p.mesh.points,
                         errors={}, timings={}, vertex_dofs=np.arange(p.mesh.n_vertices), part=p)
        assert lv.distributed
        write_piece(path, lv, index=rank == 0)
    back = read_mesh(path)
    assert back.n_cells == m.n_cells and back.n_vertices == m.n_vertices
    assert np.array_equal(back.points, m.points)
    cv, bv = m.cell_vertices, back.cell_vertices
    assert all(set(cv.values[cv.offsets[c]:cv.offsets[c + 1]]) == set(bv.values[bv.offsets[c]:bv.offsets[c + 1]])
               for c in range(m.n_cells))
    piece, pd, cd = read_piece(tmp_path / f"level_rank1.{ext}")
    ref = mesh_part(m, cut, 1)
    assert np.array_equal(piece.points, ref.mesh.points)
    assert np.array_equal(pd["polyfem_gid"], ref.gid) and np.array_equal(pd["polyfem_owner"], ref.owner)
    assert np.array_equal(cd["polyfem_cell_gid"], ref.cell_gid) and np.array_equal(cd["vtkGhostType"] == 0, ref.owned)
    if fmt == "pvtu":
        assert "vtkGhostType" in path.read_text() and 'GhostLevel="1"' in path.read_text()
    else:  # VTK's own reader: the ranks' grids, their ghost cells known as such
        vtk = pytest.importorskip("vtkmodules.all")
        r = vtk.vtkXdmfReader()
        r.SetFileName(str(path))
        r.Update()
        blocks = r.GetOutputDataObject(0)
        assert blocks.GetNumberOfBlocks() == 3
        grid = blocks.GetBlock(1)
        assert grid.GetNumberOfCells() == ref.mesh.n_cells and grid.GetNumberOfPoints() == ref.mesh.n_vertices
        ghosts = np.array([grid.GetCellGhostArray().GetValue(i) for i in range(grid.GetNumberOfCells())])
        assert np.array_equal(ghosts == 0, ref.owned)
    # pieces that do not make one mesh are named
    index = path.read_text()
    bad = tmp_path / f"bad.{fmt}"
    bad.write_text(index.replace(f"level_rank2.{ext}", f"level_rank1.{ext}"))
    with pytest.raises(polyfem.MeshError, match=f"bad.{fmt}: a cell is the own cell of two pieces"):
        read_mesh(bad)
    bad.write_text(index.replace(f"level_rank0.{ext}", f"level_rank2.{ext}"))
    with pytest.raises(polyfem.MeshError, match=rf"bad.{fmt}: (a cell is the own cell|the pieces' own cells are not)"):
        read_mesh(bad)
    first = next(line for line in index.splitlines(keepends=True) if f"level_rank0.{ext}" in line)
    bad.write_text(index.replace(first, ""))
    with pytest.raises(polyfem.MeshError, match=rf"bad.{fmt}: the pieces' own cells are not numbered"):
        read_mesh(bad)
    bad.write_text(index.replace(f"level_rank0.{ext}", f"gone.{ext}"))
    with pytest.raises(polyfem.MeshError, match=f"gone.{ext}: piece file missing"):
        read_mesh(bad)


def test_robust_colour_range_clips_spikes_and_says_so():
    from polyfem.report.png import robust_range
    rng = np.random.default_rng(0)
    v = rng.normal(10.0, 1.0, 10_000)
    clim, note = robust_range(v)  # no outliers: the whole range
    assert note == "" and clim[0] <= v.min() and clim[1] >= v.max()
    v[:5] = [-1500, 1250, 900, -800, 700]  # a scan's curvature spikes
    clim, note = robust_range(v)
    assert 5 < clim[0] < 10 < clim[1] < 15
    assert "1–99 % of values" in note and "-1.5e+03 to 1.25e+03" in note
    w = np.r_[rng.normal(0.2, 1.0, 10_000), [-400.0, 300.0]]
    clim, note = robust_range(w, signed=True)
    assert clim[0] == -clim[1] and 1 < clim[1] < 5 and note
