"""The ``polyfem`` command: run and validate cases, describe meshes."""

from __future__ import annotations

import argparse
import json
import os
import sys
import threading
import warnings
from importlib import import_module
from pathlib import Path

import numpy as np

from polyfem import __version__, run
from polyfem.cases.budget import parse_memory
from polyfem.cases import yaml_text
from polyfem.cases.paths import check_output_dir
from polyfem.cases.check import check_case
from polyfem.cases.problem_types import problem_types
from polyfem.cases.levels import mesh_levels
from polyfem.cases.load import load_case
from polyfem.errors import CaseError, PolyfemError
from polyfem.lazy import lazy_module
from polyfem.text import clip, shorten_lists

# loaded when first used (start-up time of the command)
tqdm = lazy_module("tqdm")  # the progress bar of run only
webbrowser = lazy_module("webbrowser")  # edit only
mesh_io = lazy_module("polyfem.mesh.io")
distributed = lazy_module("polyfem.problems.distributed")
results = lazy_module("polyfem.results")


def _overrides(args) -> dict:
    """``--set key=value`` options: the value is read as YAML (numbers, lists, mappings)."""
    out = {}
    for item in args.set or []:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise CaseError(f"--set {item!r}: expected KEY=VALUE, e.g. --set material.nu=0.49")
        out[key.strip()] = yaml_text.load(value, f"--set {clip(item)}")
    return out


def _each_case(fn):
    """Run ``fn(args)`` for every case given (``args.case`` set to each); with several, a
    failing case is reported and the others still run; the exit code is the worst one."""
    def each(args) -> int:
        if len(args.cases) == 1:
            args.case = args.cases[0]
            return fn(args)
        worst = 0
        for case in args.cases:
            args.case = case
            try:
                worst = max(worst, fn(args))
            except PolyfemError as exc:
                if args.debug:
                    raise
                if distributed.world_rank() == 0:  # under mpirun an error is raised on every rank: said once
                    # with several cases, every message names its case
                    msg = str(exc) if str(exc).startswith(str(case)) else f"{case}: {exc}"
                    print(f"polyfem: error: {shorten_lists(msg)}", file=sys.stderr)
                worst = 2
        return worst
    return each


def _cmd_run(args) -> int:
    overrides = _overrides(args)
    case, base, source = load_case(args.case, overrides)
    out = args.output
    if out is not None and len(args.cases) > 1:  # one folder per case
        out = out / (case.name or Path(args.case).stem)
    if out is None:
        out = (base / case.output.dir).resolve() if case.output.dir else Path("polyfem-out") / (case.name or Path(args.case).stem)
    check_output_dir(out, case_file=Path(args.case), key="-o" if args.output is not None else "output.dir")
    if distributed.world_rank() != 0:  # under mpirun every rank computes, rank 0 reports and writes
        run(args.case, outdir=out, overrides=overrides, jobs=args.jobs, executor=args.executor)
        return 0
    bar = None
    if not args.quiet:
        bar = tqdm.tqdm(total=None, desc="polyfem", unit="level", file=sys.stderr, leave=False, disable=None)

    def progress(done, total, label):
        if bar is None:
            return
        bar.total = total
        bar.n = done
        bar.set_description(f"solving {label}" if done < total else "writing output")
        bar.refresh()

    try:
        result = run(args.case, outdir=out, progress=progress, overrides=overrides, jobs=args.jobs,
                     executor=args.executor, overwrite=args.overwrite)
    except BaseException as exc:
        if bar is not None:
            bar.close()
        partial = getattr(exc, "partial", None)
        if partial is not None and partial.levels and partial.files:  # the finished levels were written
            print(partial.summary())
            print(partial.table())
            print(f"\nwrote {len(partial.files)} files of the {len(partial.levels)} finished level(s) to {out} "
                  f"(status: {partial.status})", file=sys.stderr)
        raise
    if bar is not None:
        bar.close()
    if isinstance(result, results.SweepResult):
        n, bad = len(result.runs), result.failed
        print(f"{result.name}: sweep over {', '.join(result.keys)}, {n} combination(s), {n - len(bad)} solved")
        print(result.table())
        for r in bad:
            combo = ", ".join(f"{k}={results.value_label(v)}" for k, v in r.values.items())
            print(f"polyfem: error: sweep combination {combo}: {r.error}", file=sys.stderr)
        for values in result.died:
            combo = ", ".join(f"{k}={results.value_label(v)}" for k, v in values.items())
            again = "failed again" if any(r.values == values for r in bad) else "completed"
            print(f"polyfem: error: sweep combination {combo}: a worker process died while it ran (killed or crashed); "
                  f"it was run again alone and {again}", file=sys.stderr)
        print(f"\nwrote {len(result.files)} files to {out}")
        return 1 if bad or result.died else 0
    print(result.summary())
    print(result.table())
    if getattr(args, "verbose", False):
        for lv in result.levels:
            times = ", ".join(f"{k} {v:.3g} s" for k, v in lv.timings.items())
            its = "" if lv.iterations is None else f", {lv.iterations} iterations"
            res = "" if lv.residual is None else f", residual {lv.residual:.2e}"
            print(f"  {lv.label}: solver {lv.solver or '-'}{its}{res}; {times}")
    last = result.levels[-1] if result.levels else None
    if last is not None and last.analytic is not None:
        what = ("unit ball, Dirichlet: squared spherical Bessel zeros" if last.analytic_kind == "ball"
                else "unit sphere, l(l+1)")
        print(f"\n{last.label}: computed vs analytic eigenvalues ({what})")
        print(f"{'i':>4} {'computed':>12} {'analytic':>10} {'rel. error':>11}")
        for i, (c, a) in enumerate(zip(last.eigenvalues, last.analytic)):
            rel = f"{(c - a) / a:+.3e}" if a else ""
            print(f"{i:>4} {c:>12.6f} {a:>10.4f} {rel:>11}")
    print(f"\nwrote {len(result.files)} files to {out}")
    return 0


def _cmd_validate(args) -> int:
    case, base, _ = load_case(args.case, _overrides(args))
    if case.output.dir:  # run writes there: it must be a folder run can write
        check_output_dir((base / case.output.dir).resolve(), case_file=Path(args.case))
    checked = check_case(args.case, _overrides(args))
    print(f"{args.case}: valid ({case.problem}, element {case.element_name_params()[0]}, "
          f"{len(mesh_levels(case, base))} level(s); checked {', '.join(checked[:4])}"
          f"{' ...' if len(checked) > 4 else ''})")
    return 0


def _cmd_info_case(args) -> int:
    """``polyfem info CASE.yaml``: the meshes of every level (built, as ``run`` would)."""
    case, base, _ = load_case(args.mesh)
    levels = mesh_levels(case, base)
    rows = []
    for label, load in levels:
        mesh = load()
        rows.append({"level": label, **mesh.info()})
    if args.json:
        print(json.dumps(rows, indent=2))
        return 0
    sweep = f"; sweep over {', '.join(case.sweep)}" if case.sweep else ""
    print(f"{args.mesh}: {case.problem}, element {case.element_name_params()[0]}, {len(levels)} level(s){sweep}")
    for r in rows:
        cells = r.get("cells", r["faces"])
        shape = f"cell types {r['cell_types']}" if "cell_types" in r else f"face degrees {r['face_degrees']}"
        print(f"  {r['level']:<24} {r['kind']:<8} {r['vertices']:>9} vertices {cells:>9} cells  {shape}  "
              f"mean edge {r['edge_length_mean']:.4g}")
    return 0


def _cmd_info(args) -> int:
    if Path(args.mesh).suffix.lower() in (".yaml", ".yml"):
        return _cmd_info_case(args)
    mesh = mesh_io.read_mesh(args.mesh)
    info = mesh.info()
    if args.json:
        print(json.dumps(info, indent=2))
        return 0
    print(f"{args.mesh}: {mesh}")
    for k, v in info.items():
        if isinstance(v, float):
            v = f"{v:.6g}"
        print(f"  {k:24s} {v}")
    return 0


def _cmd_edit(args) -> int:
    """``polyfem edit MESH``: the editor's page on 127.0.0.1 until Ctrl-C (its modules load
    here, not at every command's start)."""
    ed = import_module("polyfem.editor")
    mesh = mesh_io.read_mesh(args.mesh)
    out = args.output if args.output is not None else Path("polyfem-out") / f"edit-{Path(args.mesh).stem}"
    check_output_dir(out, key="-o")
    session = ed.EditSession(mesh, source=args.mesh, outdir=out)
    # the command line's options are the session's; they win over a selection file's
    options = {k: v for k, v in (("element", args.element), ("rotations", args.rotations)) if v}
    if args.weights:
        w = args.weights
        if w not in ("hard", "geodesic"):
            try:
                w = float(w)
            except ValueError:
                raise CaseError(f"--weights {args.weights!r}: expected hard, geodesic or a positive number") from None
            if not (np.isfinite(w) and w > 0):
                raise CaseError(f"--weights {args.weights}: a soft weight must be a positive number")
        options["weights"] = None if w == "hard" else w
    session.selection.update(options)
    start = None
    if args.selection is not None:
        start = {**ed.read_selection(args.selection, mesh.n_vertices, defaults=session.selection), **options}
    try:
        server = ed.make_server(session, port=args.port)
    except OSError as exc:  # a port in use, or one below 1024 without the right
        raise CaseError(f"--port {args.port}: cannot listen on 127.0.0.1:{args.port} ({exc.strerror or exc}); "
                        "choose another port, or 0 for a free one") from None
    if start is not None:
        session.status = {"state": "building", "stage": "starting", "elapsed": 0.0, "message": ""}
        threading.Thread(target=_apply_quietly, args=(session, start), daemon=True).start()
    address = ed.url(server)
    print(f"polyfem edit: {args.mesh} ({mesh.n_vertices} vertices) at {address} — saves into {out}; Ctrl-C stops",
          flush=True)
    if not args.no_browser:
        webbrowser.open(address)
    try:
        server.serve_forever()
    except KeyboardInterrupt:  # Ctrl-C is how the editor is closed
        print("polyfem edit: stopped", file=sys.stderr)
    finally:
        server.server_close()
    return 0


def _apply_quietly(session, selection) -> None:
    try:
        session.select(selection)
    except PolyfemError as exc:  # the page shows it; the terminal too
        print(f"polyfem: error: {exc}", file=sys.stderr)


def _cmd_list(args) -> int:
    """``polyfem list elements | families | problems``: the table made from the registry
    (the same Markdown as README.md and docs/)."""
    print(import_module("polyfem.report.catalog").markdown({"elements": "elements", "classes": "element-classes", "families": "families",
                            "problems": "problems"}[args.what]))
    return 0


MAX_MEMORY_HELP = ("refuse a case whose estimated memory per level exceeds SIZE (e.g. 8G, 500M; default: the "
                   "available memory; also POLYFEM_MAX_MEMORY)")


def _memory_limit(args) -> None:
    """``--max-memory``: the limit of :mod:`polyfem.cases.budget`, for this process and the
    sweep's workers (through the environment)."""
    if getattr(args, "max_memory", None):
        os.environ["POLYFEM_MAX_MEMORY"] = str(parse_memory(args.max_memory))


def build_parser() -> argparse.ArgumentParser:
    problems = "\n".join(f"  {n:<18} {t.summary}" for n, t in problem_types().items())
    p = argparse.ArgumentParser(prog="polyfem", description="Discrete Laplacians and FEM on polygonal and polyhedral meshes.",
                                epilog=f"problem types (a case's problem:):\n{problems}",
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--version", action="version", version=f"polyfem {__version__}")
    p.add_argument("--debug", action="store_true", help="show the full traceback of an error (anywhere on the line)")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress bar (anywhere on the line)")
    p.add_argument("-v", "--verbose", action="store_true", help="the solver and timings of every level; where warnings "
                                                                "come from")
    sub = p.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run", help="run YAML cases: table, results.json, VTU, PNG")
    r.add_argument("cases", nargs="+", metavar="CASE")
    r.add_argument("-o", "--output", type=Path, help="output folder (default: the case's output.dir; with several "
                                                     "cases, one subfolder each)")
    r.add_argument("--set", action="append", metavar="KEY=VALUE",
                   help="replace a case key (dotted, value read as YAML), e.g. --set material.nu=0.49; repeatable")
    r.add_argument("-j", "--jobs", type=int, metavar="N", help="run a sweep's combinations on N local processes")
    r.add_argument("--max-memory", metavar="SIZE", help=MAX_MEMORY_HELP)
    r.add_argument("--overwrite", action="store_true",
                   help="write into a folder that is not empty, replacing the files of the earlier run listed in its "
                        "results.json")
    r.add_argument("--executor", metavar="local|dask:HOST:PORT",
                   help="where a sweep's combinations run: here (local, with --jobs) or as tasks of a Dask scheduler")
    r.set_defaults(func=_each_case(_cmd_run))
    v = sub.add_parser("validate", help="check YAML cases without solving")
    v.add_argument("cases", nargs="+", metavar="CASE")
    v.add_argument("--set", action="append", metavar="KEY=VALUE", help="as for run")
    v.add_argument("--max-memory", metavar="SIZE", help=MAX_MEMORY_HELP)
    v.set_defaults(func=_each_case(_cmd_validate))
    i = sub.add_parser("info", help="counts, face degrees, boundary and quality of a mesh file, or the meshes of a case")
    i.add_argument("mesh", help="a mesh file, or a YAML case (its meshes, level by level)")
    i.add_argument("--json", action="store_true")
    i.add_argument("--max-memory", metavar="SIZE", help=MAX_MEMORY_HELP)
    i.set_defaults(func=_cmd_info)
    e = sub.add_parser("edit", help="edit a surface interactively in the browser: paint the region, anchors and "
                                     "handles, drag the handles (Laplacian editing, ARAP)")
    e.add_argument("mesh", help="a surface mesh file (OBJ, OFF, PLY, VTK, ...)")
    e.add_argument("--selection", type=Path, metavar="FILE", help="a selection JSON (as Save writes it): applied at start")
    e.add_argument("-o", "--output", type=Path, help="where Save writes (default polyfem-out/edit-MESH)")
    e.add_argument("--port", type=int, default=0, help="the port on 127.0.0.1 (default: a free one)")
    e.add_argument("--element", help="the operator: cotan (default), uniform, mean_value or an element name")
    e.add_argument("--weights", help="hard (default), a positive number (soft) or geodesic")
    e.add_argument("--rotations", choices=["none", "arap"])
    e.add_argument("--no-browser", action="store_true", help="do not open a browser; print the address only")
    e.set_defaults(func=_cmd_edit)
    ls = sub.add_parser("list", help="the element families, mesh families or problem types (with plug-ins), as a "
                                     "Markdown table")
    ls.add_argument("what", choices=["elements", "classes", "families", "problems"])
    ls.set_defaults(func=_cmd_list)
    return p


def main(argv=None) -> int:
    parser = build_parser()
    argv = list(sys.argv[1:] if argv is None else argv)
    # the global options, before or after the subcommand
    debug = "--debug" in argv
    quiet = any(a in ("-q", "--quiet") for a in argv)
    verbose = any(a in ("-v", "--verbose") for a in argv)
    if quiet and verbose:
        parser.error("-q and -v exclude each other")
    args = parser.parse_args([a for a in argv if a not in ("--debug", "-q", "--quiet", "-v", "--verbose")])
    args.debug, args.quiet, args.verbose = debug, quiet, verbose
    before = os.environ.get("POLYFEM_MAX_MEMORY")
    try:
        _memory_limit(args)
    except PolyfemError as exc:
        print(f"polyfem: error: {exc}", file=sys.stderr)
        return 2
    try:
        return _main(args)
    finally:  # main() called from Python (tests) leaves the environment as it was
        if before is None:
            os.environ.pop("POLYFEM_MAX_MEMORY", None)
        else:
            os.environ["POLYFEM_MAX_MEMORY"] = before


def _main(args) -> int:
    debug, verbose = args.debug, args.verbose
    if debug:
        try:
            return args.func(args)
        except PolyfemError as exc:
            # the one-line errors are raised "from None": show the whole chain here
            e = exc
            while e is not None:
                e.__suppress_context__ = False
                e = e.__cause__ or e.__context__
            raise
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("default")
            # one line per warning, as the errors (with -v: where it was raised)
            warnings.showwarning = (lambda msg, cat, fn, ln, *a, **k: print(
                f"polyfem: warning: {msg}" + (f" [{cat.__name__}, {fn}:{ln}]" if verbose else ""), file=sys.stderr))
            return args.func(args)
    except PolyfemError as exc:
        if distributed.world_rank() == 0:  # under mpirun an error is raised on every rank (see problems.distributed)
            print(f"polyfem: error: {shorten_lists(str(exc))}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # output piped into head & co.
        return 0
    except KeyboardInterrupt:
        print("polyfem: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
