"""Off-screen pictures of a solution with pyvista (VTK)."""

from __future__ import annotations

import os

import numpy as np

from polyfem.geometry.camera import principal_camera
from polyfem.mesh.io import to_meshio
from polyfem.lazy import import_held, interrupts_held


def colour_range(v: np.ndarray) -> list[float] | None:
    """The colour range rounded outward to three significant digits of its larger end, so
    that a range symmetric up to round-off labels its middle 0, not 1.67e-16."""
    v = v[np.isfinite(v)]
    if not len(v):
        return None
    lo, hi = float(v.min()), float(v.max())
    scale = max(abs(lo), abs(hi))
    if scale == 0 or hi - lo <= 1e-12 * scale:
        return None
    q = 10.0 ** (np.floor(np.log10(scale)) - 2)
    return [np.floor(lo / q) * q, np.ceil(hi / q) * q]


SIGNED_FIELDS = ("mean_curvature", "gaussian_curvature", "k1_curvature", "k2_curvature")  # drawn symmetric about 0, diverging map


def robust_range(v: np.ndarray, signed: bool = False, percent: float = 1.0) -> tuple[list[float] | None, str]:
    """The colour range of a field and a note for the colour bar.

    Where a few values stretch the range (the full range more than twice that of the
    ``percent``–(100 − ``percent``) percentiles: the spikes of a scanned model's curvature)
    the range is that of the percentiles and the note says so with the full extent; a
    ``signed`` field that takes both signs gets a range symmetric about 0. Rounded as
    :func:`colour_range`."""
    v = np.asarray(v, dtype=float)
    v = v[np.isfinite(v)]
    if not len(v):
        return None, ""
    lo, hi = np.percentile(v, [percent, 100 - percent])
    vmin, vmax = float(v.min()), float(v.max())
    note = ""
    if vmax - vmin > 2 * (hi - lo):
        note = f"{percent:g}–{100 - percent:g} % of values; all: {vmin:.3g} to {vmax:.3g}"
    else:
        lo, hi = vmin, vmax
    if signed and lo < 0 < hi:
        m = max(-lo, hi)
        lo, hi = -m, m
    clim = colour_range(np.array([lo, hi]))
    return clim, note


def _pyvista():
    if not os.environ.get("DISPLAY"):
        # no X server: render through EGL directly (VTK's X window would warn, then fall back)
        os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")
    pv = import_held("pyvista")  # a Ctrl-C during VTK's import would leave it half-built

    pv.OFF_SCREEN = True
    return pv


def _bar(title: str) -> dict:
    """A vertical colour bar in its own strip on the right, three significant digits (a
    field constant to round-off would otherwise show labels like 1.50e-15); a title of
    several words on several lines, so that it fits the strip."""
    return {"title": title.replace("_", " ").replace(" ", "\n"), "color": "black", "vertical": True,
            "position_x": 0.86, "position_y": 0.15, "height": 0.65, "width": 0.05, "fmt": "%.3g"}


def _frame(p, mesh, title: str | None, bar: bool = True, view=None, up=None):
    n = mesh.face_vector_areas.sum(axis=0) if mesh.kind == "surface" else None
    if view is not None:
        p.view_vector(view, viewup=up)
    elif mesh.kind == "planar":
        p.view_xy()
    elif n is not None and np.linalg.norm(n) > 0.3 * mesh.face_areas.sum():
        # an open patch (a cap, a disk cut out for parameterization): seen from the side its
        # faces turn to on average, not edge-on
        up = np.cross(n, [1.0, 0, 0] if abs(n[0]) < 0.9 * np.linalg.norm(n) else [0, 1.0, 0])
        p.view_vector(n, viewup=up)
    elif mesh.kind == "surface":
        # a closed surface from its broad side, upright (Spot, the bunny: y up in their files)
        v, u = principal_camera(mesh.points)
        p.view_vector(v, viewup=u if up is None else up)
    else:
        p.view_isometric()
        if up is not None:
            p.set_viewup(up)
    # leave the strip of the colour bar free
    p.camera.zoom((0.72 if mesh.kind != "planar" else 0.85) if bar else 1.0)
    if title:
        p.add_text(title, font_size=10, color="black")


def shown_modes(level, most: int = 6) -> list[int]:
    """The eigenmodes a picture shows: up to ``most``, from the first one with a non-zero
    eigenvalue (a closed surface's constant mode 0 is left out; a Dirichlet problem's
    mode 0 is shown)."""
    n = level.modes.shape[1]
    lam = np.abs(np.asarray(level.eigenvalues, dtype=float)) if level.eigenvalues is not None else None
    first = 0
    if lam is not None and len(lam) > 1 and lam[0] <= 1e-8 * lam.max():
        first = 1
    elif lam is None:
        first = min(1, n - 1)
    return list(range(first, min(n, first + most)))


def solution_png(level, path, title: str | None = None, window=(1000, 800), view=None, up=None):
    """A picture of a level's solution: planar meshes from above, surfaces in perspective,
    volumes clipped to show the inside; elasticity warped by the displacement. Eigenmodes
    side by side (up to six); editing and smoothing as a before/after pair. ``view``: the
    direction towards the camera (default isometric; an open patch from its mean normal),
    ``up``: the picture's up direction. A Ctrl-C while it renders is raised when the
    picture is done: pyvista imports VTK's modules on demand, and one whose import is
    interrupted crashes the process (:func:`polyfem.lazy.interrupts_held`)."""
    with interrupts_held():
        _solution_png(level, path, title, window, view, up)


def _solution_png(level, path, title, window, view, up):
    pv = _pyvista()
    mesh = level.mesh
    fields = level.point_fields()
    cells = {"von_mises": level.cell_data["von_mises"]} if "von_mises" in level.cell_data else None
    grid = pv.from_meshio(to_meshio(mesh, point_data=fields, cell_data=cells))
    show_edges = mesh.n_cells <= (30000 if mesh.kind == "volume" else 6000)
    edges = {"show_edges": show_edges, "edge_color": "#333333", "line_width": 0.4}
    if level.modes is not None:
        return _modes_png(pv, level, grid, path, title, edges, view, up)
    vector = "displacement" in fields
    scalars = ("von_mises" if cells else "displacement_magnitude") if vector else "solution"
    if level.field is not None and not vector:  # geometry problems: their named field
        scalars = "u_coordinate" if level.field == "uv" else level.field
    before = None
    if vector:
        disp = np.asarray(grid.point_data["displacement"])
        size = np.linalg.norm(np.ptp(mesh.points, axis=0))
        peak = np.abs(disp).max()
        factor = 0.15 * size / peak if peak > 0 else 1.0
        if level.field == "displacement":  # editing, smoothing: the result itself, unmagnified, beside the input
            factor, before = 1.0, grid.copy()
        grid = grid.warp_by_vector("displacement", factor=factor)
        # say what the picture shows: the deformation is magnified
        what = "after" if before is not None else f"deformed x{factor:.3g}"
        head = f"{title}: " if title else ""
        title = f"{head}{what}, colour: {scalars.replace('_', ' ')}"
    grid = _inside(grid, mesh)
    if before is not None or level.field == "uv":
        p = pv.Plotter(off_screen=True, window_size=(int(1.6 * window[0]), window[1]), shape=(1, 2))
        p.set_background("white")
        p.subplot(0, 0)
        if before is not None:
            p.add_mesh(before, color="#d9d9d9", **edges)
            _frame(p, mesh, f"{head}before", view=view, up=up)
            p.subplot(0, 1)
    else:
        p = pv.Plotter(off_screen=True, window_size=window)
        p.set_background("white")
    bar = _bar(scalars)
    if level.field == "uv":
        # a parameterization: a checkerboard of the parameter domain (8 × 8 squares of the
        # unit circle's box), sampled per face at the centroid of its corners' uv
        f = mesh.faces
        uv = np.asarray(level.u)
        c = np.stack([np.bincount(f.row_of, uv[f.values, d], minlength=len(f)) for d in range(2)], 1) / f.lengths[:, None]
        grid.cell_data["checkerboard"] = ((np.floor(4 * c[:, 0]) + np.floor(4 * c[:, 1])) % 2)[_cell_order(grid)]
        scalars = "checkerboard"
        board = {"scalars": scalars, "cmap": ["#f0f0f0", "#3b4cc0"], "show_scalar_bar": False}
        p.add_mesh(grid, **board, **edges)
        # beside it the map itself: the mesh laid out in the (u, v) plane, coloured by the
        # area distortion log10((|f_uv| / Σ|f_uv|) / (|f| / Σ|f|)) of every face
        p.subplot(0, 1)
        flat = grid.copy()
        flat.points = np.c_[uv, np.zeros(len(uv))]
        nxt = uv[f.values[f.next_index]]
        a_uv = np.abs(np.bincount(f.row_of, uv[f.values, 0] * nxt[:, 1] - uv[f.values, 1] * nxt[:, 0], minlength=len(f)))
        a_3d = mesh.face_areas
        ratio = np.log10(np.maximum(a_uv / a_uv.sum(), 1e-300) / (a_3d / a_3d.sum()))
        flat.cell_data["distortion"] = ratio[_cell_order(grid)]
        top = max(float(np.quantile(np.abs(ratio), 0.98)), 1e-3)  # the colour range of 98 % of the faces
        # faces torn across a cut (a closed surface's log map: the faces around the cut locus
        # span the disk) are left out of the plane: edges 20 times longer than on the surface,
        # relative to the median stretch
        e_uv = np.linalg.norm(nxt - uv[f.values], axis=1)
        e_3d = np.linalg.norm(mesh.points[f.values[f.next_index]] - mesh.points[f.values], axis=1)
        stretch = np.maximum.reduceat(e_uv / np.maximum(e_3d, 1e-300), f.offsets[:-1])
        torn = stretch > 20 * np.median(stretch)
        if torn.any():
            flat = flat.extract_cells(np.flatnonzero(~torn[_cell_order(grid)]))
        p.add_mesh(flat, scalars="distortion", cmap="coolwarm", clim=[-top, top],
                   scalar_bar_args=_bar("log10 area ratio"), show_edges=mesh.n_cells <= 6000, edge_color="#333333",
                   line_width=0.3)
        p.view_xy()
        p.camera.zoom(0.8)
        fold = f", {int(level.probes['fold_overs'])} fold-overs" if "fold_overs" in level.probes else ""
        if "conformal_median" in level.probes:  # the angle distortion beside the area's colours
            fold += f", median angle distortion s1/s2 {level.probes['conformal_median']:.4f}"
        p.add_text(f"the (u, v) plane{fold}", font_size=10, color="black")
        p.subplot(0, 0)
    else:
        signed = level.field in SIGNED_FIELDS
        clim, note = robust_range(np.asarray(grid[scalars]), signed=signed)
        if note:  # the bar says that its ends are not the field's extremes
            bar["title"] += "\n(" + note.replace("; ", ";\n") + ")"
        p.add_mesh(grid, scalars=scalars, cmap="coolwarm" if signed else "viridis", scalar_bar_args=bar,
                   clim=clim, **edges)
    if level.field == "distance":  # geodesic distance: isolines
        lines = grid.contour(isosurfaces=12, scalars="distance")
        if lines.n_points:
            p.add_mesh(lines, color="white", line_width=2)
    _frame(p, mesh, title, bar=level.field != "uv", view=view, up=up)
    if before is not None:
        p.link_views()
    p.screenshot(str(path))
    p.close()


def _modes_png(pv, level, grid, path, title, edges, view=None, up=None):
    """Eigenmodes side by side, each in a diverging map symmetric about 0 (a mode's sign is
    arbitrary), labelled with its index and eigenvalue."""
    mesh = level.mesh
    grid = _inside(grid, mesh)
    shown = shown_modes(level)
    cols = min(3, len(shown))
    rows = -(-len(shown) // cols)
    p = pv.Plotter(off_screen=True, window_size=(480 * cols, 440 * rows), shape=(rows, cols), border=False)
    p.set_background("white")
    for i, k in enumerate(shown):
        p.subplot(i // cols, i % cols)
        v = np.asarray(grid[f"mode_{k}"])
        peak = float(np.abs(v).max()) or 1.0
        p.add_mesh(grid.copy(), scalars=f"mode_{k}", cmap="coolwarm", clim=[-peak, peak], show_scalar_bar=False,
                   **edges)
        lam = f", eigenvalue {level.eigenvalues[k]:.6g}" if level.eigenvalues is not None else ""
        head = f"{title}\n" if title and i == 0 else ""
        _frame(p, mesh, f"{head}mode {k}{lam}", bar=False, view=view, up=up)
    p.link_views()
    p.screenshot(str(path))
    p.close()


def _inside(grid, mesh):
    """A volume mesh with the octant in front of the camera cut away, to show the inside
    (whole cells kept); other meshes as they are."""
    if mesh.kind != "volume":
        return grid
    lo, hi = mesh.points.min(axis=0), mesh.points.max(axis=0)
    c = (lo + hi) / 2
    return grid.clip_box([c[0], hi[0] + 1, c[1], hi[1] + 1, c[2], hi[2] + 1], invert=True, crinkle=True)


def _cell_order(grid) -> np.ndarray:
    """Mesh cell index of every cell of a grid made by to_meshio (its ``cell`` array, when
    the grouping by type reordered them)."""
    if "cell" in grid.cell_data:
        return np.asarray(grid.cell_data["cell"])
    return np.arange(grid.n_cells)
