"""PD control with nominal gravity and Coriolis compensation: a complete mobman controller.

Platform: Eq. (14) gives nu_d; tau_bar_v = M11bar nu_d_dot + C11bar nu - Kv (nu - nu_d).
Arm:      tau_r = Kp e + Kd e_dot + F2(theta2)   (e = q_rd - q_r), all with nominal parameters.
"""

from dataclasses import dataclass

import numpy as np

from mobman import model
from mobman.controllers import ControlOutput, Controller, kinematic_control
from mobman.registry import ControllerSpec, SignalSpec, register_controller


@dataclass(frozen=True)
class PDGains:
    k1: float = 10.0  # 1/s, Eq. (14)
    k2: float = 5.0  # 1/m^2
    k3: float = 4.0  # 1/m
    kv: tuple[float, float] = (50.0, 50.0)  # velocity feedback (N s/m, N m s)
    kp: tuple[float, float] = (400.0, 400.0)  # N m/rad
    kd: tuple[float, float] = (40.0, 40.0)  # N m s/rad


def pd_gravity_law(t, x, ref, state, nominal, gains: PDGains) -> ControlOutput:
    ref_p, ref_a = ref
    q, nu, qr_dot = x[:, :5], x[:, 5:7], x[:, 7:9]
    kin = kinematic_control(q[:, :3], nu, ref_p, gains.k1, gains.k2, gains.k3, nominal.d)
    z = nu - kin.nu_d  # Eq. (16)
    M11bar = model.M11bar(q[:, 2], nominal)
    C11bar = model.C11bar(q[:, 2], nu[:, 1], nominal)
    tau_bar_v = (np.einsum("nij,nj->ni", M11bar, kin.nu_d_dot) + np.einsum("nij,nj->ni", C11bar, nu)
                 - np.asarray(gains.kv) * z)
    e, e_dot = ref_a.q_rd - q[:, 3:5], ref_a.q_rd_dot - qr_dot
    tau_r = np.asarray(gains.kp) * e + np.asarray(gains.kd) * e_dot + model.F2(q[:, 4], nominal)
    tau = np.concatenate([model.wheel_torques(tau_bar_v, nominal), tau_r], axis=1)
    return ControlOutput(tau, signals={"nu_d": kin.nu_d, "e_arm": e})


def pd_gravity_controller(nominal, gains: PDGains) -> Controller:
    return Controller("pd_gravity", pd_gravity_law, nominal, gains, signals=SIGNALS)


SIGNALS = (SignalSpec("nu_d", ("v_d", "omega_d"), ("m/s", "rad/s")),
           SignalSpec("e_arm", ("e_link1", "e_link2"), ("rad", "rad")))
register_controller(ControllerSpec("pd_gravity", pd_gravity_controller, PDGains, SIGNALS,
                                   title="PD + nominal gravity and Coriolis"))
