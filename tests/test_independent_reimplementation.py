"""Oracle test: independent scalar re-implementation from shared/spec/peng2014.md.

The re-implementation below is written from the cleaned equations of
``shared/spec/peng2014.md`` only (not from mobman's source). It is deliberately naive:
one trajectory, plain Python floats and small numpy arrays per time step, every matrix
of spec section 2 formed literally and multiplied out, the coupled reduced system solved
with ``np.linalg.solve``.

What is re-implemented:

* plant (spec 2): M11, C11, M12, M22, F2, B; coupled reduced system
  ``[[S^T M11 S, S^T M12], [M21 S, M22]] [nu_dot; qr_ddot] =
  [S^T B tau_v - S^T tau_d1 - S^T (M11 S_dot + C11 S) nu;
   tau_r - tau_d2 - M21 S_dot nu - F2]``, ``q_v_dot = S nu``;
* Table 1 actual parameters (spec 3) with floors ``I2 >= 0.9``, ``m2 >= 0.1``,
  evaluated at each RK4 stage time, and the disturbances tau_d1, tau_d2;
* references (spec 4, 5), kinematic controller Eq. 14 with ``nu_d_dot`` by the chain
  rule, robust adaptive controller Eqs. 41-48 with the spec's [reading]s, nominal
  parameters, paper gains; ``tau_v = (S^T B)^-1 tau_bar_v``, B columns (right, left);
* sampling (spec 8): controller every 0.01 s, zero-order hold, Theta_hat by forward
  Euler over the control period, plant by classical RK4 with h = 0.005 s.

Two comparisons against ``mobman.simulate``:

1. The paper controller with ``sign()`` (Eqs. 45-46). The closed loop is discontinuous,
   so round-off can flip a sign late in the run and the two trajectories then separate;
   the comparison is tight (1e-8, relative to max(1, |value|)) on the leading interval
   where both agree and reports where they part (observed: no parting within 3 s,
   max deviation ~2e-13).
2. The boundary-layer variant (``sign(x)`` -> ``clip(x / 0.05, -1, 1)``), a smooth
   closed loop, compared over the full 3 s with a tight tolerance.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

# ----------------------------------------------------------------------------------------
# Independent re-implementation (no mobman imports here)
# ----------------------------------------------------------------------------------------

G = 9.81
R_WHEEL = 0.1  # r
HALF_TRACK = 0.15  # R (2R = 0.3)
D_OFF = 0.3  # d

NOMINAL = {
    "m0": 40.0,
    "m1": 6.0,
    "m2": 4.0,
    "l1": 1.1,
    "l2": 0.8,
    "r": R_WHEEL,
    "R": HALF_TRACK,
    "d": D_OFF,
    "Iw": 2.0,
    "I0": 2.0,
    "I1": 1.0,
    "I2": 1.0,
}


def actual_params(t):
    """Table 1 actual column at time t, with the floors I2 >= 0.9 and m2 >= 0.1."""
    return {
        "m0": 50.0,
        "m1": 8.0,
        "m2": max(2.0 + 2.0 * math.sin(0.5 * t), 0.1),
        "l1": 1.2,
        "l2": 1.2,
        "r": R_WHEEL,
        "R": HALF_TRACK,
        "d": D_OFF,
        "Iw": 2.0,
        "I0": 2.0 + math.cos(0.5 * t),
        "I1": 1.0,
        "I2": max(1.0 + math.sin(0.5 * t), 0.9),
    }


def S_mat(phi, d):
    c, s = math.cos(phi), math.sin(phi)
    return np.array([[c, -d * s], [s, d * c], [0.0, 1.0]])


def S_dot_mat(phi, phi_dot, d):
    c, s = math.cos(phi), math.sin(phi)
    return phi_dot * np.array([[-s, -d * c], [c, -d * s], [0.0, 0.0]])


def M11_mat(p, phi):
    c, s = math.cos(phi), math.sin(phi)
    m012 = p["m0"] + p["m1"] + p["m2"]
    m12 = p["m1"] + p["m2"]
    I012 = p["I0"] + p["I1"] + p["I2"]
    b = 2.0 * p["Iw"] / p["r"] ** 2
    d = p["d"]
    mat33 = I012 + m12 * d**2 + 2.0 * p["Iw"] * p["R"] ** 2 / p["r"] ** 2
    return np.array(
        [
            [m012 + b * s * s, -b * s * c, -m12 * d * s],
            [-b * s * c, m012 + b * c * c, m12 * d * c],
            [-m12 * d * s, m12 * d * c, mat33],
        ]
    )


def C11_mat(p, phi, phi_dot):
    c, s = math.cos(phi), math.sin(phi)
    m12 = p["m1"] + p["m2"]
    b = 2.0 * p["Iw"] / p["r"] ** 2
    d = p["d"]
    c2 = math.cos(2.0 * phi)
    return phi_dot * np.array(
        [
            [b * s * c, -(b / 2.0) * c2, -m12 * d * c],
            [-(b / 2.0) * c2, -b * s * c, -m12 * d * s],
            [0.0, 0.0, 0.0],
        ]
    )


def M12_mat(p):
    M = np.zeros((3, 2))
    M[2, 0] = p["I1"] + p["I2"]
    return M


def M22_mat(p):
    return np.array([[p["I1"] + p["I2"], 0.0], [0.0, p["I2"]]])


def F2_vec(p, th2):
    return np.array([0.0, p["m2"] * G * p["l2"] * math.sin(th2)])


def B_mat(p, phi):
    c, s = math.cos(phi), math.sin(phi)
    return (1.0 / p["r"]) * np.array([[c, c], [s, s], [p["R"], -p["R"]]])


def disturbance(t):
    tau_d1 = np.array([-math.sin(t), 3.0 * math.cos(t), -2.0 * math.sin(t)])
    tau_d2 = np.array([math.sin(t), -math.cos(t)])
    return tau_d1, tau_d2


def plant_rhs(t, x, tau):
    """dx/dt of state [x, y, phi, th1, th2, v, omega, th1dot, th2dot] under tau (4,)."""
    p = actual_params(t)
    phi, th2 = x[2], x[4]
    nu = np.array([x[5], x[6]])
    qr_dot = np.array([x[7], x[8]])
    tau_v = np.array([tau[0], tau[1]])
    tau_r = np.array([tau[2], tau[3]])
    S = S_mat(phi, p["d"])
    Sd = S_dot_mat(phi, nu[1], p["d"])
    M11 = M11_mat(p, phi)
    C11 = C11_mat(p, phi, nu[1])
    M12 = M12_mat(p)
    M21 = M12.T
    M22 = M22_mat(p)
    B = B_mat(p, phi)
    tau_d1, tau_d2 = disturbance(t)

    A = np.zeros((4, 4))
    A[0:2, 0:2] = S.T @ M11 @ S
    A[0:2, 2:4] = S.T @ M12
    A[2:4, 0:2] = M21 @ S
    A[2:4, 2:4] = M22
    rhs = np.zeros(4)
    rhs[0:2] = S.T @ B @ tau_v - S.T @ tau_d1 - S.T @ (M11 @ Sd + C11 @ S) @ nu
    rhs[2:4] = tau_r - tau_d2 - M21 @ Sd @ nu - F2_vec(p, th2)
    acc = np.linalg.solve(A, rhs)

    dx = np.zeros(9)
    dx[0:3] = S @ nu
    dx[3:5] = qr_dot
    dx[5:9] = acc
    return dx


def rk4_step(t, x, tau, h):
    k1 = plant_rhs(t, x, tau)
    k2 = plant_rhs(t + h / 2, x + h / 2 * k1, tau)
    k3 = plant_rhs(t + h / 2, x + h / 2 * k2, tau)
    k4 = plant_rhs(t + h, x + h * k3, tau)
    return x + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)


V_R, OMEGA_R = 0.5, 0.0
QVD0 = (2.0, 2.0, math.radians(45.0))
K1, K2, K3 = 10.0, 5.0, 4.0
K_ARM = 5.0
KAPPA1, KAPPA2 = 50.0, 150.0
GAMMA, MU = 5.0, 0.5


def platform_reference(t):
    phi_r = QVD0[2] + OMEGA_R * t  # omega_r = 0: straight line
    x_r = QVD0[0] + V_R * t * math.cos(phi_r)
    y_r = QVD0[1] + V_R * t * math.sin(phi_r)
    return x_r, y_r, phi_r


def controller(t, x, Th1, Th2, boundary_layer=0.0):
    """Eqs. 13-15 and 41-48. Returns (tau (4,), Theta1_dot, Theta2_dot)."""
    p = NOMINAL
    d = p["d"]
    X, Y, phi = x[0], x[1], x[2]
    qr = np.array([x[3], x[4]])
    v, omega = x[5], x[6]
    nu = np.array([v, omega])
    qr_dot = np.array([x[7], x[8]])
    c, s = math.cos(phi), math.sin(phi)

    # kinematic controller (Eqs. 13-14) and its chain-rule derivative
    x_r, y_r, phi_r = platform_reference(t)
    e1 = c * (x_r - X) + s * (y_r - Y)
    e2 = -s * (x_r - X) + c * (y_r - Y)
    e3 = phi_r - phi
    nu_d = np.array(
        [V_R * math.cos(e3) + K1 * e1, OMEGA_R + K2 * V_R * e2 + K3 * V_R * math.sin(e3)]
    )
    e1_dot = omega * e2 - v + V_R * math.cos(e3)
    e2_dot = -omega * e1 + V_R * math.sin(e3) - d * omega
    e3_dot = OMEGA_R - omega
    # v_r, omega_r constant
    nu_d_dot = np.array(
        [
            -V_R * math.sin(e3) * e3_dot + K1 * e1_dot,
            K2 * V_R * e2_dot + K3 * V_R * math.cos(e3) * e3_dot,
        ]
    )

    # arm reference and errors ([reading]: e = q_rd - q_r, r = e_dot + k e)
    q_rd = np.array([math.sin(t), math.cos(t)])
    q_rd_dot = np.array([math.cos(t), -math.sin(t)])
    q_rd_ddot = np.array([-math.sin(t), -math.cos(t)])
    e = q_rd - qr
    e_dot = q_rd_dot - qr_dot
    r = e_dot + K_ARM * e

    S = S_mat(phi, d)
    Sd = S_dot_mat(phi, omega, d)
    M11bar = S.T @ M11_mat(p, phi) @ S
    M12 = M12_mat(p)
    M22 = M22_mat(p)
    z = nu - nu_d

    a_r = q_rd_ddot + K_ARM * e_dot
    tau_v0 = M11bar @ nu_d_dot + S.T @ M12 @ a_r  # (43), [reading] plus sign
    tau_r0 = M22 @ a_r + M12.T @ (S @ nu_d_dot + Sd @ nu_d)  # (44)

    q_dot = np.concatenate([S @ nu, qr_dot])
    nq = math.sqrt(sum(val * val for val in q_dot))
    n_nud = math.sqrt(nu_d[0] ** 2 + nu_d[1] ** 2)
    ke_qrd = K_ARM * e + q_rd_dot
    n_ke = math.sqrt(ke_qrd[0] ** 2 + ke_qrd[1] ** 2)
    Psi1 = np.array([nq * n_nud, nq * n_ke, nq, 1.0])  # (36)
    Psi2 = np.array([nq * n_ke, nq * n_nud, nq, 1.0])  # (39)

    def sgn(val):
        if boundary_layer > 0.0:
            return min(max(val / boundary_layer, -1.0), 1.0)
        return 1.0 if val > 0 else (-1.0 if val < 0 else 0.0)

    rho1 = float(Th1 @ Psi1)
    rho2 = float(Th2 @ Psi2)
    phi1 = -rho1 * np.array([sgn(z[0]), sgn(z[1])])  # (45)
    phi2 = -rho2 * np.array([sgn(r[0]), sgn(r[1])])  # (46)

    tau_bar_v = tau_v0 - KAPPA1 * z + phi1  # (41)
    tau_r = tau_r0 + KAPPA2 * r - phi2  # (42)

    StB = S.T @ B_mat(p, phi)
    tau_v = np.linalg.solve(StB, tau_bar_v)

    nz = math.sqrt(z[0] ** 2 + z[1] ** 2)
    nr = math.sqrt(r[0] ** 2 + r[1] ** 2)
    Th1_dot = (1.0 / GAMMA) * (Psi1 * nz - MU * Th1)  # (47), [reading] Gamma^-1
    Th2_dot = (1.0 / GAMMA) * (Psi2 * nr - MU * Th2)  # (48)
    return np.array([tau_v[0], tau_v[1], tau_r[0], tau_r[1]]), Th1_dot, Th2_dot


def reference_simulation(horizon=3.0, T=0.01, h=0.005, boundary_layer=0.0):
    n = round(horizon / T)
    sub = round(T / h)
    x = np.array([3.0, 1.0, 0.0, 0.5, 0.5, 0.0, 0.0, 0.0, 0.0])
    Th1 = np.zeros(4)
    Th2 = np.zeros(4)
    xs, taus, ths = [], [], []
    for k in range(n + 1):
        t = k * T
        tau, Th1_dot, Th2_dot = controller(t, x, Th1, Th2, boundary_layer)
        xs.append(x.copy())
        taus.append(tau)
        ths.append(np.concatenate([Th1, Th2]))
        if k == n:
            break
        for j in range(sub):
            x = rk4_step(t + j * h, x, tau, h)
        Th1 = Th1 + T * Th1_dot
        Th2 = Th2 + T * Th2_dot
    return np.arange(n + 1) * T, np.array(xs), np.array(taus), np.array(ths)


# ----------------------------------------------------------------------------------------
# mobman's answer, public API only
# ----------------------------------------------------------------------------------------


def mobman_simulation(boundary_layer=0.0):
    import mobman as mm

    sched = mm.table1_actual(floors={"I2": 0.9, "m2": 0.1})
    plant = mm.paper_plant(sched, mm.paper_disturbance(), dt=0.005)
    if boundary_layer > 0.0:
        ctrl = mm.robust_adaptive_controller(
            mm.TABLE1_NOMINAL, mm.ControllerGains(boundary_layer=boundary_layer)
        )
    else:
        ctrl = mm.robust_adaptive_controller()
    res = mm.simulate(
        plant,
        ctrl,
        mm.Reference(),
        mm.initial_state([3.0, 1.0, 0.0, 0.5, 0.5]),
        horizon=3.0,
        control_period=0.01,
    )
    return (
        np.asarray(res.t),
        np.asarray(res.x)[0],
        np.asarray(res.tau)[0],
        np.asarray(res.theta_hat)[0],
    )


def _rel_dev(a, b):
    """Per-instant max deviation, relative to max(1, |reference|) per component."""
    return np.max(np.abs(a - b) / np.maximum(1.0, np.abs(b)), axis=1)


@pytest.fixture(scope="module")
def runs_sign():
    return reference_simulation(), mobman_simulation()


@pytest.fixture(scope="module")
def runs_bl():
    return reference_simulation(boundary_layer=0.05), mobman_simulation(boundary_layer=0.05)


def test_oracle_shapes_and_time(runs_sign):
    (t, X, U, TH), (mt, mX, mU, mTH) = runs_sign
    assert mt.shape == (301,)
    assert mX.shape == X.shape == (301, 9)
    assert mU.shape == U.shape == (301, 4)
    assert mTH.shape == TH.shape == (301, 8)
    np.testing.assert_allclose(mt, t, rtol=0, atol=1e-12)


def test_oracle_sign_controller_agrees_on_leading_interval(runs_sign):
    """Paper controller with sign(): tight agreement until round-off flips a sign."""
    (t, X, U, TH), (_mt, mX, mU, mTH) = runs_sign
    dev = np.maximum.reduce([_rel_dev(mX, X), _rel_dev(mU, U), _rel_dev(mTH, TH)])
    tol = 1e-8
    bad = np.nonzero(dev > tol)[0]
    n_agree = int(bad[0]) if bad.size else len(t)
    print(
        f"sign(): agree to {tol:g} over {n_agree} of {len(t)} instants "
        f"(t <= {t[n_agree - 1]:.2f} s); max dev on that interval {dev[:n_agree].max():.3e}; "
        f"max dev overall {dev.max():.3e}"
    )
    # Observed: agreement to ~2e-13 over all 301 instants. Require at least the first 2 s
    # (the whole transient, with many sign changes of z and r) so that a legitimate
    # round-off sign flip late in the run does not make this test flaky.
    assert n_agree >= 201, f"disagreement from t = {t[n_agree]:.2f} s, dev {dev[n_agree]:.3e}"
    # At t = 0, Theta_hat = 0, so the robust terms vanish: a purely algebraic check.
    np.testing.assert_allclose(mU[0], U[0], rtol=1e-12, atol=1e-9)


def test_oracle_boundary_layer_controller_full_horizon(runs_bl):
    """Smooth boundary-layer variant: tight agreement over the full 3 s."""
    (t, X, U, TH), (mt, mX, mU, mTH) = runs_bl
    np.testing.assert_allclose(mt, t, rtol=0, atol=1e-12)
    for name, a, b in (("state", mX, X), ("tau", mU, U), ("Theta_hat", mTH, TH)):
        dev = _rel_dev(a, b).max()
        print(f"boundary layer: max {name} deviation {dev:.3e}")
        np.testing.assert_allclose(a, b, rtol=1e-8, atol=1e-8, err_msg=name)
