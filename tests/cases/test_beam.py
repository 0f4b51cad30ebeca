"""3D bending (cases/beam_3d.yaml): the converged hexahedral deflections of a clamped beam
of thickness h, linear elements too stiff, quadratic ones within 2 % on small meshes."""

from pathlib import Path

import pytest

import polyfem

CASE = Path(__file__).resolve().parents[2] / "cases" / "beam_3d.yaml"
REF = {20: 0.096945, 4: 2.345675, 2: 9.350413, 1: 37.362963}  # uy at the tip (converged hexes)
VR2 = {"name": "vr", "order": 2}


def _tip(h, family, element, n):
    r = polyfem.run(CASE, overrides={"sweep": None, "element": element, "mesh.generate": family, "mesh.n": n,
                                     "mesh.domain": {"box": [[-10, 0, 0], [10, h, 100]]}, "output.dir": None})
    lv = r.levels[0]
    return lv.probes["tip"][1] / REF[h], lv.n_dofs


@pytest.mark.parametrize("h", [20, 4])
@pytest.mark.parametrize("family, element, n, lo, hi", [
    ("hexes", VR2, 1, 0.96, 1.0), ("tets", "p2", 1, 0.96, 1.0), ("hexes", VR2, 2, 0.985, 1.0),
    ("hexes", "vr", 2, 0.65, 0.78), ("tets", "p1", 2, 0.45, 0.55),
])
def test_beam_deflection(h, family, element, n, lo, hi):
    ratio, dofs = _tip(h, family, element, n)
    assert lo < ratio < hi
    if h == 4 and element == VR2:
        assert dofs <= 50_000 and ratio > 0.98  # the target: within 2 % on <= 50 000 DoFs


@pytest.mark.slow
@pytest.mark.parametrize("h", [2, 1])
@pytest.mark.parametrize("family, element, lo, hi", [
    ("hexes", VR2, 0.99, 1.0), ("tets", "p2", 0.99, 1.0), ("hexes", "vr", 0.65, 0.78), ("tets", "p1", 0.45, 0.55),
])
def test_thin_beam_deflection(h, family, element, lo, hi):
    ratio, _ = _tip(h, family, element, 1 if "2" in str(element) else 2)
    assert lo < ratio < hi
