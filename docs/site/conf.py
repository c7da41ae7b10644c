"""Sphinx configuration of the mobman documentation site.

Build (warnings are errors; the gallery examples run at build time)::

    sphinx-build -W -b html docs/site docs/site/_build
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
sys.path.insert(0, str(ROOT / "src"))
os.environ.setdefault("MPLBACKEND", "Agg")  # the gallery's examples use pyplot; no display

import mobman  # noqa: E402

project = "mobman"
author = "mobman maintainers"
copyright = "mobman maintainers"  # noqa: A001
release = version = mobman.__version__

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "sphinx.ext.viewcode",
    "numpydoc",
    "sphinx_gallery.gen_gallery",
]

exclude_patterns = ["_build", "auto_examples/*.ipynb", "auto_examples/*.py", "auto_examples/*.zip",
                    "auto_examples/*.md5", "auto_examples/*.json", "examples/README.rst"]
templates_path: list[str] = []
html_theme = "alabaster"
html_theme_options = {"description": "Nonholonomic mobile manipulators: simulation and robust adaptive control",
                      "fixed_sidebar": True}

# API reference from the docstrings. The library's docstrings are reStructuredText with
# numpydoc sections where a function has many parameters; numpydoc renders both.
autodoc_default_options = {"members": True, "undoc-members": False, "show-inheritance": False}
autodoc_member_order = "bysource"
autodoc_typehints = "none"  # shapes and units are in the docstrings
autodoc_inherit_docstrings = False  # e.g. gymnasium.Env's own (Google-style) docstrings
autosummary_generate = False
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False
numpydoc_validation_checks: set[str] = set()

sphinx_gallery_conf = {
    "examples_dirs": str(HERE / "examples"),
    "gallery_dirs": str(HERE / "auto_examples"),
    "filename_pattern": r"/plot_",  # every plot_*.py runs at build time
    "abort_on_example_error": True,
    "only_warn_on_example_error": False,
    "download_all_examples": False,
    "remove_config_comments": True,
    "within_subsection_order": "FileNameSortKey",
    "image_scrapers": ("matplotlib",),
    "matplotlib_animations": False,
    "show_memory": False,
    "plot_gallery": "True",
}

nitpicky = False
suppress_warnings = ["config.cache"]  # sphinx-gallery's conf dict is not picklable; harmless
