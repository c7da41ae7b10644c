"""report.md and the console of ``mobman reproduce``: honest for any scenario.

Verdicts are pure functions of metric rows (hand-made tables are their oracle); every
number of the report comes from the scenario (the oracle is the scenario's own values
fed through :mod:`mobman.sampled_loop`); a horizon shorter than a claim's window, a run
that did not finish or a controller the scenario lacks gives "cannot be judged".
"""

from __future__ import annotations

import math
import tomllib
from importlib import resources

import numpy as np
import pandas as pd
import pytest

from mobman.commands.reproduce import reproduce, run_with_progress
from mobman.metrics import STEADY_STATE_WINDOW_S
from mobman.reporting import report as rp
from mobman.reporting import verdicts as vd
from mobman.reporting.loop_prediction import predict_joint2_loop
from mobman.reporting.report import (
    CANNOT_JUDGE,
    DOES_NOT_HOLD,
    HOLDS,
    PARTLY_HOLDS,
    claims,
    convergence_verdict,
    display_table,
    explain_failure,
    improvement_verdict,
    outcome_table,
    persistence_verdict,
    theta_relative_change,
    tracking_status,
)
from mobman.reporting.reproduction import metrics_table
from mobman.runner import run_scenario
from mobman.sampled_loop import (
    critical_inertia,
    time_inertia_below,
    time_inertia_reaches,
)
from mobman.scenario import paper_scenario, parse_scenario

SS = ["ss_xy_rms_m", "ss_heading_rms_rad", "ss_link1_rms_rad", "ss_link2_rms_rad"]
CTRLS = ("computed_torque", "robust", "robust_adaptive")


def paper_dict() -> dict:
    return tomllib.loads(resources.files("mobman.scenarios").joinpath("peng2014.toml").read_text())


def row(
    ctrl,
    variant="inertia_floor",
    values=(0.01, 0.01, 0.01, 0.01),
    success=True,
    failed_at=math.nan,
    failure="",
):
    return {
        "controller": ctrl,
        "variant": variant,
        "success": success,
        "failed_at_s": failed_at,
        "failure": failure,
        **dict(zip(SS, values)),
        "rms_xy_m": 0.5,
        "tv_torque_wheels": 1.0,
        "tv_torque_arm": 1.0,
    }


def table(ra_factor, base=(0.01, 0.02, 0.004, 0.03)) -> pd.DataFrame:
    """Both baselines at ``base``; robust adaptive at ``ra_factor`` (scalar or per channel)
    times them."""
    f = np.broadcast_to(np.asarray(ra_factor, dtype=float), (4,))
    return pd.DataFrame(
        [
            row("computed_torque", values=base),
            row("robust", values=base),
            row("robust_adaptive", values=tuple(np.multiply(base, f))),
        ]
    )


def verdict_of(cl, key):
    text = rp.CLAIM_TEXT[key]
    return next(c for c in cl if c.claim == text)


# ------------------------------------------------------ sampled loop: the schedule and the loop


def test_time_inertia_below_closed_form_phase_floor_and_never():
    """Oracle: the closed form (pi + asin((mean - J)/A))/omega of the phase-0 case (the
    former implementation), the schedule evaluated at the returned time (= J, and above J
    just before), and the cases with no crossing (minimum or floor at/above J)."""
    assert time_inertia_below(0.775) == pytest.approx((math.pi + math.asin(0.225)) / 0.5, abs=1e-12)
    assert time_inertia_below(0.775, 1.0, 1.0, 0.5) == pytest.approx(6.737071379536626, abs=1e-9)
    for mean, amp, omega, phase, J in [
        (1.0, 1.0, 0.5, 1.2, 0.775),
        (2.0, -1.5, 0.3, 0.0, 1.0),
        (1.0, 0.8, -0.7, 0.4, 0.5),
        (3.0, 1.0, 2.0, 5.9, 2.2),
    ]:
        t = time_inertia_below(J, mean, amp, omega, phase)

        def s(tt, mean=mean, amp=amp, omega=omega, phase=phase):
            return mean + amp * math.sin(omega * tt + phase)

        assert s(t) == pytest.approx(J, abs=1e-9)
        grid = np.linspace(0, t, 2001)[:-1]
        assert all(s(x) >= J - 1e-9 for x in grid)  # the first crossing
        assert s(t + 1e-3) < J
    assert time_inertia_below(0.775, floor=0.9) == math.inf  # the inertia_floor variant
    assert time_inertia_below(0.775, floor=0.775) == math.inf  # a floor at J is not below J
    assert time_inertia_below(0.775, floor=0.5) == pytest.approx(time_inertia_below(0.775))
    assert time_inertia_below(0.775, 2.0, 1.0, 0.5) == math.inf  # minimum 1 > J
    assert time_inertia_below(0.0, 1.0, 1.0, 0.5) == math.inf  # touches 0, never below
    assert time_inertia_below(0.9, 0.5, 0.0, 0.0) == 0.0  # constant below: from the start
    assert time_inertia_below(0.9, 1.0, 0.0, 0.0) == math.inf
    assert (
        time_inertia_below(0.775, 1.0, 1.0, 0.5, 3 * math.pi / 2) == 0.0
    )  # starts at its minimum 0


def test_time_inertia_reaches_zero_at_3pi_and_per_sample():
    """Oracle: 1 + sin 0.5t = 0 at 0.5t = 3 pi / 2; 1 + cos 0.5t at 0.5t = pi; arrays equal
    the scalar calls."""
    assert time_inertia_reaches(0.0) == pytest.approx(3 * math.pi, abs=1e-12)
    assert time_inertia_reaches(0.0, 1.0, 1.0, 0.5, math.pi / 2) == pytest.approx(
        2 * math.pi, abs=1e-12
    )
    assert time_inertia_reaches(0.0, floor=0.1) == math.inf
    J = np.array([0.775, 0.5, 0.0])
    np.testing.assert_allclose(time_inertia_below(J), [time_inertia_below(j) for j in J])


def test_critical_inertia_per_sample_arrays_and_spectral_radius_one():
    """Oracle: the spectral radius of the ZOH map is 1 at the critical inertia (and < 1
    just above); per-sample arrays equal the scalar calls; ~ Kd T / 2."""
    from mobman.sampled_loop import spectral_radius

    for kappa2, k, T in [
        (150.0, 5.0, 0.01),
        (100.0, 5.0, 0.01),
        (150.0, 5.0, 0.001),
        (50000.0, 5.0, 0.01),
    ]:
        J = critical_inertia(kappa2, k, 1.0, T)
        Kp, Kd = kappa2 * k, k + kappa2
        assert spectral_radius(J, Kp, Kd, T) == pytest.approx(1.0, abs=1e-8)
        assert spectral_radius(J * 1.01, Kp, Kd, T) < 1.0 < spectral_radius(J * 0.99, Kp, Kd, T)
        assert J == pytest.approx(Kd * T / 2, rel=0.05)
    # no damping left in the sampled loop (Kp T / 2 = 6250 > Kd = 5050): stable for no inertia
    assert critical_inertia(5000.0, 50.0, 1.0, 0.05) == math.inf
    assert spectral_radius(1e6, 5000.0 * 50.0, 5050.0, 0.05) > 1.0
    batch = critical_inertia(np.array([150.0, 100.0]), 5.0, 1.0, 0.01)
    np.testing.assert_allclose(batch, [critical_inertia(150.0), critical_inertia(100.0)])
    assert critical_inertia() == pytest.approx(
        0.775, abs=1e-9
    )  # the published number of the README


def test_predict_joint2_loop_on_the_paper_variants():
    """Oracle: README's numbers (0.775 kg m^2 crossed at 6.74 s at 100 Hz, 0.0775 at 1 kHz,
    singular at 3 pi) and the floors of the scenario file."""
    sc = paper_scenario()
    f = predict_joint2_loop(sc, "robust_adaptive", "faithful")
    assert (f.period_s, f.mode) == (0.01, "zoh")
    assert f.critical_inertia == pytest.approx(0.775) and f.t_below_s == pytest.approx(
        6.737, abs=1e-3
    )
    assert f.t_singular_s == pytest.approx(3 * math.pi) and f.t_expected_failure_s == pytest.approx(
        6.737, abs=1e-3
    )
    fl = predict_joint2_loop(sc, "computed_torque", "inertia_floor")
    assert fl.floor == 0.9 and fl.t_below_s == math.inf and fl.t_singular_s == math.inf
    fc = predict_joint2_loop(sc, "robust", "fast_control")
    assert fc.critical_inertia == pytest.approx(0.0775) and fc.t_below_s == math.inf
    c = predict_joint2_loop(sc, "robust", "continuous")
    assert math.isnan(c.critical_inertia) and c.t_singular_s == math.inf


# ----------------------------------------------------------------- verdicts on hand-made tables


def test_improvement_verdict_holds_partly_does_not():
    """Oracle: hand-made tables; the rule is robust adaptive < 0.5x *both* baselines per channel."""
    assert (
        verdict_of(claims(table(0.3), "inertia_floor", horizon_s=20.0), "smaller").verdict == HOLDS
    )
    assert (
        verdict_of(claims(table(0.6), "inertia_floor", horizon_s=20.0), "smaller").verdict
        == DOES_NOT_HOLD
    )
    mixed = verdict_of(
        claims(table([0.3, 0.6, 0.3, 0.6]), "inertia_floor", horizon_s=20.0), "smaller"
    )
    assert mixed.verdict == PARTLY_HOLDS and "2/4 metrics" in mixed.evidence
    three = verdict_of(
        claims(table([0.3, 0.3, 0.3, 0.6]), "inertia_floor", horizon_s=20.0), "smaller"
    )
    assert (
        three.verdict == PARTLY_HOLDS and "3/4 metrics" in three.evidence
    )  # every channel, not most
    # exactly 0.5x is not "below 0.5x" (a <= mutant would count it)
    assert improvement_verdict(*(table(0.5).iloc[i] for i in (2, 0, 1)))[:2] == (DOES_NOT_HOLD, 0)
    # below one baseline only does not count (an `or` mutant would)
    df = table(0.3)
    df.loc[1, SS] = np.asarray(df.loc[2, SS], dtype=float) / 0.6  # robust_adaptive = 0.6x robust
    assert improvement_verdict(df.iloc[2], df.iloc[0], df.iloc[1])[:2] == (DOES_NOT_HOLD, 0)
    assert (
        "< 0.5× both baselines"
        in verdict_of(claims(table(0.3), "inertia_floor", horizon_s=20.0), "smaller").evidence
    )


def test_improvement_ratio_constant_is_the_one_applied(monkeypatch):
    """Oracle: changing SIGNIFICANT_RATIO changes the verdict and the stated rule."""
    monkeypatch.setattr(vd, "SIGNIFICANT_RATIO", 0.7)
    c = verdict_of(claims(table(0.6), "inertia_floor", horizon_s=20.0), "smaller")
    assert c.verdict == HOLDS and "< 0.7× both" in c.evidence


def test_persistence_verdict_at_the_visibility_threshold():
    """Oracle: claims 1-2 count a channel as a persisting error strictly above 1 mm / 1 mrad."""
    assert persistence_verdict(row("robust", values=(2e-3, 2e-3, 2e-3, 2e-3)))[0] == HOLDS
    assert persistence_verdict(row("robust", values=(2e-3, 1e-4, 1e-4, 1e-4)))[0] == PARTLY_HOLDS
    assert persistence_verdict(row("robust", values=(1e-4, 1e-4, 1e-4, 1e-4)))[0] == DOES_NOT_HOLD
    verdict, big, small = persistence_verdict(row("robust", values=(1e-3, 1e-3, 2e-3, 1e-3)))
    assert (
        verdict == PARTLY_HOLDS and big == ["link 1 0.002"] and len(small) == 3
    )  # at the threshold: not above
    cl = claims(table(0.3, base=(2e-3, 2e-4, 2e-3, 2e-3)), "inertia_floor", horizon_s=20.0)
    assert verdict_of(cl, "ct").verdict == PARTLY_HOLDS
    assert (
        "above 1 mm / 1 mrad: x-y distance 0.002, link 1 0.002, link 2 0.002; below: heading 0.0002"
        in verdict_of(cl, "ct").evidence
    )


def test_convergence_verdict_at_the_one_percent_boundary():
    """Oracle: a hand-made Theta_hat history whose entries change by exactly 1 %, 0.99 %
    and 50 % over the last 2 s: 'converged' is every entry strictly below 1 %."""
    t = np.round(np.arange(0, 20.0 + 1e-9, 0.01), 10)
    k0 = int(np.searchsorted(t, 18.0 - 1e-12))
    assert t[k0] == pytest.approx(18.0)

    def history(changes):
        th = np.full((t.size, 8), 100.0)
        th[k0:] = 100.0 + np.asarray(changes)[None, :]  # a step inside the window
        th[-1] = 100.0 + np.asarray(changes)
        th[: k0 + 1] = 100.0
        return th

    rel, slope = theta_relative_change(t, history([0.99] * 8))
    np.testing.assert_allclose(rel, 0.99 / 100.99)
    np.testing.assert_allclose(slope, 0.99 / 2.0)
    assert convergence_verdict(np.full(8, 0.0099)) == HOLDS
    assert convergence_verdict(np.full(8, 0.01)) == DOES_NOT_HOLD  # exactly 1 %: not below
    assert convergence_verdict([0.001] * 5 + [0.5] * 3) == PARTLY_HOLDS  # median below, worst above
    assert convergence_verdict([0.001] * 3 + [0.5] * 5) == DOES_NOT_HOLD
    df = table(0.3)
    th = np.full((t.size, 8), 1.0)
    th[-1] = [100.0] * 8
    th[k0] = [99.0] * 8  # |100 - 99| / 100 = 1 % exactly
    c = verdict_of(claims(df, "inertia_floor", horizon_s=20.0, theta=(t, th)), "theta")
    assert c.verdict == DOES_NOT_HOLD and "over the last 2 s" in c.evidence and "< 1%" in c.evidence
    th[k0] = [99.5] * 8
    assert (
        verdict_of(claims(df, "inertia_floor", horizon_s=20.0, theta=(t, th)), "theta").verdict
        == HOLDS
    )


def test_tracked_is_separate_from_finished_at_the_stated_thresholds():
    """Oracle: the TRACKED_* constants (0.05 m, 0.05 rad): strictly below every threshold is
    tracked; a run 1.9 m off its reference finished but did not track; a failed run or a
    horizon shorter than the window is not judged."""
    assert (rp.TRACKED_XY_M, rp.TRACKED_HEADING_RAD, rp.TRACKED_LINK_RAD) == (0.05, 0.05, 0.05)
    assert tracking_status(row("robust", values=(0.0499, 0.0499, 0.0499, 0.0499)), 20.0) == (
        True,
        "",
    )
    for i in range(4):
        values = [0.01] * 4
        values[i] = 0.05  # at the threshold: not below it
        tracked, why = tracking_status(row("robust", values=tuple(values)), 20.0)
        assert tracked is False and "0.05" in why
    tracked, why = tracking_status(row("robust", values=(1.9, 0.01, 0.01, 0.01)), 20.0)
    assert tracked is False and why == "x-y distance 1.9 m ≥ 0.05 m"
    assert tracking_status(row("robust", success=False, failed_at=7.13), 20.0)[0] is None
    assert tracking_status(row("robust"), 4.99)[0] is None
    assert tracking_status(row("robust"), STEADY_STATE_WINDOW_S)[0] is True
    df = pd.DataFrame(
        [
            row("robust", values=(1.9, 0.01, 0.01, 0.01)),
            row("computed_torque"),
            row("robust_adaptive", success=False, failed_at=7.2),
        ]
    )
    shown = display_table(df, 20.0)
    assert list(shown.success) == ["finished, **not tracked**", True, False]
    md = rp.markdown_table(shown)
    assert (
        "| robust | inertia_floor | finished, **not tracked** |" in md
        and "| computed_torque | inertia_floor | yes |" in md
    )
    out = outcome_table(df, 20.0)
    assert "| robust | inertia_floor | yes | – | **no** | x-y distance 1.9 m ≥ 0.05 m |" in out
    assert (
        "| robust_adaptive | inertia_floor | **no** | 7.2 | – |"
        " did not finish (failed at 7.200 s) |" in out
    )


def test_short_horizon_claims_cannot_be_judged():
    """Oracle: the windows (5 s steady state, 2 s Theta change): a 3 s horizon judges
    nothing and says why; a horizon equal to the window is judged."""
    t = np.arange(0, 3.0 + 1e-9, 0.01)
    th = np.ones((t.size, 8))
    short = claims(table(0.3), "inertia_floor", horizon_s=3.0, theta=(t, th))
    assert [c.verdict for c in short] == [CANNOT_JUDGE] * 5
    assert all("3 s" in c.evidence and "5 s" in c.evidence for c in short[:4])
    long_enough = claims(table(0.3), "inertia_floor", horizon_s=5.0, theta=(t, th))
    assert all(c.judged for c in long_enough[:4])


def test_missing_controller_or_unfinished_run_cannot_be_judged():
    """Oracle: the claims' inputs — a claim needing robust_adaptive says so when the
    scenario lacks it; a baseline that failed on the default variant has no steady state."""
    df = table(0.3).iloc[:2]
    cl = claims(df, "inertia_floor", horizon_s=20.0)
    assert [c.judged for c in cl] == [True, True, False, False, False]
    assert all("robust_adaptive" in c.evidence for c in cl[2:4])
    df = table(0.3)
    df.loc[0, "success"], df.loc[0, "failed_at_s"] = False, 4.2
    cl = claims(df, "inertia_floor", horizon_s=20.0)
    assert (
        verdict_of(cl, "ct").verdict == CANNOT_JUDGE
        and "failed at 4.200 s" in verdict_of(cl, "ct").evidence
    )
    assert verdict_of(cl, "smaller").verdict == CANNOT_JUDGE
    assert verdict_of(cl, "robust").judged


def test_theorem2_verdict_from_the_faithful_runs_and_the_prediction():
    """Oracle: the faithful rows and the joint-2 loop prediction of the paper scenario
    (loss of stability at 6.74 s): a failed robust adaptive run refutes it; finished runs
    confirm it only when the horizon passes the predicted time."""
    sc = paper_scenario()
    preds = {c: predict_joint2_loop(sc, c, "faithful") for c in CTRLS}
    base = table(0.3)
    failed = pd.concat(
        [
            base,
            pd.DataFrame(
                [
                    row(
                        c,
                        "faithful",
                        success=False,
                        failed_at=7.2 + i / 10,
                        failure="diverged at t = 7.2 s: ...",
                    )
                    for i, c in enumerate(CTRLS)
                ]
            ),
        ]
    )
    c = verdict_of(claims(failed, "inertia_floor", horizon_s=20.0, faithful=preds), "theorem2")
    assert c.verdict == "does not hold for the sampled loop"
    assert "robust_adaptive fails at 7.40 s (diverged)" in c.evidence and "6.74 s" in c.evidence
    finished = pd.concat([base, pd.DataFrame([row(c, "faithful") for c in CTRLS])])
    c = verdict_of(claims(finished, "inertia_floor", horizon_s=6.0, faithful=preds), "theorem2")
    assert (
        c.verdict == CANNOT_JUDGE
        and "ends before the predicted loss of stability at 6.74 s" in c.evidence
    )
    assert (
        verdict_of(
            claims(finished, "inertia_floor", horizon_s=7.0, faithful=preds), "theorem2"
        ).verdict
        == "holds for the sampled loop"
    )
    assert (
        verdict_of(claims(base, "inertia_floor", horizon_s=20.0), "theorem2").verdict
        == CANNOT_JUDGE
    )


def test_explain_failure_expected_and_unexpected():
    """Oracle: the prediction of the paper's faithful variant (6.74 s, 0.775 kg m^2 at 100 Hz)."""
    pred = predict_joint2_loop(paper_scenario(), "computed_torque", "faithful")
    assert explain_failure(pred, 7.53) == (
        "expected: I2(t) = 1 + sin 0.5t drops below the 100 Hz loop's critical "
        "inertia 0.775 kg m^2 at 6.74 s"
    )
    assert explain_failure(pred, 5.0).startswith("unexpected: I2(t) = 1 + sin 0.5t stays above")
    assert explain_failure(None, 5.0).startswith("unexpected")


# ----------------------------------------------------------------- reports from real runs


@pytest.fixture(scope="module")
def short_runs():
    """The paper's three controllers on faithful and inertia_floor for 3 s (shorter than the
    window)."""
    sc = paper_scenario()
    runs = [(c, v) for c in CTRLS for v in ("faithful", "inertia_floor")]
    return sc, run_scenario(sc, runs=runs, horizon=3.0, jobs=1)


def test_short_horizon_report_says_cannot_be_judged_and_gives_no_verdict(short_runs, tmp_path):
    """Oracle: the 5 s steady-state window vs a 3 s horizon (``mobman reproduce --horizon 3``)."""
    sc, results = short_runs
    df = metrics_table(results)
    text = rp.write_report(
        tmp_path / "report.md", sc, results, df, plant="paper", elapsed_s=1.0
    ).read_text()
    claims_part = text[text.index("## The paper's claims") : text.index("## What happens")]
    assert claims_part.count(f"**{CANNOT_JUDGE}**") == 5
    for verdict in (HOLDS, PARTLY_HOLDS, DOES_NOT_HOLD):
        assert f"**{verdict}" not in claims_part
    assert "the horizon 3 s is shorter than the 5 s steady-state window" in claims_part
    assert "**The horizon (3 s) is shorter than the 5 s steady-state window**" in text
    metrics_part = text[text.index("| controller |") : text.index("\n\nAll metrics")]
    assert (
        "| robust | inertia_floor | finished, tracking not judged | – | – | – | – | – |"
        in metrics_part
    )
    assert "Why link 2" not in text  # needs the window
    assert (
        "- `robust`: finishes the 3 s horizon (it ends before the predicted loss of stability"
        " at 6.74 s)" in text
    )


def test_scenario_without_faithful_variant_reproduces(tmp_path):
    """Oracle: the scenario's variants — without `faithful` Theorem 2 cannot be judged and the
    faithful analysis says there is nothing to analyse; the default variant is still judged
    only as far as its 1 s horizon allows (not at all)."""
    data = paper_dict()
    data["variants"] = {
        "baseline": {"description": "as printed, floored", "floors": {"I2": 0.9, "m2": 0.1}}
    }
    data["default_variant"] = "baseline"
    sc = parse_scenario(data, "nofaithful.toml")
    rep = reproduce(tmp_path, horizon=1.0, progress=False, timeseries=False, scenario=sc, jobs=1)
    assert set(rep.metrics.variant) == {"baseline"}
    text = (tmp_path / "report.md").read_text()
    assert "the scenario has no `faithful` variant" in text and "nothing to analyse" in text
    part = text[text.index("## The paper's claims") : text.index("## What happens")]
    assert part.count(f"**{CANNOT_JUDGE}**") == 5
    assert "red dotted line" not in text


def test_report_numbers_follow_the_scenario(tmp_path):
    """Oracle: the scenario's own values through mobman.sampled_loop — kappa2 = 100 gives the
    critical inertia critical_inertia(100, 5, 1, 0.01) = 0.525 kg m^2, crossed at
    time_inertia_below(0.525); the I2 floor 0.5 stated (5 % below it); an I2 phase of
    pi/2 moves the singular time to 2 pi; nothing of the paper's 0.775 / 6.74 / 3 pi remains."""
    data = paper_dict()
    data["controller"]["gains"]["kappa2"] = [100.0, 100.0]
    data["plant"]["actual"]["varying"]["I2"]["phase"] = math.pi / 2
    data["plant"]["actual"]["varying"]["m2"]["phase"] = math.pi / 2
    data["variants"]["inertia_floor"]["floors"]["I2"] = 0.5
    for v in data["variants"].values():
        v["description"] = "test variant"
    del data["variants"]["fast_control"]
    sc = parse_scenario(data, "test.toml")
    runs = [(c, v) for c in CTRLS for v in ("faithful", "inertia_floor")]
    results = run_scenario(sc, runs=runs, horizon=1.0, jobs=1)
    text = rp.write_report(
        tmp_path / "report.md", sc, results, metrics_table(results), plant="paper", elapsed_s=1.0
    ).read_text()
    Jc = critical_inertia(100.0, 5.0, 1.0, 0.01)
    assert Jc == pytest.approx(0.525, abs=1e-9)
    t_below = time_inertia_below(Jc, 1.0, 1.0, 0.5, math.pi / 2)
    assert f"stable only for J > {Jc:.4g} kg m²" in text
    assert f"I2(t) drops below that at t = {t_below:.2f} s" in text
    assert "Kd = 105 N m s and Kp = 500 N m" in text
    assert "floors I2 at 0.5 kg m², m2 at 0.1 kg" in text and "the I2 floor 5% below it" in text
    assert f"I2(t) drops below it at t = {t_below:.2f} s" in text  # the floor does not save it
    assert "`I2(t) = 1 + cos 0.5t` reaches 0 at t = 2π ≈ 6.28 s" in text
    for stale in ("0.775", "6.74", "3π", "150"):
        assert stale not in text, stale
    assert "a velocity passes 1000 (m/s, rad/s), a coordinate 10000 (m, rad)" in text  # ODEChecks
    assert "condition number 1e+08" in text


def test_report_thresholds_come_from_the_named_constants(short_runs, tmp_path, monkeypatch):
    """Oracle: the named constants — changing them changes the stated thresholds."""
    sc, results = short_runs
    monkeypatch.setattr(vd, "TRACKED_XY_M", 0.02)
    monkeypatch.setattr(vd, "TRACKED_HEADING_RAD", 0.03)
    text = rp.write_report(
        tmp_path / "report.md", sc, results, metrics_table(results), plant="paper", elapsed_s=1.0
    ).read_text()
    assert "below 0.02 m (x-y distance), 0.03 rad (heading) and 0.05 rad (each link)" in text
    monkeypatch.setattr(vd, "VISIBLE_XY_M", 2e-3)
    assert rp.visibility_text() == "2 mm / 1 mrad"


def test_scenario_without_robust_adaptive_reproduces_and_says_what_it_cannot_judge(tmp_path):
    """Oracle: the scenario's controller list — without robust_adaptive the claims needing it
    say so, the report and figures are written, no Fig. 5."""
    data = paper_dict()
    data["controller"]["names"] = ["computed_torque", "robust"]
    sc = parse_scenario(data, "two.toml")
    rep = reproduce(tmp_path, horizon=1.0, progress=False, timeseries=False, scenario=sc, jobs=1)
    assert set(rep.metrics.controller) == {"computed_torque", "robust"}
    text = (tmp_path / "report.md").read_text()
    part = text[text.index("## The paper's claims") :]
    assert part.count("needs `robust_adaptive` on `inertia_floor`") == 2
    assert "Theorem 2 is about `robust_adaptive`, which this reproduction does not run" in part
    assert not (tmp_path / "fig5_adaptive_coefficients.png").exists()
    assert (tmp_path / "fig2_computed_torque.png").stat().st_size > 1000


def test_console_says_the_faithful_failure_is_expected(capsys):
    """Oracle: README's faithful failure of computed torque (7.530 s, |theta2_dot| past 1000)
    after the predicted crossing of 0.775 kg m^2 at 6.74 s; one line per run, a finished
    run says whether it tracked."""
    sc = paper_scenario()
    run_with_progress(
        sc,
        [("computed_torque", "faithful"), ("computed_torque", "inertia_floor")],
        plant="paper",
        horizon=7.6,
        jobs=1,
        show=True,
    )
    out = capsys.readouterr().out
    lines = [ln.strip() for ln in out.splitlines() if " / " in ln]
    assert (
        "computed_torque / faithful: FAILED at 7.530 s (expected: I2(t) = 1 + sin 0.5t drops"
        " below the 100 Hz loop's critical inertia 0.775 kg m^2 at 6.74 s): diverged at"
        " t = 7.5300 s: |theta2_dot|"
    ) in lines[0]
    # at 7.6 s computed torque's platform is still converging (cf. Fig. 2): finished, not tracked
    assert lines[1].startswith(
        "computed_torque / inertia_floor: finished the 7.6 s horizon, NOT tracked: x-y distance"
    )
    assert len(lines) == 2
