"""Kinematic controller of the platform (Eqs. 13-15) and the arm error signals (Eqs. 20-21).

Errors of point C in the platform frame, Eq. (13)::

    e1 =  cos phi (x_r - x) + sin phi (y_r - y)
    e2 = -sin phi (x_r - x) + cos phi (y_r - y)
    e3 =  phi_r - phi

Velocity law, Eq. (14)::

    nu_d = [v_r cos e3 + k1 e1,  omega_r + k2 v_r e2 + k3 v_r sin e3]

Its time derivative ``nu_d_dot`` (needed by Eqs. 43-44) by the chain rule, with the
error dynamics of C at distance d ahead of the axle (``nu = [v, omega]`` measured)::

    e1_dot = omega e2 - v + v_r cos e3
    e2_dot = -omega e1 + v_r sin e3 - d omega
    e3_dot = omega_r - omega
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from mobman.controllers.gains import matvec
from mobman.references import ArmReferenceSample, PlatformReferenceSample

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class KinematicOutput:
    """What the kinematic controller computes at one instant (Eqs. 13-14).

    Parameters
    ----------
    e : ndarray, shape ``(nbatch, 3)``
        Platform errors ``[e1, e2, e3]`` of Eq. (13) (m, m, rad).
    e_dot : ndarray, shape ``(nbatch, 3)``
        Their time derivatives (m/s, m/s, rad/s).
    nu_d : ndarray, shape ``(nbatch, 2)``
        Desired velocity ``[v_d, omega_d]`` of Eq. (14) (m/s, rad/s).
    nu_d_dot : ndarray, shape ``(nbatch, 2)``
        Its analytic time derivative (m/s^2, rad/s^2), used by Eqs. (43)-(44).
    """

    e: FloatArray
    e_dot: FloatArray
    nu_d: FloatArray
    nu_d_dot: FloatArray


def platform_errors(q_v: FloatArray, q_vd: FloatArray) -> FloatArray:
    """Return the platform tracking errors in the platform frame, Eq. (13).

    ``e1 = c (x_r - x) + s (y_r - y)``, ``e2 = -s (x_r - x) + c (y_r - y)``,
    ``e3 = phi_r - phi`` (not wrapped), with ``s, c = sin phi, cos phi``.

    Parameters
    ----------
    q_v : ndarray, shape ``(nbatch, 3)``
        Platform pose ``[x, y, phi]`` (m, m, rad).
    q_vd : ndarray, shape ``(3,)``, ``(1, 3)`` or ``(nbatch, 3)``
        Reference pose ``[x_r, y_r, phi_r]`` (m, m, rad).

    Returns
    -------
    ndarray, shape ``(nbatch, 3)``
        ``[e1, e2, e3]`` (m, m, rad).
    """
    phi = q_v[:, 2]
    s, c = np.sin(phi), np.cos(phi)
    dx = q_vd[..., 0] - q_v[:, 0]
    dy = q_vd[..., 1] - q_v[:, 1]
    return np.stack([c * dx + s * dy, -s * dx + c * dy, q_vd[..., 2] - phi], axis=-1)


def axle_points(q_v: FloatArray, d: float | FloatArray) -> FloatArray:
    """Return the pose of the axle midpoint ``A = C - d [cos phi, sin phi]`` from the pose of C.

    Parameters
    ----------
    q_v : ndarray, shape ``(..., 3)``
        Pose ``[x, y, phi]`` of C (m, m, rad).
    d : float or ndarray
        Distance from A to C (m), broadcasting against ``q_v[..., 0]``.

    Returns
    -------
    ndarray, shape ``(..., 3)``
        Pose of A (m, m, rad); the heading is unchanged.
    """
    phi = q_v[..., 2]
    return np.stack([q_v[..., 0] - d * np.cos(phi), q_v[..., 1] - d * np.sin(phi), phi], axis=-1)


def kinematic_control(
    q_v: FloatArray, nu: FloatArray, ref: PlatformReferenceSample, k1, k2, k3,
    d: float | FloatArray,
    tracking: str = "printed",
) -> KinematicOutput:
    """Return the kinematic control law of Eq. (14) and its analytic time derivative.

    ``nu_d = [v_r cos e3 + k1 e1, omega_r + k2 v_r e2 + k3 v_r sin e3]`` on the errors of
    Eq. (13); ``nu_d_dot`` by the chain rule with the error dynamics
    ``e1_dot = omega e2 - v + v_r cos e3``, ``e2_dot = -omega e1 + v_r sin e3 - d omega``,
    ``e3_dot = omega_r - omega`` (spec section 4).

    ``tracking="printed"``: errors of C (Eq. 13) with the error dynamics of C, ``d`` ahead
    of the axle (``e2_dot`` has the ``- d omega`` term). ``tracking="axle"``: the same law on
    the axle points ``A = C - d [cos phi, sin phi]`` of the robot and of the reference (a
    virtual robot with the same ``d``), whose error dynamics are the unicycle's
    (no ``- d omega`` term): the equilibrium ``e = 0`` then exists on curved paths too.

    Parameters
    ----------
    q_v : ndarray, shape ``(nbatch, 3)``
        Measured platform pose ``[x, y, phi]`` of C (m, m, rad).
    nu : ndarray, shape ``(nbatch, 2)``
        Measured velocity ``[v, omega]`` (m/s, rad/s).
    ref : PlatformReferenceSample
        Reference of C; arrays ``(k,)``, ``(1, k)`` or ``(nbatch, k)``.
    k1 : float or ndarray, shape ``(nbatch,)``
        Gain on ``e1`` (1/s).
    k2 : float or ndarray, shape ``(nbatch,)``
        Gain on ``v_r e2`` (rad/m^2).
    k3 : float or ndarray, shape ``(nbatch,)``
        Gain on ``v_r sin e3`` (1/m).
    d : float or ndarray, shape ``(nbatch,)``
        Nominal distance from the axle midpoint to C (m).
    tracking : {"printed", "axle"}, optional
        Which point's errors the law closes on (above); any value other than
        ``"axle"`` is the printed law (:class:`ControllerGains` checks the value).

    Returns
    -------
    KinematicOutput
        ``e``, ``e_dot`` ``(nbatch, 3)``, ``nu_d``, ``nu_d_dot`` ``(nbatch, 2)``.
    """
    q_vd = ref.q_vd
    if tracking == "axle":
        q_v, q_vd = axle_points(q_v, d), axle_points(q_vd, d)
        d = 0.0
    e = platform_errors(q_v, q_vd)
    e1, e2, e3 = e[:, 0], e[:, 1], e[:, 2]
    v, w = nu[:, 0], nu[:, 1]
    v_r, w_r = ref.nu_r[..., 0], ref.nu_r[..., 1]
    v_r_dot, w_r_dot = ref.nu_r_dot[..., 0], ref.nu_r_dot[..., 1]
    se3, ce3 = np.sin(e3), np.cos(e3)
    # Eq. (14)
    nu_d = np.stack([v_r * ce3 + k1 * e1, w_r + k2 * v_r * e2 + k3 * v_r * se3], axis=-1)
    e1_dot = w * e2 - v + v_r * ce3
    e2_dot = -w * e1 + v_r * se3 - d * w
    e3_dot = w_r - w
    nu_d_dot = np.stack(
        [
            v_r_dot * ce3 - v_r * se3 * e3_dot + k1 * e1_dot,
            (w_r_dot + k2 * (v_r_dot * e2 + v_r * e2_dot)
             + k3 * (v_r_dot * se3 + v_r * ce3 * e3_dot)),
        ],
        axis=-1,
    )
    return KinematicOutput(e, np.stack([e1_dot, e2_dot, e3_dot], axis=-1), nu_d, nu_d_dot)


@dataclass(frozen=True)
class ArmErrors:
    """The arm error signals at one instant (Eqs. 20-21, [reading]).

    Parameters
    ----------
    e : ndarray, shape ``(nbatch, 2)``
        ``q_rd - q_r`` (rad).
    e_dot : ndarray, shape ``(nbatch, 2)``
        ``q_rd_dot - q_r_dot`` (rad/s).
    r : ndarray, shape ``(nbatch, 2)``
        Filtered error ``e_dot + k e`` (rad/s), Eq. (21).
    a_r : ndarray, shape ``(nbatch, 2)``
        Reference acceleration ``q_rd_ddot + k e_dot`` (rad/s^2) of Eqs. (43)-(44).
    """

    e: FloatArray
    e_dot: FloatArray
    r: FloatArray
    a_r: FloatArray


def arm_errors(q_r: FloatArray, qr_dot: FloatArray, ref: ArmReferenceSample,
               k: FloatArray) -> ArmErrors:
    """Return the arm tracking errors of Eqs. (20)-(21).

    [reading] The text prints ``e = q_r - q_rd`` and ``r = e + k e_dot``; Eq. (22) and
    everything after it hold only with ``e = q_rd - q_r`` and ``r = e_dot + k e``
    (spec section 5), which is what this computes.

    Parameters
    ----------
    q_r : ndarray, shape ``(nbatch, 2)``
        Joint angles (rad).
    qr_dot : ndarray, shape ``(nbatch, 2)``
        Joint rates (rad/s).
    ref : ArmReferenceSample
        Arm reference; arrays ``(2,)``, ``(1, 2)`` or ``(nbatch, 2)``.
    k : ndarray, shape ``(2, 2)`` or ``(nbatch, 2, 2)``
        Gain matrix ``k`` (1/s), the paper's ``diag(5, 5)``.

    Returns
    -------
    ArmErrors
        ``e``, ``e_dot``, ``r``, ``a_r``, each ``(nbatch, 2)``.
    """
    e = ref.q_rd - q_r
    e_dot = ref.q_rd_dot - qr_dot
    r = e_dot + matvec(k, e)
    a_r = ref.q_rd_ddot + matvec(k, e_dot)
    return ArmErrors(e, e_dot, r, a_r)
