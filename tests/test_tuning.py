"""Gain tuning: the objective against closed forms and a direct simulation of the
campaign's samples, the study's outputs, resuming, and spec errors."""

from __future__ import annotations

import sys
import tomllib

import numpy as np
import pytest

pytest.importorskip("optuna")
pytest.importorskip("mobman.campaign")

import mobman as mm
from mobman import tuning
from mobman.errors import MissingExtraError, MobmanInputError


@pytest.fixture(scope="module", autouse=True)
def _numpy_backend():
    """Short runs on the NumPy path: no JIT compilation to wait for (the two backends are
    tested against each other in the kernel's tests)."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("MOBMAN_BACKEND", "numpy")
        yield


SPEC = {
    "name": "tiny",
    "campaign": "paper_uncertainty",
    "controller": "robust_adaptive",
    "samples": 3,
    "horizon_s": 1.0,
    "trials": 3,
    "seed": 0,
    "objective": {"error": ["ss_xy_rms_m"], "cvar_alpha": 0.5, "chattering_weight": 1e-5},
    "search": {
        "kappa1": {"low": 20.0, "high": 200.0, "log": True},
        "boundary_layer": {"low": 0.0, "high": 0.05},
    },
}


def test_cvar_closed_form():
    v = np.arange(1.0, 11.0)
    assert tuning.cvar(v, 0.8) == 9.5  # mean of the worst 2 of 10
    assert tuning.cvar(v, 0.0) == 5.5  # alpha = 0: the mean
    assert tuning.cvar(v, 0.99) == 10.0  # at least one value


def test_toml_writer_round_trips():
    data = {
        "name": 'a "b"',
        "x": 1.5,
        "n": 3,
        "flag": True,
        "v": [1.0, 2.0],
        "t": {"u": [[1.0, 0.0], [0.0, 1.0]], "w": {"z": -0.25}},
        "dotted.key": {"a": 1},
    }
    assert tomllib.loads(tuning.toml_dumps(data)) == data


def test_score_is_the_campaign_metrics_of_a_direct_simulation():
    """Oracle: ``mobman.simulate`` on the campaign's own sample inputs with the paper's
    gains, and the CVaR / mean computed by hand from its per-sample metrics."""
    spec = tuning.parse_tune(SPEC)
    ev = tuning.Evaluator(spec)
    s = ev.score({})
    c = spec.campaign
    res = mm.simulate(
        ev.inputs.plant,
        ev.controller({}),
        ev.inputs.reference,
        ev.inputs.x0,
        horizon=c.horizon,
        control_period=c.control_period,
        record="metrics",
    )
    err = np.where(res.success, res.metrics["ss_xy_rms_m"], 10.0)
    chat = (res.metrics["tv_torque_wheels"] + res.metrics["tv_torque_arm"])[res.success]
    assert s.error == pytest.approx(
        np.mean(np.sort(err)[-2:]), rel=1e-12
    )  # ceil(0.5 * 3) = 2 worst
    assert s.chattering == pytest.approx(np.mean(chat), rel=1e-12)
    assert s.objective == pytest.approx(s.error + 1e-5 * s.chattering, rel=1e-12)


def test_tune_writes_outputs_and_resumes(tmp_path):
    spec = tuning.parse_tune(SPEC)
    out = tmp_path / "study"
    r = tuning.tune(spec, out)
    assert r.trials == 3
    for name in (
        "study.db",
        "trials.csv",
        "pareto.csv",
        "pareto.png",
        "best_scenario.toml",
        "report.md",
    ):
        assert (out / name).exists(), name
    import pandas as pd

    trials = pd.read_csv(out / "trials.csv")
    # trial 0 is the paper's gains (enqueued): the same samples give the baseline exactly
    first = trials.loc[trials["trial"] == 0].iloc[0]
    assert bool(first["paper_gains"]) and first["kappa1"] == 50.0 and first["boundary_layer"] == 0.0
    assert first["objective"] == pytest.approx(r.baseline.objective, rel=1e-12)
    assert r.best.objective == trials["objective"].min() <= r.baseline.objective
    # the scenario file carries the best gains and is a valid scenario
    sc = mm.load_scenario(out / "best_scenario.toml")
    np.testing.assert_allclose(np.diag(sc.gains.kappa1), [r.best_params["kappa1"]] * 2)
    assert sc.gains.boundary_layer == pytest.approx(r.best_params["boundary_layer"])
    assert sc.model.controller.names == ["robust_adaptive"]
    # resume: two more trials, the first three unchanged
    r2 = tuning.tune(spec, out, trials=5)
    again = pd.read_csv(out / "trials.csv")
    assert r2.trials == 5 and len(again) == 5
    pd.testing.assert_frame_equal(
        again.iloc[:3].drop(columns="pareto"), trials.drop(columns="pareto")
    )


def test_tune_command(tmp_path):
    import argparse

    from mobman.commands import tune as tune_cmd

    spec_path = tmp_path / "spec.toml"
    spec_path.write_text(tuning.toml_dumps({**SPEC, "trials": 2}))
    parser = argparse.ArgumentParser(prog="mobman")
    tune_cmd.register(parser.add_subparsers(dest="command"))
    args = parser.parse_args(["tune", str(spec_path), "--out", str(tmp_path / "o"), "--quiet"])
    assert args.func(args) == 0
    assert "| paper (base scenario) |" in (tmp_path / "o" / "report.md").read_text()


@pytest.mark.parametrize(
    "change, message",
    [
        ({"search": {"kappa9": {"low": 1.0, "high": 2.0}}}, "search.kappa9: unknown gain"),
        (
            {"objective": {"error": ["rms_everything"]}},
            "objective.error: unknown metric 'rms_everything'",
        ),
        ({"colour": "red"}, "unknown key 'colour'"),
        (
            {"search": {"kappa1": {"low": 0.0, "high": 2.0, "log": True}}},
            "log = true needs low > 0, got 0.0",
        ),
        ({"search": {"kappa1": {"low": 3.0, "high": 2.0}}}, "high must be > low"),
        ({"campaign": "no_such_example"}, "no packaged example 'no_such_example'"),
    ],
)
def test_spec_errors(change, message):
    with pytest.raises(MobmanInputError, match=message):
        tuning.parse_tune({**SPEC, **change})


def test_missing_optuna(monkeypatch, tmp_path):
    monkeypatch.setitem(sys.modules, "optuna", None)
    with pytest.raises(MissingExtraError, match=r"pip install 'mobman\[tune\]'"):
        tuning.tune(tuning.parse_tune(SPEC), tmp_path)


@pytest.mark.parametrize("folder", ["tu%41", "a?b", "c{d}#e"])
def test_study_lands_in_exactly_the_folder_named(tmp_path, folder):
    """Oracle: the file system. A folder name with ``%41`` (a quoted ``A``), ``?`` (a query
    string) or braces (Optuna's URL template) is that folder: the SQLite address is built
    from the path, not pasted into a string."""
    from sqlalchemy.engine import make_url

    out = tmp_path / folder
    assert make_url(tuning.study.sqlite_url(out / "study.db")).database == str(
        (out / "study.db").resolve()
    )
    r = tuning.tune(tuning.parse_tune({**SPEC, "trials": 1}), out)
    assert r.trials == 1
    assert (out / "study.db").is_file() and (out / "report.md").is_file()
    assert sorted(p.name for p in tmp_path.iterdir()) == [folder]  # no tuA/, no a/
    # the study reads back from there: resuming adds one trial to the one stored
    assert tuning.tune(tuning.parse_tune({**SPEC, "trials": 2}), out).trials == 2


def test_tune_command_has_allow_imports():
    import argparse

    from mobman.commands import tune as tune_cmd

    parser = argparse.ArgumentParser(prog="mobman")
    tune_cmd.register(parser.add_subparsers(dest="command"))
    args = parser.parse_args(["tune", "s.toml", "--out", "o", "--allow-imports"])
    assert args.allow_imports is True
    assert parser.parse_args(["tune", "s.toml", "--out", "o"]).allow_imports is False


def test_tuning_spec_passes_allow_imports_to_its_campaign(tmp_path):
    """Oracle: the campaign's refusal (no code run) and the plug-in's marker file."""
    from test_campaign_spec import _plugin_base

    ran = _plugin_base(tmp_path, "tuning_marker_plugin")
    (tmp_path / "c.toml").write_text('samples = 1\nhorizon_s = 0.1\nbase = "base.toml"\n')
    (tmp_path / "t.toml").write_text(tuning.toml_dumps({**SPEC, "campaign": "c.toml"}))
    with pytest.raises(MobmanInputError, match="allow-imports"):
        tuning.load_tune(tmp_path / "t.toml")
    assert not ran.exists()
    assert tuning.load_tune(tmp_path / "t.toml", allow_imports=True).campaign.scenario.plugins
    assert ran.exists()


def test_a_controller_with_its_own_parameters_is_tuned_on_its_fields(tmp_path):
    """Oracle: SmoothAdaptiveParams' fields. The search names one of them, the campaign's
    parameters of the law are the baseline (trial 0), and the best scenario carries the
    law's whole parameter table, so ``mobman run`` runs what was tuned."""
    import pandas as pd

    spec = tuning.parse_tune(
        {
            "name": "sa",
            "controller": "smooth_adaptive",
            "samples": 2,
            "horizon_s": 0.5,
            "trials": 2,
            "search": {"kappa2": {"low": 20.0, "high": 80.0}},
        }
    )
    r = tuning.tune(spec, tmp_path / "sa")
    trials = pd.read_csv(tmp_path / "sa" / "trials.csv")
    first = trials.loc[trials["trial"] == 0].iloc[0]
    assert bool(first["paper_gains"]) and first["kappa2"] == 40.0  # the law's own default
    sc = mm.load_scenario(tmp_path / "sa" / "best_scenario.toml")
    params = sc.controller("smooth_adaptive").gains
    assert tuple(np.asarray(params.kappa2)) == (r.best_params["kappa2"],) * 2
    assert (float(params.k1), float(params.k2), float(params.k3)) == (10.0, 5.0, 4.0)
    with pytest.raises(
        MobmanInputError, match=r"search.Gamma1: unknown gain; expected one of \['k1'"
    ):
        tuning.parse_tune(
            {"controller": "smooth_adaptive", "search": {"Gamma1": {"low": 1.0, "high": 2.0}}}
        )


def _run_tune(tmp_path, *extra, stderr=None):
    """``mobman tune`` in a subprocess with piped stdout (and stderr unless given)."""
    import os
    import subprocess
    from pathlib import Path

    spec_path = tmp_path / "spec.toml"
    spec_path.write_text(tuning.toml_dumps(SPEC))
    env = {**os.environ, "MOBMAN_BACKEND": "numpy"}
    return subprocess.run(
        [
            str(Path(sys.executable).with_name("mobman")),
            "tune",
            str(spec_path),
            "--out",
            str(tmp_path / "o"),
            *extra,
        ],
        stdout=subprocess.PIPE,
        stderr=stderr or subprocess.PIPE,
        env=env,
        timeout=600,
        check=True,
    )


def test_tune_output_is_clean_on_pipes(tmp_path):
    """Oracle: the bytes of the two pipes. stdout is the one summary line (nothing from
    Optuna: no log line, no progress bar); stderr, not a terminal, gets plain progress
    lines and no carriage return."""
    res = _run_tune(tmp_path)
    out, err = res.stdout.decode(), res.stderr.decode()
    assert out.count("\n") == 1 and out.startswith("3 trials; best objective "), out
    assert "\r" not in out + err and "[I " not in out + err and "Trial " not in out + err
    lines = [ln for ln in err.splitlines() if ln.startswith("tune: ")]
    assert [ln.split(",")[0] for ln in lines] == ["tune: 1/3", "tune: 2/3", "tune: 3/3"]
    assert "best objective" in lines[-1]
    (tmp_path / "q").mkdir()
    quiet = _run_tune(tmp_path / "q", "--quiet")
    assert quiet.stderr == b"" and quiet.stdout.decode().count("\n") == 1


def test_tune_progress_is_one_line_on_a_terminal(tmp_path):
    """Oracle: a pseudo-terminal as stderr. The progress line is redrawn in place (``\\r``)
    and ended once; stdout (a pipe) is still the one summary line."""
    import os

    master, slave = os.openpty()
    try:
        res = _run_tune(tmp_path, stderr=slave)
        os.close(slave)
        chunks = []
        while True:
            try:
                data = os.read(master, 4096)
            except OSError:  # EIO: the terminal's other end is closed
                break
            if not data:
                break
            chunks.append(data)
    finally:
        os.close(master)
    err = b"".join(chunks).decode()
    # the terminal writes the final newline as \r\n (onlcr)
    assert err.endswith("\r\n") and "\n" not in err[:-2]
    frames = err[:-2].split("\r")
    assert frames[0] == "" and [f.split(",")[0] for f in frames[1:]] == [
        "tune: 1/3",
        "tune: 2/3",
        "tune: 3/3",
    ]
    assert res.stdout.decode().count("\n") == 1


def test_study_names_its_metrics(tmp_path):
    """Oracle: Optuna reading the stored study back: its metric names are the objectives'
    (the trials.csv columns), and the trials dataframe carries them instead of values_0."""
    import optuna

    tuning.tune(tuning.parse_tune({**SPEC, "trials": 2}), tmp_path / "s")
    study = optuna.load_study(
        study_name="tiny", storage=tuning.study.sqlite_url(tmp_path / "s" / "study.db")
    )
    assert study.metric_names == ["error_cvar", "chattering"] == list(tuning.study.METRIC_NAMES)
    cols = set(study.trials_dataframe().columns)
    assert {"values_error_cvar", "values_chattering"} <= cols and "values_0" not in cols
    import pandas as pd

    csv = pd.read_csv(tmp_path / "s" / "trials.csv")
    df = study.trials_dataframe()
    np.testing.assert_array_equal(df["values_error_cvar"], csv["error_cvar"])
