"""What every controller is: a pure law plus the values it closes over.

A control law is a pure function::

    law(t, x, ref, state, nominal, gains) -> ControlOutput

``t`` (s); ``x (n,9)`` the measured canonical state; ``ref`` a
``(PlatformReferenceSample, ArmReferenceSample)`` pair; ``state (n, ns)`` the
controller state (``[Theta1_hat, Theta2_hat]`` for the robust adaptive law, empty for
the others); ``nominal`` the controller's :class:`RobotParams` (never the plant's);
``gains`` a :class:`ControllerGains`. It returns torques and the *rate* of the
controller state; :meth:`Controller.step` turns that into the next state for a
sampled (zero-order-hold) controller, and the simulator's continuous mode integrates
it with the plant.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from mobman.controllers.gains import ControllerGains
from mobman.params import RobotParams

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class ControlOutput:
    """``tau (n,4)`` = [tau_right, tau_left, tau_1, tau_2] (N m); ``tau_bar_v (n,2)``
    reduced platform input [N, N m]; ``state_dot (n,ns)``; ``signals``: named
    ``(n, k)`` arrays for logging (``nu_d``, ``e_platform``, ``e_arm``, ``z``, ``r``)."""

    tau: FloatArray
    tau_bar_v: FloatArray
    state_dot: FloatArray
    signals: dict[str, FloatArray] = field(default_factory=dict)


Law = Callable[..., ControlOutput]


@dataclass(frozen=True)
class Controller:
    """A control law with its nominal parameters, gains and initial state."""

    name: str
    law: Law
    nominal: RobotParams
    gains: ControllerGains
    state_size: int = 0
    initial: FloatArray = field(default_factory=lambda: np.zeros(0))

    def initial_state(self, nbatch: int) -> FloatArray:
        """``(nbatch, state_size)`` copy of the initial controller state."""
        return np.tile(np.asarray(self.initial, dtype=float), (nbatch, 1)).reshape(nbatch, self.state_size)

    def __call__(self, t: float, x: FloatArray, ref: tuple, state: FloatArray) -> ControlOutput:
        return self.law(t, x, ref, state, self.nominal, self.gains)

    def step(self, t: float, x: FloatArray, ref: tuple, state: FloatArray, period: float) -> tuple[ControlOutput, FloatArray]:
        """Sampled controller: output and ``next_state = state + period * state_dot``
        (forward Euler of Eqs. 47-48 at the control period)."""
        out = self(t, x, ref, state)
        return out, state + period * out.state_dot
