"""The mixed u–p formulation on PETSc (polyfem/problems/distributed_mixed.py): one rank in
this process and two ranks under mpirun give the serial displacement and pressure, and the
serial errors (the u–p energy, pressure_l2); the incompressible limit with its pinned
pressure; a volume change at ν = 1/2 refused on every rank."""

import importlib.util
import json

import numpy as np
import pytest

import polyfem

_missing = importlib.util.find_spec("petsc4py") is None or importlib.util.find_spec("mpi4py") is None
SOLENOIDAL = ["2*sin(pi*x)**2*sin(pi*y)*cos(pi*y)", "-2*sin(pi*x)*cos(pi*x)*sin(pi*y)**2"]


def needs_petsc(test):
    """The mpi marker (``python -m pytest -m mpi``), skipped without the mpi extra."""
    return pytest.mark.mpi(pytest.mark.skipif(_missing, reason="the mpi extra (petsc4py, mpi4py) is not installed")(test))


def _case(fam, element, nu, exact, level, **kw):
    return {"problem": "elasticity", "formulation": "mixed", "mesh": {"generate": fam, "levels": 1,
                                                                     "start_level": level},
            "element": element, "material": {"E": 1, "nu": nu}, "exact": exact, "rhs_mode": "consistent", **kw}


CASES = {
    "p2_triangles_compressible": _case("triangles", "p2", 0.3, ["sin(x)*cos(2*y)", "x*y*y"], 2),
    "vr2_voronoi_incompressible": _case("voronoi", {"name": "vr", "order": 2}, 0.5, SOLENOIDAL, 2, exact_pressure="0"),
    "p2_tets_nearly_incompressible": _case("tets", "p2", 0.4999, ["x*y*z", "y*y", "sin(z)*x"], 1),
    "vr2_hexes_bubbles": _case("hexes", {"name": "vr", "order": 2}, 0.45, ["x*y*z", "y*y", "sin(z)*x"], 1,
                               probes=[{"name": "p_mid", "at": [0.3, 0.6, 0.4], "field": "pressure"},
                                       {"name": "u_far", "at": [0.9, 0.2, 0.7]}]),
}


def _compare(got_errors, serial):
    assert set(got_errors) >= {"l2", "h1", "energy", "pressure_l2"}
    for k, v in serial.errors.items():
        assert np.isclose(got_errors[k], v, rtol=1e-6, atol=1e-12), (k, got_errors[k], v)


@needs_petsc
@pytest.mark.parametrize("name", list(CASES))
def test_one_rank_gives_the_serial_solution(name):
    serial = polyfem.run(CASES[name], write=False).levels[0]
    par = polyfem.run({**CASES[name], "solver": {"method": "petsc", "tol": 1e-12}}, write=False).levels[0]
    assert par.solver.startswith("petsc minres/fieldsplit (p-multigrid(gamg), jacobi) (u-p) on 1 rank")
    u, v = np.asarray(serial.u), np.asarray(par.u)
    assert np.abs(u - v).max() <= 1e-8 * np.abs(u).max()
    scale = max(np.abs(serial.pressure).max(), 1e-3)  # the incompressible case's exact pressure is 0
    assert np.abs(serial.pressure - par.pressure).max() <= 1e-6 * scale
    _compare(par.errors, serial)
    for k, v in serial.probes.items():
        assert np.allclose(par.probes[k], v, rtol=1e-6), k


@needs_petsc
def test_a_volume_change_at_nu_one_half_is_refused():
    case = _case("triangles", "p2", 0.5, ["x", "0"], 1, exact_pressure="0",
                 boundary={"dirichlet": "all"}, solver={"method": "petsc"})
    with pytest.raises(polyfem.SolverError, match="change the volume of the incompressible body"):
        polyfem.run(case, write=False)
    from polyfem.cases.runner import check_case

    with pytest.raises(polyfem.SolverError, match="change the volume"):  # validate rejects it too
        check_case(case)
    serial = {k: v for k, v in case.items() if k != "solver"}
    with pytest.raises(polyfem.SolverError, match="change the volume"):
        check_case(serial)


@needs_petsc
@pytest.mark.parametrize("name", list(CASES))
def test_two_ranks_give_the_serial_solution(mpirun, name):
    import meshio

    from polyfem.mesh.io import read_piece

    p, out = mpirun({**CASES[name], "name": name, "solver": {"method": "petsc", "tol": 1e-12},
                     "output": {"png": False, "plot": False}})
    assert p.returncode == 0, p.stderr[-2000:]
    got = json.loads((out / "results.json").read_text())["levels"][0]
    serial = polyfem.run(CASES[name], write=False).levels[0]
    assert "on 2 ranks" in got["solver"] and "(u-p)" in got["solver"]
    _compare(got["errors"], serial)
    assert set(got.get("probes", {})) == set(serial.probes)
    for k, v in serial.probes.items():  # found by the rank whose part holds them (the pressure too)
        assert np.allclose(got["probes"][k], v, rtol=1e-6), k
    # every rank's piece: the displacement and the pressure of the serial solution at its vertices
    pieces = sorted(out.glob("*_rank*.vtu"))
    assert len(pieces) == 2
    scale = max(np.abs(serial.pressure).max(), 1e-3)
    u_ref = np.asarray(serial.u)[serial.vertex_dofs]
    for piece in pieces:
        data = meshio.read(piece).point_data
        gid = read_piece(piece)[1]["polyfem_gid"].astype(int)
        assert np.abs(data["pressure"] - serial.pressure[gid]).max() <= 1e-6 * scale
        d = serial.mesh.dim
        assert np.abs(data["displacement"][:, :d] - u_ref[gid]).max() <= 1e-8 * np.abs(u_ref).max()
