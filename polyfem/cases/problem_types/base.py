"""The problem-type interface and its registry.

A problem type is what a case's ``problem:`` names. It declares its schema fragment (the
top-level case keys it takes, as pydantic field definitions), checks a validated case,
builds its problem object, checks and solves one mesh level, and names the point fields its
levels write. The schema (:func:`polyfem.cases.schema.parse_case`), the runner, ``polyfem
validate``, the CLI's help and the docs' problem table all read :func:`problem_types`.

Out-of-tree problem types register through the ``polyfem.problems`` entry point group::

    [project.entry-points."polyfem.problems"]
    heat = "my_package.heat:Heat"

or with :func:`register_problem` at run time.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Any, ClassVar

from polyfem.elements.base import get_element
from polyfem.errors import CaseError, ElementError, PolyfemError
from polyfem.lazy import lazy_module
from polyfem.suggest import closest

ENTRY_POINT_GROUP = "polyfem.problems"

metadata = lazy_module("importlib.metadata")  # read when a name is not a built-in one


@dataclass
class Level:
    """One mesh level handed to :meth:`ProblemType.solve`.

    Attributes
    ----------
    label : str
        The level's name (``voronoi_2``, a file's stem).
    index : int
        Its position in the case's levels (0 is the first).
    mesh : polyfem.Mesh
        The level's mesh (with ``solver.method: petsc`` on several ranks: this rank's part's
        mesh).
    part : polyfem.mesh.partition.MeshPart or None
        This rank's part of a distributed level, else None.
    t_mesh : float
        Seconds spent loading (or generating) the mesh.
    """

    label: str
    index: int
    mesh: Any
    part: Any = None
    t_mesh: float = 0.0


class ProblemType:
    """Base class of a problem type: subclass it, set the class attributes and override
    :meth:`solve` (and whichever other step differs from the default).

    Attributes
    ----------
    name : str
        What ``problem:`` says.
    summary : str
        One line for ``polyfem --help``, ``polyfem problems`` and the docs.
    keys : dict
        The top-level case keys of this problem beyond the shared ones (``mesh``,
        ``element``, ``solver``, ``output``, ``constants``, ``name``, ...): key ->
        ``(annotation, default)`` or ``(annotation, pydantic.Field(...))``, as
        :func:`pydantic.create_model` takes them.
    outputs : tuple of str
        The point fields a level of this problem writes (VTU, XDMF, PNG).
    petsc : bool
        Whether ``solver.method: petsc`` runs it.
    """

    name: ClassVar[str] = ""
    summary: ClassVar[str] = ""
    keys: ClassVar[dict[str, tuple]] = {}
    outputs: ClassVar[tuple[str, ...]] = ("solution",)
    petsc: ClassVar[bool] = False

    def key_names(self) -> list[str]:
        """The keys of this problem as the tables list them (default: :attr:`keys`)."""
        return list(self.keys)

    def check(self, case) -> None:
        """Consistency of a case whose keys have their types (raise ``ValueError`` with the
        key path; the schema reports it as one line)."""

    def expressions(self, case) -> list[tuple[str, object, bool]]:
        """(key, expression, may use the normal n) of every expression of the case, for
        ``validate`` to parse before anything is built."""
        return []

    def element(self, case):
        """The case's element (an :class:`~polyfem.elements.base.ElementSpec`); raise
        :class:`~polyfem.errors.CaseError` naming ``element:``."""
        return self.resolve_element(*case.element_name_params())

    def resolve_element(self, name: str, params: dict):
        """The element ``name`` with its YAML parameters ``params`` (default: any
        registered element family, :func:`polyfem.elements.base.get_element`)."""
        try:
            alias = {spec.yaml: key for key, spec in get_element(name).parameters.items() if spec.yaml}
            return get_element(name, **{alias.get(k, k): v for k, v in params.items()})
        except ElementError as exc:
            raise CaseError(f"element: {exc}") from None

    def build(self, case):
        """The problem object shared by every level (or None)."""
        return None

    def check_level(self, case, problem, element, mesh, index: int) -> None:
        """What ``validate`` checks on a level's mesh without solving (level 0: everything the
        solve would refuse; later levels: what differs, e.g. the element on the mesh)."""

    def solve(self, case, problem, element, level: Level):
        """One level: a :class:`polyfem.results.LevelResult`."""
        raise NotImplementedError

    def describe(self, case, problem, mesh) -> dict | None:
        """What ``results.json`` records of the problem beside the levels (elasticity: the
        law and its Lamé parameters), from the first level's mesh; None for nothing."""
        return None

    def unknowns(self, case, dim: int) -> tuple[int, int]:
        """(components per node, extra unknowns per vertex) for the memory estimate of a
        level before it is built (:mod:`polyfem.cases.budget`)."""
        return 1, 0


_REGISTRY: dict[str, ProblemType] = {}
_loaded = False


def register_problem(cls_or_obj, replace: bool = False) -> ProblemType:
    """Add a problem type (a :class:`ProblemType` subclass or instance) to the registry.

    Parameters
    ----------
    cls_or_obj : type or ProblemType
    replace : bool
        Allow a name that is registered already (else a :class:`~polyfem.errors.CaseError`).

    Returns
    -------
    The registered instance.
    """
    obj = cls_or_obj() if isinstance(cls_or_obj, type) else cls_or_obj
    if not isinstance(obj, ProblemType):
        raise CaseError(f"register_problem: {cls_or_obj!r} is not a polyfem ProblemType")
    if not obj.name or not obj.name.isidentifier():
        raise CaseError(f"register_problem: {type(obj).__name__}.name must be an identifier, got {obj.name!r}")
    if obj.name in _REGISTRY and not replace and type(_REGISTRY[obj.name]) is not type(obj):
        raise CaseError(f"register_problem: problem {obj.name!r} is registered already "
                        f"({type(_REGISTRY[obj.name]).__module__}); pass replace=True to override it")
    _REGISTRY[obj.name] = obj
    return obj


def unregister_problem(name: str) -> None:
    """Remove a problem type (tests, interactive sessions)."""
    _REGISTRY.pop(name, None)


def _load_entry_points() -> None:
    """The problem types of installed plug-in packages (once); a plug-in that fails to
    load is a warning naming it, not an error of every case."""
    global _loaded
    if _loaded:
        return
    _loaded = True
    for ep in metadata.entry_points(group=ENTRY_POINT_GROUP):
        if ep.name in _REGISTRY:
            continue
        try:
            register_problem(ep.load())
        except (ImportError, AttributeError, PolyfemError, TypeError) as exc:
            warnings.warn(f"problem plug-in {ep.name!r} ({ep.value}) failed to load: {type(exc).__name__}: {exc}",
                          stacklevel=2)


def problem_types() -> dict[str, ProblemType]:
    """Every registered problem type, name -> instance (built-ins first, then plug-ins).

    Examples
    --------
    >>> from polyfem.cases.problem_types import problem_types
    >>> list(problem_types())[:3]
    ['poisson', 'elasticity', 'eigen']
    >>> problem_types()["elasticity"].outputs[:2]
    ('displacement', 'displacement_magnitude')
    """
    _load_entry_points()
    return dict(_REGISTRY)


def problem_type(name) -> ProblemType:
    """The problem type ``name``; a :class:`~polyfem.errors.CaseError` naming the
    registered ones (and the closest) otherwise."""
    if isinstance(name, str) and name in _REGISTRY:  # a built-in: the plug-ins are not looked up
        return _REGISTRY[name]
    types = problem_types()
    if isinstance(name, str) and name in types:
        return types[name]
    names = list(types)
    close = closest(name, names) if isinstance(name, str) else None
    hint = f"; did you mean {close!r}?" if close else ""
    listed = ", ".join(repr(n) for n in names[:-1]) + f" or {names[-1]!r}"
    raise CaseError(f"problem: must be {listed}, got {name!r}{hint}")
