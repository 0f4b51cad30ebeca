"""Results of a case (polyfem.results): the fields of a level as meshio / pyvista objects,
a run that writes nothing."""

import numpy as np
import pytest

import polyfem

CASE = {"problem": "poisson", "mesh": {"generate": "voronoi", "levels": 2}, "element": "vr", "exact": "x*x + y",
        "output": {"dir": "never-written"}}


def test_run_without_writing_gives_meshio_and_pyvista_levels(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    r = polyfem.run(CASE, write=False)
    assert r.files == [] and not any(tmp_path.iterdir())
    lv = r.levels[-1]
    m = lv.to_meshio()
    assert len(m.points) == lv.mesh.n_vertices
    assert np.allclose(m.point_data["solution"], lv.u[lv.vertex_dofs])
    assert np.allclose(m.point_data["error"], m.point_data["solution"] - m.point_data["exact"])
    assert sum(len(b.data) for b in m.cells) == lv.mesh.n_faces
    assert np.allclose(np.concatenate(m.cell_data["area"]).sum(), 1.0)
    pytest.importorskip("pyvista")
    g = lv.to_pyvista()
    assert g.n_cells == lv.mesh.n_faces and np.allclose(g.point_data["exact"], m.point_data["exact"])


def test_elasticity_level_fields_carry_the_stresses():
    r = polyfem.run({"problem": "elasticity", "mesh": {"generate": "quads", "levels": 1}, "element": "vr",
                     "material": {"E": 1, "nu": 0.3}, "exact": ["0.1*x", "0"]}, write=False)
    m = r.levels[0].to_meshio()
    assert m.point_data["displacement"].shape == (r.levels[0].mesh.n_vertices, 3)
    vm = np.concatenate(m.cell_data["von_mises"])
    assert np.all(vm > 0) and len(vm) == r.levels[0].mesh.n_faces


def test_pyvista_volumes_of_native_cells_are_positive():
    """Wedges are the one linear cell whose vertex order meshio and VTK disagree on."""
    pv = pytest.importorskip("pyvista")
    for fam in ("prisms", "hexes", "pyramids"):
        r = polyfem.run({"problem": "poisson", "mesh": {"generate": fam, "levels": 1}, "element": "vr", "exact": "x"},
                        write=False)
        g = r.levels[0].to_pyvista()
        assert isinstance(g, pv.UnstructuredGrid)
        assert np.allclose(g.compute_cell_sizes()["Volume"], r.levels[0].mesh.cell_volumes), fam
