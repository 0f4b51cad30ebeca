"""The property table (geometry/properties.py): the qualitative table of the
Laplace–Beltrami-in-the-wild notes, measured on a jittered patch with obtuse triangles."""

import pytest

from polyfem.geometry import operator_properties
from polyfem.geometry.properties import convergence_rate
from polyfem.mesh.generate import generate, perturb

JITTERED = perturb(generate("triangles", 3), 0.15, seed=1)
# SYM LOC LIN POS PSD; the notes: mean value ○●●●○, iDT ●○●●●, combinatorial ●●○●●, cotan ●●●○●,
# Belkin ○○?●● (its operator weights A_v G(p, v); K = M·L here is symmetric)
TABLE = {
    "mean_value": (False, True, True, True, None),
    "idt": (True, False, True, True, True),
    "graph": (True, True, False, True, True),
    "cotan": (True, True, True, False, True),
    "belkin": (True, False, False, True, True),
}


@pytest.mark.parametrize("element", list(TABLE))
def test_the_qualitative_table(element):
    p = operator_properties(JITTERED, element)
    assert tuple(p[k] for k in ("SYM", "LOC", "LIN", "POS", "PSD")) == TABLE[element], p


def test_surfaces_have_no_linear_precision_entry():
    p = operator_properties(generate("sphere_triangles", 2), "cotan")
    assert p["LIN"] is None and p["SYM"] and p["PSD"]


def test_convergence_rates():
    meshes = [perturb(generate("triangles", lv), 0.15, seed=1) for lv in range(2, 5)]
    assert convergence_rate(meshes, "cotan") == pytest.approx(2.0, abs=0.15)
    assert convergence_rate(meshes, "idt") == pytest.approx(2.0, abs=0.15)
    assert convergence_rate(meshes, "graph") < 1.2  # no consistency: no second order
