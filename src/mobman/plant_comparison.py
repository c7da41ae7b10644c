"""The paper's controllers on three plants: the paper model, the SymPy rigid-body model
and MuJoCo (``mobman reproduce --plant NAME`` runs one; :func:`compare_plants` all).

Writes ``plants_metrics.csv`` (the metrics of ``metrics.csv`` per plant and controller,
plus MuJoCo's lateral slip of G and chassis tilt), ``plants_overlay.png`` and
``plants.md``.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pandas as pd

from mobman.metrics import summary_metrics
from mobman.plants import make_plant
from mobman.reporting import figures
from mobman.reporting.report import markdown_table
from mobman.scenario import Scenario, paper_scenario
from mobman.simulation import SimulationResult, simulate

PLANT_COLUMNS = [
    ("plant", "plant"), ("controller", "controller"), ("success", "success"), ("failed_at_s", "failed at (s)"),
    ("ss_xy_rms_m", "ss x-y RMS (m)"), ("ss_heading_rms_rad", "ss heading RMS (rad)"),
    ("ss_link1_rms_rad", "ss link 1 RMS (rad)"), ("ss_link2_rms_rad", "ss link 2 RMS (rad)"),
    ("rms_xy_m", "x-y RMS (m)"), ("tv_torque_wheels", "TV wheel torque (N m)"), ("tv_torque_arm", "TV arm torque (N m)"),
    ("max_lateral_slip_mps", "max lateral slip of G (m/s)"), ("max_tilt_rad", "max tilt (rad)"),
]


def run_on_plant(scenario: Scenario, plant_name: str, controller: str, variant: str, horizon: float | None = None,
                 backend: str = "auto"):
    """Run one controller on one plant for one variant of a scenario.

    A plant with ``slip_and_tilt`` (MuJoCo) is observed at every control instant (and
    then simulated with the NumPy backend).

    Parameters
    ----------
    scenario : Scenario
        The scenario (its schedule, disturbance, reference and ``x0``).
    plant_name : str
        Registered plant name (``"paper"``, ``"symbolic"``, ``"mujoco"``).
    controller : str
        Name of a controller of the scenario.
    variant : str
        Name of a variant of the scenario.
    horizon : float, optional
        Simulated time (s); default the scenario's ``horizon_s``.
    backend : {"auto", "numpy", "numba"}, optional
        Simulation backend for plants without ``slip_and_tilt``; default ``"auto"``.

    Returns
    -------
    result : SimulationResult
        A batch of one, labelled ``variant``.
    slip : ndarray, shape ``(nt,)``
        Lateral slip speed of the axle midpoint G (m/s) at each control instant; NaN
        for ODE plants, whose constraint holds by construction.
    tilt : ndarray, shape ``(nt,)``
        Chassis tilt (rad); NaN for ODE plants.
    """
    plant = make_plant(plant_name, scenario.schedule(variant), scenario.disturbance(),
                       dt=scenario.variant(variant).dt_s or scenario.model.plant.dt_s)
    horizon = horizon or scenario.model.horizon_s
    nt = int(round(horizon / scenario.control_period(variant))) + 1
    slip, tilt = np.full(nt, np.nan), np.full(nt, np.nan)
    observer = None
    if hasattr(plant, "slip_and_tilt"):
        def observer(k, t, X):
            st = plant.slip_and_tilt(X)
            slip[k] = float(np.asarray(st.lateral_slip).ravel()[0])
            tilt[k] = float(np.asarray(st.tilt).ravel()[0])
    res = simulate(plant, scenario.controller(controller), scenario.reference(), scenario.x0(), horizon=horizon,
                   control_period=scenario.control_period(variant), mode=scenario.mode(variant),
                   labels=[variant], observer=observer, backend="numpy" if observer else backend)
    return res, slip, tilt


def _task(args):
    scenario, plant, ctrl, variant, horizon, backend = args
    return (plant, ctrl), run_on_plant(scenario, plant, ctrl, variant, horizon, backend)


def compare_plants(out_dir: str | Path, *, plants=("paper", "symbolic", "mujoco"), horizon: float | None = None,
                   variant: str | None = None, jobs: int | None = None, backend: str = "auto") -> pd.DataFrame:
    """Run the paper scenario's controllers on every plant and write the artefacts.

    Writes ``plants_metrics.csv``, ``plants_overlay.png`` and ``plants.md`` into
    ``out_dir`` (created if needed).

    Parameters
    ----------
    out_dir : str or pathlib.Path
        Output folder.
    plants : tuple of str, optional
        Registered plant names; default ``("paper", "symbolic", "mujoco")``.
    horizon : float, optional
        Simulated time (s); default the paper scenario's.
    variant : str, optional
        Variant of the paper scenario; default its default variant.
    jobs : int, optional
        Worker processes; default 2.
    backend : {"auto", "numpy", "numba"}, optional
        Simulation backend; default ``"auto"``.

    Returns
    -------
    pandas.DataFrame
        One row per (plant, controller): the metrics of ``metrics.csv`` plus
        ``variant``, ``max_lateral_slip_mps``, ``rms_lateral_slip_mps`` and ``max_tilt_rad``.
    """
    t0 = time.perf_counter()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    sc = paper_scenario()
    variant = variant or sc.model.default_variant
    from mobman.registry import controller_names

    # the paper's three and every other registered controller (mobman's smooth_adaptive)
    names = list(sc.model.controller.names) + [c for c in controller_names() if c not in sc.model.controller.names]
    tasks = [(sc, p, c, variant, horizon, backend) for p in plants for c in names]
    from mobman.parallel import worker_pool

    with worker_pool(jobs or 2) as pool:
        done = dict(pool.map(_task, tasks))
    rows = []
    results: dict[tuple[str, str], SimulationResult] = {}
    for (plant, ctrl), (res, slip, tilt) in done.items():
        results[(plant, ctrl)] = res
        row = summary_metrics(res)[0]
        row["plant"], row["controller"], row["variant"] = plant, ctrl, variant
        row["max_lateral_slip_mps"] = float(np.nanmax(np.abs(slip))) if np.isfinite(slip).any() else float("nan")
        row["rms_lateral_slip_mps"] = float(np.sqrt(np.nanmean(slip**2))) if np.isfinite(slip).any() else float("nan")
        row["max_tilt_rad"] = float(np.nanmax(np.abs(tilt))) if np.isfinite(tilt).any() else float("nan")
        rows.append(row)
    df = pd.DataFrame(rows)
    df.to_csv(out / "plants_metrics.csv", index=False)
    figures.plant_overlay_figure(results, out / "plants_overlay.png",
                                 title=f"The paper's three controllers and smooth_adaptive on three plants (variant {variant})")
    elapsed = time.perf_counter() - t0
    (out / "plants.md").write_text(plants_markdown(df, elapsed, variant))
    return df


def paper_vs_symbolic_table() -> str:
    """Return the paper model's and the symbolic model's ``Mbar`` and ``h`` side by side.

    At ``q = 0``, ``nu = [0.5 m/s, 0.2 rad/s]``, arm at rest, Table 1 nominal
    (:func:`mobman.plants.symbolic.compare_with_paper`).

    Returns
    -------
    str
        A plain-text table, entry by entry.
    """
    from mobman.params import TABLE1_NOMINAL
    from mobman.plants.symbolic import compare_with_paper

    cmp = compare_with_paper(np.zeros((1, 5)), np.array([[0.5, 0.2]]), np.zeros((1, 2)), TABLE1_NOMINAL)
    return cmp.table()


def plants_markdown(df: pd.DataFrame, elapsed: float, variant: str) -> str:
    """Return the text of ``plants.md``.

    Parameters
    ----------
    df : pandas.DataFrame
        What :func:`compare_plants` computed.
    elapsed : float
        Wall time of the comparison (s).
    variant : str
        The variant that was run.

    Returns
    -------
    str
        Markdown: the metrics table and the paper-versus-symbolic model table.
    """
    return "\n".join([
        "# The paper's controllers on three plants",
        "",
        f"Variant `{variant}`; generated by `mobman plants` in {elapsed:.0f} s. `paper`: the Section 6 model;"
        " `symbolic`: the rigid-body model of `mobman.plants.geometry` derived with SymPy (Kane); `mujoco`: the same"
        " robot in MuJoCo with wheels rolling by friction contact. Lateral slip and tilt are measured on MuJoCo only"
        " (the ODE plants satisfy the constraint by construction).",
        "",
        markdown_table(df, PLANT_COLUMNS),
        "",
        "## Where the paper model and the rigid-body model differ",
        "",
        "Reduced mass matrix `Mbar` and bias `h` at q = 0, nu = [0.5 m/s, 0.2 rad/s], arm at rest, Table 1 nominal"
        " (`mobman.plants.symbolic.compare_with_paper`). MuJoCo's projected `mj_fullM` / `qfrc_bias` equal the"
        " symbolic ones to ~1e-14 (`tests/test_mujoco_plant.py`).",
        "",
        "```",
        paper_vs_symbolic_table(),
        "```",
        "",
    ])
