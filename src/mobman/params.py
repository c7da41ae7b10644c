"""Physical parameters of the mobile manipulator (paper Table 1) and their schedules.

Two distinct objects always exist in a closed loop (style pattern 3):

* the controller's **nominal** :class:`RobotParams` (constants, Table 1 "Nominal"), and
* the plant's **actual** :class:`ParameterSchedule`, a callable of time that returns a
  :class:`RobotParams` (Table 1 "Actual": ``m2 = 2 + 2 sin 0.5t``,
  ``I0 = 2 + cos 0.5t``, ``I2 = 1 + sin 0.5t``), evaluated inside the integrator.

Every field may be a float or an array of shape ``(nbatch,)``; arrays broadcast against
the batch axis of the state, so one code path serves one run and a Monte Carlo batch.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Union

import numpy as np
import numpy.typing as npt

from mobman.errors import MobmanInputError

Scalar = Union[float, npt.NDArray[np.float64]]

G_EARTH = 9.81  # m/s^2, the paper's gravity (Section 6, F2)

#: (field, unit, lower bound kind) for every physical parameter.
PARAMETER_FIELDS: dict[str, tuple[str, str]] = {
    "m0": ("kg", "platform mass"),
    "m1": ("kg", "link 1 mass"),
    "m2": ("kg", "link 2 mass"),
    "l1": ("m", "link 1 length"),
    "l2": ("m", "link 2 length"),
    "r": ("m", "drive-wheel radius"),
    "R": ("m", "half the track width (the paper's 2R is the wheel separation)"),
    "d": ("m", "distance from the axle midpoint G to the arm base C"),
    "Iw": ("kg m^2", "spin inertia of one drive wheel about its axle"),
    "I0": ("kg m^2", "platform yaw inertia"),
    "I1": ("kg m^2", "link 1 inertia"),
    "I2": ("kg m^2", "link 2 inertia"),
    "g": ("m/s^2", "gravity"),
}
_STRICTLY_POSITIVE = {"m0", "r", "R", "g"}


@dataclass(frozen=True)
class RobotParams:
    """Constant physical parameters (SI units). Defaults are Table 1's nominal column.

    The text of Section 6 swaps the verbal descriptions of ``Iw`` and ``I0``; mobman
    follows the matrices, where ``Iw`` enters as wheel spin inertia (``b = 2 Iw / r^2``)
    and ``I0`` as platform yaw inertia (in ``mat33``) [reading, spec section 2].
    """

    m0: Scalar = 40.0  # kg, platform mass
    m1: Scalar = 6.0  # kg, link 1 mass
    m2: Scalar = 4.0  # kg, link 2 mass
    l1: Scalar = 1.1  # m, link 1 length
    l2: Scalar = 0.8  # m, link 2 length (F2 lever arm)
    r: Scalar = 0.1  # m, drive-wheel radius
    R: Scalar = 0.15  # m, half track (Table 1 gives 2R = 0.3 m)
    d: Scalar = 0.3  # m, G to C
    Iw: Scalar = 2.0  # kg m^2, wheel spin inertia
    I0: Scalar = 2.0  # kg m^2, platform yaw inertia
    I1: Scalar = 1.0  # kg m^2, link 1 inertia
    I2: Scalar = 1.0  # kg m^2, link 2 inertia
    g: Scalar = G_EARTH  # m/s^2

    def __post_init__(self) -> None:
        for name in PARAMETER_FIELDS:
            value = np.asarray(getattr(self, name), dtype=float)
            if value.ndim > 1:
                raise MobmanInputError(
                    f"params.{name} must be a scalar or a 1-D batch array, got shape {value.shape}"
                )
            if not np.all(np.isfinite(value)):
                raise MobmanInputError(f"params.{name} must be finite, got {value.tolist()}")
            if name in _STRICTLY_POSITIVE:
                if np.any(value <= 0):
                    raise MobmanInputError(
                        f"params.{name} ({PARAMETER_FIELDS[name][1]}) must be > 0 "
                        f"{PARAMETER_FIELDS[name][0]}, got {value.tolist()}"
                    )
            elif np.any(value < 0):
                raise MobmanInputError(
                    f"params.{name} ({PARAMETER_FIELDS[name][1]}) must be >= 0 "
                    f"{PARAMETER_FIELDS[name][0]}, got {value.tolist()}"
                )

    def replace(self, **changes: Scalar) -> RobotParams:
        """A copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)

    def as_dict(self) -> dict[str, Scalar]:
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}


#: Table 1, nominal column: what every controller is given.
TABLE1_NOMINAL = RobotParams()

#: Table 1, actual column, constant part (the time-varying entries are in
#: :func:`table1_actual`).
_TABLE1_ACTUAL_CONST = RobotParams(m0=50.0, m1=8.0, m2=2.0, l1=1.2, l2=1.2, I0=2.0, I2=1.0)


@dataclass(frozen=True)
class Sinusoid:
    """``mean + amplitude * sin(omega t + phase)``; a parameter that varies in time.

    Units are those of the parameter it replaces; ``omega`` in rad/s, ``phase`` in rad.
    """

    mean: float
    amplitude: float
    omega: float  # rad/s
    phase: float = 0.0  # rad; pi/2 turns sin into cos

    def __call__(self, t: float) -> float:
        return self.mean + self.amplitude * math.sin(self.omega * t + self.phase)


@dataclass(frozen=True)
class ParameterSchedule:
    """Actual plant parameters as a function of time, ``schedule(t) -> RobotParams``.

    ``base`` holds the constant entries; ``varying`` maps a field name to a
    :class:`Sinusoid`; ``floors`` maps a field name to a lower bound applied after the
    variation (``max(value, floor)``), the named way to keep the paper scenario's
    mass matrix away from singularity (spec section 3).
    """

    base: RobotParams = field(default_factory=RobotParams)
    varying: Mapping[str, Sinusoid] = field(default_factory=dict)
    floors: Mapping[str, Scalar] = field(default_factory=dict)

    def __post_init__(self) -> None:
        for group, mapping in (("varying", self.varying), ("floors", self.floors)):
            for name in mapping:
                if name not in PARAMETER_FIELDS:
                    raise MobmanInputError(
                        f"{group}.{name} is not a parameter; expected one of {sorted(PARAMETER_FIELDS)}"
                    )
        for name, floor in self.floors.items():
            arr = np.asarray(floor, dtype=float)
            # -inf is "no floor" (used for the samples of a batch that have none)
            if arr.ndim > 1 or np.any(np.isnan(arr)) or np.any(arr == np.inf) or np.any(np.isfinite(arr) & (arr < 0)):
                raise MobmanInputError(
                    f"floors.{name} must be a finite value >= 0 (or a 1-D batch of them, -inf for none), got {floor}"
                )

    @property
    def is_constant(self) -> bool:
        return not self.varying

    def __call__(self, t: float) -> RobotParams:
        if not self.varying and not self.floors:
            return self.base
        changes: dict[str, Scalar] = {}
        for name, fn in self.varying.items():
            changes[name] = fn(t)
        for name, floor in self.floors.items():
            value = changes.get(name, getattr(self.base, name))
            changes[name] = np.maximum(value, floor) if (np.ndim(value) or np.ndim(floor)) else max(value, floor)
        # object.__setattr__ path: skip re-validation in the integrator's hot loop, the
        # values are finite and the floors non-negative by construction; a negative
        # amplitude swing below zero is caught by the plant's mass-matrix check.
        new = object.__new__(RobotParams)
        for f in dataclasses.fields(RobotParams):
            object.__setattr__(new, f.name, changes.get(f.name, getattr(self.base, f.name)))
        return new

    def with_floors(self, **floors: float) -> ParameterSchedule:
        return dataclasses.replace(self, floors={**self.floors, **floors})


def constant_schedule(params: RobotParams) -> ParameterSchedule:
    """A schedule that returns ``params`` at every time."""
    return ParameterSchedule(base=params)


def table1_actual(floors: Mapping[str, float] | None = None) -> ParameterSchedule:
    """Table 1, actual column: ``m2 = 2 + 2 sin 0.5t``, ``I0 = 2 + cos 0.5t``,
    ``I2 = 1 + sin 0.5t`` (others constant). ``m2`` and ``I2`` reach 0 at
    ``t = 3 pi`` (and every ``4 pi`` after); see ``floors``."""
    return ParameterSchedule(
        base=_TABLE1_ACTUAL_CONST,
        varying={
            "m2": Sinusoid(2.0, 2.0, 0.5),
            "I0": Sinusoid(2.0, 1.0, 0.5, math.pi / 2),
            "I2": Sinusoid(1.0, 1.0, 0.5),
        },
        floors=dict(floors or {}),
    )


def as_schedule(params: RobotParams | ParameterSchedule) -> ParameterSchedule:
    if isinstance(params, ParameterSchedule):
        return params
    if isinstance(params, RobotParams):
        return constant_schedule(params)
    raise MobmanInputError(
        f"params must be a RobotParams or a ParameterSchedule, got {type(params).__name__}"
    )
