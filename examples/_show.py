"""Shared by the examples: polyfem's own picture of a level (pyvista, off screen) shown
through matplotlib, so that the gallery collects it."""

import tempfile
from pathlib import Path

import matplotlib.pyplot as plt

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
