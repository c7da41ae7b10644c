"""Control laws against named oracles (spec sections 4-7)."""

import math

import numpy as np
import pytest

from mobman import model
from mobman.controllers import ControllerGains, kinematic_control, robust_adaptive_law
from mobman.controllers.robust_adaptive import sign_or_sat
from mobman.errors import MobmanInputError
from mobman.params import TABLE1_NOMINAL
from mobman.references import Reference, circle, figure_eight, straight_line


@pytest.mark.parametrize(
    "ref", [straight_line(), circle(0.7, 2.5, 1.0, -1.0, 0.3), figure_eight(0.6, 12.0)]
)
def test_nu_d_dot_matches_finite_differences(rng, ref):
    """Oracle: central differences of nu_d(t, q_v(t)) along q_v_dot = S(phi) nu (Eqs. 12, 14)."""
    p = TABLE1_NOMINAL
    for _ in range(10):
        t = rng.uniform(0, 10)
        qv = rng.normal(size=(1, 3)) + ref(t).q_vd
        nu = rng.normal(size=(1, 2))
        out = kinematic_control(qv, nu, ref(t), 10.0, 5.0, 4.0, p.d)
        h = 1e-6
        qdot = np.einsum("nij,nj->ni", model.S(qv[:, 2], p), nu)
        plus = kinematic_control(qv + h * qdot, nu, ref(t + h), 10.0, 5.0, 4.0, p.d).nu_d
        minus = kinematic_control(qv - h * qdot, nu, ref(t - h), 10.0, 5.0, 4.0, p.d).nu_d
        np.testing.assert_allclose(out.nu_d_dot, (plus - minus) / (2 * h), rtol=1e-6, atol=1e-6)


def test_platform_errors_are_eq13():
    """Oracle: Eq. (13) by hand at phi = 90 deg: e1 = y_r - y, e2 = -(x_r - x)."""
    ref = straight_line(0.5, 1.0, 2.0, math.pi / 2)
    out = kinematic_control(
        np.array([[0.0, 0.0, math.pi / 2]]), np.zeros((1, 2)), ref(0.0), 10, 5, 4, 0.3
    )
    np.testing.assert_allclose(out.e[0], [2.0, -1.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(out.nu_d[0], [0.5 + 10 * 2.0, 5 * 0.5 * -1.0], atol=1e-14)


def test_reference_closed_forms_agree_with_integration():
    """Oracle: the circle's closed form vs the DOP853 quadrature of the same unicycle
    (forced by a zero-amplitude sinusoid on omega); a figure-eight closes after one period."""
    from mobman.references import Signal, UnicycleReference

    c = circle(0.8, 2.0, 0.5, -0.5, 0.2)
    numeric = UnicycleReference(0.5, -0.5, 0.2, Signal(0.8), Signal(0.4, 1e-300, 1.0))
    for t in (0.5, 3.0, 9.0):
        np.testing.assert_allclose(c(t).q_vd, numeric(t).q_vd, atol=1e-9)
    f8 = figure_eight(0.5, 10.0)
    np.testing.assert_allclose(f8(10.0).q_vd[:2], f8(0.0).q_vd[:2], atol=1e-9)
    assert np.ptp([f8(t).q_vd[1] for t in np.linspace(0, 10, 50)]) > 0.5


def test_arm_reference_is_paper_default():
    """Oracle: Section 6, q_rd = [sin t, cos t] and its derivatives."""
    a = Reference().arm(0.7)
    np.testing.assert_allclose(a.q_rd, [math.sin(0.7), math.cos(0.7)], rtol=1e-15)
    np.testing.assert_allclose(a.q_rd_dot, [math.cos(0.7), -math.sin(0.7)], rtol=1e-15)
    np.testing.assert_allclose(a.q_rd_ddot, [-math.sin(0.7), -math.cos(0.7)], rtol=1e-15)


def test_robust_adaptive_law_by_hand(rng):
    """Oracle: Eqs. (36), (41)-(48) evaluated by hand for one state (a naive re-implementation)."""
    p, g = TABLE1_NOMINAL, ControllerGains()
    ref = Reference()
    t = 1.3
    x = np.concatenate([[2.5, 1.5, 0.3, 0.2, 0.4], [0.3, -0.2], [0.5, -0.1]])[None]
    theta = rng.uniform(0, 2, size=(1, 8))
    out = robust_adaptive_law(t, x, ref(t), theta, p, g)
    rp, ra = ref(t)
    phi = x[0, 2]
    c, s = math.cos(phi), math.sin(phi)
    dx, dy = rp.q_vd[0] - x[0, 0], rp.q_vd[1] - x[0, 1]
    e1, e2, e3 = c * dx + s * dy, -s * dx + c * dy, rp.q_vd[2] - phi
    v_r = rp.nu_r[0]
    nu_d = np.array([v_r * math.cos(e3) + 10 * e1, 5 * v_r * e2 + 4 * v_r * math.sin(e3)])
    z = x[0, 5:7] - nu_d
    e = ra.q_rd - x[0, 3:5]
    e_dot = ra.q_rd_dot - x[0, 7:9]
    r = e_dot + 5 * e
    qdot = np.array(
        [x[0, 5] * c - p.d * s * x[0, 6], x[0, 5] * s + p.d * c * x[0, 6], x[0, 6], *x[0, 7:9]]
    )
    nq = np.linalg.norm(qdot)
    Psi1 = np.array([nq * np.linalg.norm(nu_d), nq * np.linalg.norm(5 * e + ra.q_rd_dot), nq, 1.0])
    Psi2 = np.array([Psi1[1], Psi1[0], nq, 1.0])
    np.testing.assert_allclose(out.signals["z"][0], z, rtol=1e-12)
    np.testing.assert_allclose(out.signals["r"][0], r, rtol=1e-12)
    dtheta1 = (Psi1 * np.linalg.norm(z) - 0.5 * theta[0, :4]) / 5
    dtheta2 = (Psi2 * np.linalg.norm(r) - 0.5 * theta[0, 4:]) / 5
    np.testing.assert_allclose(out.state_dot[0], np.concatenate([dtheta1, dtheta2]), rtol=1e-12)
    # torques: Eq. (41)-(44) with the nominal model's closed-form blocks
    m012 = p.m0 + p.m1 + p.m2
    I12 = p.I1 + p.I2
    J33 = model.M11bar(np.array([phi]), p)[0, 1, 1]
    kin = kinematic_control(x[:, :3], x[:, 5:7], rp, 10, 5, 4, p.d)
    nu_d_dot = kin.nu_d_dot[0]
    a_r = ra.q_rd_ddot + 5 * e_dot
    tau_v0 = np.array([m012 * nu_d_dot[0], J33 * nu_d_dot[1] + I12 * a_r[0]])
    tau_r0 = np.array([I12 * a_r[0] + I12 * nu_d_dot[1], p.I2 * a_r[1]])
    tbv = tau_v0 - 50 * z - (theta[0, :4] @ Psi1) * np.sign(z)
    tr = tau_r0 + 150 * r + (theta[0, 4:] @ Psi2) * np.sign(r)
    np.testing.assert_allclose(out.tau_bar_v[0], tbv, rtol=1e-12)
    np.testing.assert_allclose(out.tau[0, 2:], tr, rtol=1e-12)
    np.testing.assert_allclose(model.reduced_wheel_torques(out.tau[:, :2], p)[0], tbv, rtol=1e-12)


def test_boundary_layer_saturates():
    """Oracle: sat(x/eps) equals sign(x) outside the layer and is linear inside it."""
    x = np.array([-2.0, -0.05, 0.0, 0.05, 2.0])
    np.testing.assert_array_equal(sign_or_sat(x, 0.0), np.sign(x))
    np.testing.assert_allclose(sign_or_sat(x, 0.1), [-1, -0.5, 0, 0.5, 1])


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (
            {"kappa1": [50.0, -1.0]},
            "gains.kappa1 must be positive definite, got eigenvalues [-1.0, 50.0]",
        ),
        (
            {"kappa2": np.ones((3, 3))},
            "gains.kappa2 must be a 2x2 matrix or its 2 diagonal entries, got shape (3, 3)",
        ),
        (
            {"Gamma1": [[1, 2, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]},
            "gains.Gamma1 must be symmetric",
        ),
        ({"k1": -3.0}, "gains.k1 must be a number > 0, got -3.0"),
        ({"Theta1_0": [0, 0, -1, 0]}, "gains.Theta1_0 must be >= 0 element-wise"),
        ({"boundary_layer": float("nan")}, "gains.boundary_layer must be a number >= 0"),
    ],
)
def test_gain_validation_messages(kwargs, message):
    """Oracle: the message names the field, the expectation and the value (style pattern 5)."""
    with pytest.raises(MobmanInputError) as info:
        ControllerGains(**kwargs)
    assert message in str(info.value)
