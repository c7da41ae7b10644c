"""The paper's Section 6 model as a plant."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import numpy.typing as npt

from mobman import model
from mobman.disturbances import zero_disturbance
from mobman.params import ParameterSchedule, RobotParams
from mobman.plants.base import ODEChecks, ReducedODEPlant

FloatArray = npt.NDArray[np.float64]


def paper_plant(
    params: RobotParams | ParameterSchedule,
    disturbance: Callable[[float], tuple[FloatArray, FloatArray]] | None = None,
    *,
    dt: float = 0.005,
    checks: ODEChecks | None = None,
) -> ReducedODEPlant:
    """The coupled reduced plant of :mod:`mobman.model` with actual ``params``."""
    return ReducedODEPlant(
        dynamics=model.reduced_dynamics,
        params=params,
        disturbance=disturbance or zero_disturbance(),
        dt=dt,
        name="paper",
        checks=checks or ODEChecks(),
        mass_matrix=model.reduced_mass_matrix_of,
        forcing=model.reduced_forcing,
    )
