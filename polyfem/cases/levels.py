"""The levels of a case: one loader per mesh (a file, a list of files, a generated family,
tetrahedralized surfaces), this rank's part of a distributed level, and the loop that
solves them in order (a failing level keeps the finished ones)."""

from __future__ import annotations

import time
import warnings
from pathlib import Path

import numpy as np

import polyfem.cases.budget as budget
from polyfem.cases.problem_types import Level, problem_type
from polyfem.cases.schema import Case
from polyfem.errors import PolyfemError
from polyfem.lazy import lazy_module
from polyfem.mesh.generate.tetrahedralize import decimated, tetrahedralize
from polyfem.mesh.generate.families import FAMILIES, generate

# loaded when first used (start-up time of the command)
distribute = lazy_module("polyfem.mesh.distribute")
holes = lazy_module("polyfem.mesh.holes")
slab = lazy_module("polyfem.mesh.generate.slab")
mesh_io = lazy_module("polyfem.mesh.io")
partition = lazy_module("polyfem.mesh.partition")
distributed = lazy_module("polyfem.problems.distributed")
results = lazy_module("polyfem.results")
polyhedral = lazy_module("polyfem.mesh.generate.polyhedral")


def mesh_levels(case: Case, base: Path) -> list[tuple[str, object]]:
    """(label, loader) per level of the case's mesh specification."""
    spec = case.mesh
    if spec.volume_fill is not None:
        ts = spec.volume_fill
        if spec.file is not None:
            stem = Path(spec.file).stem

            def surface(p=base / spec.file):
                mesh = mesh_io.read_mesh(p)
                for lv in range(spec.levels):  # the tetrahedra of every level, before fTetWild runs
                    budget.check_tetrahedralize(case, (mesh.points.min(axis=0), mesh.points.max(axis=0)), lv)
                return prepared(mesh, ts)
        else:
            stem = f"{spec.generate}_{spec.start_level}"
            surface = (lambda: prepared(generated(spec, spec.start_level), ts))
        if spec.polyhedral is not None:
            opts = ts.ftetwild() if ts.method == "dual" else {"seed": spec.seed}
            return [(f"{stem}_{ts.method}{lv}", lambda lv=lv: polyhedral.polyhedral_mesh(surface(), ts.edge_length * ts.ratio**lv,
                                                                            method=ts.method, **opts))
                    for lv in range(spec.levels)]
        return [(f"{stem}_tets{lv}", lambda lv=lv: tetrahedralize(surface(), edge_length=ts.edge_length * ts.ratio**lv,
                                                                  **ts.ftetwild()))
                for lv in range(spec.levels)]
    if spec.file is not None:
        path = base / spec.file
        return [(Path(spec.file).stem, lambda p=path: mesh_io.read_mesh(p))]
    if spec.files is not None:
        return [(Path(f).stem, lambda p=base / f: mesh_io.read_mesh(p)) for f in spec.files]
    fam = spec.generate
    return [(f"{fam}_{lv}", lambda lv=lv: generated(spec, lv)) for lv in range(spec.start_level, spec.start_level + spec.levels)]


def prepared(surface, fill):
    """The surface as ``tetrahedralize`` / ``polyhedral`` asks: holes closed, decimated."""
    if fill.fill_holes:
        surface = holes.fill_holes(surface, keep=None)
    if fill.decimate:
        surface = decimated(surface, fill.decimate)
    return surface


def generated(spec, level):
    """Level ``level`` of the generated family of a ``mesh:`` section."""
    return generate(spec.generate, level, cells=spec.cells, n=spec.n, seed=spec.seed, **spec.family_options())


def checked_levels(case: Case, base: Path) -> list[tuple[str, object]]:
    """The levels ``validate`` reads: every file of a list of files, else the first level
    (generated and tetrahedralized levels differ in size only)."""
    levels = mesh_levels(case, base)
    every = case.mesh.files is not None and case.mesh.volume_fill is None
    return levels if every else levels[:1]


def level_part(c: Case, base: Path, i: int, load):
    """This rank's part of level ``i`` (solver.method: petsc). ``partition: auto``: the grid
    families (unit cube, jittered or not) generated per rank (:func:`~polyfem.mesh.generate.slab.slab_part`), the pieces
    of a distributed run (``.pvtu`` or ``.xdmf`` index) read per rank, any other mesh loaded on rank 0, cut along the
    Morton curve and scattered; ``morton`` / ``metis``: every mesh loaded on rank 0, cut so
    and scattered. On one rank: the whole mesh."""
    _, MPI = distributed.petsc()
    comm = MPI.COMM_WORLD
    size, spec, how = comm.Get_size(), c.mesh, c.solver.partition
    if size == 1:
        mesh = load()
        return partition.mesh_part(mesh, np.zeros(mesh.n_cells, dtype=np.int64), 0)
    cut = partition.metis_partition if how == "metis" else partition.sfc_partition
    options = spec.family_options()
    if how == "auto" and spec.generate in slab.SLAB_FAMILIES and spec.volume_fill is None and set(options) <= {"jitter"}:
        n = FAMILIES[spec.generate].size_at(spec.start_level + i, spec.cells, spec.n)
        if size <= n:
            return slab.slab_part(spec.generate, n, comm.Get_rank(), size, jitter=options.get("jitter", 0.0),
                             seed=spec.seed)
    if how == "auto" and spec.file is not None and spec.volume_fill is None \
            and Path(spec.file).suffix.lower() in (".pvtu", ".xdmf") and mesh_io.mesh_pieces(base / spec.file):
        return distribute.read_part(base / spec.file, comm)
    return distribute.scatter_part(comm, load, partition=cut)


def run_levels(c: Case, base: Path, result: results.Result, progress=None) -> results.Result:
    """Solve the case's levels in order into ``result``: per level the mesh is loaded (or
    this rank's part of it), the problem type solves it
    (:meth:`~polyfem.cases.problem_types.ProblemType.solve`) and its
    :class:`~polyfem.results.LevelResult` is appended; an error names the level and keeps
    the finished ones in ``result``.

    Parameters
    ----------
    c : Case
        A validated case (:func:`polyfem.cases.load.load_case`).
    base : Path
        The folder the case's relative paths start from.
    result : Result
        Filled in place (``levels``, ``material``).
    progress : callable(done, total, label), optional

    Returns
    -------
    ``result``
    """
    ptype = problem_type(c.problem)
    problem = ptype.build(c)
    element = ptype.element(c)
    levels = mesh_levels(c, base)
    total = len(levels)
    for i, (label, load) in enumerate(levels):
        if progress:
            progress(i, total, label)
        t0 = time.perf_counter()
        part = level_part(c, base, i, load) if c.solver.method == "petsc" else None
        mesh = load() if part is None else part.mesh
        level = Level(label=label, index=i, mesh=mesh, part=part, t_mesh=time.perf_counter() - t0)
        try:
            lv = ptype.solve(c, problem, element, level)
            if i == 0:
                result.material = ptype.describe(c, problem, mesh)
        except PolyfemError as exc:
            raise type(exc)(f"{label}: {exc}") from None
        result.levels.append(lv)
    if progress:
        progress(total, total, "done")
    return result


def warn_non_finite(result: results.Result) -> None:
    """A NaN or infinity in a level's solution, errors or probes is said, never passed on
    silently (results.json writes them as null)."""
    for lv in result.levels:
        bad = [k for k, v in lv.errors.items() if not np.isfinite(v)]
        bad += [f"probe {k}" for k, v in lv.probes.items() if not np.all(np.isfinite(np.asarray(v, dtype=float)))]
        u = np.asarray(lv.u, dtype=float) if lv.u is not None else np.zeros(0)
        if u.size and not np.isfinite(u).all():
            bad.insert(0, f"the solution ({int((~np.isfinite(u)).sum())} values)")
        if bad:
            warnings.warn(f"{lv.label}: not finite: {', '.join(bad)}")
