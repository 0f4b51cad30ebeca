"""Every built-in problem type runs through the one level loop, writes the point fields it
declares (``outputs``, which the tables list) and no others, and refuses the keys of the
other problem types naming them."""

import re

import pytest

import polyfem
from polyfem.cases import parse_case
from polyfem.cases.problem_types import problem_types
from polyfem.errors import CaseError

SPHERE = {"generate": "sphere_triangles", "start_level": 2}
CASES = {
    "poisson": {"exact": "x*y", "mesh": {"generate": "voronoi", "n": 2}, "element": "vr"},
    "elasticity": {"exact": ["0.1*x*y", "0.2*x"], "material": {"E": 1, "nu": 0.3}, "formulation": "mixed",
                   "element": {"name": "vr", "order": 2}, "mesh": {"generate": "quads", "n": 2}},
    "eigen": {"n_eigen": 3, "mesh": {"generate": "sphere_hexagons", "n": 1}, "element": "vr"},
    "geodesics": {"geometry": {"sources": [0]}, "exact": "acos(z)", "mesh": SPHERE},
    "curvature": {"geometry": {"kind": "mean"}, "exact": "1", "mesh": SPHERE},
    "smoothing": {"geometry": {"t": 1e-3}, "mesh": SPHERE},
    "editing": {"geometry": {"anchors": "z < -0.5", "handles": "z > 0.8", "move": [0, 0, 0.1]}, "mesh": SPHERE},
    "parameterization": {"mesh": {**SPHERE, "cap": 0.2}, "element": "mean_value"},
    "log_map": {"geometry": {"sources": [0]}, "mesh": SPHERE},
}


def test_every_built_in_type_has_a_case_here():
    assert set(CASES) == set(problem_types())


@pytest.mark.parametrize("name", list(CASES))
def test_a_level_writes_the_declared_point_fields(name):
    r = polyfem.run({"problem": name, **CASES[name]}, write=False)
    written = {re.sub(r"^mode_\d+$", "mode_i", k) for k in r.levels[0].point_fields()}
    declared = set(problem_types()[name].outputs)
    assert written <= declared, written - declared
    # the declared fields that this case produces (exact, error: with an exact solution;
    # pressure: mixed; the two curvatures: one per kind)
    assert len(written) >= min(len(declared), 2)


@pytest.mark.parametrize("name", list(CASES))
def test_keys_of_other_types_are_refused_naming_the_owner(name):
    keys = problem_types()[name].keys
    other, owner = next((k, t) for t in problem_types().values() for k in t.keys if k not in keys)
    with pytest.raises(CaseError, match=rf"^{other} does not apply to problem {name} \(a key of .*{owner.name}"):
        parse_case({"problem": name, **CASES[name], other: 1})


def test_validate_and_run_read_the_same_problem_type():
    """validate runs the type's level check: a problem its solve would refuse is refused
    before solving (a geodesics source outside the mesh)."""
    bad = {"problem": "geodesics", "geometry": {"sources": [10**6]}, "mesh": SPHERE}
    from polyfem.cases.check import check_case

    for attempt in (lambda: check_case(bad), lambda: polyfem.run(bad, write=False)):
        with pytest.raises(CaseError, match=r"geometry.sources: vertex indices must be in \[0, 161\]"):
            attempt()
