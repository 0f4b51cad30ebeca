"""The 3D locking study (cases/cantilever_3d_locking.yaml): linear elements lock as ν → 1/2,
quadratic ones in the mixed formulation do not, and the default solver solves the mixed
systems on Voronoi polyhedra."""

from pathlib import Path

import yaml

import polyfem

CASE = Path(__file__).resolve().parents[2] / "cases" / "cantilever_3d_locking.yaml"


def _case(**over):
    c = yaml.safe_load(CASE.read_text())
    c.pop("output")
    c.update(over)
    return c


def _ratio(result, **where):
    """The tip ratio at the finest level of the combination with the swept ``where``."""
    rows = [r for r in result.rows() if all(r.get(k) == v for k, v in where.items()) and "tip_ratio" in r]
    assert rows, f"no combination {where}"
    return rows[-1]["tip_ratio"]


def test_the_case_validates():
    from polyfem.cli import main

    assert main(["validate", str(CASE)]) == 0


def test_linear_elements_lock_the_mixed_quadratic_ones_do_not():
    # hexahedra at level 0 (8 × 2 × 2... 20 × 2 × 2 cells): ν = 0.3 and 0.4999
    c = _case(mesh={"generate": "hexes", "n": 2, "levels": 1, "domain": {"box": [[0, 0, 0], [10, 1, 1]]}},
              sweep={"constants.nu0": [0.3, 0.4999], "element": ["vr", {"name": "vr", "order": 2}],
                     "formulation": ["displacement", "mixed"]},
              sweep_exclude=[{"formulation": "mixed", "element": "vr"}])
    r = polyfem.run(c, write=False)
    lin = [_ratio(r, **{"constants.nu0": nu, "element": "vr", "formulation": "displacement"}) for nu in ("0.3", "0.4999")]
    quad = _ratio(r, **{"constants.nu0": "0.4999", "element": "vr(order=2)", "formulation": "mixed"})
    assert 0.6 < lin[0] < 0.8 and lin[1] < 0.02  # locked: a hundredth of the deflection
    # the converged 3D deflection is below Timoshenko's (the clamped end holds the
    # cross-section's contraction): 0.97-0.98 of it at ν = 0.4999
    assert 0.95 < quad < 0.99
