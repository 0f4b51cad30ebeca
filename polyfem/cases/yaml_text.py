"""Reading a case's YAML as untrusted text: the safe loader (no Python objects), and a
named error instead of a silent or endless read for a repeated key, nesting deeper than a
case needs, and aliases that expand into more values than a case has (a "billion laughs"
file is a few lines)."""

from __future__ import annotations

import yaml

from polyfem.errors import CaseError

#: the most values (scalars, list items, mapping entries) a case may hold once its aliases
#: are expanded
MAX_VALUES = 200_000


class _Loader(yaml.SafeLoader):
    """The safe loader, refusing a key given twice in one mapping (YAML keeps the last one
    silently: ``problem: poisson`` then ``problem: eigen`` would be an eigen case)."""

    def construct_mapping(self, node, deep=False):
        seen = {}
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=True)
            try:
                hash(key)
            except TypeError:
                continue  # the base class reports an unhashable key
            if key in seen:
                raise yaml.constructor.ConstructorError(
                    None, None, f"the key {key!r} is given twice (first on line {seen[key] + 1})", key_node.start_mark)
            seen[key] = key_node.start_mark.line
        return super().construct_mapping(node, deep)


def _where(exc) -> str:
    mark = getattr(exc, "problem_mark", None)
    what = getattr(exc, "problem", None) or str(exc)
    return f"line {mark.line + 1}, column {mark.column + 1}: {what}" if mark else what


def _count(data, budget: int) -> int:
    """The values of ``data`` with its aliases expanded, counted up to ``budget`` (a shared
    list is counted every time it is referred to, as a reader of the case would walk it)."""
    n, stack = 0, [data]
    while stack:
        v = stack.pop()
        n += 1
        if n > budget:
            break
        if isinstance(v, dict):
            stack.extend(v.keys())
            stack.extend(v.values())
        elif isinstance(v, list):
            stack.extend(v)
    return n


def load(text: str, where: str):
    """The data of YAML ``text``; CaseError naming ``where`` (the file, or "case text") and
    the line for invalid YAML, a repeated key, too deep a nesting or too many values."""
    try:
        data = yaml.load(text, Loader=_Loader)
    except yaml.YAMLError as exc:
        raise CaseError(f"{where}: not valid YAML ({_where(exc)})") from None
    except RecursionError:
        raise CaseError(f"{where}: the YAML is nested too deeply for a case") from None
    if _count(data, MAX_VALUES) > MAX_VALUES:
        raise CaseError(f"{where}: the YAML holds more than {MAX_VALUES} values once its aliases (*name) are expanded; "
                        "a case needs far fewer")
    return data
