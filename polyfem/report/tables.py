"""Convergence tables (plain text for the terminal, Markdown for reports).

The table is a rendering of a :class:`polyfem.results.Result` and lives with it, so that
``Result.table()`` needs no report code; this module is its place among the reports.
"""

from polyfem.results import convergence_table

__all__ = ["convergence_table"]
