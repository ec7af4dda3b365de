"""Sphinx configuration of the dmpkit documentation site.

Sphinx + numpydoc + sphinx-gallery: the docstrings are numpydoc already (and checked by the test
suite), and sphinx-gallery runs examples/ and shows their output and figures. Pages are MyST
markdown. CI builds the site with warnings as errors (``-W --keep-going``).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import dmpkit

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))  # gallery_scraper

project = "dmpkit"
author = "The dmpkit developers"
copyright = "2026, The dmpkit developers"
release = dmpkit.__version__
version = release

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.intersphinx",
    "sphinx.ext.viewcode",
    # formulas: MathJax 3 from the site itself, never a CDN (the build and its readers may be
    # offline). sphinx-mathjax-offline sets mathjax_path to its bundled copy
    # (_static/mathjax/tex-chtml.js) and copies MathJax into the site when the build ends;
    # scripts/check_docs.py fails on any external script or stylesheet and on unrendered TeX
    "sphinx.ext.mathjax",
    "sphinx-mathjax-offline",
    "numpydoc",
    "myst_parser",
    "sphinx_gallery.gen_gallery",
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
root_doc = "index"
exclude_patterns = [
    "_build",
    "auto_examples/*.ipynb",
    "auto_examples/*.py",
    "**.zip",
    "sg_execution_times.rst",  # left by an older build (see write_computation_times below)
    "auto_examples/sg_execution_times.rst",
]
myst_enable_extensions = ["dollarmath", "colon_fence", "deflist"]
myst_heading_anchors = 3
# sphinx-gallery's configuration holds functions (the scraper), which Sphinx cannot pickle
suppress_warnings = ["config.cache"]

# the API pages document what dmpkit exports; numpydoc renders the sections
autodoc_default_options = {"members": True, "undoc-members": False, "show-inheritance": False}
autodoc_typehints = "none"  # numpydoc's Parameters sections carry the types
autosummary_generate = False
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False
numpydoc_validation_checks: set[str] = set()  # validated by tests/test_docstrings.py instead

intersphinx_mapping: dict[str, tuple[str, str | None]] = {}  # the build is offline

# the gallery: examples/ run as they are (each writes its figures into --out, which the scraper
# picks up); a failing example fails the build
from gallery_scraper import OUT_ROOT, figure_files, reset_argv  # noqa: E402

sphinx_gallery_conf = {
    "examples_dirs": str(ROOT / "examples"),
    "gallery_dirs": "auto_examples",
    "filename_pattern": r"/\d\d_",
    "ignore_pattern": r"__init__\.py",
    "reset_argv": reset_argv,
    "image_scrapers": (figure_files,),
    "abort_on_example_error": True,
    "download_all_examples": False,
    "remove_config_comments": True,
    "show_memory": False,
    "line_numbers": False,
    "min_reported_time": 1e9,
    "within_subsection_order": "FileNameSortKey",
    "plot_gallery": "True",
    "capture_repr": (),
    # the execution-times pages load jQuery, DataTables and Bootstrap from CDNs: not written
    "write_computation_times": False,
}
os.environ.setdefault("DMPKIT_GALLERY_OUT", str(OUT_ROOT))

html_theme = "furo"
html_title = f"dmpkit {release}"
html_show_sourcelink = False
html_theme_options = {"navigation_with_keys": True}
html_static_path = ["_static"]
# tables wrap inside the content column instead of hiding columns behind a sideways scroll
html_css_files = ["dmpkit.css"]
