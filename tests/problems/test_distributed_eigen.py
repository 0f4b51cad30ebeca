"""Distributed eigenproblems on SLEPc (polyfem/problems/distributed_eigen.py): one rank in
this process and two ranks under mpirun give the serial eigenvalues, M-orthonormal modes,
and the analytic comparison of the unit sphere and the unit ball."""

import importlib.util
import json

import numpy as np
import pytest

import polyfem
from polyfem.assembly import mass
from polyfem.elements.base import ElementSpec

_missing = any(importlib.util.find_spec(m) is None for m in ("petsc4py", "mpi4py", "slepc4py"))


def needs_slepc(test):
    """The mpi marker (``python -m pytest -m mpi``), skipped without the mpi extra."""
    return pytest.mark.mpi(pytest.mark.skipif(_missing, reason="the mpi extra (petsc4py, slepc4py) is not "
                                                               "installed")(test))


CASES = {
    "sphere_vr": {"problem": "eigen", "mesh": {"generate": "sphere_hexagons", "levels": 1, "start_level": 1},
                  "element": {"name": "vr", "virtual_vertex": "area"}, "n_eigen": 16, "mass": "lumped"},
    "ball_diamond": {"problem": "eigen", "mesh": {"generate": "ball_hexes", "levels": 1, "start_level": 1},
                     "element": "diamond", "boundary": {"dirichlet": "all"}, "n_eigen": 10},
    "square_p2": {"problem": "eigen", "mesh": {"generate": "triangles", "levels": 1, "start_level": 2},
                  "element": "p2", "boundary": {"dirichlet": "all"}, "n_eigen": 6},
}


@needs_slepc
@pytest.mark.parametrize("name", list(CASES))
def test_one_rank_gives_the_serial_eigenpairs(name):
    case = CASES[name]
    serial = polyfem.run(case, write=False).levels[0]
    par = polyfem.run({**case, "solver": {"method": "petsc", "tol": 1e-10}}, write=False).levels[0]
    assert par.solver.startswith("slepc krylovschur/sinvert (cg/gamg) on 1 rank")
    assert np.allclose(par.eigenvalues, serial.eigenvalues, rtol=1e-8, atol=1e-10)
    assert par.analytic == serial.analytic and par.analytic_kind == serial.analytic_kind
    for k, v in serial.errors.items():
        assert np.isclose(par.errors[k], v, rtol=1e-6, atol=1e-12), k
    # the modes are M-orthonormal and zero on the Dirichlet boundary
    spec = case["element"]
    spec = ElementSpec(spec) if isinstance(spec, str) else ElementSpec(spec["name"], **{k: v for k, v in spec.items()
                                                                                       if k != "name"})
    M = mass(par.mesh, spec, lumped=case.get("mass", "lumped") == "lumped" and spec.name != "p2")
    V = par.modes
    assert np.allclose(V.T @ (M @ V), np.eye(V.shape[1]), atol=1e-7)
    if "boundary" in case:
        assert np.abs(V[np.isin(np.arange(len(V)), par.mesh.boundary_vertices)]).max() == 0.0


@needs_slepc
@pytest.mark.parametrize("name", list(CASES))
def test_two_ranks_give_the_serial_eigenvalues(mpirun, name):
    p, out = mpirun({**CASES[name], "name": name, "solver": {"method": "petsc", "tol": 1e-10},
                     "output": {"png": False, "plot": False}})
    assert p.returncode == 0, p.stderr[-2000:]
    got = json.loads((out / "results.json").read_text())["levels"][0]
    serial = polyfem.run(CASES[name], write=False).levels[0]
    assert "on 2 ranks" in got["solver"]
    assert np.allclose(got["eigenvalues"], serial.eigenvalues, rtol=1e-8, atol=1e-10)
    for k, v in serial.errors.items():
        assert np.isclose(got["errors"][k], v, rtol=1e-6, atol=1e-12), k
    assert got["n_cells"] == serial.mesh.n_cells
    # each rank's piece carries the modes at its vertices: |mode| agrees with the serial one
    # (an eigenvector's sign is arbitrary; a simple eigenvalue's mode is unique up to it)
    from polyfem.mesh.io import read_piece

    simple = [i for i in range(len(serial.eigenvalues))
              if all(abs(serial.eigenvalues[i] - serial.eigenvalues[j]) > 1e-6 * max(1.0, abs(serial.eigenvalues[i]))
                     for j in range(len(serial.eigenvalues)) if j != i)]
    assert simple  # the first (lowest) is simple on all three meshes
    import meshio

    for piece in sorted(out.glob("*_rank*.vtu")):
        data = meshio.read(piece).point_data
        _, pd, _ = read_piece(piece)
        gid = pd["polyfem_gid"].astype(int)
        for i in simple[:3]:
            if f"mode_{i}" in data:
                ref = serial.point_fields()[f"mode_{i}"][gid]
                assert np.allclose(np.abs(data[f"mode_{i}"]), np.abs(ref), atol=1e-6 * np.abs(ref).max())


@needs_slepc
def test_bad_solver_settings_are_named():
    case = {**CASES["sphere_vr"], "solver": {"method": "petsc", "petsc_options": "-eps_type nosuch"}}
    with pytest.raises(polyfem.SolverError, match="solver.petsc_options: PETSc refused '-eps_type nosuch'"):
        polyfem.run(case, write=False)
    case["solver"] = {"method": "petsc", "pc": "nosuchpc"}
    with pytest.raises(polyfem.SolverError, match="no 'cg'/'nosuchpc' for the inner solves"):
        polyfem.run(case, write=False)
    ok = polyfem.run({**case, "solver": {"method": "petsc"}}, write=False)  # nothing left in PETSc's options
    assert ok.levels[0].solver.startswith("slepc krylovschur")
