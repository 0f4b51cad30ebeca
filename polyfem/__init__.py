"""polyfem: discrete Laplacians and shape functions on general polygonal and polyhedral meshes.

Sign convention: ``stiffness`` is symmetric positive semi-definite, K_ij = ∫ ∇φi·∇φj, and
the discrete Laplacian is −M⁻¹K.
"""

from importlib import import_module
from typing import TYPE_CHECKING

from polyfem.errors import CaseError, ElementError, ExpressionError, MeshError, OutputError, PolyfemError, SolverError

if TYPE_CHECKING:  # for the annotations only: the names load lazily (below)
    from polyfem.results import Result

#: the package's names and the module each comes from: loaded when first used, so that
#: ``polyfem --version`` or a script that needs only the mesh layer does not load the
#: element, assembly and solver modules
_LAZY = {
    "elements": ("polyfem.elements", None), "mixed": ("polyfem.mixed", None),
    **{n: ("polyfem.assembly", n) for n in ("dof_positions", "elasticity", "gradient", "lame_parameters", "mass",
                                             "probe", "stiffness")},
    **{n: ("polyfem.elements", n) for n in ("Element", "available_elements", "get_element", "point_cloud_laplacian",
                                             "register", "tufted_laplacian")},
    **{n: ("polyfem.mesh", n) for n in ("Mesh", "read_mesh", "write_mesh")},
    "generators": ("polyfem.mesh.generate", None),
    **{n: ("polyfem.results", n) for n in ("LevelResult", "Result")},
}


def __getattr__(name):
    if name not in _LAZY:
        raise AttributeError(f"module 'polyfem' has no attribute {name!r}")
    module, attr = _LAZY[name]
    value = import_module(module) if attr is None else getattr(import_module(module), attr)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(_LAZY))


__version__ = "0.1.0"


def run(case, outdir=None, progress=None, overrides=None, write: bool = True, jobs: int | None = None,
        executor: str | None = None, overwrite: bool = False) -> "Result":
    """Run a case and write its files.

    Parameters
    ----------
    case : path to a YAML file, YAML text, dict or Case
    outdir : str or Path, optional
        Where to write results.json, one .vtu per level and PNGs; defaults to the case's
        ``output.dir`` (relative to the case file); without either, nothing is written.
    write : bool
        False: write nothing (``result.outdir`` still says where the files would go); the
        levels give their fields as ``result.levels[i].to_meshio()`` / ``.to_pyvista()``.
    progress : callable(done, total, label), optional
    overrides : {dotted key: value}, optional
        Case keys to replace before validation, e.g. ``{"material.nu": 0.49}``.
    jobs : int, optional
        A sweep's combinations on this many local worker processes.
    executor : str, optional
        ``"local"`` (default) or ``"dask:HOST:PORT"``: a sweep's combinations as tasks of a
        Dask cluster (``pip install -e ".[dask]"``).
    overwrite : bool
        Write into an output folder that is not empty, replacing the files of the earlier run
        listed in its results.json (default: such a folder is refused before the solve).

    Returns
    -------
    :class:`Result` (``result.files``: the written paths), or for a case with ``sweep:`` a
    :class:`~polyfem.results.SweepResult` (the combined table in sweep.csv / sweep.md).
    When a level fails (or the run is interrupted) the error is raised after the finished
    levels are written, with ``status`` "failed" (or "interrupted") in results.json.
    """
    # deferred: every ``import polyfem.<module>`` runs this file first, and most of them need
    # neither the case machinery (pydantic, yaml, sympy) nor the report writers
    from polyfem.cases.paths import check_output_dir
    from polyfem.cases.runner import run as run_case
    from polyfem.mesh.distribute import on_every_rank
    from polyfem.problems.distributed import petsc, world_rank
    from polyfem.report import write_outputs, write_rank_outputs, write_sweep_outputs
    from polyfem.report.folder import RunFolder
    from polyfem.results import SweepResult

    folder = None

    def start(case, name, out):  # before the solve: a folder that cannot be used is refused now
        nonlocal folder
        if write and out is not None and world_rank() == 0:
            check_output_dir(out)
            folder = RunFolder(out, overwrite, "sweep" if case.sweep else name).open()

    try:
        result = run_case(case, outdir=outdir, progress=progress, overrides=overrides, jobs=jobs, executor=executor,
                          on_start=start)
    except BaseException as exc:
        partial = getattr(exc, "partial", None)
        # the finished levels (on one rank: the other ranks' pieces of a distributed level are
        # not written when a later level fails)
        if folder is not None and partial is not None and partial.levels \
                and not any(lv.distributed for lv in partial.levels):
            partial.outdir = folder.path
            write_outputs(partial, folder.path, folder=folder)  # the finished levels, status failed / interrupted
        elif folder is not None:
            folder.abandon()
        raise
    if write and result.outdir is not None:
        sweep = isinstance(result, SweepResult)
        try:
            if not sweep and any(lv.distributed for lv in result.levels):
                # under mpirun every rank writes its pieces, all of them in place (or an error on
                # every rank) before rank 0 writes the index and results.json
                _, MPI = petsc()
                on_every_rank(MPI.COMM_WORLD, lambda: write_rank_outputs(result, result.outdir) if world_rank() else None)
            if world_rank() == 0:
                (write_sweep_outputs if sweep else write_outputs)(result, result.outdir, folder=folder)
        except BaseException:
            if folder is not None:
                folder.abandon()
            raise
    return result


__all__ = [
    "Mesh", "read_mesh", "write_mesh", "generators", "elements", "mixed",
    "stiffness", "mass", "gradient", "elasticity", "dof_positions", "lame_parameters", "probe",
    "Element", "available_elements", "get_element", "register", "run", "Result", "LevelResult", "point_cloud_laplacian", "tufted_laplacian",
    "PolyfemError", "MeshError", "ElementError", "CaseError", "ExpressionError", "SolverError", "OutputError",
]
