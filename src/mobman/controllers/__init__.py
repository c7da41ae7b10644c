"""Control laws: kinematic (Eq. 14), robust adaptive (Eqs. 41-48), the two baselines and
mobman's own ``smooth_adaptive`` (docs/smooth_adaptive.md).

Each controller module registers itself in :data:`mobman.registry.CONTROLLERS`
(``CONTROLLERS[name].build(nominal, gains)``) when it is imported; mobman's entry points
of the group ``mobman.controllers`` name those modules, so the registry finds them
without this package. This package only re-exports the common names."""

from mobman.controllers.base import PAPER_SIGNALS, Controller, ControlOutput
from mobman.controllers.computed_torque import computed_torque_controller, computed_torque_law
from mobman.controllers.gains import PAPER_GAINS, ControllerGains
from mobman.controllers.kinematic import arm_errors, kinematic_control, platform_errors
from mobman.controllers.robust_adaptive import (
    robust_adaptive_controller,
    robust_adaptive_law,
    robust_controller,
    robust_law,
)
from mobman.registry import CONTROLLERS

__all__ = [
    "CONTROLLERS",
    "PAPER_GAINS",
    "PAPER_SIGNALS",
    "ControlOutput",
    "Controller",
    "ControllerGains",
    "arm_errors",
    "computed_torque_controller",
    "computed_torque_law",
    "kinematic_control",
    "platform_errors",
    "robust_adaptive_controller",
    "robust_adaptive_law",
    "robust_controller",
    "robust_law",
]
