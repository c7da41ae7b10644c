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
from types import MappingProxyType

import numpy as np
import numpy.typing as npt

from mobman.errors import MobmanInputError
from mobman.schema import field_info, meta

Scalar = float | npt.NDArray[np.float64]

G_EARTH = 9.81  # m/s^2, the paper's gravity (Section 6, F2)

#: Strictly positive sizes (m): below 1e-6 the model's ``1 / r^2`` terms overflow or
#: lose all precision (a wheel radius of 1e-300 m).
_SIZE = (1e-6, None)
#: Strictly positive quantities (kg, m/s^2): ``> 0`` in a scenario file; the Python API
#: also refuses values below :data:`_TINY`.
_POSITIVE = (0.0, None)
#: Smallest admissible value of every strictly positive field (Python API).
_TINY = 1e-6
#: Masses, lengths and inertias that may be zero (a massless link is the model's limit).
_NONNEG = (0.0, None)


@dataclass(frozen=True)
class RobotParams:
    """Constant physical parameters of the robot (SI units), Table 1.

    The defaults are Table 1's nominal column (what every controller is given). Every
    field is a float or a ``(nbatch,)`` array (one value per sample of a batch); arrays
    are stored as read-only copies, 0-d arrays as floats.

    The text of Section 6 swaps the verbal descriptions of ``Iw`` and ``I0``; mobman
    follows the matrices, where ``Iw`` enters as wheel spin inertia (``b = 2 Iw / r^2``)
    and ``I0`` as platform yaw inertia (in ``mat33``) [reading, spec section 2].

    Parameters
    ----------
    m0 : float or ndarray, shape ``(nbatch,)``
        Platform mass (kg), > 0 (at least 1e-6).
    m1 : float or ndarray, shape ``(nbatch,)``
        Link 1 mass (kg), >= 0.
    m2 : float or ndarray, shape ``(nbatch,)``
        Link 2 mass (kg), >= 0.
    l1 : float or ndarray, shape ``(nbatch,)``
        Link 1 length (m), >= 0.
    l2 : float or ndarray, shape ``(nbatch,)``
        Link 2 length (m), >= 0: the lever arm of gravity in ``F2 = [0, m2 g l2 sin theta2]``.
    r : float or ndarray, shape ``(nbatch,)``
        Drive-wheel radius (m), > 0 (at least 1e-6: the model divides by ``r^2``).
    R : float or ndarray, shape ``(nbatch,)``
        Half the track width (m), > 0; Table 1 gives ``2R = 0.3 m``.
    d : float or ndarray, shape ``(nbatch,)``
        Distance from the axle midpoint G to the arm base C (m), >= 0.
    Iw : float or ndarray, shape ``(nbatch,)``
        Spin inertia of one drive wheel about its axle (kg m^2), >= 0.
    I0 : float or ndarray, shape ``(nbatch,)``
        Platform yaw inertia (kg m^2), >= 0.
    I1 : float or ndarray, shape ``(nbatch,)``
        Link 1 inertia (kg m^2), >= 0.
    I2 : float or ndarray, shape ``(nbatch,)``
        Link 2 inertia (kg m^2), >= 0.
    g : float or ndarray, shape ``(nbatch,)``
        Gravity (m/s^2), > 0; default 9.81 (Section 6).

    Raises
    ------
    MobmanInputError
        A field that is a bool or a string, not a number, not finite, of more than one
        dimension or an empty array, negative, or (``m0``, ``r``, ``R``, ``g``) not
        above zero or below 1e-6; the message names the field.
    """

    m0: Scalar = field(default=40.0, metadata=meta(
        "kg", (), _POSITIVE, "platform mass", exclusive=True))
    m1: Scalar = field(default=6.0, metadata=meta("kg", (), _NONNEG, "link 1 mass"))
    m2: Scalar = field(default=4.0, metadata=meta("kg", (), _NONNEG, "link 2 mass"))
    l1: Scalar = field(default=1.1, metadata=meta("m", (), _NONNEG, "link 1 length"))
    l2: Scalar = field(default=0.8, metadata=meta("m", (), _NONNEG, "link 2 length"))
    r: Scalar = field(default=0.1, metadata=meta("m", (), _SIZE, "drive-wheel radius"))
    R: Scalar = field(default=0.15, metadata=meta(
        "m", (), _SIZE, "half the track width (the paper's 2R is the wheel separation)"))
    d: Scalar = field(default=0.3, metadata=meta(
        "m", (), _NONNEG, "distance from the axle midpoint G to the arm base C"))
    Iw: Scalar = field(default=2.0, metadata=meta(
        "kg m^2", (), _NONNEG, "spin inertia of one drive wheel about its axle"))
    I0: Scalar = field(default=2.0, metadata=meta("kg m^2", (), _NONNEG, "platform yaw inertia"))
    I1: Scalar = field(default=1.0, metadata=meta("kg m^2", (), _NONNEG, "link 1 inertia"))
    I2: Scalar = field(default=1.0, metadata=meta("kg m^2", (), _NONNEG, "link 2 inertia"))
    g: Scalar = field(default=G_EARTH, metadata=meta(
        "m/s^2", (), _POSITIVE, "gravity", exclusive=True))

    def __post_init__(self) -> None:
        for name in PARAMETER_FIELDS:
            object.__setattr__(self, name, _checked_parameter(name, getattr(self, name)))

    def replace(self, **changes: Scalar) -> RobotParams:
        """Return a copy with some fields changed (validated again).

        Parameters
        ----------
        **changes : float or ndarray, shape ``(nbatch,)``
            New values by field name, in the field's unit.

        Returns
        -------
        RobotParams
            The new parameters.

        Raises
        ------
        MobmanInputError
            A new value fails the checks of :class:`RobotParams`, or a name is not a field.
        """
        unknown = sorted(set(changes) - set(PARAMETER_FIELDS))
        if unknown:
            raise MobmanInputError(
                f"params has no field {unknown[0]!r}; expected some of {list(PARAMETER_FIELDS)}")
        return dataclasses.replace(self, **changes)

    def as_dict(self) -> dict[str, Scalar]:
        """Return the fields as a dictionary.

        Returns
        -------
        dict of str to float or ndarray
            ``field name -> value`` (SI units, floats or ``(nbatch,)`` arrays), in
            declaration order.
        """
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}


#: ``field -> (unit, description)`` for every physical parameter of :class:`RobotParams`,
#: read from the fields' metadata (declared once, on the fields).
PARAMETER_FIELDS: dict[str, tuple[str, str]] = {
    name: (info.unit, info.doc) for name, info in field_info(RobotParams).items()}
#: Smallest admissible value of the strictly positive fields (their metadata's low bound).
_MINIMUM: dict[str, float] = {
    name: max(info.bounds[0], _TINY) for name, info in field_info(RobotParams).items()
    if info.bounds is not None and info.bounds[0] is not None
    and (info.bounds[0] > 0 or info.exclusive)}
_STRICTLY_POSITIVE = set(_MINIMUM)


def _checked_parameter(name: str, raw: object) -> Scalar:
    """Return one validated field of :class:`RobotParams` (float or read-only array).

    Parameters
    ----------
    name : str
        The field's name (a key of :data:`PARAMETER_FIELDS`).
    raw : object
        The value given: a number or a ``(nbatch,)`` array, in the field's unit.

    Returns
    -------
    float or ndarray, shape ``(nbatch,)``
        A float for a scalar, else a read-only copy.

    Raises
    ------
    MobmanInputError
        As for :class:`RobotParams`; the message names ``params.<name>``.
    """
    unit, what = PARAMETER_FIELDS[name]
    if isinstance(raw, (bool, np.bool_, str, bytes)):
        raise MobmanInputError(f"params.{name} must be a number ({unit}), got {raw!r}")
    try:
        value = np.asarray(raw, dtype=float)
    except (TypeError, ValueError):
        raise MobmanInputError(f"params.{name} must be a number ({unit}), got {raw!r}") from None
    if value.ndim > 1 or (value.ndim == 1 and value.size == 0):
        raise MobmanInputError(
            f"params.{name} must be a scalar or a non-empty 1-D batch array, "
            f"got shape {value.shape}")
    if not np.all(np.isfinite(value)):
        raise MobmanInputError(f"params.{name} must be finite, got {value.tolist()}")
    lowest = _MINIMUM.get(name)
    if lowest is not None and np.any(value <= 0):
        raise MobmanInputError(f"params.{name} ({what}) must be > 0 {unit}, got {value.tolist()}")
    if lowest is not None and np.any(value < lowest):
        raise MobmanInputError(
            f"params.{name} ({what}) must be >= {lowest:g} {unit}, got {value.tolist()}")
    if lowest is None and np.any(value < 0):
        raise MobmanInputError(f"params.{name} ({what}) must be >= 0 {unit}, got {value.tolist()}")
    if value.ndim == 0:
        return float(value)
    value = value.copy()
    value.setflags(write=False)
    return value


#: Table 1, nominal column: what every controller is given.
TABLE1_NOMINAL = RobotParams()

#: Table 1, actual column, constant part (the time-varying entries are in
#: :func:`table1_actual`).
_TABLE1_ACTUAL_CONST = RobotParams(m0=50.0, m1=8.0, m2=2.0, l1=1.2, l2=1.2, I0=2.0, I2=1.0)


def _batch_field(name: str, value: object) -> Scalar:
    """A finite float, or a read-only ``(nbatch,)`` float array (validated)."""
    if isinstance(value, (bool, np.bool_, str)):
        raise MobmanInputError(f"{name} must be a number or a 1-D batch array, got {value!r}")
    arr = np.asarray(value, dtype=float) if not isinstance(value, float) else None
    if arr is None:
        if not math.isfinite(value):
            raise MobmanInputError(f"{name} must be finite, got {value}")
        return value
    if arr.ndim > 1 or arr.size == 0 and arr.ndim == 1:
        raise MobmanInputError(
            f"{name} must be a scalar or a non-empty 1-D batch array, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise MobmanInputError(f"{name} must be finite, got {arr.tolist()}")
    if arr.ndim == 0:
        return float(arr)
    arr = arr.copy()
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True)
class Sinusoid:
    """A parameter that varies in time as ``mean + amplitude * sin(omega t + phase)``.

    Table 1's actual ``m2``, ``I0`` and ``I2`` are of this form. Calling the object,
    ``sinusoid(t)``, returns the value at time ``t`` (s): a float when every field is a
    float, otherwise a ``(nbatch,)`` array.

    Parameters
    ----------
    mean : float or ndarray, shape ``(nbatch,)``
        Mean value, in the unit of the parameter it replaces.
    amplitude : float or ndarray, shape ``(nbatch,)``
        Amplitude, same unit (may be negative).
    omega : float or ndarray, shape ``(nbatch,)``
        Angular frequency (rad/s).
    phase : float or ndarray, shape ``(nbatch,)``, optional
        Phase (rad); ``pi/2`` turns the sine into a cosine. Default 0.

    Raises
    ------
    MobmanInputError
        A field that is a bool or a string, not finite, of more than one dimension or an
        empty array.
    """

    mean: Scalar
    amplitude: Scalar
    omega: Scalar  # rad/s
    phase: Scalar = 0.0  # rad; pi/2 turns sin into cos

    def __post_init__(self) -> None:
        for name in ("mean", "amplitude", "omega", "phase"):
            object.__setattr__(self, name, _batch_field(f"sinusoid.{name}", getattr(self, name)))

    def __call__(self, t: float) -> Scalar:
        if all(isinstance(v, float) for v in (self.omega, self.phase, self.mean, self.amplitude)):
            return self.mean + self.amplitude * math.sin(self.omega * t + self.phase)
        return self.mean + self.amplitude * np.sin(self.omega * t + self.phase)

    def minimum(self) -> Scalar:
        """Return the lowest value the sinusoid takes over ``t >= 0``.

        Returns
        -------
        ndarray, shape ``()`` or ``(nbatch,)``
            ``mean - |amplitude|`` where ``omega != 0`` (reached within one period), the
            constant ``mean + amplitude sin(phase)`` where ``omega == 0``; in the unit of
            the parameter. A 0-d array when every field is a float.
        """
        return np.where(np.asarray(self.omega) != 0, np.asarray(self.mean) - np.abs(self.amplitude),
                        np.asarray(self.mean) + np.asarray(self.amplitude) * np.sin(self.phase))


@dataclass(frozen=True)
class ParameterSchedule:
    """Actual plant parameters as a function of time, ``schedule(t) -> RobotParams``.

    ``schedule(t)`` (``t`` in s) returns a :class:`RobotParams` whose field ``name`` is
    ``max(varying[name](t), floors[name])`` (or ``max(base.name, floors[name])`` for a
    floored constant field) and ``base.name`` otherwise. The values built there are not
    validated again (hot loop of the integrator). Both mappings are stored as read-only
    copies.

    Parameters
    ----------
    base : RobotParams, optional
        The constant entries (default: Table 1's nominal values).
    varying : mapping of str to Sinusoid, optional
        Field name to its :class:`Sinusoid` in time.
    floors : mapping of str to float or ndarray, shape ``(nbatch,)``, optional
        Field name to a lower bound applied after the variation (``max(value, floor)``),
        in the field's unit; ``-inf`` is "no floor" (for the samples of a batch that have
        none). The named way to keep the paper scenario's mass matrix away from
        singularity (spec section 3).

    Raises
    ------
    MobmanInputError
        ``base`` is not a :class:`RobotParams`; ``varying`` or ``floors`` is not a
        mapping, names a field that is not a parameter, holds a value of ``varying`` that
        is not a :class:`Sinusoid` or a floor that is not a finite number >= 0 (or
        ``-inf``); a varying field whose floored minimum goes below zero (``m0``, ``r``,
        ``R``, ``g``: reaches zero). Reaching exactly zero (Table 1's ``I2``, ``m2`` at
        ``t = 3 pi``) is allowed and caught at run time.
    """

    base: RobotParams = field(default_factory=RobotParams)
    varying: Mapping[str, Sinusoid] = field(default_factory=dict)
    floors: Mapping[str, Scalar] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not isinstance(self.base, RobotParams):
            raise MobmanInputError(f"base must be a RobotParams, got {type(self.base).__name__}")
        for group, mapping in (("varying", self.varying), ("floors", self.floors)):
            if not isinstance(mapping, Mapping):
                raise MobmanInputError(f"{group} must be a mapping of parameter name to value, "
                                       f"got {type(mapping).__name__}")
            for name in mapping:
                if name not in PARAMETER_FIELDS:
                    raise MobmanInputError(
                        f"{group}.{name} is not a parameter; "
                        f"expected one of {sorted(PARAMETER_FIELDS)}"
                    )
        for name, fn in self.varying.items():
            if not isinstance(fn, Sinusoid):
                raise MobmanInputError(
                    f"varying.{name} must be a Sinusoid, got {type(fn).__name__}")
        # read-only copies: the caller's dicts cannot change the schedule later
        object.__setattr__(self, "varying", MappingProxyType(dict(self.varying)))
        floors = {k: _floor_value(k, v) for k, v in self.floors.items()}
        object.__setattr__(self, "floors", MappingProxyType(floors))
        self._check_lower_bounds()

    def _check_lower_bounds(self) -> None:
        """A mass, length or inertia whose schedule goes below zero (``m0, r, R, g``:
        reaches zero) is rejected, naming the field; reaching exactly zero (Table 1's
        ``I2``, ``m2`` at ``t = 3 pi``) is allowed and caught at run time."""
        for name, fn in self.varying.items():
            lowest = fn.minimum()
            floor = self.floors.get(name)
            if floor is not None:
                lowest = np.maximum(lowest, floor)
            strict = name in _STRICTLY_POSITIVE
            bad = np.asarray(lowest <= 0 if strict else lowest < 0)
            if np.any(bad):
                worst = float(np.min(lowest))
                raise MobmanInputError(
                    f"varying.{name} ({PARAMETER_FIELDS[name][1]}) goes "
                    f"{'to or ' if strict else ''}below zero: "
                    f"lowest value mean - |amplitude| = {worst:.6g} {PARAMETER_FIELDS[name][0]}"
                    + (f" with floor {floor}" if floor is not None else "")
                    + f"; expected {'> 0' if strict else '>= 0'}"
                )

    @property
    def is_constant(self) -> bool:
        """bool: True when no field varies in time (``varying`` is empty; floors may apply)."""
        return not self.varying

    def __call__(self, t: float) -> RobotParams:
        if not self.varying and not self.floors:
            return self.base
        changes: dict[str, Scalar] = {}
        for name, fn in self.varying.items():
            changes[name] = fn(t)
        for name, floor in self.floors.items():
            value = changes.get(name, getattr(self.base, name))
            batched = np.ndim(value) or np.ndim(floor)
            changes[name] = np.maximum(value, floor) if batched else max(value, floor)
        # object.__setattr__ path: skip re-validation in the integrator's hot loop, the
        # values are finite and the floors non-negative by construction; a negative
        # amplitude swing below zero is caught by the plant's mass-matrix check.
        new = object.__new__(RobotParams)
        for f in dataclasses.fields(RobotParams):
            object.__setattr__(new, f.name, changes.get(f.name, getattr(self.base, f.name)))
        return new

    def with_floors(self, **floors: float) -> ParameterSchedule:
        """Return a copy with floors added or replaced.

        Parameters
        ----------
        **floors : float or ndarray, shape ``(nbatch,)``
            Lower bound by field name, in the field's unit (``-inf``: none).

        Returns
        -------
        ParameterSchedule
            The schedule with ``{**self.floors, **floors}``.

        Raises
        ------
        MobmanInputError
            As for :class:`ParameterSchedule`.
        """
        return dataclasses.replace(self, floors={**self.floors, **floors})


def _floor_value(name: str, floor: object) -> Scalar:
    if isinstance(floor, (bool, np.bool_, str)):
        raise MobmanInputError(f"floors.{name} must be a number >= 0, got {floor!r}")
    arr = np.asarray(floor, dtype=float)
    # -inf is "no floor" (used for the samples of a batch that have none)
    negative = np.any(np.isfinite(arr) & (arr < 0))
    if arr.ndim > 1 or np.any(np.isnan(arr)) or np.any(arr == np.inf) or negative:
        raise MobmanInputError(
            f"floors.{name} must be a finite value >= 0 (or a 1-D batch of them, -inf for none), "
            f"got {floor}"
        )
    if arr.ndim == 0:
        return float(arr)
    arr = arr.copy()
    arr.setflags(write=False)
    return arr


def constant_schedule(params: RobotParams) -> ParameterSchedule:
    """Return a schedule that returns ``params`` at every time.

    Parameters
    ----------
    params : RobotParams
        The constant parameters.

    Returns
    -------
    ParameterSchedule
        ``ParameterSchedule(base=params)``, no variation and no floor.
    """
    return ParameterSchedule(base=params)


def table1_actual(floors: Mapping[str, float] | None = None) -> ParameterSchedule:
    """Return Table 1's actual parameters as a schedule in time.

    ``m2 = 2 + 2 sin 0.5t`` (kg), ``I0 = 2 + cos 0.5t`` (kg m^2) and
    ``I2 = 1 + sin 0.5t`` (kg m^2); the constant entries are ``m0 = 50``, ``m1 = 8`` (kg),
    ``l1 = 1.2``, ``l2 = 1.2`` (m) and the nominal ``r``, ``R``, ``d``, ``Iw``, ``I1``,
    ``g``. ``m2`` and ``I2`` reach 0 at ``t = 3 pi`` (and every ``4 pi`` after): the
    paper model's mass matrix is singular there (spec section 3); see ``floors``.

    Parameters
    ----------
    floors : mapping of str to float, optional
        Lower bounds by field name (for example ``{"I2": 0.5}``); none by default.

    Returns
    -------
    ParameterSchedule
        The actual column of Table 1.

    Raises
    ------
    MobmanInputError
        A floor that :class:`ParameterSchedule` rejects.
    """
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
    """Return ``params`` as a :class:`ParameterSchedule`.

    Parameters
    ----------
    params : RobotParams or ParameterSchedule
        Constant parameters (wrapped by :func:`constant_schedule`) or a schedule
        (returned as is).

    Returns
    -------
    ParameterSchedule
        The schedule.

    Raises
    ------
    MobmanInputError
        ``params`` is neither.
    """
    if isinstance(params, ParameterSchedule):
        return params
    if isinstance(params, RobotParams):
        return constant_schedule(params)
    raise MobmanInputError(
        f"params must be a RobotParams or a ParameterSchedule, got {type(params).__name__}"
    )
