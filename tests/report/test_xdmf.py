"""XDMF output (report/xdmf.py): the Mixed topology by hand, and VTK's own XDMF reader on
the files of every kind of mesh (polygons, linear volume cells, general polyhedra)."""

import numpy as np
import pytest

import polyfem
from polyfem.cases.runner import check_case
from polyfem.errors import CaseError
from polyfem.mesh.xdmf import xdmf_topology


def test_mixed_topology_by_hand():
    pts = np.array([[0, 0], [1, 0], [0, 1], [2, 0], [2, 1], [1.5, 1.5], [1, 1.0]])
    m = polyfem.Mesh(pts, [[0, 1, 2], [1, 3, 4, 5, 6]])
    assert xdmf_topology(m).tolist() == [4, 0, 1, 2, 3, 5, 1, 3, 4, 5, 6]


def test_polyhedron_tokens_list_every_outward_face():
    m = polyfem.mesh.generate.generate("truncated", 1)
    t = xdmf_topology(m)
    loops, owner = m.cell_face_loops
    # walk the array: each cell is a code and its tokens
    i, cells = 0, 0
    while i < len(t):
        code = t[i]
        if code == 16:
            nf = t[i + 1]
            assert nf == m.cells.lengths[cells]
            i += 2
            for _ in range(nf):
                i += 1 + t[i]
        else:
            i += 1 + {6: 4, 7: 5, 8: 6, 9: 8}[code]
        cells += 1
    assert i == len(t) and cells == m.n_cells


def _read(path):
    pv = pytest.importorskip("pyvista")
    vtk = pytest.importorskip("vtkmodules.all")
    r = vtk.vtkXdmfReader()
    r.SetFileName(str(path))
    r.UpdateInformation()
    steps = r.GetOutputInformation(0).Get(vtk.vtkStreamingDemandDrivenPipeline.TIME_STEPS())
    r.Update()
    out = pv.wrap(r.GetOutputDataObject(0))
    return (out[0] if isinstance(out, pv.MultiBlock) else out), steps


@pytest.mark.parametrize("mesh", [
    {"generate": "voronoi", "n": 2, "levels": 2},
    {"generate": "mixed", "n": 1, "levels": 2},  # tets, pyramids, hexahedra and polyhedra in one grid
    {"generate": "prisms", "n": 2, "levels": 2},
    {"generate": "voronoi_cube", "cells": 30, "levels": 2},
])
def test_vtk_reads_every_level(tmp_path, mesh):
    r = polyfem.run({"problem": "poisson", "name": "x", "mesh": mesh, "element": "vr", "exact": "x + 2*y",
                     "output": {"format": "xdmf", "png": False}}, outdir=tmp_path)
    assert {tmp_path / "x.xdmf", tmp_path / "x.h5"} <= {p for p in tmp_path.iterdir()}
    assert not list(tmp_path.glob("*.vtu")) and str(tmp_path / "x.xdmf") in r.files
    out, steps = _read(tmp_path / "x.xdmf")
    assert list(steps) == [0.0, 1.0]
    lv = r.levels[0]
    assert out.n_cells == lv.mesh.n_cells and out.n_points == lv.mesh.n_vertices
    assert np.allclose(out.point_data["solution"], lv.point_fields()["solution"])
    size = out.compute_cell_sizes()["Volume" if lv.mesh.tdim == 3 else "Area"]
    ours = lv.mesh.cell_volumes if lv.mesh.tdim == 3 else lv.mesh.face_areas
    assert np.allclose(size, ours, rtol=1e-9, atol=1e-14)  # every cell read as written, in mesh order


def test_elasticity_vectors_and_cell_tensors(tmp_path):
    polyfem.run({"problem": "elasticity", "name": "e", "mesh": {"generate": "quads", "n": 2}, "element": "vr",
                 "material": {"E": 1, "nu": 0.3}, "exact": ["0.1*x", "0.2*y*x"],
                 "output": {"format": "xdmf", "png": False}}, outdir=tmp_path)
    out, _ = _read(tmp_path / "e.xdmf")
    assert out.point_data["displacement"].shape == (out.n_points, 3)
    assert "stress" in out.cell_data and "von_mises" in out.cell_data


def test_format_none_and_the_vtu_alias(tmp_path):
    for output in ({"format": "none"}, {"vtu": False}):
        d = tmp_path / str(len(list(tmp_path.iterdir())))
        polyfem.run({"problem": "poisson", "mesh": {"generate": "triangles", "n": 2}, "exact": "x",
                     "output": {**output, "png": False}}, outdir=d)
        assert sorted(p.name for p in d.iterdir()) == ["results.json"]
    with pytest.raises(CaseError, match="vtu: false contradicts format: xdmf"):
        check_case({"problem": "poisson", "mesh": {"generate": "triangles"}, "exact": "x",
                    "output": {"vtu": False, "format": "xdmf"}})
