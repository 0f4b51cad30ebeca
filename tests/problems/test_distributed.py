"""Distributed assembly (polyfem/problems/distributed.py, polyfem/mesh/partition.py): the
Morton partition, the cell sub-mesh, and the claim the design rests on — a rank's rows,
assembled on its halo, are the rows of the whole mesh — for cell-local elements and for
diamond, whose diamonds cross cells. With petsc4py: one rank in this process and two ranks
under mpirun give the serial solution."""

import importlib.util
import os
import json
from pathlib import Path

import numpy as np
import pytest
import scipy.sparse as sp

import polyfem
from polyfem.assembly import resolve
from polyfem.elements.base import ElementSpec
from polyfem.mesh.generate import generate
from polyfem.mesh.partition import mesh_part, sfc_partition
from polyfem.problems import Elasticity, Poisson
from polyfem.problems.distributed import dof_keys, dof_map


@pytest.mark.parametrize("family, element", [("triangles", "p1"), ("voronoi", "vr"), ("voronoi", "diamond"),
                                             ("voronoi_cube", "vr"), ("voronoi_cube", "diamond"), ("mixed", "diamond"),
                                             ("hexes", {"name": "vr", "order": 2}), ("tets", "p2")])
def test_owned_rows_on_the_halo_are_the_rows_of_the_whole_mesh(family, element):
    m = generate(family, 1 if family != "triangles" else 3)
    name, params = (element, {}) if isinstance(element, str) else (element["name"], {"order": element["order"]})
    element = ElementSpec(name, **params)
    el = resolve(m, element)
    layout = el.layout(m)
    for problem in (Poisson(exact="x*y + 1"),) + ((Elasticity(exact=["x*y", "y", "z*x"][:m.dim],
                                                              E=1.0, nu=0.3),) if m.dim == 3 else ()):
        K, b, *_ = problem.system(m, el)
        c = problem.ncomp_of(m)
        cut = sfc_partition(m, 3)
        owned_somewhere = np.zeros(layout.n_dofs, dtype=int)
        for rank in range(3):
            part = mesh_part(m, cut, rank)
            assert np.array_equal(part.cell_gid[part.owned], np.flatnonzero(cut == rank))
            sel = resolve(part.mesh, element)
            sub_layout = sel.layout(part.mesh)
            Ks, bs, *_ = problem.system(part.mesh, sel)
            g = dof_map(m, layout, part.mesh, sub_layout, part.gid)
            _, owner = dof_keys(part, sub_layout)
            s = np.flatnonzero(owner == rank)
            owned_somewhere[g[s]] += 1
            rows_s = (s[:, None] * c + np.arange(c)).ravel()
            rows_g = (g[s][:, None] * c + np.arange(c)).ravel()
            cols = (np.repeat(g, c) * c + np.tile(np.arange(c), len(g)))
            Kr = sp.csr_matrix(Ks)[rows_s].tocoo()
            mapped = sp.csr_matrix((Kr.data, (rows_g[Kr.row], cols[Kr.col])), shape=K.shape)
            ref = sp.csr_matrix(K)[rows_g]
            assert abs(mapped[rows_g] - ref).max() <= 1e-12 * abs(K).max()
            assert np.allclose(bs[rows_s], b[rows_g], rtol=1e-12, atol=1e-14 * np.abs(b).max())
        assert (owned_somewhere == 1).all()  # every DoF has exactly one owner


@pytest.mark.parametrize("family, element", [("voronoi", "diamond"), ("mixed", "diamond"), ("voronoi_cube", "diamond"),
                                             ("voronoi_cube", "vr"), ("hexes", {"name": "vr", "order": 2})])
def test_the_ranks_shares_of_the_gradient_norms_add_up_to_the_whole_mesh(family, element):
    """h1 and energy on several ranks: each part integrates over the points of its own
    entities (cells; the facets it owns for diamond, whose diamonds span two cells) with the
    solution at its DoFs; the shares sum to the norm of the whole mesh, to rounding."""
    m = generate(family, 2 if family == "voronoi" else 1)
    name, params = (element, {}) if isinstance(element, str) else (element["name"], {"order": element["order"]})
    spec = ElementSpec(name, **params)
    el = resolve(m, spec)
    problems = [Poisson(exact="sin(x)*exp(y) + x*y")]
    if m.dim == 3:
        problems.append(Elasticity(exact=["x*y*z", "y*y", "sin(z)*x"], E=1.0, nu=0.3))
    for problem in problems:
        U = np.asarray(problem.solve(m, spec).u).reshape(el.layout(m).n_dofs, -1)
        whole = problem.gradient_errors(m, el, U)
        assert set(whole) == ({"h1", "energy"} if isinstance(problem, Elasticity) else {"h1"})
        cut = sfc_partition(m, 3)
        shares = {k: 0.0 for k in whole}
        for rank in range(3):
            part = mesh_part(m, cut, rank)
            sel = resolve(part.mesh, spec)
            g = dof_map(m, el.layout(m), part.mesh, sel.layout(part.mesh), part.gid)
            keep = part.owned_facets() if sel.gradient_support == "facet" else part.owned
            for k, v in problem.gradient_errors(part.mesh, sel, U[g], keep=keep).items():
                shares[k] += v
        for k, v in whole.items():
            assert np.isclose(shares[k], v, rtol=1e-12), (k, shares[k], v)
        # without the facet rule (every diamond of the part, halo included) the sum is wrong
        if el.gradient_support == "facet":
            part = mesh_part(m, cut, 0)
            sel = resolve(part.mesh, spec)
            g = dof_map(m, el.layout(m), part.mesh, sel.layout(part.mesh), part.gid)
            by_cells = problem.gradient_errors(part.mesh, sel, U[g], keep=None)["h1"]
            assert by_cells > 1.01 * problem.gradient_errors(part.mesh, sel, U[g], keep=part.owned_facets())["h1"]


_missing = importlib.util.find_spec("petsc4py") is None or importlib.util.find_spec("mpi4py") is None


def needs_petsc(test):
    """The mpi marker (``python -m pytest -m mpi``), skipped without the mpi extra."""
    return pytest.mark.mpi(pytest.mark.skipif(_missing, reason="the mpi extra (petsc4py, mpi4py) is not installed")(test))


def case_names():
    """The cases as parameters; the METIS cut needs pymetis (in the mpi extra, but PETSc may
    have been installed without it)."""
    no_metis = pytest.mark.skipif(importlib.util.find_spec("pymetis") is None, reason="pymetis is not installed")
    return [pytest.param(n, marks=no_metis) if CASES[n].get("solver", {}).get("partition") == "metis" else n
            for n in CASES]

CASES = {
    "poisson_neumann_mean_hexes": {"problem": "poisson", "mesh": {"generate": "hexes", "levels": 1, "start_level": 1},
                                   "element": "vr", "exact": "cos(pi*x)*cos(pi*y)*z + 3",
                                   "boundary": {"dirichlet": "none", "constraint": "mean"}},
    "poisson_vr_metis": {"problem": "poisson", "mesh": {"generate": "voronoi_cube", "levels": 1, "start_level": 1},
                         "element": "vr", "exact": "sin(x)*exp(y)*z", "solver": {"partition": "metis"}},
    "poisson_dirichlet_one_side_tets": {"problem": "poisson", "mesh": {"generate": "tets", "levels": 1, "start_level": 2},
                                        "element": "p1", "exact": "x*x + y",
                                        "boundary": {"dirichlet": [{"where": "x < 1e-9"}], "neumann": [{"where": "x > 1e-9"}]},
                                        "probes": [{"name": "mid", "at": [0.5, 0.5, 0.5]},
                                                   {"name": "far", "at": [0.93, 0.1, 0.3]}]},
    "poisson_vr_voronoi_cube": {"problem": "poisson", "mesh": {"generate": "voronoi_cube", "levels": 1, "start_level": 1},
                                "element": "vr", "exact": "sin(x)*exp(y)*z"},
    "elasticity_vr_hexes": {"problem": "elasticity", "mesh": {"generate": "hexes", "levels": 1, "start_level": 1},
                            "element": "vr", "material": {"E": 1.0, "nu": 0.3}, "exact": ["x*y*z", "y*y", "z*x"]},
    "poisson_diamond_mixed": {"problem": "poisson", "mesh": {"generate": "mixed", "levels": 1},
                              "element": "diamond", "exact": "x*x + y*z"},
    # jittered tetrahedra: every rank generates its slab with the serial generator's moves
    "poisson_p1_jittered_tets": {"problem": "poisson", "mesh": {"generate": "tets", "levels": 1, "start_level": 2,
                                                                "jitter": 0.25, "seed": 3},
                                 "element": "p1", "exact": "sin(x)*y + z"},
    # quadratic: the p-multigrid preconditioner (GAMG on the vertex space)
    "elasticity_vr2_voronoi_cube": {"problem": "elasticity", "mesh": {"generate": "voronoi_cube", "levels": 1,
                                                                      "start_level": 1},
                                    "element": {"name": "vr", "order": 2}, "material": {"E": 1.0, "nu": 0.3},
                                    "exact": ["x*y*z", "y*y", "sin(z)*x"]},
}


# what ``pc: auto`` takes: hypre's BoomerAMG for scalar problems on polyhedral vr (wide
# stencils, more than WIDE_STENCIL entries per row), GAMG otherwise, the p-multigrid cycle for
# quadratic elements
AUTO_PC = {"poisson_neumann_mean_hexes": "gamg", "poisson_vr_metis": "hypre", "poisson_dirichlet_one_side_tets": "gamg",
           "poisson_vr_voronoi_cube": "hypre", "elasticity_vr_hexes": "gamg", "poisson_diamond_mixed": "gamg",
           "poisson_p1_jittered_tets": "gamg", "elasticity_vr2_voronoi_cube": "p-multigrid(gamg)"}


def petsc_has(package: str) -> bool:
    from petsc4py import PETSc

    return bool(PETSc.Sys.hasExternalPackage(package))


@needs_petsc
@pytest.mark.parametrize("name", case_names())
def test_one_rank_gives_the_serial_solution(name):
    case = {k: v for k, v in CASES[name].items() if k != "solver"}
    serial = polyfem.run(case, write=False)
    par = polyfem.run({**case, "solver": {**CASES[name].get("solver", {}), "method": "petsc", "tol": 1e-12}},
                      write=False)
    u, v = serial.levels[0].u, par.levels[0].u
    assert np.abs(u - v).max() <= 1e-8 * np.abs(u).max()
    want = AUTO_PC[name] if AUTO_PC[name] != "hypre" or petsc_has("hypre") else "gamg"
    assert par.levels[0].solver == f"petsc cg/{want} on 1 rank"
    assert np.isclose(par.levels[0].errors["l2"], serial.levels[0].errors["l2"], rtol=1e-6)


def test_face_dofs_are_refused_by_the_partition_and_by_validate(tmp_path):
    # vr order 2 on bent faces has DoFs inside faces, which the ranks do not share yet:
    # one message, from validate as from run
    from polyfem.errors import SolverError
    from polyfem.problems.distributed import check_layout

    m = generate("hexes", 0, n=2, jitter=0.2, seed=1)
    with pytest.raises(SolverError, match="DoFs inside faces.*face_dofs: never"):
        check_layout(polyfem.get_element("vr", m, order=2).layout(m))
    check_layout(polyfem.get_element("vr", m, order=2, face_dofs="never").layout(m))  # vertices and edges: fine
    if importlib.util.find_spec("petsc4py") is None or importlib.util.find_spec("mpi4py") is None:
        return
    from polyfem.cli import main

    case = tmp_path / "c.yaml"
    case.write_text("problem: poisson\nmesh: {generate: hexes, n: 2, levels: 1, jitter: 0.2, seed: 1}\n"
                    "element: {name: vr, order: 2}\nexact: x*y\nsolver: {method: petsc}\n")
    assert main(["validate", str(case)]) == 2


@needs_petsc
def test_petsc_options_and_a_bad_preconditioner():
    case = {**CASES["poisson_vr_voronoi_cube"], "solver": {"method": "petsc", "petsc_options": "-ksp_type gmres "
                                                                                                "-pc_type jacobi"}}
    r = polyfem.run(case, write=False)
    assert "gmres/jacobi" in r.levels[0].solver
    case["solver"] = {"method": "petsc", "petsc_options": "-pc_type nosuchpc"}
    with pytest.raises(polyfem.SolverError, match="solver.petsc_options: PETSc refused '-pc_type nosuchpc'"):
        polyfem.run(case, write=False)
    case["solver"] = {"method": "petsc", "petsc_options": "pc_type gamg"}
    with pytest.raises(polyfem.SolverError, match="'pc_type' is not an option"):
        polyfem.run(case, write=False)
    ok = polyfem.run({**case, "solver": {"method": "petsc"}}, write=False)  # nothing left in PETSc's options
    assert f"cg/{'hypre' if petsc_has('hypre') else 'gamg'} " in ok.levels[0].solver
    case["solver"] = {"method": "petsc", "pc": "nosuchpc"}
    with pytest.raises(polyfem.SolverError, match="solver.pc: PETSc has no preconditioner 'nosuchpc'"):
        polyfem.run(case, write=False)


@needs_petsc
def test_the_pieces_of_every_rank_are_staged_and_kept_by_overwrite(mpirun, tmp_path):
    """Every rank's pieces are in the folder when results.json arrives, none is left in a
    staging folder, and a rerun with --overwrite replaces them (the earlier manifest lists
    the other ranks' pieces too: they must not be removed after the new ones are in)."""
    import subprocess
    import sys

    from conftest import MPI_ENV

    case = {"problem": "poisson", "name": "pieces", "mesh": {"generate": "tets", "n": 4, "levels": 2}, "exact": "x*y",
            "solver": {"method": "petsc"}, "output": {"png": False, "plot": False}}
    p, out = mpirun(case)
    assert p.returncode == 0, p.stderr[-2000:]
    first = sorted(x.name for x in out.iterdir())
    assert len([n for n in first if n.endswith("_rank1.vtu")]) == 2 and not [n for n in first if n.startswith(".")]
    again = subprocess.run(["mpirun", "-n", "2", sys.executable, "-m", "polyfem", "run", str(tmp_path / "out.yaml"),
                            "-q", "-o", str(out), "--overwrite"], capture_output=True, text=True,
                           env={**os.environ, **MPI_ENV}, timeout=600)
    assert again.returncode == 0, again.stderr[-2000:]
    assert sorted(x.name for x in out.iterdir()) == first
    data = json.loads((out / "results.json").read_text())
    assert data["status"] == "complete" and all(Path(f).is_file() for f in data["files"])


@needs_petsc
@pytest.mark.parametrize("name", case_names())
def test_two_ranks_give_the_serial_solution(mpirun, name):
    case = {**CASES[name], "name": name, "solver": {**CASES[name].get("solver", {}), "method": "petsc", "tol": 1e-12},
            "output": {"png": False, "plot": False}}
    p, out = mpirun(case)
    assert p.returncode == 0, p.stderr[-2000:]
    assert p.stdout.count("wrote") == 1  # rank 0 reports
    data = json.loads((out / "results.json").read_text())
    assert "on 2 ranks" in data["levels"][0]["solver"]
    serial = polyfem.run({k: v for k, v in CASES[name].items() if k != "solver"}, write=False)
    field = "displacement" if CASES[name]["problem"] == "elasticity" else "solution"
    ref = serial.levels[0].u
    ref = ref[serial.levels[0].vertex_dofs] if ref.ndim == 1 else ref[serial.levels[0].vertex_dofs]
    got = data["levels"][0]["errors"]
    assert "h1" in got  # diamond's too: each rank counts the diamonds of the facets it owns
    for key, value in serial.levels[0].errors.items():  # the errors of the whole mesh, reduced over the ranks
        if key not in got:
            continue
        assert np.isclose(data["levels"][0]["errors"][key], value, rtol=1e-6, atol=1e-9), key
    assert np.isclose(data["levels"][0]["h"], serial.levels[0].h, rtol=1e-12)
    assert data["levels"][0]["n_cells"] == serial.levels[0].mesh.n_cells
    for k, v in serial.levels[0].probes.items():  # found by the rank whose part holds them
        assert np.isclose(data["levels"][0]["probes"][k], v, rtol=1e-8)
    # one piece per rank, each written by its rank with its ghost cells, and the .pvtu index,
    # read back as one mesh by VTK's own reader
    from vtkmodules.vtkIOXML import vtkXMLPUnstructuredGridReader
    from vtkmodules.util.numpy_support import vtk_to_numpy

    pvtu = next(out.glob("*.pvtu"))
    assert not [p for p in out.glob("*.vtu") if "_rank" not in p.name]  # no rank holds the whole mesh
    assert len(list(out.glob(pvtu.stem + "_rank*.vtu"))) == 2
    reader = vtkXMLPUnstructuredGridReader()
    reader.SetFileName(str(pvtu))
    reader.Update()
    grid = reader.GetOutput()
    mesh = serial.levels[0].mesh
    ghost = vtk_to_numpy(grid.GetCellData().GetArray("vtkGhostType"))
    assert (ghost == 0).sum() == mesh.n_cells and (ghost == 1).any()
    assert np.array_equal(np.sort(vtk_to_numpy(grid.GetCellData().GetArray("polyfem_cell_gid"))[ghost == 0]),
                          np.arange(mesh.n_cells))
    pts = vtk_to_numpy(grid.GetPoints().GetData())
    vals = vtk_to_numpy(grid.GetPointData().GetArray(field))
    gid = vtk_to_numpy(grid.GetPointData().GetArray("polyfem_gid"))
    assert np.abs(pts[:, :mesh.dim] - mesh.points[gid]).max() < 1e-12  # the vertices of the serial mesh
    # every point (interface and ghost vertices are in several pieces) carries its vertex's value
    assert np.abs(vals.reshape(len(pts), -1) - ref.reshape(mesh.n_vertices, -1)[gid]).max() <= 1e-8 * np.abs(ref).max()
    if name != "poisson_vr_voronoi_cube":
        return
    # the pieces as the mesh of a new run: every rank reads its own piece; one rank reads them whole
    p, again = mpirun({**case, "mesh": {"file": str(pvtu)}}, out="again")
    assert p.returncode == 0, p.stderr[-2000:]
    errors = json.loads((again / "results.json").read_text())["levels"][0]["errors"]
    one = polyfem.run({**CASES[name], "mesh": {"file": str(pvtu)}}, write=False)
    assert one.levels[0].mesh.n_cells == mesh.n_cells
    for key, value in serial.levels[0].errors.items():
        assert np.isclose(errors[key], value, rtol=1e-6, atol=1e-9), key
        assert np.isclose(one.levels[0].errors[key], value, rtol=1e-10, atol=1e-9), key


@needs_petsc
def test_two_ranks_write_xdmf_pieces_and_read_them_back(mpirun):
    """output.format: xdmf on two ranks: one grid and HDF5 file per rank and level, an index
    per level and the collection of the levels, opened by VTK's XDMF reader with the ghost
    cells known as such; a new run on two ranks reads its pieces from the index."""
    vtk = pytest.importorskip("vtkmodules.all")
    name = "poisson_vr_voronoi_cube"
    case = {**CASES[name], "name": "x", "solver": {"method": "petsc", "tol": 1e-12},
            "mesh": {**CASES[name]["mesh"], "levels": 2}, "output": {"format": "xdmf", "png": False, "plot": False}}
    p, out = mpirun(case)
    assert p.returncode == 0, p.stderr[-2000:]
    serial = polyfem.run({**CASES[name], "mesh": case["mesh"]}, write=False)
    labels = [f"x_level{i}_{lv.label}" for i, lv in enumerate(serial.levels)]
    assert sorted(f.name for f in out.iterdir()) == sorted(
        ["results.json", "x.xdmf"] + [f"{s}.xdmf" for s in labels]
        + [f"{s}_rank{r}.{e}" for s in labels for r in (0, 1) for e in ("xdmf", "h5")])
    assert "is read" not in p.stderr and "warning" not in p.stderr.lower()
    r = vtk.vtkXdmfReader()
    r.SetFileName(str(out / "x.xdmf"))
    r.UpdateInformation()
    assert list(r.GetOutputInformation(0).Get(vtk.vtkStreamingDemandDrivenPipeline.TIME_STEPS())) == [0.0, 1.0]
    r.UpdateTimeStep(1.0)
    blocks = r.GetOutputDataObject(0)
    assert blocks.GetNumberOfBlocks() == 2
    own, values = 0, []
    for b in range(2):
        grid = blocks.GetBlock(b)
        ghost = np.array([grid.GetCellGhostArray().GetValue(i) for i in range(grid.GetNumberOfCells())])
        own += int((ghost == 0).sum())
        sol = grid.GetPointData().GetArray("solution")
        gid = grid.GetPointData().GetArray("polyfem_gid")
        values += [(int(gid.GetValue(i)), sol.GetValue(i)) for i in range(grid.GetNumberOfPoints())]
    fine = serial.levels[1]
    assert own == fine.mesh.n_cells
    u = fine.point_fields()["solution"]
    assert max(abs(v - u[g]) for g, v in values) <= 1e-8 * np.abs(u).max()
    # the finest level's index as the mesh of a new run, every rank reading its own piece
    p, again = mpirun({**case, "mesh": {"file": str(out / f"{labels[1]}.xdmf")}}, out="again")
    assert p.returncode == 0, p.stderr[-2000:]
    got = json.loads((again / "results.json").read_text())["levels"][0]
    assert got["n_cells"] == fine.mesh.n_cells and "on 2 ranks" in got["solver"]
    for key, value in fine.errors.items():
        assert np.isclose(got["errors"][key], value, rtol=1e-6, atol=1e-9), key


@needs_petsc
def test_an_error_stops_every_rank_with_one_message(mpirun):
    case = {**CASES["poisson_vr_voronoi_cube"], "boundary": {"dirichlet": "none"}, "solver": {"method": "petsc"}}
    p, _ = mpirun(case, timeout=300)
    assert p.returncode != 0 and "no DoF has a Dirichlet condition" in p.stderr and "constraint: mean" in p.stderr
    assert "Traceback" not in p.stderr and p.stderr.count("the system is singular") == 1


@needs_petsc
def test_auto_pc_takes_hypre_on_vr_polyhedra_with_a_tenth_of_gamgs_iterations():
    """vr on Voronoi polyhedra couples all vertices of a cell (about 75 entries per row):
    GAMG's aggregation needs 60-100 CG iterations there, BoomerAMG about 10 (pyamg's
    classical AMG: 20-30)."""
    if not petsc_has("hypre"):
        pytest.skip("this PETSc has no hypre")
    case = {"problem": "poisson", "mesh": {"generate": "voronoi_cube", "levels": 1, "start_level": 2},
            "element": "vr", "exact": "sin(x)*exp(y)*z"}
    auto = polyfem.run({**case, "solver": {"method": "petsc", "tol": 1e-10}}, write=False).levels[0]
    gamg = polyfem.run({**case, "solver": {"method": "petsc", "pc": "gamg", "tol": 1e-10}}, write=False).levels[0]
    assert auto.solver == "petsc cg/hypre on 1 rank" and gamg.solver == "petsc cg/gamg on 1 rank"
    assert auto.iterations <= 15 and gamg.iterations >= 3 * auto.iterations, (auto.iterations, gamg.iterations)
    assert np.isclose(auto.errors["l2"], gamg.errors["l2"], rtol=1e-6)
