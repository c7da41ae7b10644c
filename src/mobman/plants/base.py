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
from mobman.params import PARAMETER_FIELDS, ParameterSchedule, RobotParams, as_schedule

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


#: Width of the per-sample failure information that numerical code returns instead of
#: strings (messages are built afterwards by :func:`failure_message`):
#: SINGULAR_MASS_MATRIX ``[eig_lo, eig_hi, 0, 0, 0]``; NON_FINITE ``[0, ...]`` for the state,
#: ``[1, u0, u1, u2, u3]`` for the generalised force; DIVERGED ``[component, value, 0, 0, 0]``.
INFO_WIDTH = 5


@dataclass
class StepReport:
    """Per-sample outcome of one :meth:`Plant.advance` call.

    ``code (nbatch,)`` :class:`Failure` values, ``time (nbatch,)`` the time (s) at which
    the failure was detected (NaN where OK), ``info (nbatch, 5)`` the numbers a message
    needs (see ``INFO_WIDTH``), ``detail`` a ready message per sample where a plant gives
    one as text ("" otherwise; :func:`failure_message` builds the rest).
    """

    code: npt.NDArray[np.int8]
    time: FloatArray
    detail: list[str]
    info: FloatArray = field(default_factory=lambda: np.zeros((0, INFO_WIDTH)))

    def __post_init__(self) -> None:
        if self.info.shape[0] != self.code.shape[0]:
            self.info = np.zeros((self.code.shape[0], INFO_WIDTH))

    def messages(self, checks: ODEChecks | None = None) -> list[str]:
        """One message per sample ("" where OK), built from the codes and ``info``."""
        return _messages(self, checks)

    @classmethod
    def ok(cls, nbatch: int) -> StepReport:
        return cls(np.zeros(nbatch, np.int8), np.full(nbatch, np.nan), [""] * nbatch, np.zeros((nbatch, INFO_WIDTH)))

    def flag(self, mask: npt.NDArray[np.bool_], code: Failure, t: float | FloatArray,
             details: list[str] | None = None, info: FloatArray | None = None) -> None:
        """Record ``code`` at time ``t`` for the samples in ``mask`` not already failed;
        ``details``: one message per sample of ``mask`` (optional); ``info``: ``(nbatch, k)``
        numbers for the message (optional)."""
        new = mask & (self.code == Failure.OK)
        if not np.any(new):
            return
        if details is not None:
            for i, msg in zip(np.flatnonzero(mask), details):
                if new[i]:
                    self.detail[i] = msg
        if info is not None:
            k = info.shape[1]
            self.info[new, :k] = info[new]
        self.time[new] = t if np.ndim(t) == 0 else np.asarray(t)[new]
        self.code[new] = code


def _messages(report: StepReport, checks: ODEChecks | None = None) -> list[str]:
    return [report.detail[i] or failure_message(int(report.code[i]), float(report.time[i]), report.info[i], checks)
            for i in range(report.code.size)]


def failure_message(code: int, t: float, info: FloatArray, checks: ODEChecks | None = None) -> str:
    """The one-line message of a failure from its code, time (s) and ``info`` row."""
    checks = checks or ODEChecks()
    if code == Failure.SINGULAR_MASS_MATRIX:
        return (f"reduced mass matrix singular or ill-conditioned at t = {t:.4f} s "
                f"(eigenvalues {info[0]:.3g} .. {info[1]:.3g}, condition limit {checks.max_condition:.0e})")
    if code == Failure.NON_FINITE:
        if info[0] == 1:
            return (f"non-finite generalised force at t = {t:.4f} s (input torques "
                    f"{np.round(info[1:5], 6).tolist()}, or a disturbance)")
        return f"non-finite state at t = {t:.4f} s"
    if code == Failure.DIVERGED:
        j = int(info[0])
        limit = checks.max_speed if j >= 5 else checks.max_position
        return (f"diverged at t = {t:.4f} s: |{_STATE_NAMES[j]}| = {abs(info[1]):.3g} {_STATE_UNITS[j]} "
                f"exceeds {limit:g}")
    if code == Failure.PLANT_ERROR:
        return f"plant error at t = {t:.4f} s"
    return ""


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

    A plant whose reduced mass matrix does not depend on the state (the paper model)
    also gives ``mass_matrix(p, nbatch) -> Mbar`` and ``forcing(q, nu, qr_dot, u, tau_d1,
    tau_d2, p) -> f``: then the matrix, its conditioning check and its inverse are
    computed once per distinct stage time (and once for the whole batch when the
    parameters are shared), not at every derivative evaluation.
    """

    dynamics: ReducedDynamicsFn
    params: ParameterSchedule
    disturbance: Callable[[float], tuple[FloatArray, FloatArray]] = field(default_factory=zero_disturbance)
    dt: float = 0.005
    name: str = "ode"
    checks: ODEChecks = field(default_factory=ODEChecks)
    mass_matrix: Callable[..., FloatArray] | None = None
    forcing: Callable[..., FloatArray] | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "params", as_schedule(self.params))
        if not (isinstance(self.dt, (int, float)) and np.isfinite(self.dt) and self.dt > 0):
            raise MobmanInputError(f"plant dt must be a positive number of seconds, got {self.dt!r}")
        if not callable(self.disturbance):
            raise MobmanInputError(f"disturbance must be callable as disturbance(t), got {type(self.disturbance).__name__}")

    def initial_state(self, x0: FloatArray) -> FloatArray:
        return np.array(x0, dtype=float, copy=True)

    def measure(self, X: FloatArray) -> FloatArray:
        return X

    def _stage(self, t: float, cache: dict | None):
        """Time-only terms at ``t``: ``(p, tau_d1, tau_d2, Minv or None, bad or None, eig)``."""
        if cache is not None and t in cache:
            return cache[t]
        p = self.params(t)
        tau_d1, tau_d2 = self.disturbance(t)
        Minv = bad = eig = None
        if self.mass_matrix is not None:
            Mbar = self.mass_matrix(p, _param_batch(p))
            eig, bad = _mass_check(Mbar, self.checks)
            M_ok = np.where(bad[:, None, None], np.eye(4), Mbar)
            Minv = np.linalg.inv(M_ok)
        out = (p, tau_d1, tau_d2, Minv, bad, eig)
        if cache is not None:
            cache[t] = out
        return out

    def derivative(
        self, t: float, x: FloatArray, u: FloatArray, report: StepReport | None = None,
        cache: dict | None = None,
    ) -> FloatArray:
        """``x_dot (nbatch, 9)``; a sample whose mass matrix is singular or ill-conditioned
        (or whose generalised force is not finite) gets a zero derivative and is flagged in
        ``report``. ``cache``: a dict reused across the stages of one control period."""
        p, tau_d1, tau_d2, Minv, bad, eig = self._stage(t, cache)
        n = x.shape[0]
        q, nu, qr_dot = x[:, :5], x[:, 5:7], x[:, 7:9]
        if Minv is None:
            Mbar, f = self.dynamics(q, nu, qr_dot, u, tau_d1, tau_d2, p)
            eig, bad = _mass_check(Mbar, self.checks)
            Minv = None
        else:
            f = self.forcing(q, nu, qr_dot, u, tau_d1, tau_d2, p)
        if not bad.any() and np.isfinite(np.add.reduce(f, axis=None)):  # the common case
            any_failed = False
        else:
            singular = np.broadcast_to(bad, (n,))
            nonfinite = ~np.all(np.isfinite(f), axis=1) & ~singular
            failed = singular | nonfinite
            any_failed = bool(np.any(failed))
        if any_failed:
            f = np.where(failed[:, None], 0.0, f)
            if report is not None:
                e = np.broadcast_to(eig, (n, 4))
                report.flag(singular, Failure.SINGULAR_MASS_MATRIX, t,
                            info=np.stack([e[:, 0], e[:, -1]], axis=1))
                report.flag(nonfinite, Failure.NON_FINITE, t,
                            info=np.concatenate([np.ones((n, 1)), u], axis=1))
        if Minv is None:
            if any_failed and np.any(singular):
                Mbar = np.where(singular[:, None, None], np.eye(4), Mbar)
            acc = np.linalg.solve(Mbar, f[..., None])[..., 0]
        else:  # element-wise (no BLAS): a sample's numbers do not depend on the batch
            acc = Minv[:, :, 0] * f[:, 0:1] + Minv[:, :, 1] * f[:, 1:2] + Minv[:, :, 2] * f[:, 2:3] \
                + Minv[:, :, 3] * f[:, 3:4]
        xdot = np.empty_like(x)
        phi = q[:, 2]
        d = p.d
        c, s = np.cos(phi), np.sin(phi)
        xdot[:, 0] = c * nu[:, 0] - d * s * nu[:, 1]  # Eq. (12)
        xdot[:, 1] = s * nu[:, 0] + d * c * nu[:, 1]
        xdot[:, 2] = nu[:, 1]
        xdot[:, 3:5] = qr_dot
        xdot[:, 5:9] = acc
        if any_failed:
            xdot[failed] = 0.0
        return xdot

    def advance(
        self, t0: float, X: FloatArray, u: FloatArray, period: float, active: npt.NDArray[np.bool_]
    ) -> tuple[FloatArray, StepReport]:
        n = check_substeps(period, self.dt)
        h = period / n
        report = StepReport.ok(X.shape[0])
        x = X.copy()
        cache: dict = {}
        for i in range(n):
            t = t0 + i * h
            x_new = rk4_step(lambda tt, xx: self.derivative(tt, xx, u, report, cache), t, x, h)
            check_state(x_new, t + h, report, self.checks)
            ok = active & (report.code == Failure.OK)
            if ok.all():
                x = x_new
            else:
                x[ok] = x_new[ok]
                if not np.any(ok):
                    break
        return x, report


def _param_batch(p: RobotParams) -> int:
    """1 when every parameter is shared by the batch, else the batch size."""
    for f in PARAMETER_FIELDS:
        v = getattr(p, f)
        if np.ndim(v):
            return int(np.shape(v)[0])
    return 1


def _mass_check(Mbar: FloatArray, checks: ODEChecks) -> tuple[FloatArray, npt.NDArray[np.bool_]]:
    """Eigenvalues ``(n, 4)`` and the samples whose matrix is not positive definite or whose
    condition number exceeds ``checks.max_condition``."""
    with np.errstate(invalid="ignore", over="ignore"):
        finite = np.all(np.isfinite(Mbar.reshape(Mbar.shape[0], -1)), axis=1)
        eig = np.linalg.eigvalsh(np.where(finite[:, None, None], Mbar, np.eye(4)))
        eig[~finite] = np.nan
        lo, hi = eig[:, 0], eig[:, -1]
        bad = ~(np.isfinite(lo) & (lo > 0) & (hi <= checks.max_condition * lo))
    return eig, bad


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
    with np.errstate(invalid="ignore"):
        scaled = np.abs(x) / _LIMIT_SCALE(checks)
        worst = np.max(scaled, axis=1)
    if np.all(worst <= 1.0):  # the common case: one reduction, nothing to report
        return
    finite = np.all(np.isfinite(x), axis=1)
    if not np.all(finite):
        report.flag(~finite, Failure.NON_FINITE, t, info=np.zeros((x.shape[0], 1)))
    div = finite & (worst > 1.0)
    if np.any(div):
        which = np.argmax(np.where(np.isfinite(scaled), scaled, -1.0), axis=1)
        value = x[np.arange(x.shape[0]), which]
        report.flag(div, Failure.DIVERGED, t, info=np.stack([which.astype(float), value], axis=1))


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
    "failure_message",
    "rk4_step",
]
