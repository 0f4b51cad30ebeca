"""Rewrite the tables of README.md and docs/*.md that are made from the registries (element
families, mesh families, problem types; :mod:`polyfem.report.catalog`), after one was
added or changed. Prints the files it changed.

    python scripts/update_tables.py
"""

from pathlib import Path

from polyfem.report.catalog import replace_tables

ROOT = Path(__file__).resolve().parents[1]

for path in [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]:
    text = path.read_text()
    new = replace_tables(text)
    if new != text:
        path.write_text(new)
        print(f"rewrote {path.relative_to(ROOT)}")
