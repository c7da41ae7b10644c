"""Plants: models of the robot behind one interface (:class:`mobman.plants.base.Plant`).

* ``"paper"`` — :func:`mobman.plants.paper.paper_plant`, the paper's Section 6 model;
* ``"symbolic"`` — :mod:`mobman.plants.symbolic`, a rigid-body model derived with SymPy;
* ``"mujoco"`` — :mod:`mobman.plants.mujoco_plant`, MuJoCo (extra ``mobman[mujoco]``).
"""

from __future__ import annotations

from mobman.errors import MobmanInputError
from mobman.plants.base import Failure, ODEChecks, Plant, ReducedODEPlant, StepReport

PLANTS = ("paper", "symbolic", "mujoco")


def make_plant(name: str, params, disturbance=None, *, dt: float | None = None) -> Plant:
    """A plant by name with actual ``params`` (RobotParams or ParameterSchedule).

    ``dt`` (s) is the integration step of the ODE plants; MuJoCo keeps its own
    physics timestep.
    """
    if name == "paper":
        from mobman.plants.paper import paper_plant

        return paper_plant(params, disturbance, **({"dt": dt} if dt else {}))
    if name == "symbolic":
        from mobman.plants.symbolic import symbolic_plant

        return symbolic_plant(params, disturbance, **({"dt": dt} if dt else {}))
    if name == "mujoco":
        from mobman.plants.mujoco_plant import MujocoPlant

        return MujocoPlant(params, disturbance)
    raise MobmanInputError(f"plant must be one of {list(PLANTS)}, got {name!r}")


__all__ = ["PLANTS", "Failure", "ODEChecks", "Plant", "ReducedODEPlant", "StepReport", "make_plant"]
