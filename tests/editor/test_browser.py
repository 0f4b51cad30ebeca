"""``polyfem edit`` in a real browser: headless Chromium loads the page, a scripted mouse drag
moves the bunny's handles, and the saved mesh and the screenshot agree with
:class:`~polyfem.geometry.editing.LaplacianEditor` for the same move.

Needs Debian's chromium (``.ci/run`` installs it) and the test extra's playwright."""

import shutil
import threading
from pathlib import Path

import numpy as np
import pytest

from polyfem.editor import EditSession, make_server, url
from polyfem.geometry import LaplacianEditor
from polyfem.mesh.io import read_mesh

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
# as root and without a network: no sandbox, no background connections, software WebGL
ARGS = ["--no-sandbox", "--disable-gpu", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
        "--disable-background-networking", "--disable-component-update", "--disable-sync", "--no-first-run"]

pytestmark = pytest.mark.skipif(CHROMIUM is None, reason="no chromium on PATH (Debian package chromium)")


@pytest.fixture(scope="module")
def page():
    sync_api = pytest.importorskip("playwright.sync_api")
    with sync_api.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        yield browser
        browser.close()


def _red_centroid(png: bytes) -> np.ndarray:
    """The mean pixel of the handles' red in a screenshot."""
    import matplotlib.image as mpimg
    import io
    img = mpimg.imread(io.BytesIO(png), format="png")[..., :3]
    red = (img[..., 0] > 0.6) & (img[..., 1] < 0.25) & (img[..., 2] < 0.25)
    assert red.sum() > 50, "no handle pixels in the screenshot"
    y, x = np.nonzero(red)
    return np.array([x.mean(), y.mean()])


def _drag(page, mesh, axis, tmp_path):
    """Anchors: the lowest 20 % of the vertices along ``axis`` (an index, or "camera": up and
    towards the default camera), handles: the top 5 %; a scripted mouse drag; the saved mesh
    and the screenshot against LaplacianEditor."""
    X = np.asarray(mesh.points)
    if axis == "camera":
        probe = EditSession(mesh)
        y = X @ (probe.up + probe.view)
    else:
        y = X[:, axis]
    lo, hi = np.quantile(y, [0.2, 0.95])
    sel = {"anchors": np.flatnonzero(y <= lo).tolist(), "handles": np.flatnonzero(y >= hi).tolist()}
    session = EditSession(mesh, source="model.obj", outdir=tmp_path)
    session.select(sel)  # as `polyfem edit --selection` does before the page asks
    srv = make_server(session)
    threading.Thread(target=srv.serve_forever, daemon=True).start()
    try:
        pg = page.new_page(viewport={"width": 1000, "height": 800})
        errors = []
        pg.on("pageerror", lambda e: errors.append(str(e)))
        pg.goto(url(srv))
        pg.evaluate("window.polyfem.ready")
        assert pg.evaluate("window.polyfem.state.ready") and pg.evaluate("window.polyfem.state.mode") == "drag"
        before = pg.screenshot()
        start = pg.evaluate("window.polyfem.project(window.polyfem.handleCentroid())")
        pg.mouse.move(*start)
        pg.mouse.down()
        for k in range(1, 16):
            pg.mouse.move(start[0] + 6 * k, start[1] - 2 * k)
        pg.mouse.up()
        pg.wait_for_function("window.polyfem.state.lastFinal && !window.polyfem.state.inflight")
        d = np.array(pg.evaluate("window.polyfem.state.lastMove"))
        after = pg.screenshot()
        pg.click("#save")
        pg.wait_for_function("window.polyfem.state.saved")
        assert not errors
        # the move the page sent: right and up in the picture (the camera's right and up)
        right = np.array(pg.evaluate("(() => { const b = window.polyfem.cameraBasis(); return b.right; })()"))
        up = np.array(pg.evaluate("(() => { const b = window.polyfem.cameraBasis(); return b.up; })()"))
        assert d @ right > 0 and d @ up > 0 and np.linalg.norm(d) > 0.05 * np.ptp(X, axis=0).max()
        ref = LaplacianEditor(mesh, sel["anchors"], sel["handles"]).deform(X[sel["handles"]] + d)
        saved = read_mesh(Path(pg.evaluate("window.polyfem.state.saved[0]")))
        np.testing.assert_allclose(saved.points, ref, atol=1e-9)
        # the picture shows that deformation: the handles' red moved on the screen as the
        # Python result's handle centroid projects
        expected = np.array(pg.evaluate(f"window.polyfem.project({ref[sel['handles']].mean(0).tolist()})"))
        shift = _red_centroid(after) - _red_centroid(before)
        np.testing.assert_allclose(shift, expected - np.array(start), atol=4.0)
        assert np.linalg.norm(shift) > 40  # pixels: the handles moved visibly
        pg.close()
    finally:
        srv.shutdown()
        srv.server_close()


def test_dragging_the_bunny_in_the_browser_is_the_python_edit(page, models, tmp_path):
    _drag(page, read_mesh(models / "stanford-bunny.obj"), 1, tmp_path)


def test_dragging_a_sphere_in_the_browser_is_the_python_edit(page, tmp_path):
    from polyfem.mesh.generate import generate
    _drag(page, generate("sphere_triangles", level=4), "camera", tmp_path)


def test_painting_and_apply_in_the_browser(page, tmp_path):
    from polyfem.mesh.generate import generate
    mesh = generate("sphere_triangles", level=3)
    session = EditSession(mesh, outdir=tmp_path)
    srv = make_server(session)
    threading.Thread(target=srv.serve_forever, daemon=True).start()
    try:
        pg = page.new_page(viewport={"width": 800, "height": 700})
        pg.goto(url(srv))
        pg.evaluate("window.polyfem.ready")
        assert pg.evaluate("window.polyfem.state.mode") == "handle"
        c = pg.evaluate("window.polyfem.project(window.polyfem.state.info.center)")
        pg.mouse.click(*c)  # paint handles at the front of the sphere
        pg.click("[data-mode=anchor]")
        pg.mouse.click(c[0] + 150, c[1])
        assert pg.evaluate("window.polyfem.state.labels.filter(v => v & 4).length") > 0
        pg.click("#apply")
        pg.wait_for_function("window.polyfem.state.ready", timeout=30000)
        assert session.status["state"] == "ready"
        assert len(session.editor.handles) == pg.evaluate("window.polyfem.state.labels.filter(v => v & 4).length")
        # without anchors painted the page refuses nothing; with them the server keeps them fixed
        assert len(session.editor.anchors) > 0
        pg.close()
    finally:
        srv.shutdown()
        srv.server_close()
