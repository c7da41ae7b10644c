"""``report.md``: each claim of the paper with its verdict and the numbers behind it.

Every number in the report comes from the scenario and the run: the windows are
:data:`mobman.metrics.STEADY_STATE_WINDOW_S` and :data:`mobman.simulation.THETA_CHANGE_WINDOW_S`,
the thresholds the named constants below, the critical inertia of the joint-2 loop
:func:`mobman.reporting.loop_prediction.predict_joint2_loop` of the scenario's gains, control period and
``I2`` schedule, the divergence bounds :class:`mobman.plants.base.ODEChecks`.

A claim is judged only on what can judge it: a horizon shorter than a claim's window, a
run that did not finish or a controller the scenario does not run gives the verdict
:data:`CANNOT_JUDGE` with the reason, never a verdict computed from the wrong data.
A run *finished* when it reached the horizon; it *tracked* when, in addition, its RMS
errors over the steady-state window are below the ``TRACKED_*`` thresholds.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import NamedTuple

import numpy as np
import numpy.typing as npt
import pandas as pd

from mobman.metrics import STEADY_STATE_WINDOW_S
from mobman.params import PARAMETER_FIELDS, Sinusoid
from mobman.plants.base import ODEChecks
from mobman.scenario import Scenario
from mobman.simulation import THETA_CHANGE_WINDOW_S, SimulationResult
from mobman.reporting.loop_prediction import Joint2Prediction, joint2_gains
from mobman.reporting.loop_prediction import predictions as _predictions
from mobman.reporting.reproduction import FAITHFUL_VARIANT, FIGURE_NAMES, figure_name
from mobman.sampled_loop import time_inertia_reaches

#: An x-y error (m) is "visible" above this (1 mm): claims 1-2, "errors persist".
VISIBLE_XY_M = 1e-3
#: A heading or link error (rad) is "visible" above this (1 mrad).
VISIBLE_ANGLE_RAD = 1e-3
#: "Significantly smaller": below this fraction of *both* baselines, per channel (claim 3).
SIGNIFICANT_RATIO = 0.5
#: Theta_hat has converged when every entry changed by less than this fraction of its
#: final value over the last ``THETA_CHANGE_WINDOW_S`` (claim 4).
THETA_CONVERGED_REL = 0.01
#: A finished run *tracked* when its steady-state x-y RMS (m) is below this ...
TRACKED_XY_M = 0.05
#: ... its heading RMS (rad) below this ...
TRACKED_HEADING_RAD = 0.05
#: ... and each link's RMS (rad) below this.
TRACKED_LINK_RAD = 0.05

ADAPTIVE = "robust_adaptive"
BASELINES = ("computed_torque", "robust")
BASELINE_LABELS = {"computed_torque": "computed torque", "robust": "robust (constant Θ)"}

HOLDS, PARTLY_HOLDS, DOES_NOT_HOLD = "holds", "partly holds", "does not hold"
CANNOT_JUDGE = "cannot be judged"

TABLE_COLUMNS = [
    ("controller", "controller"), ("variant", "variant"), ("success", "success"), ("failed_at_s", "failed at (s)"),
    ("ss_xy_rms_m", "ss x-y RMS (m)"), ("ss_heading_rms_rad", "ss heading RMS (rad)"),
    ("ss_link1_rms_rad", "ss link 1 RMS (rad)"), ("ss_link2_rms_rad", "ss link 2 RMS (rad)"),
    ("rms_xy_m", "x-y RMS (m)"), ("tv_torque_wheels", "TV wheel torque (N m)"), ("tv_torque_arm", "TV arm torque (N m)"),
]
#: ``(metric, label, visible threshold, tracked threshold, unit)`` of the four error channels.
ERROR_CHANNELS = [
    ("ss_xy_rms_m", "x-y distance", VISIBLE_XY_M, TRACKED_XY_M, "m"),
    ("ss_heading_rms_rad", "heading", VISIBLE_ANGLE_RAD, TRACKED_HEADING_RAD, "rad"),
    ("ss_link1_rms_rad", "link 1", VISIBLE_ANGLE_RAD, TRACKED_LINK_RAD, "rad"),
    ("ss_link2_rms_rad", "link 2", VISIBLE_ANGLE_RAD, TRACKED_LINK_RAD, "rad"),
]
ERROR_METRICS = [(m, label) for m, label, *_ in ERROR_CHANNELS]
SS_COLUMNS = [m for m, *_ in ERROR_CHANNELS]

CLAIM_TEXT = {
    "ct": "Computed torque control leaves steady-state tracking errors (Fig. 2).",
    "robust": "Robust control without adaptation still leaves steady-state errors (Fig. 3).",
    "smaller": "The robust adaptive controller's tracking errors are significantly smaller than both baselines' (Fig. 4).",
    "theta": "The adaptive coefficients converge (Fig. 5).",
    "theorem2": "Theorem 2: with Table 1's uncertainty the closed loop is stable and all signals stay bounded.",
}

_EPS_S = 1e-9  # s, tolerance when comparing a horizon with a window


class Claim(NamedTuple):
    """One row of the claims table: the claim, its verdict (:data:`HOLDS`,
    :data:`PARTLY_HOLDS`, :data:`DOES_NOT_HOLD`, possibly qualified, or
    :data:`CANNOT_JUDGE`) and the evidence (the numbers, or why it cannot be judged)."""

    claim: str
    verdict: str
    evidence: str

    @property
    def judged(self) -> bool:
        return self.verdict != CANNOT_JUDGE


# --------------------------------------------------------------------------- formatting


def _fmt(v) -> str:
    if isinstance(v, (bool, np.bool_)):
        return "yes" if v else "**no**"
    if isinstance(v, str):
        return v
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "–"
    if isinstance(v, float):
        return f"{v:.3g}" if abs(v) < 1e4 else f"{v:.3e}"
    return str(v)


def markdown_table(df: pd.DataFrame, columns=TABLE_COLUMNS) -> str:
    head = "| " + " | ".join(c[1] for c in columns) + " |"
    sep = "|" + "|".join("---" for _ in columns) + "|"
    rows = ["| " + " | ".join(_fmt(r[c[0]]) for c in columns) + " |" for _, r in df.iterrows()]
    return "\n".join([head, sep, *rows])


def _g(x, fmt: str = "g") -> str:
    """A float, or a per-sample array shown as one value when all agree, else its range."""
    a = np.asarray(x, dtype=float)
    if a.ndim == 0 or np.all(a == a.flat[0]):
        return format(float(a.flat[0]), fmt)
    return f"{format(float(a.min()), fmt)}–{format(float(a.max()), fmt)} (per sample)"


def unit_text(unit: str) -> str:
    return unit.replace("^2", "²")


def visibility_text() -> str:
    """``"1 mm / 1 mrad"`` from :data:`VISIBLE_XY_M` and :data:`VISIBLE_ANGLE_RAD`."""
    return f"{VISIBLE_XY_M * 1e3:g} mm / {VISIBLE_ANGLE_RAD * 1e3:g} mrad"


def tracking_text() -> str:
    """The tracked thresholds, as stated in the report."""
    return (f"{TRACKED_XY_M:g} m (x-y distance), {TRACKED_HEADING_RAD:g} rad (heading) and "
            f"{TRACKED_LINK_RAD:g} rad (each link)")


def sinusoid_text(s, name: str = "I2") -> str:
    """``"I2(t) = 1 + sin 0.5t"`` for a :class:`~mobman.params.Sinusoid` (a constant: its value)."""
    if not isinstance(s, Sinusoid):
        return f"{name} = {_g(s)}"
    mean, amp, omega, phase = (np.asarray(getattr(s, f), dtype=float) for f in ("mean", "amplitude", "omega", "phase"))
    if any(a.ndim for a in (mean, amp, omega, phase)):
        return f"{name}(t) = {_g(mean)} + {_g(amp)} sin({_g(omega)}t + {_g(phase)}) (per sample)"
    mean, amp, omega, phase = float(mean), float(amp), float(omega), float(phase)
    if amp == 0.0 or omega == 0.0:
        return f"{name} = {mean + amp * math.sin(phase):g}"
    sign = "+" if amp > 0 else "-"
    coef = "" if abs(amp) == 1.0 else f"{abs(amp):g} "
    if phase == 0.0:
        arg = f"sin {omega:g}t"
    elif abs(phase - math.pi / 2) < 1e-12:
        arg = f"cos {omega:g}t"
    else:
        arg = f"sin({omega:g}t + {phase:.4g})"
    return f"{name}(t) = {mean:g} {sign} {coef}{arg}"


def time_text(t: float) -> str:
    """``"3π ≈ 9.42 s"`` when ``t`` is a whole multiple of π, else ``"6.74 s"``."""
    n = t / math.pi
    if abs(n - round(n)) < 1e-9 and round(n) > 0:
        return f"{round(n) if round(n) != 1 else ''}π ≈ {t:.2f} s"
    return f"{t:.2f} s"


def _rate_text(period_s: float) -> str:
    return f"{1.0 / period_s:g} Hz"


# --------------------------------------------------------------------------- verdicts


def _row(df: pd.DataFrame, ctrl: str, variant: str):
    sel = df[(df.controller == ctrl) & (df.variant == variant)]
    return None if sel.empty else sel.iloc[0]


def covers(horizon_s: float, window_s: float) -> bool:
    """Whether a run of ``horizon_s`` (s) contains the whole final window ``window_s`` (s)."""
    return horizon_s + _EPS_S >= window_s


def tracking_status(row: Mapping, horizon_s: float) -> tuple[bool | None, str]:
    """``(tracked, why)`` of one metrics row: ``True`` when the run finished and every
    steady-state RMS is below its ``TRACKED_*`` threshold, ``False`` with the channels
    that are not, ``None`` (cannot be judged) when the run did not finish or the horizon
    is shorter than the steady-state window."""
    if not bool(row["success"]):
        return None, f"did not finish (failed at {float(row['failed_at_s']):.3f} s)"
    if not covers(horizon_s, STEADY_STATE_WINDOW_S):
        return None, (f"horizon {horizon_s:g} s shorter than the {STEADY_STATE_WINDOW_S:g} s steady-state window")
    values = [float(row[m]) for m, *_ in ERROR_CHANNELS]
    if not all(np.isfinite(values)):
        return None, "no steady-state metrics"
    misses = [f"{label} {v:.3g} {unit} ≥ {thr:g} {unit}"
              for (m, label, _, thr, unit), v in zip(ERROR_CHANNELS, values) if not v < thr]
    if misses:
        return False, "; ".join(misses)
    return True, ""


def persistence_verdict(row: Mapping) -> tuple[str, list[str], list[str]]:
    """Claims 1-2 ("errors persist"): ``(verdict, above, below)``; :data:`HOLDS` when every
    channel's steady-state RMS is above its visible threshold (:data:`VISIBLE_XY_M`,
    :data:`VISIBLE_ANGLE_RAD`), :data:`PARTLY_HOLDS` when some are, else :data:`DOES_NOT_HOLD`."""
    big = [f"{label} {row[m]:.3g}" for m, label, vis, *_ in ERROR_CHANNELS if row[m] > vis]
    small = [f"{label} {row[m]:.3g}" for m, label, vis, *_ in ERROR_CHANNELS if not row[m] > vis]
    verdict = HOLDS if len(big) == len(ERROR_CHANNELS) else (PARTLY_HOLDS if big else DOES_NOT_HOLD)
    return verdict, big, small


def improvement_verdict(ra: Mapping, ct: Mapping, rb: Mapping) -> tuple[str, int, list[str]]:
    """Claim 3: ``(verdict, channels better, evidence per channel)``; a channel counts when
    the robust adaptive RMS is below :data:`SIGNIFICANT_RATIO` times *both* baselines'."""
    ratios, better = [], 0
    for m, label in ERROR_METRICS:
        r_ct, r_rb = ra[m] / ct[m], ra[m] / rb[m]
        ratios.append(f"{label}: {ra[m]:.3g} = {r_ct:.2g}× CT, {r_rb:.2g}× robust")
        better += bool(r_ct < SIGNIFICANT_RATIO and r_rb < SIGNIFICANT_RATIO)
    n = len(ERROR_METRICS)
    verdict = HOLDS if better == n else (PARTLY_HOLDS if better else DOES_NOT_HOLD)
    return verdict, better, ratios


def theta_relative_change(t: npt.ArrayLike, theta: npt.ArrayLike, window_s: float = THETA_CHANGE_WINDOW_S):
    """``(rel, slope)`` of a controller-state history: ``theta (nt, ns)`` at times ``t (nt,)``;
    ``rel (ns,)`` = ``|theta(T) - theta(T - window)| / |theta(T)|``, ``slope (ns,)`` per s."""
    t, theta = np.asarray(t, dtype=float), np.asarray(theta, dtype=float)
    k0 = int(np.searchsorted(t, t[-1] - window_s - 1e-12))
    change = theta[-1] - theta[k0]
    rel = np.abs(change) / np.maximum(np.abs(theta[-1]), 1e-12)
    slope = change / (t[-1] - t[k0]) if t[-1] > t[k0] else np.full_like(change, np.nan)
    return rel, slope


def convergence_verdict(rel: npt.ArrayLike) -> str:
    """Claim 4: :data:`HOLDS` when every entry's relative change is below
    :data:`THETA_CONVERGED_REL`, :data:`PARTLY_HOLDS` when the median is, else :data:`DOES_NOT_HOLD`."""
    rel = np.asarray(rel, dtype=float)
    if rel.max() < THETA_CONVERGED_REL:
        return HOLDS
    return PARTLY_HOLDS if np.median(rel) < THETA_CONVERGED_REL else DOES_NOT_HOLD


def _missing_or_unfinished(rows: Mapping[str, object], variant: str) -> str | None:
    for name, row in rows.items():
        if row is None:
            return f"needs `{name}` on `{variant}`, which this reproduction does not run (not in the scenario's controllers)"
    for name, row in rows.items():
        if not bool(row["success"]):
            return (f"`{name}` / `{variant}` did not finish (failed at {float(row['failed_at_s']):.3f} s), "
                    "so it has no steady state")
    return None


def _short(horizon_s: float, window_s: float, what: str) -> str | None:
    if covers(horizon_s, window_s):
        return None
    return f"the horizon {horizon_s:g} s is shorter than the {window_s:g} s {what}"


def claims(
    df: pd.DataFrame,
    variant: str,
    *,
    horizon_s: float,
    theta: tuple[npt.ArrayLike, npt.ArrayLike] | None = None,
    faithful: Mapping[str, Joint2Prediction] | None = None,
    faithful_variant: str = FAITHFUL_VARIANT,
) -> list[Claim]:
    """Each claim of the paper (spec section 9) with its verdict and evidence.

    ``df``: metrics rows (``controller``, ``variant``, ``success``, ``failed_at_s``,
    ``failure`` and the ``ss_*`` columns of :func:`mobman.metrics.summary_metrics`);
    ``variant``: the one the claims are judged on; ``horizon_s`` (s): the runs' horizon;
    ``theta``: ``(t (nt,), Theta_hat (nt, 8))`` of the robust adaptive run on ``variant``
    (claim 4; ``None``: cannot be judged); ``faithful``: the joint-2 loop prediction of each
    controller on ``faithful_variant`` (Theorem 2), or ``None``.
    """
    ss = STEADY_STATE_WINDOW_S
    out: list[Claim] = []
    rows = {c: _row(df, c, variant) for c in (*BASELINES, ADAPTIVE)}

    for key, ctrl in (("ct", "computed_torque"), ("robust", "robust")):
        why = _missing_or_unfinished({ctrl: rows[ctrl]}, variant) or _short(horizon_s, ss, "steady-state window")
        if why:
            out.append(Claim(CLAIM_TEXT[key], CANNOT_JUDGE, why))
            continue
        verdict, big, small = persistence_verdict(rows[ctrl])
        out.append(Claim(CLAIM_TEXT[key], verdict, (
            f"{BASELINE_LABELS[ctrl]}, last {ss:g} s RMS: above {visibility_text()}: {', '.join(big) or 'none'}; "
            f"below: {', '.join(small) or 'none'}")))

    why = _missing_or_unfinished(rows, variant) or _short(horizon_s, ss, "steady-state window")
    if why:
        out.append(Claim(CLAIM_TEXT["smaller"], CANNOT_JUDGE, why))
    else:
        verdict, better, ratios = improvement_verdict(rows[ADAPTIVE], rows["computed_torque"], rows["robust"])
        out.append(Claim(CLAIM_TEXT["smaller"], verdict, (
            f"robust adaptive, last {ss:g} s RMS ('significantly' read as < {SIGNIFICANT_RATIO:g}× both baselines; "
            f"{better}/{len(ERROR_METRICS)} metrics): " + "; ".join(ratios))))

    window = THETA_CHANGE_WINDOW_S
    why = (_missing_or_unfinished({ADAPTIVE: rows[ADAPTIVE]}, variant)
           or _short(horizon_s, ss, f"steady-state window in which the {window:g} s change of Θ̂ is judged")
           or _short(horizon_s, window, "window of the Θ̂ change"))
    if why is None and (theta is None or np.asarray(theta[1]).size == 0):
        why = "the robust adaptive run has no recorded Θ̂ history"
    if why:
        out.append(Claim(CLAIM_TEXT["theta"], CANNOT_JUDGE, why))
    else:
        t, th = np.asarray(theta[0], dtype=float), np.asarray(theta[1], dtype=float)
        rel, slope = theta_relative_change(t, th, window)
        worst = int(np.argmax(rel))
        half = th.shape[-1] // 2
        out.append(Claim(CLAIM_TEXT["theta"], convergence_verdict(rel), (
            f"relative change of Θ̂ over the last {window:g} s: median {np.median(rel):.2%}, worst {rel[worst]:.1%} "
            f"(Θ̂{1 + worst // half},{1 + worst % half} = {th[-1, worst]:.3g}, still moving at {slope[worst]:+.3g}/s; "
            f"converged read as every entry < {THETA_CONVERGED_REL:.0%}); "
            f"final Θ̂1 = {np.round(th[-1, :half], 3).tolist()}, Θ̂2 = {np.round(th[-1, half:], 3).tolist()}")))

    out.append(_theorem2(df, horizon_s, faithful or {}, faithful_variant))
    return out


def _theorem2(df: pd.DataFrame, horizon_s: float, faithful: Mapping[str, Joint2Prediction], variant: str) -> Claim:
    text = CLAIM_TEXT["theorem2"]
    present = [c for c in dict.fromkeys([*BASELINES, ADAPTIVE, *df.controller]) if _row(df, c, variant) is not None]
    if not present:
        return Claim(text, CANNOT_JUDGE, f"the scenario has no `{variant}` variant (its parameters as given) in this reproduction")
    ra = _row(df, ADAPTIVE, variant)
    if ra is None:
        return Claim(text, CANNOT_JUDGE, f"Theorem 2 is about `{ADAPTIVE}`, which this reproduction does not run")
    pred = faithful.get(ADAPTIVE)
    sampled = pred is None or pred.mode == "zoh"
    qual = " for the sampled loop" if sampled else ""
    parts = []
    for c in present:
        r = _row(df, c, variant)
        if bool(r["success"]):
            parts.append(f"{c} finishes the {horizon_s:g} s horizon")
        else:
            parts.append(f"{c} fails at {float(r['failed_at_s']):.2f} s ({str(r['failure']).split(' at ')[0]})")
    t_exp = float(np.min(pred.t_expected_failure_s)) if pred is not None else math.inf
    where = (f"`{variant}` at {pred.period_s:g} s" + (" (zero-order hold)" if sampled else " (continuous)")
             if pred is not None else f"`{variant}`")
    prediction = (f"; the joint-2 loop analysis predicts the loss of stability at {t_exp:.2f} s" if math.isfinite(t_exp)
                  else "")
    evidence = f"{where}: " + "; ".join(parts) + prediction
    if not bool(ra["success"]):
        return Claim(text, DOES_NOT_HOLD + qual, evidence)
    why = _short(horizon_s, STEADY_STATE_WINDOW_S, "steady-state window")
    if why is None and math.isfinite(t_exp) and horizon_s < t_exp:
        why = f"the horizon {horizon_s:g} s ends before the predicted loss of stability at {t_exp:.2f} s"
    if why:
        return Claim(text, CANNOT_JUDGE, f"{why} ({evidence})")
    return Claim(text, HOLDS + qual, evidence)


def explain_failure(pred: Joint2Prediction | None, failed_at_s: float) -> str:
    """Why a run failed, as the joint-2 loop analysis sees it: ``"expected: ..."`` when it
    failed once ``I2(t)`` was below the critical inertia (or zero), else ``"unexpected: ..."``."""
    if pred is None:
        return "unexpected: no joint-2 loop analysis for this controller"
    t_below = float(np.min(pred.t_below_s))
    t_sing = float(np.min(pred.t_singular_s))
    i2 = sinusoid_text(pred.I2)
    if math.isfinite(t_below) and failed_at_s + _EPS_S >= t_below and not t_below > t_sing:
        return (f"expected: {i2} drops below the {_rate_text(pred.period_s)} loop's critical inertia "
                f"{_g(pred.critical_inertia, '.3g')} kg m^2 at {t_below:.2f} s")
    if math.isfinite(t_sing) and failed_at_s + _EPS_S >= t_sing:
        return f"expected: {i2} reaches 0 (singular mass matrix) at {t_sing:.2f} s"
    if pred.mode == "zoh" and math.isfinite(float(np.min(pred.critical_inertia))):
        return (f"unexpected: {i2} stays above the {_rate_text(pred.period_s)} loop's critical inertia "
                f"{_g(pred.critical_inertia, '.3g')} kg m^2 until then")
    return "unexpected: not predicted by the joint-2 loop analysis"


def run_line(ctrl: str, variant: str, res: SimulationResult, horizon_s: float, pred: Joint2Prediction | None) -> str:
    """One console line for a finished or failed run of a batch of one (``mobman reproduce``)."""
    if not bool(res.success[0]):
        return (f"{ctrl} / {variant}: FAILED at {float(res.failed_at_s[0]):.3f} s "
                f"({explain_failure(pred, float(res.failed_at_s[0]))}): {res.message[0]}")
    row = {"success": True, "failed_at_s": math.nan, **{m: float(res.metrics[m][0]) for m in SS_COLUMNS}}
    tracked, why = tracking_status(row, horizon_s)
    if tracked is None:
        state = f"tracking not judged: {why}"
    elif tracked:
        state = (f"tracked (last {STEADY_STATE_WINDOW_S:g} s RMS below {TRACKED_XY_M:g} m / "
                 f"{TRACKED_HEADING_RAD:g} rad / {TRACKED_LINK_RAD:g} rad: x-y {row['ss_xy_rms_m']:.3g} m)")
    else:
        state = f"NOT tracked: {why}"
    return f"{ctrl} / {variant}: finished the {horizon_s:g} s horizon, {state}"


# --------------------------------------------------------------------------- the report


def _horizon(results: Mapping[tuple[str, str], SimulationResult]) -> float:
    return max(float(r.t[-1]) for r in results.values() if r.t.size)


def display_table(df: pd.DataFrame, horizon_s: float) -> pd.DataFrame:
    """The metrics rows as the report shows them: ``success`` is ``yes`` only for a run
    that finished *and* tracked (else ``finished, not tracked`` / ``finished, tracking not
    judged`` / ``no``); the ``ss_*`` columns are blank when the horizon is shorter than the
    steady-state window (they would be averages over the whole run)."""
    shown = df.copy()
    cells = []
    for _, r in df.iterrows():
        tracked, _ = tracking_status(r, horizon_s)
        if not bool(r["success"]):
            cells.append(False)
        elif tracked:
            cells.append(True)
        else:
            cells.append("finished, **not tracked**" if tracked is False else "finished, tracking not judged")
    shown["success"] = pd.Series(cells, index=df.index, dtype=object)
    if not covers(horizon_s, STEADY_STATE_WINDOW_S):
        for m in SS_COLUMNS:
            shown[m] = np.nan
    return shown


def outcome_table(df: pd.DataFrame, horizon_s: float) -> str:
    """``| controller | variant | finished | failed at (s) | tracked | why not |``."""
    lines = ["| controller | variant | finished | failed at (s) | tracked | why not tracked |", "|---|---|---|---|---|---|"]
    for _, r in df.iterrows():
        tracked, why = tracking_status(r, horizon_s)
        lines.append(f"| {r['controller']} | {r['variant']} | {_fmt(bool(r['success']))} | {_fmt(float(r['failed_at_s']))} | "
                     f"{'–' if tracked is None else _fmt(tracked)} | {why or '–'} |")
    return "\n".join(lines)


def _floors_text(floors: Mapping[str, object]) -> str:
    return ", ".join(f"{name} at {_g(v)} {unit_text(PARAMETER_FIELDS[name][0])}" for name, v in floors.items()
                     if np.all(np.isfinite(np.asarray(v, dtype=float))))


def _collapse(per_controller: Mapping[str, str]) -> str:
    values = list(dict.fromkeys(per_controller.values()))
    if len(values) == 1:
        return values[0]
    return "; ".join(f"{c}: {v}" for c, v in per_controller.items())


def _variant_facts(scenario: Scenario, name: str, preds: Mapping[str, Joint2Prediction]) -> str:
    """What the scenario makes of a variant: period and mode, floors, the critical inertia
    and when I2(t) drops below it or reaches 0."""
    period, mode, dt = scenario.control_period(name), scenario.mode(name), scenario.dt(name)
    loop = (f"controller every {period:g} s (zero-order hold), plant step {dt:g} s" if mode == "zoh"
            else f"controller at every RK4 stage (step {dt:g} s; a continuous PD loop is stable for every I2 > 0)")
    floors = scenario.variant(name).floors
    parts = [loop, f"floors {_floors_text(floors)}" if floors else "no floors"]
    if preds:
        p0 = next(iter(preds.values()))
        parts.append(f"actual {sinusoid_text(p0.I2)}")

        def one(p: Joint2Prediction) -> str:
            bits = []
            if p.mode == "zoh":
                jc = float(np.min(p.critical_inertia))
                s = f"critical inertia of the joint-2 loop {_g(p.critical_inertia, '.4g')} kg m²"
                fl = float(np.max(p.floor))
                if math.isfinite(fl) and fl > 0:
                    s += f" (I2 floor {fl:g} kg m², {abs(fl / jc - 1):.0%} {'above' if fl > jc else 'below'} it)"
                tb = float(np.min(p.t_below_s))
                s += f"; I2(t) below it from t = {tb:.2f} s" if math.isfinite(tb) else "; I2(t) never below it"
                bits.append(s)
            ts = float(np.min(p.t_singular_s))
            bits.append(f"I2(t) reaches 0 at t = {time_text(ts)}" if math.isfinite(ts) else "I2(t) never reaches 0")
            return "; ".join(bits)

        parts.append(_collapse({c: one(p) for c, p in preds.items()}))
    return "; ".join(parts)


def write_report(path: Path, scenario: Scenario, results: Mapping[tuple[str, str], SimulationResult], df: pd.DataFrame,
                 *, plant: str, elapsed_s: float, timeseries: bool = True) -> Path:
    """Write ``report.md`` (atomically) for ``results`` of ``scenario`` and their metrics ``df``."""
    variant = scenario.model.default_variant
    horizon = _horizon(results)
    ss, tw = STEADY_STATE_WINDOW_S, THETA_CHANGE_WINDOW_S
    T = scenario.control_period(variant)
    ran = list(dict.fromkeys(c for c, _ in results))
    faithful_ran = any(v == FAITHFUL_VARIANT for _, v in results)
    faithful_preds = _predictions(scenario, ran, FAITHFUL_VARIANT) if FAITHFUL_VARIANT in scenario.variants else {}
    loop = "zero-order hold" if scenario.mode(variant) == "zoh" else "continuous: at every RK4 stage"
    lines = [
        "# Reproduction of Peng, Yu & Wang (2014), Figs. 2-5",
        "",
        (f"Generated by `mobman reproduce` on the **{plant}** plant in {elapsed_s:.1f} s. Scenario: "
        f"`{scenario.source}`; horizon {horizon:g} s; controller sampled every {T} s "
        f"({loop}); plant RK4 step {scenario.dt(variant)} s. Steady state (ss) = the last {ss:g} s."),
        "",
    ]
    if not covers(horizon, ss):
        lines += [
            (f"**The horizon ({horizon:g} s) is shorter than the {ss:g} s steady-state window**"
            f" (`mobman.metrics.STEADY_STATE_WINDOW_S`; the Θ̂ change is judged over the last {tw:g} s of it,"
            " `mobman.simulation.THETA_CHANGE_WINDOW_S`): the ss columns would be averages over the whole run and are"
            " left blank, no run is judged tracked or not, and the claims that need the window cannot be judged"
            " (below, with the reason)."),
            "",
        ]
    lines += ["## Variants", ""]
    for name in scenario.variants:
        mark = " (**default**)" if name == variant else ""
        desc = scenario.variant(name).description
        facts = _variant_facts(scenario, name, _predictions(scenario, ran, name))
        lines.append(f"- `{name}`{mark}: {desc + ' — ' if desc else ''}computed from the scenario: {facts}.")
    lines += ["", "## Metrics", "", markdown_table(display_table(df, horizon)), "",
              "All metrics per run are in `metrics.csv`"
              + ("; full time series in `timeseries_*.csv`." if timeseries else "."), ""]
    lines += [
        "## Finished and tracked",
        "",
        (f"A run *finished* when it reached the {horizon:g} s horizon without a failure; it *tracked* when, in addition,"
        f" its RMS errors over the last {ss:g} s are below {tracking_text()} (`TRACKED_*` in"
        " `mobman.reporting.report`). The `success` column above says `yes` only for a run that did both."),
        "",
        outcome_table(df, horizon),
        "",
    ]
    ra = results.get((ADAPTIVE, variant))
    theta = (ra.t, ra.controller_state[0]) if ra is not None and ra.controller_state.shape[-1] else None
    lines += ["## The paper's claims", "", "| claim | verdict | evidence |", "|---|---|---|"]
    for c, v, ev in claims(df, variant, horizon_s=horizon, theta=theta, faithful=faithful_preds):
        lines.append(f"| {c} | **{v}** | {ev} |")
    lines += [""]
    lines += _link2_paragraph(scenario, results, df, variant, horizon)
    lines += _faithful_section(scenario, df, plant, faithful_preds, faithful_ran, ran, horizon)
    lines += _other_runs(df, variant, horizon)
    lines += [
        ("The same controllers on the SymPy rigid-body model and on MuJoCo: `mobman reproduce --plant symbolic|mujoco`"
        " (this report for that plant) or `mobman plants` (all three plants in one table, with MuJoCo's wheel slip)."),
        "",
        "## Figures",
        "",
    ]
    figs = [f"`{figure_name(c)}`" for c in ran]
    lines += [
        f"- {', '.join(figs)}: panels (a)-(e) of the paper plus heading error and torques (default variant"
        + ("; red dotted line: where the faithful variant fails)." if faithful_ran else ")."),
    ]
    if ra is not None and theta is not None:
        lines.append("- `fig5_adaptive_coefficients.png`: Θ̂1, Θ̂2.")
    lines += [(f"- `comparison_errors.png`: the {'three ' if len(ran) == len(FIGURE_NAMES) else ''}controllers' errors"
              " on log axes."), ""]
    from mobman.io import write_text

    write_text(path, "\n".join(lines))
    return path


def _link2_paragraph(scenario: Scenario, results, df, variant: str, horizon: float) -> list[str]:
    ss = STEADY_STATE_WINDOW_S
    ra = results.get((ADAPTIVE, variant))
    row = _row(df, ADAPTIVE, variant)
    if ra is None or row is None or not bool(row["success"]) or not covers(horizon, ss) \
            or not ra.controller_state.shape[-1] or "e_arm" not in ra.signals:
        return []  # the analysis needs the robust adaptive run's last window
    g = ra.controller_state.shape[-1] // 2
    gains = scenario.controller(ADAPTIVE).gains
    sched = scenario.schedule(variant)
    win = ra.t >= ra.t[-1] - ss - 1e-12
    grav = np.array([float(sched(t).m2 * sched(t).g * sched(t).l2 * abs(np.sin(x)))
                     for t, x in zip(ra.t[win], ra.x[0, win, 4])])
    kappa2, k = joint2_gains(gains)
    kp2 = np.asarray(kappa2) * np.asarray(k)
    th2 = ra.controller_state[0, -1, g:]
    psi_bound = float(np.max(np.abs(ra.e_arm[0, win, 1])))
    mu2 = np.asarray(gains.mu2, dtype=float)
    nom = scenario.nominal
    return [
        ("**Why link 2 is worse under the robust laws.** Eq. (44) has no gravity term, so the robust and robust"
        f" adaptive laws leave the actual F2 = m2(t) g l2 sin θ2 (up to {grav.max():.3g} N m in the last {ss:g} s) to the"
        f" feedback κ2 r and the bound Θ2ᵀΨ2. The static error that F2 alone forces through κ2 k = {_g(kp2, '.0f')} N m/rad is"
        f" up to {grav.max() / float(np.min(kp2)):.3g} rad (observed max |e2| in the window: {psi_bound:.3g} rad). The"
        f" σ-modification (μ2 = {_g(np.diagonal(mu2, axis1=-2, axis2=-1))}) keeps Θ̂2 small (final"
        f" {np.round(th2, 3).tolist()}), far below what would cancel F2. Computed torque feeds forward the nominal gravity"
        f" m2 g l2 sin θ2 ({_g(nom.m2)} × {_g(nom.g)} × {_g(nom.l2)} N m) and so tracks link 2 better, but keeps"
        " platform errors because its nominal inverse dynamics are wrong (the nominal masses differ from the actual)."),
        "",
    ]


def _faithful_section(scenario: Scenario, df, plant: str, preds: Mapping[str, Joint2Prediction],
                      faithful_ran: bool, ran, horizon: float) -> list[str]:
    lines = ["## What happens with the faithful parameters, and why", ""]
    if FAITHFUL_VARIANT not in scenario.variants or not faithful_ran:
        return lines + [(f"The scenario has no `{FAITHFUL_VARIANT}` variant (its parameters as given) in this"
                        " reproduction: nothing to analyse."), ""]
    sched = scenario.schedule(FAITHFUL_VARIANT)
    I2 = sched.varying.get("I2", sched.base.I2)
    t_sing = float(np.min(time_inertia_reaches(0.0, *_shape(I2), floor=sched.floors.get("I2", -math.inf))))
    also = []
    for name, s in sched.varying.items():
        if name == "I2" or PARAMETER_FIELDS[name][0] not in ("kg", "kg m^2"):
            continue
        t0 = float(np.min(time_inertia_reaches(0.0, *_shape(s), floor=sched.floors.get(name, -math.inf))))
        if math.isfinite(t0):
            also.append(f"`{sinusoid_text(s, name)}` reaches 0 at t = {time_text(t0)}")
    if math.isfinite(t_sing):
        first = (f"The `{FAITHFUL_VARIANT}` variant's actual `{sinusoid_text(I2)}` reaches 0 at t = {time_text(t_sing)}"
                 + (f" ({'; '.join(also)})" if also else "")
                 + ", where the plant's reduced mass matrix `diag(m012, [[J33, I12], [I12, I12]], I2)` becomes singular.")
    else:
        first = f"The `{FAITHFUL_VARIANT}` variant's actual `{sinusoid_text(I2)}` never reaches 0."
    checks = ODEChecks()
    stop = (f"the simulator stops each run when a velocity passes {checks.max_speed:g} (m/s, rad/s), a coordinate"
            f" {checks.max_position:g} (m, rad) or the reduced mass matrix's condition number {checks.max_condition:g}"
            " (`mobman.plants.base.ODEChecks`; failure recorded as data)")
    zoh = {c: p for c, p in preds.items() if p.mode == "zoh"}
    if zoh:
        def law(c: str, p: Joint2Prediction) -> str:
            kappa2, k = joint2_gains(scenario.controller(c).gains)
            I_nom = scenario.nominal.I2
            Kd, Kp = np.asarray(I_nom) * np.asarray(k) + np.asarray(kappa2), np.asarray(kappa2) * np.asarray(k)
            tb = float(np.min(p.t_below_s))
            s = (f"with Kd = {_g(Kd, '.4g')} N m s and Kp = {_g(Kp, '.4g')} N m, held over T = {p.period_s:g} s; on an inertia J the"
                 f" zero-order-hold error map is stable only for J > {_g(p.critical_inertia, '.4g')} kg m²"
                 " (`mobman.sampled_loop.critical_inertia`, spectral radius of the 2×2 discrete map = 1;"
                 f" ≈ Kd T / 2 = {_g(Kd * p.period_s / 2, '.4g')}). ")
            s += (f"I2(t) drops below that at t = {tb:.2f} s (`mobman.sampled_loop.time_inertia_below`)"
                  if math.isfinite(tb) else "I2(t) never drops below that")
            return s

        earlier = any(float(np.min(p.t_below_s)) < t_sing for p in zoh.values())
        body = (("The analysis of the sampled loop predicts an earlier failure. " if earlier else "")
                + "Every controller applies to joint 2 the PD law `u = (I2_nom k + κ2) ė + κ2 k e` "
                + _collapse({c: law(c, p) for c, p in zoh.items()})
                + f"; the error then grows geometrically and {stop}:")
    else:
        body = f"The controllers are not sampled with a zero-order hold here (no discrete-loop analysis); {stop}:"
    lines += [first + " " + body, ""]
    if plant != "paper":
        rates = ", ".join(dict.fromkeys(_rate_text(p.period_s) for p in zoh.values())) or "sampled"
        lines += [
            (f"(This analysis is for the paper's Section 6 model. On the `{plant}` plant joint 2's inertia is the"
            f" rigid-body `I2 + m2 l2^2` (both vary with the schedule), so the {rates} loop crosses its"
            " stability limit later; the failure times below are this plant's.)"),
            "",
        ]
    for c in ran:
        r = _row(df, c, FAITHFUL_VARIANT)
        if r is None:
            continue
        if bool(r["success"]):
            p = preds.get(c)
            t_exp = float(np.min(p.t_expected_failure_s)) if p is not None else math.inf
            lines.append(f"- `{c}`: finishes the {horizon:g} s horizon"
                         + (f" (it ends before the predicted loss of stability at {t_exp:.2f} s)"
                            if math.isfinite(t_exp) and t_exp > horizon else ""))
        else:
            t_f = float(r["failed_at_s"])
            lines.append(f"- `{c}`: fails at t = {t_f:.3f} s — {r['failure']} ({explain_failure(preds.get(c), t_f)})")
    lines += ["", "Named resolutions (all in the scenario file):", ""]
    default = scenario.model.default_variant
    for name in scenario.variants:
        if name == FAITHFUL_VARIANT:
            continue
        mark = " (default)" if name == default else ""
        lines.append(f"- `{name}`{mark}: {_resolution_text(scenario, name, _predictions(scenario, ran, name))}.")
    if math.isfinite(t_sing):
        lines += ["", (f"No resolution can run the `{FAITHFUL_VARIANT}` schedule literally through t = {time_text(t_sing)}:"
                  " the plant itself has no dynamics for joint 2 there.")]
    return lines + [""]


def _resolution_text(scenario: Scenario, name: str, preds: Mapping[str, Joint2Prediction]) -> str:
    """How a variant resolves the faithful variant's failure, in one sentence."""
    period, mode = scenario.control_period(name), scenario.mode(name)
    floors = scenario.variant(name).floors
    how = (f"controller every {period:g} s" if mode == "zoh"
           else "controller evaluated at every RK4 stage (the loop of the paper's proof)")
    how += f", floors {_floors_text(floors)}" if floors else ", no floors"

    def one(p: Joint2Prediction) -> str:
        tb, ts = float(np.min(p.t_below_s)), float(np.min(p.t_singular_s))
        if p.mode == "zoh":
            jc = float(np.min(p.critical_inertia))
            s = f"the {_rate_text(p.period_s)} loop's critical inertia is {_g(p.critical_inertia, '.4g')} kg m²"
            fl = float(np.max(p.floor))
            if math.isfinite(fl) and fl > 0:
                s += f", the I2 floor {abs(fl / jc - 1):.0%} {'above' if fl > jc else 'below'} it"
            s += (f": I2(t) drops below it at t = {tb:.2f} s and" if math.isfinite(tb)
                  else ": I2(t) never drops below it and")
        else:
            s = "a continuous PD loop is stable for every I2 > 0, and I2(t)"
        return s + (f" reaches 0 at t = {time_text(ts)}" if math.isfinite(ts) else " never reaches 0")

    return how + ("; " + _collapse({c: one(p) for c, p in preds.items()}) if preds else "")


def _shape(s) -> tuple:
    if isinstance(s, Sinusoid):
        return (s.mean, s.amplitude, s.omega, s.phase)
    return (s, 0.0, 0.0, 0.0)


def _other_runs(df: pd.DataFrame, variant: str, horizon: float) -> list[str]:
    """One line per run on a variant other than the default and the faithful one."""
    out = []
    shown = display_table(df, horizon)
    for i, r in df.iterrows():
        if r["variant"] in (variant, FAITHFUL_VARIANT):
            continue
        tracked, why = tracking_status(r, horizon)
        state = ("finished and tracked" if tracked else f"finished, not tracked ({why})" if tracked is False
                 else f"tracking not judged ({why})" if bool(r["success"]) else why)
        r = shown.loc[i]  # ss columns blank when the horizon is shorter than the window
        out.append(
            f"`{r['controller']}` on `{r['variant']}`: {state}; ss x-y RMS {_fmt(float(r['ss_xy_rms_m']))} m, "
            f"ss link 1/2 RMS {_fmt(float(r['ss_link1_rms_rad']))} / {_fmt(float(r['ss_link2_rms_rad']))} rad, "
            f"TV arm torque {_fmt(float(r['tv_torque_arm']))} N m.")
        out.append("")
    return out
