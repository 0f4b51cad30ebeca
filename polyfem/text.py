"""Short texts of values for one-line error messages: a message names what is wrong
without printing a whole expression or a million indices."""

from __future__ import annotations

from collections.abc import Iterable


def clip(value, n: int = 80) -> str:
    """``str(value)`` cut to ``n`` characters (an ellipsis marks the cut)."""
    text = value if isinstance(value, str) else repr(value)
    return text if len(text) <= n else text[:n - 1] + "…"


def listing(items: Iterable, n: int = 5) -> str:
    """The first ``n`` items joined by commas, then "…" and the count when there are more."""
    items = list(items)
    head = ", ".join(clip(i, 40) for i in items[:n])
    return head if len(items) <= n else f"{head}, … ({len(items)} in all)"
