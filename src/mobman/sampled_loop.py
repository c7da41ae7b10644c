"""The sampled joint loop: numbers in, numbers out (why the paper's scenario breaks).

Pure loop mathematics, no scenario and no controller object: the functions take gains,
inertias, periods and schedule coefficients (floats or arrays) and return floats or
arrays. The scenario-level prediction built on them (a scenario's gains, control period
and ``I2`` schedule) is :func:`mobman.reporting.loop_prediction.predict_joint2_loop`.

Near the reference, joint 2 of the paper model is ``I2(t) e_ddot = -u`` (coupling and
gravity aside), and every controller of the paper applies, through Eqs. (42)-(44),
the PD law ``u = (I2_nom k + kappa2) e_dot + kappa2 k e`` (the nominal ``M22 k e_dot``
of Eq. 44 plus ``kappa2 r``), held over each control period ``T``. With the
zero-order hold the error evolves as::

    [e; e_dot]_{k+1} = A(J) [e; e_dot]_k,
    A(J) = [[1 - Kp T^2/(2J),  T - Kd T^2/(2J)],
            [  - Kp T / J,      1 - Kd T / J  ]],   Kp = kappa2 k,  Kd = I2_nom k + kappa2

which is stable only while the spectral radius of ``A`` is below one, i.e. while the
actual inertia ``J = I2(t)`` stays above a critical value (about ``Kd T / 2``,
:func:`critical_inertia`). ``I2(t) = 1 + sin 0.5 t`` falls below it
(:func:`time_inertia_below`) long before it reaches 0 at ``t = 3 pi``
(:func:`time_inertia_reaches`).
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
from scipy.optimize import brentq

Scalar = float | npt.NDArray[np.float64]
"""A float, or an array of per-sample values (``(nbatch,)``)."""


def joint_loop_matrix(J: float, Kp: float, Kd: float, T: float) -> np.ndarray:
    """Return the discrete error map ``A(J)`` of the sampled joint PD loop.

    ``[e; e_dot]_{k+1} = A(J) [e; e_dot]_k`` for ``J e_ddot = -(Kd e_dot + Kp e)`` held
    over each period ``T`` (zero-order hold), see the module docstring.

    Parameters
    ----------
    J : float
        Actual joint inertia (kg m^2), > 0.
    Kp : float
        Proportional gain (N m/rad), ``kappa2 k`` in Eqs. (42)-(44).
    Kd : float
        Derivative gain (N m s/rad), ``I2_nom k + kappa2``.
    T : float
        Control period (s).

    Returns
    -------
    ndarray, shape ``(2, 2)``
        ``A(J)``.
    """
    return np.array(
        [[1 - Kp * T * T / (2 * J), T - Kd * T * T / (2 * J)], [-Kp * T / J, 1 - Kd * T / J]]
    )


def spectral_radius(J: float, Kp: float, Kd: float, T: float) -> float:
    """Return the spectral radius of :func:`joint_loop_matrix` (the loop is stable below 1).

    Parameters
    ----------
    J : float
        Actual joint inertia (kg m^2).
    Kp : float
        Proportional gain (N m/rad).
    Kd : float
        Derivative gain (N m s/rad).
    T : float
        Control period (s).

    Returns
    -------
    float
        Largest eigenvalue modulus of ``A(J)``.
    """
    return float(np.max(np.abs(np.linalg.eigvals(joint_loop_matrix(J, Kp, Kd, T)))))


def _critical_inertia_one(kappa2: float, k: float, I_nom: float, T: float) -> float:
    Kp, Kd = kappa2 * k, I_nom * k + kappa2
    f = lambda J: spectral_radius(J, Kp, Kd, T) - 1.0
    hi = 100.0
    while f(hi) >= 0.0:  # gains so high that the limit lies above 100 kg m^2
        if hi >= 1e12:
            # unstable at every inertia: for large J the map acts like the continuous loop
            # J s^2 + (Kd - Kp T / 2) s + Kp with no damping left once Kp T / 2 >= Kd
            return math.inf
        hi *= 10.0
    return float(brentq(f, 1e-9, hi, xtol=1e-12))


def critical_inertia(
    kappa2: Scalar = 150.0, k: Scalar = 5.0, I_nom: Scalar = 1.0, T: Scalar = 0.01
) -> Scalar:
    """Return the smallest inertia for which the sampled joint loop is stable.

    The root in ``J`` of ``spectral_radius(J, kappa2 k, I_nom k + kappa2, T) = 1``
    (Brent's method); about ``Kd T / 2``. The defaults are the paper's joint-2 values:
    ``critical_inertia()`` is 0.775 kg m^2.

    Parameters
    ----------
    kappa2 : float or ndarray, shape ``(nbatch,)``, optional
        Joint-2 entry of ``kappa2`` (N m s/rad), Eq. (42); default 150.
    k : float or ndarray, shape ``(nbatch,)``, optional
        Joint-2 entry of ``k`` (1/s), Eq. (21); default 5.
    I_nom : float or ndarray, shape ``(nbatch,)``, optional
        The nominal ``I2`` (kg m^2) of Eq. (44); default 1.
    T : float or ndarray, shape ``(nbatch,)``, optional
        Control period (s); default 0.01.

    Returns
    -------
    float or ndarray, shape ``(nbatch,)``
        Critical inertia (kg m^2); ``inf`` where the loop is stable for no inertia
        (``Kp T / 2 >= Kd``). A float when every argument is a float, otherwise an array
        of the broadcast shape.
    """
    args = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in (kappa2, k, I_nom, T)))
    if args[0].ndim == 0:
        return _critical_inertia_one(*(float(a) for a in args))
    return np.array(
        [_critical_inertia_one(*(float(a[i]) for a in args)) for i in np.ndindex(args[0].shape)]
    ).reshape(args[0].shape)


def _first_time_one(
    J: float, mean: float, amplitude: float, omega: float, phase: float, strict: bool
) -> float:
    """First ``t >= 0`` with ``mean + amplitude sin(omega t + phase)`` below ``J``
    (``strict``) or at most ``J``; ``inf`` if never."""
    below = (lambda v: v < J) if strict else (lambda v: v <= J)
    if amplitude == 0.0 or omega == 0.0:  # a constant
        return 0.0 if below(mean + amplitude * math.sin(phase)) else math.inf
    if amplitude < 0.0:  # -A sin(x) = A sin(x + pi)
        amplitude, phase = -amplitude, phase + math.pi
    if omega < 0.0:  # sin(-|w| t + p) = sin(|w| t + pi - p)
        omega, phase = -omega, math.pi - phase
    c = (J - mean) / amplitude  # sin(theta) below c, theta = omega t + phase
    tol = 1e-12
    if c > 1.0 + tol or (not strict and c >= 1.0 - tol):
        return 0.0  # always (or at once) below
    if c < -1.0 - tol or (strict and c <= -1.0 + tol):
        return math.inf  # the minimum mean - amplitude never goes below J
    if below(mean + amplitude * math.sin(phase)):
        return 0.0
    a = math.asin(min(1.0, max(-1.0, c)))
    # sin(theta) = c on its descending branch at theta = pi - a (mod 2 pi):
    # the first one after phase
    entry = math.pi - a
    theta = entry + 2.0 * math.pi * math.ceil((phase - entry) / (2.0 * math.pi) - 1e-15)
    return max(0.0, (theta - phase) / omega)


def _first_time(J, mean, amplitude, omega, phase, floor, strict: bool) -> Scalar:
    args = np.broadcast_arrays(
        *(np.asarray(a, dtype=float) for a in (J, mean, amplitude, omega, phase, floor))
    )
    out = np.empty(args[0].shape)
    for i in np.ndindex(args[0].shape):
        j, m, a, w, p, f = (float(x[i]) for x in args)
        # the floored schedule max(s(t), f) is below j exactly when s(t) is and f is too
        floored_out = (f >= j) if strict else (f > j)
        out[i] = math.inf if floored_out else _first_time_one(j, m, a, w, p, strict)
    return float(out) if out.ndim == 0 else out


def time_inertia_below(
    J: Scalar,
    mean: Scalar = 1.0,
    amplitude: Scalar = 1.0,
    omega: Scalar = 0.5,
    phase: Scalar = 0.0,
    *,
    floor: Scalar = -math.inf,
) -> Scalar:
    """Return the first time at which a floored sinusoidal inertia is below ``J``.

    The schedule is ``max(mean + amplitude sin(omega t + phase), floor)`` (the
    :class:`mobman.params.Sinusoid` of ``plant.actual.varying.I2`` with the variant's
    floor). The defaults are Table 1's ``I2(t) = 1 + sin 0.5t``:
    ``time_inertia_below(0.775)`` is 6.74 s.

    Parameters
    ----------
    J : float or ndarray, shape ``(nbatch,)``
        Threshold (kg m^2), e.g. :func:`critical_inertia`.
    mean : float or ndarray, shape ``(nbatch,)``, optional
        Mean of the schedule (kg m^2); default 1.
    amplitude : float or ndarray, shape ``(nbatch,)``, optional
        Its amplitude (kg m^2); default 1.
    omega : float or ndarray, shape ``(nbatch,)``, optional
        Its angular frequency (rad/s); default 0.5.
    phase : float or ndarray, shape ``(nbatch,)``, optional
        Its phase (rad); default 0.
    floor : float or ndarray, shape ``(nbatch,)``, optional
        Lower bound of the schedule (kg m^2); ``-inf`` (default) is none.

    Returns
    -------
    float or ndarray, shape ``(nbatch,)``
        First ``t >= 0`` (s) with the schedule strictly below ``J``; ``math.inf`` if it
        never is (its minimum, or its floor, stays at or above ``J``); ``0`` if it starts
        below. A float when every argument is a float.
    """
    return _first_time(J, mean, amplitude, omega, phase, floor, strict=True)


def time_inertia_reaches(
    J: Scalar,
    mean: Scalar = 1.0,
    amplitude: Scalar = 1.0,
    omega: Scalar = 0.5,
    phase: Scalar = 0.0,
    *,
    floor: Scalar = -math.inf,
) -> Scalar:
    """Return the first time at which a floored sinusoidal inertia is at most ``J``.

    As :func:`time_inertia_below` with ``<=`` instead of ``<``.
    ``time_inertia_reaches(0.0)`` is where the paper model's mass matrix is singular:
    ``3 pi`` s for Table 1's ``I2(t) = 1 + sin 0.5t``.

    Parameters
    ----------
    J : float or ndarray, shape ``(nbatch,)``
        Threshold (kg m^2).
    mean : float or ndarray, shape ``(nbatch,)``, optional
        Mean of the schedule (kg m^2); default 1.
    amplitude : float or ndarray, shape ``(nbatch,)``, optional
        Its amplitude (kg m^2); default 1.
    omega : float or ndarray, shape ``(nbatch,)``, optional
        Its angular frequency (rad/s); default 0.5.
    phase : float or ndarray, shape ``(nbatch,)``, optional
        Its phase (rad); default 0.
    floor : float or ndarray, shape ``(nbatch,)``, optional
        Lower bound of the schedule (kg m^2); ``-inf`` (default) is none.

    Returns
    -------
    float or ndarray, shape ``(nbatch,)``
        First ``t >= 0`` (s) with the schedule at most ``J``; ``math.inf`` if never.
    """
    return _first_time(J, mean, amplitude, omega, phase, floor, strict=False)
