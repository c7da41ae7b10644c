"""The plant interface every model of the robot sits behind.

A plant turns held input torques into motion over one control period. The simulator
(:mod:`mobman.simulation`) only ever calls the methods of :class:`Plant`, so the
paper model, the SymPy-derived rigid-body model and MuJoCo are interchangeable.

Canonical measured state (all plants), ``x`` of shape ``(nbatch, 9)``::

    x = [x, y, phi, theta1, theta2, v, omega, theta1_dot, theta2_dot]
        (m, m, rad, rad, rad, m/s, rad/s, rad/s, rad/s); (x, y) is the arm base C.

Input ``u`` of shape ``(nbatch, 4)``: ``[tau_right, tau_left, tau_1, tau_2]`` (N m),
held constant over the period (zero-order hold).

ODE plants are described by one pure function (the *reduced dynamics*)::

    reduced_dynamics(q (n,5), nu (n,2), qr_dot (n,2), u (n,4),
                     tau_d1 (3,)|(n,3), tau_d2 (2,)|(n,2), p: RobotParams)
        -> (Mbar (n,4,4), f (n,4))     with   Mbar [nu_dot; qr_ddot] = f

and wrapped by :class:`ReducedODEPlant`, which integrates it with RK4 and checks every
evaluation for a singular mass matrix, a non-finite value or a divergence.
"""

from __future__ import annotations

import enum
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np
import numpy.typing as npt

from mobman.disturbances import SinusoidalDisturbance, zero_disturbance
from mobman.errors import MobmanInputError
from mobman.params import ParameterSchedule, RobotParams, as_schedule

FloatArray = npt.NDArray[np.float64]

ReducedDynamicsFn = Callable[
    [FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, RobotParams],
    tuple[FloatArray, FloatArray],
]


class Failure(enum.IntEnum):
    """Why a sample stopped. ``OK`` means it has not."""

    OK = 0
    SINGULAR_MASS_MATRIX = 1
    NON_FINITE = 2
    DIVERGED = 3
    PLANT_ERROR = 4


@dataclass
class StepReport:
    """Per-sample outcome of one :meth:`Plant.advance` call.

    ``code (nbatch,)`` :class:`Failure` values, ``time (nbatch,)`` the time (s) at which
    the failure was detected (NaN where OK), ``detail`` a message per sample ("" where OK).
    """

    code: npt.NDArray[np.int8]
    time: FloatArray
    detail: list[str]

    @classmethod
    def ok(cls, nbatch: int) -> StepReport:
        return cls(np.zeros(nbatch, np.int8), np.full(nbatch, np.nan), [""] * nbatch)

    def flag(self, mask: npt.NDArray[np.bool_], code: Failure, t: float, details: list[str]) -> None:
        """Record ``code`` at time ``t`` for the samples in ``mask`` not already failed."""
        new = mask & (self.code == Failure.OK)
        for i, msg in zip(np.flatnonzero(mask), details):
            if new[i]:
                self.detail[i] = msg
        self.time[new] = t
        self.code[new] = code


@runtime_checkable
class Plant(Protocol):
    """What the simulator needs from a plant. ``nbatch`` is the leading axis everywhere."""

    name: str

    def initial_state(self, x0: FloatArray) -> FloatArray:
        """Plant-internal state from the canonical state ``x0 (nbatch, 9)``."""
        ...

    def measure(self, X: FloatArray) -> FloatArray:
        """Canonical state ``(nbatch, 9)`` from the plant-internal state."""
        ...

    def advance(
        self, t0: float, X: FloatArray, u: FloatArray, period: float, active: npt.NDArray[np.bool_]
    ) -> tuple[FloatArray, StepReport]:
        """Advance the ``active`` samples from ``t0`` to ``t0 + period`` under held ``u``.

        Returns the new internal state (inactive samples unchanged) and a report; a
        sample that fails keeps its last good state.
        """
        ...


def check_substeps(period: float, dt: float, *, name: str = "plant dt") -> int:
    """Number of integration steps per control period; a non-integer ratio is an error."""
    if not (np.isfinite(dt) and dt > 0):
        raise MobmanInputError(f"{name} must be a positive number of seconds, got {dt}")
    ratio = period / dt
    n = int(round(ratio))
    if n < 1 or abs(ratio - n) > 1e-9 * max(1.0, ratio):
        raise MobmanInputError(
            f"{'horizon' if name == 'control period' else 'control period'} {period} s must be a whole "
            f"multiple of the {name} {dt} s, "
            f"got ratio {ratio:.6g}"
        )
    return n


@dataclass(frozen=True)
class ODEChecks:
    """Thresholds that stop a sample (failures as data, never silent NaN).

    ``max_condition``: largest admissible condition number of the reduced mass matrix;
    ``max_speed`` (m/s or rad/s) and ``max_position`` (m or rad): divergence bounds.
    """

    max_condition: float = 1e8
    max_speed: float = 1e3
    max_position: float = 1e4


@dataclass(frozen=True)
class ReducedODEPlant:
    """A plant given by a reduced-dynamics function, integrated with classical RK4.

    ``params`` are the *actual* parameters (a :class:`ParameterSchedule`, evaluated at
    every RK4 stage), ``disturbance(t) -> (tau_d1, tau_d2)`` is evaluated likewise.
    ``dt`` (s) is the integration step; the control period must be a whole multiple.
    """

    dynamics: ReducedDynamicsFn
    params: ParameterSchedule
    disturbance: Callable[[float], tuple[FloatArray, FloatArray]] = field(default_factory=zero_disturbance)
    dt: float = 0.005
    name: str = "ode"
    checks: ODEChecks = field(default_factory=ODEChecks)

    def __post_init__(self) -> None:
        object.__setattr__(self, "params", as_schedule(self.params))
        if not (np.isfinite(self.dt) and self.dt > 0):
            raise MobmanInputError(f"plant dt must be a positive number of seconds, got {self.dt}")

    def initial_state(self, x0: FloatArray) -> FloatArray:
        return np.array(x0, dtype=float, copy=True)

    def measure(self, X: FloatArray) -> FloatArray:
        return X

    def derivative(
        self, t: float, x: FloatArray, u: FloatArray, report: StepReport | None = None
    ) -> FloatArray:
        """``x_dot (nbatch, 9)``; a sample whose mass matrix is singular or ill-conditioned
        gets a zero derivative and is flagged in ``report``."""
        p = self.params(t)
        tau_d1, tau_d2 = self.disturbance(t)
        q, nu, qr_dot = x[:, :5], x[:, 5:7], x[:, 7:9]
        Mbar, f = self.dynamics(q, nu, qr_dot, u, tau_d1, tau_d2, p)
        eig = np.linalg.eigvalsh(Mbar)  # ascending, (nbatch, 4)
        lo, hi = eig[:, 0], eig[:, -1]
        with np.errstate(divide="ignore", invalid="ignore"):
            singular = ~(np.isfinite(lo) & (lo > 0) & (hi <= self.checks.max_condition * lo))
        nonfinite = ~np.all(np.isfinite(f), axis=1) & ~singular
        bad = singular | nonfinite
        if np.any(bad):
            Mbar = Mbar.copy()
            Mbar[bad] = np.eye(4)
            f = np.where(bad[:, None], 0.0, f)
            if report is not None:
                report.flag(
                    singular,
                    Failure.SINGULAR_MASS_MATRIX,
                    t,
                    [
                        f"reduced mass matrix singular or ill-conditioned at t = {t:.4f} s "
                        f"(eigenvalues {lo[i]:.3g} .. {hi[i]:.3g}, condition limit "
                        f"{self.checks.max_condition:.0e})"
                        for i in np.flatnonzero(singular)
                    ],
                )
                report.flag(
                    nonfinite,
                    Failure.NON_FINITE,
                    t,
                    [
                        f"non-finite generalised force at t = {t:.4f} s (input torques "
                        f"{np.round(u[i], 6).tolist()}, or a disturbance)"
                        for i in np.flatnonzero(nonfinite)
                    ],
                )
        acc = np.linalg.solve(Mbar, f[..., None])[..., 0]
        xdot = np.empty_like(x)
        phi = q[:, 2]
        d = np.asarray(p.d)
        xdot[:, 0] = np.cos(phi) * nu[:, 0] - d * np.sin(phi) * nu[:, 1]  # Eq. (12)
        xdot[:, 1] = np.sin(phi) * nu[:, 0] + d * np.cos(phi) * nu[:, 1]
        xdot[:, 2] = nu[:, 1]
        xdot[:, 3:5] = qr_dot
        xdot[:, 5:9] = acc
        if np.any(bad):
            xdot[bad] = 0.0
        return xdot

    def advance(
        self, t0: float, X: FloatArray, u: FloatArray, period: float, active: npt.NDArray[np.bool_]
    ) -> tuple[FloatArray, StepReport]:
        n = check_substeps(period, self.dt)
        h = period / n
        report = StepReport.ok(X.shape[0])
        x = X.copy()
        for i in range(n):
            t = t0 + i * h
            x_new = rk4_step(lambda tt, xx: self.derivative(tt, xx, u, report), t, x, h)
            check_state(x_new, t + h, report, self.checks)
            ok = active & (report.code == Failure.OK)
            x[ok] = x_new[ok]
            if not np.any(ok):
                break
        return x, report


def rk4_step(
    f: Callable[[float, FloatArray], FloatArray], t: float, x: FloatArray, h: float
) -> FloatArray:
    """One classical Runge-Kutta step of size ``h`` (s) for ``x_dot = f(t, x)``."""
    k1 = f(t, x)
    k2 = f(t + 0.5 * h, x + 0.5 * h * k1)
    k3 = f(t + 0.5 * h, x + 0.5 * h * k2)
    k4 = f(t + h, x + h * k3)
    return x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def check_state(x: FloatArray, t: float, report: StepReport, checks: ODEChecks) -> None:
    """Flag non-finite or diverging samples of the canonical state ``x (nbatch, 9)``."""
    finite = np.all(np.isfinite(x), axis=1)
    if not np.all(finite):
        bad = ~finite
        report.flag(
            bad, Failure.NON_FINITE, t,
            [f"non-finite state at t = {t:.4f} s" for _ in np.flatnonzero(bad)],
        )
    with np.errstate(invalid="ignore"):
        speed = np.max(np.abs(x[:, 5:9]), axis=1)
        pos = np.max(np.abs(x[:, 0:5]), axis=1)
    div = finite & ((speed > checks.max_speed) | (pos > checks.max_position))
    if np.any(div):
        idx = np.flatnonzero(div)
        which = np.argmax(np.abs(x[idx]) / _LIMIT_SCALE(checks), axis=1)
        report.flag(
            div, Failure.DIVERGED, t,
            [
                f"diverged at t = {t:.4f} s: |{_STATE_NAMES[j]}| = {abs(x[i, j]):.3g} {_STATE_UNITS[j]} "
                f"exceeds {(checks.max_speed if j >= 5 else checks.max_position):g}"
                for i, j in zip(idx, which)
            ],
        )


_STATE_NAMES = ("x", "y", "phi", "theta1", "theta2", "v", "omega", "theta1_dot", "theta2_dot")
_STATE_UNITS = ("m", "m", "rad", "rad", "rad", "m/s", "rad/s", "rad/s", "rad/s")


def _LIMIT_SCALE(checks: ODEChecks) -> FloatArray:  # noqa: N802
    return np.array([checks.max_position] * 5 + [checks.max_speed] * 4)


__all__ = [
    "Failure",
    "ODEChecks",
    "Plant",
    "ReducedDynamicsFn",
    "ReducedODEPlant",
    "SinusoidalDisturbance",
    "StepReport",
    "check_substeps",
    "check_state",
    "rk4_step",
]
