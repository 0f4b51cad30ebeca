"""The Family records: generate(), the YAML schema and the tables of docs/ derive from them."""


import pytest

from polyfem import CaseError, MeshError
from polyfem.cases import parse_case
from polyfem.cases.schema import MeshSpec
from polyfem.mesh.generate import FAMILIES, OPTIONS, generate



def test_every_family_record_builds_its_kind_and_domain():
    for f in FAMILIES.values():
        m = f.mesh(0, seed=1)
        assert m.kind == f.kind, f.name
        assert set(f.options) <= set(OPTIONS), f.name


def test_schema_options_are_the_records_options():
    assert set(OPTIONS) <= set(MeshSpec.model_fields)
    assert MeshSpec.model_fields["jitter"].description == OPTIONS["jitter"].doc


@pytest.mark.parametrize("mesh, match", [
    ({"generate": "voronoi", "jitter": 0.1}, r"mesh: jitter: family 'voronoi' has no option 'jitter' \(its options: lloyd, perturb\)"),
    ({"generate": "voronoy"}, r"mesh: generate: unknown family 'voronoy'; did you mean 'voronoi'\?"),
    ({"generate": "tets", "domain": "unit_square"}, r"family 'tets' meshes the unit_cube, not 'unit_square'"),
    ({"file": "a.obj", "lloyd": 3}, r"lloyd only applies to generated meshes"),
    ({"generate": "quads", "jitter": 0.7}, r"mesh.jitter: "),
])
def test_schema_refuses_what_generate_would(mesh, match):
    with pytest.raises(CaseError, match=match):
        parse_case({"problem": "poisson", "mesh": mesh})


def test_generate_names_the_family_and_its_options():
    with pytest.raises(MeshError, match=r"mesh family 'tets' has no option 'depth' \(its options: jitter, perturb\)"):
        generate("tets", 0, depth=0.3)
    with pytest.raises(MeshError, match="did you mean 'hexes'"):
        generate("hexs", 0)
