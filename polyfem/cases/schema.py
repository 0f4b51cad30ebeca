"""The YAML case schema (pydantic), with error messages that name the key path.

Every model forbids unknown keys; a misspelt key is reported with the closest valid one
("elemnt: unknown key; did you mean 'element'?").
"""

from __future__ import annotations

import copy
import re
import typing
from typing import Any

from pydantic import BaseModel, PrivateAttr, ValidationError, create_model, field_validator, model_validator

from polyfem.cases.paths import check_name
from polyfem.cases.problem_types import ProblemType, problem_type, problem_types
from polyfem.cases.specs import ElementCaseSpec, Expr, MeshSpec, Model, OutputSpec, SolverSpec
from polyfem.cases.sweep import children
from polyfem.errors import CaseError
from polyfem.suggest import closest
from polyfem.text import clip
from polyfem.lazy import lazy_module

# loaded when first used (start-up time of the command)
results = lazy_module("polyfem.results")

#: the keys every case takes, whatever its problem (the problem types add their own)
SHARED_KEYS = ("problem", "name", "description", "mesh", "element", "solver", "output", "constants", "sweep",
               "sweep_exclude")


class Case(Model):
    """A case file: one problem, a mesh (or a convergence study over meshes), an element.

    The keys shared by every problem are declared here; each problem type adds its own
    (:attr:`polyfem.cases.problem_types.ProblemType.keys`), and a case is an instance of the
    subclass :func:`case_model` builds for its problem.

    ``raw`` is the mapping it was validated from (expressions of constants unresolved): a
    sweep or an override starts again from it."""

    _raw: dict | None = PrivateAttr(default=None)

    @property
    def raw(self) -> dict:
        if self._raw is not None:
            return copy.deepcopy(self._raw)
        return self.model_dump(by_alias=True, exclude_unset=True) | ({"sweep": self.sweep} if self.sweep else {})

    problem: str
    name: str | None = None
    description: str | None = None
    mesh: MeshSpec
    element: str | ElementCaseSpec = "p1"
    solver: SolverSpec = SolverSpec()
    output: OutputSpec = OutputSpec()
    constants: dict[str, Expr] | None = None
    sweep: dict[str, list[Any]] | None = None
    sweep_exclude: list[dict[str, Any]] | None = None

    def __reduce__(self):
        # the class of a case is built per problem type at run time (case_model): a pickled
        # case (sent to a sweep's worker process) is validated again from its mapping
        return _unpickle_case, (self.raw,)

    @property
    def problem_type(self) -> ProblemType:
        """The registered :class:`~polyfem.cases.problem_types.ProblemType` of ``problem``."""
        return problem_type(self.problem)

    @field_validator("name")
    @classmethod
    def _name(cls, v):
        if v is not None:
            try:
                check_name(v)
            except CaseError as exc:
                raise ValueError(str(exc).removeprefix("name: ")) from None
        return v

    @field_validator("element", mode="before")
    @classmethod
    def _element(cls, v):
        if isinstance(v, dict) and "name" not in v:
            raise ValueError("an element given as a mapping needs a name, e.g. {name: p1}")
        return v

    @model_validator(mode="after")
    def _consistent(self):
        if self.sweep_exclude is not None and not self.sweep:
            raise ValueError("sweep_exclude: goes with sweep")
        ptype = problem_type(self.problem)
        if self.solver.method == "petsc" and not ptype.petsc:
            runs = ", ".join(n for n, t in problem_types().items() if t.petsc)
            raise ValueError(f"solver.method: petsc solves {runs}, not problem {self.problem}")
        ptype.check(self)
        return self

    def element_name_params(self) -> tuple[str, dict]:
        if isinstance(self.element, str):
            return self.element, {}
        extra = dict(self.element.model_extra or {})
        return self.element.name, extra


def _unpickle_case(raw: dict) -> Case:
    return parse_case(raw)


_MODELS: dict[str, tuple[ProblemType, type]] = {}


def case_model(ptype: ProblemType) -> type[Case]:
    """The case model of a problem type: :class:`Case` with the type's keys (built once per
    registered type)."""
    got = _MODELS.get(ptype.name)
    if got is None or got[0] is not ptype:
        clash = [k for k in ptype.keys if k in SHARED_KEYS]
        if clash:
            raise CaseError(f"problem type {ptype.name!r}: key {clash[0]!r} is one of the shared keys "
                            f"({', '.join(SHARED_KEYS)})")
        try:
            model = create_model(f"{type(ptype).__name__}Case", __base__=Case, __doc__=Case.__doc__, **ptype.keys)
        except Exception as exc:  # a plug-in's malformed keys: pydantic raises many kinds (SyntaxError too)
            raise CaseError(f"problem type {ptype.name!r}: its keys are not a valid schema fragment "
                            f"({type(exc).__name__}: {clip(str(exc).splitlines()[0], 160)})") from None
        got = _MODELS[ptype.name] = (ptype, model)
    return got[1]


def _foreign_key(data: dict, ptype: ProblemType) -> str | None:
    """The first key of ``data`` that another problem type takes and this one does not."""
    own = set(SHARED_KEYS) | set(ptype.keys)
    for key, value in data.items():
        if key in own or value is None:
            continue
        owners = [n for n, t in problem_types().items() if key in t.keys]
        if owners:
            where = "; its parameters go under geometry:" if "geometry" in ptype.keys else ""
            return (f"{key} does not apply to problem {ptype.name} (a key of {', '.join(owners)}; "
                    f"{ptype.name} takes {', '.join(ptype.keys) or 'only the shared keys'}{where})")
    return None


def _fields_at(model, loc) -> list[str] | None:
    """Valid keys of the model reached by following ``loc`` from ``model``."""
    for part in loc:
        if isinstance(part, int):
            continue
        fields = getattr(model, "model_fields", None)
        if fields is None:
            return None
        if part not in fields and part not in {f.alias for f in fields.values() if f.alias}:
            # pydantic inserts union member names (e.g. 'list[BoundaryPartSpec]') into loc
            continue
        fname = part if part in fields else next(k for k, f in fields.items() if f.alias == part)
        model = _model_of(fields[fname].annotation)
        if model is None:
            return None
    fields = getattr(model, "model_fields", None)
    if fields is None:
        return None
    return [f.alias or k for k, f in fields.items()]


def _model_of(annotation):
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation
    for arg in typing.get_args(annotation):
        m = _model_of(arg)
        if m is not None:
            return m
    return None


def _loc_str(loc) -> str:
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        elif part in ("str", "float", "int", "list[...]", "function-after[_one_source(), MeshSpec]", "function-after[_one_source(), _MeshSource]") or "[" in str(part) or part in {"ElementCaseSpec", "BoundaryPartSpec"}:
            continue
        else:
            out += ("." if out else "") + str(part)
    return out or "(top level)"


def _parse_sweep(data: dict, where: str) -> Case:
    """A case with ``sweep:``: every combination must be a valid case (errors name it)."""
    try:
        kids = children(data)
    except CaseError as exc:
        raise CaseError(where + str(exc)) from None
    for values, child in kids:
        try:
            parse_case(child)
        except CaseError as exc:
            combo = ", ".join(f"{k}={results.value_label(v)}" for k, v in values.items())
            raise CaseError(f"{where}sweep combination {combo}: {exc}") from None
    try:
        base = parse_case({k: v for k, v in data.items() if k not in ("sweep", "sweep_exclude")})
    except CaseError:  # the base is completed by the swept keys (e.g. the material)
        base = parse_case(kids[0][1])
    base.sweep = data["sweep"]
    base.sweep_exclude = data.get("sweep_exclude")
    base._raw = copy.deepcopy(data)
    return base


_KINDS = {"string_type": "an expression (text)", "int_type": "an integer", "float_type": "a number",
          "list_type": "a list", "dict_type": "a mapping", "model_type": "a mapping", "bool_type": "true or false"}


def parse_case(data: Any, source: str | None = None) -> Case:
    """Validate a case mapping; raises :class:`CaseError` naming the key path.

    The problem type named by ``problem:`` decides which keys the case takes
    (:func:`case_model`).

    Examples
    --------
    >>> from polyfem.cases import parse_case
    >>> c = parse_case({"problem": "poisson", "mesh": {"generate": "voronoi"}, "exact": "x*y"})
    >>> c.problem_type.name, c.element_name_params()
    ('poisson', ('p1', {}))
    >>> parse_case({"problem": "poisson", "mesh": {"generate": "voronoi"}, "exakt": "x*y"})
    Traceback (most recent call last):
    ...
    polyfem.errors.CaseError: exakt: unknown key; did you mean 'exact'?
    """
    where = f"{source}: " if source else ""
    if not isinstance(data, dict):
        raise CaseError(f"{where}a case must be a mapping of keys (problem:, mesh:, element:, ...), got {type(data).__name__}")
    if data.get("sweep") is not None:
        return _parse_sweep(data, where)
    if "problem" not in data:
        raise CaseError(f"{where}problem: required key is missing (one of {', '.join(problem_types())})")
    try:
        ptype = problem_type(data["problem"])
    except CaseError as exc:
        raise CaseError(where + str(exc)) from None
    foreign = _foreign_key(data, ptype)
    if foreign is not None:
        raise CaseError(where + foreign)
    model = case_model(ptype)
    given = data
    # another problem's key set to null is no key (as the same key of this problem would be)
    data = {k: v for k, v in data.items() if v is not None or k in SHARED_KEYS or k in ptype.keys
            or not any(k in t.keys for t in problem_types().values())}
    try:
        case = model.model_validate(data)
        case._raw = copy.deepcopy(given)
        return case
    except ValidationError as exc:
        lines = []
        seen = set()
        for err in exc.errors():
            loc = tuple(err["loc"])
            path = _loc_str(loc)
            if err["type"] == "extra_forbidden":
                valid = _fields_at(model, loc[:-1]) or []
                close = closest(loc[-1], valid)
                hint = f"; did you mean {close!r}?" if close else f" (valid keys: {', '.join(valid)})"
                msg = f"{path}: unknown key{hint}"
            elif err["type"] == "missing":
                msg = f"{path}: required key is missing"
            elif err["type"] == "literal_error":
                msg = f"{path}: {err['msg'].replace('Input should be', 'must be')}, got {err.get('input')!r}"
            else:
                text = err["msg"].replace("Value error, ", "")
                msg = f"{path}: {text}" + (f" (got {clip(err.get('input'))})" if err["type"] not in ("value_error",) and not isinstance(err.get("input"), dict) else "")
                if text.startswith(path + "."):  # the message names a deeper key itself
                    msg = text
                elif re.match(r"[A-Za-z_]\w*(\[\d+\])*: must be a finite number", text):  # a key of this model
                    msg = text if path == "(top level)" else f"{path}.{text}"
            if path == "(top level)":
                msg = msg.split(": ", 1)[1]
            if msg not in seen:
                seen.add(msg)
                lines.append((path, err["type"], msg, err.get("input")))
        # a union reports one error per member: at one key, a member's own message beats the
        # other members' type errors ("Input should be a valid string"); type errors alone
        # are one line naming what the key takes
        merged = []
        for p, t, m, given in lines:
            same = [x for x in lines if x[0] == p]
            if t.endswith("_type") and len(same) > 1:
                if all(x[1].endswith("_type") for x in same) and same[0][2] == m:
                    kinds = [_KINDS.get(x[1], x[1].removesuffix("_type")) for x in same]
                    merged.append((p, t, f"{p}: expected {' or '.join(dict.fromkeys(kinds))}, got {clip(given)}"))
                continue
            merged.append((p, t, m))
        lines = merged
        # ... and keep the deepest ones under a common key
        paths = [p for p, _, _ in lines]
        lines = [m for p, t, m in lines
                 if not (t != "extra_forbidden" and any(q != p and q.startswith(p) and q[len(p)] in ".[" for q in paths))]
        # a key that belongs to one union member makes the others report noise: keep the first few
        if len(lines) == 1:
            raise CaseError(where + lines[0]) from None
        raise CaseError(where + "invalid case:\n  " + "\n  ".join(lines[:6])) from None
