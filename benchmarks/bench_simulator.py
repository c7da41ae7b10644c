"""Simulator throughput on the paper scenario: prints a table (never a timed unit test).

    python benchmarks/bench_simulator.py [--horizon 5]

Columns: plant, controller, nbatch, wall time, simulated sample-seconds per wall second.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from mobman.plants import make_plant
from mobman.scenario import paper_scenario
from mobman.simulation import simulate


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--horizon", type=float, default=5.0)
    ap.add_argument("--plants", nargs="+", default=["paper", "symbolic", "mujoco"])
    args = ap.parse_args()
    sc = paper_scenario()
    print(f"{'plant':10s} {'controller':16s} {'nbatch':>7s} {'wall (s)':>9s} {'sample-s / s':>13s}")
    for plant_name in args.plants:
        for ctrl in ("computed_torque", "robust_adaptive"):
            for nb in ((1, 8) if plant_name == "mujoco" else (1, 64, 1024)):
                plant = make_plant(plant_name, sc.schedule("inertia_floor"), sc.disturbance(),
                                   dt=0.005)
                x0 = np.tile(sc.x0(), (nb, 1))
                x0[:, 0] += np.linspace(-0.2, 0.2, nb)
                t0 = time.perf_counter()
                res = simulate(plant, sc.controller(ctrl), sc.reference(), x0, horizon=args.horizon)
                wall = time.perf_counter() - t0
                assert res.success.all()
                rate = nb * args.horizon / wall
                print(f"{plant_name:10s} {ctrl:16s} {nb:7d} {wall:9.2f} {rate:13.1f}")


if __name__ == "__main__":
    main()
