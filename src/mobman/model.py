"""The paper's model of the nonholonomic mobile manipulator (Section 2 and Section 6).

Notation as in Peng, Yu & Wang (2014), cleaned in ``shared/spec/peng2014.md``::

    q   = [x, y, phi, theta1, theta2]      (m, m, rad, rad, rad), C = arm base
    nu  = [v, omega]                       (m/s, rad/s)
    q_v_dot = S(phi) nu                                            Eq. (12)
    A_v(q_v) q_v_dot = 0,  A_v = [-sin phi, cos phi, -d]            Eq. (3)

    M11 q_v_ddot + M12 q_r_ddot + C11 q_v_dot + tau_d1 = B tau_v - A_v^T lambda   Eq. (7)
    M21 q_v_ddot + M22 q_r_ddot + F2 + tau_d2 = tau_r                             Eq. (10)

Multiplying Eq. (7) by S^T removes lambda (Eq. 8) and, with
``q_v_ddot = S nu_dot + S_dot nu``, gives the coupled reduced plant::

    [[M11bar,  S^T M12], [nu_dot ]   [S^T B tau_v - S^T tau_d1 - C11bar nu        ]
     [M21 S,   M22    ]] [qr_ddot] = [tau_r - tau_d2 - M21 S_dot nu - C21 S nu - F2]

with ``M11bar = S^T M11 S`` and ``C11bar = S^T (M11 S_dot + C11 S)`` (Eq. 9).

[reading] Section 6 prints ``2 m12 d`` off the diagonal of M11 and ``m12 d`` in
``mat33``; mobman uses ``m12 d`` and ``m12 d^2`` (units, Christoffel consistency with
the printed C11, and Property 1 all require it; see the README "Reading of the paper").

All functions are pure and batch-first: ``phi`` has shape ``(nbatch,)``, ``q`` shape
``(nbatch, 5)``, and parameter fields are floats or ``(nbatch,)`` arrays.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from mobman.params import RobotParams

FloatArray = npt.NDArray[np.float64]

NQ = 5  # generalised coordinates [x, y, phi, theta1, theta2]
NX = 9  # plant state [q (5), nu (2), q_r_dot (2)]
NU = 4  # inputs [tau_right, tau_left, tau_1, tau_2] (N m)


def _b(p: RobotParams) -> FloatArray:
    """``b = 2 Iw / r^2`` (kg), the wheels' spin inertia seen as a translational mass."""
    return 2.0 * (p.Iw) / (p.r) ** 2


def S(phi: FloatArray, p: RobotParams) -> FloatArray:
    """Return the kinematic matrix ``S(phi)`` of Eq. (12), ``q_v_dot = S(phi) nu``.

    ``S = [[cos phi, -d sin phi], [sin phi, d cos phi], [0, 1]]``; ``A_v S = 0``.

    Parameters
    ----------
    phi : ndarray, shape ``(nbatch,)``
        Heading (rad).
    p : RobotParams
        Parameters (SI units); each field a float or a ``(nbatch,)`` array.

    Returns
    -------
    ndarray, shape ``(nbatch, 3, 2)``
        ``S`` (dimensionless first column, m in the first two rows of the second).
    """
    phi = np.asarray(phi, dtype=float)
    s, c = np.sin(phi), np.cos(phi)
    d = (p.d)
    out = np.zeros(phi.shape + (3, 2))
    out[:, 0, 0] = c
    out[:, 0, 1] = -d * s
    out[:, 1, 0] = s
    out[:, 1, 1] = d * c
    out[:, 2, 1] = 1.0
    return out


def S_dot(phi: FloatArray, omega: FloatArray, p: RobotParams) -> FloatArray:
    """Return the time derivative ``S_dot`` of :func:`S` along ``phi_dot = omega``.

    ``S_dot = omega [[-sin phi, -d cos phi], [cos phi, -d sin phi], [0, 0]]``; it enters
    ``q_v_ddot = S nu_dot + S_dot nu`` and ``C11bar`` (Eq. 9).

    Parameters
    ----------
    phi : ndarray, shape ``(nbatch,)``
        Heading (rad).
    omega : ndarray, shape ``(nbatch,)``
        Yaw rate ``phi_dot`` (rad/s).
    p : RobotParams
        Parameters (SI units); each field a float or a ``(nbatch,)`` array.

    Returns
    -------
    ndarray, shape ``(nbatch, 3, 2)``
        ``S_dot`` (1/s; m/s in the first two rows of the second column).
    """
    phi = np.asarray(phi, dtype=float)
    s, c = np.sin(phi), np.cos(phi)
    d = (p.d)
    out = np.zeros(phi.shape + (3, 2))
    out[:, 0, 0] = -s * omega
    out[:, 0, 1] = -d * c * omega
    out[:, 1, 0] = c * omega
    out[:, 1, 1] = -d * s * omega
    return out


def A_v(phi: FloatArray, p: RobotParams) -> FloatArray:
    """Return the nonholonomic constraint matrix of Eq. (3), ``A_v(q_v) q_v_dot = 0``.

    Section 6: ``A_v = [-sin phi, cos phi, -d]`` (no lateral slip of the axle midpoint G).

    Parameters
    ----------
    phi : ndarray, shape ``(nbatch,)``
        Heading (rad).
    p : RobotParams
        Parameters (SI units); each field a float or a ``(nbatch,)`` array.

    Returns
    -------
    ndarray, shape ``(nbatch, 1, 3)``
        ``A_v`` (dimensionless, m in the last column).
    """
    phi = np.asarray(phi, dtype=float)
    out = np.empty(phi.shape + (1, 3))
    out[:, 0, 0] = -np.sin(phi)
    out[:, 0, 1] = np.cos(phi)
    out[:, 0, 2] = -(p.d)
    return out


def M11(phi: FloatArray, p: RobotParams) -> FloatArray:
    """Return the platform inertia matrix ``M11`` of Eq. (7) (Section 6).

    ``M11 = [[m012 + b s^2, -b s c, -m12 d s], [-b s c, m012 + b c^2, m12 d c],
    [-m12 d s, m12 d c, mat33]]`` with ``b = 2 Iw / r^2``, ``s, c = sin phi, cos phi``
    and ``mat33 = I0 + I1 + I2 + m12 d^2 + 2 Iw R^2 / r^2``. [reading] The text prints
    ``2 m12 d`` off the diagonal and ``m12 d`` in ``mat33``; mobman uses ``m12 d`` and
    ``m12 d^2`` (spec section 2).

    Parameters
    ----------
    phi : ndarray, shape ``(nbatch,)``
        Heading (rad).
    p : RobotParams
        Parameters (SI units); each field a float or a ``(nbatch,)`` array.

    Returns
    -------
    ndarray, shape ``(nbatch, 3, 3)``
        ``M11`` (kg; kg m in the last row and column, kg m^2 at ``[2, 2]``), symmetric.
    """
    phi = np.asarray(phi, dtype=float)
    n = phi.shape[0]
    s, c = np.sin(phi), np.cos(phi)
    b = (_b(p))
    m012 = ((p.m0) + p.m1 + p.m2)
    m12d = (((p.m1) + p.m2) * p.d)
    mat33 = (
        (p.I0) + p.I1 + p.I2 + ((p.m1) + p.m2) * (p.d) ** 2
        + 2.0 * (p.Iw) * (p.R) ** 2 / (p.r) ** 2)
    out = np.empty((n, 3, 3))
    out[:, 0, 0] = m012 + b * s * s
    out[:, 0, 1] = out[:, 1, 0] = -b * s * c
    out[:, 0, 2] = out[:, 2, 0] = -m12d * s
    out[:, 1, 1] = m012 + b * c * c
    out[:, 1, 2] = out[:, 2, 1] = m12d * c
    out[:, 2, 2] = mat33
    return out


def C11(phi: FloatArray, omega: FloatArray, p: RobotParams) -> FloatArray:
    """Return the platform Coriolis matrix ``C11`` of Eq. (7) (Section 6), with ``phi_dot = omega``.

    ``C11 = omega [[b s c, -(b/2) cos 2phi, -m12 d c], [-(b/2) cos 2phi, -b s c,
    -m12 d s], [0, 0, 0]]``, ``b = 2 Iw / r^2``; Christoffel-consistent with :func:`M11`.

    Parameters
    ----------
    phi : ndarray, shape ``(nbatch,)``
        Heading (rad).
    omega : ndarray, shape ``(nbatch,)``
        Yaw rate ``phi_dot`` (rad/s).
    p : RobotParams
        Parameters (SI units); each field a float or a ``(nbatch,)`` array.

    Returns
    -------
    ndarray, shape ``(nbatch, 3, 3)``
        ``C11`` (kg/s; kg m/s in the last column).
    """
    phi = np.asarray(phi, dtype=float)
    n = phi.shape[0]
    s, c = np.sin(phi), np.cos(phi)
    b = (_b(p))
    m12d = (((p.m1) + p.m2) * p.d)
    out = np.zeros((n, 3, 3))
    out[:, 0, 0] = b * s * c * omega
    out[:, 0, 1] = -0.5 * b * np.cos(2 * phi) * omega
    out[:, 0, 2] = -m12d * c * omega
    out[:, 1, 0] = -0.5 * b * np.cos(2 * phi) * omega
    out[:, 1, 1] = -b * s * c * omega
    out[:, 1, 2] = -m12d * s * omega
    return out


def M12(p: RobotParams, nbatch: int) -> FloatArray:
    """Return the platform-arm coupling inertia ``M12`` of Eq. (7) (Section 6).

    Only ``M12[phi, theta1] = I12 = I1 + I2`` is non-zero; ``M21 = M12^T``.

    Parameters
    ----------
    p : RobotParams
        Parameters (SI units); each field a float or a ``(nbatch,)`` array.
    nbatch : int
        Batch size of the output.

    Returns
    -------
    ndarray, shape ``(nbatch, 3, 2)``
        ``M12`` (kg m^2 in its one non-zero entry).
    """
    out = np.zeros((nbatch, 3, 2))
    out[:, 2, 0] = ((p.I1) + p.I2)
    return out


def M22(p: RobotParams, nbatch: int) -> FloatArray:
    """Return the arm inertia matrix ``M22 = diag(I1 + I2, I2)`` of Eq. (10) (Section 6).

    Parameters
    ----------
    p : RobotParams
        Parameters (SI units); each field a float or a ``(nbatch,)`` array.
    nbatch : int
        Batch size of the output.

    Returns
    -------
    ndarray, shape ``(nbatch, 2, 2)``
        ``M22`` (kg m^2).
    """
    out = np.zeros((nbatch, 2, 2))
    out[:, 0, 0] = ((p.I1) + p.I2)
    out[:, 1, 1] = (p.I2)
    return out


def F2(theta2: FloatArray, p: RobotParams) -> FloatArray:
    """Return the gravity torque on the joints ``F2 = [0, m2 g l2 sin theta2]`` of Eq. (10).

    Parameters
    ----------
    theta2 : ndarray, shape ``(nbatch,)``
        Joint-2 angle (rad).
    p : RobotParams
        Parameters (SI units); each field a float or a ``(nbatch,)`` array.

    Returns
    -------
    ndarray, shape ``(nbatch, 2)``
        ``F2`` (N m).
    """
    theta2 = np.asarray(theta2, dtype=float)
    out = np.zeros(theta2.shape + (2,))
    out[:, 1] = (p.m2) * p.g * p.l2 * np.sin(theta2)
    return out


def B(phi: FloatArray, p: RobotParams) -> FloatArray:
    """Return the wheel input matrix ``B = (1/r) [[c, c], [s, s], [R, -R]]`` of Eq. (7).

    Columns: right and left wheel (Section 6; the printed wheel ordering is the opposite,
    a relabelling).

    Parameters
    ----------
    phi : ndarray, shape ``(nbatch,)``
        Heading (rad).
    p : RobotParams
        Parameters (SI units); each field a float or a ``(nbatch,)`` array.

    Returns
    -------
    ndarray, shape ``(nbatch, 3, 2)``
        ``B`` (1/m; dimensionless in the last row).
    """
    phi = np.asarray(phi, dtype=float)
    n = phi.shape[0]
    s, c = np.sin(phi), np.cos(phi)
    inv_r = (1.0 / (p.r))
    R = (p.R)
    out = np.empty((n, 3, 2))
    out[:, 0, 0] = out[:, 0, 1] = c * inv_r
    out[:, 1, 0] = out[:, 1, 1] = s * inv_r
    out[:, 2, 0] = R * inv_r
    out[:, 2, 1] = -R * inv_r
    return out


def STB(p: RobotParams, nbatch: int) -> FloatArray:
    """Return ``S^T B = (1/r) [[1, 1], [R, -R]]`` of Eq. (8) (independent of ``phi``).

    Parameters
    ----------
    p : RobotParams
        Parameters (SI units); each field a float or a ``(nbatch,)`` array.
    nbatch : int
        Batch size of the output.

    Returns
    -------
    ndarray, shape ``(nbatch, 2, 2)``
        ``S^T B`` (1/m in the first row, dimensionless in the second).
    """
    inv_r = (1.0 / (p.r))
    R = (p.R)
    out = np.empty((nbatch, 2, 2))
    out[:, 0, 0] = out[:, 0, 1] = inv_r
    out[:, 1, 0] = R * inv_r
    out[:, 1, 1] = -R * inv_r
    return out


def wheel_torques(tau_bar_v: FloatArray, p: RobotParams) -> FloatArray:
    """Return the wheel torques ``tau_v = (S^T B)^-1 tau_bar_v`` (inverse of Eq. 8's input map).

    ``tau_v = (r/2) [f + m/R, f - m/R]`` for ``tau_bar_v = [f, m]``.

    Parameters
    ----------
    tau_bar_v : ndarray, shape ``(nbatch, 2)``
        Reduced input ``[force, yaw moment]`` (N, N m), Eq. (41).
    p : RobotParams
        Parameters (SI units); each field a float or a ``(nbatch,)`` array.

    Returns
    -------
    ndarray, shape ``(nbatch, 2)``
        Wheel torques ``[right, left]`` (N m).
    """
    half_r = 0.5 * (p.r)
    f, m = tau_bar_v[:, 0], tau_bar_v[:, 1]
    return np.stack([half_r * (f + m / p.R), half_r * (f - m / p.R)], axis=-1)


def reduced_wheel_torques(tau_v: FloatArray, p: RobotParams) -> FloatArray:
    """Return the reduced platform input ``tau_bar_v = S^T B tau_v`` of Eq. (8).

    Parameters
    ----------
    tau_v : ndarray, shape ``(nbatch, 2)``
        Wheel torques ``[right, left]`` (N m).
    p : RobotParams
        Parameters (SI units); each field a float or a ``(nbatch,)`` array.

    Returns
    -------
    ndarray, shape ``(nbatch, 2)``
        ``[force, yaw moment]`` (N, N m).
    """
    inv_r = 1.0 / (p.r)
    return np.stack(
        [inv_r * (tau_v[:, 0] + tau_v[:, 1]), inv_r * p.R * (tau_v[:, 0] - tau_v[:, 1])], axis=-1
    )


def M11bar(phi: FloatArray, p: RobotParams) -> FloatArray:
    """Return the reduced platform inertia ``M11bar = S^T M11 S`` of Eq. (9).

    Independent of ``phi`` (a test checks it); computed by matrix products of :func:`S`
    and :func:`M11`.

    Parameters
    ----------
    phi : ndarray, shape ``(nbatch,)``
        Heading (rad).
    p : RobotParams
        Parameters (SI units); each field a float or a ``(nbatch,)`` array.

    Returns
    -------
    ndarray, shape ``(nbatch, 2, 2)``
        ``M11bar`` (kg; kg m off the diagonal, kg m^2 at ``[1, 1]``).
    """
    Sm = S(phi, p)
    return np.einsum("nji,njk,nkl->nil", Sm, M11(phi, p), Sm)


def C11bar(phi: FloatArray, omega: FloatArray, p: RobotParams) -> FloatArray:
    """Return the reduced platform Coriolis matrix ``C11bar = S^T (M11 S_dot + C11 S)`` of Eq. (9).

    Skew-symmetric (the paper's Property 1, with the [reading] of :func:`M11`); equal to
    ``gamma omega [[0, -1], [1, 0]]`` (see :func:`reduced_bias`).

    Parameters
    ----------
    phi : ndarray, shape ``(nbatch,)``
        Heading (rad).
    omega : ndarray, shape ``(nbatch,)``
        Yaw rate ``phi_dot`` (rad/s).
    p : RobotParams
        Parameters (SI units); each field a float or a ``(nbatch,)`` array.

    Returns
    -------
    ndarray, shape ``(nbatch, 2, 2)``
        ``C11bar`` (kg m/s off the diagonal).
    """
    Sm = S(phi, p)
    inner = M11(phi, p) @ S_dot(phi, omega, p) + C11(phi, omega, p) @ Sm
    return np.einsum("nji,njk->nik", Sm, inner)


def reduced_mass_matrix(q: FloatArray, p: RobotParams) -> FloatArray:
    """Return the coupled reduced mass matrix ``Mbar`` (Eqs. 8-10).

    ``Mbar = [[M11bar, S^T M12], [M21 S, M22]]``.

    Closed form of the products of Eq. (9) with Section 6's matrices (worked out by
    hand; ``tests/test_model.py`` checks it against :func:`M11bar` and the definitions
    at random states)::

        M11bar = diag(m012, J33),  J33 = d^2 (b + m012 + 2 m12) + mat33
        S^T M12 = [[0, 0], [I12, 0]],   M22 = diag(I12, I2)

    It does not depend on ``q``: symmetric positive definite whenever
    ``I12 J33 > I12^2`` and ``I2 > 0``.

    Parameters
    ----------
    q : ndarray, shape ``(nbatch, k)``
        Generalised coordinates; only ``q.shape[0]`` is used (any ``k``, 0 included).
    p : RobotParams
        Parameters (SI units); each field a float or a ``(nbatch,)`` array.

    Returns
    -------
    ndarray, shape ``(nbatch, 4, 4)``
        ``Mbar`` on ``[v, omega, theta1, theta2]`` (kg, kg m^2, ...).
    """
    n = q.shape[0]
    b = _b(p)
    m012 = p.m0 + p.m1 + p.m2
    m12 = p.m1 + p.m2
    I12 = p.I1 + p.I2
    mat33 = p.I0 + I12 + m12 * p.d**2 + 2.0 * p.Iw * p.R**2 / p.r**2
    out = np.zeros((n, 4, 4))
    out[:, 0, 0] = m012
    out[:, 1, 1] = p.d**2 * (b + m012 + 2.0 * m12) + mat33
    out[:, 1, 2] = out[:, 2, 1] = I12
    out[:, 2, 2] = I12
    out[:, 3, 3] = p.I2
    return out


def reduced_mass_matrix_of(p: RobotParams, nbatch: int | None = None) -> FloatArray:
    """Return :func:`reduced_mass_matrix` from the parameters alone (it does not depend on ``q``).

    Parameters
    ----------
    p : RobotParams
        Parameters (SI units); each field a float or a ``(nbatch,)`` array.
    nbatch : int, optional
        Batch size of the output; default 1 when the fields entering ``Mbar`` are shared,
        else their batch size.

    Returns
    -------
    ndarray, shape ``(b, 4, 4)``
        ``Mbar``, ``b = nbatch``.
    """
    if nbatch is None:
        fields = ("m0", "m1", "m2", "d", "Iw", "r", "R", "I0", "I1", "I2")
        nbatch = max([np.shape(getattr(p, f))[0] for f in fields
                      if np.ndim(getattr(p, f))] or [1])
    return reduced_mass_matrix(np.empty((nbatch, 0)), p)


def reduced_forcing(
    q: FloatArray, nu: FloatArray, qr_dot: FloatArray, u: FloatArray,
    tau_d1: FloatArray, tau_d2: FloatArray, p: RobotParams,
) -> FloatArray:
    """Return the right-hand side ``f`` of ``Mbar [nu_dot; qr_ddot] = f`` (Eqs. 8, 10).

    :func:`generalized_inputs` minus :func:`reduced_bias`, written out column by column
    (the plant's hot loop; a test checks it against the two definitions).

    Parameters
    ----------
    q : ndarray, shape ``(nbatch, 5)``
        Generalised coordinates ``[x, y, phi, theta1, theta2]`` (m, m, rad, rad, rad).
    nu : ndarray, shape ``(nbatch, 2)``
        Platform velocity ``[v, omega]`` (m/s, rad/s).
    qr_dot : ndarray, shape ``(nbatch, 2)``
        Joint rates ``[theta1_dot, theta2_dot]`` (rad/s).
        Unused: Section 6's ``C12 = C22 = 0``.
    u : ndarray, shape ``(nbatch, 4)``
        Inputs ``[tau_right, tau_left, tau_1, tau_2]`` (N m): wheel torques ``tau_v`` and
        joint torques ``tau_r``.
    tau_d1 : ndarray, shape ``(3,)`` or ``(nbatch, 3)``
        Disturbance on ``(x, y, phi)`` (N, N, N m).
    tau_d2 : ndarray, shape ``(2,)`` or ``(nbatch, 2)``
        Disturbance on the joints (N m).
    p : RobotParams
        Parameters (SI units); each field a float or a ``(nbatch,)`` array.

    Returns
    -------
    ndarray, shape ``(nbatch, 4)``
        ``f`` (N, N m, N m, N m).
    """
    n = q.shape[0]
    phi = q[:, 2]
    s, c = np.sin(phi), np.cos(phi)
    inv_r = 1.0 / (p.r)
    b = 2.0 * (p.Iw) / (p.r) ** 2
    gamma = p.d * (0.5 * b + p.m0 + 2.0 * (p.m1 + p.m2))
    v, w = nu[:, 0], nu[:, 1]
    td1 = np.asarray(tau_d1)
    td2 = np.asarray(tau_d2)
    d1x, d1y, d1p = td1[..., 0], td1[..., 1], td1[..., 2]
    f = np.empty((n, 4))
    # S^T (B tau_v - tau_d1) - C11bar nu
    f[:, 0] = (inv_r * (u[:, 0] + u[:, 1]) - (c * d1x + s * d1y)) - (-gamma * w * w)
    f[:, 1] = ((inv_r * p.R * (u[:, 0] - u[:, 1]) - (p.d * (c * d1y - s * d1x) + d1p))
               - gamma * w * v)
    f[:, 2] = u[:, 2] - td2[..., 0]  # tau_r - tau_d2
    f[:, 3] = (u[:, 3] - td2[..., 1]) - p.m2 * p.g * p.l2 * np.sin(q[:, 4])  # - F2
    return f


def reduced_bias(q: FloatArray, nu: FloatArray, qr_dot: FloatArray, p: RobotParams) -> FloatArray:
    """Return the velocity and gravity terms ``h`` of ``Mbar [nu_dot; qr_ddot] + h = tau``.

    Eqs. (8) and (10).

    ``h = [C11bar nu + S^T (C12 qr_dot + F1); M21 S_dot nu + C21 S nu + C22 qr_dot + F2]``
    with Section 6's ``C12 = C21 = C22 = 0``, ``F1 = 0``. In closed form (checked
    against :func:`C11bar` by a test): ``C11bar = gamma omega [[0, -1], [1, 0]]``,
    ``gamma = d (b/2 + m012 + m12)``, and ``M21 S_dot = 0`` (the last row of ``S_dot``
    vanishes), so ``h = [-gamma omega^2, gamma omega v, 0, m2 g l2 sin theta2]``.

    Parameters
    ----------
    q : ndarray, shape ``(nbatch, 5)``
        Generalised coordinates ``[x, y, phi, theta1, theta2]`` (m, m, rad, rad, rad).
    nu : ndarray, shape ``(nbatch, 2)``
        Platform velocity ``[v, omega]`` (m/s, rad/s).
    qr_dot : ndarray, shape ``(nbatch, 2)``
        Joint rates ``[theta1_dot, theta2_dot]`` (rad/s).
        Unused (``C12 = C22 = 0``).
    p : RobotParams
        Parameters (SI units); each field a float or a ``(nbatch,)`` array.

    Returns
    -------
    ndarray, shape ``(nbatch, 4)``
        ``h`` (N, N m, N m, N m).
    """
    b = _b(p)
    gamma = p.d * (0.5 * b + p.m0 + 2.0 * (p.m1 + p.m2))  # m012 + m12 = m0 + 2 m12
    v, w = nu[:, 0], nu[:, 1]
    h = np.zeros((q.shape[0], 4))
    h[:, 0] = -gamma * w * w
    h[:, 1] = gamma * w * v
    h[:, 3] = p.m2 * p.g * p.l2 * np.sin(q[:, 4])  # F2
    return h


def generalized_inputs(
    q: FloatArray, u: FloatArray, tau_d1: FloatArray, tau_d2: FloatArray, p: RobotParams
) -> FloatArray:
    """Return the reduced input forces ``[S^T B tau_v - S^T tau_d1; tau_r - tau_d2]`` (Eqs. 8, 10).

    Parameters
    ----------
    q : ndarray, shape ``(nbatch, 5)``
        Generalised coordinates ``[x, y, phi, theta1, theta2]`` (m, m, rad, rad, rad).
    u : ndarray, shape ``(nbatch, 4)``
        Inputs ``[tau_right, tau_left, tau_1, tau_2]`` (N m): wheel torques ``tau_v`` and
        joint torques ``tau_r``.
    tau_d1 : ndarray, shape ``(3,)`` or ``(nbatch, 3)``
        Disturbance on ``(x, y, phi)`` (N, N, N m).
    tau_d2 : ndarray, shape ``(2,)`` or ``(nbatch, 2)``
        Disturbance on the joints (N m).
    p : RobotParams
        Parameters (SI units); each field a float or a ``(nbatch,)`` array.

    Returns
    -------
    ndarray, shape ``(nbatch, 4)``
        Generalised forces on ``[v, omega, theta1, theta2]`` (N, N m, N m, N m).
    """
    n = q.shape[0]
    phi = q[:, 2]
    s, c = np.sin(phi), np.cos(phi)
    td1 = np.broadcast_to(tau_d1, (n, 3))
    f = np.empty((n, 4))
    f[:, :2] = reduced_wheel_torques(u[:, :2], p)
    f[:, 0] -= c * td1[:, 0] + s * td1[:, 1]  # S^T tau_d1, first column of S
    f[:, 1] -= p.d * (c * td1[:, 1] - s * td1[:, 0]) + td1[:, 2]
    f[:, 2:] = u[:, 2:] - tau_d2
    return f


def reduced_dynamics(
    q: FloatArray,
    nu: FloatArray,
    qr_dot: FloatArray,
    u: FloatArray,
    tau_d1: FloatArray,
    tau_d2: FloatArray,
    p: RobotParams,
) -> tuple[FloatArray, FloatArray]:
    """Return the paper plant as ``Mbar [nu_dot; qr_ddot] = f``.

    Eq. (7) times ``S^T``, Eqs. (8) and (10).

    This is the function every ODE plant implements (see :mod:`mobman.plants.base`).

    Parameters
    ----------
    q : ndarray, shape ``(nbatch, 5)``
        Generalised coordinates ``[x, y, phi, theta1, theta2]`` (m, m, rad, rad, rad).
    nu : ndarray, shape ``(nbatch, 2)``
        Platform velocity ``[v, omega]`` (m/s, rad/s).
    qr_dot : ndarray, shape ``(nbatch, 2)``
        Joint rates ``[theta1_dot, theta2_dot]`` (rad/s).
    u : ndarray, shape ``(nbatch, 4)``
        Inputs ``[tau_right, tau_left, tau_1, tau_2]`` (N m): wheel torques ``tau_v`` and
        joint torques ``tau_r``.
    tau_d1 : ndarray, shape ``(3,)`` or ``(nbatch, 3)``
        Disturbance on ``(x, y, phi)`` (N, N, N m).
    tau_d2 : ndarray, shape ``(2,)`` or ``(nbatch, 2)``
        Disturbance on the joints (N m).
    p : RobotParams
        Parameters (SI units); each field a float or a ``(nbatch,)`` array.

    Returns
    -------
    Mbar : ndarray, shape ``(nbatch, 4, 4)``
        :func:`reduced_mass_matrix`.
    f : ndarray, shape ``(nbatch, 4)``
        :func:`reduced_forcing` (N, N m, N m, N m).
    """
    return reduced_mass_matrix(q, p), reduced_forcing(q, nu, qr_dot, u, tau_d1, tau_d2, p)


def forward_dynamics(
    q: FloatArray,
    nu: FloatArray,
    qr_dot: FloatArray,
    u: FloatArray,
    tau_d1: FloatArray,
    tau_d2: FloatArray,
    p: RobotParams,
) -> FloatArray:
    """Return the accelerations ``[nu_dot, qr_ddot]`` of the coupled reduced plant (Eqs. 8, 10).

    Solves ``Mbar x = f`` of :func:`reduced_dynamics`. No conditioning check here: the
    simulator's plant wrapper checks the mass matrix and records a failure instead of
    returning garbage.

    Parameters
    ----------
    q : ndarray, shape ``(nbatch, 5)``
        Generalised coordinates ``[x, y, phi, theta1, theta2]`` (m, m, rad, rad, rad).
    nu : ndarray, shape ``(nbatch, 2)``
        Platform velocity ``[v, omega]`` (m/s, rad/s).
    qr_dot : ndarray, shape ``(nbatch, 2)``
        Joint rates ``[theta1_dot, theta2_dot]`` (rad/s).
    u : ndarray, shape ``(nbatch, 4)``
        Inputs ``[tau_right, tau_left, tau_1, tau_2]`` (N m): wheel torques ``tau_v`` and
        joint torques ``tau_r``.
    tau_d1 : ndarray, shape ``(3,)`` or ``(nbatch, 3)``
        Disturbance on ``(x, y, phi)`` (N, N, N m).
    tau_d2 : ndarray, shape ``(2,)`` or ``(nbatch, 2)``
        Disturbance on the joints (N m).
    p : RobotParams
        Parameters (SI units); each field a float or a ``(nbatch,)`` array.

    Returns
    -------
    ndarray, shape ``(nbatch, 4)``
        ``[v_dot, omega_dot, theta1_ddot, theta2_ddot]`` (m/s^2, rad/s^2, rad/s^2, rad/s^2).
    """
    Mbar, f = reduced_dynamics(q, nu, qr_dot, u, tau_d1, tau_d2, p)
    return np.linalg.solve(Mbar, f[..., None])[..., 0]


def q_dot(q: FloatArray, nu: FloatArray, qr_dot: FloatArray, p: RobotParams) -> FloatArray:
    """Return the full generalised velocity ``q_dot = [S nu; qr_dot]`` (Eq. 12 for the platform).

    Parameters
    ----------
    q : ndarray, shape ``(nbatch, 5)``
        Generalised coordinates ``[x, y, phi, theta1, theta2]`` (m, m, rad, rad, rad).
    nu : ndarray, shape ``(nbatch, 2)``
        Platform velocity ``[v, omega]`` (m/s, rad/s).
    qr_dot : ndarray, shape ``(nbatch, 2)``
        Joint rates ``[theta1_dot, theta2_dot]`` (rad/s).
    p : RobotParams
        Parameters (SI units); each field a float or a ``(nbatch,)`` array.

    Returns
    -------
    ndarray, shape ``(nbatch, 5)``
        ``[x_dot, y_dot, phi_dot, theta1_dot, theta2_dot]`` (m/s, m/s, rad/s, rad/s, rad/s).
    """
    out = np.empty((q.shape[0], NQ))
    out[:, :3] = np.einsum("nij,nj->ni", S(q[:, 2], p), nu)
    out[:, 3:] = qr_dot
    return out
