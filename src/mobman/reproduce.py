"""``mobman reproduce``: the paper's Figs. 2-5, ``metrics.csv`` and ``report.md``.

Runs the packaged scenario (``mobman/scenarios/peng2014.toml``) with the three
controllers on the ``faithful`` variant (Table 1 exactly as printed) and on the
default resolution of the known problem (``inertia_floor``), plus the robust
adaptive controller on the second named resolution (``fast_control``).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from mobman.io import atomic_path
from mobman.metrics import summary_metrics
from mobman.reporting import figures
from mobman.reporting.report import write_report
from mobman.runner import run_scenario
from mobman.scenario import Scenario, paper_scenario
from mobman.simulation import SimulationResult

CONTROLLERS = ("computed_torque", "robust", "robust_adaptive")
FIGURE_NAMES = {
    "computed_torque": "fig2_computed_torque.png",
    "robust": "fig3_robust.png",
    "robust_adaptive": "fig4_robust_adaptive.png",
}


@dataclass
class Reproduction:
    out_dir: Path
    results: dict[tuple[str, str], SimulationResult]
    metrics: pd.DataFrame
    files: list[Path]
    elapsed_s: float


def default_runs(scenario: Scenario) -> list[tuple[str, str]]:
    default = scenario.model.default_variant
    runs = [(c, v) for c in CONTROLLERS for v in ("faithful", default)]
    if "fast_control" in scenario.variants:
        runs.append(("robust_adaptive", "fast_control"))
    return runs


def metrics_table(results: dict[tuple[str, str], SimulationResult]) -> pd.DataFrame:
    rows = []
    for (ctrl, variant), res in results.items():
        for row in summary_metrics(res):
            row = {"controller": ctrl, "variant": variant, **{k: v for k, v in row.items() if k not in ("controller", "label")}}
            rows.append(row)
    df = pd.DataFrame(rows)
    order = {c: i for i, c in enumerate(CONTROLLERS)}
    df["_o"] = df["controller"].map(order)
    return df.sort_values(["_o", "variant"]).drop(columns="_o").reset_index(drop=True)


def reproduce(
    out_dir: str | Path = "reproduction",
    *,
    horizon: float | None = None,
    plant: str = "paper",
    jobs: int | None = None,
    progress: bool = True,
    timeseries: bool = True,
    backend: str = "auto",
) -> Reproduction:
    """Run the reproduction and write every artefact to ``out_dir``."""
    t0 = time.perf_counter()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    scenario = paper_scenario()
    runs = default_runs(scenario)
    results = run_with_progress(scenario, runs, plant=plant, horizon=horizon, jobs=jobs, show=progress, backend=backend)
    default = scenario.model.default_variant
    df = metrics_table(results)
    files = [out / "metrics.csv"]
    with atomic_path(files[0]) as tmp:
        df.to_csv(tmp, index=False)
    for ctrl in CONTROLLERS:
        files.append(figures.controller_figure(
            results[(ctrl, default)], out / FIGURE_NAMES[ctrl],
            title=f"{figures.CONTROLLER_TITLES[ctrl]} (cf. paper Fig. {2 + CONTROLLERS.index(ctrl)})",
            faithful=results[(ctrl, "faithful")],
        ))
    files.append(figures.adaptive_coefficients_figure(results[("robust_adaptive", default)], out / "fig5_adaptive_coefficients.png"))
    files.append(figures.comparison_figure(
        {c: results[(c, default)] for c in CONTROLLERS}, out / "comparison_errors.png",
        faithful={c: results[(c, "faithful")] for c in CONTROLLERS},
        title=f"Tracking errors of the three controllers (plant: {plant}, variant: {default})",
    ))
    if timeseries:
        for (ctrl, variant), res in results.items():
            path = out / f"timeseries_{ctrl}_{variant}.csv"
            res.to_csv(path)
            files.append(path)
    elapsed = time.perf_counter() - t0
    files.append(write_report(out / "report.md", scenario, results, df, plant=plant, elapsed_s=elapsed))
    return Reproduction(out, results, df, files, elapsed)


def run_with_progress(scenario, runs, *, plant, horizon, jobs, show, backend="auto"):
    if not show:
        return run_scenario(scenario, runs=runs, plant=plant, horizon=horizon, jobs=jobs, backend=backend)
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    with Progress(TextColumn("[bold]{task.description}"), BarColumn(), TextColumn("{task.completed}/{task.total} runs"),
                  TimeElapsedColumn(), transient=False) as bar:
        task = bar.add_task(f"simulating ({plant} plant)", total=len(runs))

        def done(t, res):
            bar.advance(task, len(t.variants))
            for line in res.summary():
                bar.console.print(f"  {t.controller:>16s} / {line}")

        return run_scenario(scenario, runs=runs, plant=plant, horizon=horizon, jobs=jobs, on_done=done, backend=backend)
