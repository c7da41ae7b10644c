"""The MuJoCo plant's state: conversions, constraint violations and the reduced model.

Pure functions of the internal state of :class:`mobman.plants.mujoco_plant.MujocoPlant`
(layout below) and the cross-check of MuJoCo's dynamics against the reduced models
(:func:`reduced_mass_and_bias`).

Why slip is not zero: MuJoCo's contact constraints act on accelerations ``J qacc``
and drop the ``J_dot qvel`` term (for a rolling wheel on a turning robot the
centripetal acceleration ``v omega`` of the contact point); the velocity feedback of the
soft constraint (``b = 2 / (dmax timeconst)``) then holds a steady slip velocity of about
``|J_dot qvel| / b``, i.e. proportional to ``contact_timeconst``. With the defaults it is
about 1e-3 m/s per m/s^2 of lateral acceleration (see :func:`slip_and_tilt`).

Internal state ``X (nbatch, NX)`` (one MuJoCo state per sample)::

    X[:, 0:11]   qpos: G position (3, m), chassis quaternion (4), wheel angles
                 psi_right, psi_left (rad), theta1, theta2 (rad)
    X[:, 11:21]  qvel: G velocity in the world frame (3, m/s), chassis angular velocity
                 in the chassis frame (3, rad/s), psi_dot_right, psi_dot_left,
                 theta1_dot, theta2_dot (rad/s)
    X[:, 21:31]  qacc_warmstart (the constraint solver's warm start, so that advancing
                 from X is a pure function of X)
    X[:, 31]     phi, the unwrapped heading (rad) at the last measurement (the
                 quaternion only gives phi modulo 2 pi)

Canonical state (:func:`canonical_from_mujoco`): ``(x, y)`` is C = G + d x_P,
``phi`` the heading of x_P, ``v = v_G . x_P``, ``omega`` the world-vertical component of
the chassis angular velocity, the joints as they are.

Inputs and disturbances (Eq. 4 conventions): ``u = [tau_right, tau_left, tau_1,
tau_2]`` drive four ``motor`` actuators (gear 1, no control limits); ``tau_d1`` acts as
the generalised force ``-tau_d1`` on ``(x, y, phi)`` of C, i.e. the world force
``(-tau_d1[0], -tau_d1[1], 0)`` at C plus the yaw torque ``-tau_d1[2]`` (applied with
``xfrc_applied`` at the chassis centre of mass G, with the moment ``(C - G) x F``);
``tau_d2`` as ``-tau_d2`` on the joint dofs (``qfrc_applied``). Both, and a time-varying
parameter schedule (body masses and inertias), are evaluated at the midpoint of each
physics step and held over it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any, NamedTuple

import numpy as np
import numpy.typing as npt

from mobman.errors import MobmanInputError
from mobman.params import PARAMETER_FIELDS, RobotParams
from mobman.plants.mujoco_model import (
    _PHI,
    _QPOS,
    _QVEL,
    NV_MJ,
    NX_MJ,
    _full_mass_matrix,
    _import_mujoco,
    build_model,
)

FloatArray = npt.NDArray[np.float64]


def _col(value: object) -> FloatArray:
    """A parameter as an array that broadcasts against the batch axis of ``(..., n)``."""
    return np.asarray(value, dtype=float)


def _rotation(quat: FloatArray) -> FloatArray:
    """Rotation matrices ``(..., 3, 3)``, body to world, of quaternions ``(..., 4)``.

    Quaternions ``[w, x, y, z]`` (MuJoCo's order), normalised here.
    """
    w, x, y, z = np.moveaxis(quat / np.linalg.norm(quat, axis=-1, keepdims=True), -1, 0)
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
            np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
            np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
        ],
        -2,
    )


def _wrap(angle: FloatArray) -> FloatArray:
    return (angle + np.pi) % (2 * np.pi) - np.pi


def mujoco_from_canonical(x: FloatArray, p: RobotParams) -> FloatArray:
    """Return the MuJoCo internal state from the canonical state.

    The chassis is flat with G at axle height ``r`` (wheel and caster spheres exactly
    touching the ground), velocities consistent with rolling: ``v_G = v x_P``, yaw
    rate ``omega``, ``psi_dot = (v +/- R omega) / r`` (right, left); wheel angles 0,
    warm start 0.

    Parameters
    ----------
    x : ndarray, shape ``(nbatch, 9)``
        Canonical state ``[x, y, phi, theta1, theta2, v, omega, theta1_dot, theta2_dot]``
        of C (m, m, rad, rad, rad, m/s, rad/s, rad/s, rad/s).
    p : RobotParams
        Parameters (``r``, ``R``, ``d`` used); fields floats or ``(nbatch,)``.

    Returns
    -------
    ndarray, shape ``(nbatch, NX_MJ)``
        Internal state (layout in the module docstring).

    Raises
    ------
    MobmanInputError
        ``x`` of another shape.
    """
    x = np.asarray(x, dtype=float)
    if x.ndim != 2 or x.shape[1] != 9:
        raise MobmanInputError(f"x0 must have shape (nbatch, 9), got {x.shape}")
    r, R, d = _col(p.r), _col(p.R), _col(p.d)
    X = np.zeros((x.shape[0], NX_MJ))
    phi, v, omega = x[:, 2], x[:, 5], x[:, 6]
    c, s = np.cos(phi), np.sin(phi)
    X[:, 0] = x[:, 0] - d * c  # G = C - d x_P
    X[:, 1] = x[:, 1] - d * s
    X[:, 2] = r
    X[:, 3] = np.cos(phi / 2)
    X[:, 6] = np.sin(phi / 2)
    X[:, 9:11] = x[:, 3:5]
    qv = X[:, _QVEL]
    qv[:, 0] = v * c
    qv[:, 1] = v * s
    qv[:, 5] = omega
    qv[:, 6] = (v + R * omega) / r  # rolling, geometry.py
    qv[:, 7] = (v - R * omega) / r
    qv[:, 8:10] = x[:, 7:9]
    X[:, _PHI] = phi
    return X


def canonical_from_mujoco(X: FloatArray, p: RobotParams) -> FloatArray:
    """Return the canonical state from MuJoCo internal states.

    ``(x, y) = C = G + d x_P``; ``phi`` the heading of x_P, unwrapped against
    ``X[..., 31]``; ``v = v_G . x_P``; ``omega`` the vertical component of the chassis
    angular velocity; joints from qpos/qvel.

    Parameters
    ----------
    X : ndarray, shape ``(..., nbatch, NX_MJ)``
        Internal states (a run's history works).
    p : RobotParams
        Parameters (``d`` used); fields floats or ``(nbatch,)``.

    Returns
    -------
    ndarray, shape ``(..., nbatch, 9)``
        Canonical states (m, m, rad, rad, rad, m/s, rad/s, rad/s, rad/s).
    """
    X = np.asarray(X, dtype=float)
    Rm = _rotation(X[..., 3:7])
    xP = Rm[..., :, 0]
    d = _col(p.d)
    out = np.empty(X.shape[:-1] + (9,))
    out[..., 0] = X[..., 0] + d * xP[..., 0]
    out[..., 1] = X[..., 1] + d * xP[..., 1]
    yaw = np.arctan2(xP[..., 1], xP[..., 0])
    out[..., 2] = X[..., _PHI] + _wrap(yaw - X[..., _PHI])
    out[..., 3:5] = X[..., 9:11]
    qv = X[..., _QVEL]
    out[..., 5] = np.einsum("...i,...i->...", qv[..., 0:3], xP)
    out[..., 6] = np.einsum("...i,...i->...", Rm[..., 2, :], qv[..., 3:6])  # world z of R w_body
    out[..., 7:9] = qv[..., 8:10]
    return out


class SlipAndTilt(NamedTuple):
    """Constraint violations of the MuJoCo state.

    Parameters
    ----------
    lateral_slip : ndarray, shape ``(..., nbatch)``
        Lateral velocity of G, ``v_G . y_P`` (m/s); equals ``A_v q_v_dot`` at C (Eq. 3).
    wheel_slip_right : ndarray, shape ``(..., nbatch)``
        Velocity along x_P of the right wheel's material point in contact with the
        ground (m/s): ``v_center . x_P - r psi_dot`` plus the chassis rotation terms.
    wheel_slip_left : ndarray, shape ``(..., nbatch)``
        The same for the left wheel (m/s).
    tilt : ndarray, shape ``(..., nbatch)``
        Angle between z_P and the vertical (rad), roll and pitch together.
    """

    lateral_slip: FloatArray
    wheel_slip_right: FloatArray
    wheel_slip_left: FloatArray
    tilt: FloatArray


def slip_and_tilt(X: FloatArray, p: RobotParams) -> SlipAndTilt:
    """Return the constraint violations (:class:`SlipAndTilt`) of MuJoCo internal states.

    Parameters
    ----------
    X : ndarray, shape ``(..., nbatch, NX_MJ)``
        Internal states (a run's history works).
    p : RobotParams
        Parameters (``r``, ``R`` used).

    Returns
    -------
    SlipAndTilt
        Each field ``(..., nbatch)``.
    """
    X = np.asarray(X, dtype=float)
    Rm = _rotation(X[..., 3:7])
    xP, yP, zP = Rm[..., :, 0], Rm[..., :, 1], Rm[..., :, 2]
    qv = X[..., _QVEL]
    vG = qv[..., 0:3]
    w = np.einsum("...ij,...j->...i", Rm, qv[..., 3:6])  # chassis angular velocity, world
    r, R = _col(p.r)[..., None], _col(p.R)[..., None]
    down = np.broadcast_to(np.array([0.0, 0.0, -1.0]), vG.shape) * r

    def contact_speed(side: float, psi_dot: FloatArray) -> FloatArray:
        # wheel centre G + side R y_P; contact point r straight below it
        v_centre = vG + np.cross(w, side * R * yP)
        w_wheel = w + psi_dot[..., None] * yP
        v_contact = v_centre + np.cross(w_wheel, down)
        return np.einsum("...i,...i->...", v_contact, xP)

    return SlipAndTilt(
        lateral_slip=np.einsum("...i,...i->...", vG, yP),
        wheel_slip_right=contact_speed(-1.0, qv[..., 6]),
        wheel_slip_left=contact_speed(1.0, qv[..., 7]),
        tilt=np.arccos(np.clip(zP[..., 2], -1.0, 1.0)),
    )


# ---- constrained mass matrix and bias (cross-check against the reduced models) --------


def rolling_basis(phi: FloatArray, p: RobotParams) -> FloatArray:
    """Return the rolling basis ``G(q)``: ``qvel = G w`` for a flat rolling robot.

    ``w = [v, omega, theta1_dot, theta2_dot]``; MuJoCo's free joint has its linear
    velocity in the world frame and its angular velocity in the body frame.

    Parameters
    ----------
    phi : ndarray, shape ``(nbatch,)``
        Heading (rad).
    p : RobotParams
        Parameters (``r``, ``R`` used).

    Returns
    -------
    ndarray, shape ``(nbatch, NV_MJ, 4)``
        ``G`` (dimensionless; 1/m and 1 in the wheel rows).
    """
    phi = np.asarray(phi, dtype=float)
    r, R = np.broadcast_to(_col(p.r), phi.shape), np.broadcast_to(_col(p.R), phi.shape)
    G = np.zeros(phi.shape + (NV_MJ, 4))
    G[..., 0, 0] = np.cos(phi)
    G[..., 1, 0] = np.sin(phi)
    G[..., 5, 1] = 1.0
    G[..., 6, 0] = 1.0 / r
    G[..., 6, 1] = R / r
    G[..., 7, 0] = 1.0 / r
    G[..., 7, 1] = -R / r
    G[..., 8, 2] = 1.0
    G[..., 9, 3] = 1.0
    return G


def rolling_basis_dot_w(phi: FloatArray, w: FloatArray) -> FloatArray:
    """Return ``G_dot w`` along the motion (derivative of :func:`rolling_basis` times ``w``).

    Only the world-frame velocity of G turns with the heading:
    ``d/dt (v x_P) - v_dot x_P = v omega (-sin phi, cos phi, 0)``.

    Parameters
    ----------
    phi : ndarray, shape ``(nbatch,)``
        Heading (rad).
    w : ndarray, shape ``(nbatch, 4)``
        ``[v, omega, theta1_dot, theta2_dot]`` (m/s, rad/s, rad/s, rad/s).

    Returns
    -------
    ndarray, shape ``(nbatch, NV_MJ)``
        ``G_dot w`` (m/s^2 in its two non-zero entries).
    """
    phi = np.asarray(phi, dtype=float)
    out = np.zeros(phi.shape + (NV_MJ,))
    vw = w[..., 0] * w[..., 1]
    out[..., 0] = -np.sin(phi) * vw
    out[..., 1] = np.cos(phi) * vw
    return out


def _sample_params(p: RobotParams, i: int, n: int) -> RobotParams:
    """The scalar parameters of sample ``i`` of a batch of ``n``."""
    values = {}
    for name in PARAMETER_FIELDS:
        v = np.asarray(getattr(p, name), dtype=float)
        if v.ndim == 0:
            values[name] = float(v)
        elif v.shape in ((n,), (1,)):
            values[name] = float(v[i if v.shape == (n,) else 0])
        else:
            raise MobmanInputError(
                f"params.{name} must be a scalar or of shape ({n},), got {v.shape}"
            )
    new = object.__new__(RobotParams)  # values already validated (or scheduled) upstream
    for name, value in values.items():
        object.__setattr__(new, name, value)
    return new


def reduced_mass_and_bias(
    params: RobotParams,
    q: FloatArray,
    nu: FloatArray,
    qr_dot: FloatArray,
    *,
    geometry_assumptions: Mapping[str, float] | None = None,
) -> tuple[FloatArray, FloatArray]:
    """Return MuJoCo's mass matrix and bias projected onto the rolling motions.

    For each state: set the flat rolling state (:func:`mujoco_from_canonical`),
    ``mj_forward``, take the full mass matrix ``M`` (``mj_fullM``) and ``qfrc_bias``
    (Coriolis, centripetal, gravity), and with ``qvel = G w``, ``qacc = G w_dot + G_dot w``::

        Mbar = G^T M G,     h = G^T (qfrc_bias + M G_dot w)

    so that ``Mbar w_dot + h = G^T qfrc_applied``, the same form as the reduced models
    (``h = -f`` with zero input). ``G^T`` removes the contact forces (they do no work on
    rolling motions) and with them gravity on the vertical, roll and pitch dofs.
    ``G_dot w`` (:func:`rolling_basis_dot_w`) is needed because MuJoCo's free-joint
    velocity is in the world frame and turns with the heading (a test checks it against
    finite differences).

    Parameters
    ----------
    params : RobotParams
        Parameters; fields floats or ``(nbatch,)`` (one model is built per distinct sample).
    q : ndarray, shape ``(nbatch, 5)`` or ``(5,)``
        ``[x, y, phi, theta1, theta2]`` (m, m, rad, rad, rad).
    nu : ndarray, shape ``(nbatch, 2)`` or ``(2,)``
        ``[v, omega]`` (m/s, rad/s).
    qr_dot : ndarray, shape ``(nbatch, 2)`` or ``(2,)``
        Joint rates (rad/s).
    geometry_assumptions : mapping of str to float, optional
        Overrides of the assumption fields of :class:`Geometry` (``mw`` kg,
        ``mast_height`` m, ``link_axial_inertia`` kg m^2, ``caster_reach`` m).

    Returns
    -------
    Mbar : ndarray, shape ``(nbatch, 4, 4)``
        Reduced mass matrix (``(4, 4)`` for 1-D inputs).
    h : ndarray, shape ``(nbatch, 4)``
        Velocity and gravity terms (N, N m, N m, N m) (``(4,)`` for 1-D inputs).

    Raises
    ------
    MissingExtraError
        MuJoCo is not installed.
    MobmanInputError
        Arrays of other shapes, or parameters :func:`build_mjcf` rejects.
    """
    mujoco = _import_mujoco()
    single = np.ndim(q) == 1
    q, nu, qr_dot = (np.atleast_2d(np.asarray(a, dtype=float)) for a in (q, nu, qr_dot))
    n = q.shape[0]
    if q.shape[1] != 5 or nu.shape != (n, 2) or qr_dot.shape != (n, 2):
        raise MobmanInputError(
            f"q, nu, qr_dot must have shapes (n, 5), (n, 2), (n, 2), got {q.shape}, {nu.shape}, "
            f"{qr_dot.shape}"
        )
    X = mujoco_from_canonical(np.concatenate([q, nu, qr_dot], axis=1), params)
    w = np.concatenate([nu, qr_dot], axis=1)
    G = rolling_basis(q[:, 2], params)
    Gdw = rolling_basis_dot_w(q[:, 2], w)
    Mbar, h = np.empty((n, 4, 4)), np.empty((n, 4))
    M = np.zeros((NV_MJ, NV_MJ))
    model, data, key = None, None, None
    for i in range(n):
        pi = _sample_params(params, i, n)
        if model is None or pi != key:
            model = build_model(pi, geometry_assumptions=geometry_assumptions)
            data = mujoco.MjData(model)
            key = pi
        data.qpos[:] = X[i, _QPOS]
        data.qvel[:] = X[i, _QVEL]
        mujoco.mj_forward(model, data)
        _full_mass_matrix(mujoco, model, data, M)
        Mbar[i] = G[i].T @ M @ G[i]
        h[i] = G[i].T @ (data.qfrc_bias + M @ Gdw[i])
    return (Mbar[0], h[0]) if single else (Mbar, h)




def disturbance_wrench(quat: FloatArray, d: float, tau_d1: FloatArray) -> tuple[float, ...]:
    """Return the chassis ``xfrc_applied`` row equivalent to the generalised force ``-tau_d1`` on C.

    The force ``F = (-tau_d1[0], -tau_d1[1], 0)`` at ``C = G + d x_P`` plus the yaw
    torque ``-tau_d1[2]``, i.e. ``F`` at G with the torque ``(C - G) x F - tau_d1[2] z``
    (Eq. 4: ``tau_d1`` on the left-hand side).

    Parameters
    ----------
    quat : ndarray, shape ``(4,)``
        Chassis quaternion from qpos.
    d : float
        G to C (m).
    tau_d1 : ndarray, shape ``(3,)``
        Disturbance on ``(x, y, phi)`` of C (N, N, N m).

    Returns
    -------
    tuple of 6 float
        World force (N) and torque (N m) at the chassis centre of mass G.
    """
    xm = _quat_to_mat(quat)
    lx, ly, lz = d * xm[0], d * xm[3], d * xm[6]  # C - G = d x_P
    fx, fy = -float(tau_d1[0]), -float(tau_d1[1])
    return (fx, fy, 0.0, -lz * fy, lz * fx, lx * fy - ly * fx - float(tau_d1[2]))


def _one(n: int, i: int) -> npt.NDArray[np.bool_]:
    mask = np.zeros(n, dtype=bool)
    mask[i] = True
    return mask


def _rows(p: RobotParams, mask: npt.NDArray[np.bool_], n: int) -> RobotParams:
    """``p`` with its ``(n,)`` fields restricted to ``mask``."""
    new = object.__new__(RobotParams)
    for name in PARAMETER_FIELDS:
        v = np.asarray(getattr(p, name))
        object.__setattr__(new, name, v[mask] if v.shape == (n,) else getattr(p, name))
    return new


def _quat_to_mat(quat: FloatArray) -> tuple[float, ...]:
    """Row-major rotation matrix (9 floats) of a quaternion [w, x, y, z] (normalised here)."""
    w, x, y, z = (float(c) for c in quat)
    s = 1.0 / (w * w + x * x + y * y + z * z)
    return (
        1 - 2 * s * (y * y + z * z),
        2 * s * (x * y - w * z),
        2 * s * (x * z + w * y),
        2 * s * (x * y + w * z),
        1 - 2 * s * (x * x + z * z),
        2 * s * (y * z - w * x),
        2 * s * (x * z - w * y),
        2 * s * (y * z + w * x),
        1 - 2 * s * (x * x + y * y),
    )


def _slip_and_tilt_data(data: Any, r: float, R: float) -> tuple[float, float, float, float]:
    """:func:`slip_and_tilt` of one ``MjData``'s qpos/qvel (same formulas, scalar code).

    Uses the quaternion in qpos, not ``data.xmat``: after ``mj_step`` the latter still
    holds the pose at the start of the step."""
    xm = _quat_to_mat(data.qpos[3:7])
    xP = (xm[0], xm[3], xm[6])
    yP = (xm[1], xm[4], xm[7])
    qv = data.qvel
    wb = (qv[3], qv[4], qv[5])
    w = (  # world angular velocity of the chassis
        xm[0] * wb[0] + xm[1] * wb[1] + xm[2] * wb[2],
        xm[3] * wb[0] + xm[4] * wb[1] + xm[5] * wb[2],
        xm[6] * wb[0] + xm[7] * wb[1] + xm[8] * wb[2],
    )
    vG = (qv[0], qv[1], qv[2])
    lat = vG[0] * yP[0] + vG[1] * yP[1] + vG[2] * yP[2]

    def contact_speed(side: float, psi_dot: float) -> float:
        # v_contact . x_P with v_contact = vG + w x (side R yP) + (w + psi_dot yP) x (-r z)
        a = side * R
        c1 = (w[1] * yP[2] - w[2] * yP[1], w[2] * yP[0] - w[0] * yP[2], w[0] * yP[1] - w[1] * yP[0])
        ww = (w[0] + psi_dot * yP[0], w[1] + psi_dot * yP[1], w[2] + psi_dot * yP[2])
        c2 = (-r * ww[1], r * ww[0], 0.0)  # ww x (0, 0, -r)
        return sum((vG[j] + a * c1[j] + c2[j]) * xP[j] for j in range(3))

    tilt = math.acos(min(1.0, max(-1.0, xm[8])))
    return lat, contact_speed(-1.0, qv[6]), contact_speed(1.0, qv[7]), tilt
