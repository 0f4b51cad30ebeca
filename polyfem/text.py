"""Short texts of values for one-line error messages: a message names what is wrong
without printing a whole expression or a million indices."""

from __future__ import annotations

import re
from collections.abc import Iterable

_LONG_LIST = re.compile(r"\[([^\[\]]{120,})\]")


def clip(value, n: int = 80) -> str:
    """``str(value)`` cut to ``n`` characters (an ellipsis marks the cut)."""
    text = value if isinstance(value, str) else repr(value)
    return text if len(text) <= n else text[:n - 1] + "…"


def listing(items: Iterable, n: int = 5) -> str:
    """The first ``n`` items joined by commas, then "…" and the count when there are more."""
    items = list(items)
    head = ", ".join(clip(i, 40) for i in items[:n])
    return head if len(items) <= n else f"{head}, … ({len(items)} in all)"


def shorten_lists(message: str, n: int = 8) -> str:
    """``message`` with every long bracketed list (a face of 10⁶ indices, say) cut to its
    first ``n`` items and its length: "[0, 1, 2, …] (1000000 items)"."""
    def cut(m):
        items = m.group(1).split(",")
        return "[" + ",".join(items[:n]) + f", …] ({len(items)} items)"
    return _LONG_LIST.sub(cut, message)
