"""Sweeps (``sweep:``) and overrides (``--set``): combinations, the combined table, failures
kept with their keys, and errors that name the combination."""

import csv
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

import polyfem
from polyfem import CaseError
from polyfem.cases.sweep import children, combinations, set_key
from polyfem.results import SweepResult

CASES = Path(__file__).resolve().parents[2] / "cases"


def _sweep_case(**sweep):
    c = yaml.safe_load((CASES / "cantilever_nu_sweep.yaml").read_text())
    c.pop("output")
    c.pop("sweep_exclude")
    c["mesh"]["levels"] = 2
    c["sweep"] = sweep
    return c


def test_set_key_and_combinations():
    d = {"element": "vr", "material": {"E": 1}}
    assert set_key(d, "material.nu", 0.3) == {"element": "vr", "material": {"E": 1, "nu": 0.3}}
    assert set_key(d, "element.order", 2)["element"] == {"name": "vr", "order": 2}
    assert d == {"element": "vr", "material": {"E": 1}}  # not modified
    assert combinations({"a": [1, 2], "b": ["x", "y", "z"]})[4] == {"a": 2, "b": "y"}
    with pytest.raises(CaseError, match="sweep.a: a non-empty list"):
        combinations({"a": 3})


def test_nu_sweep_shows_linear_locking_and_quadratic_accuracy(tmp_path):
    r = polyfem.run(_sweep_case(**{"constants.nu0": [0.3, 0.4999], "element": ["vr", {"name": "vr", "order": 2}]}),
                    outdir=tmp_path)
    assert isinstance(r, SweepResult) and len(r.runs) == 4 and not r.failed
    finest = {(row["constants.nu0"], row["element"]): row["tip_ratio"] for row in r.rows() if row["level"].endswith("_1")}
    assert finest[("0.3", "vr(order=2)")] == pytest.approx(1, abs=1e-3)
    assert finest[("0.4999", "vr(order=2)")] == pytest.approx(1, abs=1e-3)  # no locking
    assert finest[("0.4999", "vr")] < 0.5 * finest[("0.3", "vr")]  # volumetric locking
    rows = list(csv.DictReader((tmp_path / "sweep.csv").open()))
    assert len(rows) == 8 and {"constants.nu0", "element", "level", "n_dofs", "tip_y", "tip_ratio"} <= set(rows[0])
    assert (tmp_path / "sweep.md").read_text().startswith("# cantilever_nu_sweep")
    assert (tmp_path / "sweep_tip_ratio.png").stat().st_size > 1000


def test_failed_combination_is_kept_with_its_keys():
    r = polyfem.run(_sweep_case(element=["vr", "p1"]))
    assert [run.values["element"] for run in r.failed] == ["p1"]
    assert "needs a triangle mesh" in r.failed[0].error
    assert r.runs[0].result is not None and r.runs[0].result.levels


@pytest.mark.parametrize("sweep, match", [
    ({"material.nuu": [0.3]}, r"sweep combination material.nuu=0.3: material.nuu: unknown key; did you mean 'nu'"),
    ({"constants.nu0": [0.3, 0.6]}, r"sweep combination constants.nu0=0.6: [\s\S]*material.nu: Poisson's ratio must lie in"),
    ({"element": []}, r"sweep.element: a non-empty list"),
])
def test_bad_sweeps_name_the_combination(sweep, match):
    with pytest.raises(CaseError, match=match):
        polyfem.cases.parse_case(_sweep_case(**sweep))


def test_sweep_exclude_drops_combinations_and_names_bad_entries():
    c = _sweep_case(**{"constants.nu0": [0.3, 0.5], "formulation": ["displacement", "mixed"],
                       "element": [{"name": "vr", "order": 2}]})
    with pytest.raises(CaseError, match=r"constants.nu0=0.5, formulation=displacement[\s\S]*nu = 0.5"):
        polyfem.cases.parse_case(c)  # ν = 1/2 exists only for the mixed formulation
    c["sweep_exclude"] = [{"formulation": "displacement", "constants.nu0": 0.5}]
    case = polyfem.cases.parse_case(c)
    assert [v for v, _ in children(case.raw)] == [
        {"constants.nu0": 0.3, "formulation": "displacement", "element": {"name": "vr", "order": 2}},
        {"constants.nu0": 0.3, "formulation": "mixed", "element": {"name": "vr", "order": 2}},
        {"constants.nu0": 0.5, "formulation": "mixed", "element": {"name": "vr", "order": 2}}]
    for bad, match in (([{"formulaton": "mixed"}], r"sweep_exclude\[0\].formulaton: not a swept key; did you mean "
                                                    "'formulation'"),
                       ([{"formulation": "mixd"}], r"sweep_exclude\[0\].formulation: 'mixd' is not one of"),
                       ({"formulation": "mixed"}, "sweep_exclude: a list"),
                       ([{"constants.nu0": 0.3}, {"constants.nu0": 0.5}], "excludes every combination")):
        with pytest.raises(CaseError, match=match):
            polyfem.cases.parse_case({**c, "sweep_exclude": bad})
    no_sweep = {k: v for k, v in c.items() if k != "sweep"}
    with pytest.raises(CaseError, match="sweep_exclude: goes with sweep"):
        polyfem.cases.parse_case(no_sweep)


def test_cli_set_overrides_and_validate(tmp_path):
    case = CASES / "cantilever_timoshenko.yaml"
    cmd = [sys.executable, "-m", "polyfem"]
    p = subprocess.run(cmd + ["run", str(case), "-q", "-o", str(tmp_path), "--set", "mesh.levels=2",
                              "--set", "element={name: vr, order: 1}", "--set", "output.png=false"],
                       capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    assert "element vr, 2 level(s)" in p.stdout
    v = subprocess.run(cmd + ["validate", str(case), "--set", "material.plane=stres"], capture_output=True, text=True)
    assert v.returncode == 2 and "material.plane" in v.stderr and "Traceback" not in v.stderr
    v = subprocess.run(cmd + ["validate", str(case), "--set", "material.nu"], capture_output=True, text=True)
    assert v.returncode == 2 and "expected KEY=VALUE" in v.stderr
    s = subprocess.run(cmd + ["run", str(case), "-q", "-o", str(tmp_path / "s"), "--set", "mesh.levels=1",
                              "--set", "sweep={element: [vr, p1]}"], capture_output=True, text=True)
    assert s.returncode == 1 and "sweep combination element=p1" in s.stderr and "2 combination(s), 1 solved" in s.stdout
