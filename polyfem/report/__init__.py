"""Reports: convergence tables, results.json, VTU per level (or one XDMF collection), PNG pictures and plots."""

from __future__ import annotations

import warnings
from pathlib import Path

from polyfem.report.folder import DISK_ERRORS, RunFolder
from polyfem.report.plots import convergence_plot, probe_plot, sweep_plot
from polyfem.report.png import solution_png
from polyfem.report.vtu import piece_name, write_level_vtu, write_piece, write_pvd, write_quadratic_vtu
from polyfem.report.xdmf import write_xdmf, write_xdmf_piece, write_xdmf_pieces_collection, xdmf_piece_name


def _piece_files(index: Path, part, fmt: str) -> list[str]:
    """The pieces of the other ranks of the index ``index``, each written by its rank."""
    if fmt == "vtu":
        return [str(index.parent / piece_name(index, r)) for r in range(part.parts) if r != part.rank]
    names = [xdmf_piece_name(index, r) for r in range(part.parts) if r != part.rank]
    return [str(index.parent / f) for n in names for f in (n, Path(n).with_suffix(".h5").name)]


def _in_folder(write):
    """Run ``write(result, staging)`` in a :class:`~polyfem.report.folder.RunFolder`: the
    files appear under their names when all are written, the manifest last; an error or an
    interrupt while writing leaves none of them."""
    def wrapped(result, outdir: Path, folder: RunFolder | None = None, overwrite: bool = False) -> list[str]:
        folder = folder or RunFolder(outdir, overwrite, result.name).open()
        result.files = folder.save(lambda staging: write(result, staging))
        return result.files
    wrapped.__doc__ = write.__doc__
    wrapped.__name__ = write.__name__.lstrip("_")
    return wrapped


@_in_folder
def write_outputs(result, outdir: Path):
    """Write what the case's ``output:`` asks for into ``outdir`` (a :class:`RunFolder`:
    ``folder`` opened before the run, or opened here with ``overwrite``); returns the written
    paths (also kept in ``result.files``). results.json is written last and records the run's
    ``status``."""
    spec = result.case.output
    files = []
    fmt = spec.format
    distributed = any(lv.distributed for lv in result.levels)
    if fmt == "xdmf" and distributed:  # per level: one grid per rank (each rank writes its own) and an index
        indices = []
        for i, lv in enumerate(result.levels):
            p = outdir / f"{result.name}_level{i}_{lv.label}.xdmf"
            files += write_xdmf_piece(p, lv, index=True) + _piece_files(p, lv.part, fmt)
            indices.append(p.name)
        files.append(write_xdmf_pieces_collection(outdir / f"{result.name}.xdmf", indices,
                                                  result.levels[0].part.parts))
    elif fmt == "xdmf" and result.levels:
        files += write_xdmf(outdir / f"{result.name}.xdmf", result.levels)
    if fmt == "vtu":
        levels = []
        for i, lv in enumerate(result.levels):
            p = outdir / f"{result.name}_level{i}_{lv.label}.vtu"
            if lv.distributed:  # one piece per rank (each rank writes its own) and the .pvtu index
                p = p.with_suffix(".pvtu")
                files += write_piece(p, lv, index=True) + _piece_files(p, lv.part, fmt)
                levels.append(p.name)
                continue
            write_level_vtu(p, lv)
            files.append(str(p))
            levels.append(p.name)
            if lv.quadratic is not None:
                p = outdir / f"{result.name}_level{i}_{lv.label}_quadratic.vtu"
                write_quadratic_vtu(p, lv)
                files.append(str(p))
        if levels:
            p = outdir / f"{result.name}.pvd"
            write_pvd(p, levels)
            files.append(str(p))
    if spec.png and result.levels and result.levels[-1].distributed:
        index = "xdmf" if spec.format == "xdmf" else "pvtu"
        warnings.warn(f"output.png: {result.name} was solved on {result.levels[-1].part.parts} ranks, and no rank holds "
                      f"the whole mesh; open the pieces' index (.{index}) in ParaView (or run on one rank for the "
                      "picture)")
    elif spec.png and result.levels and result.status == "interrupted":
        # an interrupt may have come while VTK was being imported: its half-initialized
        # modules crash the process at the next import, so an interrupted run's files are
        # the numbers (VTU, results.json) without pictures
        warnings.warn(f"output.png: {result.name} was interrupted; its pictures are left out")
    elif spec.png and result.levels:
        p = outdir / f"{result.name}_solution.png"
        try:
            solution_png(result.levels[-1], p, title=f"{result.name}: {result.levels[-1].label}", view=spec.view,
                         up=spec.up)
            files.append(str(p))
        except Exception as exc:  # rendering needs OpenGL; the numbers do not
            if isinstance(exc, OSError) and exc.errno in DISK_ERRORS:
                raise  # the folder, not the renderer: the run's files cannot be written
            warnings.warn(f"could not render {p} ({type(exc).__name__}: {exc})")
    if result.status == "interrupted":
        return files, ("results.json" if spec.json_ else None), result.to_dict()
    if spec.plot and len(result.levels) > 1 and result.levels[0].errors:
        p = outdir / f"{result.name}_convergence.png"
        convergence_plot(result, p)
        files.append(str(p))
    if spec.plot and len(result.levels) > 1 and result.levels[0].probes:
        p = outdir / f"{result.name}_probes.png"
        probe_plot(result, p)
        files.append(str(p))
    return files, ("results.json" if spec.json_ else None), result.to_dict()


def write_rank_outputs(result, outdir: Path) -> list[str]:
    """The files a rank other than 0 writes: its pieces of the distributed levels, staged and
    moved into ``outdir`` (which rank 0 holds) as rank 0's files are."""
    fmt = result.case.output.format
    if fmt not in ("vtu", "xdmf"):
        return []
    write, ext = (write_piece, "pvtu") if fmt == "vtu" else (write_xdmf_piece, "xdmf")

    def pieces(staging):
        return [f for i, lv in enumerate(result.levels) if lv.distributed
                for f in write(staging / f"{result.name}_level{i}_{lv.label}.{ext}", lv)], None, None

    return RunFolder(outdir, name=result.name, shared=True).open().save(pieces)


@_in_folder
def write_sweep_outputs(sweep, outdir: Path):
    """The combined table of a sweep as ``sweep.csv`` and ``sweep.md``, ``sweep.json`` (last),
    and per probe a plot of its value (or ratio to its reference) at the finest level against
    the first numeric swept key. Per-combination VTU and PNG files are not written."""
    import csv

    files = []
    cols, rows = sweep.columns(), sweep.rows()
    p = outdir / "sweep.csv"
    with p.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=cols)
        w.writeheader()
        w.writerows(rows)
    files.append(str(p))
    p = outdir / "sweep.md"
    p.write_text(f"# {sweep.name}\n\n" + sweep.table(markdown=True) + "\n")
    files.append(str(p))
    plotted = [c for c in cols if c.endswith("_ratio")] or [
        c for c in cols if c not in sweep.keys and c not in ("level", "n_dofs", "h", "error", "rmse", "l2", "h1", "max")]
    for c in plotted:
        p = outdir / f"sweep_{c}.png"
        sweep_plot(sweep, p, c)
        files.append(str(p))
    return files, "sweep.json", sweep.to_dict()
