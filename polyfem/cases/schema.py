"""The YAML case schema (pydantic), with error messages that name the key path.

Every model forbids unknown keys; a misspelt key is reported with the closest valid one
("elemnt: unknown key; did you mean 'element'?").
"""

from __future__ import annotations

import copy
import math
import re
import typing
from typing import Any, Literal, Union

import numpy as np
from pydantic import (BaseModel, ConfigDict, Field, PrivateAttr, StrictFloat, StrictInt, StrictStr, ValidationError,
                      create_model, field_validator, model_validator)

from polyfem import expressions as ex
from polyfem.cases.paths import check_name
from polyfem.cases.sweep import children
from polyfem.elements.base import get_element
from polyfem.errors import CaseError, ElementError, ExpressionError, MeshError
from polyfem.mesh.generate.families import FAMILIES, OPTIONS, family_hint
from polyfem.mixed import check_pair
from polyfem.results import value_label
from polyfem.suggest import closest
from polyfem.text import clip

# strict: YAML's true/false are not numbers (pydantic would read true as 1)
Expr = Union[StrictStr, StrictInt, StrictFloat]


def _non_finite(value, path: str = ""):
    """The path of the first NaN or infinity in ``value`` (numbers and lists), or None."""
    if isinstance(value, float) and not math.isfinite(value):
        return path
    if isinstance(value, list):
        return next((p for i, v in enumerate(value) if (p := _non_finite(v, f"{path}[{i}]")) is not None), None)
    return None


class _Model(BaseModel):
    # NaN and infinities are refused for every number of a case (validate and run agree)
    model_config = ConfigDict(extra="forbid", populate_by_name=True, allow_inf_nan=False)

    @model_validator(mode="before")
    @classmethod
    def _finite(cls, data):
        if isinstance(data, dict):
            for key, value in data.items():
                bad = _non_finite(value, str(key))
                if bad is not None:
                    raise ValueError(f"{bad}: must be a finite number, got {value if bad == key else 'NaN or inf'}")
        return data


class TetSpec(_Model):
    """``mesh.tetrahedralize``: fill the closed triangle surface with fTetWild tetrahedra;
    level l uses the target edge length ``edge_length · ratio^l``."""

    edge_length: float = Field(gt=0)
    ratio: float = Field(0.5, gt=0, lt=1)


class DomainSpec(_Model):
    """``mesh.domain`` as a shape: ``box: [lo, hi]`` (square and cube families) or ``quad:
    [p0, p1, p2, p3]`` (square families; the bilinear image of the unit square)."""

    box: list[list[float]] | None = None
    quad: list[list[float]] | None = None

    @model_validator(mode="after")
    def _one(self):
        given = [k for k in ("box", "quad") if getattr(self, k) is not None]
        if len(given) != 1:
            raise ValueError("give one of box: [[x0, y0], [x1, y1]] or quad: [p0, p1, p2, p3]")
        return self

    def as_dict(self) -> dict:
        return {k: getattr(self, k) for k in ("box", "quad") if getattr(self, k) is not None}


class _MeshSource(_Model):
    """``mesh:`` one file, a list of files (one level each), or a generated family;
    optionally tetrahedralized (the file or family is then a closed triangle surface).
    The options of the generated families are added from their records (:data:`OPTIONS`)."""

    file: str | None = None
    files: list[str] | None = Field(None, max_length=1000)
    generate: str | None = None
    domain: str | DomainSpec | None = None
    # the sizes are bounded here only against nonsense; budget.check estimates each level's memory
    cells: int | None = Field(None, ge=1, le=10**9)
    n: int | None = Field(None, ge=1, le=10**5)
    levels: int = Field(1, ge=1, le=12)
    start_level: int = Field(0, ge=0, le=30)
    seed: int = Field(0, ge=0, le=2**32 - 1)
    tetrahedralize: TetSpec | None = None

    @model_validator(mode="after")
    def _one_source(self):
        given = [k for k in ("file", "files", "generate") if getattr(self, k) is not None]
        if len(given) != 1:
            raise ValueError("give exactly one of file, files or generate" + (f" (got {', '.join(given)})" if given else ""))
        if self.files is not None and not self.files:
            raise ValueError("files: the list is empty")
        if self.tetrahedralize is not None and self.files is not None:
            raise ValueError("tetrahedralize takes one surface (file or generate), not files")
        if self.file is not None and self.levels > 1 and self.tetrahedralize is None:
            raise ValueError("levels > 1 needs files, generate or tetrahedralize (one file is one level)")
        options = [k for k in OPTIONS if getattr(self, k) is not None]
        if self.generate is None:
            extra = [k for k in ("domain", "cells", "n") if getattr(self, k) is not None] + options
            if extra:
                raise ValueError(f"{extra[0]} only applies to generated meshes (mesh.generate)")
            return self
        if self.generate not in FAMILIES:
            raise ValueError(f"generate: unknown family {self.generate!r}{family_hint(self.generate)} "
                             f"(available: {', '.join(FAMILIES)})")
        fam = FAMILIES[self.generate]
        if isinstance(self.domain, str) and self.domain != fam.domain:
            raise ValueError(f"domain: family {fam.name!r} meshes the {fam.domain}, not {self.domain!r}")
        if isinstance(self.domain, DomainSpec):
            try:
                fam.check_domain(self.domain.as_dict())
            except MeshError as exc:
                raise ValueError(str(exc)) from None
        for k in options:
            if k != "perturb" and k not in fam.options:
                raise ValueError(f"{k}: family {fam.name!r} has no option {k!r} "
                                 f"(its options: {', '.join(fam.options + ('perturb',))})")
        return self

    def family_options(self) -> dict:
        """The family options given (name -> value), and a box or quad ``domain``."""
        out = {k: getattr(self, k) for k in OPTIONS if getattr(self, k) is not None}
        if isinstance(self.domain, DomainSpec):
            out["domain"] = self.domain.as_dict()
        return out


MeshSpec = create_model("MeshSpec", __base__=_MeshSource, __doc__=_MeshSource.__doc__,
                        **{o.name: (o.kind | None, Field(None, description=o.doc, **o.bounds)) for o in OPTIONS.values()})


class BoundaryPartSpec(_Model):
    where: Expr | None = None
    value: Expr | list[Expr] | None = None


class BoundarySpec(_Model):
    dirichlet: Literal["all", "none"] | list[BoundaryPartSpec] = "all"
    neumann: list[BoundaryPartSpec] = []
    constraint: Literal["mean"] | None = None


class MaterialSpec(_Model):
    """``material:`` numbers, or expressions of the case's ``constants`` (resolved by the
    case, so that a sweep over a constant moves the material and the exact solution together)."""

    E: float | str | None = None
    nu: float | str | None = None
    lmbda: float | str | None = Field(None, alias="lambda")
    mu: float | str | None = None
    plane: Literal["strain", "stress"] | None = None

    @model_validator(mode="after")
    def _pair(self):
        en = self.E is not None or self.nu is not None
        lm = self.lmbda is not None or self.mu is not None
        if en == lm or (en and (self.E is None or self.nu is None)) or (lm and (self.lmbda is None or self.mu is None)):
            raise ValueError("give either E and nu, or lambda and mu")
        if not any(isinstance(v, str) for v in (self.E, self.nu, self.lmbda, self.mu)):
            self.check_values()
        return self

    def check_values(self):
        if self.lmbda is not None and self.mu is not None and self.mu > 0 and not self.lmbda > -self.mu:
            # the bulk modulus λ + 2μ/d must be positive (d = 2: λ > −μ; in 3D λ > −2μ/3 is needed)
            raise ValueError(f"material.lambda: must exceed -mu (a positive bulk modulus), got {self.lmbda}")
        if self.E is not None and not self.E > 0:
            raise ValueError(f"material.E: Young's modulus must be positive, got {self.E}")
        if self.mu is not None and not self.mu > 0:
            raise ValueError(f"material.mu: the shear modulus must be positive, got {self.mu}")
        if self.nu is not None and not -1 < self.nu <= 0.5:
            raise ValueError(f"material.nu: Poisson's ratio must lie in (-1, 0.5], got {self.nu}")

    def resolve(self, constants: dict) -> None:
        """Replace expression values by their numbers (``constants``: resolved constants)."""
        for key in ("E", "nu", "lmbda", "mu"):
            v = getattr(self, key)
            if isinstance(v, str):
                name = "lambda" if key == "lmbda" else key
                e = ex.parse(v, f"material.{name}", constants=constants, condition=False)
                if e.free_symbols or not e.is_number:
                    raise ExpressionError(f"material.{name}: {v!r} must be a number (an expression of constants)")
                setattr(self, key, ex.number(e, f"material.{name}"))
        self.check_values()


class ProbeSpec(_Model):
    """``probes[i]``: the FE solution at a point, reported per level."""

    name: str
    at: list[float]
    field: Literal["solution", "displacement", "pressure"] | None = None
    #: a reference value (a number or an expression of the constants, or one per
    #: component): tables add ``name_ratio``
    reference: float | str | list[float | str] | None = None

    def resolve(self, constants: dict, key: str) -> None:
        def num(v, k):
            if not isinstance(v, str):
                return float(v)
            e = ex.parse(v, k, constants=constants, condition=False)
            if e.free_symbols or not e.is_number:
                raise ExpressionError(f"{k}: {v!r} must be a number (an expression of constants)")
            return ex.number(e, k)

        if isinstance(self.reference, list):
            self.reference = [num(v, f"{key}.reference[{i}]") for i, v in enumerate(self.reference)]
        elif self.reference is not None:
            self.reference = num(self.reference, f"{key}.reference")

    @field_validator("name")
    @classmethod
    def _name(cls, v):
        if not v.isidentifier():
            raise ValueError(f"a probe's name is an identifier (letters, digits, _), got {v!r}")
        return v


class SolverSpec(_Model):
    """``solver:``. ``petsc``: distributed assembly and solve (``mpirun -n N polyfem run``)
    with the Krylov method ``ksp`` and preconditioner ``pc``, or any PETSc options in
    ``petsc_options`` (e.g. ``"-ksp_type cg -pc_type hypre"``); ``partition``: how the cells
    are cut into one part per rank — ``auto`` (grid families in slabs generated per rank,
    other meshes along a Morton curve), ``morton``, ``metis`` (METIS on the cells' dual graph;
    both on rank 0, which then sends every rank its part)."""

    method: Literal["auto", "cholmod", "amg", "superlu", "petsc"] = "auto"
    tol: float = Field(1e-10, gt=0, lt=1)
    ksp: str = "cg"
    pc: str = "gamg"
    petsc_options: str | None = None
    partition: Literal["auto", "morton", "metis"] = "auto"

    @model_validator(mode="after")
    def _petsc_keys(self):
        given = [k for k in ("ksp", "pc", "petsc_options", "partition") if k in self.model_fields_set]
        if given and self.method != "petsc":
            raise ValueError(f"{given[0]}: applies to method: petsc, not {self.method}")
        return self


class OutputSpec(_Model):
    """``output:``. ``format``: the mesh files of the levels — ``vtu`` (one VTU per level
    and a ``.pvd`` collection), ``xdmf`` (one ``.xdmf`` temporal collection of the levels
    with one HDF5 file), ``none``; on several ranks (``solver.method: petsc``) both write one
    piece per rank and an index. ``vtu: false`` is the older spelling of ``format: none``."""

    dir: str | None = None
    format: Literal["vtu", "xdmf", "none"] = "vtu"
    vtu: bool | None = None
    png: bool = True
    plot: bool = True
    json_: bool = Field(True, alias="json")
    view: list[float] | None = None  # png: the direction from the model towards the camera
    up: list[float] | None = None  # png: the direction that is up in the picture

    @field_validator("view", "up")
    @classmethod
    def _direction(cls, v):
        if v is not None and (len(v) != 3 or not any(v)):
            raise ValueError(f"a non-zero direction of 3 components, got {v}")
        return v

    @model_validator(mode="after")
    def _vtu_alias(self):
        if self.vtu is False:
            if "format" in self.model_fields_set and self.format != "none":
                raise ValueError(f"vtu: false contradicts format: {self.format} (give only format)")
            self.format = "none"
        return self


GEOMETRY_PROBLEMS = ("geodesics", "curvature", "smoothing", "editing", "parameterization")


#: the ``geometry:`` keys of each geometry problem
GEOMETRY_KEYS = {
    "geodesics": ("sources", "t"),
    "curvature": ("kind",),
    "smoothing": ("t", "steps", "flow"),
    "editing": ("anchors", "handles", "move", "rotations", "weights"),
    "parameterization": ("boundary", "fill_holes", "patch"),
}


class PatchSpec(_Model):
    """``geometry.patch:`` the geodesic ball of ``radius`` around vertex ``source``."""

    source: int = Field(ge=0)
    radius: float = Field(gt=0)


class GeometrySpec(_Model):
    """``geometry:`` of the geometry-processing problems (polyfem.geometry). Vertex sets are
    conditions in x, y, z (``where``-style expressions) or lists of vertex indices."""

    sources: str | list[int] | None = None  # geodesics
    t: float | None = Field(None, gt=0)  # geodesics (heat time; default h²), smoothing (step)
    steps: int = Field(1, ge=1, le=10_000)  # smoothing
    flow: bool = True  # smoothing: mean-curvature flow (operators rebuilt every step)
    kind: Literal["mean", "gaussian"] = "mean"  # curvature
    anchors: str | list[int] | None = None  # editing
    handles: str | list[int] | None = None  # editing
    move: list[float] | None = None  # editing: the handles' translation
    rotations: Literal["none", "arap"] = "none"  # editing
    weights: float | None = Field(None, gt=0)  # editing: soft constraints (None: hard)
    boundary: Literal["circle", "square"] = "circle"  # parameterization
    fill_holes: bool = False  # parameterization: close every boundary loop but the longest
    patch: PatchSpec | None = None  # parameterization: a geodesic disk cut out of a closed surface


class ElementCaseSpec(_Model):
    model_config = ConfigDict(extra="allow", populate_by_name=True, allow_inf_nan=False)
    name: str


class Case(_Model):
    """A case file: one problem, a mesh (or a convergence study over meshes), an element.

    ``raw`` is the mapping it was validated from (expressions of constants unresolved): a
    sweep or an override starts again from it."""

    _raw: dict | None = PrivateAttr(default=None)

    @property
    def raw(self) -> dict:
        if self._raw is not None:
            return copy.deepcopy(self._raw)
        return self.model_dump(by_alias=True, exclude_unset=True) | ({"sweep": self.sweep} if self.sweep else {})

    problem: Literal["poisson", "elasticity", "eigen", "geodesics", "curvature", "smoothing", "editing",
                     "parameterization"]
    name: str | None = None
    description: str | None = None
    mesh: MeshSpec
    element: str | ElementCaseSpec = "p1"
    exact: Expr | list[Expr] | None = None
    rhs: Expr | None = None
    body_force: list[Expr] | None = None
    rhs_mode: Literal["lumped", "consistent", "mass"] = "lumped"
    surface: str | None = None
    boundary: BoundarySpec = BoundarySpec()
    material: MaterialSpec | None = None
    formulation: Literal["displacement", "mixed"] = "displacement"
    exact_pressure: Expr | None = None
    bubbles: bool | None = None
    solver: SolverSpec = SolverSpec()
    output: OutputSpec = OutputSpec()
    constants: dict[str, Expr] | None = None
    probes: list[ProbeSpec] = []
    sweep: dict[str, list[Any]] | None = None
    sweep_exclude: list[dict[str, Any]] | None = None
    n_eigen: int | None = Field(None, ge=1, le=1000)
    mass: Literal["lumped", "consistent"] | None = None
    geometry: GeometrySpec | None = None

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
        if self.solver.method == "petsc" and self.problem not in ("poisson", "elasticity", "eigen"):
            raise ValueError(f"solver.method: petsc solves poisson, elasticity and eigen, not problem {self.problem}")
        if self.problem in GEOMETRY_PROBLEMS:
            return self._check_geometry()
        if self.geometry is not None:
            raise ValueError(f"geometry: is for the problems {', '.join(GEOMETRY_PROBLEMS)}, not {self.problem}")
        if self.problem == "eigen":
            given = [k for k in ("exact", "rhs", "body_force", "material", "surface", "constants") if getattr(self, k) is not None]
            given += ["probes"] if self.probes else []
            given += [k for k in ("formulation", "exact_pressure", "bubbles") if k in self.model_fields_set]
            if given:
                raise ValueError(f"{given[0]} does not apply to problem eigen (it takes n_eigen and mass)")
            if "boundary" in self.model_fields_set:
                b = self.boundary
                if not isinstance(b.dirichlet, str) or b.neumann or b.constraint:
                    raise ValueError("problem eigen takes boundary: {dirichlet: all} (u = 0 on the whole boundary) "
                                     "or {dirichlet: none} (natural boundary); parts, neumann and constraint do not apply")
            return self
        if self.n_eigen is not None or self.mass is not None:
            raise ValueError("n_eigen and mass are for problem eigen")
        self._check_probes()
        if self.problem == "elasticity":
            if self.material is None:
                raise ValueError("problem elasticity needs material: {E: ..., nu: ...}")
            try:
                self.material.resolve(ex.constants(self.constants))
            except ExpressionError as exc:
                raise ValueError(str(exc)) from None
            if self.material.nu == 0.5 and self.material.plane != "stress" and self.formulation != "mixed":
                raise ValueError("material: nu = 0.5 (incompressible) needs plane: stress or formulation: mixed")
            if self.material.nu == 0.5 and self.formulation == "mixed" and self.exact is not None \
                    and self.material.plane != "stress" and self.exact_pressure is None:
                raise ValueError("material: nu = 0.5 with an exact displacement: the pressure of an incompressible "
                                 "solution is not derived from it; give exact_pressure, use nu < 0.5, or body_force "
                                 "instead of exact")
            if self.exact_pressure is not None and self.exact is None:
                raise ValueError("exact_pressure: goes with an exact displacement (its pressure)")
            if self.rhs is not None:
                raise ValueError("rhs is for poisson; elasticity takes body_force: [fx, fy(, fz)]")
            if self.exact is not None and not isinstance(self.exact, list):
                raise ValueError("exact: an elasticity solution is a list of components, e.g. ['0.1*x*y', '0']")
            fam = FAMILIES.get(self.mesh.generate) if self.mesh.generate else None
            if self.formulation == "mixed":
                self._check_pair(fam)
            elif self.bubbles is not None:
                raise ValueError("bubbles: enrich the displacement of formulation: mixed (not of the displacement "
                                 "formulation)")
            if self.material.plane is not None and fam is not None and fam.kind == "volume":
                raise ValueError(f"material.plane: {self.material.plane} applies to 2D meshes; family "
                                 f"{fam.name!r} is a volume mesh (the 3D law)")
        else:
            if self.material is not None:
                raise ValueError("material is for elasticity")
            for key in ("formulation", "exact_pressure", "bubbles"):
                if key in self.model_fields_set:
                    raise ValueError(f"{key} is for elasticity (formulation: mixed)")
            if self.body_force is not None:
                raise ValueError("body_force is for elasticity; poisson takes rhs")
            if isinstance(self.exact, list):
                raise ValueError("exact: a poisson solution is one expression")
        if self.exact is not None and self.rhs is not None:
            raise ValueError("give exact (f is derived from it) or rhs, not both")
        return self

    def _check_pair(self, fam):
        """formulation: mixed needs an element with a u–p pair on the mesh's kind."""
        name, params = self.element_name_params()
        try:
            spec = get_element(name)
            alias = {p.yaml: k for k, p in spec.parameters.items() if p.yaml}
            check_pair(name, {alias.get(k, k): v for k, v in params.items()},
                       None if fam is None or self.mesh.tetrahedralize is not None else (fam.kind,))
        except ElementError as exc:
            raise ValueError(f"element: {exc}") from None

    def _check_probes(self):
        """Names unique, the field the problem's unknown, and (for generated meshes) the
        point inside the domain; a file's mesh is checked when it is read."""
        want = "displacement" if self.problem == "elasticity" else "solution"
        fam = FAMILIES.get(self.mesh.generate) if self.mesh.generate else None
        names = [p.name for p in self.probes]
        for i, p in enumerate(self.probes):
            key = f"probes[{i}]"
            if names.index(p.name) != i:
                raise ValueError(f"{key}.name: {p.name!r} is used twice")
            try:
                p.resolve(ex.constants(self.constants), key)
            except ExpressionError as exc:
                raise ValueError(str(exc)) from None
            if p.field == "pressure" and self.problem == "elasticity":
                if self.formulation != "mixed":
                    raise ValueError(f"{key}.field: pressure is a field of formulation: mixed")
            elif p.field is not None and p.field != want:
                raise ValueError(f"{key}.field: problem {self.problem} has the field {want!r}"
                                 + (" (and 'pressure' with formulation: mixed)" if self.problem == "elasticity" else "")
                                 + f", not {p.field!r}")
            # a vector probe takes one reference per component, or one number (its last component)
            vector = self.problem == "elasticity" and p.field != "pressure"
            ref = p.reference
            if isinstance(ref, list) and not vector:
                raise ValueError(f"{key}.reference: the {p.field or want} is a scalar field; give one number, got {ref}")
            if ref is not None and not any(ref if isinstance(ref, list) else [ref]):
                raise ValueError(f"{key}.reference: the tables give the ratio to the reference; it must not be 0")
            if fam is None or self.mesh.tetrahedralize is not None:
                continue
            if fam.kind == "surface":
                raise ValueError(f"{key}: probes need a planar or volume mesh; {fam.name!r} is a surface")
            dim = 2 if fam.kind == "planar" else 3
            if len(p.at) != dim:
                raise ValueError(f"{key}.at: a point of the {dim}D mesh {fam.name!r} has {dim} coordinates, "
                                 f"got {p.at}")
            if isinstance(ref, list) and len(ref) != dim:
                raise ValueError(f"{key}.reference: the displacement of the {dim}D mesh {fam.name!r} has {dim} "
                                 f"components, got {len(ref)}")
            domain = self.mesh.domain.as_dict() if isinstance(self.mesh.domain, DomainSpec) else None
            if not fam.contains(np.asarray(p.at, dtype=float), domain):
                raise ValueError(f"{key}.at: {p.at} is outside the domain of the mesh")

    def _check_geometry(self):
        g = self.geometry or GeometrySpec()
        self.geometry = g
        fe = [k for k in ("rhs", "body_force", "material", "exact_pressure", "bubbles", "n_eigen", "mass", "surface")
              if getattr(self, k) is not None] + [k for k in ("boundary", "formulation", "rhs_mode")
                                                  if k in self.model_fields_set]
        fe += ["probes"] if self.probes else []
        if fe:
            raise ValueError(f"{fe[0]} does not apply to problem {self.problem} (its parameters go under geometry:)")
        allowed = GEOMETRY_KEYS[self.problem]
        stray = [k for k in GeometrySpec.model_fields if k in g.model_fields_set and k not in allowed]
        if stray:
            raise ValueError(f"geometry.{stray[0]} does not apply to problem {self.problem} (its keys: "
                             f"{', '.join(allowed)})")
        need = {"geodesics": ["sources"], "editing": ["anchors", "handles", "move"], "smoothing": ["t"]}
        for key in need.get(self.problem, []):
            if getattr(g, key) is None:
                raise ValueError(f"geometry.{key}: problem {self.problem} needs it")
        if self.problem == "editing" and len(g.move) not in (2, 3):
            raise ValueError(f"geometry.move: a translation of 2 or 3 components, got {g.move}")
        if self.exact is not None and (isinstance(self.exact, list) or self.problem not in ("geodesics", "curvature")):
            raise ValueError("exact: for geodesics and curvature, one expression of x, y, z (the exact distance or "
                             "curvature)")
        return self

    def element_name_params(self) -> tuple[str, dict]:
        if isinstance(self.element, str):
            return self.element, {}
        extra = dict(self.element.model_extra or {})
        return self.element.name, extra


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
            combo = ", ".join(f"{k}={value_label(v)}" for k, v in values.items())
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
    """Validate a case mapping; raises :class:`CaseError` naming the key path."""
    where = f"{source}: " if source else ""
    if not isinstance(data, dict):
        raise CaseError(f"{where}a case must be a mapping of keys (problem:, mesh:, element:, ...), got {type(data).__name__}")
    if data.get("sweep") is not None:
        return _parse_sweep(data, where)
    try:
        case = Case.model_validate(data)
        case._raw = copy.deepcopy(data)
        return case
    except ValidationError as exc:
        lines = []
        seen = set()
        for err in exc.errors():
            loc = tuple(err["loc"])
            path = _loc_str(loc)
            if err["type"] == "extra_forbidden":
                valid = _fields_at(Case, loc[:-1]) or []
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
