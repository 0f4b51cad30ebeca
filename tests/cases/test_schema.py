import re

import pytest

from polyfem import CaseError
from polyfem.cases import parse_case, problem_types

BASE = {"problem": "poisson", "mesh": {"generate": "triangles", "n": 2}}


def case(**kw):
    d = dict(BASE)
    d.update(kw)
    return d


@pytest.mark.parametrize(
    "data, match",
    [
        ({**BASE, "elemnt": "p1"}, r"elemnt: unknown key; did you mean 'element'\?"),
        (case(problem="poison"), re.escape(f"problem: must be {', '.join(map(repr, list(problem_types())[:-1]))} or "
                                           f"{list(problem_types())[-1]!r}, got 'poison'; did you mean 'poisson'?")),
        (case(mesh={"fil": "a.obj"}), r"mesh.fil: unknown key; did you mean 'file'\?"),
        (case(mesh={"file": "a.obj", "generate": "quads"}), "exactly one of file, files or generate"),
        (case(mesh={"generate": "quads", "levls": 3}), r"mesh.levls: unknown key; did you mean 'levels'\?"),
        (case(mesh={"generate": "quads", "levels": 0}), r"mesh.levels: .*greater than or equal to 1"),
        (case(boundary={"dirichlet": [{"wher": "x < 0"}]}), r"boundary.dirichlet\[0\].wher: unknown key; did you mean 'where'"),
        (case(solver={"method": "chol"}), r"solver.method: must be 'auto', 'cholmod', 'pardiso', 'amg', 'superlu' or 'petsc'"),
        (case(solver={"method": "amg", "pc": "gamg"}), r"solver: pc: applies to method: petsc, not amg"),
        (case(problem="curvature", solver={"method": "petsc"}),
         "solver.method: petsc solves poisson, elasticity, eigen, not problem curvature"),
        (case(problem="elasticity", material={"E": 1}), "material: give either E and nu, or lambda and mu"),
        (case(problem="elasticity"), "needs material"),
        (case(problem="elasticity", material={"E": 1, "nu": 0.3}, exact="x"), "list of components"),
        (case(exact="x", rhs="1"), "not both"),
        (case(output={"vtk": True}), r"output.vtk: unknown key; did you mean 'vtu'\?"),
        (case(element={"lambda": 1}), "needs a name"),
        ({"mesh": {"file": "a.obj"}}, "problem: required key is missing"),
        (case(rhs_mode="lump"), r"rhs_mode: must be 'lumped', 'consistent' or 'mass'"),
        (case(mesh={"files": ["a.obj"], "tetrahedralize": {"edge_length": 0.1}}), "one surface"),
        (case(mesh={"file": "a.obj", "levels": 3}), "levels > 1 needs files, generate, tetrahedralize or polyhedral"),
        (case(mesh={"generate": "torus", "tetrahedralize": {"edge_length": 0.1, "ratio": 1.5}}),
         r"mesh.tetrahedralize.ratio: .*less than 1"),
        (case(mesh={"file": "a.obj", "perturb": 0.1}), "perturb only applies to generated meshes"),
        (case(problem="eigen", boundary={"dirichlet": [{"where": "x < 0"}]}), "problem eigen takes boundary"),
    ],
)
def test_errors_name_the_key_path(data, match):
    with pytest.raises(CaseError, match=match):
        parse_case(data)


def test_valid_case_with_element_parameters():
    c = parse_case(case(element={"name": "p1", "lambda": 0.5}, material=None))
    assert c.element_name_params() == ("p1", {"lambda": 0.5})


def test_not_a_mapping():
    with pytest.raises(CaseError, match="must be a mapping"):
        parse_case(["problem", "poisson"], source="x.yaml")


def test_eigen_case_keys():
    c = parse_case({"problem": "eigen", "mesh": {"generate": "sphere_hexagons"}, "n_eigen": 20, "mass": "consistent"})
    assert c.n_eigen == 20
    with pytest.raises(CaseError, match="exact does not apply to problem eigen"):
        parse_case({"problem": "eigen", "mesh": {"generate": "sphere_hexagons"}, "exact": "x"})
    with pytest.raises(CaseError, match=r"n_eigen does not apply to problem poisson \(a key of eigen"):
        parse_case(case(n_eigen=3))


@pytest.mark.parametrize("material, mesh, match", [
    ({"E": 1, "nu": 0.3, "plane": "stress"}, {"generate": "hexes"}, "material.plane: stress applies to 2D meshes"),
    ({"E": 1, "nu": 0.3, "plane": "stres"}, {"generate": "quads"}, "material.plane: must be 'strain' or 'stress'"),
    ({"E": 1, "nu": 0.5}, {"generate": "quads"}, "nu = 0.5 .* needs plane: stress"),
    ({"E": 1, "nu": 0.3, "plane_stress": True}, {"generate": "quads"}, "material.plane_stress: unknown key; did you mean 'plane'"),
])
def test_material_keys(material, mesh, match):
    with pytest.raises(CaseError, match=match):
        parse_case({"problem": "elasticity", "mesh": mesh, "material": material})
    ok = parse_case({"problem": "elasticity", "mesh": {"generate": "quads"}, "material": {"E": 1, "nu": 0.5, "plane": "stress"}})
    assert ok.material.plane == "stress"
