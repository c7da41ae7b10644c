"""Reference trajectories with analytic derivatives.

Platform (Section 6, spec section 4): a unicycle reference for point C::

    x_r_dot = v_r cos phi_r,   y_r_dot = v_r sin phi_r,   phi_r_dot = omega_r

driven by ``v_r(t)`` and ``omega_r(t)``, each ``mean + amplitude sin(rate t + phase)``.
``phi_r``, ``v_r``, ``omega_r`` and their derivatives are closed forms; ``x_r, y_r`` are
closed forms when both inputs are constant (a line or a circle) and otherwise come from
a DOP853 integration of the two quadratures (rtol 1e-12), done once and cached.

Arm (Section 6): ``q_rd = offset + amplitude sin(rate t + phase)`` per joint; the paper
uses ``q_rd = [sin t, cos t]``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt
from scipy.integrate import solve_ivp

from mobman.errors import MobmanInputError

FloatArray = npt.NDArray[np.float64]

#: First zero of the Bessel function J0: with phi_r = -a cos(Omega t), the mean
#: velocity over a period is v_r J0(a) along x and 0 along y, so a = J0_ZERO closes the
#: path into a figure-eight.
J0_ZERO = 2.404825557695773


@dataclass(frozen=True)
class Signal:
    """``mean + amplitude * sin(rate t + phase)`` with its analytic derivative and integral."""

    mean: float = 0.0
    amplitude: float = 0.0
    rate: float = 0.0  # rad/s
    phase: float = 0.0  # rad

    def __post_init__(self) -> None:
        for name in ("mean", "amplitude", "rate", "phase"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v)):
                raise MobmanInputError(f"signal.{name} must be a finite number, got {v!r}")
        if self.amplitude != 0.0 and self.rate == 0.0:
            raise MobmanInputError("signal.rate must be non-zero when signal.amplitude is non-zero")

    @property
    def is_constant(self) -> bool:
        return self.amplitude == 0.0

    def value(self, t: float) -> float:
        return self.mean + self.amplitude * math.sin(self.rate * t + self.phase)

    def derivative(self, t: float) -> float:
        return self.amplitude * self.rate * math.cos(self.rate * t + self.phase)

    def integral(self, t: float) -> float:
        """``int_0^t value``."""
        if self.amplitude == 0.0:
            return self.mean * t
        a, w, p = self.amplitude, self.rate, self.phase
        return self.mean * t - a / w * (math.cos(w * t + p) - math.cos(p))


@dataclass(frozen=True)
class PlatformReferenceSample:
    """Reference for point C at one time: ``q_vd (3,)`` [m, m, rad], ``nu_r (2,)``
    [m/s, rad/s], ``nu_r_dot (2,)`` [m/s^2, rad/s^2]."""

    q_vd: FloatArray
    nu_r: FloatArray
    nu_r_dot: FloatArray


@dataclass(frozen=True)
class UnicycleReference:
    """Unicycle reference driven by ``v_r(t)`` (m/s) and ``omega_r(t)`` (rad/s) from
    ``q_vd(0) = [x0, y0, phi0]`` (m, m, rad). Paper: ``v_r = 0.5``, ``omega_r = 0``,
    ``q_vd(0) = [2, 2, pi/4]``."""

    x0: float = 2.0
    y0: float = 2.0
    phi0: float = math.pi / 4
    v: Signal = field(default_factory=lambda: Signal(0.5))
    omega: Signal = field(default_factory=lambda: Signal(0.0))
    _cache: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    def phi(self, t: float) -> float:
        return self.phi0 + self.omega.integral(t)

    def _position(self, t: float) -> tuple[float, float]:
        if self.v.is_constant and self.omega.is_constant:
            v, w, p0 = self.v.mean, self.omega.mean, self.phi0
            if abs(w * t) < 1e-9:  # straight line (and the limit of the arc)
                return self.x0 + v * t * math.cos(p0), self.y0 + v * t * math.sin(p0)
            p = p0 + w * t
            return (
                self.x0 + v / w * (math.sin(p) - math.sin(p0)),
                self.y0 - v / w * (math.cos(p) - math.cos(p0)),
            )
        if t < 0:
            raise MobmanInputError(f"reference time must be >= 0 s, got {t}")
        sol = self._cache.get("sol")
        if sol is None or t > sol.t_max:
            t_max = max(2.0 * t, 60.0)

            def rhs(tt: float, y: FloatArray) -> list[float]:
                vv, ph = self.v.value(tt), self.phi(tt)
                return [vv * math.cos(ph), vv * math.sin(ph)]

            res = solve_ivp(rhs, (0.0, t_max), [self.x0, self.y0], method="DOP853",
                            rtol=1e-12, atol=1e-12, dense_output=True)
            sol = res.sol
            sol.t_max = t_max
            self._cache["sol"] = sol
        x, y = sol(t)
        return float(x), float(y)

    def __call__(self, t: float) -> PlatformReferenceSample:
        x, y = self._position(t)
        return PlatformReferenceSample(
            q_vd=np.array([x, y, self.phi(t)]),
            nu_r=np.array([self.v.value(t), self.omega.value(t)]),
            nu_r_dot=np.array([self.v.derivative(t), self.omega.derivative(t)]),
        )


def straight_line(v_r: float = 0.5, x0: float = 2.0, y0: float = 2.0, phi0: float = math.pi / 4) -> UnicycleReference:
    """The paper's reference: constant ``v_r``, ``omega_r = 0``."""
    return UnicycleReference(x0, y0, phi0, Signal(v_r), Signal(0.0))


def circle(v_r: float, radius: float, x0: float = 0.0, y0: float = 0.0, phi0: float = 0.0) -> UnicycleReference:
    """Constant speed ``v_r`` (m/s) on a circle of ``radius`` (m, > 0 turns left)."""
    if radius == 0:
        raise MobmanInputError("radius must be non-zero (m)")
    return UnicycleReference(x0, y0, phi0, Signal(v_r), Signal(v_r / radius))


def figure_eight(v_r: float, period: float, x0: float = 0.0, y0: float = 0.0, phi0: float = 0.0) -> UnicycleReference:
    """Constant speed with ``omega_r = a Omega sin(Omega t)``, ``a = J0_ZERO``: the heading
    ``phi_r = phi0 + a (1 - cos Omega t)`` swings so that the path closes into a
    figure-eight every ``period`` (s)."""
    if period <= 0:
        raise MobmanInputError(f"period must be > 0 s, got {period}")
    rate = 2 * math.pi / period
    return UnicycleReference(x0, y0, phi0, Signal(v_r), Signal(0.0, J0_ZERO * rate, rate))


@dataclass(frozen=True)
class ArmReferenceSample:
    """``q_rd, q_rd_dot, q_rd_ddot`` each ``(2,)`` (rad, rad/s, rad/s^2)."""

    q_rd: FloatArray
    q_rd_dot: FloatArray
    q_rd_ddot: FloatArray


@dataclass(frozen=True)
class SinusoidArmReference:
    """``q_rd = offset + amplitude sin(rate t + phase)`` per joint (all ``(2,)``).
    Default: the paper's ``q_rd = [sin t, cos t]``."""

    amplitude: tuple[float, float] = (1.0, 1.0)  # rad
    rate: tuple[float, float] = (1.0, 1.0)  # rad/s
    phase: tuple[float, float] = (0.0, math.pi / 2)  # rad
    offset: tuple[float, float] = (0.0, 0.0)  # rad

    def __post_init__(self) -> None:
        for name in ("amplitude", "rate", "phase", "offset"):
            v = np.asarray(getattr(self, name), dtype=float)
            if v.shape != (2,) or not np.all(np.isfinite(v)):
                raise MobmanInputError(f"arm_reference.{name} must be 2 finite numbers, got {getattr(self, name)!r}")

    def __call__(self, t: float) -> ArmReferenceSample:
        a, w = np.asarray(self.amplitude), np.asarray(self.rate)
        arg = w * t + np.asarray(self.phase)
        s, c = np.sin(arg), np.cos(arg)
        return ArmReferenceSample(np.asarray(self.offset) + a * s, a * w * c, -a * w * w * s)


@dataclass(frozen=True)
class Reference:
    """Platform and arm references together; ``reference(t)`` returns both samples."""

    platform: UnicycleReference = field(default_factory=straight_line)
    arm: SinusoidArmReference = field(default_factory=SinusoidArmReference)

    def __call__(self, t: float) -> tuple[PlatformReferenceSample, ArmReferenceSample]:
        return self.platform(t), self.arm(t)
