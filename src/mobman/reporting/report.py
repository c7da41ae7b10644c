"""``report.md``: each claim of the paper with its verdict and the numbers behind it."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd

from mobman.scenario import Scenario
from mobman.simulation import SimulationResult
from mobman.stability import critical_inertia, time_inertia_below

TABLE_COLUMNS = [
    ("controller", "controller"), ("variant", "variant"), ("success", "success"), ("failed_at_s", "failed at (s)"),
    ("ss_xy_rms_m", "ss x-y RMS (m)"), ("ss_heading_rms_rad", "ss heading RMS (rad)"),
    ("ss_link1_rms_rad", "ss link 1 RMS (rad)"), ("ss_link2_rms_rad", "ss link 2 RMS (rad)"),
    ("rms_xy_m", "x-y RMS (m)"), ("tv_torque_wheels", "TV wheel torque (N m)"), ("tv_torque_arm", "TV arm torque (N m)"),
]
ERROR_METRICS = [
    ("ss_xy_rms_m", "x-y distance"), ("ss_heading_rms_rad", "heading"),
    ("ss_link1_rms_rad", "link 1"), ("ss_link2_rms_rad", "link 2"),
]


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


def _row(df, ctrl, variant):
    sel = df[(df.controller == ctrl) & (df.variant == variant)]
    return None if sel.empty else sel.iloc[0]


def claims(df: pd.DataFrame, results: dict[tuple[str, str], SimulationResult], variant: str) -> list[tuple[str, str, str]]:
    """``(claim, verdict, evidence)`` for each claim of the paper (spec section 9)."""
    ct, rb, ra = (_row(df, c, variant) for c in ("computed_torque", "robust", "robust_adaptive"))
    out = []
    visible = {"ss_xy_rms_m": 1e-3, "ss_heading_rms_rad": 1e-3, "ss_link1_rms_rad": 1e-3, "ss_link2_rms_rad": 1e-3}

    def persists(row, name):
        big = [f"{label} {row[m]:.3g}" for m, label in ERROR_METRICS if row[m] > visible[m]]
        small = [f"{label} {row[m]:.3g}" for m, label in ERROR_METRICS if row[m] <= visible[m]]
        verdict = "holds" if len(big) == len(ERROR_METRICS) else ("partly holds" if big else "does not hold")
        ev = (f"{name}, last 5 s RMS: above 1 mm / 1 mrad: {', '.join(big) or 'none'}; "
              f"below: {', '.join(small) or 'none'}")
        return verdict, ev

    v, ev = persists(ct, "computed torque")
    out.append(("Computed torque control leaves steady-state tracking errors (Fig. 2).", v, ev))
    v, ev = persists(rb, "robust (constant Θ)")
    out.append(("Robust control without adaptation still leaves steady-state errors (Fig. 3).", v, ev))
    ratios = []
    better = 0
    for m, label in ERROR_METRICS:
        r_ct, r_rb = ra[m] / ct[m], ra[m] / rb[m]
        ratios.append(f"{label}: {ra[m]:.3g} = {r_ct:.2g}× CT, {r_rb:.2g}× robust")
        better += (r_ct < 0.5) and (r_rb < 0.5)
    verdict = "holds" if better == len(ERROR_METRICS) else ("partly holds" if better else "does not hold")
    out.append((
        "The robust adaptive controller's tracking errors are significantly smaller than both baselines' (Fig. 4).",
        verdict,
        f"robust adaptive, last 5 s RMS ('significantly' read as < 0.5× both baselines; {better}/4 metrics): " + "; ".join(ratios),
    ))
    res = results[("robust_adaptive", variant)]
    th = res.theta_hat[0]
    k2 = int(np.searchsorted(res.t, res.t[-1] - 2.0 - 1e-12))
    rel = np.abs(th[-1] - th[k2]) / np.maximum(np.abs(th[-1]), 1e-12)
    worst = int(np.argmax(rel))
    slope = (th[-1] - th[k2]) / (res.t[-1] - res.t[k2])
    verdict = "holds" if rel.max() < 0.01 else ("partly holds" if np.median(rel) < 0.01 else "does not hold")
    out.append((
        "The adaptive coefficients converge (Fig. 5).",
        verdict,
        f"relative change of Θ̂ over the last 2 s: median {np.median(rel):.2%}, worst {rel[worst]:.1%} "
        f"(Θ̂{1 + worst // 4},{1 + worst % 4} = {th[-1, worst]:.3g}, still moving at {slope[worst]:+.3g}/s); "
        f"final Θ̂1 = {np.round(th[-1, :4], 3).tolist()}, Θ̂2 = {np.round(th[-1, 4:], 3).tolist()}",
    ))
    fails = [(_row(df, c, "faithful")) for c in ("computed_torque", "robust", "robust_adaptive")]
    failed = [r for r in fails if r is not None and not r.success]
    verdict = "does not hold" if failed else "holds"
    out.append((
        "Theorem 2: with Table 1's uncertainty the closed loop is stable and all signals stay bounded.",
        verdict + " for the sampled loop",
        "faithful Table 1 at 0.01 s: " + "; ".join(
            f"{r.controller} fails at {r.failed_at_s:.2f} s ({r.failure.split(' at ')[0]})" for r in failed
        ) if failed else "all faithful runs finished",
    ))
    return out


def write_report(path: Path, scenario: Scenario, results, df: pd.DataFrame, *, plant: str, elapsed_s: float) -> Path:
    variant = scenario.model.default_variant
    T = scenario.model.control_period_s
    g = scenario.gains
    Jc = critical_inertia(float(g.kappa2[1, 1]), float(g.k[1, 1]), float(scenario.nominal.I2), T)
    t_c = time_inertia_below(Jc)
    Jc_fast = critical_inertia(float(g.kappa2[1, 1]), float(g.k[1, 1]), float(scenario.nominal.I2), scenario.control_period("fast_control")) if "fast_control" in scenario.variants else float("nan")
    lines = [
        "# Reproduction of Peng, Yu & Wang (2014), Figs. 2-5",
        "",
        f"Generated by `mobman reproduce` on the **{plant}** plant in {elapsed_s:.1f} s. Scenario: "
        f"`{scenario.source}`; horizon {results[next(iter(results))].t[-1]:.0f} s; controller sampled every {T} s "
        f"(zero-order hold); plant RK4 step {scenario.model.plant.dt_s} s. Steady state (ss) = the last 5 s.",
        "",
        "## Variants",
        "",
    ]
    for name in scenario.variants:
        mark = " (**default**)" if name == variant else ""
        lines.append(f"- `{name}`{mark}: {scenario.variant(name).description}")
    lines += ["", "## Metrics", "", markdown_table(df), "", "All metrics per run are in `metrics.csv`; full time series in `timeseries_*.csv`.", ""]
    lines += ["## The paper's claims", "", "| claim | verdict | evidence |", "|---|---|---|"]
    for c, v, ev in claims(df, results, variant):
        lines.append(f"| {c} | **{v}** | {ev} |")
    ra = results[("robust_adaptive", variant)]
    sched = scenario.schedule(variant)
    win = ra.t >= ra.t[-1] - 5.0
    grav = np.array([float(sched(t).m2 * sched(t).g * sched(t).l2 * abs(np.sin(x)))
                     for t, x in zip(ra.t[win], ra.x[0, win, 4])])
    kp2 = float(g.kappa2[1, 1] * g.k[1, 1])
    th2 = ra.theta_hat[0, -1, 4:]
    psi_bound = float(np.max(np.abs(ra.e_arm[0, win, 1])))
    lines += [
        "",
        "**Why link 2 is worse under the robust laws.** Eq. (44) has no gravity term, so the robust and robust"
        f" adaptive laws leave the actual F2 = m2(t) g l2 sin θ2 (up to {grav.max():.3g} N m in the last 5 s) to the"
        f" feedback κ2 r and the bound Θ2ᵀΨ2. The static error that F2 alone forces through κ2 k = {kp2:.0f} N m/rad is"
        f" up to {grav.max() / kp2:.3g} rad (observed max |e2| in the window: {psi_bound:.3g} rad). The σ-modification"
        f" (μ2 = {float(g.mu2[0, 0]):g}) keeps Θ̂2 small (final {np.round(th2, 3).tolist()}), far below what would"
        f" cancel F2. Computed torque feeds forward the nominal gravity m2 g l2 sin θ2 ({float(scenario.nominal.m2):g} ×"
        f" {float(scenario.nominal.g):g} × {float(scenario.nominal.l2):g} N m) and so tracks"
        " link 2 better, but keeps platform errors because its nominal inverse dynamics are wrong (Table 1 masses).",
        "",
        "## What happens with the faithful parameters, and why",
        "",
        f"Table 1's actual `I2(t) = 1 + sin 0.5t` (and `m2(t) = 2 + 2 sin 0.5t`) reach 0 at t = 3π ≈ {3 * math.pi:.2f} s,"
        " where the plant's reduced mass matrix `diag(m012, [[J33, I12], [I12, I12]], I2)` becomes singular. The sampled"
        " loop fails earlier. Every controller applies to joint 2 the PD law"
        f" `u = (I2_nom k + κ2) ė + κ2 k e` (Kd = {float(scenario.nominal.I2 * g.k[1, 1] + g.kappa2[1, 1]):.0f} N m s,"
        f" Kp = {float(g.kappa2[1, 1] * g.k[1, 1]):.0f} N m) held over T = {T} s; on an inertia J the zero-order-hold"
        f" error map is stable only for J > {Jc:.4g} kg m² (`mobman.stability.critical_inertia`, spectral radius of"
        f" the 2×2 discrete map = 1; ≈ Kd T / 2). I2(t) drops below that at t = {t_c:.2f} s; the error then grows"
        " geometrically and the simulator stops each run when a velocity passes 10³ (failure recorded as data):",
        "",
    ]
    if plant != "paper":
        lines += [
            f"(This analysis is for the paper's Section 6 model. On the `{plant}` plant joint 2's inertia is the"
            " rigid-body `I2 + m2 l2^2` (both shrink with Table 1's schedule), so the 100 Hz loop crosses its"
            " stability limit later; the failure times below are this plant's.)",
            "",
        ]
    for c in ("computed_torque", "robust", "robust_adaptive"):
        r = _row(df, c, "faithful")
        if r is not None:
            lines.append(f"- `{c}`: " + (f"fails at t = {r.failed_at_s:.3f} s — {r.failure}" if not r.success else "finishes"))
    lines += [
        "",
        f"Named resolutions (all in the scenario file): `inertia_floor` (default) floors the actual I2 at 0.9 kg m² (and m2 at 0.1 kg),"
        f" {0.9 / Jc - 1:.0%} above the critical inertia, leaving everything else as printed; `fast_control` samples at"
        f" {scenario.control_period('fast_control') if 'fast_control' in scenario.variants else '–'} s (critical inertia"
        f" {Jc_fast:.3g} kg m²) with I2 floored at 0.1 kg m² to stay off the singularity; `continuous` evaluates the"
        " controller at every RK4 stage (the loop of the paper's proof) with the same floor. No resolution can run"
        " Table 1 literally through t = 3π: the plant itself has no dynamics for joint 2 there.",
        "",
    ]
    fc = _row(df, "robust_adaptive", "fast_control")
    if fc is not None:
        lines.append(
            f"Robust adaptive on `fast_control`: success {fc.success}, ss x-y RMS {fc.ss_xy_rms_m:.3g} m, "
            f"ss link 1/2 RMS {fc.ss_link1_rms_rad:.3g} / {fc.ss_link2_rms_rad:.3g} rad, TV arm torque {fc.tv_torque_arm:.3g} N m."
        )
        lines.append("")
    lines += [
        "The same controllers on the SymPy rigid-body model and on MuJoCo: `mobman reproduce --plant symbolic|mujoco`"
        " (this report for that plant) or `mobman plants` (all three plants in one table, with MuJoCo's wheel slip).",
        "",
        "## Figures",
        "",
        "- `fig2_computed_torque.png`, `fig3_robust.png`, `fig4_robust_adaptive.png`: panels (a)-(e) of the paper plus"
        " heading error and torques (default variant; red dotted line: where the faithful variant fails).",
        "- `fig5_adaptive_coefficients.png`: Θ̂1, Θ̂2.",
        "- `comparison_errors.png`: the three controllers' errors on log axes.",
        "",
    ]
    from mobman.io import write_text

    write_text(path, "\n".join(lines))
    return path
