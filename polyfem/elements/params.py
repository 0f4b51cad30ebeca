"""Element parameters: type, default, YAML key, allowed values, and their checks (a leaf
module: the geometry modules declare shared parameters such as ``virtual_vertex`` here)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from polyfem.errors import ElementError
from polyfem.suggest import hint
from polyfem.text import clip


@dataclass(frozen=True)
class Param:
    """A parameter of an element family: type, default, YAML key and a line of help."""

    kind: type
    default: Any
    doc: str = ""
    yaml: str | None = None
    choices: tuple | None = None
    minimum: float | None = None  # for numbers: the smallest value allowed
    maximum: float | None = None  # for numbers: the largest value allowed


def checked_value(label: str, key: str, spec: Param, value):
    """A parameter value converted to its type, or a one-line ElementError naming the
    element (``label``) and the parameter. A parameter whose default is None may stay None."""
    if value is None and spec.default is None:
        return None
    if spec.choices is not None and value not in spec.choices:
        raise ElementError(f"element {label}: {key} must be one of {list(spec.choices)}, got {value!r}")
    if spec.kind is int:
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
            raise ElementError(f"element {label}: {key} must be a positive integer, got {clip(value)}")
        if spec.maximum is not None and value > spec.maximum:
            raise ElementError(f"element {label}: {key} must be at most {spec.maximum:g}, got {clip(value)}")
        return int(value)
    if spec.kind is float:
        try:
            value = float(value)
        except (TypeError, ValueError):
            raise ElementError(f"element {label}: {key} must be a number, got {value!r}") from None
        if not np.isfinite(value) or (spec.minimum is not None and value < spec.minimum) or (
                spec.maximum is not None and value > spec.maximum):
            bound = (f" >= {spec.minimum:g}" if spec.minimum is not None else "") + (
                f"{' and' if spec.minimum is not None else ''} <= {spec.maximum:g}" if spec.maximum is not None else "")
            raise ElementError(f"element {label}: {key} must be a finite number{bound}, got {value!r}")
    return value


def unknown_parameter_message(label: str, key: str, parameters: dict) -> str:
    """'element LABEL has no parameter KEY; did you mean ...? (its parameters: ...)'."""
    names = list(parameters)
    avail = ", ".join(names) if names else "none"
    return f"element {label} has no parameter {key!r}{hint(key, names)} (its parameters: {avail})"
