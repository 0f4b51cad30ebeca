"""Reports: convergence tables, results.json, VTU per level, PNG pictures and plots."""

from __future__ import annotations

import json
import warnings
from pathlib import Path

from polyfem.report.plots import convergence_plot, probe_plot
from polyfem.report.png import solution_png
from polyfem.report.vtu import write_level_vtu, write_quadratic_vtu


def write_outputs(result, outdir: Path) -> list[str]:
    """Write what the case's ``output:`` asks for; returns the written paths (also kept in
    ``result.files``)."""
    spec = result.case.output
    outdir.mkdir(parents=True, exist_ok=True)
    files = []
    if spec.vtu:
        for i, lv in enumerate(result.levels):
            p = outdir / f"{result.name}_level{i}_{lv.label}.vtu"
            write_level_vtu(p, lv)
            files.append(str(p))
            if lv.quadratic is not None:
                p = outdir / f"{result.name}_level{i}_{lv.label}_quadratic.vtu"
                write_quadratic_vtu(p, lv)
                files.append(str(p))
    if spec.png and result.levels:
        p = outdir / f"{result.name}_solution.png"
        try:
            solution_png(result.levels[-1], p, title=f"{result.name}: {result.levels[-1].label}")
            files.append(str(p))
        except Exception as exc:  # rendering needs OpenGL; the numbers do not
            warnings.warn(f"could not render {p} ({type(exc).__name__}: {exc})")
    if spec.plot and len(result.levels) > 1 and result.levels[0].errors:
        p = outdir / f"{result.name}_convergence.png"
        convergence_plot(result, p)
        files.append(str(p))
    if spec.plot and len(result.levels) > 1 and result.levels[0].probes:
        p = outdir / f"{result.name}_probes.png"
        probe_plot(result, p)
        files.append(str(p))
    if spec.json_:
        p = outdir / "results.json"
        files.append(str(p))
        data = result.to_dict()
        data["files"] = files
        p.write_text(json.dumps(data, indent=2))
    result.files = files
    return files
