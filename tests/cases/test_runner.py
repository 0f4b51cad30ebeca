import importlib.util
import json
from pathlib import Path

import numpy as np
import pyvista
import pytest

import polyfem
from polyfem import CaseError, MeshError, SolverError
from polyfem.cases.runner import build_element
from polyfem.mesh.generate import irregular_triangle_square

CASES = sorted((Path(__file__).resolve().parents[2] / "cases").glob("*.yaml"))


def test_there_are_cases():
    assert len(CASES) >= 3


# fTetWild's run time varies from seconds to minutes here: the torus case runs with -m slow;
# the 3D locking sweep (30 combinations up to 35 000 unknowns) too (tests/cases/test_cantilever_3d.py
# runs a part of it by default)
SLOW_CASES = {"torus_tets", "cantilever_3d_locking", "bunny_polyhedral_vr"}
# cases meshed by fTetWild (tetrahedra, or their polyhedral dual): the rates over the whole study
FTETWILD_CASES = {"torus_tets", "sphere_polyhedral_vr", "bunny_polyhedral_vr"}
# cases solved on PETSc: with the mpi extra (python -m pytest -m mpi)
MPI_CASES = {p.stem for p in CASES if "method: petsc" in p.read_text()}
_NO_PETSC = importlib.util.find_spec("petsc4py") is None or importlib.util.find_spec("mpi4py") is None
_NO_SLEPC = _NO_PETSC or importlib.util.find_spec("slepc4py") is None  # eigenproblems on PETSc
# cases on the models of ../shared beside the project: skipped where it is absent
_SHARED = Path(__file__).resolve().parents[3] / "shared"
NEEDS_SHARED = {p.stem for p in CASES if "../../shared/" in p.read_text()}
CASE_PARAMS = [pytest.param(p, id=p.stem, marks=([pytest.mark.slow] if p.stem in SLOW_CASES else []) + (
    [pytest.mark.skipif(not _SHARED.is_dir(), reason="../shared is not available")] if p.stem in NEEDS_SHARED else []) + (
    [pytest.mark.mpi, pytest.mark.skipif(_NO_SLEPC if "problem: eigen" in p.read_text() else _NO_PETSC,
                                         reason="the mpi extra is not installed")]
    if p.stem in MPI_CASES else [])) for p in CASES]


@pytest.mark.parametrize("path", CASE_PARAMS)
def test_every_case_runs_and_converges(path, tmp_path):
    r = polyfem.run(path, outdir=tmp_path)
    if isinstance(r, polyfem.results.SweepResult):  # a sweep: every combination solved, one table
        assert not r.failed and len(r.runs) > 1
        assert (tmp_path / "sweep.csv").is_file() and all(run.result.levels for run in r.runs)
        return
    assert len(r.levels) >= 3
    key = "eig_rmse" if r.case.problem == "eigen" else "rmse"
    if r.case.problem != "eigen" and r.case.exact is None:
        # benchmarks without an exact solution (Cook's membrane): the probes converge
        assert r.case.probes, "a case without an exact solution reports probes"
        for name in r.levels[0].probes:
            v = [np.ravel(lv.probes[name])[-1] for lv in r.levels]
            steps = np.abs(np.diff(v))
            assert np.all(steps[1:] < steps[:-1]), (name, v)
    elif path.stem in FTETWILD_CASES:
        # fTetWild meshes differ from run to run (also with one thread): the rates over the
        # whole study, not per step. Measured on torus_tets (coarsest edge 0.2): L2 1.83-2.08
        # over 5 runs; on the Voronoi and bunny cases nodal RMSE 1.57-2.11 and H1 0.98-1.10
        # (P1: 2, 2, 1); an O(h) method fails all three bounds
        e, h = [lv.errors for lv in r.levels], [lv.h for lv in r.levels]
        rate = {k: np.log(e[0][k] / e[-1][k]) / np.log(h[0] / h[-1]) for k in ("l2", "rmse", "h1")}
        assert rate["l2"] > 1.6 and rate["rmse"] > 1.45 and rate["h1"] > 0.8, r.table()
    else:
        # generated Voronoi polyhedra are pre-asymptotic at test sizes (rates about 1.4-1.6)
        assert r.rates(key)[-1] > (1.3 if path.stem.startswith(("voronoi_cube", "sphere_voronoi_polyhedral")) else 1.7), r.table()
    degree = build_element(r.case).on(r.levels[-1].mesh).degree  # H1 converges at the basis degree
    if "h1" in r.levels[-1].errors:
        if path.stem not in FTETWILD_CASES:
            assert r.rates("h1")[-1] == pytest.approx(float(degree), abs=0.2), r.table()
    elif r.case.problem != "eigen" and r.case.exact is not None:
        # no H1 error: aw11 has no basis gradients, idt's triangles are intrinsic (no gradient on the mesh)
        assert r.case.element_name_params()[0] in ("aw11", "idt")
    data = json.loads((tmp_path / "results.json").read_text())
    assert data["levels"][-1]["n_dofs"] == r.levels[-1].n_dofs
    assert {"assembly", "solve"} <= set(data["levels"][0]["timings"])
    vtus = sorted(p for p in tmp_path.glob("*.vtu") if not p.name.endswith("_quadratic.vtu"))
    assert len(vtus) == len(r.levels)
    assert len(list(tmp_path.glob("*_quadratic.vtu"))) == (len(r.levels) if degree == 2 else 0)
    m = pyvista.read(vtus[-1])  # meshio cannot read polyhedra beside other cells (mixed_cells)
    field = "error" if getattr(r.case, "exact", None) is not None else "displacement" if r.case.problem == "elasticity" else "solution"
    assert ("mode_1" if key == "eig_rmse" else field) in m.point_data
    assert any(p.name.endswith("_solution.png") for p in tmp_path.iterdir())
    plot = "_convergence.png" if r.levels[0].errors else "_probes.png"
    assert any(p.name.endswith(plot) for p in tmp_path.iterdir())


def test_yaml_text_and_dict_inputs_agree():
    text = """
problem: poisson
mesh: {generate: triangles, n: 3, levels: 2}
exact: "x*y + sin(x)"
"""
    a = polyfem.run(text)
    b = polyfem.run({"problem": "poisson", "mesh": {"generate": "triangles", "n": 3, "levels": 2}, "exact": "x*y + sin(x)"})
    assert np.allclose(a.levels[-1].u, b.levels[-1].u)
    assert a.outdir is None and a.files == []
    json.dumps(a.to_dict())
    lv = a.levels[0]
    assert lv.n_dofs == lv.mesh.n_vertices and lv.h == pytest.approx(lv.mesh.mean_edge_length)
    assert set(lv.errors) == {"rmse", "l2", "h1", "max"}


def test_mesh_files_relative_to_the_case(tmp_path):
    for i, n in enumerate((8, 16)):
        polyfem.write_mesh(tmp_path / f"m{i}.obj", irregular_triangle_square(n, seed=i))
    case = tmp_path / "c.yaml"
    case.write_text("problem: poisson\nmesh: {files: [m0.obj, m1.obj]}\nexact: 'sin(3*x)*y + x*x'\noutput: {dir: res, png: false}\n")
    r = polyfem.run(case)
    assert [lv.label for lv in r.levels] == ["m0", "m1"]
    assert (tmp_path / "res" / "results.json").is_file()
    assert r.rates("rmse")[-1] > 1.5


def test_missing_mesh_file_is_named(tmp_path):
    case = tmp_path / "c.yaml"
    case.write_text("problem: poisson\nmesh: {file: nothere.obj}\n")
    with pytest.raises(MeshError, match="nothere.obj: no such mesh file"):
        polyfem.run(case)


@pytest.mark.parametrize(
    "text, err, match",
    [
        ("problem: poisson\nmesh: {generate: voronoy}\n", CaseError, "unknown family 'voronoy'; did you mean 'voronoi'"),
        ("problem: poisson\nmesh: {generate: tets, domain: unit_square}\n", CaseError, "meshes the unit_cube"),
        ("problem: poisson\nmesh: {generate: quads}\n", Exception, "face 0 has 4 vertices"),
        ("problem: poisson\nmesh: {generate: triangles}\nelement: {name: p1, lambda: 2}\n", CaseError,
         "element: element 'p1' has no parameter 'lambda'"),
        ("problem: poisson\nmesh: {generate: triangles}\nexact: 'x'\nboundary: {dirichlet: none}\n", SolverError,
         "triangles_0: the system is singular"),
        ("problem: poisson\nmesh: {generate: triangles\n", CaseError, "not valid YAML"),
    ],
)
def test_bad_cases(text, err, match):
    with pytest.raises(err, match=match):
        polyfem.run(text)


def test_missing_case_file():
    with pytest.raises(CaseError, match="no such case file"):
        polyfem.run("nothere.yaml")


def test_lumped_mass_asked_of_a_quadratic_element_is_answered():
    case = {"problem": "poisson", "mesh": {"generate": "quads", "n": 2}, "element": {"name": "vr", "order": 2},
            "exact": "x*y", "rhs_mode": "lumped"}
    with pytest.warns(UserWarning, match=r"rhs_mode: lumped: element 'vr' is quadratic; .* the consistent mass is used"):
        polyfem.run(case)
