"""The geometry-processing problems (:mod:`polyfem.geometry`) as problem types: a field
per vertex of a surface, its nodal errors against ``exact``, VTU/PNG output as for the other
problems. Their parameters go under ``geometry:``."""

from __future__ import annotations

import time

import numpy as np

from polyfem import geometry as geo
from polyfem.cases.problem_types.base import Level, ProblemType
from polyfem.cases.specs import Expr, GeometrySpec
from polyfem.errors import CaseError
from polyfem.lazy import lazy_module

# loaded when first used (start-up time of the command)
results = lazy_module("polyfem.results")
ex = lazy_module("polyfem.expressions")  # loaded with the first expression (start-up time)


def vertex_set(mesh, spec, key: str, consts) -> np.ndarray:
    """Vertex indices of a geometry key: a condition in x, y, z or a list of indices."""
    if isinstance(spec, list):
        v = np.unique(np.asarray(spec, dtype=np.int64))
        if len(v) and (v.min() < 0 or v.max() >= mesh.n_vertices):
            raise CaseError(f"{key}: vertex indices must be in [0, {mesh.n_vertices - 1}]")
    else:
        cond = ex.evaluate(ex.parse(spec, key, constants=consts, condition=True), mesh.points, key=key)
        if cond.dtype != bool:
            raise CaseError(f"{key}: {spec!r} is not a condition (use comparisons such as 'z > 0.9')")
        v = np.flatnonzero(cond)
    if len(v) == 0:
        raise CaseError(f"{key}: selects no vertex (check {spec!r})")
    return v


class GeometryType(ProblemType):
    """A geometry problem: :meth:`field` computes the vertex field of one mesh."""

    #: the keys of ``geometry:`` this problem takes, and those it needs
    geometry_keys: tuple[str, ...] = ()
    required: tuple[str, ...] = ()
    #: operators without a weak form that this problem accepts as ``element:``
    operators: bool = False
    keys = {"geometry": (GeometrySpec | None, None)}

    def key_names(self) -> list[str]:
        return [f"geometry.{k}" for k in self.geometry_keys] + [k for k in self.keys if k != "geometry"]

    def check(self, case) -> None:
        g = case.geometry or GeometrySpec()
        case.geometry = g
        stray = [k for k in GeometrySpec.model_fields if k in g.model_fields_set and k not in self.geometry_keys]
        if stray:
            raise ValueError(f"geometry.{stray[0]} does not apply to problem {self.name} (its keys: "
                             f"{', '.join(self.geometry_keys)})")
        for key in self.required:
            if getattr(g, key) is None:
                raise ValueError(f"geometry.{key}: problem {self.name} needs it")

    def expressions(self, case):
        return [("exact", case.exact, False)] if getattr(case, "exact", None) is not None else []

    def resolve_element(self, name: str, params: dict):
        """An element spec, or the name of an operator without a weak form (uniform,
        mean_value; "cotan" is p1)."""
        if name in geo.OPERATOR_NAMES:
            if params:
                raise CaseError(f"element: {name} has no parameters")
            if not self.operators:
                raise CaseError(f"element: {name} has no weak form; problem {self.name} needs an element (cotan/p1, "
                                "idt, vr, diamond, ...)")
            return name
        return super().resolve_element("p1" if name == "cotan" else name, params)

    def field(self, case, mesh, element, consts) -> tuple[np.ndarray, str, dict, object]:
        """(field (n,) or (n, d), its name, probes, the mesh it lives on)."""
        raise NotImplementedError

    def level_field(self, case, mesh, element):
        """(field, name, probes, exact, mesh) of one level."""
        consts = ex.constants(case.constants)
        u, name, found, mesh = self.field(case, mesh, element, consts)
        exact = None
        if getattr(case, "exact", None) is not None:
            exact = ex.evaluate(ex.parse(case.exact, "exact", constants=consts, condition=False), mesh.points,
                                key="exact")
        return u, name, found, exact, mesh

    def check_level(self, case, problem, element, mesh, index: int) -> None:
        if index == 0:  # validate = the first level's field (cheap), every file read
            self.level_field(case, mesh, element)

    def solve(self, case, problem, element, level: Level) -> results.LevelResult:
        t0 = time.perf_counter()
        u, field_name, found, exact, mesh = self.level_field(case, level.mesh, element)
        errors = {}
        if exact is not None:
            e = u - exact
            errors = {"rmse": float(np.sqrt(np.mean(e**2))), "max": float(np.abs(e).max())}
        return results.LevelResult(
            label=level.label, mesh=mesh, n_dofs=mesh.n_vertices, h=mesh.mean_edge_length, u=u,
            dof_positions=mesh.points, errors=errors,
            timings={"mesh": level.t_mesh, "solve": time.perf_counter() - t0}, exact=exact,
            vertex_dofs=np.arange(mesh.n_vertices), probes=found, field=field_name)


def _check_method(case, name: str, allowed: tuple[str, ...]) -> None:
    m = case.geometry.method
    if m is not None and m not in allowed:
        raise ValueError(f"geometry.method: {m!r} is not a method of problem {name} (its methods: "
                         f"{', '.join(allowed)})")


class Geodesics(GeometryType):
    name = "geodesics"
    summary = ("geodesic distance from source vertices: the heat method with any Laplacian, exact (MMP) or on the "
               "vertices as a point cloud")
    geometry_keys = ("sources", "t", "method")
    required = ("sources",)
    keys = {**GeometryType.keys, "exact": (Expr | None, None)}  # the exact distance
    outputs = ("distance", "exact", "error")

    def check(self, case) -> None:
        super().check(case)
        _check_method(case, self.name, ("heat", "exact", "point_cloud"))
        if case.geometry.method in ("exact", "point_cloud") and "element" in case.model_fields_set:
            raise ValueError(f"element: geometry.method {case.geometry.method} uses no element; drop element: "
                             "(or use method heat)")
        if case.geometry.method == "exact" and case.geometry.t is not None:
            raise ValueError("geometry.t is the heat method's time; method exact has none")

    def field(self, case, mesh, element, consts):
        g = case.geometry
        src = vertex_set(mesh, g.sources, "geometry.sources", consts)
        if g.method == "exact":
            return geo.exact_geodesics(mesh, src), "distance", {}, mesh
        if g.method == "point_cloud":
            if mesh.kind != "surface":
                raise CaseError(f"geometry.method point_cloud: the vertices of a surface are the cloud, got a "
                                f"{mesh.kind} mesh")
            return geo.PointCloudGeodesics(mesh.points, t=g.t).distance(src), "distance", {}, mesh
        return geo.heat_geodesics(mesh, src, element, t=g.t), "distance", {}, mesh


class LogMap(GeometryType):
    name = "log_map"
    summary = "logarithmic map at a source vertex (the vector heat method), with any Laplacian, pictured as a texture"
    geometry_keys = ("sources", "t")
    required = ("sources",)
    outputs = ("uv", "u_coordinate", "v_coordinate")

    def field(self, case, mesh, element, consts):
        g = case.geometry
        src = vertex_set(mesh, g.sources, "geometry.sources", consts)
        if len(src) != 1:
            raise CaseError(f"geometry.sources: the log map has one source vertex, the condition selects {len(src)} "
                            "(give a list of one index)")
        uv = geo.VectorHeat(mesh, element, t=g.t).log_map(int(src[0]))
        return uv, "uv", {}, mesh


class Curvature(GeometryType):
    name = "curvature"
    summary = ("mean curvature (from the Laplacian of the positions), Gaussian curvature (angle defect) or a principal "
               "curvature")
    geometry_keys = ("kind",)
    keys = {**GeometryType.keys, "exact": (Expr | None, None)}  # the exact curvature
    outputs = ("mean_curvature", "gaussian_curvature", "k1_curvature", "k2_curvature", "exact", "error")

    def field(self, case, mesh, element, consts):
        kind = case.geometry.kind
        if kind in ("k1", "k2"):  # principal curvatures, the larger or the smaller
            u = geo.principal_curvatures(mesh, element)[0 if kind == "k1" else 1]
        else:
            u = geo.mean_curvature(mesh, element) if kind == "mean" else geo.gaussian_curvature(mesh)
        return u, f"{kind}_curvature", {}, mesh


class Smoothing(GeometryType):
    name = "smoothing"
    summary = "implicit Laplacian smoothing or mean-curvature flow"
    geometry_keys = ("t", "t_unit", "steps", "flow")
    required = ("t",)
    outputs = ("displacement", "displacement_magnitude")

    def field(self, case, mesh, element, consts):
        g = case.geometry
        return geo.smooth(mesh, g.t, element, steps=g.steps, flow=g.flow, t_unit=g.t_unit).points - mesh.points, \
            "displacement", {}, mesh


class Editing(GeometryType):
    name = "editing"
    summary = "Laplacian surface editing: anchors, handles moved by a translation, optional ARAP rotations"
    geometry_keys = ("anchors", "handles", "move", "rotations", "weights", "k")
    required = ("anchors", "handles", "move")
    operators = True
    outputs = ("displacement", "displacement_magnitude")

    def check(self, case) -> None:
        super().check(case)
        g = case.geometry
        if len(g.move) not in (2, 3):
            raise ValueError(f"geometry.move: a translation of 2 or 3 components, got {g.move}")
        if g.k is not None:
            both = [key for key in ("rotations", "weights") if key in g.model_fields_set]
            if both:
                raise ValueError(f"geometry.{both[0]} is of Laplacian editing; geometry.k asks for the k-harmonic "
                                 "deformation (anchors and handles fixed exactly): drop one of them")
            if case.element_name_params()[0] in geo.OPERATOR_NAMES:
                raise ValueError(f"element: {case.element_name_params()[0]} has no stiffness; geometry.k needs an "
                                 "element (cotan, diamond, vr, ...)")

    def field(self, case, mesh, element, consts):
        g = case.geometry
        anchors = vertex_set(mesh, g.anchors, "geometry.anchors", consts)
        handles = vertex_set(mesh, g.handles, "geometry.handles", consts)
        if len(g.move) != mesh.dim:
            raise CaseError(f"geometry.move: the mesh is {mesh.dim}D, the translation has {len(g.move)} components")
        anchors = np.setdiff1d(anchors, handles)
        if g.k is not None:  # k-harmonic deformation (Botsch & Kobbelt 2004)
            fixed = np.r_[anchors, handles]
            targets = np.r_[mesh.points[anchors], mesh.points[handles] + np.asarray(g.move)]
            Y = geo.k_harmonic_deformation(mesh, fixed, targets, g.k, element)
            return Y - mesh.points, "displacement", {}, mesh
        ed = geo.LaplacianEditor(mesh, anchors, handles, element, weights=g.weights, rotations=g.rotations)
        return ed.deform(mesh.points[handles] + np.asarray(g.move)) - mesh.points, "displacement", {}, mesh


class Parameterization(GeometryType):
    name = "parameterization"
    summary = ("harmonic map of a disk onto a circle or a square, or a free-boundary conformal map (LSCM, "
               "spectral); fold-overs and distortion")
    geometry_keys = ("method", "boundary", "fill_holes", "patch")
    operators = True
    outputs = ("uv", "u_coordinate", "v_coordinate")

    def check(self, case) -> None:
        super().check(case)
        _check_method(case, self.name, ("harmonic", "lscm", "spectral"))
        g = case.geometry
        method = g.method or "harmonic"
        if method != "harmonic" and "boundary" in g.model_fields_set:
            raise ValueError(f"geometry.boundary applies to method harmonic (a fixed boundary); method {method} "
                             "leaves the boundary free")
        if method != "harmonic" and case.element_name_params()[0] in geo.OPERATOR_NAMES:
            raise ValueError(f"element: {case.element_name_params()[0]} has no stiffness; method {method} needs an "
                             "element (cotan, diamond, vr, ...)")

    def field(self, case, mesh, element, consts):
        g = case.geometry
        if g.patch is not None:
            if g.patch.source >= mesh.n_vertices:
                raise CaseError(f"geometry.patch.source: vertex {g.patch.source} is not in the mesh "
                                f"({mesh.n_vertices} vertices)")
            mesh = geo.geodesic_disk(mesh, g.patch.source, g.patch.radius)[0]
        if g.fill_holes:
            mesh = geo.fill_holes(mesh)
        if g.method == "lscm":
            u = geo.lscm(mesh, element)
        elif g.method == "spectral":
            u = geo.spectral_conformal(mesh, element)
        else:
            u = geo.parameterize(mesh, element, boundary=g.boundary)
        d = geo.distortion(mesh, u)
        ratio = np.log10(np.maximum(np.abs(d["area"]), 1e-300))
        probes = {"fold_overs": float(geo.fold_overs(mesh, u)), "conformal_median": float(np.median(d["conformal"])),
                  "log10_area_p1": float(np.quantile(ratio, 0.01)), "log10_area_p99": float(np.quantile(ratio, 0.99))}
        return u, "uv", probes, mesh


GEOMETRY_TYPES = (Geodesics, Curvature, Smoothing, Editing, Parameterization, LogMap)
