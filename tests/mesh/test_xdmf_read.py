"""Reading the XDMF files polyfem writes (polyfem/mesh/xdmf.py; the writer is tested in
tests/report/test_xdmf.py): the Mixed topology decoded by array operations gives back every
cell and face as written; XDMF files of other programs still go to meshio; broken files are
named with what is wrong."""

import warnings

import meshio
import numpy as np
import pytest

import polyfem
from polyfem.mesh.generate import generate
from polyfem.mesh.io import read_mesh
from polyfem.mesh.xdmf import read_xdmf_grid, uniform_grids, xdmf_pieces


def _write(tmp_path, family, levels=1):
    r = polyfem.run({"problem": "poisson", "name": "x", "mesh": {"generate": family, "levels": levels}, "element": "p1"
                     if family in ("triangles",) else "vr", "exact": "x + 2*y", "output": {"format": "xdmf",
                                                                                           "png": False}},
                    outdir=tmp_path)
    return r, tmp_path / "x.xdmf"


def _loops(mesh):
    """Every cell as the set of its faces (each a vertex tuple from its smallest vertex, in
    its orientation): equal for equal meshes whatever the order of the faces in a cell."""
    if mesh.kind != "volume":
        f = mesh.faces
        return [_canon(f.values[f.offsets[c]:f.offsets[c + 1]]) for c in range(mesh.n_cells)]
    loops, owner = mesh.cell_face_loops
    cells = [set() for _ in range(mesh.n_cells)]
    for i, c in enumerate(owner.tolist()):
        cells[c].add(_canon(loops.values[loops.offsets[i]:loops.offsets[i + 1]]))
    return cells


def _canon(loop):
    loop = list(map(int, loop))
    k = loop.index(min(loop))
    return tuple(loop[k:] + loop[:k])


@pytest.mark.parametrize("family", ["voronoi", "triangles", "quads", "mixed", "voronoi_cube", "prisms", "pyramids",
                                    "tets", "truncated"])
def test_every_cell_is_read_back_as_written(tmp_path, family):
    r, path = _write(tmp_path, family)
    m = r.levels[0].mesh
    back = read_mesh(path)
    assert back.kind == m.kind and back.n_cells == m.n_cells
    assert np.array_equal(back.points, m.points)
    assert _loops(back) == _loops(m)  # every face of every cell, with its orientation, in mesh order
    mesh, point_data, cell_data = read_xdmf_grid(path, uniform_grids(path)[0])
    assert np.allclose(point_data["solution"], r.levels[0].point_fields()["solution"])


def test_several_levels_give_the_last_with_a_warning(tmp_path):
    r, path = _write(tmp_path, "voronoi", levels=2)
    with pytest.warns(UserWarning, match="x.xdmf: 2 levels; the mesh of the last one"):
        back = read_mesh(path)
    assert back.n_cells == r.levels[-1].mesh.n_cells
    assert xdmf_pieces(path) == []  # a serial run's file is no index of pieces


def test_xdmf_of_other_programs_goes_to_meshio(tmp_path):
    m = generate("triangles", 2)
    path = tmp_path / "other.xdmf"
    meshio.write(path, meshio.Mesh(np.column_stack([m.points, np.zeros(m.n_vertices)]),
                                   [("triangle", np.array(m.faces.values).reshape(-1, 3))]))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        back = read_mesh(path)
    assert back.n_cells == m.n_cells and np.allclose(back.points, m.points)


def test_broken_files_are_named(tmp_path):
    _, path = _write(tmp_path, "voronoi_cube")
    text = path.read_text()
    bad = tmp_path / "bad.xdmf"
    bad.write_text(text[: len(text) // 2])
    with pytest.raises(polyfem.MeshError, match="bad.xdmf: not a valid XDMF file"):
        read_mesh(bad)
    bad.write_text(text.replace("x.h5:", "nothere.h5:"))
    with pytest.raises(polyfem.MeshError, match="bad.xdmf: its HDF5 file .*nothere.h5 is missing"):
        read_mesh(bad)
    bad.write_text(text.replace("/level0/topology", "/level0/nosuch"))
    with pytest.raises(polyfem.MeshError, match="bad.xdmf: .*x.h5 has no dataset /level0/nosuch"):
        read_mesh(bad)
    bad.write_text(text.replace("x.h5:/level0/cell_starts", "x.h5:/level0/points"))
    with pytest.raises(polyfem.MeshError, match="bad.xdmf: "):
        read_mesh(bad)
    grid = uniform_grids(path)[0]
    grid.remove(grid.find("Information"))
    with pytest.raises(polyfem.MeshError, match="has no polyfem_cell_offsets"):
        read_xdmf_grid(path, grid)


def test_bad_topology_codes_and_polyhedra_are_named(tmp_path):
    import h5py

    _, path = _write(tmp_path, "voronoi_cube")
    h5 = tmp_path / "x.h5"
    with h5py.File(h5, "r+") as f:
        topo = f["level0/topology"][...]
        starts = f["level0/cell_starts"][...]
        t = topo.copy()
        t[starts[5]] = 11
        f["level0/topology"][...] = t
    with pytest.raises(polyfem.MeshError, match="cell 5 has the topology code 11"):
        read_mesh(path)
    with h5py.File(h5, "r+") as f:
        t = topo.copy()
        t[starts[3] + 1] = 3  # a polyhedron of 3 faces
        f["level0/topology"][...] = t
    with pytest.raises(polyfem.MeshError, match="cell 3 has 3 faces; a closed polyhedron needs at least 4"):
        read_mesh(path)
    with h5py.File(h5, "r+") as f:
        f["level0/topology"][...] = topo
        f["level0/cell_starts"][0] = len(topo) + 4
    with pytest.raises(polyfem.MeshError, match="polyfem_cell_offsets points outside the topology"):
        read_mesh(path)
    with h5py.File(h5, "r+") as f:
        f["level0/cell_starts"][0] = 0
        t = topo.copy()
        last = f["level0/cell_starts"][-1]
        t[last + 1] = 10**6  # the last polyhedron claims a million faces
        f["level0/topology"][...] = t
    with pytest.raises(polyfem.MeshError, match=r"cell \d+ runs past the end of the topology"):
        read_mesh(path)
