"""Results of a case: one :class:`LevelResult` per mesh, gathered in a :class:`Result`,
with the convergence table. A leaf module: the case runner and the reports both import it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from polyfem.mesh.io import to_meshio
from polyfem.mesh.vtk_files import to_pyvista

# VTK cell type numbers of the volume cells (the ``cell_type`` cell data)
VTK_TYPES = {"tetra": 10, "hexahedron": 12, "wedge": 13, "pyramid": 14, "polyhedron": 42}

ERROR_KEYS = ("rmse", "l2", "h1", "energy", "max", "pressure_l2", "eig_rmse", "eig_max_rel")


@dataclass
class LevelResult:
    """One mesh of a case: the solution at the DoFs and its errors and timings."""

    label: str
    mesh: object
    n_dofs: int
    h: float
    u: np.ndarray
    dof_positions: np.ndarray
    errors: dict
    timings: dict
    exact: np.ndarray | None = None
    solver: str = ""
    vertex_dofs: np.ndarray | None = None
    eigenvalues: list | None = None
    analytic: list | None = None
    analytic_kind: str | None = None
    modes: np.ndarray | None = None
    #: quadratic elements: {"points", "cell_type" ("triangle6" | "tetra10"), "cells",
    #: "point_data"}: the FE function on the simplices where it is P2 (for VTU output)
    quadratic: dict | None = None
    #: the case's probes: name -> value (a float, or a list per component)
    probes: dict = field(default_factory=dict)
    #: per-cell fields (elasticity: "stress" in Voigt order and "von_mises")
    cell_data: dict = field(default_factory=dict)
    #: further point fields at the mesh vertices, name -> (n_vertices,) or (n_vertices, c):
    #: what a problem type writes beside the fields of :meth:`point_fields` (VTU, XDMF)
    extra_fields: dict = field(default_factory=dict)
    #: formulation: mixed: the pressure at the mesh vertices (its DoFs)
    pressure: np.ndarray | None = None
    #: geometry problems: the name of the vertex field u ("distance", "mean_curvature",
    #: "displacement", "uv")
    field: str | None = None
    #: MPI ranks of a distributed solve (solver.method: petsc)
    ranks: int = 1
    #: the linear solver's iterations (None for a direct solver) and the final true
    #: relative residual ‖A x − b‖ / ‖b‖ of the solved system
    iterations: int | None = None
    residual: float | None = None
    #: a distributed solve on several ranks: this rank's part
    #: (:class:`~polyfem.mesh.partition.MeshPart`); ``mesh``, ``u``, ``exact`` and the
    #: fields are then those of the part (its own and its ghost cells), the errors, ``h``
    #: and ``n_dofs`` those of the whole mesh
    part: object = None

    @property
    def distributed(self) -> bool:
        """Whether no rank holds the whole mesh (a part of several)."""
        return self.part is not None and self.part.parts > 1

    def point_fields(self) -> dict:
        """The level's fields at the mesh vertices (the DoFs that sit there): ``solution``
        (scalar problems) or ``displacement`` and its magnitude, ``exact`` and ``error``
        with an exact solution, ``pressure`` (mixed formulation), ``mode_i`` (eigen), then
        :attr:`extra_fields`."""
        return self._own_point_fields() | self.extra_fields

    def _own_point_fields(self) -> dict:
        vd = self.vertex_dofs
        u = np.asarray(self.u)
        pd = {}
        if self.field is not None:
            pd[self.field] = u
            if u.ndim == 2 and self.field == "displacement":
                pd["displacement_magnitude"] = np.linalg.norm(u, axis=1)
            if self.field == "uv":
                pd["u_coordinate"], pd["v_coordinate"] = u[:, 0], u[:, 1]
            if self.exact is not None:
                pd["exact"], pd["error"] = self.exact, u - self.exact
            return pd
        if self.modes is not None:
            for i in range(min(self.modes.shape[1], 12)):
                pd[f"mode_{i}"] = self.modes[vd, i]
            pd["solution"] = self.modes[vd, min(1, self.modes.shape[1] - 1)]
            return pd
        if u.ndim == 1:
            pd["solution"] = u[vd]
            if self.exact is not None:
                pd["exact"] = self.exact[vd]
                pd["error"] = u[vd] - self.exact[vd]
        else:
            if self.pressure is not None:
                pd["pressure"] = self.pressure
            pd["displacement"] = u[vd]
            pd["displacement_magnitude"] = np.linalg.norm(u[vd], axis=1)
            if self.exact is not None:
                pd["exact"] = self.exact[vd]
                pd["error"] = u[vd] - self.exact[vd]
                pd["error_magnitude"] = np.linalg.norm(pd["error"], axis=1)
        return pd

    def cell_fields(self) -> dict:
        """Per cell (face of a polygon mesh): size, degree or VTK type and face count, and
        the level's cell data (elasticity: ``stress``, ``von_mises``, ``pressure``)."""
        mesh = self.mesh
        if mesh.kind == "volume":
            base = {"cell_type": np.array([VTK_TYPES[t] for t in mesh.cell_types], dtype=np.int32),
                    "volume": mesh.cell_volumes, "faces": mesh.cells.lengths.astype(np.int32)}
        else:
            base = {"area": mesh.face_areas, "degree": mesh.faces.lengths.astype(np.int32)}
        if mesh.cell_tags is not None:  # the file's cell tags, written back (NO_TAG: -1)
            base["tag"] = mesh.cell_tags
        return base | self.cell_data

    def component_names(self) -> dict:
        """The names of the components of the fields that have them (VTU ``ComponentName``):
        ``stress`` in VTK's symmetric-tensor order (XX, YY, ZZ, XY, YZ, XZ; 2D: XX, YY, XY)."""
        out = {}
        s = self.cell_data.get("stress")
        if s is not None and np.ndim(s) == 2:
            out["stress"] = {3: ["XX", "YY", "XY"], 6: ["XX", "YY", "ZZ", "XY", "YZ", "XZ"]}.get(np.shape(s)[1])
        return {k: v for k, v in out.items() if v}

    def to_meshio(self):
        """The level as a ``meshio.Mesh``: its mesh with :meth:`point_fields` and
        :meth:`cell_fields` (what its VTU file holds)."""
        return to_meshio(self.mesh, point_data=self.point_fields(), cell_data=self.cell_fields())

    def to_pyvista(self):
        """The level as a pyvista ``UnstructuredGrid``: its mesh (cells in mesh order, native
        VTK types) with :meth:`point_fields` and :meth:`cell_fields`."""
        return to_pyvista(self.mesh, self.point_fields(), self.cell_fields())

    def to_dict(self) -> dict:
        extra = {"probes": self.probes} if self.probes else {}
        if self.eigenvalues is not None:
            extra["eigenvalues"] = [float(v) for v in self.eigenvalues]
            if self.analytic is not None:
                extra["analytic_eigenvalues"] = [float(v) for v in self.analytic]
        return extra | {
            "label": self.label,
            "n_vertices": int(self.part.n_global_vertices if self.distributed else self.mesh.n_vertices),
            "n_cells": int(self.part.n_global_cells if self.distributed else self.mesh.n_cells),
            "n_dofs": int(self.n_dofs),
            "h": float(self.h),
            "errors": {k: float(v) for k, v in self.errors.items()},
            "timings": {k: float(v) for k, v in self.timings.items()},
            "solver": self.solver,
            "iterations": None if self.iterations is None else int(self.iterations),
            "residual": None if self.residual is None else float(self.residual),
        }


@dataclass
class Result:
    """All levels of a case; ``rates(key)`` are the observed convergence orders in h."""

    case: object  # the validated polyfem.cases.schema.Case
    name: str
    levels: list[LevelResult] = field(default_factory=list)
    outdir: Path | None = None
    files: list[str] = field(default_factory=list)
    #: elasticity: the law used ("plane strain", "plane stress", "3D") and the Lamé
    #: parameters it gives, with the material as given
    material: dict | None = None
    #: the run's warnings, once each (also printed), e.g. data that are all zero
    warnings: list[str] = field(default_factory=list)
    #: "complete", "failed" (a level raised an error: ``failure`` has the level and the
    #: message; ``levels`` the finished ones) or "interrupted"
    status: str = "complete"
    failure: dict | None = None

    def summary(self) -> str:
        """One line: name, problem (and elasticity's law), element, levels."""
        law = ""
        if self.material:
            mixed = ", mixed u-p" if self.material.get("formulation") == "mixed" else ""
            law = f" ({self.material['law']}{mixed})"
        return (f"{self.name}: {self.case.problem}{law}, element {self.case.element_name_params()[0]}, "
                f"{len(self.levels)} level(s)")

    def rates(self, key: str) -> list[float | None]:
        out = [None]
        for a, b in zip(self.levels[:-1], self.levels[1:]):
            ea, eb = a.errors.get(key), b.errors.get(key)
            if ea and eb and ea > 0 and eb > 0 and a.h != b.h and math.isfinite(ea) and math.isfinite(eb):
                out.append(math.log(ea / eb) / math.log(a.h / b.h))
            else:
                out.append(None)
        return out

    def table(self, markdown: bool = False) -> str:
        """The convergence table (plain text, or Markdown): :func:`convergence_table`."""
        return convergence_table(self, markdown=markdown)

    def to_dict(self) -> dict:
        keys = [k for k in ERROR_KEYS if any(k in lv.errors for lv in self.levels)]
        return {
            "name": self.name,
            "problem": self.case.problem,
            "element": self.case.element_name_params()[0],
            "element_params": self.case.element_name_params()[1],
            "case": self.case.model_dump(mode="json", by_alias=True, exclude_none=True),
            **({"material": self.material} if self.material else {}),
            "levels": [lv.to_dict() for lv in self.levels],
            "rates": {k: self.rates(k) for k in keys},
            "warnings": list(self.warnings),
            "status": self.status,
            **({"failure": self.failure} if self.failure else {}),
            "files": list(self.files),
        }


def _fmt_rate(r):
    return "" if r is None else f"{r:.2f}"


def probe_columns(probes: dict) -> dict:
    """A level's probes as table columns: scalar probes by name, vector probes as name_x,
    name_y(, name_z)."""
    out = {}
    for name, v in probes.items():
        if isinstance(v, list):
            out.update({f"{name}_{'xyz'[i]}": x for i, x in enumerate(v)})
        else:
            out[name] = v
    return out


def render_table(head: list[str], rows: list[list[str]], markdown: bool = False) -> str:
    """Rows of cell texts as Markdown, or as right-aligned plain text."""
    if markdown:
        lines = ["| " + " | ".join(head) + " |", "|" + "|".join("---" for _ in head) + "|"]
        return "\n".join(lines + ["| " + " | ".join(r) + " |" for r in rows])
    widths = [max([len(h)] + [len(r[i]) for r in rows]) for i, h in enumerate(head)]
    fmt = lambda cells: "  ".join(c.rjust(w) for c, w in zip(cells, widths))  # noqa: E731
    return "\n".join([fmt(head), fmt(["-" * w for w in widths])] + [fmt(r) for r in rows])


def convergence_table(result, markdown: bool = False) -> str:
    """Level, DoFs, h, every error with its observed rate, the seconds of assembly, of the
    solver's setup (factorization, AMG hierarchy) and of the whole solve, the iterations and
    the true residual."""
    keys = [k for k in ERROR_KEYS if any(k in lv.errors for lv in result.levels)]
    head = ["level", "DoFs", "h"]
    for k in keys:
        head += [k, "rate"]
    probe_cols = list(probe_columns(result.levels[0].probes)) if result.levels else []
    head += probe_cols
    # the timings the levels have (geometry problems have no assembly of their own)
    times = [t for t in ("assembly", "solver_setup", "solve") if any(t in lv.timings for lv in result.levels)]
    head += [f"{'setup' if t == 'solver_setup' else t} s" for t in times]
    its = any(lv.iterations is not None for lv in result.levels)
    res = any(lv.residual is not None for lv in result.levels)
    head += ["its"] * its + ["residual"] * res
    rates = {k: result.rates(k) for k in keys}
    rows = []
    for i, lv in enumerate(result.levels):
        row = [lv.label, str(lv.n_dofs), f"{lv.h:.3e}"]
        for k in keys:
            row += [f"{lv.errors[k]:.3e}", _fmt_rate(rates[k][i])]
        flat = probe_columns(lv.probes)
        row += ["" if flat.get(c) is None else f"{flat[c]:.6e}" for c in probe_cols]
        row += [f"{lv.timings.get(t, 0):.3f}" for t in times]
        row += ["" if lv.iterations is None else str(lv.iterations)] * its
        row += ["" if lv.residual is None else f"{lv.residual:.1e}"] * res
        rows.append(row)
    return render_table(head, rows, markdown)


@dataclass
class SweepRun:
    """One combination of a sweep: the swept ``values`` and its :class:`Result`, or the
    ``error`` that stopped it."""

    values: dict
    result: Result | None
    error: str | None = None


@dataclass
class SweepResult:
    """All combinations of a sweep; :meth:`rows` is the combined table (one row per
    combination and level)."""

    name: str
    keys: list[str]
    runs: list[SweepRun] = field(default_factory=list)
    outdir: Path | None = None
    files: list[str] = field(default_factory=list)
    #: the combinations whose worker process died (killed, crashed); each ran again alone
    died: list[dict] = field(default_factory=list)

    @property
    def failed(self) -> list[SweepRun]:
        return [r for r in self.runs if r.error is not None]

    def rows(self) -> list[dict]:
        """{swept key: value label, "level", "n_dofs", "h", error keys, probe columns
        (vector probes as name_x, ...; ``name_ratio`` against a probe's reference),
        "error" (the message of a failed combination)}."""
        out = []
        errs = [k for k in ERROR_KEYS if any(k in lv.errors for r in self.runs if r.result for lv in r.result.levels)]
        for run in self.runs:
            head = {k: value_label(v) for k, v in run.values.items()}
            if run.result is None:
                out.append({**head, "error": run.error})
                continue
            refs = {p.name: p.reference for p in getattr(run.result.case, "probes", []) if p.reference is not None}
            for lv in run.result.levels:
                row = {**head, "level": lv.label, "n_dofs": lv.n_dofs, "h": lv.h}
                row.update({k: lv.errors.get(k) for k in errs})
                row.update(probe_columns(lv.probes))
                row.update({f"{name}_ratio": probe_ratio(v, refs[name]) for name, v in lv.probes.items() if name in refs})
                out.append(row)
        return out

    def columns(self) -> list[str]:
        cols = []
        for row in self.rows():
            cols += [c for c in row if c not in cols]
        if "error" in cols:  # the failure message last
            cols = [c for c in cols if c != "error"] + ["error"]
        return cols

    def table(self, markdown: bool = False) -> str:
        """The combined table: plain text, or Markdown."""
        cols, rows = self.columns(), self.rows()
        return render_table(cols, [[_fmt_cell(r.get(c)) for c in cols] for r in rows], markdown)

    def to_dict(self) -> dict:
        return {"name": self.name, "sweep": self.keys,
                "runs": [{"values": r.values, "error": r.error,
                          **({"result": r.result.to_dict()} if r.result else {})} for r in self.runs],
                "status": "failed" if self.failed or self.died else "complete",
                "worker_died": list(self.died),
                "files": list(self.files)}


def probe_ratio(value, reference) -> float:
    """value / reference for a scalar probe; for a vector probe, the ratio of the component
    where the reference is largest in magnitude."""
    if isinstance(reference, list):
        i = max(range(len(reference)), key=lambda j: abs(reference[j]))
        return float(value[i]) / float(reference[i])
    v = value[-1] if isinstance(value, list) else value
    return float(v) / float(reference)


def value_label(value) -> str:
    """A short text for a swept value (``{name: vr, order: 2}`` -> ``vr(order=2)``)."""
    if isinstance(value, dict) and "name" in value:
        extra = ",".join(f"{k}={v}" for k, v in value.items() if k != "name")
        return f"{value['name']}({extra})" if extra else str(value["name"])
    return str(value)


def _fmt_cell(v) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        return f"{v:.6g}" if abs(v) >= 1e-3 or v == 0 else f"{v:.4e}"
    return str(v)
