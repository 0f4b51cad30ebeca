"""The interactive editor's frame rate on the bunny, in headless Chromium, in one run.

    python scripts/bench_editor.py [--shared ../shared] [--moves 60] [--aa]

For each configuration (linear editing with hard, soft and geodesic constraints; ARAP) it
builds the editor for the bunny's selection (anchors: the lowest 20 % of the vertices,
handles: the top 5 %) and prints:
- the build (factorization and, for linear editing, the translation field);
- handle moves per second served by the server alone (a Python client on loopback);
- updates per second in the page: a move sent, the positions received, normals recomputed,
  the frame drawn, the next animation frame awaited, one after the other;
- beside them the same move by ``LaplacianEditor.deform`` from Python, the peer a script
  would use: its moves per second.

Needs Debian's chromium and playwright (the test extra). Chromium renders with SwiftShader
(no GPU): the page's rate is a lower bound for a machine with a graphics card. ``--aa``
draws with multisampling.
"""

from __future__ import annotations

import argparse
import json
import shutil
import threading
import time
import urllib.request
import warnings
from pathlib import Path

import numpy as np

from polyfem.editor import EditSession, make_server, url
from polyfem.geometry import LaplacianEditor
from polyfem.mesh.io import read_mesh

ARGS = ["--no-sandbox", "--disable-gpu", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
        "--disable-background-networking", "--disable-component-update", "--disable-sync", "--no-first-run"]


def server_rate(srv, n: int, step: float) -> float:
    t = time.perf_counter()
    for i in range(1, n + 1):
        body = json.dumps({"d": [step * i, 0.0, 0.0], "final": False}).encode()
        with urllib.request.urlopen(urllib.request.Request(url(srv) + "move", data=body)) as r:
            r.read()
    return n / (time.perf_counter() - t)


def python_rate(mesh, sel, weights, rotations, n: int, step: float) -> float:
    ed = LaplacianEditor(mesh, sel["anchors"], sel["handles"], weights=weights, rotations=rotations)
    H = np.asarray(mesh.points)[sel["handles"]]
    n = n if rotations == "none" else max(2, n // 10)
    t = time.perf_counter()
    for i in range(1, n + 1):
        ed.deform(H + [step * i, 0.0, 0.0])
    return n / (time.perf_counter() - t)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--shared", type=Path, default=Path(__file__).resolve().parents[1].parent / "shared")
    ap.add_argument("--moves", type=int, default=60)
    ap.add_argument("--aa", action="store_true", help="multisampled drawing")
    args = ap.parse_args()
    from playwright.sync_api import sync_playwright

    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    if chromium is None:
        raise SystemExit("no chromium on PATH (Debian: apt-get install chromium)")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        mesh = read_mesh(args.shared / "data" / "models" / "stanford-bunny.obj")
    y = np.asarray(mesh.points)[:, 1]
    lo, hi = np.quantile(y, [0.2, 0.95])
    sel = {"anchors": np.flatnonzero(y <= lo).tolist(), "handles": np.flatnonzero(y >= hi).tolist()}
    step = 1e-4
    print(f"bunny: {mesh.n_vertices} vertices, {mesh.n_faces} triangles; {len(sel['anchors'])} anchors, "
          f"{len(sel['handles'])} handles; {args.moves} moves of {step:g} each")
    print(f"{'configuration':<22} {'build s':>8} {'server moves/s':>15} {'page updates/s':>15} "
          f"{'deform() moves/s':>17}")
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=chromium, args=ARGS)
        for name, weights, rotations in [("linear, hard", None, "none"), ("linear, soft 1", 1.0, "none"),
                                         ("linear, geodesic", "geodesic", "none"), ("ARAP, hard", None, "arap")]:
            session = EditSession(mesh, source="stanford-bunny.obj", outdir=Path("/tmp/polyfem-bench-editor"))
            t = time.perf_counter()
            session.select(sel | {"weights": weights, "rotations": rotations})
            build = time.perf_counter() - t
            srv = make_server(session)
            threading.Thread(target=srv.serve_forever, daemon=True).start()
            moves = args.moves if rotations == "none" else max(5, args.moves // 6)
            served = server_rate(srv, moves, step)
            page = browser.new_page(viewport={"width": 1000, "height": 800})
            page.goto(url(srv) + ("?aa=1" if args.aa else ""))
            page.evaluate("window.polyfem.ready")
            rate = page.evaluate(f"window.polyfem.benchmark({moves}, {step})")
            page.close()
            srv.shutdown()
            srv.server_close()
            peer = python_rate(mesh, sel, weights, rotations, moves, step)
            print(f"{name:<22} {build:>8.2f} {served:>15.1f} {rate:>15.1f} {peer:>17.1f}")
        browser.close()


if __name__ == "__main__":
    main()
