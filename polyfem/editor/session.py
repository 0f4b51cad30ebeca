"""The state of one interactive editing session: a surface, the selection (region of
interest, anchors, handles), the editor built for it, and the current handle translation.

The browser page (:mod:`polyfem.editor.server`) only sends selections and translations; all
geometry stays here, so that a drag in the page gives exactly what
:class:`polyfem.geometry.editing.LaplacianEditor` gives from Python for the same move.

Selection file (JSON, what ``Save`` writes and ``polyfem edit --selection`` reads)::

    {"anchors": [...], "handles": [...], "roi": [...] | null,
     "element": "cotan", "weights": null | number | "geodesic", "rotations": "none" | "arap",
     "move": [dx, dy, dz]}
"""

from __future__ import annotations

import json
import threading
import time
from pathlib import Path

import numpy as np

from polyfem.errors import ElementError, MeshError, PolyfemError
from polyfem.geometry.camera import principal_camera
from polyfem.geometry.editing import LaplacianEditor
from polyfem.geometry.laplacians import OPERATOR_NAMES
from polyfem.mesh import Mesh
from polyfem.mesh.io import write_mesh

SELECTION_KEYS = ("anchors", "handles", "roi", "element", "weights", "rotations", "move")
DRAG_ITERATIONS = 1  # ARAP local–global steps per frame while dragging (warm-started from the last frame)


def _weights(value):
    """The JSON value of ``weights`` as LaplacianEditor takes it."""
    if value is None or value == "hard":
        return None
    if value == "geodesic":
        return "geodesic"
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ElementError(f"selection: weights must be null (hard), a positive number or 'geodesic', got {value!r}")
    return float(value)


def _indices(value, key: str, n: int) -> np.ndarray:
    if not isinstance(value, list) or not all(isinstance(i, int) and not isinstance(i, bool) for i in value):
        raise ElementError(f"selection: {key} must be a list of vertex indices")
    v = np.asarray(value, dtype=np.int64)
    if len(v) and (v.min() < 0 or v.max() >= n):
        bad = int(v[(v < 0) | (v >= n)][0])
        raise ElementError(f"selection: {key} has vertex {bad}, outside [0, {n - 1}]")
    return v


def read_selection(path, n_vertices: int, defaults: dict | None = None) -> dict:
    """The selection in a JSON file, checked against a mesh of ``n_vertices`` vertices;
    ``element``, ``weights`` and ``rotations`` missing from the file are taken from
    ``defaults`` (a session's selection) when given.

    Raises
    ------
    ElementError naming the file and the key at fault.
    """
    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError) as exc:
        raise ElementError(f"{path}: cannot read the selection ({exc.__class__.__name__}: {exc})") from None
    except json.JSONDecodeError as exc:
        raise ElementError(f"{path}: line {exc.lineno}: not JSON ({exc.msg})") from None
    if isinstance(data, dict) and defaults:
        data = {**{k: defaults[k] for k in ("element", "weights", "rotations") if k in defaults}, **data}
    try:
        return check_selection(data, n_vertices)
    except ElementError as exc:
        raise ElementError(f"{path}: {exc}") from None


def check_selection(data, n_vertices: int) -> dict:
    """A selection mapping with its vertex lists and options checked (see the module)."""
    if not isinstance(data, dict):
        raise ElementError("selection: expected a JSON object with anchors, handles, roi, element, weights, rotations")
    unknown = sorted(set(data) - set(SELECTION_KEYS))
    if unknown:
        raise ElementError(f"selection: unknown key {unknown[0]!r}; the keys are {', '.join(SELECTION_KEYS)}")
    out = {"anchors": _indices(data.get("anchors", []), "anchors", n_vertices).tolist(),
           "handles": _indices(data.get("handles", []), "handles", n_vertices).tolist(),
           "roi": None if data.get("roi") is None else _indices(data["roi"], "roi", n_vertices).tolist(),
           "element": data.get("element", "cotan"), "weights": data.get("weights"),
           "rotations": data.get("rotations", "none"), "move": data.get("move", [0.0, 0.0, 0.0])}
    if not isinstance(out["element"], str):
        raise ElementError(f"selection: element must be a name, got {out['element']!r}")
    _weights(out["weights"])
    if out["rotations"] not in ("none", "arap"):
        raise ElementError(f"selection: rotations must be 'none' or 'arap', got {out['rotations']!r}")
    move = out["move"]
    if not (isinstance(move, list) and len(move) == 3 and all(isinstance(x, (int, float)) and not isinstance(x, bool)
                                                              and np.isfinite(x) for x in move)):
        raise ElementError(f"selection: move must be three finite numbers, got {move!r}")
    return out


class EditSession:
    """One surface being edited.

    Parameters
    ----------
    mesh : a surface Mesh
    source : the file it was read from (names the saved files)
    outdir : the folder :meth:`save` writes into

    Attributes
    ----------
    positions : (n, 3) the current positions (the rest positions until a move)
    status : {"state": "none" | "building" | "ready" | "error", "stage", "elapsed", "message"}
    """

    def __init__(self, mesh, source="mesh", outdir: Path | str = "."):
        if mesh.kind != "surface":
            raise MeshError(f"polyfem edit: {source} is a {mesh.kind} mesh; the editor takes surface meshes")
        self.mesh = mesh
        self.source = Path(str(source))
        self.outdir = Path(outdir)
        self.rest = np.array(mesh.points, dtype=float)
        self.positions = self.rest.copy()
        triangles = bool((mesh.faces.lengths == 3).all())
        # the operators LaplacianEditor takes on this mesh (a diagonal lumped mass: not
        # diamond; cotan on triangles only)
        self.elements = (["cotan"] if triangles else []) + [*OPERATOR_NAMES, "vr", "harmonic", "aw11", "degoes20",
                                                             "idt", "tufted", "belkin", "graph"]
        self.selection = check_selection({"element": "cotan" if triangles else "vr"}, mesh.n_vertices)
        self.editor = None
        self._field = None
        self._lock = threading.Lock()
        self.status = {"state": "none", "stage": "", "elapsed": 0.0, "message": "no selection"}
        self.view, self.up = principal_camera(self.rest)

    # -- the page's data -------------------------------------------------------------------
    def triangles(self) -> np.ndarray:
        """(t, 3) uint32 triangles of the faces (polygons fanned from their first corner), for
        drawing and picking only."""
        f = self.mesh.faces
        starts = f.offsets[:-1]
        first = f.values[starts]
        k = f.lengths - 2
        face = np.repeat(np.arange(len(f)), k)
        local = np.arange(k.sum()) - np.repeat(np.cumsum(k) - k, k)
        base = starts[face]
        return np.stack([first[face], f.values[base + local + 1], f.values[base + local + 2]], 1).astype(np.uint32)

    def info(self) -> dict:
        lo, hi = self.rest.min(0), self.rest.max(0)
        return {"source": self.source.name, "vertices": int(self.mesh.n_vertices), "faces": int(self.mesh.n_faces),
                "center": ((lo + hi) / 2).tolist(), "radius": float(np.linalg.norm(hi - lo) / 2),
                "view": self.view.tolist(), "up": self.up.tolist(), "selection": self.selection,
                "elements": self.elements,
                "status": dict(self.status)}

    @property
    def field(self):
        """(n,) the displacement per unit handle translation of the applied linear edit, or
        None (no selection, or ARAP)."""
        return self._field

    # -- selection and moves -----------------------------------------------------------------
    def select(self, data: dict) -> None:
        """Build the editor of a selection (the factorization; for linear editing also the
        translation field): the page polls :attr:`status` meanwhile."""
        t0 = time.perf_counter()
        with self._lock:
            try:
                # options the selection leaves out keep the session's (vr on polygon meshes)
                given = data if isinstance(data, dict) else {}
                keep = {k: self.selection[k] for k in ("element", "weights", "rotations") if k not in given}
                sel = check_selection({**keep, **given} if isinstance(data, dict) else data, self.mesh.n_vertices)
                self.status = {"state": "building", "stage": f"factorizing ({sel['element']})", "elapsed": 0.0,
                               "message": ""}
                editor = LaplacianEditor(self.mesh, sel["anchors"], sel["handles"], element=sel["element"],
                                         weights=_weights(sel["weights"]), rotations=sel["rotations"], roi=sel["roi"])
                if not len(editor.handles):
                    raise ElementError("selection: pick at least one handle vertex to drag")
                self.status["stage"] = "translation field"
                field = editor.translation_field() if sel["rotations"] == "none" else None
            except PolyfemError as exc:
                self.status = {"state": "error", "stage": "", "elapsed": time.perf_counter() - t0, "message": str(exc)}
                raise
            self.editor, self._field, self.selection = editor, field, sel
            self.positions = self.rest.copy()
            self.status = {"state": "ready", "stage": "", "elapsed": time.perf_counter() - t0,
                           "message": f"{len(editor.anchors)} anchors, {len(editor.handles)} handles"}
        if any(sel["move"]):
            self.move(sel["move"], final=True)

    def move(self, d, final: bool = True) -> np.ndarray:
        """Translate the handles by ``d`` (3,) from their rest positions; the new positions.

        Linear editing: ``rest + field d`` (exact, O(n)). ARAP: while dragging
        (``final=False``) a few local–global steps from the previous frame; ``final=True``
        the editor's full iteration, the same as ``LaplacianEditor.deform``."""
        d = np.asarray(d, dtype=float).reshape(-1)
        if d.shape != (3,) or not np.isfinite(d).all():
            raise ElementError(f"move: expected three finite numbers, got {d.tolist()}")
        with self._lock:
            if self.editor is None:
                raise ElementError("move: apply a selection with at least one handle first")
            if self._field is not None:
                self.positions = self.rest + self._field[:, None] * d
            else:
                H = self.rest[self.editor.handles] + d
                if final:
                    self.positions = self.editor.deform(H)
                else:
                    self.positions = self.editor.deform(H, start=self.positions, iterations=DRAG_ITERATIONS)
            self.selection["move"] = d.tolist()
            return self.positions

    def save(self) -> list[Path]:
        """Write the edited mesh (OBJ) and the selection (JSON) into the output folder."""
        self.outdir.mkdir(parents=True, exist_ok=True)
        stem = self.source.stem or "mesh"
        mesh_path = self.outdir / f"{stem}_edited.obj"
        sel_path = self.outdir / f"{stem}_selection.json"
        with self._lock:
            write_mesh(mesh_path, Mesh(self.positions.copy(), self.mesh.faces))
            sel_path.write_text(json.dumps(self.selection, indent=1))
        return [mesh_path, sel_path]
