"""Mapped domains of the generated families (boxes, the bilinear quad) and triangle patterns."""

import numpy as np
import pytest

from polyfem import MeshError
from polyfem.mesh.generate import generate
from polyfem.mesh.generate.families import FAMILIES

BOX2 = {"box": [[0, -6], [48, 6]]}
BOX3 = {"box": [[-10, 0, 0], [10, 4, 100]]}
PLANAR = [f.name for f in FAMILIES.values() if f.domain == "unit_square"]
VOLUME = [f.name for f in FAMILIES.values() if f.domain == "unit_cube" and f.tileable]


def _measure(m):
    return m.cell_volumes.sum() if m.kind == "volume" else m.face_areas.sum()


@pytest.mark.parametrize("name", PLANAR)
def test_planar_box_is_covered_with_isotropic_cells(name):
    m = generate(name, 0, n=3, domain=BOX2, seed=1, **({"jitter": 0.2} if "jitter" in FAMILIES[name].options else {}))
    lo, hi = m.points.min(axis=0), m.points.max(axis=0)
    assert np.allclose(lo, [0, -6]) and np.allclose(hi, [48, 6])
    assert _measure(m) == pytest.approx(48 * 12, rel=1e-12)
    # n = 3 cells across the short side, so about 4x as many along the long one
    unit = generate(name, 0, n=3, seed=1)
    assert m.n_faces == pytest.approx(4 * unit.n_faces, rel=0.1)
    assert m.mean_edge_length == pytest.approx(12 * unit.mean_edge_length, rel=0.15)


@pytest.mark.parametrize("name", VOLUME)
def test_volume_box_is_covered(name):
    m = generate(name, 0, n=2, domain=BOX3, seed=1)
    assert np.allclose(m.points.min(axis=0), [-10, 0, 0]) and np.allclose(m.points.max(axis=0), [10, 4, 100])
    assert _measure(m) == pytest.approx(20 * 4 * 100, rel=1e-9)
    vol = m.cell_volumes
    assert vol.min() > 0
    # tiles are merged: every interior face has two cells (the boundary is the box's surface)
    assert m.face_areas[m.boundary_faces].sum() == pytest.approx(2 * (20 * 4 + 20 * 100 + 4 * 100), rel=1e-9)


def test_tiled_jitter_moves_tile_interfaces_too():
    m = generate("hexes", 0, n=2, domain={"box": [[0, 0, 0], [3, 1, 1]]}, jitter=0.2, seed=3)
    x = m.points[:, 0]
    inner = (x > 1e-9) & (x < 3 - 1e-9) & np.all((m.points[:, 1:] > 1e-9) & (m.points[:, 1:] < 1 - 1e-9), axis=1)
    # the tile interfaces x = 1, 2 carry interior vertices; they move like any other
    on_interface = inner & (np.isclose(x % 1, 0, atol=1e-12) | np.isclose(x % 1, 1, atol=1e-12))
    assert not on_interface.any()


def test_cook_membrane_quad_is_the_bilinear_image():
    corners = [[0, 0], [48, 44], [48, 60], [0, 44]]
    m = generate("quads", 0, n=8, domain={"quad": corners})
    assert m.face_areas.sum() == pytest.approx(48 * (44 + 16) / 2)  # a trapezoid
    assert any(np.allclose(p, [48, 52]) for p in m.points)  # the mid-edge probe point is a vertex
    v = generate("voronoi", 0, n=4, domain={"quad": corners}, seed=1)
    assert v.face_areas.sum() == pytest.approx(1440)


@pytest.mark.parametrize("domain, match", [
    ({"box": [[0, 0], [1]]}, "mesh.domain.box: a list of points|two corners"),
    ({"box": [[0, 0], [1, 0]]}, "above the first"),
    ({"box": [[0, 0, 0], [1, 1, 1]]}, "is 2D"),
    ({"quad": [[0, 0], [1, 0], [1, 1]]}, "four corners"),
    ({"quad": [[0, 0], [0, 1], [1, 1], [1, 0]]}, "counter-clockwise"),
    ({"circle": 1}, "give {box"),
])
def test_bad_domains_are_named(domain, match):
    with pytest.raises(MeshError, match=match):
        generate("quads", 0, n=2, domain=domain)


def test_domains_only_for_square_and_cube_families():
    with pytest.raises(MeshError, match="sphere_quads.*square and cube families"):
        generate("sphere_quads", 0, n=2, domain={"box": [[0, 0], [1, 1]]})
    with pytest.raises(MeshError, match="'mixed' does not repeat"):
        generate("mixed", 0, n=3, domain={"box": [[0, 0, 0], [2, 1, 1]]})
    with pytest.raises(MeshError, match="mesh.domain.quad: maps the unit square"):
        generate("hexes", 0, n=2, domain={"quad": [[0, 0], [1, 0], [1, 1], [0, 1]]})


@pytest.mark.parametrize("pattern, per_square", [("union_jack", 2), ("diagonal", 2), ("crossed", 4)])
def test_triangle_patterns(pattern, per_square):
    m = generate("triangles", 0, n=4, pattern=pattern)
    assert m.n_faces == per_square * 16 and m.face_areas.sum() == pytest.approx(1)
    if pattern == "diagonal":  # every diagonal from lower left to upper right
        e = m.points[m.edges[:, 1]] - m.points[m.edges[:, 0]]
        diag = (np.abs(e[:, 0]) > 1e-12) & (np.abs(e[:, 1]) > 1e-12)
        assert np.all(e[diag, 0] * e[diag, 1] > 0)
    with pytest.raises(MeshError, match="pattern must be one of"):
        generate("triangles", 0, n=2, pattern="left")


def test_yaml_domain_and_pattern_are_validated():
    from polyfem import CaseError
    from polyfem.cases.schema import parse_case

    ok = parse_case({"problem": "poisson", "exact": "x", "mesh": {"generate": "triangles", "n": 2, "pattern": "crossed",
                                                                 "domain": {"box": [[0, -6], [48, 6]]}}})
    assert ok.mesh.family_options() == {"pattern": "crossed", "domain": {"box": [[0.0, -6.0], [48.0, 6.0]]}}
    with pytest.raises(CaseError, match="mesh.domain.box: family 'mixed'"):
        parse_case({"problem": "poisson", "exact": "x", "mesh": {"generate": "mixed", "domain": {"box": [[0, 0, 0], [2, 1, 1]]}}})
    with pytest.raises(CaseError, match="pattern"):
        parse_case({"problem": "poisson", "exact": "x", "mesh": {"generate": "triangles", "pattern": "left"}})
