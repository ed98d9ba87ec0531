"""Sphinx configuration of ndob's documentation (`make docs`; `make docs-fast` skips the
gallery). Builds offline: nothing here fetches anything at build time."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

DOCS = Path(__file__).resolve().parent
sys.path.insert(0, str(DOCS / "_ext"))  # myst_docstrings, modules_first
sys.path.insert(0, str(DOCS.parent / "src"))  # the checkout's ndob, whatever is installed

import ndob  # noqa: E402

project = "ndob"
author = "The ndob developers"
copyright = "The ndob developers, MIT licence"
release = version = ndob.__version__

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "myst_docstrings",
    "modules_first",
    "sphinx_gallery.gen_gallery",
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
root_doc = "index"
templates_path = ["_templates"]
exclude_patterns = ["_build", "_templates", "gallery/*.ipynb", "gallery/*.py", "**.zip"]
html_theme = "furo"
html_title = f"ndob {release}"

# Chapters are MyST Markdown; `$…$` and `$$…$$` are maths, rendered by MathJax in the reader's
# browser (the build needs no network; offline, a page shows the TeX source). The chapters
# today write their maths in Unicode, which reads the same online and offline.
myst_enable_extensions = ["dollarmath", "amsmath", "colon_fence", "deflist"]
myst_heading_anchors = 3

# API reference: autosummary, one page per public module (the rule: docs/public_api.py).
autosummary_generate = True
autosummary_ignore_module_all = True
autosummary_imported_members = False
autodoc_member_order = "bysource"
autodoc_typehints = "none"  # the signatures already show them; the types' modules are private
autodoc_default_options: dict[str, Any] = {}
# Docstrings are MyST Markdown (docs/_ext/myst_docstrings.py); in what reST remains (the
# gallery's scripts, autosummary's tables) single backticks are code, as in Markdown.
default_role = "code"

# Gallery: examples/plot_*.py, executed (plot_gallery), figures captured, cached by the
# scripts' hashes (only changed scripts run again). `-D plot_gallery=0` skips execution.
sphinx_gallery_conf = {
    "examples_dirs": "../examples",
    "gallery_dirs": "gallery",
    "filename_pattern": r"/plot_",
    "image_scrapers": ("matplotlib",),
    "download_all_examples": False,
    "remove_config_comments": True,
    "within_subsection_order": "FileNameSortKey",
    "show_memory": False,
    # each example states its own running time at its foot; the summary pages would load
    # a table script from a CDN and would be globbed into the chapters
    "write_computation_times": False,
    "run_stale_examples": False,
}
