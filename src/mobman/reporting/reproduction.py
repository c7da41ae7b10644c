"""What the reproduction runs, how its files are named and its metrics table.

Shared by ``mobman reproduce`` (:mod:`mobman.commands.reproduce`), ``mobman run``
(:mod:`mobman.commands.run`) and the report (:mod:`mobman.reporting.report`), which names
the figure files: one home, so the report no longer imports the command.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import pandas as pd

from mobman.metrics import summary_metrics

if TYPE_CHECKING:  # annotations only
    from mobman.scenario import Scenario
    from mobman.simulation import SimulationResult

FAITHFUL_VARIANT = "faithful"
"""The variant with the scenario's parameters as given (Table 1 for the paper)."""

CONTROLLERS = ("computed_torque", "robust", "robust_adaptive")
"""The paper's three controllers, in the paper's order (Figs. 2, 3 and 4)."""

FIGURE_NAMES = {
    "computed_torque": "fig2_computed_torque.png",
    "robust": "fig3_robust.png",
    "robust_adaptive": "fig4_robust_adaptive.png",
}
"""The figure file of each of the paper's controllers."""


def figure_name(controller: str) -> str:
    """Return the file name of a controller's figure (Figs. 2-4 for the paper's three).

    Parameters
    ----------
    controller : str
        A controller name.

    Returns
    -------
    str
        ``fig2_computed_torque.png`` ... or ``fig_<controller>.png``.
    """
    return FIGURE_NAMES.get(controller, f"fig_{controller}.png")


def ordered_controllers(scenario: Scenario) -> list[str]:
    """Return the scenario's controllers, the paper's three first in the paper's order.

    Parameters
    ----------
    scenario : Scenario
        The scenario.

    Returns
    -------
    list of str
        Controller names.
    """
    names = scenario.controllers
    return [c for c in CONTROLLERS if c in names] + [c for c in names if c not in CONTROLLERS]


def default_runs(scenario: Scenario) -> list[tuple[str, str]]:
    """Return the runs of the reproduction: ``(controller, variant)`` pairs.

    Every controller of the scenario on the ``faithful`` variant (where the scenario has
    one) and on the default variant, plus the robust adaptive law on ``fast_control``
    (where the scenario has it).

    Parameters
    ----------
    scenario : Scenario
        The scenario.

    Returns
    -------
    list of tuple of (str, str)
        The pairs, the paper's controllers first.
    """
    default = scenario.model.default_variant
    variants = list(dict.fromkeys(v for v in (FAITHFUL_VARIANT, default) if v in scenario.variants))
    controllers = ordered_controllers(scenario)
    runs = [(c, v) for c in controllers for v in variants]
    if "fast_control" in scenario.variants and "robust_adaptive" in controllers \
            and "fast_control" not in variants:
        runs.append(("robust_adaptive", "fast_control"))
    return runs


def metrics_table(results: dict[tuple[str, str], SimulationResult]) -> pd.DataFrame:
    """Return the metrics of runs as one table (``metrics.csv``).

    Parameters
    ----------
    results : dict of (str, str) to SimulationResult
        ``{(controller, variant): result}``, each a batch of one.

    Returns
    -------
    pandas.DataFrame
        One row per run: ``controller``, ``variant`` and the columns of
        :func:`mobman.metrics.summary_metrics`; the paper's controllers first, then by
        variant.
    """
    rows = []
    for (ctrl, variant), res in results.items():
        for row in summary_metrics(res):
            rest = {k: v for k, v in row.items() if k not in ("controller", "label")}
            rows.append({"controller": ctrl, "variant": variant, **rest})
    df = pd.DataFrame(rows)
    seen = list(dict.fromkeys(c for c, _ in results))
    order = {c: i for i, c in enumerate([*CONTROLLERS, *(c for c in seen if c not in CONTROLLERS)])}
    df["_o"] = df["controller"].map(order)
    return df.sort_values(["_o", "variant"]).drop(columns="_o").reset_index(drop=True)
