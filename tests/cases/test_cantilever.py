"""Timoshenko's cantilever (cases/cantilever_timoshenko.yaml): plane stress and strain tip
deflections and the rates of linear and quadratic elements."""

from pathlib import Path

import numpy as np
import pytest
import yaml

import polyfem

CASE = Path(__file__).resolve().parents[2] / "cases" / "cantilever_timoshenko.yaml"
TIP_STRESS, TIP_STRAIN = 8.900e-3, 8.138e-3  # uy(48, 0), Timoshenko & Goodier


def _case(**over):
    c = yaml.safe_load(CASE.read_text())
    c.pop("output")
    for k, v in over.items():
        c[k] = v if not isinstance(v, dict) or k not in c else {**c[k], **v}
    return c


def _tip(level):
    d = np.linalg.norm(level.dof_positions - [48.0, 0.0], axis=1)
    assert d.min() < 1e-9, "the tip is a node of these meshes"
    return level.u[d.argmin(), 1]


@pytest.mark.parametrize("family, element, l2, h1", [
    ("triangles", "p1", 1.7, 1.0), ("quads", "vr", 1.8, 1.0),
    ("triangles", "p2", 3.3, 1.95), ("quads", {"name": "vr", "order": 2}, 3.3, 1.95),
])
def test_plane_stress_tip_and_rates(family, element, l2, h1):
    r = polyfem.run(_case(element=element, mesh={"generate": family, "levels": 3}))
    assert r.material["law"] == "plane stress"
    tips = [_tip(lv) / TIP_STRESS for lv in r.levels]
    assert r.rates("l2")[-1] > l2 and r.rates("h1")[-1] > h1
    assert r.rates("energy")[-1] > h1 - 0.1  # the energy norm converges as the H1 seminorm
    if "2" in str(element):  # quadratic: converged to 4 digits at 8 x 32 cells
        assert tips[-1] == pytest.approx(1.0, abs=2e-4)
    else:  # linear: approaches from below (too stiff in bending)
        assert tips[0] < tips[1] < tips[2] < 1.0 and tips[-1] > 0.96


def test_plane_strain_tip():
    # the plane strain solution is the plane stress one with E/(1 − ν²) and ν/(1 − ν)
    c = _case(element={"name": "vr", "order": 2}, mesh={"levels": 2},
              constants={"P": 1000, "L": 48, "D": 12, "E0": 3.0e7, "nu0": 0.3, "I": "D^3/12",
                         "E": "E0/(1 - nu0^2)", "nu": "nu0/(1 - nu0)"},
              material={"E": 3.0e7, "nu": 0.3, "plane": "strain"})
    r = polyfem.run(c)
    assert r.material["law"] == "plane strain"
    assert r.levels[-1].errors["l2"] < 1e-3 * np.abs(r.levels[-1].u).max()
    assert _tip(r.levels[-1]) == pytest.approx(TIP_STRAIN, rel=5e-4)


def test_tip_probe_on_voronoi_cells(tmp_path):
    import json

    from polyfem.report import write_outputs

    c = _case(mesh={"generate": "voronoi", "levels": 2}, probes=[{"name": "tip", "at": [48, 0]}],
              output={"dir": str(tmp_path), "png": False, "plot": False, "vtu": False})
    r = polyfem.run(c)
    tip = r.levels[-1].probes["tip"]
    assert isinstance(tip, list) and tip[1] == pytest.approx(TIP_STRESS, rel=2e-4)
    assert "tip_y" in r.table().splitlines()[0]
    write_outputs(r, tmp_path, overwrite=True)  # a second write replaces the run's files
    data = json.loads(next(tmp_path.glob("*.json")).read_text())
    assert data["levels"][-1]["probes"]["tip"][1] == pytest.approx(tip[1]) and data["material"]["law"] == "plane stress"


@pytest.mark.parametrize("probes, match", [
    ([{"name": "tip", "at": [49, 0]}], r"probes\[0\].at: \[49.0, 0.0\] is outside the domain"),
    ([{"name": "tip", "at": [48, 0, 0]}], r"probes\[0\].at: a point of the 2D mesh"),
    ([{"name": "tip", "at": [48, 0], "field": "solution"}], r"probes\[0\].field: problem elasticity has the field"),
    ([{"name": "a", "at": [1, 0]}, {"name": "a", "at": [2, 0]}], r"probes\[1\].name: 'a' is used twice"),
    ([{"name": "2x", "at": [1, 0]}], "identifier"),
])
def test_bad_probes_are_named(probes, match):
    from polyfem import CaseError
    from polyfem.cases import parse_case

    with pytest.raises(CaseError, match=match):
        parse_case(_case(probes=probes))


def test_nu_sweep_with_both_formulations_up_to_one_half():
    """cases/cantilever_nu_sweep.yaml, one case: the displacement formulation of vr and
    diamond locks as ν → 1/2, vr order 2 does not, and the u–p formulation's tip ratio is 1
    to 1e-4 for ν from 0.3 to 1/2 exactly, its energy error not growing as ν → 1/2;
    sweep_exclude drops the combinations that do not exist."""
    c = yaml.safe_load((CASE.parent / "cantilever_nu_sweep.yaml").read_text())
    c.pop("output")  # nothing written
    sweep = polyfem.run(c)
    assert not sweep.failed and len(sweep.runs) == 34
    tip, energy = {}, {}
    for r in sweep.runs:
        lv = r.result.levels[-1]
        v = r.values
        key = (str(v["element"]), v["mesh.generate"], v["formulation"])
        tip[key + (v["constants.nu0"],)] = lv.probes["tip"][1] / r.result.case.probes[0].reference[1]
        if v["formulation"] == "mixed":
            energy.setdefault(key, []).append(lv.errors["energy"])
    for (el, fam, form, nu), ratio in tip.items():
        if form == "mixed" or "order" in el:
            assert ratio == pytest.approx(1.0, abs=1e-4), (el, fam, form, nu)
    assert tip[("vr", "quads", "displacement", 0.4999)] == pytest.approx(0.261, abs=2e-3)
    assert tip[("diamond", "voronoi", "displacement", 0.4999)] == pytest.approx(0.692, abs=2e-3)
    assert {nu for (_, _, form, nu) in tip if form == "mixed"} == {0.3, 0.49, 0.499, 0.4999, 0.5}
    for key, e in energy.items():
        assert max(e) < 1.5 * min(e), key
