"""The pieces of the YAML case schema (pydantic models) that the problem types share: the
mesh, boundary, material, probe, solver, output and geometry sections.

Every model forbids unknown keys; :func:`polyfem.cases.schema.parse_case` turns pydantic's
errors into one line per key path."""

from __future__ import annotations

import math
from typing import Literal, Union

from pydantic import BaseModel, ConfigDict, Field, StrictFloat, StrictInt, StrictStr, create_model, field_validator, model_validator

from polyfem.errors import ExpressionError, MeshError
from polyfem.mesh.generate.families import FAMILIES, OPTIONS, family_hint
from polyfem.lazy import lazy_module

ex = lazy_module("polyfem.expressions")  # loaded with the first expression (start-up time)

# strict: YAML's true/false are not numbers (pydantic would read true as 1)
Expr = Union[StrictStr, StrictInt, StrictFloat]


def _non_finite(value, path: str = ""):
    """The path of the first NaN or infinity in ``value`` (numbers and lists), or None."""
    if isinstance(value, float) and not math.isfinite(value):
        return path
    if isinstance(value, list):
        return next((p for i, v in enumerate(value) if (p := _non_finite(v, f"{path}[{i}]")) is not None), None)
    return None


class Model(BaseModel):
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


class TetSpec(Model):
    """``mesh.tetrahedralize``: fill the closed triangle surface with fTetWild tetrahedra;
    level l uses the target edge length ``edge_length · ratio^l``; ``fill_holes`` and
    ``decimate`` prepare a scanned surface first."""

    edge_length: float = Field(gt=0)
    ratio: float = Field(0.5, gt=0, lt=1)
    #: close the surface's holes first (a fan of triangles in every boundary loop: scans)
    fill_holes: bool = False
    #: remove this fraction of the surface's triangles first (VTK's quadric decimation)
    decimate: float = Field(0.0, ge=0, lt=1)
    #: fTetWild may simplify the surface within its envelope of ``epsilon`` (relative to the
    #: bounding-box diagonal): a detailed scan then no longer sets the cell size near it
    simplify: bool = False
    epsilon: float = Field(1e-3, gt=0, le=0.1)

    def ftetwild(self) -> dict:
        """The options handed to fTetWild."""
        return {"simplify": self.simplify, "epsilon": self.epsilon}


class PolyhedralSpec(TetSpec):
    """``mesh.polyhedral``: fill the closed triangle surface with polyhedra
    (:func:`polyfem.mesh.generate.polyhedral_mesh`): ``dual``, the dual of its fTetWild
    tetrahedra of edge length ``edge_length · ratio^l`` cut at the surface, or ``voronoi``,
    Voronoi cells of width ``edge_length · ratio^l`` bounded by the surface's tangent planes
    (seeds from ``mesh.seed``); the surface's cell tags become boundary tags."""

    method: Literal["dual", "voronoi"] = "dual"


class DomainSpec(Model):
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


class _MeshSource(Model):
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
    polyhedral: PolyhedralSpec | None = None

    @property
    def volume_fill(self) -> TetSpec | None:
        """``tetrahedralize`` or ``polyhedral``: the surface is filled (None: it is the mesh)."""
        return self.tetrahedralize if self.tetrahedralize is not None else self.polyhedral

    @model_validator(mode="after")
    def _one_source(self):
        given = [k for k in ("file", "files", "generate") if getattr(self, k) is not None]
        if len(given) != 1:
            raise ValueError("give exactly one of file, files or generate" + (f" (got {', '.join(given)})" if given else ""))
        if self.files is not None and not self.files:
            raise ValueError("files: the list is empty")
        if self.tetrahedralize is not None and self.polyhedral is not None:
            raise ValueError("give one of tetrahedralize (tetrahedra) or polyhedral (polyhedra) of the surface")
        fill = "tetrahedralize" if self.tetrahedralize is not None else "polyhedral"
        if self.volume_fill is not None and self.files is not None:
            raise ValueError(f"{fill} takes one surface (file or generate), not files")
        if self.file is not None and self.levels > 1 and self.volume_fill is None:
            raise ValueError("levels > 1 needs files, generate, tetrahedralize or polyhedral (one file is one level)")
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


class BoundaryPartSpec(Model):
    """A part of the boundary: the facets that satisfy ``where`` (a condition in x, y, z)
    and carry ``tag`` (a tag name or id of the mesh file, or a list of them); either or both."""

    where: Expr | None = None
    tag: StrictStr | StrictInt | list[StrictStr | StrictInt] | None = None
    value: Expr | list[Expr] | None = None


class BoundarySpec(Model):
    dirichlet: Literal["all", "none"] | list[BoundaryPartSpec] = "all"
    neumann: list[BoundaryPartSpec] = []
    constraint: Literal["mean"] | None = None


class _Lame(Model):
    """E and nu, or lambda and mu: numbers, or expressions of the case's ``constants``."""

    E: float | str | None = None
    nu: float | str | None = None
    lmbda: float | str | None = Field(None, alias="lambda")
    mu: float | str | None = None

    def given(self) -> bool:
        return any(v is not None for v in (self.E, self.nu, self.lmbda, self.mu))

    def check_pair(self):
        en = self.E is not None or self.nu is not None
        lm = self.lmbda is not None or self.mu is not None
        if en == lm or (en and (self.E is None or self.nu is None)) or (lm and (self.lmbda is None or self.mu is None)):
            raise ValueError("give either E and nu, or lambda and mu")
        if not any(isinstance(v, str) for v in (self.E, self.nu, self.lmbda, self.mu)):
            self.check_values()

    def check_values(self, key: str = "material"):
        if self.lmbda is not None and self.mu is not None and self.mu > 0 and not self.lmbda > -self.mu:
            # the bulk modulus λ + 2μ/d must be positive (d = 2: λ > −μ; in 3D λ > −2μ/3 is needed)
            raise ValueError(f"{key}.lambda: must exceed -mu (a positive bulk modulus), got {self.lmbda}")
        if self.E is not None and not self.E > 0:
            raise ValueError(f"{key}.E: Young's modulus must be positive, got {self.E}")
        if self.mu is not None and not self.mu > 0:
            raise ValueError(f"{key}.mu: the shear modulus must be positive, got {self.mu}")
        if self.nu is not None and not -1 < self.nu <= 0.5:
            raise ValueError(f"{key}.nu: Poisson's ratio must lie in (-1, 0.5], got {self.nu}")

    def resolve(self, constants: dict, key: str = "material") -> None:
        """Replace expression values by their numbers (``constants``: resolved constants)."""
        for k in ("E", "nu", "lmbda", "mu"):
            v = getattr(self, k)
            if isinstance(v, str):
                name = f"{key}.{'lambda' if k == 'lmbda' else k}"
                e = ex.parse(v, name, constants=constants, condition=False)
                if e.free_symbols or not e.is_number:
                    raise ExpressionError(f"{name}: {v!r} must be a number (an expression of constants)")
                setattr(self, k, ex.number(e, name))
        self.check_values(key)

    def lame_args(self) -> dict:
        return dict(E=self.E, nu=self.nu, lmbda=self.lmbda, mu=self.mu)


class RegionMaterialSpec(_Lame):
    """``material.regions.NAME``: the material of the cells with the cell tag NAME."""

    @model_validator(mode="after")
    def _pair(self):
        self.check_pair()
        return self


class MaterialSpec(_Lame):
    """``material:`` numbers, or expressions of the case's ``constants`` (resolved by the
    case, so that a sweep over a constant moves the material and the exact solution together).
    ``regions``: the material of the cells of each cell tag (a tag name or id of the mesh
    file); E, nu (or lambda, mu) beside them are the material of the other cells."""

    plane: Literal["strain", "stress"] | None = None
    regions: dict[StrictStr | StrictInt, RegionMaterialSpec] | None = None

    @model_validator(mode="after")
    def _pair(self):
        if self.regions is not None:
            if not self.regions:
                raise ValueError("regions: give at least one region (tag: {E: ..., nu: ...})")
            if self.given():
                self.check_pair()
            return self
        self.check_pair()
        return self

    def resolve(self, constants: dict, key: str = "material") -> None:
        if self.given():
            super().resolve(constants, key)
        for name, r in (self.regions or {}).items():
            r.resolve(constants, f"{key}.regions.{name}")


class ProbeSpec(Model):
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


class SolverSpec(Model):
    """``solver:``. ``petsc``: distributed assembly and solve (``mpirun -n N polyfem run``)
    with the Krylov method ``ksp`` and preconditioner ``pc`` (``auto``: hypre's BoomerAMG
    for scalar problems on wide stencils where PETSc has hypre, else GAMG), or any PETSc options in
    ``petsc_options`` (e.g. ``"-ksp_type cg -pc_type hypre"``); ``partition``: how the cells
    are cut into one part per rank — ``auto`` (grid families in slabs generated per rank,
    other meshes along a Morton curve), ``morton``, ``metis`` (METIS on the cells' dual graph;
    both on rank 0, which then sends every rank its part)."""

    method: Literal["auto", "cholmod", "pardiso", "amg", "superlu", "petsc"] = "auto"
    tol: float = Field(1e-10, gt=0, lt=1)
    ksp: str = "cg"
    pc: str = "auto"
    petsc_options: str | None = None
    partition: Literal["auto", "morton", "metis"] = "auto"

    @model_validator(mode="after")
    def _petsc_keys(self):
        given = [k for k in ("ksp", "pc", "petsc_options", "partition") if k in self.model_fields_set]
        if given and self.method != "petsc":
            raise ValueError(f"{given[0]}: applies to method: petsc, not {self.method}")
        return self


class OutputSpec(Model):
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



class PatchSpec(Model):
    """``geometry.patch:`` the geodesic ball of ``radius`` around vertex ``source``."""

    source: int = Field(ge=0)
    radius: float = Field(gt=0)


class GeometrySpec(Model):
    """``geometry:`` of the geometry-processing problems (polyfem.geometry). Vertex sets are
    conditions in x, y, z (``where``-style expressions) or lists of vertex indices."""

    sources: str | list[int] | None = None  # geodesics
    t: float | None = Field(None, gt=0)  # geodesics (heat time; default h²), smoothing (step)
    t_unit: Literal["absolute", "h2"] = "absolute"  # smoothing: t in length² or in mean edge lengths²
    steps: int = Field(1, ge=1, le=10_000)  # smoothing
    flow: bool = True  # smoothing: mean-curvature flow (operators rebuilt every step)
    kind: Literal["mean", "gaussian", "k1", "k2"] = "mean"  # curvature (k1 ≥ k2: the principal curvatures)
    anchors: str | list[int] | None = None  # editing
    handles: str | list[int] | None = None  # editing
    move: list[float] | None = None  # editing: the handles' translation
    rotations: Literal["none", "arap"] = "none"  # editing
    weights: float | None = Field(None, gt=0)  # editing: soft constraints (None: hard)
    k: int | None = Field(None, ge=1, le=5)  # editing: k-harmonic deformation (1 harmonic, 2 biharmonic, ...)
    # parameterization: harmonic (default), lscm, spectral; geodesics: heat (default), exact, point_cloud
    method: Literal["harmonic", "lscm", "spectral", "heat", "exact", "point_cloud"] | None = None
    boundary: Literal["circle", "square"] = "circle"  # parameterization (harmonic)
    fill_holes: bool = False  # parameterization: close every boundary loop but the longest
    patch: PatchSpec | None = None  # parameterization: a geodesic disk cut out of a closed surface


class ElementCaseSpec(Model):
    model_config = ConfigDict(extra="allow", populate_by_name=True, allow_inf_nan=False)
    name: str

