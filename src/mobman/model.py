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
    """Eq. (12): ``q_v_dot = S(phi) nu``. ``phi (nbatch,)`` -> ``(nbatch, 3, 2)``."""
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
    """Time derivative of ``S`` along ``phi_dot = omega``: ``(nbatch, 3, 2)``."""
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
    """Eq. (3), Section 6: ``A_v = [-sin phi, cos phi, -d]``, shape ``(nbatch, 1, 3)``."""
    phi = np.asarray(phi, dtype=float)
    out = np.empty(phi.shape + (1, 3))
    out[:, 0, 0] = -np.sin(phi)
    out[:, 0, 1] = np.cos(phi)
    out[:, 0, 2] = -(p.d)
    return out


def M11(phi: FloatArray, p: RobotParams) -> FloatArray:
    """Section 6 platform inertia, ``(nbatch, 3, 3)`` [reading: ``m12 d``, ``m12 d^2``]."""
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
    """Section 6 platform Coriolis matrix (``phi_dot = omega``), ``(nbatch, 3, 3)``."""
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
    """Section 6: only ``M12[phi, theta1] = I12 = I1 + I2``; ``(nbatch, 3, 2)``."""
    out = np.zeros((nbatch, 3, 2))
    out[:, 2, 0] = ((p.I1) + p.I2)
    return out


def M22(p: RobotParams, nbatch: int) -> FloatArray:
    """Section 6: ``M22 = diag(I12, I2)``; ``(nbatch, 2, 2)``."""
    out = np.zeros((nbatch, 2, 2))
    out[:, 0, 0] = ((p.I1) + p.I2)
    out[:, 1, 1] = (p.I2)
    return out


def F2(theta2: FloatArray, p: RobotParams) -> FloatArray:
    """Section 6 gravity on the joints: ``[0, m2 g l2 sin theta2]``, ``(nbatch, 2)``."""
    theta2 = np.asarray(theta2, dtype=float)
    out = np.zeros(theta2.shape + (2,))
    out[:, 1] = (p.m2) * p.g * p.l2 * np.sin(theta2)
    return out


def B(phi: FloatArray, p: RobotParams) -> FloatArray:
    """Section 6 input matrix, columns (right, left wheel): ``(nbatch, 3, 2)``."""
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
    """``S^T B = (1/r) [[1, 1], [R, -R]]`` (independent of phi), ``(nbatch, 2, 2)``."""
    inv_r = (1.0 / (p.r))
    R = (p.R)
    out = np.empty((nbatch, 2, 2))
    out[:, 0, 0] = out[:, 0, 1] = inv_r
    out[:, 1, 0] = R * inv_r
    out[:, 1, 1] = -R * inv_r
    return out


def wheel_torques(tau_bar_v: FloatArray, p: RobotParams) -> FloatArray:
    """``tau_v = (S^T B)^-1 tau_bar_v``: reduced ``[force, yaw moment]`` (N, N m) to
    wheel torques ``[right, left]`` (N m). ``(nbatch, 2) -> (nbatch, 2)``."""
    half_r = 0.5 * (p.r)
    f, m = tau_bar_v[:, 0], tau_bar_v[:, 1]
    return np.stack([half_r * (f + m / p.R), half_r * (f - m / p.R)], axis=-1)


def reduced_wheel_torques(tau_v: FloatArray, p: RobotParams) -> FloatArray:
    """``tau_bar_v = S^T B tau_v``, ``(nbatch, 2) -> (nbatch, 2)``."""
    inv_r = 1.0 / (p.r)
    return np.stack(
        [inv_r * (tau_v[:, 0] + tau_v[:, 1]), inv_r * p.R * (tau_v[:, 0] - tau_v[:, 1])], axis=-1
    )


def M11bar(phi: FloatArray, p: RobotParams) -> FloatArray:
    """Eq. (9): ``S^T M11 S``; independent of ``phi`` (a test checks it). ``(nbatch, 2, 2)``."""
    Sm = S(phi, p)
    return np.einsum("nji,njk,nkl->nil", Sm, M11(phi, p), Sm)


def C11bar(phi: FloatArray, omega: FloatArray, p: RobotParams) -> FloatArray:
    """Eq. (9): ``S^T (M11 S_dot + C11 S)``; skew-symmetric (Property 1). ``(nbatch, 2, 2)``."""
    Sm = S(phi, p)
    inner = M11(phi, p) @ S_dot(phi, omega, p) + C11(phi, omega, p) @ Sm
    return np.einsum("nji,njk->nik", Sm, inner)


def reduced_mass_matrix(q: FloatArray, p: RobotParams) -> FloatArray:
    """The coupled reduced mass matrix ``[[M11bar, S^T M12], [M21 S, M22]]``, ``(nbatch, 4, 4)``.

    Closed form of the products of Eq. (9) with Section 6's matrices (worked out by
    hand; ``tests/test_model.py`` checks it against :func:`M11bar` and the definitions
    at random states)::

        M11bar = diag(m012, J33),  J33 = d^2 (b + m012 + 2 m12) + mat33
        S^T M12 = [[0, 0], [I12, 0]],   M22 = diag(I12, I2)

    It does not depend on ``q``: symmetric positive definite whenever
    ``I12 J33 > I12^2`` and ``I2 > 0``.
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
    """:func:`reduced_mass_matrix` from the parameters alone (it does not depend on ``q``),
    ``(b, 4, 4)``; ``b`` = 1 when the parameters are shared, else their batch size."""
    if nbatch is None:
        nbatch = max([np.shape(getattr(p, f))[0] for f in ("m0", "m1", "m2", "d", "Iw", "r", "R", "I0", "I1", "I2")
                      if np.ndim(getattr(p, f))] or [1])
    return reduced_mass_matrix(np.empty((nbatch, 0)), p)


def reduced_forcing(
    q: FloatArray, nu: FloatArray, qr_dot: FloatArray, u: FloatArray,
    tau_d1: FloatArray, tau_d2: FloatArray, p: RobotParams,
) -> FloatArray:
    """Right-hand side ``f`` of ``Mbar [nu_dot; qr_ddot] = f`` (Eqs. 8, 10), ``(nbatch, 4)``:
    :func:`generalized_inputs` minus :func:`reduced_bias`, written out column by column
    (the plant's hot loop; a test checks it against the two definitions)."""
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
    f[:, 0] = (inv_r * (u[:, 0] + u[:, 1]) - (c * d1x + s * d1y)) - (-gamma * w * w)  # S^T (B tau_v - tau_d1) - C11bar nu
    f[:, 1] = (inv_r * p.R * (u[:, 0] - u[:, 1]) - (p.d * (c * d1y - s * d1x) + d1p)) - gamma * w * v
    f[:, 2] = u[:, 2] - td2[..., 0]  # tau_r - tau_d2
    f[:, 3] = (u[:, 3] - td2[..., 1]) - p.m2 * p.g * p.l2 * np.sin(q[:, 4])  # - F2
    return f


def reduced_bias(q: FloatArray, nu: FloatArray, qr_dot: FloatArray, p: RobotParams) -> FloatArray:
    """Velocity and gravity terms ``h`` of ``Mbar [nu_dot; qr_ddot] + h = tau``, ``(nbatch, 4)``:

    ``h = [C11bar nu + S^T (C12 qr_dot + F1); M21 S_dot nu + C21 S nu + C22 qr_dot + F2]``
    with Section 6's ``C12 = C21 = C22 = 0``, ``F1 = 0``. In closed form (checked
    against :func:`C11bar` by a test): ``C11bar = gamma omega [[0, -1], [1, 0]]``,
    ``gamma = d (b/2 + m012 + m12)``, and ``M21 S_dot = 0`` (the last row of ``S_dot``
    vanishes), so ``h = [-gamma omega^2, gamma omega v, 0, m2 g l2 sin theta2]``.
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
    """Reduced input forces ``[S^T B tau_v - S^T tau_d1; tau_r - tau_d2]``, ``(nbatch, 4)``.

    ``u = [tau_right, tau_left, tau_1, tau_2]`` (N m), ``(nbatch, 4)``; ``tau_d1`` of
    shape ``(3,)`` or ``(nbatch, 3)``, ``tau_d2`` of shape ``(2,)`` or ``(nbatch, 2)``.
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
    """The paper plant as ``Mbar [nu_dot; qr_ddot] = f``: returns ``(Mbar (nbatch,4,4), f (nbatch,4))``.

    This is the function every ODE plant implements (see :mod:`mobman.plants.base`).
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
    """Accelerations ``[nu_dot, qr_ddot]`` (nbatch, 4) of the coupled reduced plant.

    No conditioning check here: the simulator's plant wrapper checks the mass matrix
    and records a failure instead of returning garbage.
    """
    Mbar, f = reduced_dynamics(q, nu, qr_dot, u, tau_d1, tau_d2, p)
    return np.linalg.solve(Mbar, f[..., None])[..., 0]


def q_dot(q: FloatArray, nu: FloatArray, qr_dot: FloatArray, p: RobotParams) -> FloatArray:
    """Full generalised velocity ``[S nu; qr_dot]``, ``(nbatch, 5)``."""
    out = np.empty((q.shape[0], NQ))
    out[:, :3] = np.einsum("nij,nj->ni", S(q[:, 2], p), nu)
    out[:, 3:] = qr_dot
    return out
