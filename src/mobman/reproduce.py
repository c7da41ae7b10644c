"""``mobman reproduce``: the paper's Figs. 2-5, ``metrics.csv`` and ``report.md``.

Runs the packaged scenario (``mobman/scenarios/peng2014.toml``, or any scenario given)
with its controllers on the ``faithful`` variant (Table 1 exactly as printed) and on the
default resolution of the known problem (``inertia_floor``), plus the robust
adaptive controller on the second named resolution (``fast_control``); a scenario
without some of these runs what it has, and the report says which claims that leaves
unjudged.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from mobman.io import atomic_path
from mobman.metrics import summary_metrics
from mobman.reporting import figures
from mobman.reporting.report import FAITHFUL_VARIANT, run_line, write_report
from mobman.runner import run_scenario
from mobman.scenario import Scenario, load_scenario, paper_scenario
from mobman.simulation import SimulationResult

CONTROLLERS = ("computed_torque", "robust", "robust_adaptive")
FIGURE_NAMES = {
    "computed_torque": "fig2_computed_torque.png",
    "robust": "fig3_robust.png",
    "robust_adaptive": "fig4_robust_adaptive.png",
}


def figure_name(controller: str) -> str:
    """File name of a controller's figure (Figs. 2-4 for the paper's three)."""
    return FIGURE_NAMES.get(controller, f"fig_{controller}.png")


def ordered_controllers(scenario: Scenario) -> list[str]:
    """The scenario's controllers, the paper's three first in the paper's order."""
    names = scenario.controllers
    return [c for c in CONTROLLERS if c in names] + [c for c in names if c not in CONTROLLERS]


@dataclass
class Reproduction:
    out_dir: Path
    results: dict[tuple[str, str], SimulationResult]
    metrics: pd.DataFrame
    files: list[Path]
    elapsed_s: float


def default_runs(scenario: Scenario) -> list[tuple[str, str]]:
    """Every controller of the scenario on the ``faithful`` variant (where the scenario has
    one) and on the default variant, plus the robust adaptive law on ``fast_control``."""
    default = scenario.model.default_variant
    variants = list(dict.fromkeys(v for v in (FAITHFUL_VARIANT, default) if v in scenario.variants))
    controllers = ordered_controllers(scenario)
    runs = [(c, v) for c in controllers for v in variants]
    if "fast_control" in scenario.variants and "robust_adaptive" in controllers and "fast_control" not in variants:
        runs.append(("robust_adaptive", "fast_control"))
    return runs


def metrics_table(results: dict[tuple[str, str], SimulationResult]) -> pd.DataFrame:
    rows = []
    for (ctrl, variant), res in results.items():
        for row in summary_metrics(res):
            row = {"controller": ctrl, "variant": variant, **{k: v for k, v in row.items() if k not in ("controller", "label")}}
            rows.append(row)
    df = pd.DataFrame(rows)
    seen = list(dict.fromkeys(c for c, _ in results))
    order = {c: i for i, c in enumerate([*CONTROLLERS, *(c for c in seen if c not in CONTROLLERS)])}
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
    scenario: Scenario | str | Path | None = None,
) -> Reproduction:
    """Run the reproduction and write every artefact to ``out_dir``.

    ``scenario``: a :class:`~mobman.scenario.Scenario` or a TOML file (default: the
    packaged paper scenario); ``horizon`` (s) overrides its horizon.
    """
    t0 = time.perf_counter()
    out = Path(out_dir)
    if scenario is None:
        scenario = paper_scenario()
    elif not isinstance(scenario, Scenario):
        scenario = load_scenario(scenario)
    out.mkdir(parents=True, exist_ok=True)
    runs = default_runs(scenario)
    results = run_with_progress(scenario, runs, plant=plant, horizon=horizon, jobs=jobs, show=progress, backend=backend)
    default = scenario.model.default_variant
    controllers = list(dict.fromkeys(c for c, _ in runs))
    has_faithful = all((c, FAITHFUL_VARIANT) in results for c in controllers)
    df = metrics_table(results)
    files = [out / "metrics.csv"]
    with atomic_path(files[0]) as tmp:
        df.to_csv(tmp, index=False)
    for ctrl in controllers:
        number = f" (cf. paper Fig. {2 + CONTROLLERS.index(ctrl)})" if ctrl in CONTROLLERS else ""
        files.append(figures.controller_figure(
            results[(ctrl, default)], out / figure_name(ctrl),
            title=f"{figures.CONTROLLER_TITLES.get(ctrl, ctrl)}{number}",
            faithful=results[(ctrl, FAITHFUL_VARIANT)] if has_faithful else None,
        ))
    ra = results.get(("robust_adaptive", default))
    if ra is not None and ra.controller_state.shape[-1]:
        files.append(figures.adaptive_coefficients_figure(ra, out / "fig5_adaptive_coefficients.png"))
    files.append(figures.comparison_figure(
        {c: results[(c, default)] for c in controllers}, out / "comparison_errors.png",
        faithful={c: results[(c, FAITHFUL_VARIANT)] for c in controllers} if has_faithful else None,
        title=f"Tracking errors of the {'three ' if len(controllers) == 3 else ''}controllers"
              f" (plant: {plant}, variant: {default})",
    ))
    if timeseries:
        for (ctrl, variant), res in results.items():
            path = out / f"timeseries_{ctrl}_{variant}.csv"
            res.to_csv(path)
            files.append(path)
    elapsed = time.perf_counter() - t0
    files.append(write_report(out / "report.md", scenario, results, df, plant=plant, elapsed_s=elapsed,
                              timeseries=timeseries))
    return Reproduction(out, results, df, files, elapsed)


def run_lines(scenario: Scenario, variants: list[str], controller: str, res: SimulationResult,
              horizon: float) -> list[str]:
    """The console lines of one finished task (a batch of ``variants``): a failure says
    whether the joint-2 loop analysis expected it, a finished run whether it tracked."""
    from mobman.controllers.gains import ControllerGains
    from mobman.stability import predict_joint2_loop

    lines = []
    gains_known = isinstance(scenario.controller(controller).gains, ControllerGains)
    for i, variant in enumerate(variants):
        pred = predict_joint2_loop(scenario, controller, variant) if gains_known else None
        lines.append(run_line(controller, variant, res.select(i), horizon, pred))
    return lines


def run_with_progress(scenario, runs, *, plant, horizon, jobs, show, backend="auto"):
    """:func:`mobman.runner.run_scenario` with a progress bar (``show``) and one console
    line per run (:func:`run_lines`)."""
    if not show:
        return run_scenario(scenario, runs=runs, plant=plant, horizon=horizon, jobs=jobs, backend=backend)
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    with Progress(TextColumn("[bold]{task.description}"), BarColumn(), TextColumn("{task.completed}/{task.total} runs"),
                  TimeElapsedColumn(), transient=False) as bar:
        task = bar.add_task(f"simulating ({plant} plant)", total=len(runs))

        span = horizon or scenario.model.horizon_s

        def done(t, res):
            bar.advance(task, len(t.variants))
            for line in run_lines(scenario, list(t.variants), t.controller, res, span):
                # one line each, however narrow the terminal; the messages are not rich markup
                bar.console.print(f"  {line}", markup=False, highlight=False, soft_wrap=True)

        return run_scenario(scenario, runs=runs, plant=plant, horizon=horizon, jobs=jobs, on_done=done, backend=backend)
