"""formulation: mixed (u–p): convergence on manufactured solutions, robustness in λ,
ν = 1/2, agreement of the saddle-point solvers, refused inputs."""

from pathlib import Path

import numpy as np
import pytest
import yaml

import polyfem
from polyfem.cases.schema import parse_case
from polyfem.errors import CaseError, SolverError
from polyfem.mesh.generate import generate
from polyfem import mixed
from polyfem.mixed import divergence, pressure_mass
from polyfem.problems import BoundaryPart, Elasticity

VR2 = {"name": "vr", "order": 2}
CASES = Path(__file__).resolve().parents[2] / "cases"
# a divergence-free displacement (the curl of ψ = sin²(πx) sin²(πy)/π) vanishing on the boundary:
# its pressure λ div u is 0, so the mixed error must not depend on λ
SOLENOIDAL = ["2*sin(pi*x)**2*sin(pi*y)*cos(pi*y)", "-2*sin(pi*x)*cos(pi*x)*sin(pi*y)**2"]


def _case(fam, element, nu, exact, levels=4, **kw):
    return {"problem": "elasticity", "formulation": kw.pop("formulation", "mixed"), "mesh": {"generate": fam, "levels": levels},
            "element": element, "material": {"E": 1, "nu": nu}, "exact": exact, "rhs_mode": "consistent", **kw}


@pytest.mark.parametrize("fam,element", [("triangles", "p2"), ("voronoi", VR2), ("quads", VR2)])
def test_errors_do_not_depend_on_lambda(fam, element):
    """The volumetric locking test: with a solenoidal solution the mixed errors at ν = 0.4999
    stay those at ν = 0.3 (within 35 % on the coarsest mesh, 10 % on the finest), where the
    displacement formulation of linear vr loses a factor 275 at the finest level; the rates
    are the quadratic ones (L2 3, H1 2)."""
    r3 = polyfem.run(_case(fam, element, 0.3, SOLENOIDAL))
    r5 = polyfem.run(_case(fam, element, 0.4999, SOLENOIDAL))
    ratios = [b.errors["l2"] / a.errors["l2"] for a, b in zip(r3.levels, r5.levels)]
    assert max(ratios) < 1.35 and ratios[-1] < 1.1
    assert all(b.errors["h1"] == pytest.approx(a.errors["h1"], rel=0.03) for a, b in zip(r3.levels, r5.levels))
    assert r5.rates("l2")[-1] > 2.7 and r5.rates("h1")[-1] > 1.8


def test_the_displacement_formulation_of_linear_vr_locks():
    """The contrast of the test above: linear vr's L2 error at ν = 0.4999 is far above ν = 0.3's."""
    case = _case("voronoi", "vr", 0.3, SOLENOIDAL, levels=3, formulation="displacement")
    r3 = polyfem.run(case)
    r5 = polyfem.run({**case, "material": {"E": 1, "nu": 0.4999}})
    assert r5.levels[-1].errors["l2"] > 30 * r3.levels[-1].errors["l2"]


def test_pressure_converges_on_a_compressible_solution():
    """u not divergence-free, ν = 0.3: p_h → λ div u at rate 2 (nodal, P1), u at rates 3 / 2."""
    r = polyfem.run(_case("triangles", "p2", 0.3, ["sin(x)*cos(2*y)", "x*y*y"]))
    assert r.rates("pressure_l2")[-1] > 1.8
    assert r.rates("l2")[-1] > 2.7 and r.rates("h1")[-1] > 1.8
    assert r.material["formulation"] == "mixed"


def test_mixed_and_displacement_agree_for_a_compressible_material():
    """At ν = 0.3 both formulations converge to the same tip deflection of the cantilever."""
    m = generate("quads", 0, n=8, domain={"box": [[0, -1], [8, 1]]})
    el = polyfem.get_element("vr", m, order=2)
    bc = dict(dirichlet=[BoundaryPart("x < 1e-9", [0, 0])], neumann=[BoundaryPart("x > 8 - 1e-9", [0, -1e-3])])
    a = Elasticity(E=1, nu=0.3, **bc).solve(m, el)
    b = Elasticity(E=1, nu=0.3, formulation="mixed", **bc).solve(m, el)
    tip = np.argmin(np.linalg.norm(a.dof_positions - [8, 0], axis=1))
    assert b.u[tip, 1] == pytest.approx(a.u[tip, 1], rel=2e-3)
    assert b.n_dofs == a.n_dofs + m.n_vertices  # displacement and pressure unknowns


def _clamped_square(nu, solver="auto"):
    m = generate("voronoi", 1)
    prob = Elasticity(E=1, nu=nu, formulation="mixed", body_force=["sin(3*y)", "x*x"])
    return m, prob.solve(m, polyfem.get_element("vr", m, order=2), solver=solver)


def test_incompressible_limit_is_continuous_and_the_pressure_has_zero_mean():
    """ν = 1/2 exactly (λ = inf): the clamped square's pressure is fixed up to a constant,
    pinned and shifted to zero mean; u is the limit of the ν → 1/2 solutions."""
    m, s5 = _clamped_square(0.5)
    _, s4 = _clamped_square(0.5 - 1e-9)
    assert np.abs(s5.u - s4.u).max() < 1e-6 * np.abs(s5.u).max()
    p = s5.info["pressure"]
    assert abs(p.mean()) < 0.2 * np.abs(p).max()
    P = s5.info["pressure_space"]
    M = pressure_mass(m, polyfem.get_element("vr", m, order=2), P)
    assert abs(np.ones(P.n) @ (M @ p)) < 1e-10 * np.abs(p).max()
    # the discrete divergence vanishes: B u = 0 (incompressible)
    B = divergence(m, polyfem.get_element("vr", m, order=2), P)
    assert np.abs(B @ s5.u.ravel()).max() < 1e-10 * np.abs(s5.u).max()


@pytest.mark.parametrize("solver", ["superlu", "cholmod", "amg"])
def test_saddle_point_solvers_agree(solver):
    if solver == "cholmod":
        pytest.importorskip("sksparse.cholmod")
    _, ref = _clamped_square(0.4999, "superlu")
    _, s = _clamped_square(0.4999, solver)
    assert np.abs(s.u - ref.u).max() < 1e-6 * np.abs(ref.u).max()
    assert np.abs(s.info["pressure"] - ref.info["pressure"]).max() < 1e-5 * np.abs(ref.info["pressure"]).max()
    if solver != "superlu":  # FGMRES with the block preconditioner
        assert s.info["iterations"] < 150


def test_saddle_iterations_do_not_grow_with_lambda_or_the_mesh():
    """Block preconditioning with the scaled pressure mass: the FGMRES count is bounded in
    ν and in h for the stable pair."""
    its = {}
    for n in (8, 16):
        m = generate("quads", 0, n=n, domain={"quad": [[0, 0], [48, 44], [48, 60], [0, 44]]})
        el = polyfem.get_element("vr", m, order=2)
        for nu in (0.3, 0.5):
            prob = Elasticity(E=250, nu=nu, formulation="mixed", dirichlet=[BoundaryPart("x < 1e-9", [0, 0])],
                              neumann=[BoundaryPart("x > 48 - 1e-9", [0, 100 / 16])])
            its[n, nu] = prob.solve(m, el, solver="amg").info["iterations"]
    assert max(its.values()) < 150
    assert its[16, 0.5] < 1.5 * its[8, 0.5]


def test_3d_mixed_on_hexahedra_and_tetrahedra():
    """A clamped 3D bar under a shear load at ν = 1/2: vr order 2 on hexahedra and P2 on
    tetrahedra agree to a few per cent, and both solvers give the same answer."""
    tips = {}
    for fam, el in (("hexes", VR2), ("tets", "p2")):
        m = generate(fam, 0, n=3, domain={"box": [[0, 0, 0], [1, 1, 4]]})
        e = polyfem.get_element(el, m) if isinstance(el, str) else polyfem.get_element("vr", m, order=2)
        prob = Elasticity(E=1, nu=0.5, formulation="mixed", dirichlet=[BoundaryPart("z < 1e-9", [0, 0, 0])],
                          neumann=[BoundaryPart("z > 4 - 1e-9", [0, 0.01, 0])])
        a = prob.solve(m, e, solver="superlu")
        b = prob.solve(m, e, solver="amg")
        assert np.abs(a.u - b.u).max() < 1e-6 * np.abs(a.u).max()
        tips[fam] = a.u[:, 1].max()
    assert tips["hexes"] == pytest.approx(tips["tets"], rel=0.05)


def test_volume_changing_boundary_data_at_nu_one_half_is_refused():
    m = generate("quads", 1)
    prob = Elasticity(E=1, nu=0.5, formulation="mixed", dirichlet=[BoundaryPart(None, ["0.1*x", "0"])])
    with pytest.raises(SolverError, match="change the volume"):
        prob.solve(m, polyfem.get_element("vr", m, order=2))


def test_refused_inputs():
    with pytest.raises(CaseError, match="formulation must be"):
        Elasticity(E=1, nu=0.3, formulation="mixd")
    with pytest.raises(CaseError, match="pressure of an incompressible"):
        Elasticity(E=1, nu=0.5, formulation="mixed", exact=["x", "0"])
    with pytest.raises(CaseError, match="differs from lambda div u"):
        Elasticity(E=1, nu=0.3, formulation="mixed", exact=["x*x", "0"], exact_pressure="0")
    with pytest.raises(CaseError, match="exact_pressure: goes with an exact displacement"):
        Elasticity(E=1, nu=0.3, body_force=["x*x", "0"], exact_pressure="0")
    with pytest.raises(CaseError, match="nu = 0.5 needs plane stress or formulation: mixed"):
        Elasticity(E=1, nu=0.5)
    m = generate("voronoi", 0)
    with pytest.raises(CaseError, match="no order-2 pair"):
        Elasticity(E=1, nu=0.3, formulation="mixed").solve(m, "vr")


@pytest.mark.parametrize("change,message", [
    ({"element": "vr"}, "element 'vr' \\(linear\\) has no order-2 pair"),
    ({"element": "diamond"}, "element 'diamond' \\(linear\\) has no order-2 pair"),
    ({"formulation": "mixd"}, "formulation: must be 'displacement' or 'mixed'"),
    ({"exact": ["x", "0"]}, "pressure of an incompressible"),
    ({"problem": "poisson", "material": None, "exact": "x"}, "formulation does not apply to problem poisson \\(a key of elasticity"),
    ({"formulation": "displacement", "bubbles": True, "material": {"E": 1, "nu": 0.3}}, "bubbles: enrich"),
    ({"bubbles": "often"}, "bubbles"),
])
def test_yaml_errors_name_the_key(change, message):
    case = {"problem": "elasticity", "formulation": "mixed", "mesh": {"generate": "voronoi", "levels": 1},
            "element": VR2, "material": {"E": 1, "nu": 0.5}}
    case.update(change)
    case = {k: v for k, v in case.items() if v is not None}
    from polyfem.cases.schema import parse_case
    with pytest.raises(CaseError, match=message):
        parse_case(case)


def test_pressure_probe_on_the_incompressible_cantilever():
    """probes with field: pressure read the pressure (P1 on the displacement's simplices):
    p = ν σxx = −ν P (L − x) y / I = −375 at (12, 3) for ν = 1/2."""
    c = yaml.safe_load((CASES / "cantilever_nu_sweep.yaml").read_text())
    for k in ("sweep", "sweep_exclude", "output"):
        c.pop(k)
    c.update(formulation="mixed", element=VR2)
    c["constants"]["nu0"] = 0.5
    c["mesh"]["generate"] = "voronoi"
    c["probes"].append({"name": "p", "at": [12, 3], "field": "pressure"})
    r = polyfem.run(c)
    assert r.levels[-1].probes["p"] == pytest.approx(-375.0, rel=1e-3)
    assert isinstance(r.levels[-1].probes["tip"], list)
    assert r.rates("pressure_l2")[-1] > 1.8
    with pytest.raises(CaseError, match="pressure is a field of formulation: mixed"):
        parse_case({**c, "formulation": "displacement", "exact_pressure": None,
                    "constants": {**c["constants"], "nu0": 0.3}})


def test_outputs_carry_the_pressure(tmp_path):
    """VTU: the pressure at the vertices and on the quadratic simplices, its cell mean with
    the stresses; results.json: the formulation, λ null at ν = 1/2."""
    import json

    import meshio

    c = yaml.safe_load((CASES / "cook_membrane_mixed.yaml").read_text())
    for k in ("sweep", "output"):
        c.pop(k)
    c["mesh"]["levels"] = 1
    r = polyfem.run(c, outdir=tmp_path)
    lv = r.levels[0]
    m = meshio.read(tmp_path / f"{r.name}_level0_{lv.label}.vtu")
    assert np.allclose(m.point_data["pressure"], lv.pressure)
    assert "pressure" in m.cell_data and "von_mises" in m.cell_data
    q = meshio.read(tmp_path / f"{r.name}_level0_{lv.label}_quadratic.vtu")
    assert q.point_data["pressure"].shape == (len(q.points),)
    assert abs(q.point_data["pressure"]).max() == pytest.approx(abs(lv.pressure).max(), rel=1e-12)
    mat = json.loads((tmp_path / "results.json").read_text())["material"]
    assert mat["formulation"] == "mixed" and mat["lambda"] is None
    assert mat["bubbles"] is False  # a planar mesh: the default leaves them out


def test_clamped_incompressible_manufactured_solution():
    """ν = 1/2, the whole boundary clamped: a solenoidal u with the pressure p = x + y (mean
    1): p_h is shifted to the exact mean, so pressure_l2 converges (rate about 2)."""
    case = _case("triangles", "p2", 0.5, SOLENOIDAL, levels=3, exact_pressure="x + y")
    r = polyfem.run(case)
    assert r.rates("pressure_l2")[-1] > 1.7
    assert r.rates("h1")[-1] > 1.8
    assert r.levels[-1].errors["pressure_l2"] < 0.02


def test_spurious_corner_modes_of_truncated_cubes():
    """Truncated cubes, clamped, ν = 1/2: without bubbles the pair has eight zero pressure
    modes (docs/locking.md). SuperLU refuses the singular system, naming the cause; the
    iteration (FGMRES) solves the consistent system: a gravity-like load is carried by the pressure alone
    (u = 0, p = z + const, here ±1/2). With the cell bubbles (the default on volume meshes)
    the system is regular and SuperLU gives the same answer."""
    m = generate("truncated", 1)
    el = polyfem.get_element("vr", m, order=2)
    plain = Elasticity(E=1, nu=0.5, formulation="mixed", body_force=["0", "0", "-1"], bubbles=False)
    with pytest.raises(SolverError, match="spurious modes"):
        plain.solve(m, el, solver="superlu")
    s = plain.solve(m, el, solver="amg")
    assert np.abs(s.u).max() < 1e-8
    assert np.abs(s.info["pressure"]).max() == pytest.approx(0.5, rel=1e-6)
    enriched = Elasticity(E=1, nu=0.5, formulation="mixed", body_force=["0", "0", "-1"])
    s = enriched.solve(m, el, solver="superlu")
    assert np.abs(s.u).max() < 1e-12 and np.abs(s.info["bubbles"]).max() < 1e-12
    assert s.info["bubbles"].shape == (mixed.cell_bubbles(m, el).n, 3)
    assert np.abs(s.info["pressure"]).max() == pytest.approx(0.5, rel=1e-9)


def test_bubbles_agree_across_solvers_and_lower_the_iterations():
    """A clamped hexahedral cube under a body force at ν = 1/2: with and without bubbles,
    SuperLU and the iteration agree; the bubbles remove the weak corner modes, and the
    iteration needs fewer steps."""
    m = generate("hexes", 1)
    el = polyfem.get_element("vr", m, order=2)
    its = {}
    for bub in (False, True):
        prob = Elasticity(E=1, nu=0.5, formulation="mixed", body_force=["sin(3*y)", "x*z", "-1"], bubbles=bub)
        # without bubbles the weak corner modes make the system ill-conditioned: the
        # iteration's residual must be well below the difference asked
        a, b = prob.solve(m, el, solver="superlu"), prob.solve(m, el, solver="amg", tol=1e-12)
        assert np.abs(a.u - b.u).max() < 1e-7 * np.abs(a.u).max()
        its[bub] = b.info["iterations"]
    assert its[True] < its[False]


def test_the_iteration_reaches_the_tolerance_near_incompressibility():
    """A manufactured solution at ν = 0.4999 makes the pressure 10³× the displacement;
    the iteration must still reach its tolerance on the true residual and agree with the
    direct solve."""
    m = generate("voronoi", 2)
    el = polyfem.get_element("vr", m, order=2)
    prob = Elasticity(E=1, nu=0.4999, formulation="mixed", exact=["sin(2*x)*y*(1-y)", "cos(x)*y"])
    a, b = prob.solve(m, el, solver="superlu"), prob.solve(m, el, solver="amg")
    assert np.abs(a.u - b.u).max() < 1e-6 * np.abs(a.u).max()
    assert np.abs(a.info["pressure"] - b.info["pressure"]).max() < 1e-6 * np.abs(a.info["pressure"]).max()


def test_bubbles_keyword_is_checked():
    with pytest.raises(CaseError, match="formulation: mixed"):
        Elasticity(E=1, nu=0.3, bubbles=True)
    with pytest.raises(CaseError, match="true or false"):
        Elasticity(E=1, nu=0.3, formulation="mixed", bubbles="yes")
