"""The element interface shared by every element family, and the element registry.

An element family turns a mesh into **batches**: groups of cells with the same number of
local DoFs, each holding stacked arrays. The shared assembler (:mod:`polyfem.assembly`)
derives every global operator from them, so a family only describes its local basis:

- ``grad`` (m, q, d, k) gradients of the k local basis functions at q quadrature points
  and ``weights`` (m, q): then K = Gᵀ W G, the gradient operator and elasticity follow;
- ``values`` (m, r, k) at ``vpoints`` with ``vweights``: consistent mass, ∫ f φ, L2 errors;
- or, for methods defined directly by an inner product (e.g. AW11), local ``stiffness``
  and ``mass`` blocks (m, k, k). A family may give closed-form blocks next to ``grad``
  for speed; they must agree.

Sign convention: stiffness is symmetric positive semi-definite, K_ij = ∫ ∇φi·∇φj; the
discrete Laplacian is −M⁻¹K.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from polyfem.errors import ElementError
from polyfem.suggest import hint

OPERATORS = ("stiffness", "mass", "gradient", "elasticity")
MESH_KINDS = ("planar", "surface", "volume")


@dataclass
class Batch:
    """Local data of ``m`` cells with ``k`` local DoFs each (see the module docstring).

    Shapes: ``dofs`` (m, k); ``cells`` (m,) element indices; ``weights`` (m, q);
    ``points`` (m, q, D); ``grad`` (m, q, d, k) with d the ambient dimension; ``vweights``
    (m, r); ``vpoints`` (m, r, D); ``values`` (m, r, k); ``stiffness``/``mass`` (m, k, k);
    ``lumped`` (m, k) a family-specific diagonal mass (default: row sums of ``mass``).
    """

    dofs: np.ndarray
    cells: np.ndarray
    weights: np.ndarray | None = None
    points: np.ndarray | None = None
    grad: np.ndarray | None = None
    vweights: np.ndarray | None = None
    vpoints: np.ndarray | None = None
    values: np.ndarray | None = None
    stiffness: np.ndarray | None = None
    mass: np.ndarray | None = None
    lumped: np.ndarray | None = None
    vgrad: np.ndarray | None = None  # (m, r, d, k) gradients at the value points (H1 errors)
    normals: np.ndarray | None = None  # (m, r, D) outward unit normals (boundary facet batches)

    @property
    def m(self) -> int:
        return self.dofs.shape[0]

    @property
    def k(self) -> int:
        return self.dofs.shape[1]


@dataclass
class DofLayout:
    """Where the DoFs of an element family live.

    ``entity_dim[i]`` is 0 for a DoF at a mesh vertex, 1 at an edge (quadratic elements),
    ``entity[i]`` the vertex/edge index, ``positions`` (n, D) the nodal point of each DoF.
    """

    n_dofs: int
    positions: np.ndarray
    entity_dim: np.ndarray
    entity: np.ndarray

    @classmethod
    def vertices(cls, mesh) -> "DofLayout":
        n = mesh.n_vertices
        return cls(n, mesh.points, np.zeros(n, dtype=np.int64), np.arange(n))

    def boundary_dofs(self, mesh) -> np.ndarray:
        """Indices of the DoFs on the mesh boundary (boundary vertices and boundary edges)."""
        on = np.zeros(self.n_dofs, dtype=bool)
        v = self.entity_dim == 0
        on[v] = mesh.is_boundary_vertex[self.entity[v]]
        e = self.entity_dim == 1
        if e.any():
            if mesh.kind == "volume":
                # an edge is on the boundary when it belongs to a boundary face
                bedge = np.zeros(mesh.n_edges, dtype=bool)
                onb = np.zeros(mesh.n_faces, dtype=bool)
                onb[mesh.boundary_faces] = True
                bedge[mesh.face_edges[onb[mesh.faces.row_of]]] = True
            else:
                bedge = mesh.edge_face_counts == 1
            on[e] = bedge[self.entity[e]]
        return np.flatnonzero(on)

    @property
    def vertex_dofs(self) -> np.ndarray:
        """DoF index of every vertex DoF (in vertex order)."""
        v = np.flatnonzero(self.entity_dim == 0)
        return v[np.argsort(self.entity[v])]


@dataclass(frozen=True)
class Param:
    """A parameter of an element family: type, default, YAML key and a line of help."""

    kind: type
    default: Any
    doc: str = ""
    yaml: str | None = None
    choices: tuple | None = None
    minimum: float | None = None  # for numbers: the smallest value allowed


_CACHE: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()


class Element:
    """Base class of the element families.

    Subclasses set ``name``, ``kinds`` (supported mesh kinds), ``operators``,
    ``parameters`` and ``paper``, and implement :meth:`local` (and :meth:`dof_layout`
    when DoFs are not the mesh vertices).
    """

    name: ClassVar[str] = ""
    kinds: ClassVar[tuple[str, ...]] = MESH_KINDS
    operators: ClassVar[tuple[str, ...]] = OPERATORS
    parameters: ClassVar[dict[str, Param]] = {}
    paper: ClassVar[str] = ""

    def __init__(self, **params):
        unknown = [p for p in params if p not in self.parameters]
        if unknown:
            raise ElementError(_unknown_param_message(self.name, unknown[0], self.parameters))
        self.params = {}
        for key, spec in self.parameters.items():
            value = params.get(key, spec.default)
            if spec.choices is not None and value not in spec.choices:
                raise ElementError(f"element {self.name!r}: {key} must be one of {list(spec.choices)}, got {value!r}")
            if spec.kind is int:
                if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
                    raise ElementError(f"element {self.name!r}: {key} must be a positive integer, got {value!r}")
                value = int(value)
            if spec.kind is float:
                try:
                    value = float(value)
                except (TypeError, ValueError):
                    raise ElementError(f"element {self.name!r}: {key} must be a number, got {value!r}") from None
                if not np.isfinite(value) or (spec.minimum is not None and value < spec.minimum):
                    bound = f" >= {spec.minimum:g}" if spec.minimum is not None else ""
                    raise ElementError(f"element {self.name!r}: {key} must be a finite number{bound}, got {value!r}")
            self.params[key] = value

    @property
    def key(self) -> tuple:
        return (self.name, tuple(sorted(self.params.items())))

    def __repr__(self) -> str:
        args = ", ".join(f"{k}={v!r}" for k, v in self.params.items())
        return f"{type(self).__name__}({args})"

    # -- to implement -------------------------------------------------------------------
    def local(self, mesh) -> list[Batch]:  # pragma: no cover - abstract
        raise NotImplementedError

    def dof_layout(self, mesh) -> DofLayout:
        return DofLayout.vertices(mesh)

    # -- shared -------------------------------------------------------------------------
    def check(self, mesh, operator: str):
        """Refuse an unsupported mesh kind or operator with a message listing what works."""
        if mesh.kind not in self.kinds:
            raise ElementError(
                f"element {self.name!r} does not support {mesh.kind} meshes (it supports: {', '.join(self.kinds)})"
            )
        if operator not in self.operators:
            others = [e.name for e in ELEMENTS.values() if operator in e.operators and mesh.kind in e.kinds]
            raise ElementError(
                f"element {self.name!r} provides {', '.join(self.operators)} but not {operator}"
                + (f"; elements with {operator} on {mesh.kind} meshes: {', '.join(others)}" if others else "")
            )

    def batches(self, mesh) -> list[Batch]:
        """The local batches of ``mesh``, computed once per mesh and parameter set."""
        per_mesh = _CACHE.setdefault(mesh, {})
        if self.key not in per_mesh:
            per_mesh[self.key] = self.local(mesh)
        return per_mesh[self.key]

    def stiffness_batches(self, mesh) -> list[Batch]:
        """Batches with at least ``stiffness`` blocks (or grad + weights). Families with a
        cheaper closed form for the stiffness alone override :meth:`local_stiffness`."""
        per_mesh = _CACHE.setdefault(mesh, {})
        if self.key in per_mesh:
            return per_mesh[self.key]
        k = ("stiffness",) + self.key
        if k not in per_mesh:
            fast = self.local_stiffness(mesh)
            per_mesh[k] = fast if fast is not None else self.batches(mesh)
        return per_mesh[k]

    def elasticity_matrix(self, mesh, lmbda: float, mu: float):
        """The assembled elasticity matrix (DoFs interleaved) where the family has a direct
        route (hook); None: built from the gradient or the batches."""
        return None

    def mass_norms(self, mesh, U: np.ndarray) -> np.ndarray | None:
        """(c,) uᵀ M u of every column of U (n, c) with the consistent mass, without assembling
        M (hook for the error norms of large meshes); None: assemble M instead."""
        return None

    def global_matrix(self, mesh, operator: str, lumped: bool = False):
        """Optional: a family that assembles an operator globally (sparse products, e.g. the
        polyhedral diamond) returns it here; None means "use the batches"."""
        return None

    def local_stiffness(self, mesh) -> list[Batch] | None:
        """Optional fast path: batches holding only ``dofs``, ``cells`` and ``stiffness``."""
        return None

    def layout(self, mesh) -> DofLayout:
        per_mesh = _CACHE.setdefault(mesh, {})
        k = ("layout",) + self.key
        if k not in per_mesh:
            per_mesh[k] = self.dof_layout(mesh)
        return per_mesh[k]

    def boundary_batches(self, mesh) -> list[Batch]:
        """Value quadrature on the boundary facets (for Neumann data).

        Default: the trace is linear along every boundary edge between vertex DoFs (true
        for linear elements); polygonal boundary faces of volume meshes are split into a fan
        about their vertex mean, whose value is the mean of the corner values. Families
        with other traces override this.
        """
        from polyfem.elements.facets import linear_facet_batches

        return linear_facet_batches(mesh, self.layout(mesh))


ELEMENTS: dict[str, type[Element]] = {}


def register(cls: type[Element]) -> type[Element]:
    """Class decorator adding an element family to the registry under ``cls.name``."""
    ELEMENTS[cls.name] = cls
    return cls


def available_elements() -> list[str]:
    return sorted(ELEMENTS)


def get_element(element, **params) -> Element:
    """An element object from a registered name (plus parameters) or an element object."""
    if isinstance(element, Element):
        if params:
            return type(element)(**{**element.params, **params})
        return element
    if isinstance(element, type) and issubclass(element, Element):
        return element(**params)
    if not isinstance(element, str):
        raise ElementError(f"element must be a name or an Element, got {type(element).__name__}")
    if element not in ELEMENTS:
        raise ElementError(f"unknown element {element!r}{hint(element, ELEMENTS)} (available: {', '.join(available_elements())})")
    return ELEMENTS[element](**params)


def _unknown_param_message(name, key, parameters):
    names = list(parameters)
    avail = ", ".join(names) if names else "none"
    return f"element {name!r} has no parameter {key!r}{hint(key, names)} (its parameters: {avail})"

