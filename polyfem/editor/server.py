"""The local web server of ``polyfem edit``: the page (``static/``) and a small JSON/binary
API over one :class:`~polyfem.editor.session.EditSession`.

It listens on the loopback interface only and answers only requests whose ``Host`` is that
address (a page of another site cannot reach it through DNS rebinding); request bodies are
capped; the only files it writes are the two of :meth:`EditSession.save`, in the output
folder.

API (all paths fixed; errors are ``400 {"error": message}``):

===============  ======  ===============================================================
path             method  answer
===============  ======  ===============================================================
``/``            GET     the page; ``/editor.js`` its script
``/info``        GET     JSON: counts, bounding sphere, camera, selection, status
``/triangles``   GET     uint32 (t, 3) triangles, little-endian
``/positions``   GET     float32 (n, 3) current positions
``/field``       GET     float32 (n,) the translation field of linear editing (404 for
                         ARAP): the page draws ``rest + field d`` itself while dragging
``/status``      GET     JSON: state (none, building, ready, error), stage, elapsed, message
``/select``      POST    JSON selection (see :mod:`polyfem.editor.session`): builds the
                         editor in the background; poll ``/status``
``/move``        POST    JSON ``{"d": [dx, dy, dz], "final": bool}``: float32 positions
``/save``        POST    JSON ``{"files": [...]}``: the edited OBJ and the selection
===============  ======  ===============================================================
"""

from __future__ import annotations

import json
import threading
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from importlib import resources

import numpy as np

from polyfem.errors import PolyfemError

MAX_BODY = 64 * 2**20  # a selection of every vertex of a 10⁶-vertex mesh fits
STATIC = {"/": ("index.html", "text/html; charset=utf-8"), "/index.html": ("index.html", "text/html; charset=utf-8"),
          "/editor.js": ("editor.js", "text/javascript; charset=utf-8")}


def _static(name: str) -> bytes:
    return resources.files("polyfem.editor").joinpath("static", name).read_bytes()


class _Handler(BaseHTTPRequestHandler):
    server_version = "polyfem-edit"
    protocol_version = "HTTP/1.1"  # keep-alive: a drag is a stream of small requests
    disable_nagle_algorithm = True  # headers and body leave at once, not after a delayed ACK
    session = None  # set per server class (see make_server)

    def log_message(self, fmt, *args):  # the page polls: no line per request
        pass

    def _host_ok(self) -> bool:
        host = self.headers.get("Host", "")
        port = self.server.server_address[1]
        return host in (f"127.0.0.1:{port}", f"localhost:{port}")

    def _send(self, code: int, body: bytes, ctype: str):
        self.send_response(code)
        self.send_header("Content-Type", ctype)
        self.send_header("Content-Length", str(len(body)))
        self.send_header("Cache-Control", "no-store")
        self.end_headers()
        self.wfile.write(body)

    def _json(self, obj, code: int = 200):
        self._send(code, json.dumps(obj).encode(), "application/json")

    def _binary(self, a: np.ndarray):
        self._send(200, np.ascontiguousarray(a).astype(a.dtype.newbyteorder("<"), copy=False).tobytes(),
                   "application/octet-stream")

    def do_GET(self):
        if not self._host_ok():
            return self._json({"error": "this server answers only http://127.0.0.1 and http://localhost"}, 403)
        path = self.path.split("?", 1)[0]
        s = self.session
        if path in STATIC:
            name, ctype = STATIC[path]
            return self._send(200, _static(name), ctype)
        if path == "/info":
            return self._json(s.info())
        if path == "/status":
            return self._json(s.status)
        if path == "/triangles":
            return self._binary(s.triangles())
        if path == "/field":
            f = s.field
            if f is None:
                return self._json({"error": "no translation field: apply a linear (rotations none) selection"}, 404)
            return self._binary(f.astype(np.float32))
        if path == "/favicon.ico":
            return self._send(204, b"", "image/x-icon")
        if path == "/positions":
            return self._binary(s.positions.astype(np.float32))
        return self._json({"error": f"no such path {path!r}"}, 404)

    def _body(self):
        n = int(self.headers.get("Content-Length") or 0)
        if n > MAX_BODY:
            raise PolyfemError(f"request body of {n} bytes is larger than {MAX_BODY}")
        raw = self.rfile.read(n) if n else b"{}"
        try:
            return json.loads(raw)
        except (json.JSONDecodeError, UnicodeDecodeError) as exc:
            raise PolyfemError(f"request body is not JSON ({exc})") from None

    def do_POST(self):
        if not self._host_ok():
            return self._json({"error": "this server answers only http://127.0.0.1 and http://localhost"}, 403)
        path = self.path.split("?", 1)[0]
        s = self.session
        try:
            body = self._body()
            if path == "/select":
                if s.status["state"] == "building":
                    raise PolyfemError("a selection is being applied; wait for it")
                s.status = {"state": "building", "stage": "starting", "elapsed": 0.0, "message": ""}

                def build():
                    try:
                        s.select(body)
                    except PolyfemError:
                        pass  # the status says it
                threading.Thread(target=build, daemon=True).start()
                return self._json({"state": "building"}, 202)
            if path == "/move":
                if not isinstance(body, dict) or "d" not in body:
                    raise PolyfemError('move: expected {"d": [dx, dy, dz], "final": true|false}')
                X = s.move(body["d"], final=bool(body.get("final", True)))
                return self._binary(X.astype(np.float32))
            if path == "/save":
                return self._json({"files": [str(p) for p in s.save()]})
        except PolyfemError as exc:
            return self._json({"error": str(exc)}, 400)
        except (TypeError, ValueError) as exc:
            return self._json({"error": f"{path}: bad request ({exc})"}, 400)
        return self._json({"error": f"no such path {path!r}"}, 404)


def make_server(session, port: int = 0) -> ThreadingHTTPServer:
    """A server for ``session`` on 127.0.0.1 (``port=0``: a free port); call
    ``serve_forever`` (or run it in a thread) and ``shutdown`` when done."""
    handler = type("Handler", (_Handler,), {"session": session})
    server = ThreadingHTTPServer(("127.0.0.1", port), handler)
    server.daemon_threads = True
    return server


def url(server) -> str:
    return f"http://127.0.0.1:{server.server_address[1]}/"
