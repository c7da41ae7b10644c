"""Scenario validation and the command line: every bad input gives one line naming the field."""

import subprocess
import sys
import tomllib
from importlib import resources

import pytest

from mobman.cli import main
from mobman.errors import MobmanInputError
from mobman.scenario import load_scenario, paper_scenario, parse_scenario

PAPER = tomllib.loads(resources.files("mobman.scenarios").joinpath("peng2014.toml").read_text())


def _with(path: str, value):
    import copy

    data = copy.deepcopy(PAPER)
    keys = path.split(".")
    node = data
    for k in keys[:-1]:
        node = node.setdefault(k, {})
    node[keys[-1]] = value
    return data


def test_paper_scenario_is_table1():
    """Oracle: Table 1 and Section 6 of the paper, as restated in spec sections 3-5."""
    sc = paper_scenario()
    assert sc.nominal.m0 == 40.0 and sc.nominal.l2 == 0.8 and sc.nominal.R == 0.15
    p = sc.schedule("faithful")(1.0)
    assert p.m0 == 50.0 and p.m1 == 8.0 and p.l1 == 1.2 and p.l2 == 1.2
    assert sc.control_period("faithful") == 0.01
    assert list(sc.x0()) == [3.0, 1.0, 0.0, 0.5, 0.5, 0.0, 0.0, 0.0, 0.0]
    ref = sc.reference()(0.0)[0]
    assert list(ref.q_vd[:2]) == [2.0, 2.0] and abs(ref.q_vd[2] - 0.7853981633974483) < 1e-15
    td1, td2 = sc.disturbance()(1.0)
    import math

    assert td1 == pytest.approx([-math.sin(1), 3 * math.cos(1), -2 * math.sin(1)])
    assert td2 == pytest.approx([math.sin(1), -math.cos(1)])


@pytest.mark.parametrize(
    "path, value, message",
    [
        ("plant.actual.m0", -5.0, "plant.actual.m0: Input should be greater than 0, got -5.0"),
        ("nominal.m1", float("nan"), "nominal.m1: Input should be a finite number, got nan"),
        ("horizon_s", "long", "horizon_s: Input should be a valid number"),
        (
            "controller.gains.kappa1",
            [50.0, -1.0],
            "controller.gains.kappa1: must be positive definite, got eigenvalues [-1.0, 50.0]",
        ),
        (
            "controller.gains.Gamma2",
            [5.0, 5.0],
            ("controller.gains.Gamma2: must be a 4x4 matrix or its 4 diagonal entries,"
             " got shape (2,)"),
        ),
        ("plant.actual.varying.mass", {"mean": 1.0}, "unknown parameter 'mass'"),
        ("plant.colour", "red", "unknown key 'plant.colour'"),
        (
            "plant.model",
            "gazebo",
            "plant.model: must be one of ['paper', 'symbolic', 'mujoco'], got 'gazebo'",
        ),
        ("initial.q", [1.0, 2.0], "initial.q: List should have at least 5 items"),
        ("default_variant", "nope", "default_variant must name one of the variants"),
    ],
)
def test_bad_scenarios_rejected_with_field(path, value, message):
    """Oracle: style pattern 5 — the message names the field and what was expected."""
    with pytest.raises(MobmanInputError) as info:
        parse_scenario(_with(path, value), "s.toml")
    text = str(info.value)
    assert message in text
    assert "\n" not in text
    assert text.startswith("s.toml")


def _write(tmp_path, text: str):
    path = tmp_path / "s.toml"
    path.write_text(text)
    return path


def test_cli_bad_scenario_exit_2_one_line(tmp_path, capsys):
    """Oracle: exit code 2 and a single stderr line, no traceback (issue item 6)."""
    text = resources.files("mobman.scenarios").joinpath("peng2014.toml").read_text()
    path = _write(tmp_path, text.replace("m0 = 50.0", "m0 = -1.0", 1))
    assert main(["run", str(path), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert (
        err.count("\n") == 1 and "plant.actual.m0: Input should be greater than 0, got -1.0" in err
    )
    assert "Traceback" not in err


def test_cli_invalid_toml_and_missing_file(tmp_path, capsys):
    path = _write(tmp_path, "m0 = = 3\n")
    assert main(["run", str(path), "--out", str(tmp_path / "o")]) == 2
    assert "not valid TOML" in capsys.readouterr().err
    assert main(["run", str(tmp_path / "none.toml"), "--out", str(tmp_path / "o")]) == 2
    assert "cannot be read" in capsys.readouterr().err


def test_cli_bad_argument_in_subprocess(tmp_path):
    """Oracle: the installed entry point — exit 2, one line, no traceback."""
    proc = subprocess.run(
        [sys.executable, "-m", "mobman.cli", "reproduce", "--horizon", "-1"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode == 2
    assert (
        proc.stderr.strip()
        == "mobman: error: argument --horizon: --horizon must be a number of seconds > 0, got '-1'"
    )


def test_cli_run_scenario_file(tmp_path):
    """Oracle: the run writes metrics for every (controller, variant) and the numbers equal
    a direct simulation of the same scenario (one code path)."""
    import pandas as pd

    from mobman.runner import run_scenario

    text = resources.files("mobman.scenarios").joinpath("peng2014.toml").read_text()
    text = text.replace("horizon_s = 20.0", "horizon_s = 1.0")
    text = text.replace(
        'names = ["computed_torque", "robust", "robust_adaptive"]', 'names = ["robust_adaptive"]'
    )
    path = _write(tmp_path, text)
    assert (
        main(
            [
                "run",
                str(path),
                "--out",
                str(tmp_path / "o"),
                "--variant",
                "inertia_floor",
                "--quiet",
                "--jobs",
                "1",
            ]
        )
        == 0
    )
    df = pd.read_csv(tmp_path / "o" / "metrics.csv")
    assert list(df.controller) == ["robust_adaptive"] and list(df.variant) == ["inertia_floor"]
    res = run_scenario(load_scenario(path), variants=["inertia_floor"], jobs=1)[
        ("robust_adaptive", "inertia_floor")
    ]
    from mobman.metrics import rms_xy

    assert df.rms_xy_m.iloc[0] == pytest.approx(float(rms_xy(res)[0]), rel=1e-12)
    assert (tmp_path / "o" / "fig_robust_adaptive_inertia_floor.png").stat().st_size > 10_000


def test_scenario_check_command(tmp_path, capsys):
    path = _write(
        tmp_path, resources.files("mobman.scenarios").joinpath("peng2014.toml").read_text()
    )
    assert main(["scenario", "--check", str(path)]) == 0
    assert "ok (peng2014" in capsys.readouterr().out


def _small_scenario(tmp_path, *, imports: str = ""):
    text = resources.files("mobman.scenarios").joinpath("peng2014.toml").read_text()
    text = text.replace("horizon_s = 20.0", "horizon_s = 0.05")
    text = text.replace(
        'names = ["computed_torque", "robust", "robust_adaptive"]', 'names = ["robust_adaptive"]'
    )
    return _write(tmp_path, imports + text)


def test_run_impossible_out_is_one_line_before_any_simulation(tmp_path, capsys, monkeypatch):
    """Oracle: ``/proc`` takes no new folder; the simulation is never reached (it would raise)."""
    import mobman.commands.reproduce

    def simulate_nothing(*args, **kwargs):
        raise AssertionError("simulated before checking --out")

    monkeypatch.setattr(mobman.commands.reproduce, "run_with_progress", simulate_nothing)
    path = _small_scenario(tmp_path)
    assert main(["run", str(path), "--out", "/proc/x", "--quiet", "--jobs", "1"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--out '/proc/x' cannot be created" in err, err


def test_full_disk_is_one_line_and_leaves_no_temporary(tmp_path, capsys, monkeypatch):
    """Oracle: ``ENOSPC`` raised where every atomic write flushes (``os.fsync`` in
    :mod:`mobman.io`): exit 1, one line naming the cause, no ``.tmp`` left, no traceback."""
    import errno
    import os

    import mobman.io

    def full(fd):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    path = _small_scenario(tmp_path)
    out = tmp_path / "o"
    monkeypatch.setattr(mobman.io.os, "fsync", full)
    code = main(
        [
            "run",
            str(path),
            "--out",
            str(out),
            "--quiet",
            "--jobs",
            "1",
            "--format",
            "csv",
            "--variant",
            "inertia_floor",
        ]
    )
    monkeypatch.undo()
    err = capsys.readouterr().err
    assert code == 1 and err.count("\n") == 1 and "No space left on device" in err, err
    assert not [p.name for p in out.iterdir() if p.name.endswith(".tmp")]


def test_scenario_imports_need_allow_imports(tmp_path, capsys):
    """Oracle: a marker file the imported module would write; the refusal names the option."""
    marker = tmp_path / "ran"
    (tmp_path / "h3_cli_plugin.py").write_text(f"open({str(marker)!r}, 'w').close()\n")
    path = _small_scenario(tmp_path, imports='imports = ["h3_cli_plugin"]\n')
    assert main(["run", str(path), "--out", str(tmp_path / "o"), "--quiet", "--jobs", "1"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--allow-imports" in err, err
    assert main(["scenario", "--check", str(path)]) == 0  # a check runs no plug-in
    assert "ok (" in capsys.readouterr().out
    assert not marker.exists()
    for command in (["run", str(path), "--out", "o"], ["scenario"], ["reproduce"], ["plants"]):
        from mobman.cli import build_parser

        assert build_parser().parse_args([*command, "--allow-imports"]).allow_imports is True


def test_version_is_the_installed_distribution(capsys):
    """Oracle: ``importlib.metadata`` (what pip installed), in-process and as a program."""
    from importlib import metadata

    expected = f"mobman {metadata.version('mobman')}"
    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0 and capsys.readouterr().out.strip() == expected
    proc = subprocess.run([sys.executable, "-m", "mobman.cli", "--version"],
                          capture_output=True, text=True, check=False)
    assert proc.returncode == 0 and proc.stdout.strip() == expected, proc.stderr


def _robust_only(tmp_path):
    text = resources.files("mobman.scenarios").joinpath("peng2014.toml").read_text()
    text = text.replace(
        'names = ["computed_torque", "robust", "robust_adaptive"]', 'names = ["robust"]'
    )
    return _write(tmp_path, text)


@pytest.mark.parametrize("strict", [False, True])
def test_strict_exits_1_when_a_run_failed(tmp_path, capsys, strict):
    """``--variant faithful`` (the paper's printed parameters) diverges at t = 7.13 s under
    the robust law (oracle: metrics.csv's ``success``); without ``--strict`` the exit
    status stays 0 (failures are data), with it 1 and one line naming the failed run.
    A run that succeeds exits 0 either way."""
    import pandas as pd

    path = _robust_only(tmp_path)
    flag = ["--strict"] if strict else []
    common = ["--quiet", "--jobs", "1", *flag]
    out = tmp_path / "faithful"
    code = main(["run", str(path), "--out", str(out), "--variant", "faithful",
                 "--horizon", "7.5", *common])
    captured = capsys.readouterr()
    df = pd.read_csv(out / "metrics.csv")
    assert list(df.success) == [False]  # the oracle: the run did fail
    assert "failed: robust/faithful" in captured.out
    if strict:
        assert code == 1
        assert captured.err == "mobman: error: --strict: 1 of 1 runs failed: robust/faithful\n"
    else:
        assert code == 0 and captured.err == ""
    ok = tmp_path / "ok"
    assert main(["run", str(path), "--out", str(ok), "--variant", "inertia_floor",
                 "--horizon", "0.5", *common]) == 0
    assert list(pd.read_csv(ok / "metrics.csv").success) == [True]
