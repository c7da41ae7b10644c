"""A scenario's plug-ins: found and hashed without running them, run only when asked.

A scenario file is data. Its ``imports = ["name", ...]`` names Python code that registers
controllers or plants; that code runs only when the caller opts in
(``load_scenario(path, allow_imports=True)``, ``mobman ... --allow-imports``). Each name is

* ``name.py`` (or the package folder ``name/``) beside the scenario file: loaded from that
  file with :func:`importlib.util.spec_from_file_location` under a module name of its own,
  ``_mobman_plugin_<name>_<first 16 hex digits of its SHA-256>``; ``sys.path`` is never
  changed, so a file beside a scenario cannot shadow an installed module later;
* else an installed module (dotted names allowed), imported by name.

Modules of mobman itself (``mobman.…``) are part of the installed library, not plug-ins:
they need no opt-in and are not recorded.

:func:`resolve_plugins` finds every plug-in and hashes its file without executing
anything (``mobman scenario --check`` stops there); :func:`load_plugins` runs them.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.machinery
import importlib.util
import keyword
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from mobman.errors import MobmanInputError

#: Prefix of the module names file plug-ins are loaded under.
MODULE_PREFIX = "_mobman_plugin_"


@dataclass(frozen=True)
class Plugin:
    """One plug-in of a scenario, recorded by content (campaigns store and compare it).

    Parameters
    ----------
    module : str
        The name the scenario gives (``imports``), e.g. ``"pd_gravity"``.
    path : pathlib.Path
        The file that is (or would be) run: ``name.py`` beside the scenario, a package's
        ``__init__.py``, or an installed module's source file.
    sha256 : str
        SHA-256 of that file's bytes, 64 hex digits.
    beside : bool, optional
        True for a file beside the scenario (loaded from its path), False for an
        installed module (imported by name); default True.
    """

    module: str
    path: Path
    sha256: str
    beside: bool = True

    @property
    def module_name(self) -> str:
        """str: the name in ``sys.modules`` it is loaded under (unique per content)."""
        if not self.beside:
            return self.module
        return f"{MODULE_PREFIX}{self.module}_{self.sha256[:16]}"


def is_own_module(name: str) -> bool:
    """Return whether ``name`` is a module of mobman itself (no plug-in, no opt-in).

    Parameters
    ----------
    name : str
        A name from ``imports``.

    Returns
    -------
    bool
        True for ``"mobman"`` and ``"mobman.<anything>"``.
    """
    return name == "mobman" or name.startswith("mobman.")


def check_names(modules: Sequence[str], source: str) -> None:
    """Refuse ``imports`` entries that are not module names (before anything is looked up).

    Parameters
    ----------
    modules : sequence of str
        The names.
    source : str
        The scenario, prefixed to the message.

    Raises
    ------
    MobmanInputError
        A name that is not a dotted Python identifier (``"../x"``, ``"x.py"``, ``""``,
        a keyword), or a name given twice; one line.
    """
    for name in modules:
        if isinstance(name, str) and name.endswith(".py"):
            raise MobmanInputError(
                f"{source}: imports: {name!r} is not a module name; write "
                f"{name.removesuffix('.py')!r} for the file {name} beside the scenario")
        parts = name.split(".") if isinstance(name, str) else [""]
        if not all(p.isidentifier() and not keyword.iskeyword(p) for p in parts):
            raise MobmanInputError(
                f"{source}: imports: {name!r} is not a module name; expected a Python "
                "identifier such as 'pd_gravity' (the file pd_gravity.py beside the scenario) "
                "or the dotted name of an installed module")
    dup = sorted({n for n in modules if list(modules).count(n) > 1})
    if dup:
        raise MobmanInputError(f"{source}: imports: {dup[0]!r} is named twice")


def refusal(modules: Sequence[str], source: str) -> MobmanInputError:
    """Return the error of a scenario whose plug-ins were not allowed to run.

    Parameters
    ----------
    modules : sequence of str
        The plug-ins (mobman's own modules left out).
    source : str
        The scenario file.

    Returns
    -------
    MobmanInputError
        One line naming the file and the modules and saying how to opt in.
    """
    return MobmanInputError(
        f"{source}: imports {list(modules)} would run Python code; a scenario file is data "
        "by default: pass --allow-imports (command line) or allow_imports=True (Python) "
        "if you trust that code")


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _find_installed(name: str) -> importlib.machinery.ModuleSpec | None:
    """The spec of an installed module, found without importing it or its parents.

    ``importlib.util.find_spec("a.b")`` imports ``a`` (running its code); here a parent
    that is not loaded yet is searched for on the path finder only.
    """
    parent = name.rpartition(".")[0]
    if not parent or parent in sys.modules:
        try:
            return importlib.util.find_spec(name)
        except (ImportError, ValueError):
            return None
    spec = _find_installed(parent)
    if spec is None or spec.submodule_search_locations is None:
        return None
    return importlib.machinery.PathFinder.find_spec(name, list(spec.submodule_search_locations))


def _resolve_one(name: str, base_dir: Path | None, source: str) -> Plugin:
    """Find one plug-in's file: beside the scenario first, else installed."""
    if base_dir is not None and "." not in name:
        for path in (base_dir / f"{name}.py", base_dir / name / "__init__.py"):
            if path.is_file():
                return Plugin(name, path.resolve(), _sha256(path))
    spec = _find_installed(name)
    origin = getattr(spec, "origin", None)
    if spec is None or not origin or not Path(origin).is_file():
        where = f"no {name}.py beside the scenario in {base_dir}, " if base_dir else ""
        raise MobmanInputError(
            f"{source}: imports: module {name!r} not found ({where}no installed module "
            "of that name)")
    return Plugin(name, Path(origin).resolve(), _sha256(Path(origin)), beside=False)


def resolve_plugins(modules: Sequence[str], base_dir: Path | None,
                    source: str) -> tuple[Plugin, ...]:
    """Find and hash a scenario's plug-ins without running any of them.

    Parameters
    ----------
    modules : sequence of str
        The scenario's ``imports``.
    base_dir : pathlib.Path or None
        The scenario's folder (searched first); None: installed modules only.
    source : str
        The scenario, prefixed to messages.

    Returns
    -------
    tuple of Plugin
        One per name that is not a module of mobman itself, in the given order.

    Raises
    ------
    MobmanInputError
        A name that is not a module name, or a module that is found nowhere; one line.
    """
    check_names(modules, source)
    return tuple(_resolve_one(n, base_dir, source) for n in modules if not is_own_module(n))


def _already_loaded(plugin: Plugin) -> object | None:
    """A module already loaded from the plug-in's file or from a file with the same bytes
    (e.g. imported by name by the user, or the same file copied elsewhere), if any:
    running the same code twice would register its controllers twice."""
    for module in list(sys.modules.values()):
        f = getattr(module, "__file__", None)
        # same file name (and package folder name): only those few files are hashed
        if not f or Path(f).name != plugin.path.name:
            continue
        if plugin.path.name == "__init__.py" and Path(f).parent.name != plugin.path.parent.name:
            continue
        try:
            if Path(f).resolve() == plugin.path or _sha256(Path(f)) == plugin.sha256:
                return module
        except OSError:  # a module whose file is gone
            continue
    return None


def _run_file(plugin: Plugin, data: bytes, source: str) -> None:
    """Execute a file plug-in's bytes (those that were hashed) under its own module name.

    The module is in ``sys.modules`` before its code runs: a dataclass defined in it
    looks its module up there. Code already loaded (by this name, or under another name
    from the same path or the same bytes) is not run again: its controllers would
    register twice.
    """
    name = plugin.module_name
    if name in sys.modules:
        return
    same = _already_loaded(plugin)
    if same is not None:
        sys.modules[name] = same  # known by its content from now on
        return
    package = plugin.path.name == "__init__.py"
    loader = _HashedLoader(name, str(plugin.path), data)
    spec = importlib.util.spec_from_file_location(
        name, plugin.path, loader=loader,
        submodule_search_locations=[str(plugin.path.parent)] if package else None)
    if spec is None:
        raise MobmanInputError(f"{source}: imports: {plugin.path} cannot be loaded as Python")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    try:
        loader.exec_module(module)
    except Exception as exc:
        del sys.modules[name]
        raise MobmanInputError(_failure(plugin, source, exc)) from exc
    except BaseException:  # KeyboardInterrupt, SystemExit: not a plug-in error
        del sys.modules[name]
        raise


class _HashedLoader(importlib.machinery.SourceFileLoader):
    """Runs exactly the bytes that were hashed (no second read of the file, no cached
    bytecode from ``__pycache__``, none written)."""

    def __init__(self, fullname: str, path: str, data: bytes) -> None:
        super().__init__(fullname, path)
        self._data = data

    def get_code(self, fullname: str) -> object:
        """Return the code object of the hashed bytes.

        Parameters
        ----------
        fullname : str
            The module name (unused: one loader per module).

        Returns
        -------
        code
            ``compile(data, path, "exec")``.
        """
        return compile(self._data, self.path, "exec", dont_inherit=True)


def _failure(plugin: Plugin, source: str, exc: Exception) -> str:
    """One line for a plug-in that raised while it ran."""
    first = str(exc).splitlines()[0] if str(exc) else ""
    return (f"{source}: imports: plug-in {plugin.module!r} ({plugin.path}) failed: "
            f"{type(exc).__name__}: {first}")


def load_plugins(plugins: Sequence[Plugin], source: str, *, own: Sequence[str] = ()) -> None:
    """Run a scenario's plug-ins (after :func:`resolve_plugins`), each once per process.

    Parameters
    ----------
    plugins : sequence of Plugin
        The plug-ins to run.
    source : str
        The scenario, prefixed to messages.
    own : sequence of str, optional
        Modules of mobman itself to import as well (``imports`` entries ``mobman.…``).

    Raises
    ------
    MobmanInputError
        A plug-in whose file changed since it was hashed, or that fails when run; one
        line naming the module and its file.
    """
    for name in own:
        try:
            importlib.import_module(name)
        except ImportError as exc:
            raise MobmanInputError(
                f"{source}: imports: module {name!r} cannot be imported: {exc}") from None
    for plugin in plugins:
        data = plugin.path.read_bytes()
        if hashlib.sha256(data).hexdigest() != plugin.sha256:
            raise MobmanInputError(
                f"{source}: imports: plug-in {plugin.module!r} ({plugin.path}) changed since the "
                "scenario was loaded (its SHA-256 differs); load the scenario again")
        if plugin.beside:
            _run_file(plugin, data, source)
            continue
        try:
            importlib.import_module(plugin.module)
        except Exception as exc:
            raise MobmanInputError(_failure(plugin, source, exc)) from exc


def import_plugins(modules: Sequence[str], base_dir: Path | None = None,
                   source: str = "<scenario>") -> tuple[Plugin, ...]:
    """Find and run plug-ins by name (calling this is the opt-in).

    Parameters
    ----------
    modules : sequence of str
        Module names, as in a scenario's ``imports``.
    base_dir : pathlib.Path, optional
        Folder searched first for ``name.py`` (never put on ``sys.path``).
    source : str, optional
        Prefixed to messages.

    Returns
    -------
    tuple of Plugin
        The plug-ins run (mobman's own modules left out).

    Raises
    ------
    MobmanInputError
        As for :func:`resolve_plugins` and :func:`load_plugins`.
    """
    plugins = resolve_plugins(modules, base_dir, source)
    load_plugins(plugins, source, own=[m for m in modules if is_own_module(m)])
    return plugins
