"""Cook's membrane (cases/cook_membrane*.yaml): the plane-stress reference values and the
locking contrast of linear and quadratic elements at ν = 0.4999."""

from pathlib import Path

import pytest
import yaml

import polyfem

CASES = Path(__file__).resolve().parents[2] / "cases"
MID_STRESS = 23.96  # uy(48, 52), plane stress, E = 1, ν = 1/3, F = 1
CORNER_STRAIN = 7.77  # uy(48, 60), plane strain, E = 250, ν = 0.4999, F = 100


def _run(case, family, element, n, **mesh):
    c = yaml.safe_load((CASES / f"{case}.yaml").read_text())
    c.pop("output")
    c["mesh"] = {**c["mesh"], "generate": family, "n": n, "levels": 1, "seed": 1, **mesh}
    c["element"] = element
    return polyfem.run(c).levels[0].probes


VR2 = {"name": "vr", "order": 2}


@pytest.mark.parametrize("family, element, rel", [("triangles", "p2", 1e-3), ("quads", VR2, 2e-3),
                                                   ("voronoi", VR2, 2e-3)])
def test_plane_stress_mid_edge(family, element, rel):
    assert _run("cook_membrane", family, element, 16)["mid"][1] == pytest.approx(MID_STRESS, rel=rel)


@pytest.mark.parametrize("family, element, mesh, lo, hi", [
    ("triangles", "p2", {}, 0.99, 1.0), ("quads", VR2, {}, 0.985, 1.0),
    ("triangles", "p1", {"pattern": "diagonal"}, 0.25, 0.35), ("quads", "vr", {}, 0.3, 0.4),
])
def test_nearly_incompressible_locking_contrast(family, element, mesh, lo, hi):
    # 32 x 32 cells: quadratic elements within 1.5 % of the converged corner value, linear
    # ones locked (the union-jack pattern hides part of P1's locking: the diagonal one)
    ratio = _run("cook_membrane_incompressible", family, element, 32, **mesh)["corner"][1] / CORNER_STRAIN
    assert lo < ratio < hi


@pytest.mark.parametrize("family, element, mesh, lo, hi", [
    ("triangles", "p2", {}, 0.98, 1.01), ("quads", VR2, {}, 0.98, 1.01), ("voronoi", VR2, {}, 0.98, 1.01),
    ("triangles", "p1", {"pattern": "diagonal"}, 0.0, 0.5), ("quads", "vr", {}, 0.0, 0.5), ("voronoi", "vr", {}, 0.0, 0.5),
])
def test_nearly_incompressible_at_64(family, element, mesh, lo, hi):
    # the target: quadratic within 2 % of 7.77 at n = 64, linear below 50 %
    ratio = _run("cook_membrane_incompressible", family, element, 64, **mesh)["corner"][1] / CORNER_STRAIN
    assert lo < ratio < hi


def test_mixed_formulation_case():
    """cases/cook_membrane_mixed.yaml: u–p with vr order 2 (P2 on triangles) and the linear
    pressure, at ν = 0.4999 and ν = 1/2 exactly: within 1 % of 7.77 at n = 32 on triangles,
    quads and Voronoi cells, approaching from below; ν = 1/2 within 0.05 % of ν = 0.4999."""
    c = yaml.safe_load((CASES / "cook_membrane_mixed.yaml").read_text())
    c.pop("output")  # nothing written
    sweep = polyfem.run(c)
    assert all(r.error is None for r in sweep.runs) and len(sweep.runs) == 6
    last = {}
    for r in sweep.runs:
        corner = [lv.probes["corner"][1] for lv in r.result.levels]
        assert r.result.levels[-1].label.endswith("_3")  # n = 4, 8, 16, 32
        assert 0.99 * CORNER_STRAIN < corner[-1] < CORNER_STRAIN
        assert all(b > a for a, b in zip(corner[:-1], corner[1:]))
        last[r.values["mesh.generate"], r.values["material.nu"]] = corner[-1]
    for fam in ("triangles", "quads", "voronoi"):
        assert last[fam, 0.5] == pytest.approx(last[fam, 0.4999], rel=5e-4)


@pytest.mark.parametrize("pattern", ["union_jack", "diagonal"])
def test_mixed_taylor_hood_p2_p1(pattern):
    """The same with the element p2 (Taylor–Hood P2–P1) on both triangle patterns, ν = 1/2."""
    c = yaml.safe_load((CASES / "cook_membrane_mixed.yaml").read_text())
    for k in ("sweep", "output"):
        c.pop(k)
    c["mesh"] = {**c["mesh"], "generate": "triangles", "n": 32, "levels": 1, "pattern": pattern}
    c["element"] = "p2"
    lv = polyfem.run(c).levels[0]
    assert 0.99 * CORNER_STRAIN < lv.probes["corner"][1] < CORNER_STRAIN
    assert "(u-p)" in lv.solver
