"""The element, family and problem tables of README.md and docs/ are those the registries
make (polyfem.report.catalog): a family, element or problem type added to a registry
without its table rewritten fails here."""

from pathlib import Path

import pytest

from polyfem.cases.problem_types import problem_types
from polyfem.elements import available_elements
from polyfem.mesh.generate.families import FAMILIES
from polyfem.report import catalog

ROOT = Path(__file__).resolve().parents[2]
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]


@pytest.mark.parametrize("path", DOCS, ids=lambda p: p.name)
def test_marked_tables_are_the_registries(path):
    text = path.read_text()
    for name, table in catalog.marked_tables(text).items():
        assert table == catalog.markdown(name), (
            f"{path.name}: the {name} table differs from the registry; rewrite it with "
            "python scripts/update_tables.py")


def test_every_table_appears_somewhere():
    shown = {name for p in DOCS for name in catalog.marked_tables(p.read_text())}
    assert {"elements", "element-classes", "families", "problems", "family-list"} <= shown


def test_tables_name_every_registered_entry():
    assert {r["name"].split("`")[1] for r in catalog.element_rows()} == set(available_elements())
    assert [r["family"].strip("`") for r in catalog.family_rows()] == list(FAMILIES)
    assert [r["problem"].strip("`") for r in catalog.problem_rows()] == list(problem_types())
    vr = [r for r in catalog.element_rows() if r["name"].startswith("`vr`")]
    assert [r["name"] for r in vr] == ["`vr`", "`vr`, `order: 2`"]
    assert "face_dofs" in vr[1]["parameters"] and "face_dofs" not in vr[0]["parameters"]


def test_every_element_class_states_its_paper_and_summary():
    for row in catalog.element_rows():
        assert row["paper"] and row["summary"], row["name"]


def test_cli_list_prints_the_tables(capsys):
    from polyfem.cli import main

    assert main(["list", "problems"]) == 0
    assert capsys.readouterr().out.strip() == catalog.markdown("problems")
