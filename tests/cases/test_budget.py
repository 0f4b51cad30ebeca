"""Size guards (polyfem/cases/budget.py, Family.estimate): the counts of every family are
estimated without building it, and a case beyond the memory limit is refused before
anything is built."""

import pytest

from polyfem import CaseError
from polyfem.cases import budget
from polyfem.cases.schema import parse_case
from polyfem.mesh.generate.families import FAMILIES


@pytest.mark.parametrize("name", sorted(FAMILIES))
def test_family_estimates_match_the_built_meshes(name):
    fam = FAMILIES[name]
    for level in (1, 2):
        mesh = fam.mesh(level)
        cells, vertices = fam.estimate(level)
        assert 0.75 < mesh.n_cells / cells < 1.35, (level, mesh.n_cells, cells)
        assert 0.75 < mesh.n_vertices / vertices < 3.5, (level, mesh.n_vertices, vertices)


def test_a_box_domain_scales_the_estimate():
    m = FAMILIES["quads"].mesh(1, domain={"box": [[0, 0], [3, 1]]})
    assert FAMILIES["quads"].estimate(1, domain={"box": [[0, 0], [3, 1]]})[0] == m.n_cells


def _case(**mesh):
    return parse_case({"problem": "poisson", "exact": "x", "mesh": {"generate": "triangles", **mesh}})


def test_every_level_is_estimated_and_the_largest_refused():
    rows = budget.estimates(_case(n=4, levels=3))
    assert [r[0] for r in rows] == ["triangles_0", "triangles_1", "triangles_2"]
    assert [r[1] for r in rows] == [32, 128, 512]
    budget.check(_case(n=4, levels=3), limit=2**30)
    with pytest.raises(CaseError, match=r"level triangles_7 would have about 5.24e\+05 cells"):
        budget.check(_case(n=4, levels=10), limit=2**30)


@pytest.mark.parametrize("text, size", [("8G", 8 * 2**30), ("500M", 500 * 2**20), ("1.5T", int(1.5 * 2**40)),
                                        ("123", 123), ("2GiB", 2 * 2**30)])
def test_memory_sizes(text, size):
    assert budget.parse_memory(text) == size


@pytest.mark.parametrize("text", ["", "lots", "-1G", "0", "1e9", "8X"])
def test_bad_memory_sizes(text):
    with pytest.raises(CaseError, match="is not a memory size"):
        budget.parse_memory(text)


def test_the_limit_comes_from_the_environment(monkeypatch):
    monkeypatch.setenv("POLYFEM_MAX_MEMORY", "3G")
    assert budget.memory_limit() == 3 * 2**30
    monkeypatch.setenv("POLYFEM_MAX_MEMORY", "nonsense")
    with pytest.raises(CaseError, match="POLYFEM_MAX_MEMORY"):
        budget.memory_limit()
