"""Env-steps per second of ``mobman/PaperTracking-v0`` vectorised two ways: prints a table
(never a timed unit test).

    python benchmarks/gym_vector.py [--num-envs 64] [--seconds 5]

Rows: Gymnasium's ``SyncVectorEnv`` of single environments
(``gymnasium.make_vec(..., vectorization_mode="sync")``) and mobman's vector entry point
(``vectorization_mode="vector_entry_point"``, one compiled call per step), both stepped
with the same random actions inside the torque bounds from ``reset(seed=0)``; the timing
excludes construction and reset (and the first step, which loads the compiled code).
Then the ratio and the machine (``lscpu``'s model name, CPU count).
"""

from __future__ import annotations

import argparse
import os
import platform
import subprocess
import time

import gymnasium as gym
import numpy as np

import mobman.envs  # noqa: F401 - registers the id

ENV_ID = "mobman/PaperTracking-v0"


def cpu_model() -> str:
    """``lscpu``'s model name (the platform's processor string where lscpu is missing)."""
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        return platform.processor() or "unknown"
    for line in out.splitlines():
        if line.startswith("Model name:"):
            return line.split(":", 1)[1].strip()
    return "unknown"


def rate(mode: str, num_envs: int, seconds: float) -> tuple[float, int]:
    """Env-steps per second of one vectorisation mode over about ``seconds`` of stepping.

    Returns
    -------
    rate : float
        Env-steps (vector steps times ``num_envs``) per wall second.
    steps : int
        Vector steps timed.
    """
    env = gym.make_vec(ENV_ID, num_envs=num_envs, vectorization_mode=mode)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    high = env.single_action_space.high
    env.step(rng.uniform(-high, high, (num_envs, 4)))  # loads the compiled code
    steps = 0
    t0 = time.perf_counter()
    while True:
        env.step(rng.uniform(-high, high, (num_envs, 4)))
        steps += 1
        wall = time.perf_counter() - t0
        if wall >= seconds:
            break
    env.close()
    return steps * num_envs / wall, steps


def main() -> None:
    """Print the table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--num-envs", type=int, default=64)
    ap.add_argument("--seconds", type=float, default=5.0, help="stepping time per row")
    args = ap.parse_args()
    rows = [
        (label, *rate(mode, args.num_envs, args.seconds))
        for label, mode in (
            ("SyncVectorEnv (64 single envs)" if args.num_envs == 64 else "SyncVectorEnv", "sync"),
            ("PaperTrackingVectorEnv (vector_entry_point)", "vector_entry_point"),
        )
    ]
    print(f"{'vectorisation':45s} {'num_envs':>8s} {'vector steps':>12s} {'env-steps/s':>12s}")
    for label, r, steps in rows:
        print(f"{label:45s} {args.num_envs:8d} {steps:12d} {r:12,.0f}")
    print(f"ratio (vector entry point / SyncVectorEnv): {rows[1][1] / rows[0][1]:.1f}x")
    print(
        f"machine: {cpu_model()}, {os.cpu_count()} CPUs, Python {platform.python_version()}, "
        f"gymnasium {gym.__version__}, numpy {np.__version__}"
    )


if __name__ == "__main__":
    main()
