"""The element interface, the typed hooks a family implements, and the registry.

A family is one class per (method, mesh kind) — e.g. ``VirtualRefinementPolygon`` for
planar and surface meshes and ``VirtualRefinementPolyhedron`` for volume meshes — both
registered under the user-facing name ``"vr"``; :func:`get_element` picks the class by the
mesh kind. A class describes its local basis through hooks that return typed records
(:mod:`polyfem.elements.batches`), and the shared assembler (:mod:`polyfem.assembly`)
derives every global operator from them:

==========================  =============================================================
hook                        returns
==========================  =============================================================
``local_gradients(mesh)``   [GradientBatch]: K = Gᵀ W G, the gradient operator, elasticity
``local_values(mesh)``      [ValueBatch]: consistent mass, ∫ f φ, L2 and H1 errors
``local_stiffness(mesh)``   [BlockBatch] closed-form stiffness blocks, or None (from the
                            gradients)
``local_mass(mesh)``        [BlockBatch] closed-form mass blocks, or None (from the values)
``local_lumped_mass(mesh)`` [DiagonalBatch] or [BlockBatch] (a lumped mass that is not
                            diagonal), or None (row sums of the consistent mass)
``local_facets(mesh)``      [FacetBatch] boundary quadrature for Neumann data (default: a
                            linear trace between vertex DoFs)
``dof_layout(mesh)``        :class:`DofLayout` (default: one DoF per vertex)
``sample_simplices(mesh)``  :class:`SampleSimplices`: where the function is P1 / P2, for
                            probes (default: the P2 plot simplices, else a linear
                            reconstruction)
==========================  =============================================================

Families that build global operators directly (the condensed polyhedral routes) derive
from :class:`AssembledElement` and implement its ``global_*`` hooks instead. Every hook
result is cached per mesh and parameter set (:mod:`polyfem.mesh.cache`).

Sign convention: stiffness is symmetric positive semi-definite, K_ij = ∫ ∇φi·∇φj; the
discrete Laplacian is −M⁻¹K.
"""

from __future__ import annotations

import threading
import warnings
from dataclasses import dataclass
from importlib import import_module
from typing import ClassVar

import numpy as np
import scipy.sparse as sp

from polyfem.elements.batches import BlockBatch, DiagonalBatch, FacetBatch, GradientBatch, ValueBatch
from polyfem.elements.facets import linear_facet_batches
from polyfem.elements.params import Param, checked_value, unknown_parameter_message
from polyfem.elements.sampling import SampleSimplices, polygon_fans, polyhedron_fans
from polyfem.mesh.quality import degenerate_cell_note
from polyfem.errors import ElementError
from polyfem.lazy import lazy_module
from polyfem.mesh.cache import cached
from polyfem.sparse import elasticity_from_gradient
from polyfem.suggest import hint

metadata = lazy_module("importlib.metadata")  # the plug-ins' entry points, read when first needed

OPERATORS = ("stiffness", "mass", "gradient", "elasticity")
MESH_KINDS = ("planar", "surface", "volume")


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
    #: (n_dofs, n_vertices) the linear interpolation of each DoF from the mesh vertices, when
    #: it is not the default (vertices; edge midpoints); ``entity_dim`` 2: a DoF inside a face
    interpolation: sp.csr_matrix | None = None

    @classmethod
    def vertices(cls, mesh) -> "DofLayout":
        n = mesh.n_vertices
        return cls(n, mesh.points, np.zeros(n, dtype=np.int64), np.arange(n))

    @classmethod
    def vertices_and_edges(cls, mesh) -> "DofLayout":
        """Quadratic elements: the mesh vertices, then one DoF at the midpoint of every edge
        (in ``mesh.edges`` order)."""
        nv, ne = mesh.n_vertices, mesh.n_edges
        e = mesh.edges
        return cls(nv + ne, np.concatenate([mesh.points, 0.5 * (mesh.points[e[:, 0]] + mesh.points[e[:, 1]])]),
                   np.concatenate([np.zeros(nv, dtype=np.int64), np.ones(ne, dtype=np.int64)]),
                   np.concatenate([np.arange(nv), np.arange(ne)]))

    def boundary_dofs(self, mesh) -> np.ndarray:
        """Indices of the DoFs on the mesh boundary (boundary vertices, boundary edges and, in
        volumes, the DoFs inside boundary faces)."""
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
        d = self.entity_dim == 2
        if d.any() and mesh.kind == "volume":  # a DoF inside a face: on the boundary with its face
            onb = np.zeros(mesh.n_faces, dtype=bool)
            onb[mesh.boundary_faces] = True
            on[d] = onb[self.entity[d]]
        return np.flatnonzero(on)

    def vertex_interpolation(self, mesh):
        """(n_dofs, n_vertices) CSR: every DoF's value from the vertex values of a piecewise
        linear function (1 at its vertex, ½ and ½ at an edge's ends); None when every DoF
        is a vertex. The coarse space of the p-multigrid preconditioner of quadratic
        elements (:mod:`polyfem.solvers`)."""
        if self.interpolation is not None:
            return self.interpolation
        e = np.flatnonzero(self.entity_dim == 1)
        if not len(e):
            return None
        v = np.flatnonzero(self.entity_dim == 0)
        ends = mesh.edges[self.entity[e]]
        rows = np.concatenate([v, np.repeat(e, 2)])
        cols = np.concatenate([self.entity[v], ends.ravel()])
        vals = np.concatenate([np.ones(len(v)), np.full(2 * len(e), 0.5)])
        return sp.csr_matrix((vals, (rows, cols)), shape=(self.n_dofs, mesh.n_vertices))

    @property
    def vertex_dofs(self) -> np.ndarray:
        """DoF index of every vertex DoF (in vertex order)."""
        v = np.flatnonzero(self.entity_dim == 0)
        return v[np.argsort(self.entity[v])]


class Element:
    """Base class of the element families (one subclass per method and mesh kind).

    Class attributes: ``name`` (the user-facing name, shared by the classes of one method),
    ``kinds`` (the mesh kinds the class handles), ``operators``, ``parameters``
    ({python name: :class:`Param`}), ``summary`` (one line for the element tables) and
    ``paper`` (the reference, listed in the tables). Subclasses implement the ``local_*``
    hooks of the module docstring that their method provides.
    """

    name: ClassVar[str] = ""
    kinds: ClassVar[tuple[str, ...]] = MESH_KINDS
    operators: ClassVar[tuple[str, ...]] = OPERATORS
    parameters: ClassVar[dict[str, Param]] = {}
    paper: ClassVar[str] = ""
    summary: ClassVar[str] = ""
    #: whether the lumped mass may stand in for the mass in loads and eigenproblems: False
    #: for quadratic elements, whose lumped mass (HRZ) is a diagonal for explicit dynamics,
    #: not a quadrature of f φ (the consistent mass is used instead)
    lumped_loads: ClassVar[bool] = True
    #: the mass and the gradient are sums of cell blocks, each using only its cell's DoFs
    #: (False for diamond, whose diamonds span the two cells of a face): the L2, H1 and
    #: energy errors then add up over any set of cells (distributed runs, one part per rank)
    cell_additive: ClassVar[bool] = True
    #: what the ``cells`` of the gradient points name: ``"cell"``, or ``"facet"`` (the edge
    #: of a polygon mesh, the face of a volume mesh: diamond's gradient lives on the diamond
    #: of a facet). The distributed errors count every point on the rank that owns its entity.
    gradient_support: ClassVar[str] = "cell"
    #: polynomial degree of the basis (the solver choice depends on it)
    degree: ClassVar[int] = 1

    def __init__(self, **params):
        target = type(self).variant(params)
        if target is not type(self):
            raise ElementError(f"{type(self).__name__} does not implement {params}: use {target.__name__}, "
                               f"or the name {self.name!r} with these parameters")
        # a name with one class per mesh kind says which class refused a value
        label = repr(self.name) + (f" on {', '.join(self.kinds)} meshes" if len(element_classes(self.name)) > 1 else "")
        unknown = [p for p in params if p not in self.parameters]
        if unknown:
            raise ElementError(unknown_parameter_message(label, unknown[0], self.parameters))
        self.params = {key: checked_value(label, key, spec, params.get(key, spec.default))
                       for key, spec in self.parameters.items()}

    #: parameter values that select this class among the classes of its name and mesh kinds
    #: (e.g. ``{"order": 2}``); the class without ``selects`` is the default
    selects: ClassVar[dict] = {}

    @classmethod
    def variant(cls, params: dict) -> "type[Element]":
        """The class of this name and mesh kinds that implements ``params``: the one whose
        ``selects`` all match (a parameter not given counts with its default)."""
        load_family(cls.name)
        default = REGISTRY.get(cls.name, {}).get(cls.kinds[0], cls)
        for c in VARIANTS.get((cls.name, cls.kinds[0]), []):
            # a parameter not given takes the default class's default
            if c.selects and all(params.get(k, default.parameters[k].default if k in default.parameters else None) == v
                                 for k, v in c.selects.items()):
                return c
        return default if cls.selects and any(k in params and params[k] != v for k, v in cls.selects.items()) else cls

    @property
    def key(self) -> tuple:
        """Identifies the class and its parameters (cache key)."""
        return (type(self).__name__, tuple(sorted(self.params.items())))

    def __repr__(self) -> str:
        args = ", ".join(f"{k}={v!r}" for k, v in self.params.items())
        return f"{type(self).__name__}({args})"

    # -- hooks to implement (see the module docstring) ---------------------------------
    def local_gradients(self, mesh) -> list[GradientBatch]:
        """Basis gradients at quadrature points.

        Parameters
        ----------
        mesh : Mesh

        Returns
        -------
        list of GradientBatch
            One per group of cells with k local DoFs: ``grad`` (m, q, d, k), ``weights``
            (m, q), ``points`` (m, q, D); ``[]`` when the family has no gradients.
        """
        return []

    def local_values(self, mesh) -> list[ValueBatch]:
        """Basis values at quadrature points (consistent mass, loads, L2 and H1 errors).

        Returns
        -------
        list of ValueBatch
            ``values`` (m, r, k), ``weights`` (m, r), ``points`` (m, r, D) and optionally
            ``grad`` (m, r, d, k) at the same points; ``[]`` when the family has none.
        """
        return []

    def field_gradients(self, mesh, U: np.ndarray, keep: np.ndarray | None = None):
        """The gradients of the FE fields with DoF values ``U`` (n, c) at quadrature points
        (the H1 error). Default: at the value points where :meth:`local_values` gives
        gradients there (a richer rule), else at the gradient points.

        Parameters
        ----------
        keep : optional boolean mask over the entities of :attr:`gradient_support` (cells or
            facets); the points of the others get weight 0 (a rank's share of a norm)

        Returns
        -------
        iterator of (weights (m, q), points (m, q, D), gradients (m, q, d, c))
        """
        values = self.value_batches(mesh)
        rules = values if values and all(b.grad is not None for b in values) else self.gradient_batches(mesh)
        for b in rules:
            w = b.weights if keep is None else b.weights * keep[b.cells][:, None]
            yield w, b.points, np.einsum("mqdk,mkc->mqdc", b.grad, U[b.dofs])

    def local_stiffness(self, mesh) -> list[BlockBatch] | None:
        """Closed-form local stiffness.

        Returns
        -------
        list of BlockBatch or None
            ``blocks`` (m, k, k), symmetric; None: Σ_q w_q ∇φi·∇φj from
            :meth:`local_gradients`.
        """
        return None

    def local_mass(self, mesh) -> list[BlockBatch] | None:
        """Closed-form local consistent mass.

        Returns
        -------
        list of BlockBatch or None
            ``blocks`` (m, k, k); None: Σ_r w_r φi φj from :meth:`local_values`.
        """
        return None

    def local_lumped_mass(self, mesh) -> list[DiagonalBatch] | list[BlockBatch] | None:
        """The family's own lumped mass.

        Returns
        -------
        list of DiagonalBatch (``diagonal`` (m, k)), list of BlockBatch (a lumped mass that
        is not diagonal, e.g. lumped before a prolongation), or None: the row sums of the
        consistent mass.
        """
        return None

    def local_facets(self, mesh) -> list[FacetBatch]:
        """Value quadrature on the boundary facets (Neumann data).

        Default: the trace is linear along every boundary edge between vertex DoFs (true
        for linear elements); polygonal boundary faces of volume meshes are split into a fan
        about their vertex mean, whose value is the mean of the corner values.

        Returns
        -------
        list of FacetBatch
            ``values`` (m, r, k), ``weights`` (m, r), ``points`` (m, r, D), outward unit
            ``normals`` (m, r, D) (conormals on surfaces); ``cells``: the boundary edge or
            face of each row.
        """
        return linear_facet_batches(mesh, self.layout(mesh))

    def dof_layout(self, mesh) -> DofLayout:
        """Where the DoFs live (default: one per mesh vertex, in vertex order)."""
        return DofLayout.vertices(mesh)

    def pressure_pair(self) -> tuple[str, dict] | None:
        """Quadratic families: the linear element (name, parameters) whose function is the
        pressure of this family's inf-sup stable displacement–pressure pair
        (:mod:`polyfem.mixed`); None for a family without one."""
        return None

    def linear_pair(self) -> tuple[str, dict] | None:
        """Quadratic families: the linear element (name, parameters) on the same vertices
        (P1 for P2, vr order 1 for vr order 2), whose operator coarsens the vertex space of
        the p-multigrid solver (:class:`polyfem.solvers.VertexSpace`); None otherwise."""
        return None

    def plot_simplices(self, mesh):
        """Quadratic families: the simplices on which the FE function is P2, for output.

        Returns
        -------
        None (the mesh and the vertex values represent the function), or (points (P, D),
        VTK cell type ``"triangle6"`` or ``"tetra10"``, cells (m, 6 | 10) indices into the
        points in VTK's node order, interpolation (P, n_dofs) scipy CSR: the FE function's
        values at the points).
        """
        return None

    def plot_simplex_cells(self, mesh):
        """(s,) the mesh cell of every simplex of :meth:`plot_simplices` (None: unknown)."""
        return None

    def sample_simplices(self, mesh) -> SampleSimplices:
        """Simplices on which the FE function is P1 or P2, for evaluation at points (probes).

        Default: the P2 simplices of :meth:`plot_simplices` when there are any, else the
        linear reconstruction on the fans about the vertex means (polygons) or about the
        cell and face vertex means (polyhedra), flagged ``exact=False``: families with a
        piecewise-linear refinement override it.

        Returns
        -------
        :class:`~polyfem.elements.sampling.SampleSimplices`
        """
        plot = self.plot_simplices(mesh)
        if plot is not None:
            points, _, cells, interp = plot
            return SampleSimplices(points, cells, 2, sp.csr_matrix(interp), cells=self.plot_simplex_cells(mesh))
        if mesh.kind == "volume":
            return polyhedron_fans(mesh, self.layout(mesh))
        return polygon_fans(mesh, self.layout(mesh))

    # -- cached accessors used by the assembler ------------------------------------------
    def _memo(self, mesh, what: str, build):
        return cached(mesh, ("element", self.key, what), lambda: self._guarded(mesh, what, build))

    def _guarded(self, mesh, what: str, build):
        """``build(mesh)``, with numpy's failures on degenerate cells (a singular local
        system, an eigensolver that does not converge) as one ElementError naming the
        element and the mesh's thinnest cell."""
        try:
            with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
                return build(mesh)
        except np.linalg.LinAlgError as exc:
            raise ElementError(f"element {self.name!r}: its {what} cannot be computed on this mesh (numpy: {exc}); "
                               f"{degenerate_cell_note(mesh)}: remove or repair degenerate cells") from None

    def samples(self, mesh) -> SampleSimplices:
        return self._memo(mesh, "samples", self.sample_simplices)

    def gradient_batches(self, mesh) -> list[GradientBatch]:
        return self._memo(mesh, "gradients", self.local_gradients)

    def value_batches(self, mesh) -> list[ValueBatch]:
        return self._memo(mesh, "values", self.local_values)

    def stiffness_batches(self, mesh) -> list[BlockBatch] | None:
        return self._memo(mesh, "stiffness", self.local_stiffness)

    def mass_batches(self, mesh) -> list[BlockBatch] | None:
        return self._memo(mesh, "mass", self.local_mass)

    def lumped_batches(self, mesh) -> list[DiagonalBatch] | list[BlockBatch] | None:
        return self._memo(mesh, "lumped", self.local_lumped_mass)

    def boundary_batches(self, mesh) -> list[FacetBatch]:
        return self._memo(mesh, "facets", self.local_facets)

    def layout(self, mesh) -> DofLayout:
        return self._memo(mesh, "layout", self.dof_layout)

    # -- checks --------------------------------------------------------------------------
    def check(self, mesh, operator: str | None = None):
        """Refuse an unsupported mesh kind or operator with a message listing what works."""
        if mesh.kind not in self.kinds:
            load_family(self.name)
            other = REGISTRY.get(self.name, {}).get(mesh.kind)
            raise ElementError(
                f"{type(self).__name__} ({self.name!r}) handles {', '.join(self.kinds)} meshes, not {mesh.kind} ones"
                + (f"; use {other.__name__} or the name {self.name!r}" if other is not None
                   else f" (element {self.name!r} supports: {', '.join(kinds_of(self.name))})"))
        if operator is not None and operator not in self.operators:
            load_families()
            others = sorted(n for n, by_kind in REGISTRY.items()
                            if mesh.kind in by_kind and operator in by_kind[mesh.kind].operators)
            raise ElementError(
                f"element {self.name!r} provides {', '.join(self.operators)} but not {operator}"
                + (f"; elements with {operator} on {mesh.kind} meshes: {', '.join(others)}" if others else "")
            )


class AssembledElement(Element):
    """A family that builds its global operators directly (sparse products, cell-by-cell
    condensation) instead of handing local batches to the assembler.

    Implement :meth:`global_stiffness`, :meth:`global_mass` and :meth:`global_gradient`;
    :meth:`global_elasticity` defaults to the form of the gradient operator and
    :meth:`mass_norms` to the assembled mass. ``local_values`` and ``local_facets`` may
    still be given (loads ∫ f φ, Neumann data).
    """

    def global_stiffness(self, mesh):  # pragma: no cover - abstract
        """(n, n) CSR stiffness."""
        raise NotImplementedError

    def global_mass(self, mesh, lumped: bool = False):  # pragma: no cover - abstract
        """(n, n) CSR consistent mass, or the family's lumped mass."""
        raise NotImplementedError

    def global_gradient(self, mesh):  # pragma: no cover - abstract
        """:class:`polyfem.sparse.GradientOperator` with K = Gᵀ W G."""
        raise NotImplementedError

    def global_elasticity(self, mesh, lmbda: float, mu: float):
        """(n·d, n·d) CSR elasticity, DoFs interleaved (default: from the gradient operator)."""
        return elasticity_from_gradient(self.global_gradient(mesh), lmbda, mu)

    def mass_norms(self, mesh, U: np.ndarray) -> np.ndarray:
        """(c,) uᵀ M u of every column of U (n, c) with the consistent mass."""
        M = self.global_mass(mesh)
        U = np.asarray(U).reshape(M.shape[0], -1)
        return np.einsum("nc,nc->c", U, M @ U)


class OperatorElement(AssembledElement):
    """A Laplace–Beltrami discretization given as a pair (K, M) without a basis (graph,
    belkin, tufted, idt): stiffness and mass, no gradient. Implement :meth:`operator_pair`."""

    operators = ("stiffness", "mass")
    #: why there is no gradient, for the error message
    no_gradient = "it has no basis"

    def operator_pair(self, mesh):  # pragma: no cover - abstract
        """(K, M) CSR."""
        raise NotImplementedError

    def pair(self, mesh):
        return self._memo(mesh, "pair", self.operator_pair)

    def global_stiffness(self, mesh):
        return self.pair(mesh)[0]

    def global_mass(self, mesh, lumped: bool = False):
        return self.pair(mesh)[1]

    def global_gradient(self, mesh):
        raise ElementError(f"element {self.name!r} has no gradient ({self.no_gradient}): use p1, vr, diamond or "
                           "harmonic")


# -- registry: user-facing name -> {mesh kind: class} ------------------------------------
REGISTRY: dict[str, dict[str, type[Element]]] = {}


VARIANTS: dict[tuple[str, str], list[type[Element]]] = {}

#: the built-in families: user-facing name -> the modules (in this package) whose classes
#: register it. A name's modules are imported when the name is first looked up, so that a
#: run or ``polyfem validate`` loads only the families it uses (start-up time).
BUILTIN_FAMILIES: dict[str, tuple[str, ...]] = {
    "p1": ("p1",), "p2": ("p2",), "aw11": ("aw11",), "degoes20": ("degoes20",),
    "vr": ("vr_polygon", "vr_polyhedron", "vr2_polygon", "vr2_polyhedron"),
    "diamond": ("diamond_polygon", "diamond_polyhedron"), "harmonic": ("harmonic_polygon", "harmonic_polyhedron"),
    "graph": ("graph",), "belkin": ("belkin",), "idt": ("idt",), "tufted": ("tufted",),
}
_families_loaded: set[str] = set()
_family_lock = threading.RLock()  # a name's classes all registered before another thread reads them


def load_family(name: str) -> None:
    """Import the modules of the built-in family ``name`` (once; nothing for other names)."""
    if name in _families_loaded or name not in BUILTIN_FAMILIES:
        return
    with _family_lock:
        if name in _families_loaded:
            return
        for module in BUILTIN_FAMILIES[name]:
            import_module(f"{__package__}.{module}")
        _families_loaded.add(name)


def load_families() -> None:
    """Every built-in family and the plug-ins (what a full listing needs)."""
    for name in BUILTIN_FAMILIES:
        load_family(name)
    load_plugins()


def register(cls: type[Element]) -> type[Element]:
    """Class decorator adding an element class under ``cls.name`` for each of its ``kinds``
    (as the default class, or, with ``selects``, as the variant those parameters choose)."""
    by_kind = REGISTRY.setdefault(cls.name, {})
    for kind in cls.kinds:
        VARIANTS.setdefault((cls.name, kind), []).append(cls)
        if not cls.selects:
            by_kind[kind] = cls
    return cls


#: the entry point group of out-of-tree element families: each entry names an Element
#: subclass, a list of them, or a module whose classes register themselves (``@register``)
ENTRY_POINT_GROUP = "polyfem.elements"
_plugins_loaded = False


def load_plugins() -> None:
    """Register the element families of installed plug-in packages (once). A plug-in that
    fails to load is a warning naming it, not an error of every run::

        [project.entry-points."polyfem.elements"]
        crouzeix_raviart = "my_package.cr:CrouzeixRaviart"
    """
    global _plugins_loaded
    if _plugins_loaded:
        return
    _plugins_loaded = True
    for ep in metadata.entry_points(group=ENTRY_POINT_GROUP):
        try:
            obj = ep.load()
        except Exception as exc:  # a broken plug-in must not break polyfem: said, and skipped
            warnings.warn(f"element plug-in {ep.name!r} ({ep.value}) failed to load: {type(exc).__name__}: {exc}",
                          stacklevel=2)
            continue
        classes = obj if isinstance(obj, (list, tuple)) else [obj] if isinstance(obj, type) else []
        for cls in classes:
            if not (isinstance(cls, type) and issubclass(cls, Element)):
                warnings.warn(f"element plug-in {ep.name!r} ({ep.value}): {cls!r} is not a polyfem Element",
                              stacklevel=2)
            elif cls not in VARIANTS.get((cls.name, cls.kinds[0]), []):
                register(cls)


def available_elements() -> list[str]:
    """The registered user-facing names (plug-ins included)."""
    load_families()
    return sorted(REGISTRY)


def kinds_of(name: str) -> list[str]:
    """The mesh kinds for which ``name`` has a class."""
    load_family(name)
    return [k for k in MESH_KINDS if k in REGISTRY.get(name, {})]


def element_classes(name: str, variants: bool = False) -> list[type[Element]]:
    """The distinct default classes registered under ``name`` (in mesh-kind order), and with
    ``variants`` those chosen by parameters too."""
    load_family(name)
    out = []
    for k in kinds_of(name):
        for c in ([REGISTRY[name][k]] + (VARIANTS.get((name, k), []) if variants else [])):
            if c not in out:
                out.append(c)
    return out


def _known_parameters(name: str) -> dict[str, Param]:
    """The parameters of every class of ``name``, variants included."""
    return {k: v for cls in element_classes(name, variants=True) for k, v in cls.parameters.items()}


def _refuse_unknown(name: str, params: dict) -> None:
    """A parameter that no class of the name has: named without a mesh kind."""
    known = _known_parameters(name)
    unknown = [k for k in params if k not in known]
    if unknown:
        raise ElementError(unknown_parameter_message(repr(name), unknown[0], known))


def _on_kind(name: str, kind: str, params: dict) -> Element:
    """The element of ``name`` for meshes of ``kind`` (the class its parameters select)."""
    load_family(name)
    cls = REGISTRY[name].get(kind)
    if cls is None:
        raise ElementError(f"element {name!r} does not support {kind} meshes (it supports: {', '.join(kinds_of(name))})")
    return cls.variant(params)(**params)


class ElementSpec:
    """A user-facing element name with parameters, resolved to a class per mesh.

    Built by :func:`get_element` without a mesh: the parameters are checked against every
    class of the name (at least one must accept them); :meth:`on` gives the element object
    for a mesh, whose class may still refuse a value that only another kind allows.
    """

    def __init__(self, name: str, **params):
        _refuse_unknown(name, params)
        errors = []
        for cls in element_classes(name):
            try:
                cls.variant(params)(**params)
                break
            except ElementError as exc:
                errors.append(exc)
        else:
            raise errors[0]
        self.name, self.params = name, dict(params)

    def on(self, mesh) -> Element:
        return _on_kind(self.name, mesh.kind, self.params)

    @property
    def parameters(self) -> dict[str, Param]:
        """The parameters of every class of the name."""
        return _known_parameters(self.name)

    def layout(self, mesh) -> DofLayout:
        return self.on(mesh).layout(mesh)

    def __repr__(self) -> str:
        args = "".join(f", {k}={v!r}" for k, v in self.params.items())
        return f"ElementSpec({self.name!r}{args})"


def get_element(element, mesh=None, **params):
    """An element from a registered name (plus parameters), a class or an element object.

    Parameters
    ----------
    element : str, Element, Element subclass or ElementSpec
    mesh : Mesh, optional
        Picks the class of a name by ``mesh.kind`` and checks an object against it.
    **params
        Element parameters (Python names, e.g. ``lam=0.5``).

    Returns
    -------
    Element, or without a mesh for a name an :class:`ElementSpec` (resolved per mesh).

    Examples
    --------
    >>> import polyfem
    >>> square = polyfem.Mesh([[0, 0], [1, 0], [1, 1], [0, 1]], [[0, 1, 2, 3]])
    >>> polyfem.get_element("vr", square)
    VirtualRefinementPolygon(virtual_vertex='area', order=1)
    >>> polyfem.get_element("vr", order=2)  # no mesh: resolved per mesh kind later
    ElementSpec('vr', order=2)
    >>> polyfem.get_element("vr", ordr=2)
    Traceback (most recent call last):
    ...
    polyfem.errors.ElementError: element 'vr' has no parameter 'ordr'; did you mean 'order'? ...
    """
    if isinstance(element, ElementSpec):
        element, params = element.name, {**element.params, **params}
    if isinstance(element, Element):
        if params:
            merged = {**element.params, **params}
            element = type(element).variant(merged)(**merged)
        if mesh is not None:
            element.check(mesh)
        return element
    if isinstance(element, type) and issubclass(element, Element):
        el = element.variant(params)(**params)
        if mesh is not None:
            el.check(mesh)
        return el
    if not isinstance(element, str):
        raise ElementError(f"element must be a name or an Element, got {type(element).__name__}")
    load_family(element)
    if element not in REGISTRY:
        load_plugins()
    if element not in REGISTRY:
        load_families()  # for the hint
        raise ElementError(f"unknown element {element!r}{hint(element, REGISTRY)} "
                           f"(available: {', '.join(available_elements())})")
    if mesh is None:
        return ElementSpec(element, **params)
    _refuse_unknown(element, params)
    return _on_kind(element, mesh.kind, params)
