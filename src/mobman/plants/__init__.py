"""Plants: models of the robot behind one interface (:class:`mobman.plants.base.Plant`),
registered in :data:`mobman.registry.PLANTS`:

* ``"paper"`` — :func:`mobman.plants.paper.paper_plant`, the paper's Section 6 model;
* ``"symbolic"`` — :mod:`mobman.plants.symbolic`, a rigid-body model derived with SymPy;
* ``"mujoco"`` — :mod:`mobman.plants.mujoco_plant`, MuJoCo (extra ``mobman[mujoco]``).

A new plant is one module plus one :func:`mobman.registry.register_plant` call.
"""

from __future__ import annotations

from mobman.plants.base import Failure, ODEChecks, Plant, ReducedODEPlant, StepReport
from mobman.registry import PLANTS, PlantSpec, register_plant


def _paper(params, disturbance=None, **kw):
    from mobman.plants.paper import paper_plant

    return paper_plant(params, disturbance, **kw)


def _symbolic(params, disturbance=None, **kw):
    from mobman.plants.symbolic import symbolic_plant

    return symbolic_plant(params, disturbance, **kw)


def _mujoco(params, disturbance=None, **kw):
    from mobman.plants.mujoco_plant import MujocoPlant

    return MujocoPlant(params, disturbance)


register_plant(PlantSpec("paper", _paper, title="paper model (Section 6)",
                         description="the paper's coupled reduced model, RK4"))
register_plant(PlantSpec("symbolic", _symbolic, title="rigid body (SymPy, Kane)",
                         description="the physical robot derived with Kane's method, RK4"))
register_plant(PlantSpec("mujoco", _mujoco, title="MuJoCo", extra="mujoco", has_dt=False,
                         description="the physical robot in MuJoCo, wheels rolling by friction (1 ms step)"))


def make_plant(name: str, params, disturbance=None, *, dt: float | None = None) -> Plant:
    """Build a registered plant by name with its actual parameters.

    Parameters
    ----------
    name : str
        Registered plant name: ``"paper"``, ``"symbolic"``, ``"mujoco"`` or one a plugin
        registered.
    params : RobotParams or ParameterSchedule
        The plant's actual parameters (fields float or ``(nbatch,)``).
    disturbance : callable, optional
        ``disturbance(t) -> (tau_d1, tau_d2)`` (N, N, N m; N m); default none.
    dt : float, optional
        Integration step of the ODE plants (s); when not given, the plant's default
        (0.005 s for ``"paper"``, 0.0025 s for ``"symbolic"``). MuJoCo keeps its own
        physics timestep.

    Returns
    -------
    Plant
        The plant.

    Raises
    ------
    MobmanInputError
        An unknown name (the message lists the choices), or parameters the plant rejects.
    """
    return PLANTS[name].build(params, disturbance, dt=dt)


__all__ = ["PLANTS", "Failure", "ODEChecks", "Plant", "ReducedODEPlant", "StepReport", "make_plant"]
