"""Scenario files are data by default (issue 13, item 7; item 8 for ``[plant.actual]``).

Oracles: a plug-in that writes a marker file when it runs (the marker's presence is the
proof that its code ran, its absence that it did not); ``sys.path`` compared before and
after; :func:`hashlib.sha256` of the plug-in's bytes; the loader's one-line contract
(file, modules, ``--allow-imports`` / ``allow_imports=True``); the scenario's own
``[nominal]`` table for ``actual = "nominal"``.
"""

from __future__ import annotations

import hashlib
import importlib.util
import pickle
import sys
import tomllib
import uuid
from importlib import resources
from pathlib import Path

import numpy as np
import pytest

from mobman.cli import main
from mobman.errors import MobmanInputError
from mobman.scenario import NO_ACTUAL, Plugin, load_scenario, parse_scenario

BASE_TEXT = resources.files("mobman.scenarios").joinpath("peng2014.toml").read_text()

PLUGIN = '''"""A test plug-in: leaves a marker, registers a copy of the robust controller."""
import dataclasses
from pathlib import Path

from mobman.registry import CONTROLLERS, register_controller

Path({marker!r}).write_text("ran")
register_controller(dataclasses.replace(CONTROLLERS["robust"], name={name!r}, compiled=None))
'''


def _one_line(text: str) -> str:
    assert "\n" not in text.rstrip("\n"), text
    assert "Traceback" not in text
    return text


def _scenario(tmp_path: Path, imports: list[str], controllers: list[str] | None = None,
              horizon: float | None = None) -> Path:
    """The paper scenario with ``imports`` (and controllers) prepended, in ``tmp_path``."""
    text = BASE_TEXT
    if controllers is not None:
        names = ", ".join(f'"{c}"' for c in controllers)
        text = text.replace('names = ["computed_torque", "robust", "robust_adaptive"]',
                            f"names = [{names}]")
    if horizon is not None:
        text = text.replace("horizon_s = 20.0", f"horizon_s = {horizon}")
    path = tmp_path / "s.toml"
    path.write_text(f"imports = {imports!r}\n".replace("'", '"') + text)
    return path


@pytest.fixture(autouse=True)
def _registries_restored():
    """The test plug-ins' controllers and plants are unregistered afterwards: the registry
    is per process, and other tests read its listing."""
    from mobman.registry import CONTROLLERS, PLANTS

    before = [(reg, set(reg.names())) for reg in (CONTROLLERS, PLANTS)]
    yield
    for reg, names in before:
        for name in set(reg.names()) - names:
            reg.unregister(name)


@pytest.fixture
def plugin(tmp_path):
    """A plug-in ``plug_<id>.py`` beside the scenario: (module, controller name, file, marker).

    Every test gets its own module and controller name (the registry is per process)."""
    tag = uuid.uuid4().hex[:10]
    module, name = f"plug_{tag}", f"ctrl_{tag}"
    marker = tmp_path / "marker.txt"
    path = tmp_path / f"{module}.py"
    path.write_text(PLUGIN.format(marker=str(marker), name=name))
    return module, name, path, marker


def test_imports_refused_without_opt_in(tmp_path, plugin):
    """Oracle: the contract line (file, module, both opt-ins) and the marker's absence."""
    module, name, _, marker = plugin
    path = _scenario(tmp_path, [module], ["robust", name])
    with pytest.raises(MobmanInputError) as info:
        load_scenario(path)
    text = _one_line(str(info.value))
    for word in (str(path), module, "--allow-imports", "allow_imports=True"):
        assert word in text, (word, text)
    assert not marker.exists()


def test_imports_loaded_with_opt_in_from_their_file(tmp_path, plugin):
    """Oracles: the marker (it ran), ``sys.path`` unchanged, the hash of the file's bytes,
    the registered controller usable from the scenario."""
    module, name, file, marker = plugin
    path = _scenario(tmp_path, [module], ["robust", name])
    before = list(sys.path)
    sc = load_scenario(path, allow_imports=True)
    assert sys.path == before
    assert marker.read_text() == "ran"
    digest = hashlib.sha256(file.read_bytes()).hexdigest()
    assert sc.plugins == (Plugin(module, file.resolve(), digest),)
    assert sc.controller(name).gains == sc.gains
    # the folder is not on the import path: the module is not importable by its own name
    assert importlib.util.find_spec(module) is None
    # a second load runs nothing again (same bytes, same module)
    marker.unlink()
    assert load_scenario(path, allow_imports=True).plugins == sc.plugins
    assert not marker.exists()


def test_check_never_runs_plugins(tmp_path, plugin):
    """Oracle: the marker stays absent through a check load, ``Scenario.check()`` and the
    CLI's ``scenario --check`` (refused or checked, never run)."""
    module, name, file, marker = plugin
    path = _scenario(tmp_path, [module], ["robust", name])
    sc = load_scenario(path, allow_imports=True, run_plugins=False)
    assert sc.unverified == (name,)
    assert sc.plugins[0].sha256 == hashlib.sha256(file.read_bytes()).hexdigest()
    sc.check()
    code = main(["scenario", "--check", str(path)])
    assert code in (0, 2)
    assert not marker.exists()


def test_a_file_beside_a_scenario_shadows_nothing(tmp_path):
    """Regression (issue 13): the scenario's folder was put first on ``sys.path``, so a
    ``xarray.py`` beside it ran at a later ``--format nc``."""
    tag = uuid.uuid4().hex[:10]
    (tmp_path / f"shadow_{tag}.py").write_text("raise SystemExit('must not run')\n")
    path = tmp_path / "s.toml"
    path.write_text(BASE_TEXT)
    before = list(sys.path)
    load_scenario(path, allow_imports=True)
    assert sys.path == before
    assert importlib.util.find_spec(f"shadow_{tag}") is None


@pytest.mark.parametrize("name, words", [
    ("../x", ("'../x'", "not a module name")),
    ("x.py", ("'x.py'", "not a module name")),
    ("", ("''", "not a module name")),
    ("1abc", ("'1abc'", "not a module name")),
    ("class", ("'class'", "not a module name")),
    ("nosuchpkg_h2.sub", ("'nosuchpkg_h2.sub'", "not found")),
    ("nosuchmod_h2", ("'nosuchmod_h2'", "not found")),
], ids=["dotdot", "file-name", "empty", "digit", "keyword", "dotted-missing", "missing"])
def test_bad_import_names_are_one_line(tmp_path, name, words):
    """Oracle: the boundary contract — one line, the file and the name, no traceback (the
    old loader gave a TypeError traceback for ``"../x"``)."""
    path = _scenario(tmp_path, [name])
    with pytest.raises(MobmanInputError) as info:
        load_scenario(path, allow_imports=True)
    text = _one_line(str(info.value))
    assert text.startswith(str(path))
    for w in words:
        assert w in text, (w, text)


def test_a_failing_plugin_is_one_line(tmp_path):
    """Oracle: the contract — the module, its file and the plug-in's own error, one line."""
    tag = uuid.uuid4().hex[:10]
    (tmp_path / f"broken_{tag}.py").write_text("raise RuntimeError('no luck\\nsecond line')\n")
    path = _scenario(tmp_path, [f"broken_{tag}"])
    with pytest.raises(MobmanInputError) as info:
        load_scenario(path, allow_imports=True)
    text = _one_line(str(info.value))
    assert f"broken_{tag}" in text and "RuntimeError: no luck" in text
    assert f"broken_{tag}" not in " ".join(sys.modules)


def test_mobman_modules_need_no_opt_in(tmp_path):
    """mobman's own modules are the installed library, not plug-ins: accepted and not
    recorded (``docs/smooth_adaptive_scenario.toml`` imports one)."""
    path = _scenario(tmp_path, ["mobman.controllers.smooth_adaptive"])
    sc = load_scenario(path)
    assert sc.plugins == ()


def test_a_changed_plugin_is_refused_when_run_again(tmp_path, plugin):
    """Oracle: the recorded SHA-256 — a worker process (here: unpickling with the module
    forgotten) refuses a file that changed after the scenario was loaded."""
    module, name, file, _ = plugin
    sc = load_scenario(_scenario(tmp_path, [module], ["robust", name]), allow_imports=True)
    again = pickle.loads(pickle.dumps(sc))  # same bytes: loads, nothing runs twice
    assert again.controllers == sc.controllers
    file.write_text(file.read_text() + "# changed\n")
    with pytest.raises(MobmanInputError, match="changed since the scenario was loaded"):
        pickle.loads(pickle.dumps(sc))


def test_plugins_reach_worker_processes(tmp_path, plugin):
    """Oracle: the same run in one process and in a pool of two workers (each worker
    loads the plug-in from its recorded file) gives the same torques."""
    from mobman.runner import run_scenario

    module, name, _, _ = plugin
    sc = load_scenario(_scenario(tmp_path, [module], ["robust", name], horizon=0.1),
                       allow_imports=True)
    pooled = run_scenario(sc, variants=["inertia_floor"], jobs=2, backend="numpy")
    alone = run_scenario(sc, variants=["inertia_floor"], jobs=1, backend="numpy")
    for key in alone:
        np.testing.assert_array_equal(pooled[key].tau, alone[key].tau)
    np.testing.assert_array_equal(pooled[(name, "inertia_floor")].tau,
                                  pooled[("robust", "inertia_floor")].tau)


def test_missing_plant_actual_is_an_error():
    """Regression (issue 13): a scenario without ``[plant.actual]`` silently ran the
    nominal robot as the plant."""
    data = tomllib.loads(BASE_TEXT)
    del data["plant"]["actual"]
    with pytest.raises(MobmanInputError) as info:
        parse_scenario(data, "s.toml")
    text = _one_line(str(info.value))
    assert text == f"s.toml: {NO_ACTUAL}"
    assert "plant.actual" in text and 'actual = "nominal"' in text


def test_actual_nominal_runs_the_nominal_robot():
    """Oracle: the scenario's own ``[nominal]`` table is the plant's (constant) schedule."""
    data = tomllib.loads(BASE_TEXT)
    data["plant"]["actual"] = "nominal"
    data["nominal"]["m0"] = 45.0
    sc = parse_scenario(data, "s.toml")
    for v in sc.variants:
        sched = sc.schedule(v)
        assert not sched.varying
        assert sched.base == sc.nominal
        assert sched.floors == dict(sc.variant(v).floors)
    data["plant"]["actual"] = "nominl"
    with pytest.raises(MobmanInputError, match=r"plant.actual must be a table \[plant.actual\] or"):
        parse_scenario(data, "s.toml")


def test_a_package_folder_plugin_with_a_submodule(tmp_path):
    """A plug-in may be a folder ``name/`` beside the scenario; its relative imports work
    (its own folder is its package path), ``sys.path`` stays as it was."""
    tag = uuid.uuid4().hex[:10]
    folder = tmp_path / f"pkg_{tag}"
    folder.mkdir()
    marker = tmp_path / "marker.txt"
    (folder / "helper.py").write_text(f"NAME = 'ctrl_{tag}'\n")
    (folder / "__init__.py").write_text(
        "from .helper import NAME\n" + PLUGIN.format(marker=str(marker), name=f"ctrl_{tag}"))
    before = list(sys.path)
    sc = load_scenario(_scenario(tmp_path, [f"pkg_{tag}"], ["robust", f"ctrl_{tag}"]),
                       allow_imports=True)
    assert sys.path == before and marker.exists()
    assert sc.plugins[0].path == (folder / "__init__.py").resolve()
    assert sys.modules[sc.plugins[0].module_name].NAME == f"ctrl_{tag}"


def test_a_plugin_plant_is_left_unverified_by_a_check(tmp_path):
    """A check loads a scenario whose plant comes from a plug-in without running it (the
    plant is reported unverified); with the opt-in the plant is built."""
    tag = uuid.uuid4().hex[:10]
    marker = tmp_path / "marker.txt"
    (tmp_path / f"plant_{tag}.py").write_text(
        "import dataclasses\nfrom pathlib import Path\n"
        "from mobman.registry import PLANTS, register_plant\n"
        f"Path({str(marker)!r}).write_text('ran')\n"
        f"register_plant(dataclasses.replace(PLANTS['paper'], name='plant_{tag}',\n"
        "                                    compiled=None))\n")
    path = _scenario(tmp_path, [f"plant_{tag}"])
    path.write_text(path.read_text().replace('model = "paper"', f'model = "plant_{tag}"', 1))
    sc = load_scenario(path, run_plugins=False)
    assert sc.unverified == (f"plant_{tag}",)
    sc.check()
    assert not marker.exists()
    sc = load_scenario(path, allow_imports=True)
    assert marker.exists() and sc.unverified == ()
    sc.check()
    sc.plant("inertia_floor")  # built by the plug-in's registration
