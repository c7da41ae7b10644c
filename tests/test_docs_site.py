"""The documentation site builds with warnings as errors and runs its gallery (issue 9); it
documents the whole public API and its gallery pages print no stray reprs (issue 16).

Oracles: Sphinx itself (``-W``: any warning, including a failing gallery example or an
unresolved reference to the API, is an error); the site's ``objects.inv`` read by
Sphinx's own :class:`sphinx.util.inventory.InventoryFile` against ``mobman.__all__`` and
the package's files (every module whose path has no part starting with ``_``)."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SITE = ROOT / "docs" / "site"


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    """The site built once for this module's tests: ``(process, html folder)``."""
    out = tmp_path_factory.mktemp("site") / "html"
    proc = subprocess.run(
        [sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q", "-b", "html", str(SITE),
         str(out)],
        capture_output=True,
        check=False,
        text=True,
        env={**os.environ, "MOBMAN_BACKEND": "numpy"},
    )
    return proc, out


def test_sphinx_site_builds_without_warnings(site):
    proc, out = site
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    assert (out / "index.html").exists()
    assert any(out.rglob("*.html"))


def public_modules() -> list[str]:
    """Every public module of the package, from its files: ``mobman.x.y`` for
    ``src/mobman/x/y.py`` (``mobman.x`` for a package's ``__init__.py``), leaving out any
    path with a part that starts with ``_``."""
    src = ROOT / "src"
    mods = []
    for path in sorted((src / "mobman").rglob("*.py")):
        parts = list(path.relative_to(src).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        if not any(p.startswith("_") for p in parts):
            mods.append(".".join(parts))
    return mods


def _inventory(out: Path) -> dict[str, set[str]]:
    """``{object type: names}`` of the built site's ``objects.inv``."""
    from sphinx.util.inventory import InventoryFile

    with open(out / "objects.inv", "rb") as f:
        inv = InventoryFile.load(f, "", lambda base, uri: uri)
    data = getattr(inv, "data", inv)  # a dict, or Sphinx 8.2+'s inventory object
    return {kind: set(entries) for kind, entries in data.items()}


def test_objects_inv_holds_the_whole_public_api(site):
    """Every name of ``mobman.__all__`` (as ``mobman.<name>``) and every public module (as
    a ``py:module``) is in the site's inventory: what intersphinx and readers look up."""
    import mobman

    proc, out = site
    assert proc.returncode == 0, proc.stderr[-3000:]
    inv = _inventory(out)
    names = set().union(*(v for k, v in inv.items() if k.startswith("py:")))
    missing = [n for n in mobman.__all__ if f"mobman.{n}" not in names]
    assert not missing, f"names of mobman.__all__ missing from the docs site: {missing}"
    modules = public_modules()
    assert len(modules) > 100 and "mobman.control_interop" in modules  # the oracle is sane
    missing = [m for m in modules if m not in inv["py:module"]]
    assert not missing, f"public modules missing from the docs site: {missing}"
    # the README's own example names
    for name in ("robust_adaptive_controller", "paper_plant", "RobotParams", "ControllerGains",
                 "ParameterSchedule", "circle", "table1_actual"):
        assert f"mobman.{name}" in names, name


def test_gallery_prints_no_stray_reprs(site):
    """No example page shows an object's default repr (``<matplotlib.legend.Legend object
    at 0x...>``: the value of a last expression such as ``ax.legend()``)."""
    proc, out = site
    assert proc.returncode == 0, proc.stderr[-3000:]
    pages = sorted((out / "auto_examples").glob("*.html"))
    assert len(pages) >= 7
    stray = [p.name for p in pages if "object at 0x" in p.read_text(encoding="utf-8")]
    assert not stray, f"gallery pages printing a default repr: {stray}"
