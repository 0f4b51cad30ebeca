"""Sphinx configuration of polyfem's site: the guides of docs/ (Markdown, MyST), the API
reference (autodoc + numpydoc) and the executed example gallery (sphinx-gallery, examples/).

Build: ``pip install -e ".[docs]" && sphinx-build -W -b html docs docs/_build/html``."""

import os
import sys
from pathlib import Path

import pyvista

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
os.environ.setdefault("POLYFEM_GALLERY", "1")
pyvista.OFF_SCREEN = True

import polyfem  # noqa: E402

project = "polyfem"
author = "the polyfem developers"
release = version = polyfem.__version__
copyright = "2026, the polyfem developers (MIT)"

extensions = ["myst_parser", "sphinx.ext.autodoc", "sphinx.ext.mathjax", "numpydoc", "sphinx_gallery.gen_gallery"]
source_suffix = {".md": "markdown", ".rst": "restructuredtext"}
exclude_patterns = ["_build", "auto_examples/*.ipynb", "auto_examples/*.py", "auto_examples/*.zip",
                    "auto_examples/*.json", "auto_examples/*.md5", "auto_examples/*.codeobj.json"]
myst_heading_anchors = 3
myst_enable_extensions = ["dollarmath"]

autodoc_member_order = "bysource"
autodoc_default_options = {"members": True, "undoc-members": False, "show-inheritance": True}
autodoc_typehints = "none"
numpydoc_show_class_members = False
numpydoc_xref_param_type = False
numpydoc_validation_checks = set()

sphinx_gallery_conf = {
    "examples_dirs": str(ROOT / "examples"),
    "gallery_dirs": "auto_examples",
    "filename_pattern": r"/plot_",
    "ignore_pattern": r"_show\.py",
    "within_subsection_order": "FileNameSortKey",
    "image_scrapers": ("matplotlib",),
    "download_all_examples": False,
    "remove_config_comments": True,
    "abort_on_example_error": True,
    "only_warn_on_example_error": False,
    "show_memory": False,
}

html_theme = "pydata_sphinx_theme"
html_title = f"polyfem {release}"
html_theme_options = {"navigation_with_keys": False, "show_toc_level": 2}
html_static_path = []
