"""Curved references with the printed tracking law and with ``tracking="axle"``.

Regenerates the tables of ``docs/curved_references.md`` (and the README's curved-path
table)::

    python docs/curved_references.py            # markdown tables on stdout (about 2 min)
    python docs/curved_references.py --check    # also print the closed-form prediction

For each plant (the paper scenario's default variant with Table 1's uncertainty and
disturbances, and the exact nominal model without disturbance), each path (the paper's straight line, a circle
``v_r = 0.5 m/s``, ``omega_r = 0.2 rad/s`` and a figure-eight of period 20 s, both from
the paper's reference start ``[2, 2, pi/4]`` and the paper's robot start), each option
and each controller it prints the last-5-s RMS of the x-y distance of C to its
reference, of the heading error and of the two link errors (horizon 40 s).

``printed``: Eq. (13)-(14) at C with the unicycle reference driving C (``d = 0``, as
printed). ``axle``: ``ControllerGains(tracking="axle", coriolis=True)`` with a
reference whose unicycle drives the axle point A and whose C lies ``d = nominal d``
ahead (``UnicycleReference(..., d=0.3)``); ``coriolis=True`` adds the nominal
``C11bar nu`` to Eq. (43) of the robust laws (computed torque has it already).

The closed-form steady error of the printed law on a circle (derivation in
``docs/curved_references.md``)::

    sin e3 = omega_r d / (v_r + k3 omega_r^2 / (k1 k2)),
    e2 = -(k3 / k2) sin e3,   e1 = omega_r e2 / k1,   |C_r - C| = hypot(e1, e2)
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys

import numpy as np

import mobman as mm

CONTROLLER_NAMES = ("computed_torque", "robust", "robust_adaptive")
START = {"x0": 2.0, "y0": 2.0, "phi0": math.pi / 4}  # the paper's reference start
V_R, RADIUS, EIGHT_PERIOD = 0.5, 2.5, 20.0  # m/s, m (omega_r = 0.2 rad/s), s
HORIZON, WINDOW = 40.0, 5.0  # s


def steady_errors(v_r: float, omega_r: float, d: float, k1: float, k2: float, k3: float,
                  z_v: float = 0.0, z_w: float = 0.0, tracking: str = "printed") -> dict[str, float]:
    """Equilibrium ``(e1, e2, e3)`` (m, m, rad) and x-y distance (m) of Eq. (14) on a
    circle when the velocity tracks ``nu = nu_d + [z_v, z_w]`` (``z = 0``: perfect tracking).

    Solves ``e_dot = 0`` of the error dynamics used by ``kinematic_control``
    (``e2_dot`` with ``- d omega`` for ``tracking="printed"``, without it for ``"axle"``)
    together with ``omega = omega_r`` (``e3`` constant)::

        sin e3 = omega_r (d' - z_v / k1 - omega_r z_w / (k1 k2 v_r)) / (v_r + k3 omega_r^2 / (k1 k2))
        e2 = -(k3 sin e3 + z_w / v_r) / k2,   e1 = (omega_r e2 - z_v) / k1

    with ``d' = d`` (printed) or ``0`` (axle).
    """
    dd = d if tracking == "printed" else 0.0
    s = omega_r * (dd - z_v / k1 - omega_r * z_w / (k1 * k2 * v_r)) / (v_r + k3 * omega_r**2 / (k1 * k2))
    if abs(s) > 1.0:
        raise ValueError(f"no equilibrium: sin e3 = {s:.3g}")
    e2 = -(k3 * s + z_w / v_r) / k2
    e1 = (omega_r * e2 - z_v) / k1
    return {"e1": e1, "e2": e2, "e3": math.asin(s), "xy": math.hypot(e1, e2)}


def paths(d: float) -> dict[str, mm.UnicycleReference]:
    return {
        "line": dataclasses.replace(mm.straight_line(V_R), d=d),
        "circle": dataclasses.replace(mm.circle(V_R, RADIUS, **START), d=d),
        "figure-eight": dataclasses.replace(mm.figure_eight(V_R, period=EIGHT_PERIOD, **START), d=d),
    }


def ss_metrics(res) -> dict[str, float]:
    """Last-5-s RMS metrics of sample 0 (from ``res.metrics`` when the simulator has them)."""
    names = ("ss_xy_rms_m", "ss_heading_rms_rad", "ss_link1_rms_rad", "ss_link2_rms_rad")
    have = getattr(res, "metrics", None)
    if have:
        return {n: float(have[n][0]) for n in names}
    from mobman import metrics
    return {"ss_xy_rms_m": float(metrics.rms_xy(res, WINDOW)[0]),
            "ss_heading_rms_rad": float(metrics.rms_heading(res, WINDOW)[0]),
            "ss_link1_rms_rad": float(metrics.rms_link(res, 0, WINDOW)[0]),
            "ss_link2_rms_rad": float(metrics.rms_link(res, 1, WINDOW)[0])}


def run(plant_name: str, option: str, path: str, controller: str, **simulate_kw):
    sc = mm.paper_scenario()
    if plant_name == "scenario":
        plant = sc.plant(sc.model.default_variant)
    else:
        plant = mm.paper_plant(sc.nominal)
    d = float(sc.nominal.d) if option == "axle" else 0.0
    ref = mm.Reference(platform=paths(d)[path])
    gains = (sc.gains.replace(tracking="axle", coriolis=True) if option == "axle"
             else sc.gains.replace(tracking="printed"))
    ctrl = getattr(mm, f"{controller}_controller")(sc.nominal, gains)
    return mm.simulate(plant, ctrl, ref, sc.x0(), horizon=HORIZON, **simulate_kw)


def table(plant_name: str, path_names=("line", "circle", "figure-eight"), **simulate_kw) -> str:
    lines = ["| path | tracking | controller | ss x-y RMS (m) | ss heading RMS (rad) | ss link 1 RMS (rad) | ss link 2 RMS (rad) |",
             "|---|---|---|---|---|---|---|"]
    for path in path_names:
        for option in ("printed", "axle"):
            for c in CONTROLLER_NAMES:
                res = run(plant_name, option, path, c, **simulate_kw)
                m = ss_metrics(res) if res.success[0] else dict.fromkeys(("ss_xy_rms_m",), float("nan"))
                cells = [f"{m.get(k, float('nan')):.3g}" for k in
                         ("ss_xy_rms_m", "ss_heading_rms_rad", "ss_link1_rms_rad", "ss_link2_rms_rad")]
                lines.append(f"| {path} | {option} | {c} | " + " | ".join(cells) + " |")
                print(lines[-1], file=sys.stderr, flush=True)
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="also print the closed-form steady error of the circle")
    ap.add_argument("--plant", choices=("scenario", "exact", "both"), default="both")
    ap.add_argument("--paths", default="line,circle,figure-eight", help="comma-separated subset of the paths")
    ap.add_argument("--backend", default=None, help="simulator backend (default: the simulator's own)")
    args = ap.parse_args(argv)
    kw = {"backend": args.backend} if args.backend else {}
    g = mm.paper_scenario().gains
    if args.check:
        p = steady_errors(V_R, V_R / RADIUS, float(mm.TABLE1_NOMINAL.d), g.k1, g.k2, g.k3)
        print(f"closed form, printed law, circle: e1 = {p['e1']:.5f} m, e2 = {p['e2']:.5f} m, "
              f"e3 = {p['e3']:.5f} rad, x-y = {p['xy']:.5f} m\n")
    plants = ("scenario", "exact") if args.plant == "both" else (args.plant,)
    for name in plants:
        title = {"scenario": "Paper scenario plant (default variant: Table 1 uncertainty, inertia floor, disturbances)",
                 "exact": "Exact nominal model, no disturbance"}[name]
        print(f"**{title}**, horizon {HORIZON:g} s, last {WINDOW:g} s:\n")
        print(table(name, tuple(args.paths.split(",")), **kw))
        print()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
