"""Setting sampled values: the plant's schedule, the scenario's disturbance, the initial state.

Each function takes ``vals``, target name -> value, where a value is a float (one
episode, or a ``[set]`` value shared by a batch) or an ``(n,)`` array (one value per
sample of a batch), and returns the object of :mod:`mobman.simulation`'s per-sample data
model: fields of shape ``()`` when nothing is per sample, ``(n,)``/``(n, k)`` otherwise.
Everything is elementwise in the sample axis, so a sample's inputs do not depend on the
batch it is in. Targets that are not set keep the scenario's values.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
import numpy.typing as npt

from mobman.params import PARAMETER_FIELDS, ParameterSchedule, RobotParams, Sinusoid
from mobman.uncertainty.targets import (
    CHANNELS,
    INITIAL_FIELDS,
    SINUSOID_FIELDS,
    WAVE_FIELDS,
    initial_base,
)

FloatArray = npt.NDArray[np.float64]
Values = Mapping[str, "float | FloatArray"]


def schedule_with(sched: ParameterSchedule, vals: Values) -> ParameterSchedule:
    """Return an actual schedule with ``plant.actual.*`` targets set.

    Parameters
    ----------
    sched : ParameterSchedule
        The scenario's schedule (its variant's floors included).
    vals : dict
        Target -> value: ``plant.actual.<p>``, ``plant.actual.varying.<p>.<field>``,
        ``plant.actual.floors.<p>`` (units of the parameter; rad/s, rad for ``omega``,
        ``phase``).

    Returns
    -------
    ParameterSchedule
        The new schedule; a parameter that starts to vary gets ``mean`` = its base
        value and zeros elsewhere.

    Raises
    ------
    MobmanInputError
        A value the parameter model rejects (a negative mass, a sinusoid below zero).
    """
    base_kw = {p: vals.get(f"plant.actual.{p}", getattr(sched.base, p)) for p in PARAMETER_FIELDS}
    names = set(sched.varying) | {
        k.split(".")[3] for k in vals if k.startswith("plant.actual.varying.")
    }
    varying = {}
    for p in sorted(names, key=list(PARAMETER_FIELDS).index):
        s = sched.varying.get(p)
        start = (
            {"mean": getattr(sched.base, p), "amplitude": 0.0, "omega": 0.0, "phase": 0.0}
            if s is None
            else {f: getattr(s, f) for f in SINUSOID_FIELDS}
        )
        start = {f: vals.get(f"plant.actual.varying.{p}.{f}", v) for f, v in start.items()}
        n = max((np.size(v) for v in start.values() if np.ndim(v)), default=0)
        if n:
            # one field per sample: give all four per sample (same values), so the
            # compiled path never mistakes the schedule for a shared one
            start = {
                f: np.broadcast_to(np.asarray(v, dtype=float), (n,)).copy()
                for f, v in start.items()
            }
        varying[p] = Sinusoid(**start)
    floors = dict(sched.floors)
    for k, v in vals.items():
        if k.startswith("plant.actual.floors."):
            floors[k.split(".")[3]] = v
    return ParameterSchedule(base=RobotParams(**base_kw), varying=varying, floors=floors)


def channel_vector(base, vals: Values, prefix: str, n: int | None = None) -> FloatArray:
    """Return a per-channel vector with ``<prefix>.<channel>`` targets set.

    Parameters
    ----------
    base : sequence of 5 floats
        The values on ``x, y, phi, theta1, theta2``.
    vals : dict
        Target -> value.
    prefix : str
        e.g. ``"disturbance.amplitude"``.
    n : int, optional
        Batch size when a value is per sample.

    Returns
    -------
    ndarray, shape (5,) or (n, 5)
        ``(5,)`` when nothing is set per sample (every set value a float), else
        ``(n, 5)`` with the set channels per sample.
    """
    keys = [f"{prefix}.{ch}" for ch in CHANNELS]
    given = [k for k in keys if k in vals]
    if not given:
        return np.array(base, dtype=float)
    if all(np.ndim(vals[k]) == 0 for k in given) and n is None:
        out = np.array(base, dtype=float)
        for i, k in enumerate(keys):
            if k in vals:
                out[i] = vals[k]
        return out
    rows = n if n is not None else max(np.size(vals[k]) for k in given)
    out = np.tile(np.array(base, dtype=float), (rows, 1))
    for i, k in enumerate(keys):
        if k in vals:
            out[:, i] = vals[k]
    return out


def sinusoidal_disturbance(scenario, vals: Values, n: int | None = None):
    """Return the scenario's disturbance with ``disturbance.<field>.<channel>`` targets set.

    Parameters
    ----------
    scenario : Scenario
        The scenario (its ``[disturbance]``).
    vals : dict
        Target -> value (N or N m for ``amplitude``/``offset``, rad/s, rad).
    n : int, optional
        Batch size when a value is per sample.

    Returns
    -------
    SinusoidalDisturbance
        ``offset + amplitude sin(omega t + phase)`` with fields ``(5,)`` or ``(n, 5)``.
    """
    from mobman.disturbances import SinusoidalDisturbance

    dm = scenario.model.disturbance
    return SinusoidalDisturbance(
        *(channel_vector(getattr(dm, f), vals, f"disturbance.{f}", n) for f in WAVE_FIELDS)
    )


def initial_state(scenario, vals: Values, n: int | None = None) -> FloatArray:
    """Return the canonical initial state with ``initial.<field>`` targets set.

    Parameters
    ----------
    scenario : Scenario
        The scenario (its ``[initial]``).
    vals : dict
        Target -> value (``initial.phi_deg`` in degrees, the rest SI).
    n : int, optional
        Batch size: ``None`` gives one state.

    Returns
    -------
    ndarray, shape (9,) or (n, 9)
        ``[x, y, phi, theta1, theta2, v, omega, theta1_dot, theta2_dot]``
        (m, m, rad, rad, rad, m/s, rad/s, rad/s, rad/s).
    """
    base = initial_base(scenario)
    if n is None:
        x0 = np.array([vals.get(f"initial.{f}", base[f]) for f in INITIAL_FIELDS], dtype=float)
        x0[2] = math.radians(x0[2])
        return x0
    x0 = np.empty((n, 9))
    for i, f in enumerate(INITIAL_FIELDS):
        v = vals.get(f"initial.{f}", base[f])
        x0[:, i] = np.radians(v) if f == "phi_deg" else v
    return x0
