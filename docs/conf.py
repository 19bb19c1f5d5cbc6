"""Sphinx configuration of the monofit documentation.

Build (warnings are errors, as in CI), from the repository root:

    python -m pip install -e ".[docs]"
    sphinx-build -W --keep-going -b html docs docs/_build/html

Pages are Markdown (MyST); the API reference is generated from the numpydoc docstrings.
"""
from __future__ import annotations

from importlib import metadata

project = "monofit"
author = "the monofit authors"
copyright = "the monofit authors"
try:
    release = metadata.version("monofit")
except metadata.PackageNotFoundError:  # building from a checkout that is not installed
    release = "0.1.0"
version = release

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "sphinx-mathjax-offline",  # MathJax copied into _static: the maths renders without a network
    "numpydoc",
]

source_suffix = {".md": "markdown", ".rst": "restructuredtext"}
root_doc = "index"
templates_path = ["_templates"]
exclude_patterns = ["_build", "Thumbs.db", ".DS_Store", "examples"]

# MyST: $...$ and $$...$$ maths, definition lists, ::: fences, anchors for ## and ###.
myst_enable_extensions = ["dollarmath", "amsmath", "deflist", "colon_fence"]
myst_heading_anchors = 3

# API reference: autosummary writes one page per module (docs/api/generated, not committed).
autosummary_generate = True
autosummary_imported_members = False
autodoc_default_options = {"members": True, "show-inheritance": False}
autodoc_member_order = "bysource"
autodoc_typehints = "none"  # numpydoc sections carry types and units
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False

html_theme = "alabaster"
html_title = f"monofit {release}"
html_static_path: list[str] = []
html_theme_options = {
    "description": "Acoustic dispersion of a microsphere monolayer: forward model and fit",
    "fixed_sidebar": True,
    "page_width": "1200px",
    "sidebar_width": "230px",
}
