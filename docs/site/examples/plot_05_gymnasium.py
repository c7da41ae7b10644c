"""
Gymnasium environment
=====================

``import mobman.envs`` registers ``mobman/PaperTracking-v0``: torque actions (N m, bounded),
observations of state, reference and errors, a reward from tracking error and effort,
per-episode randomisation in the campaign spec's syntax, termination on failure and
truncation at the time limit. A mobman controller is a ready-made baseline policy, and it
reproduces :func:`mobman.simulate` exactly.
"""

import gymnasium as gym
import matplotlib.pyplot as plt
import numpy as np

import mobman as mm
import mobman.envs  # noqa: F401  (registers the environment)
from mobman.envs import controller_policy

randomize = {
    "plant.actual.m0": {"dist": "uniform", "low": 0.8, "high": 1.2, "relative": "factor"},
    "plant.actual.varying.I2.mean": {"dist": "uniform", "low": 0.9, "high": 1.1, "relative": "factor"},
    "initial.x": {"dist": "uniform", "low": -0.5, "high": 0.5, "relative": "offset"},
}
env = gym.make("mobman/PaperTracking-v0", time_limit_s=5.0, randomize=randomize)
sc = mm.paper_scenario()
policy = controller_policy(sc.controller("robust_adaptive"))

fig, ax = plt.subplots(figsize=(7, 4), layout="constrained")
for seed in range(3):
    obs, info = env.reset(seed=seed)
    policy.reset()
    rewards, done = [], False
    while not done:
        obs, r, terminated, truncated, info = env.step(policy(obs, info))
        rewards.append(r)
        done = terminated or truncated
    ax.plot(np.arange(len(rewards)) * 0.01, np.cumsum(rewards), label=f"seed {seed}")
    print(f"seed {seed}: return {sum(rewards):.1f}, terminated={terminated}, truncated={truncated}")
ax.set(xlabel="t (s)", ylabel="cumulative reward", title="robust adaptive controller as the policy")
ax.legend()
ax.grid(alpha=0.3)

# %%
# A random policy for comparison (torques drawn from the action space).
obs, info = env.reset(seed=0)
env.action_space.seed(0)
ret, done = 0.0, False
while not done:
    obs, r, terminated, truncated, info = env.step(env.action_space.sample())
    ret += r
    done = terminated or truncated
print(f"random policy: return {ret:.1f}, terminated={terminated} ({info.get('message', '')})")
