"""Gymnasium environments (extra ``mobman[gym]``).

Importing this package registers:

=============================  ===========================================================
``mobman/PaperTracking-v0``    the paper's tracking task
                               (:class:`~mobman.envs.tracking.PaperTrackingEnv`)
=============================  ===========================================================

::

    import gymnasium as gym
    import mobman.envs  # registers the ids

    env = gym.make("mobman/PaperTracking-v0", randomize={
        "plant.actual.m0": {"dist": "uniform", "low": 0.9, "high": 1.1, "relative": "factor"}})
    obs, info = env.reset(seed=1)

Without the import, Gymnasium's ``module:id`` form imports it:
``gym.make("mobman.envs:mobman/PaperTracking-v0")``. A mobman controller is a ready-made
baseline policy: :func:`controller_policy` (``controller_policy(env)`` takes a made
environment). ``gym.make_vec("mobman/PaperTracking-v0", num_envs=64)`` steps all episodes
in one compiled call (:mod:`mobman.envs.vector`) instead of 64 copies.
The version suffix changes whenever an episode's numbers would change (dynamics,
observation, reward, termination).
"""

from __future__ import annotations

from mobman.errors import MissingExtraError

try:
    import gymnasium
except ImportError:
    raise MissingExtraError("gymnasium", "gym", "mobman.envs (Gymnasium environments)") from None

from mobman.envs.tracking import (
    ACTION_LABELS,
    DEFAULT_TORQUE_LIMIT,
    OBS_LABELS,
    OBS_UNITS,
    ControllerPolicy,
    PaperTrackingEnv,
    RewardWeights,
    controller_policy,
    observation_parts,
)

ENV_IDS = ("mobman/PaperTracking-v0",)
#: the registered episode length in steps: the paper scenario's 20 s at 0.01 s
MAX_EPISODE_STEPS = 2000


def register_envs() -> None:
    """Register mobman's environments with Gymnasium (idempotent; also the target of a
    ``gymnasium.envs`` entry point).

    ``mobman/PaperTracking-v0`` has ``max_episode_steps`` :data:`MAX_EPISODE_STEPS`
    (``gymnasium.make`` adds its ``TimeLimit``; pass ``max_episode_steps=`` to ``make``
    for a longer scenario) and a ``vector_entry_point``,
    :class:`mobman.envs.vector.PaperTrackingVectorEnv`.
    """
    if "mobman/PaperTracking-v0" not in gymnasium.registry:
        gymnasium.register(
            id="mobman/PaperTracking-v0",
            entry_point="mobman.envs.tracking:PaperTrackingEnv",
            vector_entry_point="mobman.envs.vector:PaperTrackingVectorEnv",
            max_episode_steps=MAX_EPISODE_STEPS,
        )


register_envs()

__all__ = [
    "ACTION_LABELS",
    "DEFAULT_TORQUE_LIMIT",
    "ENV_IDS",
    "MAX_EPISODE_STEPS",
    "OBS_LABELS",
    "OBS_UNITS",
    "ControllerPolicy",
    "PaperTrackingEnv",
    "RewardWeights",
    "controller_policy",
    "observation_parts",
    "register_envs",
]
