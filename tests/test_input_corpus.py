"""A corpus of bad input: every case must be refused *before any work* with one line that
names the field, what was expected and what was given (issue 8, item 2; style pattern 5).

Three kinds of input:

* scenario TOML (``parse_scenario`` on the packaged paper scenario with one change, or
  ``load_scenario`` on a file): a :class:`MobmanInputError` whose one-line message starts
  with the file name and names the field;
* the command line (``mobman ...``): exit code 2 and exactly one line on stderr, no
  traceback;
* the Python API: a :class:`MobmanInputError` naming the argument.

Oracle of every case: the contract of the public boundary (the README: "bad values are
rejected with one line that names the field (exit code 2)"). Each case lists the words
the message must contain; the comment beside it is the message we expect, in full.

Cases that could start real work when a check is missing (absurd horizons or steps) run
in a subprocess with a time and memory limit, so that a missing check fails the test
instead of hanging the suite.
"""

from __future__ import annotations

import copy
import math
import subprocess
import sys
import textwrap
import tomllib
from importlib import resources

import numpy as np
import pytest

import mobman as mm
from mobman.cli import main
from mobman.errors import MobmanInputError
from mobman.scenario import load_scenario, parse_scenario

BASE_TEXT = resources.files("mobman.scenarios").joinpath("peng2014.toml").read_text()
BASE = tomllib.loads(BASE_TEXT)


def _one_line(text: str) -> str:
    text = text.rstrip("\n")
    assert "\n" not in text, f"more than one line: {text!r}"
    assert "Traceback" not in text
    return text


def _has(text: str, words: tuple[str, ...]) -> None:
    low = text.lower()
    missing = [w for w in words if w.lower() not in low]
    assert not missing, f"message {text!r} lacks {missing}"


def _set(data: dict, path: str, value) -> dict:
    out = copy.deepcopy(data)
    node = out
    keys = path.split(".")
    for k in keys[:-1]:
        node = node.setdefault(k, {})
    node[keys[-1]] = value
    return out


def _drop(data: dict, path: str) -> dict:
    out = copy.deepcopy(data)
    node = out
    keys = path.split(".")
    for k in keys[:-1]:
        node = node[k]
    del node[keys[-1]]
    return out


def _variant(name: str) -> dict:
    """The paper scenario with one more variant called ``name`` (keys may hold dots)."""
    out = copy.deepcopy(BASE)
    out["variants"][name] = {"description": "x"}
    return out


# --- scenario data: one change to the paper scenario --------------------------------------

SCENARIO_CASES = [
    # booleans where numbers belong: "s.toml: horizon_s: must be a number, got true (a boolean)"
    ("bool-horizon", _set(BASE, "horizon_s", True), ("horizon_s", "true")),
    ("bool-control-period", _set(BASE, "control_period_s", False), ("control_period_s", "false")),
    ("bool-plant-dt", _set(BASE, "plant.dt_s", True), ("plant.dt_s", "true")),
    ("bool-actual-m0", _set(BASE, "plant.actual.m0", True), ("plant.actual.m0", "true")),
    ("bool-nominal-I2", _set(BASE, "nominal.I2", False), ("nominal.I2", "false")),
    ("bool-gain-k1", _set(BASE, "controller.gains.k1", True), ("controller.gains.k1", "true")),
    ("bool-in-kappa1", _set(BASE, "controller.gains.kappa1", [True, 50.0]),
     ("controller.gains.kappa1", "true")),
    ("bool-in-initial-q", _set(BASE, "initial.q", [3.0, 1.0, False, 0.5, 0.5]),
     ("initial.q", "false")),
    ("bool-in-disturbance", _set(BASE, "disturbance.amplitude", [-1.0, 3.0, -2.0, 1.0, True]),
     ("disturbance.amplitude", "true")),
    ("bool-boundary-layer", _set(BASE, "controller.gains.boundary_layer", True),
     ("controller.gains.boundary_layer", "true")),
    ("bool-floor", _set(BASE, "variants.inertia_floor.floors", {"I2": True}),
     ("variants.inertia_floor.floors", "true")),
    ("bool-ref-v", _set(BASE, "reference.platform.v", {"mean": True}),
     ("reference.platform.v", "true")),
    # strings where numbers belong: "s.toml: nominal.d: must be a number, got '0.3' (a string)"
    ("str-horizon", _set(BASE, "horizon_s", "20"), ("horizon_s", "'20'")),
    ("str-nominal-d", _set(BASE, "nominal.d", "0.3"), ("nominal.d", "'0.3'")),
    ("str-plant-dt", _set(BASE, "plant.dt_s", "0.005"), ("plant.dt_s", "'0.005'")),
    ("str-kappa1", _set(BASE, "controller.gains.kappa1", "50"),
     ("controller.gains.kappa1", "'50'")),
    ("str-in-initial-q", _set(BASE, "initial.q", [3.0, 1.0, "0", 0.5, 0.5]), ("initial.q", "'0'")),
    ("str-ref-x0", _set(BASE, "reference.platform.x0", "2"), ("reference.platform.x0", "'2'")),
    ("str-arm-rate", _set(BASE, "reference.arm.rate", [1.0, "1"]), ("reference.arm.rate", "'1'")),
    ("str-varying-amplitude", _set(BASE, "plant.actual.varying.m2.amplitude", "2"),
     ("plant.actual.varying.m2.amplitude", "'2'")),
    ("str-variant-period", _set(BASE, "variants.fast_control.control_period_s", "0.001"),
     ("variants.fast_control.control_period_s", "'0.001'")),
    # "s.toml: mode: must be one of ['zoh', 'continuous'], got 1"
    ("int-mode", _set(BASE, "mode", 1), ("mode", "1")),
    # missing sections: "s.toml: missing section [plant]"
    ("missing-plant", _drop(BASE, "plant"), ("plant",)),
    ("missing-nominal", _drop(BASE, "nominal"), ("nominal",)),
    ("missing-controller", _drop(BASE, "controller"), ("controller",)),
    ("missing-initial", _drop(BASE, "initial"), ("initial",)),
    ("missing-reference", _drop(BASE, "reference"), ("reference",)),
    # "s.toml: controller.names: duplicate controller names ['robust']"
    ("duplicate-controllers",
     _set(BASE, "controller.names", ["robust", "robust_adaptive", "robust"]),
     ("controller.names", "robust")),
    # "s.toml: controller.names: must name at least one controller, got []"
    ("no-controllers", _set(BASE, "controller.names", []), ("controller.names",)),
    # "s.toml: controller.names: unknown controller 'pid'; expected one of [...]"
    ("unknown-controller", _set(BASE, "controller.names", ["pid"]), ("controller.names", "pid")),
    # variant names that cannot be file names:
    # "s.toml: variants: 'a/b' cannot be part of a file name (no '/', ...)"
    ("variant-slash", _variant("a/b"), ("variants", "a/b")),
    ("variant-dotdot", _variant(".."), ("variants", "'..'")),
    ("variant-empty", _variant(""), ("variants", "''")),
    ("variant-nul", _variant("a\x00b"), ("variants",)),
    ("variant-backslash", _variant("a\\b"), ("variants",)),
    ("variant-too-long", _variant("v" * 300), ("variants", "file name")),
    # cross-field checks at load time:
    # "s.toml: variants.fast_control: control_period_s 0.0015 s must be a whole multiple of
    # dt_s 0.001 s"
    ("variant-period-not-multiple", _set(BASE, "variants.fast_control.control_period_s", 0.0015),
     ("variants.fast_control", "0.0015", "0.001")),
    # "s.toml: control_period_s 0.0075 s must be a whole multiple of plant.dt_s 0.005 s"
    ("period-not-multiple", _set(BASE, "control_period_s", 0.0075),
     ("control_period_s", "0.0075", "0.005")),
    # "s.toml: horizon_s 20.005 s must be a whole multiple of control_period_s 0.01 s"
    ("horizon-not-multiple", _set(BASE, "horizon_s", 20.005), ("horizon_s", "20.005")),
    # "s.toml: default_variant 'nope' must name one of the variants [...]"
    ("unknown-default-variant", _set(BASE, "default_variant", "nope"), ("default_variant", "nope")),
    # "s.toml: nominal.r (drive-wheel radius) must be >= 1e-06 m, got 1e-300"
    ("tiny-wheel-radius-nominal", _set(BASE, "nominal.r", 1e-300), ("nominal.r", "1e-300")),
    ("tiny-wheel-radius-actual", _set(BASE, "plant.actual.r", 1e-300),
     ("plant.actual.r", "1e-300")),
    # "s.toml: plant.actual.varying.I2.omega: must be a finite number, got inf"
    ("inf-varying", _set(BASE, "plant.actual.varying.I2.omega", math.inf),
     ("plant.actual.varying.I2.omega", "inf")),
    ("nan-heading", _set(BASE, "reference.platform.phi0_deg", math.nan),
     ("reference.platform.phi0_deg", "nan")),
    # "s.toml: unknown key 'controller.gain' (did you mean 'gains'?)"
    ("unknown-section-key", _set(BASE, "controller.gain", {"k1": 1.0}), ("controller.gain",)),
]


@pytest.mark.parametrize("data, words", [c[1:] for c in SCENARIO_CASES],
                         ids=[c[0] for c in SCENARIO_CASES])
def test_bad_scenario_data_is_one_line_naming_the_field(data, words):
    """Oracle: the boundary contract — one line, the file name first, then the field."""
    with pytest.raises(MobmanInputError) as info:
        parse_scenario(data, "s.toml")
    text = _one_line(str(info.value))
    assert text.startswith("s.toml")
    _has(text, words)


# --- scenario files ---------------------------------------------------------------------

FILE_CASES = [
    # "s.toml: the scenario is empty; expected the sections ['plant', 'nominal', ...]"
    ("empty-file", b"", ("empty",)),
    ("comments-only", b"# nothing but a comment\n\n", ("empty",)),
    ("whitespace-only", b"   \n\t\n", ("empty",)),
    # "s.toml: not UTF-8 text (invalid byte 0xff at offset 0); a scenario is a TOML text file"
    ("binary", b"\xff\xfe\x00\x01PNG\x89\x00", ("utf-8",)),
    ("latin1", BASE_TEXT.replace("Peng, Yu", "P\u00e9ng, Yu").encode("latin-1"), ("utf-8",)),
    # "s.toml: not valid TOML: Expected '=' after a key ... (line 1, column 6)"
    ("invalid-toml", b"m0 = = 3\n", ("toml",)),
    # "s.toml: not valid TOML: Cannot declare ('plant',) twice (line ...)"
    ("duplicate-table", (BASE_TEXT + "\n[plant]\nmodel = \"paper\"\n").encode(), ("toml",)),
]


@pytest.mark.parametrize("raw, words", [c[1:] for c in FILE_CASES], ids=[c[0] for c in FILE_CASES])
def test_bad_scenario_file_is_one_line(tmp_path, raw, words):
    """Oracle: the boundary contract for files that are not a scenario at all."""
    path = tmp_path / "s.toml"
    path.write_bytes(raw)
    with pytest.raises(MobmanInputError) as info:
        load_scenario(path)
    text = _one_line(str(info.value))
    assert "s.toml" in text
    _has(text, words)


def test_scenario_path_that_is_a_folder(tmp_path):
    """Oracle: the boundary contract — "scenario file '<dir>' is a directory, expected a
    TOML file"."""
    with pytest.raises(MobmanInputError) as info:
        load_scenario(tmp_path)
    _has(_one_line(str(info.value)), ("directory",))


# --- the command line -------------------------------------------------------------------


def _small_scenario(tmp_path, **changes) -> str:
    """The paper scenario cut to 0.02 s and one controller (cheap even if a check is missing)."""
    text = BASE_TEXT.replace("horizon_s = 20.0", "horizon_s = 0.02")
    text = text.replace('names = ["computed_torque", "robust", "robust_adaptive"]',
                        'names = ["robust"]')
    for old, new in changes.items():
        assert old in text, old
        text = text.replace(old, new, 1)
    path = tmp_path / "small.toml"
    path.write_text(text)
    return str(path)


def _cli(capsys, args: list[str]) -> tuple[int, str]:
    code = main(args)
    err = capsys.readouterr().err
    return code, err


def _cli_cases(tmp_path):
    regular = tmp_path / "a_file.txt"
    regular.write_text("not a folder")
    small = _small_scenario(tmp_path)
    empty = tmp_path / "empty.toml"
    empty.write_text("")
    binary = tmp_path / "binary.toml"
    binary.write_bytes(b"\x89PNG\r\n\x1a\n\x00\xff")
    dup = tmp_path / "dup.toml"
    dup.write_text(BASE_TEXT.replace('names = ["computed_torque", "robust", "robust_adaptive"]',
                                     'names = ["robust", "robust"]'))
    period = tmp_path / "period.toml"
    period.write_text(BASE_TEXT.replace("control_period_s = 0.001", "control_period_s = 0.0015"))
    return {
        # "mobman: error: --out 'a_file.txt' is an existing file, expected a folder"
        "run-out-is-file": (["run", small, "--out", str(regular), "--quiet", "--jobs", "1"],
                            ("--out", "file")),
        # "mobman: error: argument --out: must name a folder, got an empty path"
        "run-out-empty": (["run", small, "--out", "", "--quiet"], ("--out", "empty")),
        "run-out-blank": (["run", small, "--out", "   ", "--quiet"], ("--out", "empty")),
        # "mobman: error: --out '.../a_file.txt/sub' cannot be created: 'a_file.txt' is a file"
        "run-out-under-file": (["run", small, "--out", str(regular / "sub"), "--quiet",
                                "--jobs", "1"], ("--out",)),
        "reproduce-out-is-file": (["reproduce", "--out", str(regular), "--quiet",
                                   "--horizon", "0.02"], ("--out", "file")),
        "plants-out-is-file": (["plants", "--out", str(regular), "--horizon", "0.02",
                                "--plant", "paper"], ("--out", "file")),
        # "mobman: error: small.toml: the scenario is empty; expected the sections [...]"
        "run-empty-file": (["run", str(empty), "--out", str(tmp_path / "o1"), "--quiet"],
                           ("empty",)),
        "run-binary-file": (["run", str(binary), "--out", str(tmp_path / "o2"), "--quiet"],
                            ("utf-8",)),
        "run-missing-file": (["run", str(tmp_path / "none.toml"), "--out", str(tmp_path / "o3")],
                             ("none.toml",)),
        "check-duplicate-names": (["scenario", "--check", str(dup)],
                                  ("controller.names", "robust")),
        "check-variant-period": (["scenario", "--check", str(period)], ("fast_control", "0.0015")),
        "run-variant-period": (["run", str(period), "--out", str(tmp_path / "o4"), "--quiet"],
                               ("fast_control", "0.0015")),
        # "mobman: error: --variant 'nope' is not a variant of small.toml; expected one of [...]"
        "run-unknown-variant": (["run", small, "--out", str(tmp_path / "o5"), "--variant",
                                 "nope", "--quiet"], ("--variant", "nope")),
        # "mobman: error: argument --horizon: --horizon must be a number of seconds > 0, got 'true'"
        "run-horizon-word": (["run", small, "--out", str(tmp_path / "o6"), "--horizon", "true"],
                             ("--horizon", "true")),
        "run-horizon-nan": (["run", small, "--out", str(tmp_path / "o7"), "--horizon", "nan"],
                            ("--horizon", "nan")),
        # "mobman: error: --horizon 0.015 s must be a whole multiple of the control period 0.01 s"
        "run-horizon-not-multiple": (["run", small, "--out", str(tmp_path / "o8"),
                                      "--horizon", "0.015", "--quiet"], ("horizon", "0.015")),
        "run-jobs-zero": (["run", small, "--out", str(tmp_path / "o9"), "--jobs", "0"],
                          ("--jobs", "0")),
        "run-jobs-word": (["run", small, "--out", str(tmp_path / "o10"), "--jobs", "two"],
                          ("--jobs", "two")),
        "run-unknown-plant": (["run", small, "--out", str(tmp_path / "o11"), "--plant", "gazebo"],
                              ("--plant", "gazebo")),
        "unknown-command": (["simulate"], ("simulate",)),
    }


CLI_IDS = ["run-out-is-file", "run-out-empty", "run-out-blank", "run-out-under-file",
           "reproduce-out-is-file", "plants-out-is-file", "run-empty-file", "run-binary-file",
           "run-missing-file", "check-duplicate-names", "check-variant-period",
           "run-variant-period", "run-unknown-variant", "run-horizon-word", "run-horizon-nan",
           "run-horizon-not-multiple", "run-jobs-zero", "run-jobs-word", "run-unknown-plant",
           "unknown-command"]


@pytest.mark.parametrize("case", CLI_IDS)
def test_cli_bad_input_exit_2_one_line(tmp_path, capsys, case):
    """Oracle: the CLI contract — exit code 2, one stderr line naming the option or field,
    nothing written (the output folder is checked before simulating)."""
    args, words = _cli_cases(tmp_path)[case]
    before = sorted(p.name for p in tmp_path.iterdir())
    try:
        code = main(args)
    except SystemExit as exc:  # argparse errors leave through SystemExit(2)
        code = exc.code
    err = capsys.readouterr().err
    assert code == 2, (code, err)
    _has(_one_line(err), words)
    assert sorted(p.name for p in tmp_path.iterdir()) == before, "a refused command wrote files"


# --- absurd runs: refused with the step count and the memory, before any allocation --------

_ISOLATED = """
import resource, sys
resource.setrlimit(resource.RLIMIT_AS, (6 << 30, 6 << 30))
import numpy as np
import mobman as mm
from mobman.errors import MobmanInputError
sc = mm.paper_scenario()
try:
{body}
except MobmanInputError as exc:
    print("MobmanInputError: " + str(exc))
    raise SystemExit(0)
except MemoryError:
    print("MemoryError")
    raise SystemExit(3)
print("no error")
raise SystemExit(1)
"""


def _isolated(body: str, timeout: float = 120.0) -> str:
    code = _ISOLATED.format(body=textwrap.indent(textwrap.dedent(body), "    "))
    try:
        proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                              timeout=timeout, check=False)
    except subprocess.TimeoutExpired:
        pytest.fail(f"not refused within {timeout} s: the run started")
    assert proc.returncode == 0, (proc.returncode, proc.stdout[-500:], proc.stderr[-1500:])
    return _one_line(proc.stdout.strip().removeprefix("MobmanInputError: "))


def _cli_isolated(args: list[str], timeout: float = 120.0) -> str:
    code = ("import resource, sys\nresource.setrlimit(resource.RLIMIT_AS, (6 << 30, 6 << 30))\n"
            "from mobman.cli import main\nraise SystemExit(main(sys.argv[1:]))\n")
    try:
        proc = subprocess.run([sys.executable, "-c", code, *args], capture_output=True,
                              text=True, timeout=timeout, check=False)
    except subprocess.TimeoutExpired:
        pytest.fail(f"mobman {' '.join(args)}: not refused within {timeout} s: the run started")
    assert proc.returncode == 2, (proc.returncode, proc.stderr[-1500:])
    return _one_line(proc.stderr)


def _assert_steps_and_memory(text: str, field: str) -> None:
    _has(text, (field, "steps"))
    units = ("GB", "TB", "PB", "GiB", "TiB", "PiB", "MB", "bytes")
    assert any(unit in text for unit in units), text


def test_api_absurd_horizon_refused_with_steps_and_memory():
    """``simulate(horizon=1e9)``: "horizon 1e+09 s at control period 0.01 s is 1e+11 control
    steps; recording them needs about 7e+03 GB; refused (use record='metrics' or a shorter
    horizon)"."""
    text = _isolated("mm.simulate(sc.plant('inertia_floor'), sc.controller('robust'), "
                     "sc.reference(), sc.x0(), horizon=1e9)")
    _assert_steps_and_memory(text, "horizon")


def test_api_absurd_horizon_refused_even_without_recording():
    """``record="metrics"`` allocates nothing per step, but 1e11 steps would still take
    years: "horizon 1e+09 s is 1e+11 control steps (2e+11 plant steps); refused"."""
    text = _isolated("mm.simulate(sc.plant('inertia_floor'), sc.controller('robust'), "
                     "sc.reference(), sc.x0(), "
                     "horizon=1e9, record='metrics')")
    _has(text, ("horizon", "steps"))


def test_api_absurd_plant_step_refused_with_steps():
    """A plant step of 1e-7 s: "plant dt 1e-07 s gives 1e+05 RK4 steps per control period,
    2e+08 for the 20 s horizon; refused"."""
    text = _isolated("mm.simulate(mm.paper_plant(mm.table1_actual(floors={'I2': 0.9}), dt=1e-7), "
                     "sc.controller('robust'), sc.reference(), sc.x0(), horizon=20.0)")
    _has(text, ("dt", "steps"))


def test_scenario_check_refuses_absurd_horizon(tmp_path):
    """``mobman scenario --check`` runs every check ``mobman run`` runs: a 1e9 s horizon is
    refused with the step count and the memory, exit 2, one line."""
    path = tmp_path / "s.toml"
    path.write_text(BASE_TEXT.replace("horizon_s = 20.0", "horizon_s = 1e9"))
    _assert_steps_and_memory(_cli_isolated(["scenario", "--check", str(path)]), "horizon")


def test_cli_run_refuses_absurd_horizon_before_work(tmp_path):
    """``mobman run --horizon 1e9``: exit 2 with the step count and memory, nothing written."""
    path = tmp_path / "s.toml"
    path.write_text(BASE_TEXT)
    out = tmp_path / "out"
    args = ["run", str(path), "--out", str(out), "--horizon", "1e9", "--quiet"]
    _assert_steps_and_memory(_cli_isolated(args),
                             "horizon")
    assert not out.exists()


def test_cli_run_refuses_absurd_plant_step(tmp_path):
    """A scenario with ``plant.dt_s = 1e-7``: exit 2, one line with the step count."""
    path = tmp_path / "s.toml"
    path.write_text(BASE_TEXT.replace("dt_s = 0.005", "dt_s = 1e-7", 1))
    text = _cli_isolated(["run", str(path), "--out", str(tmp_path / "out"), "--quiet",
                          "--variant", "inertia_floor"])
    _has(text, ("dt", "steps"))


def test_cli_reproduce_refuses_absurd_horizon(tmp_path):
    """``mobman reproduce --horizon 1e9``: exit 2 with the step count and memory."""
    args = ["reproduce", "--out", str(tmp_path / "r"), "--horizon", "1e9", "--quiet"]
    _assert_steps_and_memory(_cli_isolated(args),
                             "horizon")


# --- the Python API ---------------------------------------------------------------------


@pytest.fixture(scope="module")
def parts():
    sc = mm.paper_scenario()
    return sc.plant("inertia_floor"), sc.controller("robust"), sc.reference(), sc.x0()


def _short(parts, **kw):
    plant, ctrl, ref, x0 = parts
    args = {"plant": plant, "controller": ctrl, "reference": ref, "x0": x0}
    args.update({k: v for k, v in kw.items() if k in args})
    opts = {"horizon": 0.02}
    opts.update({k: v for k, v in kw.items() if k not in args})
    return mm.simulate(args["plant"], args["controller"], args["reference"], args["x0"], **opts)


API_CASES = [
    # "plant and controller are swapped: simulate(plant, controller, reference, x0, ...)"
    ("swapped-plant-controller", lambda P: mm.simulate(P[1], P[0], P[2], P[3], horizon=0.02),
     ("plant", "controller")),
    # "reference must be a mobman.Reference, got str 'line'"
    ("reference-string", lambda P: _short(P, reference="line"), ("reference",)),
    ("reference-swapped", lambda P: mm.simulate(P[0], P[1], P[3], P[2], horizon=0.02),
     ("reference",)),
    # "x0 must be an array of shape (9,) or (nbatch, 9), got 'abc'"
    ("x0-string", lambda P: _short(P, x0="abc"), ("x0", "abc")),
    ("x0-strings", lambda P: _short(P, x0=["a"] * 9), ("x0",)),
    ("x0-none", lambda P: _short(P, x0=None), ("x0", "none")),
    ("x0-bools", lambda P: _short(P, x0=[True] * 9), ("x0",)),
    # "x0 must hold at least one sample, got shape (0, 9)"
    ("zero-length-batch", lambda P: _short(P, x0=np.zeros((0, 9))), ("x0", "(0, 9)")),
    ("x0-wrong-width", lambda P: _short(P, x0=np.zeros((3, 7))), ("x0", "(3, 7)")),
    ("x0-nan", lambda P: _short(P, x0=np.full(9, np.nan)), ("x0", "finite")),
    # "horizon must be a number of seconds > 0, got '20' (a string)"
    ("horizon-string", lambda P: _short(P, horizon="20"), ("horizon", "'20'")),
    ("horizon-bool", lambda P: _short(P, horizon=True), ("horizon", "true")),
    ("horizon-negative", lambda P: _short(P, horizon=-1.0), ("horizon", "-1")),
    ("control-period-bool", lambda P: _short(P, control_period=True), ("control_period", "true")),
    ("control-period-string", lambda P: _short(P, control_period="0.01"),
     ("control_period", "'0.01'")),
    # "mode must be 'zoh' or 'continuous', got 'ZOH'"
    ("mode-case", lambda P: _short(P, mode="ZOH"), ("mode", "ZOH")),
    ("labels-count", lambda P: _short(P, labels=["a", "b"]), ("labels", "2")),
    # "params.r (drive-wheel radius) must be >= 1e-06 m, got 1e-300"
    ("params-tiny-r", lambda P: mm.RobotParams(r=1e-300), ("r", "1e-300")),
    ("params-bool", lambda P: mm.RobotParams(m0=True), ("m0", "true")),
    ("params-string", lambda P: mm.RobotParams(m0="40"), ("m0", "'40'")),
    ("params-unknown", lambda P: mm.TABLE1_NOMINAL.replace(mass=3.0), ("mass",)),
    # "gains.k1 must be a number > 0, got True"
    ("gains-bool", lambda P: mm.ControllerGains(k1=True), ("k1", "true")),
    ("gains-string-matrix", lambda P: mm.ControllerGains(kappa1="50"), ("kappa1",)),
    ("gains-tracking", lambda P: mm.ControllerGains(tracking="AXLE"), ("tracking", "AXLE")),
    ("gains-unknown", lambda P: mm.ControllerGains().replace(kappa3=1.0), ("kappa3",)),
    # "v_r must be a finite number (m/s), got '0.5'"
    ("circle-string-speed", lambda P: mm.circle("0.5", 2.5), ("v_r", "'0.5'")),
    ("circle-bool-radius", lambda P: mm.circle(0.5, True), ("radius", "true")),
    ("circle-zero-radius", lambda P: mm.circle(0.5, 0.0), ("radius",)),
    ("eight-string-period", lambda P: mm.figure_eight(0.5, period="20"), ("period", "'20'")),
    ("signal-bool", lambda P: mm.references.Signal(mean=True), ("mean", "true")),
    # "q0 must be 5 numbers [x, y, phi, theta1, theta2], got ['a', 'a', 'a', 'a', 'a']"
    ("initial-state-strings", lambda P: mm.initial_state(["a"] * 5), ("q0",)),
    ("initial-state-short", lambda P: mm.initial_state([0.0, 1.0]), ("q0",)),
    ("plant-dt-zero", lambda P: mm.paper_plant(mm.TABLE1_NOMINAL, dt=0.0), ("dt", "0")),
    ("plant-dt-string", lambda P: mm.paper_plant(mm.TABLE1_NOMINAL, dt="0.005"), ("dt", "'0.005'")),
    ("plant-params-string", lambda P: mm.paper_plant("table1"), ("params",)),
    ("load-scenario-empty-path", lambda P: mm.load_scenario(""), ("path",)),
]


@pytest.mark.parametrize("call, words", [c[1:] for c in API_CASES], ids=[c[0] for c in API_CASES])
def test_api_bad_input_raises_naming_the_argument(parts, call, words):
    """Oracle: the API contract — :class:`MobmanInputError`, one line, naming the argument."""
    with pytest.raises(MobmanInputError) as info:
        call(parts)
    _has(_one_line(str(info.value)), words)


@pytest.fixture(scope="module")
def one_result(parts):
    return _short(parts)


@pytest.mark.parametrize("sample, words", [
    (1, ("sample", "1")),          # "sample must be an integer in [0, 1), got 1"
    (-2, ("sample", "-2")),
    ("0", ("sample", "'0'")),
    (True, ("sample", "true")),
    (0.5, ("sample", "0.5")),
], ids=["past-end", "negative", "string", "bool", "float"])
def test_plot_sample_out_of_range(tmp_path, one_result, sample, words):
    """Oracle: the API contract — ``plot(sample=...)`` outside the batch names ``sample``
    and the valid range, and writes nothing."""
    with pytest.raises(MobmanInputError) as info:
        one_result.plot(tmp_path / "fig.png", sample=sample)
    _has(_one_line(str(info.value)), words)
    assert not (tmp_path / "fig.png").exists()


@pytest.mark.parametrize("index", [5, [0, 3], "0"], ids=["past-end", "list-past-end", "string"])
def test_select_out_of_range(one_result, index):
    """``select(index)`` outside the batch: "index must be sample numbers in [0, 1), got 5"."""
    with pytest.raises(MobmanInputError) as info:
        one_result.select(index)
    _has(_one_line(str(info.value)), ("index",))
