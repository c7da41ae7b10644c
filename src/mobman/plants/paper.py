"""The paper's Section 6 model as a plant, registered as ``"paper"``.

The registration (the last statement) carries everything the rest of mobman needs:
the factory, the display title and the compiled form the ``numba`` backend runs
(:data:`mobman.kernel.forms.PAPER_PLANT`, named as a string: this module does not
import the kernel, which sits on a higher floor).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import numpy.typing as npt

from mobman.disturbances import zero_disturbance
from mobman.model import reduced_dynamics, reduced_forcing, reduced_mass_matrix_of
from mobman.params import ParameterSchedule, RobotParams
from mobman.plants.base import ODEChecks, ReducedODEPlant
from mobman.registry import PlantSpec, register_plant

FloatArray = npt.NDArray[np.float64]


def paper_plant(
    params: RobotParams | ParameterSchedule,
    disturbance: Callable[[float], tuple[FloatArray, FloatArray]] | None = None,
    *,
    dt: float = 0.005,
    checks: ODEChecks | None = None,
) -> ReducedODEPlant:
    """Return the paper's Section 6 model as a plant (Eqs. 8 and 10, RK4).

    The coupled reduced plant of :mod:`mobman.model`: its mass matrix does not depend on
    the state, so it is factored once per stage time.

    Parameters
    ----------
    params : RobotParams or ParameterSchedule
        The plant's actual parameters (Table 1 "Actual": :func:`mobman.params.table1_actual`).
    disturbance : callable, optional
        ``disturbance(t) -> (tau_d1, tau_d2)``; default none.
    dt : float, optional
        Integration step (s); default 0.005.
    checks : ODEChecks, optional
        Failure thresholds; default :class:`ODEChecks`.

    Returns
    -------
    ReducedODEPlant
        Named ``"paper"``.

    Raises
    ------
    MobmanInputError
        A ``dt`` that is not a positive number, a disturbance that is not callable or
        parameters of another type.
    """
    return ReducedODEPlant(
        dynamics=reduced_dynamics,
        params=params,
        disturbance=disturbance or zero_disturbance(),
        dt=dt,
        name="paper",
        checks=checks or ODEChecks(),
        mass_matrix=reduced_mass_matrix_of,
        forcing=reduced_forcing,
    )


SPEC = register_plant(PlantSpec(
    "paper", paper_plant, title="paper model (Section 6)",
    description="the paper's coupled reduced model, RK4",
    compiled="mobman.kernel.forms:PAPER_PLANT", rank=0, dynamics=reduced_dynamics,
))
"""The registration of the paper plant (entry point ``paper`` of ``mobman.plants``)."""
