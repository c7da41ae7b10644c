"""Property-based tests (Hypothesis) of the model's structure over random states and
parameters. Each test names its oracle: an identity that must hold for *every*
physical parameter set and state (a structural property of the equations), not a
number recorded from a run.

Parameters are drawn over wide physical ranges (masses 0.1-100 kg, lengths 0.02-2 m,
inertias 0.01-10 kg m^2, d from 0 to 1 m); angles over several turns; speeds up to a
few m/s or rad/s. Tolerances are relative to the magnitude of the terms compared.
"""

from __future__ import annotations

import dataclasses
import inspect
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mobman import model
from mobman.controllers.kinematic import kinematic_control
from mobman.params import RobotParams
from mobman.references import (
    PlatformReferenceSample,
    Signal,
    UnicycleReference,
    circle,
    figure_eight,
)

SETTINGS = settings(max_examples=50, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def _f(lo: float, hi: float):
    return st.floats(lo, hi, allow_nan=False, allow_infinity=False)


@st.composite
def robot_params(draw) -> RobotParams:
    """A physical parameter set (all SI), drawn independently field by field."""
    return RobotParams(
        m0=draw(_f(1.0, 100.0)), m1=draw(_f(0.1, 20.0)), m2=draw(_f(0.1, 20.0)),
        l1=draw(_f(0.1, 2.0)), l2=draw(_f(0.1, 2.0)), r=draw(_f(0.02, 0.5)), R=draw(_f(0.05, 1.0)),
        d=draw(_f(0.0, 1.0)), Iw=draw(_f(0.01, 5.0)), I0=draw(_f(0.1, 10.0)),
        I1=draw(_f(0.05, 5.0)),
        I2=draw(_f(0.05, 5.0)), g=9.81,
    )


angles = st.lists(_f(-4 * math.pi, 4 * math.pi), min_size=1, max_size=6).map(np.array)
speeds = _f(-3.0, 3.0)


def _states(draw, n: int):
    q = np.array([[draw(_f(-5, 5)), draw(_f(-5, 5)), draw(_f(-7, 7)), draw(_f(-4, 4)),
                   draw(_f(-4, 4))]
                  for _ in range(n)])
    nu = np.array([[draw(speeds), draw(speeds)] for _ in range(n)])
    qr_dot = np.array([[draw(speeds), draw(speeds)] for _ in range(n)])
    return q, nu, qr_dot


@st.composite
def states(draw, n: int = 3):
    return _states(draw, n)


def _scale(*arrays) -> float:
    return max(1.0, *(float(np.max(np.abs(a))) for a in arrays))


# --- M11, M11bar, the reduced mass matrix ----------------------------------------------


@SETTINGS
@given(p=robot_params(), phi=angles)
def test_M11_symmetric_positive_definite(p, phi):
    """Oracle: M11 is the inertia of a rigid system, ``M11 = M11^T > 0`` for every phi
    and physical parameters (Schur complement: ``mat33 > m12^2 d^2 / (m012 + b)``)."""
    M = model.M11(phi, p)
    np.testing.assert_allclose(M, np.swapaxes(M, 1, 2), rtol=0, atol=1e-12 * _scale(M))
    assert np.all(np.linalg.eigvalsh(M)[:, 0] > 0)


@SETTINGS
@given(p=robot_params(), phi=angles)
def test_reduced_mass_matrix_spd_and_equal_to_its_definition(p, phi):
    """Oracle: Eq. (9) by definition, ``[[S^T M11 S, S^T M12], [M21 S, M22]]`` built from
    the Section 6 matrices, equals the closed form ``reduced_mass_matrix``, and is SPD."""
    n = phi.shape[0]
    q = np.zeros((n, 5))
    q[:, 2] = phi
    Sm = model.S(phi, p)
    M12 = model.M12(p, n)
    top = np.concatenate([np.einsum("nji,njk,nkl->nil", Sm, model.M11(phi, p), Sm),
                          np.einsum("nji,njk->nik", Sm, M12)], axis=2)
    bottom = np.concatenate([np.einsum("nji,njk->nik", M12, Sm), model.M22(p, n)], axis=2)
    by_definition = np.concatenate([top, bottom], axis=1)
    Mbar = model.reduced_mass_matrix(q, p)
    np.testing.assert_allclose(Mbar, by_definition, rtol=1e-12, atol=1e-10 * _scale(Mbar))
    np.testing.assert_allclose(Mbar[:, :2, :2], model.M11bar(phi, p), rtol=1e-12,
                               atol=1e-10 * _scale(Mbar))
    np.testing.assert_array_equal(Mbar, np.swapaxes(Mbar, 1, 2))
    assert np.all(np.linalg.eigvalsh(Mbar)[:, 0] > 0)


@SETTINGS
@given(p=robot_params(), phi=angles, shift=_f(-10.0, 10.0))
def test_M11bar_independent_of_phi(p, phi, shift):
    """Oracle: ``S^T M11 S = diag(m012, J33)`` in closed form, with no phi in it; so
    ``M11bar(phi) = M11bar(phi + shift)`` for any shift."""
    a, b = model.M11bar(phi, p), model.M11bar(phi + shift, p)
    np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-11 * _scale(a))


# --- Coriolis terms ---------------------------------------------------------------------


@SETTINGS
@given(p=robot_params(), phi=angles, omega=speeds)
def test_C11bar_skew_property_1(p, phi, omega):
    """Oracle: the paper's Property 1, ``C11bar + C11bar^T = 0`` (with ``M11bar``
    constant, ``M11bar_dot - 2 C11bar = -2 C11bar`` is skew)."""
    C = model.C11bar(phi, np.full(phi.shape, omega), p)
    np.testing.assert_allclose(C + np.swapaxes(C, 1, 2), 0.0,
                               atol=1e-11 * _scale(C, model.M11(phi, p)))


@SETTINGS
@given(p=robot_params(), phi=angles, omega=speeds)
def test_M11_dot_equals_C11_plus_C11_transpose(p, phi, omega):
    """Oracle: Christoffel consistency, ``d/dt M11(phi(t)) = C11 + C11^T`` along
    ``phi_dot = omega``; left side by a central difference (h = 1e-6, error O(h^2))."""
    h = 1e-6
    M_dot = (model.M11(phi + omega * h, p) - model.M11(phi - omega * h, p)) / (2 * h)
    C = model.C11(phi, np.full(phi.shape, omega), p)
    np.testing.assert_allclose(M_dot, C + np.swapaxes(C, 1, 2), rtol=0,
                               atol=1e-6 * _scale(model.M11(phi, p)))


# --- constraint and inputs --------------------------------------------------------------


@SETTINGS
@given(p=robot_params(), phi=angles)
def test_constraint_annihilates_S(p, phi):
    """Oracle: Eq. (12) spans the null space of Eq. (3), ``A_v(q) S(q) = 0``."""
    np.testing.assert_allclose(model.A_v(phi, p) @ model.S(phi, p), 0.0, atol=1e-14 * (1 + p.d))


@SETTINGS
@given(p=robot_params(),
       tau=st.lists(st.tuples(_f(-500, 500), _f(-500, 500)), min_size=1, max_size=5))
def test_wheel_torques_inverse_of_reduced_wheel_torques(p, tau):
    """Oracle: ``tau_v = (S^T B)^-1 tau_bar_v`` and ``tau_bar_v = S^T B tau_v`` are
    inverse linear maps, and ``S^T B`` is the product of :func:`model.S` and :func:`model.B`."""
    tau_v = np.array(tau)
    n = tau_v.shape[0]
    back = model.wheel_torques(model.reduced_wheel_torques(tau_v, p), p)
    np.testing.assert_allclose(back, tau_v, rtol=1e-10, atol=1e-10 * _scale(tau_v))
    phi = np.linspace(-3, 3, n)
    STB = np.einsum("nji,njk->nik", model.S(phi, p), model.B(phi, p))
    np.testing.assert_allclose(np.einsum("nij,nj->ni", STB, tau_v),
                               model.reduced_wheel_torques(tau_v, p),
                               rtol=1e-10, atol=1e-9 * _scale(tau_v) / p.r)


# --- energy -----------------------------------------------------------------------------


@SETTINGS
@given(p=robot_params(), x=states())
def test_paper_model_power_balance_with_zero_input(p, x):
    """Oracle: energy balance. With ``u = 0`` and no disturbance the paper plant
    conserves ``E = 1/2 xi^T Mbar xi + m2 g l2 (1 - cos theta2)``, ``xi = [nu, qr_dot]``:
    ``dE/dt = xi^T f + m2 g l2 sin(theta2) theta2_dot = 0`` exactly (``nu^T C11bar nu = 0``
    by Property 1, ``Mbar`` constant)."""
    q, nu, qr_dot = x
    n = q.shape[0]
    Mbar, f = model.reduced_dynamics(q, nu, qr_dot, np.zeros((n, 4)), np.zeros(3), np.zeros(2), p)
    xi = np.concatenate([nu, qr_dot], axis=1)
    acc = np.linalg.solve(Mbar, f[..., None])[..., 0]
    dE = (np.einsum("ni,nij,nj->n", xi, Mbar, acc)
          + p.m2 * p.g * p.l2 * np.sin(q[:, 4]) * qr_dot[:, 1])
    scale = np.abs(np.einsum("ni,ni->n", xi, f)) + np.abs(p.m2 * p.g * p.l2 * qr_dot[:, 1]) + 1.0
    assert np.all(np.abs(dE) <= 1e-10 * scale)


@SETTINGS
@given(p=robot_params(), x=states(), u=st.tuples(*[_f(-20, 20)] * 4))
def test_paper_model_power_equals_input_power(p, x, u):
    """Oracle: work-energy theorem. With torques ``u`` the energy rate equals the input
    power, wheel torques times wheel spin rates ``(v +- R omega)/r`` plus joint torques
    times joint rates."""
    q, nu, qr_dot = x
    n = q.shape[0]
    uu = np.tile(np.array(u), (n, 1))
    Mbar, f = model.reduced_dynamics(q, nu, qr_dot, uu, np.zeros(3), np.zeros(2), p)
    xi = np.concatenate([nu, qr_dot], axis=1)
    acc = np.linalg.solve(Mbar, f[..., None])[..., 0]
    dE = (np.einsum("ni,nij,nj->n", xi, Mbar, acc)
          + p.m2 * p.g * p.l2 * np.sin(q[:, 4]) * qr_dot[:, 1])
    v, w = nu[:, 0], nu[:, 1]
    power = ((uu[:, 0] * (v + p.R * w) + uu[:, 1] * (v - p.R * w)) / p.r
             + uu[:, 2] * qr_dot[:, 0] + uu[:, 3] * qr_dot[:, 1])
    scale = np.abs(power) + np.abs(np.einsum("ni,ni->n", xi, f)) + 1.0
    assert np.all(np.abs(dE - power) <= 1e-9 * scale)


# --- the kinematic law ------------------------------------------------------------------

_HAS_TRACKING = "tracking" in inspect.signature(kinematic_control).parameters


@st.composite
def references(draw) -> UnicycleReference:
    """A line, circle, figure-eight or a unicycle with sinusoidal speed and yaw rate."""
    kind = draw(st.sampled_from(["circle", "eight", "general"]))
    x0, y0, phi0 = draw(_f(-3, 3)), draw(_f(-3, 3)), draw(_f(-math.pi, math.pi))
    v = draw(_f(0.1, 1.5))
    if kind == "circle":
        radius = draw(st.one_of(_f(0.5, 10.0), _f(-10.0, -0.5)))
        return circle(v, radius, x0, y0, phi0)
    if kind == "eight":
        return figure_eight(v, draw(_f(5.0, 60.0)), x0, y0, phi0)
    return UnicycleReference(x0, y0, phi0,
                             Signal(v, draw(_f(0.0, 0.09)), draw(_f(0.2, 2.0)), draw(_f(0, 3))),
                             Signal(draw(_f(-0.5, 0.5)), draw(_f(0.0, 0.5)), draw(_f(0.2, 2.0)),
                                    draw(_f(0, 3))))


def _flow(q_v: np.ndarray, nu: np.ndarray, d: float, h: float) -> np.ndarray:
    """Point C after ``h`` s at constant ``nu`` (Eq. 12): the axle moves on an arc, C is
    ``d`` ahead of it (exact)."""
    x, y, phi = q_v[:, 0], q_v[:, 1], q_v[:, 2]
    v, w = nu[:, 0], nu[:, 1]
    ax, ay = x - d * np.cos(phi), y - d * np.sin(phi)
    p1 = phi + w * h
    small = np.abs(w * h) < 1e-12
    ws = np.where(small, 1.0, w)
    ax1 = ax + np.where(small, v * h * np.cos(phi), v / ws * (np.sin(p1) - np.sin(phi)))
    ay1 = ay + np.where(small, v * h * np.sin(phi), -v / ws * (np.cos(p1) - np.cos(phi)))
    return np.column_stack([ax1 + d * np.cos(p1), ay1 + d * np.sin(p1), p1])


@SETTINGS
@given(
    ref=references(), t=_f(0.5, 30.0), d=_f(0.0, 0.6),
    gains=st.tuples(_f(0.5, 20), _f(0.5, 20), _f(0.5, 20)),
    offset=st.tuples(_f(-1, 1), _f(-1, 1), _f(-1, 1)), nu=st.tuples(_f(-1.5, 1.5), _f(-2, 2)),
    tracking=st.sampled_from(["printed", "axle"] if _HAS_TRACKING else ["printed"]),
)
def test_nu_d_dot_is_the_derivative_along_the_closed_loop(ref, t, d, gains, offset, nu, tracking):
    """Oracle: the chain rule, checked numerically. Along the motion of the robot
    (Eq. 12 at the measured, held ``nu``; exact arc) and of the reference (its own
    closed form / quadrature), the central difference of the errors and of ``nu_d``
    (h = 1e-5 s, error O(h^2)) equals ``e_dot`` and ``nu_d_dot`` returned by
    ``kinematic_control`` (printed: errors of C, with ``- d omega``; axle: errors of the
    axle points, without it, with a reference whose ``d`` is the controller's)."""
    k1, k2, k3 = gains
    if tracking == "axle":  # the option's contract: the reference's C is d ahead of its unicycle
        ref = dataclasses.replace(ref, d=d)
    r0 = ref(t)
    q_v = (r0.q_vd + np.array(offset))[None, :]
    nu = np.array([nu])
    kw = {"tracking": tracking} if _HAS_TRACKING else {}

    def at(tt: float, qq: np.ndarray):
        rr = ref(tt)
        sample = PlatformReferenceSample(np.asarray(rr.q_vd, float), np.asarray(rr.nu_r, float),
                                         np.asarray(rr.nu_r_dot, float))
        return kinematic_control(qq, nu, sample, k1, k2, k3, d, **kw)

    h = 1e-5
    out = at(t, q_v)
    plus, minus = at(t + h, _flow(q_v, nu, d, h)), at(t - h, _flow(q_v, nu, d, -h))
    fd_e = (plus.e - minus.e) / (2 * h)
    fd_nud = (plus.nu_d - minus.nu_d) / (2 * h)
    tol = 1e-5 * (1 + k1 + k2 + k3) ** 2
    np.testing.assert_allclose(out.e_dot, fd_e, rtol=1e-5, atol=tol)
    np.testing.assert_allclose(out.nu_d_dot, fd_nud, rtol=1e-5, atol=tol)


# --- the symbolic (Kane) plant ----------------------------------------------------------

symbolic = pytest.importorskip("mobman.plants.symbolic")


@SETTINGS
@given(p=robot_params(), x=states())
def test_symbolic_mass_matrix_spd(p, x):
    """Oracle: Kane's mass matrix is the Gram matrix of the partial velocities weighted
    by masses and inertias, so ``M = M^T > 0`` for every state and physical parameter set."""
    q, nu, qr_dot = x
    n = q.shape[0]
    M, _ = symbolic.symbolic_reduced_dynamics(q, nu, qr_dot, np.zeros((n, 4)), np.zeros(3),
                                              np.zeros(2), p)
    np.testing.assert_allclose(M, np.swapaxes(M, 1, 2), rtol=0, atol=1e-12 * _scale(M))
    assert np.all(np.linalg.eigvalsh(M)[:, 0] > 0)


@SETTINGS
@given(p=robot_params(), x=states(n=2))
def test_symbolic_energy_rate_is_zero_with_zero_input(p, x):
    """Oracle: conservation of energy. With no torque and no disturbance the rate of the
    body-summed energy ``E = T + V`` (:func:`symbolic.energy`, computed from the bodies,
    not from ``Mbar``) along the plant's own flow vanishes: central difference of E over
    an RK4 step of +-h (h = 1e-4 s, truncation O(h^2)) against the typical power
    ``|xi^T f|``."""
    q, nu, qr_dot = x
    n = q.shape[0]
    zeros = (np.zeros((n, 4)), np.zeros(3), np.zeros(2))

    def deriv(z):
        qq, nn, rr = z[:, :5], z[:, 5:7], z[:, 7:9]
        M, f = symbolic.symbolic_reduced_dynamics(qq, nn, rr, *zeros, p)
        acc = np.linalg.solve(M, f[..., None])[..., 0]
        out = np.empty_like(z)
        phi = qq[:, 2]
        out[:, 0] = np.cos(phi) * nn[:, 0] - p.d * np.sin(phi) * nn[:, 1]
        out[:, 1] = np.sin(phi) * nn[:, 0] + p.d * np.cos(phi) * nn[:, 1]
        out[:, 2] = nn[:, 1]
        out[:, 3:5] = rr
        out[:, 5:] = acc
        return out, f

    def rk4(z, h):
        k1 = deriv(z)[0]
        k2 = deriv(z + 0.5 * h * k1)[0]
        k3 = deriv(z + 0.5 * h * k2)[0]
        k4 = deriv(z + h * k3)[0]
        return z + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)

    z0 = np.concatenate([q, nu, qr_dot], axis=1)
    h = 1e-4

    def E(z):
        return symbolic.energy(z[:, :5], z[:, 5:7], z[:, 7:9], p)

    dE = (E(rk4(z0, h)) - E(rk4(z0, -h))) / (2 * h)
    _, f = deriv(z0)
    power_scale = np.abs(np.einsum("ni,ni->n", z0[:, 5:], f)) + 1.0
    assert np.all(np.abs(dE) <= 1e-5 * power_scale), (dE, power_scale)


@SETTINGS
@given(p=robot_params(), x=states(), u=st.tuples(*[_f(-50, 50)] * 4),
       d1=st.tuples(*[_f(-10, 10)] * 3), d2=st.tuples(*[_f(-10, 10)] * 2), per_sample=st.booleans())
def test_reduced_forcing_equals_its_definition(p, x, u, d1, d2, per_sample):
    """Oracle: Eqs. (7), (8), (10) by definition, with the matrices of Section 6:
    ``f = [S^T B tau_v - S^T tau_d1 - C11bar nu - S^T F1; tau_r - tau_d2 - M21 S_dot nu - F2]``
    (``C12 = C21 = C22 = 0``, ``F1 = 0``), built from ``model.S``, ``model.B``,
    ``model.C11bar``, ``model.M12``, ``model.S_dot``, ``model.F2`` at random states, inputs
    and disturbances (shared ``(3,)``/``(2,)`` or per sample), equals the ``f`` of
    ``reduced_dynamics`` (the plant's closed-form hot loop)."""
    q, nu, qr_dot = x
    n = q.shape[0]
    uu = np.tile(np.array(u), (n, 1))
    td1 = (np.tile(np.array(d1), (n, 1)) * (1 + np.arange(n))[:, None] if per_sample
           else np.array(d1))
    td2 = (np.tile(np.array(d2), (n, 1)) * (1 - np.arange(n))[:, None] if per_sample
           else np.array(d2))
    phi, omega = q[:, 2], nu[:, 1]
    Sm = model.S(phi, p)
    ST = np.swapaxes(Sm, 1, 2)
    td1b = np.broadcast_to(td1, (n, 3))
    top = (np.einsum("nij,njk,nk->ni", ST, model.B(phi, p), uu[:, :2])
           - np.einsum("nij,nj->ni", ST, td1b)
           - np.einsum("nij,nj->ni", model.C11bar(phi, omega, p), nu))
    M21 = np.swapaxes(model.M12(p, n), 1, 2)
    bottom = (uu[:, 2:] - np.broadcast_to(td2, (n, 2))
              - np.einsum("nij,njk,nk->ni", M21, model.S_dot(phi, omega, p), nu)
              - model.F2(q[:, 4], p))
    _, f = model.reduced_dynamics(q, nu, qr_dot, uu, td1, td2, p)
    want = np.concatenate([top, bottom], axis=1)
    np.testing.assert_allclose(f, want, rtol=1e-10, atol=1e-9 * _scale(want, uu / p.r))
