"""Loading a case: a path, YAML text, a dict or a Case -> a validated Case and the folder its
relative paths start from; everything wrong with it that needs no mesh, all at once."""

from __future__ import annotations

from pathlib import Path

import polyfem.cases.budget as budget
from polyfem.cases.paths import check_mesh_file
import polyfem.cases.yaml_text as yaml_text
from polyfem.cases.problem_types import problem_type
from polyfem.cases.schema import Case, parse_case
from polyfem.cases.sweep import children, set_key
from polyfem.errors import CaseError, PolyfemError
from polyfem.text import clip
from polyfem.lazy import lazy_module

# loaded when first used (start-up time of the command)
results = lazy_module("polyfem.results")
ex = lazy_module("polyfem.expressions")  # loaded with the first expression (start-up time)


def load_case(case, overrides: dict | None = None) -> tuple[Case, Path, str | None]:
    """A validated case and the folder its relative paths start from; ``overrides``
    ({dotted key: value}, as ``--set material.nu=0.49``) are applied before validation."""
    data, base, source = case_data(case)
    if isinstance(data, Case):
        if not overrides:
            return data, base, source
        data = data.raw
    if not isinstance(data, dict):
        where = f"{source}: " if source else ""
        raise CaseError(f"{where}a case must be a mapping of keys (problem:, mesh:, element:, ...), got {type(data).__name__}")
    for key, value in (overrides or {}).items():
        data = set_key(data, key, value)
    try:
        c = parse_case(data, source=source)
    except CaseError as exc:
        # the element is checked beside the schema, so that one message lists both
        extra = _element_problem(data) if "element" not in str(exc) else None
        if extra is None:
            raise
        raise CaseError(f"{exc}\n  {extra}") from None
    where = f"{source}: " if source else ""
    # every combination of a sweep is checked here, so that run refuses what validate refuses
    # before anything is solved
    combos = [("", c)] if not c.sweep else [(", ".join(f"{k}={results.value_label(v)}" for k, v in values.items()),
                                             parse_case(kid)) for values, kid in children(c.raw)]
    for combo, child in combos:
        problems = case_problems(child) + input_problems(child, base)
        prefix = where + (f"sweep combination {combo}: " if combo else "")
        if len(problems) == 1:
            raise CaseError(prefix + problems[0])
        if problems:
            raise CaseError(prefix + problem_list(problems))
    return c, base, source


def _element_problem(data: dict) -> str | None:
    """The element's problem of a case mapping that failed the schema (None if fine, or if
    the problem type is unknown)."""
    try:
        ptype = problem_type(data.get("problem"))
    except CaseError:
        return None
    raw = data.get("element", "p1")
    name = raw if isinstance(raw, str) else raw.get("name") if isinstance(raw, dict) else None
    if not isinstance(name, str):
        return None

    params = {k: v for k, v in raw.items() if k != "name"} if isinstance(raw, dict) else {}
    try:
        ptype.resolve_element(name, params)
    except PolyfemError as exc:
        return str(exc)
    return None


def input_problems(c: Case, base: Path) -> list[str]:
    """The mesh files a case may not read, and (when they are fine) the first level that
    would not fit in memory (:func:`polyfem.cases.budget.check`)."""
    out = []
    for i, f in enumerate([c.mesh.file] if c.mesh.file else c.mesh.files or []):
        _collect(out, check_mesh_file, base / f, "mesh.file" if c.mesh.file else f"mesh.files[{i}]")
    if not out:
        _collect(out, budget.check, c)
    return out


def _collect(out: list[str], step, *args):
    """Run ``step(*args)``; its PolyfemError's message goes to ``out``. Returns the result
    (None after an error)."""
    try:
        return step(*args)
    except PolyfemError as exc:
        out.append(str(exc))
        return None


def problem_list(problems: list[str], most: int = 8) -> str:
    """"N problems:" and the first ``most`` of them, a line each."""
    more = [f"… and {len(problems) - most} more"] if len(problems) > most else []
    return f"{len(problems)} problems:\n  " + "\n  ".join(problems[:most] + more)


def case_problems(c: Case) -> list[str]:
    """Everything wrong with a case that needs no mesh, all at once: the element and its
    parameters, the constants and every expression; then the problem's own build (which
    stops at the first). ``run`` and ``validate`` both start here."""
    ptype = problem_type(c.problem)
    out = []
    _collect(out, ptype.element, c)
    n = len(out)
    consts = _collect(out, ex.constants, c.constants) if c.constants else {}  # (no sympy without expressions)
    if len(out) == n:
        for key, expr, normal in ptype.expressions(c):
            _collect(out, lambda e=expr, k=key, nm=normal: ex.parse(e, k, allow_normal=nm, constants=consts,
                                                                   condition=k.endswith(".where")))
    if not out:
        _collect(out, ptype.build, c)
    return out


def case_data(case):
    """(mapping or Case, base folder, source path) of a path, YAML text, dict or Case."""
    if isinstance(case, Case):
        return case, Path.cwd(), None
    if isinstance(case, dict):
        return case, Path.cwd(), None
    if isinstance(case, Path) or (isinstance(case, str) and "\n" not in case and not case.lstrip().startswith("{")
                                  and (case.endswith((".yaml", ".yml")) or Path(case).is_file())):
        path = Path(case)
        if not path.is_file():
            raise CaseError(f"{path}: no such case file")
        try:
            text = path.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise CaseError(f"{path}: cannot read the case file ({type(exc).__name__}: {clip(str(exc), 120)})") from None
        return yaml_text.load(text, str(path)), path.resolve().parent, str(path)
    if isinstance(case, str):
        return yaml_text.load(case, "case text"), Path.cwd(), None
    raise CaseError(f"a case is a path, YAML text or a dict, got {type(case).__name__}")
