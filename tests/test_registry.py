"""Open registries: a user's controller is one module plus one registration, run from a
scenario file next to the paper's three (docs/own_controller.md)."""

import importlib
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import mobman as mm
from mobman.cli import main
from mobman.errors import MobmanInputError
from mobman.registry import CONTROLLERS, ControllerSpec, register_controller

EXAMPLES = Path(__file__).resolve().parents[1] / "docs" / "examples"


@pytest.fixture
def pd_gravity():
    sys.path.insert(0, str(EXAMPLES))
    try:
        yield importlib.import_module("pd_gravity")
    finally:
        sys.path.remove(str(EXAMPLES))


def test_example_is_short_and_the_doc_shows_it_verbatim():
    """Oracle: the issue's bound (under 60 lines) and the file itself (no drift in the doc)."""
    code = (EXAMPLES / "pd_gravity.py").read_text()
    assert len(code.splitlines()) < 60
    assert code in (EXAMPLES.parent / "own_controller.md").read_text()


def test_pd_gravity_law_against_hand_computation(pd_gravity):
    """Oracle: tau_r = Kp e + Kd e_dot + [0, m2 g l2 sin theta2] written out by hand."""
    nominal = mm.TABLE1_NOMINAL
    gains = pd_gravity.PDGains(kp=(300.0, 200.0), kd=(30.0, 20.0))
    ctrl = mm.make_controller("pd_gravity", nominal, gains)
    x = np.array([[3.0, 1.0, 0.2, 0.5, 0.4, 0.1, 0.05, 0.3, -0.2]])
    ref = mm.Reference()(1.0)
    out = ctrl(1.0, x, ref, np.zeros((1, 0)))
    e = ref[1].q_rd - x[0, 3:5]
    e_dot = ref[1].q_rd_dot - x[0, 7:9]
    grav = np.array([0.0, 4.0 * 9.81 * 0.8 * np.sin(0.4)])
    np.testing.assert_allclose(
        out.tau[0, 2:],
        np.array([300.0, 200.0]) * e + np.array([30.0, 20.0]) * e_dot + grav,
        rtol=1e-13,
    )
    assert set(out.signals) == {"nu_d", "e_arm"}


def test_user_controller_runs_from_a_scenario_file_next_to_the_papers(tmp_path, capsys):
    """Oracle: mobman run writes one metrics row per declared controller; the user's law
    tracks (its x-y error at 12 s is below 3 cm, from above 1 m at the start)."""
    out = tmp_path / "run"
    rc = main(
        [
            "run",
            str(EXAMPLES / "pd_gravity.toml"),
            "--variant",
            "inertia_floor",
            "--horizon",
            "12",
            "--out",
            str(out),
            "--quiet",
            "--format",
            "csv",
            "--backend",
            "numpy",
            "--allow-imports",
        ]
    )
    assert rc == 0, capsys.readouterr().err
    df = pd.read_csv(out / "metrics.csv")
    assert list(df.controller) == ["computed_torque", "robust", "robust_adaptive", "pd_gravity"]
    assert df.success.all()
    ts = pd.read_csv(out / "timeseries_pd_gravity_inertia_floor.csv")
    # one schema for the folder's time series (issue 16): SQL-safe names, a controller
    # column, and the other controllers' columns (the adaptive estimates) empty here
    assert {"nu_d_v_d", "nu_d_omega_d", "e_arm_e_link1", "e_arm_e_link2"} <= set(ts.columns)
    assert set(ts["controller"]) == {"pd_gravity"}
    assert ts[[c for c in ts.columns if c.startswith("Theta")]].isna().all().all()
    last = ts.iloc[-1]
    assert np.hypot(last.x_r - last.x, last.y_r - last.y) < 0.03
    assert (out / "fig_pd_gravity_inertia_floor.png").stat().st_size > 10_000


def test_scenario_rejects_unknown_controller_and_bad_params(tmp_path):
    text = (EXAMPLES / "pd_gravity.toml").read_text()
    bad = tmp_path / "bad.toml"
    bad.write_text(
        text.replace('"robust_adaptive", "pd_gravity"]', '"robust_adaptive", "pd_gravty"]')
    )
    with pytest.raises(
        MobmanInputError, match=r"controller.names: unknown controller 'pd_gravty'; expected one of"
    ):
        mm.load_scenario(bad, allow_imports=True)
    bad.write_text(text.replace("kp = [400.0, 400.0]", 'kp = ["400", 400.0]'))
    (tmp_path / "pd_gravity.py").write_text((EXAMPLES / "pd_gravity.py").read_text())
    with pytest.raises(
        MobmanInputError,
        match=r"controller.params.pd_gravity: kp.0: Input should be a valid number",
    ):
        mm.load_scenario(bad, allow_imports=True)
    bad.write_text(text.replace("kp = [400.0, 400.0]", "kq = [400.0, 400.0]"))
    with pytest.raises(MobmanInputError, match=r"controller.params.pd_gravity: unknown key 'kq'"):
        mm.load_scenario(bad, allow_imports=True)


def test_controller_that_does_not_emit_a_declared_signal_is_stopped_at_once():
    def law(t, x, ref, state, nominal, gains):
        return mm.ControlOutput(np.zeros((x.shape[0], 4)))

    spec = mm.SignalSpec("nu_d", ("v_d", "omega_d"), ("m/s", "rad/s"))
    ctrl = mm.Controller("silent", law, mm.TABLE1_NOMINAL, None, signals=(spec,))
    with pytest.raises(
        MobmanInputError, match=r"controller 'silent' declares signal 'nu_d' but did not return it"
    ):
        mm.simulate(
            mm.paper_plant(mm.TABLE1_NOMINAL),
            ctrl,
            mm.Reference(),
            mm.paper_scenario().x0(),
            horizon=0.1,
        )


def test_registry_lookup_and_duplicates():
    with pytest.raises(
        MobmanInputError,
        match=r"controller must be one of \['computed_torque', 'robust', 'robust_adaptive'",
    ):
        CONTROLLERS["nope"]
    spec = CONTROLLERS["robust"]
    with pytest.raises(MobmanInputError, match="already registered"):
        register_controller(ControllerSpec("robust", lambda n, p: None, type(spec.build().gains)))
    with pytest.raises(MobmanInputError, match="must be a Python identifier"):
        ControllerSpec("my ctrl", lambda n, p: None, type(spec.build().gains))


def test_cli_choices_follow_the_registry():
    """Oracle: the registry is the one list of plants (argparse choices read it)."""
    from mobman.cli import build_parser

    parser = build_parser()
    run = parser._subparsers._group_actions[0].choices["run"]
    plant = next(a for a in run._actions if a.dest == "plant")
    assert list(plant.choices) == mm.PLANTS.names()


def test_figures_do_not_touch_the_global_backend(tmp_path):
    """Regression (issue 6): importing the figures switched the user's matplotlib backend."""
    import subprocess

    code = (
        "import matplotlib; matplotlib.use('svg'); import matplotlib.pyplot as plt;"
        " import mobman as mm;"
        "sc = mm.paper_scenario(); r = mm.simulate(sc.plant('inertia_floor'),"
        " sc.controller('robust'),"
        f" sc.reference(), sc.x0(), horizon=0.2, backend='numpy'); r.plot(r'{tmp_path / 'f.png'}');"
        "assert matplotlib.get_backend() == 'svg', matplotlib.get_backend();"
        " assert plt.get_fignums() == []"
    )
    subprocess.run([sys.executable, "-c", code], check=True)
    assert (tmp_path / "f.png").stat().st_size > 10_000


def test_simulation_layer_does_not_import_reporting():
    """Oracle: the import statements of the core modules (issue 6: no back-arrow from the
    simulation layer to reporting/, not even a lazy one)."""
    import ast

    src = Path(mm.__file__).parent
    core = []
    for name in (
        "simulation",
        "metrics",
        "model",
        "params",
        "references",
        "disturbances",
        "registry",
    ):
        # a module, or a package (a module split into a folder of its own)
        core += (
            [src / f"{name}.py"]
            if (src / f"{name}.py").exists()
            else sorted((src / name).glob("*.py"))
        )
    core += sorted((src / "plants").glob("*.py")) + sorted((src / "controllers").glob("*.py"))
    for path in core:
        for node in ast.walk(ast.parse(path.read_text())):
            names = (
                [a.name for a in node.names]
                if isinstance(node, ast.Import)
                else [node.module or ""]
                if isinstance(node, ast.ImportFrom)
                else []
            )
            assert not any(n.startswith("mobman.reporting") for n in names), (path.name, names)


def _load_beside(path: Path, name: str):
    """Load a plug-in from its file under ``name`` (as the scenario loader does: no
    ``sys.path`` change)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


def test_compiled_example_is_short_and_the_doc_shows_it_verbatim():
    code = (EXAMPLES / "pd_brake.py").read_text()
    assert len(code.splitlines()) < 60
    assert code in (EXAMPLES.parent / "own_controller.md").read_text()


def test_user_controller_with_a_compiled_form_runs_on_numba(tmp_path):
    """Oracle: its own NumPy law (backend="numpy"); the compiled run agrees to 1e-12 and
    takes the compiled path itself (no fallback note), loaded from its file under a
    plug-in's module name; editing the file changes the kernel's cache key."""
    pytest.importorskip("numba")
    from mobman.kernel import _build, forms, unsupported_reason
    from mobman.registry import spec_of

    name = "mobman_plugin_pd_brake_test"
    module = _load_beside(EXAMPLES / "pd_brake.py", name)
    try:
        sc = mm.paper_scenario()
        ctrl = mm.make_controller("pd_brake", sc.nominal, module.BrakeGains(kp=50.0))
        assert spec_of(ctrl).load_compiled() is module.COMPILED
        plant, ref = sc.plant("inertia_floor"), sc.reference()
        assert unsupported_reason(plant, ctrl, ref, "zoh") is None
        fast = mm.simulate(plant, ctrl, ref, sc.x0(), horizon=2.0, backend="numba")
        slow = mm.simulate(plant, ctrl, ref, sc.x0(), horizon=2.0, backend="numpy")
        assert fast.backend == "numba" and fast.backend_note == ""
        for a, b in (
            (fast.x, slow.x),
            (fast.tau, slow.tau),
            (fast.signals["e_arm"], slow.signals["e_arm"]),
        ):
            scale = np.max(np.abs(b), axis=1, keepdims=True)
            assert np.max(np.abs(a - b) / np.maximum(scale, 1e-300)) <= 1e-12
        key = _build._key(module.COMPILED, forms.PAPER_PLANT)
        edited = tmp_path / "pd_brake.py"
        edited.write_text((EXAMPLES / "pd_brake.py").read_text() + "\n# edited\n")
        module.__file__ = str(edited)
        assert _build._key(module.COMPILED, forms.PAPER_PLANT) != key
    finally:
        CONTROLLERS.unregister("pd_brake")
        sys.modules.pop(name, None)
