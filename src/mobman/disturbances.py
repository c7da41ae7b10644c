"""External disturbances ``tau_d1`` (on ``x, y, phi``) and ``tau_d2`` (on the joints).

A disturbance is any callable ``disturbance(t) -> (tau_d1, tau_d2)`` with shapes
``(3,)`` or ``(nbatch, 3)`` and ``(2,)`` or ``(nbatch, 2)`` (N, N, N m; N m, N m).
It enters the plant as in Eq. (4): on the left-hand side, so the reduced platform
force is ``-S^T tau_d1`` and the joint force ``-tau_d2``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from mobman.errors import MobmanInputError

FloatArray = npt.NDArray[np.float64]


def _vector(name: str, value: object, size: int) -> FloatArray:
    arr = np.asarray(value, dtype=float)
    if arr.shape != (size,):
        raise MobmanInputError(f"{name} must have shape ({size},), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise MobmanInputError(f"{name} must be finite, got {arr.tolist()}")
    return arr


@dataclass(frozen=True)
class SinusoidalDisturbance:
    """``tau_d = offset + amplitude * sin(omega t + phase)`` element-wise on the
    5 generalised coordinates ``[x, y, phi, theta1, theta2]`` (N, N, N m, N m, N m).
    """

    amplitude: FloatArray = field(default_factory=lambda: np.zeros(5))
    omega: FloatArray = field(default_factory=lambda: np.ones(5))  # rad/s
    phase: FloatArray = field(default_factory=lambda: np.zeros(5))  # rad
    offset: FloatArray = field(default_factory=lambda: np.zeros(5))

    def __post_init__(self) -> None:
        for name in ("amplitude", "omega", "phase", "offset"):
            object.__setattr__(self, name, _vector(f"disturbance.{name}", getattr(self, name), 5))

    def __call__(self, t: float) -> tuple[FloatArray, FloatArray]:
        tau = self.offset + self.amplitude * np.sin(self.omega * t + self.phase)
        return tau[:3], tau[3:]


def zero_disturbance() -> SinusoidalDisturbance:
    """No disturbance."""
    return SinusoidalDisturbance()


def paper_disturbance() -> SinusoidalDisturbance:
    """Section 6: ``tau_d1 = [-sin t, 3 cos t, -2 sin t]``, ``tau_d2 = [sin t, -cos t]``."""
    h = math.pi / 2
    return SinusoidalDisturbance(
        amplitude=np.array([-1.0, 3.0, -2.0, 1.0, -1.0]),
        omega=np.ones(5),
        phase=np.array([0.0, h, 0.0, 0.0, h]),
    )
