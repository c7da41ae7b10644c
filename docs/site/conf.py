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


#: The API pages (``api/<area>.rst``) and the modules each documents, by name: ``"x*"``
#: is ``x`` and every module under it. A module no pattern names goes to ``api/other``, so
#: a new module is documented without editing the site (tests/test_docs_site.py checks
#: that every public module reaches ``objects.inv``).
API_AREAS = {
    "simulation": ("mobman.simulation", "mobman.sampled_loop", "mobman.runner",
                   "mobman.metrics", "mobman.parallel", "mobman.io", "mobman.config"),
    "model": ("mobman.model", "mobman.params", "mobman.stability", "mobman.references",
              "mobman.disturbances", "mobman.plants*"),
    "controllers": ("mobman.controllers*", "mobman.kernel*"),
    "scenarios": ("mobman.scenario*", "mobman.scenarios", "mobman.schema", "mobman.registry",
                  "mobman.errors"),
    "campaigns": ("mobman.uncertainty*", "mobman.campaign*"),
    "tuning": ("mobman.tuning*",),
    "exports": ("mobman.export*", "mobman.control_interop", "mobman.interop",
                "mobman.animation", "mobman.envs*"),
    "reporting": ("mobman.reporting*", "mobman.cli", "mobman.commands*"),
    "other": (),
}

#: automodule options of some modules: ``mobman.export``'s function ``flatten`` has the
#: name of the module ``mobman.export.flatten`` (documented there).
API_MODULE_OPTIONS = {"mobman.export": (":exclude-members: flatten",)}


def public_modules() -> list[str]:
    """Return every public module of the package, from its files.

    Returns
    -------
    list of str
        ``mobman.x.y`` for ``src/mobman/x/y.py`` (``mobman.x`` for a package's
        ``__init__.py``), sorted, leaving out any path with a part starting with ``_``.
    """
    src = ROOT / "src"
    mods = set()
    for path in (src / "mobman").rglob("*.py"):
        parts = list(path.relative_to(src).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        if not any(p.startswith("_") for p in parts):
            mods.add(".".join(parts))
    return sorted(mods)


def area_modules(area: str) -> list[str]:
    """Return the modules of one API page, in the order of its patterns.

    Parameters
    ----------
    area : str
        A key of :data:`API_AREAS`.

    Returns
    -------
    list of str
        The modules its patterns name (``other``: those no pattern names, but for the
        package ``mobman`` itself, on ``api.rst``).
    """
    mods = public_modules()

    def named(pattern: str) -> list[str]:
        base = pattern.rstrip("*")
        return [m for m in mods
                if m == base or (pattern.endswith("*") and m.startswith(base + "."))]

    if area == "other":
        taken = {"mobman"}  # the package itself: api.rst
        taken |= {m for pats in API_AREAS.values() for p in pats for m in named(p)}
        return [m for m in mods if m not in taken]
    return list(dict.fromkeys(m for p in API_AREAS[area] for m in named(p)))


def _modules_directive():
    """Return the ``mobman-modules`` directive: one section and automodule per module.

    ``.. mobman-modules:: exports`` documents the modules of :func:`area_modules`, each
    under a section titled with its name, with the options of
    :data:`API_MODULE_OPTIONS`.

    Returns
    -------
    type
        A :class:`sphinx.util.docutils.SphinxDirective`.
    """
    from docutils import nodes
    from docutils.statemachine import StringList
    from sphinx.util.docutils import SphinxDirective
    from sphinx.util.nodes import nested_parse_with_titles

    class ModulesDirective(SphinxDirective):
        """Document every module of an API area."""

        required_arguments = 1

        def run(self):
            """Return the sections of the area's modules."""
            area = self.arguments[0]
            if area not in API_AREAS:
                raise self.error(f"unknown API area {area!r}; expected one of {list(API_AREAS)}")
            lines = []
            for m in area_modules(area):
                lines += [f"``{m}``", "-" * (len(m) + 4), "", f".. automodule:: {m}"]
                lines += [f"   {o}" for o in API_MODULE_OPTIONS.get(m, ())] + [""]
            if not lines:
                lines = ["None: every module is on the pages above.", ""]
            node = nodes.section()
            node.document = self.state.document
            source = self.get_source_info()[0]
            nested_parse_with_titles(self.state, StringList(lines, source), node)
            return node.children

    return ModulesDirective


def _python_domain():
    """Return Sphinx's Python domain, told that two aliases of one class are no duplicate.

    mobman documents each class in its own module *and* where packages re-export it
    (``mobman.Controller``, ``mobman.controllers.Controller``): autodoc gives each
    re-export a ``:canonical:`` alias, the defining module's name
    (``mobman.controllers.base.Controller``), and Sphinx reports a second alias of a name
    as a "duplicate object description" (an error under ``-W``) although both point to
    the same object, which the defining module's own entry replaces anyway. Two real
    descriptions of one name stay a warning.

    Returns
    -------
    type
        A subclass of :class:`sphinx.domains.python.PythonDomain`.
    """
    from sphinx.domains.python import PythonDomain

    class MobmanPythonDomain(PythonDomain):
        """The Python domain; a repeated alias of a name is the same object, not a warning."""

        def note_object(self, name, objtype, node_id, aliased=False, location=None):
            """Note an object; ignore an alias of a name already noted as an alias."""
            other = self.objects.get(name)
            if aliased and other is not None and other.aliased:
                return
            super().note_object(name, objtype, node_id, aliased=aliased, location=location)

    return MobmanPythonDomain


def setup(app) -> dict:
    """Sphinx extension hook of the site: the Python domain of :func:`_python_domain` and
    the ``mobman-modules`` directive of :func:`_modules_directive`.

    Parameters
    ----------
    app : sphinx.application.Sphinx
        The application.

    Returns
    -------
    dict
        Extension metadata (parallel-safe).
    """
    app.add_domain(_python_domain(), override=True)
    app.add_directive("mobman-modules", _modules_directive())
    return {"parallel_read_safe": True, "parallel_write_safe": True}
