"""The course's reference tables (../shared/reference): every method variant within the
issue's tolerance. Default suite: mesh levels 1-2; slow: levels 1-3 (and the sphere
eigenvalue tables, whose meshes start at level 3)."""

import pytest

from polyfem.benchmarks.course import TABLES, reproduce, write_report

DEFAULT_TABLES = [t for t, (kind, _) in TABLES.items() if kind not in ("eigen", "franke3d", "eigen3d")]


@pytest.fixture
def shared(polylaplace):
    return polylaplace.parents[1]


def _check(rows):
    assert rows, "no reference rows ran"
    bad = [f"{r.mesh} {r.method}: reference {r.reference:.5e}, polyfem {r.ours:.5e} ({r.rel:+.2%})" for r in rows if not r.ok]
    assert not bad, "\n".join(bad)


def test_reference_tables_levels_1_2(shared, tmp_path):
    rows = reproduce(shared, DEFAULT_TABLES, max_level=2)
    assert {r.element for r in rows} == {"aw11", "degoes20", "vr", "diamond", "harmonic"}
    _check(rows)
    files = write_report(rows, tmp_path)
    assert (tmp_path / "polyfem_vs_reference.md").read_text().count("| yes |") == len(rows)
    assert any(f.suffix == ".png" for f in files)


@pytest.mark.slow
def test_reference_tables_levels_1_3(shared):
    rows = reproduce(shared, [t for t in TABLES if "3d" not in t], max_level=3)
    _check(rows)


def test_franke3d_on_the_symmetric_cell_families(shared):
    """Polyhedral vr and diamond reproduce the reference exactly where the cells are
    symmetric (hexahedra, pyramids, truncated octahedra)."""
    rows = [r for r in reproduce(shared, ["franke3d.csv"], max_level=3) if "voronoi" not in r.mesh]
    assert {r.element for r in rows} == {"vr", "diamond"} and len(rows) == 12
    assert all(abs(r.rel) < 1e-4 for r in rows), [(r.mesh, r.method, r.rel) for r in rows]


def test_franke3d_on_the_voronoi_cubes_within_one_percent(shared):
    """On the Voronoi cubes the operators depend on the cell weights' anchor vertex (the
    reference's last, i.e. largest-index, cell vertex; the smallest index moves the errors by
    5-20 %) and on which near-zero directions the face weights' pseudo-inverse keeps (the
    files' faces are planar to 6-7 digits). With both as in the reference, vr and diamond
    reproduce it at every level (1 % asked; 0.01 % measured)."""
    rows = [r for r in reproduce(shared, ["franke3d.csv"], max_level=4) if "voronoi" in r.mesh]
    assert {r.element for r in rows} == {"vr", "diamond"} and len(rows) == 8
    assert all(abs(r.rel) < 1e-3 for r in rows), [(r.mesh, r.method, f"{r.rel:+.3%}") for r in rows]


@pytest.mark.slow
def test_own_generated_families_show_the_reference_rates(shared):
    from polyfem.benchmarks.course import own_family_rates

    for r in own_family_rates(shared, levels=4):
        assert 1.7 <= r["rates"][-1] <= 2.3, r
        if r["reference_rates"]:
            assert abs(r["rates"][-1] - r["reference_rates"][-1]) < 0.35, r


@pytest.mark.slow
def test_own_volume_families_show_the_reference_rates(shared):
    """3D Franke on polyfem's own unit-cube families (Voronoi up to 32 000 cells): the last
    rate is about 2 for vr and diamond, as on the reference's cubes; on the families that
    are the same meshes as the reference's (hexes, truncated) the rates agree closely."""
    from polyfem.benchmarks.course import own_volume_rates

    for r in own_volume_rates(shared, levels=3):
        assert 1.6 <= r["rates"][-1] <= 2.8, r
        assert r["errors"][0] > r["errors"][1] > r["errors"][2], r
        if r["family"] in ("hexes", "truncated"):
            assert abs(r["rates"][-1] - r["reference_rates"][-1]) < 0.1, r
