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
    """``(size,)`` or ``(nbatch, size)`` finite float array, read-only copy."""
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise MobmanInputError(f"{name} must be {size} numbers, got {value!r}") from None
    batch = arr.ndim == 2 and arr.shape[1] == size and arr.shape[0] > 0
    if arr.dtype != float or not (arr.shape == (size,) or batch):
        raise MobmanInputError(
            f"{name} must have shape ({size},) or (nbatch, {size}), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise MobmanInputError(f"{name} must be finite, got {arr.tolist()}")
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True)
class SinusoidalDisturbance:
    """Sinusoidal disturbance ``tau_d = offset + amplitude * sin(omega t + phase)``.

    Element-wise on the 5 generalised coordinates ``[x, y, phi, theta1, theta2]``
    (N, N, N m, N m, N m); it enters Eq. (4) as ``tau_d1 = tau_d[:3]`` and
    ``tau_d2 = tau_d[3:]``. ``disturbance(t)`` (``t`` in s) returns
    ``(tau_d1, tau_d2)`` of shapes ``(3,)`` and ``(2,)`` when every field is shared, or
    ``(nbatch, 3)`` and ``(nbatch, 2)`` when any is per sample. The defaults are no
    disturbance.

    Parameters
    ----------
    amplitude : array_like, shape ``(5,)`` or ``(nbatch, 5)``, optional
        Amplitudes (N, N, N m, N m, N m); default zeros.
    omega : array_like, shape ``(5,)`` or ``(nbatch, 5)``, optional
        Angular frequencies (rad/s); default ones.
    phase : array_like, shape ``(5,)`` or ``(nbatch, 5)``, optional
        Phases (rad); default zeros.
    offset : array_like, shape ``(5,)`` or ``(nbatch, 5)``, optional
        Constant part (N, N, N m, N m, N m); default zeros.

    Raises
    ------
    MobmanInputError
        A field that is not numbers, of another shape, or not finite.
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
        return tau[..., :3], tau[..., 3:]

    @property
    def nbatch(self) -> int | None:
        """int or None: batch size of the per-sample fields (``None`` when all are shared).

        Raises :class:`~mobman.errors.MobmanInputError` when the ``(nbatch, 5)`` fields
        have different batch sizes.
        """
        sizes = {getattr(self, k).shape[0] for k in ("amplitude", "omega", "phase", "offset")
                 if getattr(self, k).ndim == 2}
        if len(sizes) > 1:
            raise MobmanInputError(f"disturbance fields have different batch sizes {sorted(sizes)}")
        return sizes.pop() if sizes else None


def zero_disturbance() -> SinusoidalDisturbance:
    """Return no disturbance (every torque zero).

    Returns
    -------
    SinusoidalDisturbance
        With zero amplitude and offset.
    """
    return SinusoidalDisturbance()


def paper_disturbance() -> SinusoidalDisturbance:
    """Return the paper's disturbance (Section 6).

    ``tau_d1 = [-sin t, 3 cos t, -2 sin t]`` (N, N, N m) on ``(x, y, phi)`` and
    ``tau_d2 = [sin t, -cos t]`` (N m) on the joints, with ``t`` in s.

    Returns
    -------
    SinusoidalDisturbance
        Shared by the batch: ``(5,)`` fields.
    """
    h = math.pi / 2
    return SinusoidalDisturbance(
        amplitude=np.array([-1.0, 3.0, -2.0, 1.0, -1.0]),
        omega=np.ones(5),
        phase=np.array([0.0, h, 0.0, 0.0, h]),
    )
