"""Joint PD with nominal gravity and a platform brake: a controller with a compiled form.

One module: the NumPy law (the reference), the same law on scalars (numba compiles it for
backend="numba"; this file does not import numba), how its parameters are packed, and one
registration that names the compiled form.
"""

import math
from dataclasses import dataclass

import numpy as np

from mobman.controllers.base import Controller, ControlOutput
from mobman.kernel import CompiledController
from mobman.registry import ControllerSpec, SignalSpec, register_controller


@dataclass(frozen=True)
class BrakeGains:
    kp: float = 40.0  # N m/rad
    kd: float = 8.0  # N m s/rad
    kv: float = 5.0  # platform brake (N s/m, N m s)


def pd_brake_law(t, x, ref, state, nominal, gains: BrakeGains) -> ControlOutput:
    e = ref[1].q_rd - x[:, 3:5]
    tau_r = gains.kp * e + gains.kd * (ref[1].q_rd_dot - x[:, 7:9])
    tau_r[:, 1] += nominal.m2 * nominal.g * nominal.l2 * np.sin(x[:, 4])
    f, m = -gains.kv * x[:, 5], -gains.kv * x[:, 6]
    wheels = 0.5 * nominal.r * np.stack([f + m / nominal.R, f - m / nominal.R], axis=1)
    return ControlOutput(np.concatenate([wheels, tau_r], axis=1), signals={"e_arm": e})


def control(t, x, rp, ra, c, par, cdot):  # scalars: x (9), ra (6) tuples, par one row
    kp, kd, kv, m2gl2, half_r, R = par[0], par[1], par[2], par[3], par[4], par[5]
    e0, e1 = ra[0] - x[3], ra[1] - x[4]
    tau2 = kp * e0 + kd * (ra[2] - x[7])
    tau3 = kp * e1 + kd * (ra[3] - x[8]) + m2gl2 * math.sin(x[4])
    f, m = -kv * x[5], -kv * x[6]
    return (half_r * (f + m / R), half_r * (f - m / R), tau2, tau3), (e0, e1)


def pack(controller, nbatch):  # one parameter row shared by the batch, no state
    g, p = controller.gains, controller.nominal
    par = [g.kp, g.kd, g.kv, p.m2 * p.g * p.l2, 0.5 * p.r, p.R]
    return np.array([par], dtype=float), np.zeros((nbatch, 0))


def pd_brake_controller(nominal, gains: BrakeGains) -> Controller:
    return Controller("pd_brake", pd_brake_law, nominal, gains, signals=SIGNALS)


SIGNALS = (SignalSpec("e_arm", ("e_link1", "e_link2"), ("rad", "rad")),)
COMPILED = CompiledController(module=__name__, pack=pack)
register_controller(ControllerSpec("pd_brake", pd_brake_controller, BrakeGains, SIGNALS,
                                   title="PD + gravity, platform brake", law=pd_brake_law,
                                   compiled=f"{__name__}:COMPILED"))
