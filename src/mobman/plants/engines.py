"""Registrations of the plants that run on an external physics engine (MuJoCo).

Why a module of its own: registering must not import the engine (``mujoco`` is an
optional extra) nor the wrapper module that drives it, so the factory below imports
:mod:`mobman.plants.mujoco_plant` only when a MuJoCo plant is built. The entry point
``mujoco`` of the group ``mobman.plants`` names this module.
"""

from __future__ import annotations

from typing import Any

from mobman.registry import PlantSpec, register_plant


def mujoco_plant(params: Any, disturbance: Any = None) -> Any:
    """Build the MuJoCo plant (imports :mod:`mobman.plants.mujoco_plant` on first use).

    Parameters
    ----------
    params : RobotParams or ParameterSchedule
        The plant's actual parameters.
    disturbance : callable, optional
        ``disturbance(t) -> (tau_d1, tau_d2)`` (N, N, N m; N m); default none.

    Returns
    -------
    MujocoPlant
        The plant (its own physics timestep, 1 ms).

    Raises
    ------
    MissingExtraError
        ``mujoco`` is not installed (``pip install 'mobman[mujoco]'``).
    """
    from mobman.plants.mujoco_plant import MujocoPlant

    return MujocoPlant(params, disturbance)


MUJOCO = register_plant(PlantSpec(
    "mujoco", mujoco_plant, title="MuJoCo", extra="mujoco", has_dt=False,
    description="the physical robot in MuJoCo, wheels rolling by friction (1 ms step)", rank=2,
))
"""The registration of the MuJoCo plant (no compiled form: NumPy/MuJoCo only)."""
