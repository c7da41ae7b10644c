"""``mobman campaign report``: the numbers in report.md and summary.csv against the
statistics recomputed from the rows (closed forms in mobman.campaign.stats, themselves
tested against published values), the replay commands, and report.md written last."""

from __future__ import annotations

import math

import pandas as pd
import pytest

import mobman.campaign as mc
from mobman.campaign import stats, storage

DIVERGING = """name = "diverging"
samples = 24
seed = 5
variant = "faithful"
horizon_s = 0.5
controllers = ["computed_torque", "robust_adaptive"]
[set]
"plant.actual.varying.I2.amplitude" = 0.0
"plant.actual.floors.m2" = 0.1
[distributions."plant.actual.varying.I2.mean"]
dist = "uniform"
low = 0.2
high = 1.5
[distributions."disturbance.phase.x"]
dist = "uniform"
low = 0.0
high = 6.283185307179586
[distributions."initial.x"]
dist = "uniform"
low = -0.3
high = 0.3
relative = "offset"
"""


@pytest.fixture(scope="module")
def campaign(tmp_path_factory):
    d = tmp_path_factory.mktemp("report")
    (d / "spec.toml").write_text(DIVERGING)
    mc.run_campaign(d / "spec.toml", d / "run", jobs=1, backend="numpy")
    return d / "run", mc.write_report(d / "run")


def test_report_numbers_are_the_statistics_of_the_rows(campaign):
    """Oracle: Wilson interval and describe() recomputed from the Parquet rows."""
    root, report = campaign
    text = report.read_text()
    rows = storage.read_rows(root)
    for k, g in rows.groupby("config"):
        n, f = len(g), int((~g["success"]).sum())
        lo, hi = stats.wilson_interval(f, n)
        assert f"| {f}/{n} | {100 * f / n:.1f} % | {100 * lo:.1f} % – {100 * hi:.1f} % |" in text
    summary = pd.read_csv(root / "summary.csv")
    g = rows[rows["config"] == 1]
    d = stats.describe(g["ss_link2_rms_rad"].to_numpy(float))
    got = summary[(summary["config"] == 1) & (summary["metric"] == "ss_link2_rms_rad")].iloc[0]
    for key in ("n", "mean", "std", "median", "p95", "worst", "cvar"):
        assert math.isclose(got[key], d[key], rel_tol=1e-12), key


def test_report_lists_worst_samples_with_their_replay_command(campaign):
    """Oracle: the earliest failure of config 0 in the rows, and the replay command line."""
    root, report = campaign
    rows = storage.read_rows(root)
    first = rows[(rows["config"] == 0) & ~rows["success"]].sort_values("failed_at_s").iloc[0]
    assert f"`mobman campaign replay {root} {first['sample']} --config 0`" in report.read_text()


def test_report_has_every_section_and_is_written_last(campaign):
    """Oracle: the issue's list (failure rates, per-metric statistics, ECDFs, paired
    differences, sensitivity, worst samples); report.md is newer than every figure."""
    root, report = campaign
    text = report.read_text()
    for section in ("## Failures", "## Metrics per controller config", "## Paired differences",
                    "## Ranking",
                    "## Sensitivity", "## Worst samples", "Spearman", "CVaR 5 %", "95 % Wilson"):
        assert section in text
    figs = sorted((root / "figures").glob("*.png"))
    assert {f.name for f in figs} == {"ecdf.png", "paired.png", "sensitivity.png"}
    for f in figs:
        assert f.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert f.stat().st_mtime <= report.stat().st_mtime
    # the failure indicator is driven by the link-2 inertia (the discrete-loop analysis)
    assert "`failed` | `plant.actual.varying.I2.mean` | -" in text


def test_saltelli_campaign_reports_sobol_indices(tmp_path):
    """Oracle: a metric that depends on one input only: the initial heading offset drives
    the whole-run heading error, the disturbance phase of x hardly (total index of the
    heading offset > 0.5, larger than the other's)."""
    spec = """name = "sobol"
samples = 16
design = "saltelli"
seed = 2
horizon_s = 0.2
controllers = ["computed_torque"]
[distributions."initial.phi_deg"]
dist = "uniform"
low = -40.0
high = 40.0
relative = "offset"
[distributions."disturbance.phase.x"]
dist = "uniform"
low = 0.0
high = 6.283185307179586
"""
    (tmp_path / "s.toml").write_text(spec)
    mc.run_campaign(tmp_path / "s.toml", tmp_path / "run", jobs=1, backend="numpy")
    text = mc.write_report(tmp_path / "run").read_text()
    assert "Sobol' indices" in text
    rows = storage.read_rows(tmp_path / "run")
    si = stats.sobol_indices(["initial.phi_deg", "disturbance.phase.x"],
                             rows["ss_heading_rms_rad"].to_numpy(float))
    assert si.ST[0] > 0.5 and si.ST[0] > si.ST[1]
    assert "| `ss_heading_rms_rad` | `initial.phi_deg` |" in text
