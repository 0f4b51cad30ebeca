"""The editor's session and server without a browser: the page's moves give what the Python
editor gives, bad selections and requests are named errors."""

import json
import threading
import urllib.error
import urllib.request

import numpy as np
import pytest

from polyfem.editor import EditSession, make_server, read_selection, url
from polyfem.errors import ElementError, MeshError
from polyfem.geometry import LaplacianEditor
from polyfem.mesh.generate import generate
from polyfem.mesh.io import read_mesh


@pytest.fixture(scope="module")
def sphere():
    return generate("sphere_triangles", level=3)


def _selection(mesh):
    z = np.asarray(mesh.points)[:, 2]
    return {"anchors": np.flatnonzero(z < -0.6).tolist(), "handles": np.flatnonzero(z > 0.8).tolist()}


@pytest.mark.parametrize("weights", [None, 2.0, "geodesic"])
def test_a_move_is_the_python_editors_deform(sphere, weights):
    s = EditSession(sphere)
    sel = _selection(sphere) | {"weights": weights}
    s.select(sel)
    assert s.status["state"] == "ready"
    d = np.array([0.1, -0.05, 0.2])
    X = s.move(d, final=False)  # linear editing: every frame is exact
    ed = LaplacianEditor(sphere, sel["anchors"], sel["handles"], weights=weights)
    ref = ed.deform(np.asarray(sphere.points)[sel["handles"]] + d)
    np.testing.assert_allclose(X, ref, atol=1e-10)
    drift = np.abs(X[sel["anchors"]] - np.asarray(sphere.points)[sel["anchors"]]).max()
    assert drift == 0 if weights is None else drift < 0.1 * np.linalg.norm(d)  # soft: the anchors give a little


def test_arap_final_move_is_deform_and_drag_frames_approach_it(sphere):
    s = EditSession(sphere)
    sel = _selection(sphere) | {"rotations": "arap"}
    s.select(sel)
    d = np.array([0.0, 0.3, 0.0])
    for k in range(1, 6):  # a drag: frames warm-started from the previous one
        s.move(d * k / 5, final=False)
    drag = s.positions.copy()
    X = s.move(d, final=True)
    ref = LaplacianEditor(sphere, sel["anchors"], sel["handles"], rotations="arap").deform(
        np.asarray(sphere.points)[sel["handles"]] + d)
    np.testing.assert_allclose(X, ref, atol=1e-12)
    assert np.abs(drag - ref).max() < 0.1 * np.linalg.norm(d)


def test_save_writes_the_edited_mesh_and_a_selection_that_reads_back(sphere, tmp_path):
    s = EditSession(sphere, source="ball.obj", outdir=tmp_path / "out")
    s.select(_selection(sphere))
    X = s.move([0.0, 0.0, 0.25])
    mesh_path, sel_path = s.save()
    assert mesh_path.name == "ball_edited.obj" and sel_path.name == "ball_selection.json"
    np.testing.assert_allclose(read_mesh(mesh_path).points, X, atol=1e-9)
    again = read_selection(sel_path, sphere.n_vertices)
    assert again["move"] == [0.0, 0.0, 0.25] and again["handles"] == _selection(sphere)["handles"]
    t = EditSession(sphere)
    t.select(again)  # a saved selection restores the edit
    np.testing.assert_allclose(t.positions, X, atol=1e-12)


def test_triangles_fan_polygons(sphere):
    quads = generate("sphere_quads", level=2)
    T = EditSession(quads).triangles()
    assert T.shape == (2 * quads.n_faces, 3) and T.dtype == np.uint32
    area = np.linalg.norm(np.cross(*(np.asarray(quads.points)[T[:, 1:]] - np.asarray(quads.points)[T[:, :1]]).transpose(1, 0, 2)),
                          axis=1).sum() / 2
    assert area == pytest.approx(quads.face_areas.sum(), rel=1e-2)  # non-planar quads: fans differ slightly


@pytest.mark.parametrize("text, message", [
    ('{"anchors": [1], "handles": [2], "colour": 3}', "unknown key 'colour'"),
    ('{"anchors": [1], "handles": [99999]}', "handles has vertex 99999"),
    ('{"anchors": "all", "handles": [2]}', "anchors must be a list"),
    ('{"handles": [2], "rotations": "twist"}', "rotations must be"),
    ('{"handles": [2], "weights": "strong"}', "weights must be"),
    ('{"handles": [2], "move": [0, 1]}', "move must be three"),
    ('{"handles": [2],\n "anchors": [1,]}', "line 2: not JSON"),
])
def test_bad_selection_files_are_named(sphere, tmp_path, text, message):
    f = tmp_path / "sel.json"
    f.write_text(text)
    with pytest.raises(ElementError, match=message) as e:
        read_selection(f, sphere.n_vertices)
    assert str(f) in str(e.value)


def test_a_selection_without_handles_and_a_volume_mesh_are_refused(sphere):
    s = EditSession(sphere)
    with pytest.raises(ElementError, match="at least one handle"):
        s.select({"anchors": [0, 1]})
    assert s.status["state"] == "error"
    with pytest.raises(ElementError, match="apply a selection"):
        s.move([0, 0, 1])
    with pytest.raises(MeshError, match="surface meshes"):
        EditSession(generate("tets", level=1))


@pytest.fixture
def server(sphere, tmp_path):
    s = EditSession(sphere, source="ball.obj", outdir=tmp_path)
    srv = make_server(s)
    threading.Thread(target=srv.serve_forever, daemon=True).start()
    yield srv, s
    srv.shutdown()
    srv.server_close()


def _call(srv, path, body=None, host=None):
    req = urllib.request.Request(url(srv).rstrip("/") + path, data=None if body is None else body.encode(),
                                 headers={"Host": host} if host else {})
    try:
        with urllib.request.urlopen(req, timeout=30) as r:
            return r.status, r.read()
    except urllib.error.HTTPError as e:
        return e.code, e.read()


def test_server_api(server, sphere):
    srv, s = server
    code, page = _call(srv, "/")
    assert code == 200 and b"editor.js" in page
    assert _call(srv, "/editor.js")[0] == 200
    code, tris = _call(srv, "/triangles")
    assert np.frombuffer(tris, "<u4").reshape(-1, 3).shape == (sphere.n_faces, 3)
    code, msg = _call(srv, "/move", json.dumps({"d": [0, 0, 1]}))
    assert code == 400 and b"apply a selection" in msg
    assert _call(srv, "/select", json.dumps(_selection(sphere)))[0] == 202
    for _ in range(300):
        if json.loads(_call(srv, "/status")[1])["state"] != "building":
            break
        threading.Event().wait(0.05)
    assert json.loads(_call(srv, "/status")[1])["state"] == "ready"
    code, X = _call(srv, "/move", json.dumps({"d": [0, 0, 0.2], "final": True}))
    np.testing.assert_allclose(np.frombuffer(X, "<f4").reshape(-1, 3), s.positions, atol=1e-6)
    code, files = _call(srv, "/save", "{}")
    assert code == 200 and len(json.loads(files)["files"]) == 2


@pytest.mark.parametrize("path, body, host, code, message", [
    ("/status", None, "evil.example:80", 403, b"answers only"),
    ("/../../etc/passwd", None, None, 404, b"no such path"),
    ("/move", "{not json", None, 400, b"not JSON"),
    ("/move", '{"d": [0, "x", 1]}', None, 400, b"bad request"),
    ("/select", '{"handles": [-1]}', None, 202, b""),  # refused in the background: /status says it
])
def test_server_refuses_bad_requests(server, path, body, host, code, message):
    srv, s = server
    got, text = _call(srv, path, body, host)
    assert got == code and message in text
    if path == "/select":
        for _ in range(100):
            if s.status["state"] != "building":
                break
            threading.Event().wait(0.02)
        assert s.status["state"] == "error" and "handles has vertex -1" in s.status["message"]


def test_polygon_meshes_default_to_vr_and_every_listed_operator_builds(tmp_path):
    quads = generate("sphere_quads", level=2)
    s = EditSession(quads)
    assert s.selection["element"] == "vr" and "cotan" not in s.elements and "diamond" not in s.elements
    sel = _selection(quads)
    s.select(sel)  # a selection that names no element keeps the session's vr
    assert s.status["state"] == "ready" and s.selection["element"] == "vr"
    f = tmp_path / "sel.json"
    f.write_text(json.dumps(sel))
    assert read_selection(f, quads.n_vertices, defaults=s.selection)["element"] == "vr"
    for element in s.elements:
        s.select(sel | {"element": element})
        assert s.status["state"] == "ready", element
        X = s.move([0.0, 0.0, 0.1])
        np.testing.assert_allclose(X[sel["handles"]] - np.asarray(quads.points)[sel["handles"]], [[0, 0, 0.1]] * len(
            sel["handles"]), atol=1e-12)
