"""Shared by the examples: polyfem's own picture of a level (pyvista, off screen) shown
through matplotlib, so that the gallery collects it."""

import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pyvista as pv

from polyfem.mesh.io import to_meshio

from polyfem.report.png import solution_png

#: the repository (cases/ and, beside it, ../shared/ with the course's meshes and the models)
ROOT = Path(__file__).resolve().parents[1]
MODELS = ROOT.parent / "shared" / "data" / "models"


def show(level, title=None, view=None, up=None):
    """Render ``level`` (a :class:`polyfem.results.LevelResult`) and show it."""
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "level.png"
        solution_png(level, path, title=title, window=(900, 700), view=view, up=up)
        image = plt.imread(path)
    fig, ax = plt.subplots(figsize=(7, 5.4))
    ax.imshow(image)
    ax.set_axis_off()
    fig.tight_layout()
    return fig


def show_fields(mesh, fields, view=(0, 0, 1), up=(0, 1, 0)):
    """Render a surface ``mesh`` coloured by each of ``fields`` ({title: (points or None,
    values per vertex)}), side by side."""
    fig, axes = plt.subplots(1, len(fields), figsize=(4.6 * len(fields), 4.4))
    for ax, (title, (points, values)) in zip(np.atleast_1d(axes), fields.items()):
        grid = pv.from_meshio(to_meshio(mesh))
        if points is not None:
            grid.points = np.asarray(points, dtype=float)
        grid.point_data[title] = np.asarray(values, dtype=float)
        p = pv.Plotter(off_screen=True, window_size=(700, 650))
        p.add_mesh(grid, scalars=title, show_edges=False, cmap="viridis", scalar_bar_args={"title": title})
        p.camera_position = [tuple(np.asarray(grid.center) + 3 * grid.length * np.asarray(view) / np.linalg.norm(view)),
                             tuple(grid.center), tuple(up)]
        p.reset_camera()
        ax.imshow(p.screenshot(return_img=True))
        p.close()
        ax.set_axis_off()
    fig.tight_layout()
    return fig
