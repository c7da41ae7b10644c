"""Tests of the Kane's-method plant (:mod:`mobman.plants.symbolic`); each names its oracle."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sm

from mobman import model
from mobman.disturbances import paper_disturbance
from mobman.errors import MobmanInputError
from mobman.params import TABLE1_NOMINAL, table1_actual
from mobman.plants import symbolic
from mobman.plants.symbolic import (
    compare_with_paper,
    derive,
    energy,
    kinetic_and_potential_energy,
    symbolic_plant,
    symbolic_reduced_dynamics,
)

ACTUAL = table1_actual()
# Times at which the Table 1 actual schedule is regular (m2, I2 > 0; they vanish at 3 pi).
REGULAR_TIMES = (0.0, 2.0, 5.0, 8.0, 12.0)


def random_states(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``q (n,5)``, ``nu (n,2)``, ``qr_dot (n,2)`` with angles over the full circle."""
    q = np.column_stack([rng.uniform(-5, 5, (n, 2)), rng.uniform(-np.pi, np.pi, (n, 3))])
    return q, rng.uniform(-1.5, 1.5, (n, 2)), rng.uniform(-2.0, 2.0, (n, 2))


def zero_loads(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    return np.zeros((n, 4)), np.zeros(3), np.zeros(2)


def bias(q, nu, qr_dot, p, **kw):
    """Velocity and gravity terms ``h = -f`` at zero inputs and disturbances, ``(n, 4)``."""
    _, f = symbolic_reduced_dynamics(q, nu, qr_dot, *zero_loads(q.shape[0]), p, **kw)
    return -f


# (a) mass matrix ------------------------------------------------------------------------


@pytest.mark.parametrize(
    "label,p",
    [("nominal", TABLE1_NOMINAL)] + [(f"actual(t={t})", ACTUAL(t)) for t in REGULAR_TIMES],
)
def test_mass_matrix_symmetric_positive_definite(label, p):
    """Oracle: Kane's mass matrix is the Gram matrix of the partial velocities, so
    ``M = M^T > 0`` for physical parameters (Table 1 nominal and actual)."""
    rng = np.random.default_rng(0)
    q, nu, qr_dot = random_states(rng, 300)
    M, _ = symbolic_reduced_dynamics(q, nu, qr_dot, *zero_loads(300), p)
    assert M.shape == (300, 4, 4)
    np.testing.assert_allclose(M, np.swapaxes(M, 1, 2), rtol=0, atol=1e-12)
    assert np.linalg.eigvalsh(M)[:, 0].min() > 1e-3, label


def test_mass_matrix_independent_of_platform_pose():
    """Oracle: invariance of the dynamics under ground translation and rotation, so
    ``Mbar`` depends on ``theta1, theta2`` only, never on ``x, y, phi``."""
    dv = derive()
    x, y, phi, th1, th2 = dv.q
    assert dv.mass_matrix.free_symbols & {x, y, phi} == set()
    assert {th1, th2} <= dv.mass_matrix.free_symbols


def test_mass_matrix_singular_where_actual_m2_and_I2_vanish():
    """Oracle: at ``t = 3 pi`` the Table 1 actual ``m2 = I2 = 0``, so link 2 carries no
    inertia and the joint-2 row of ``Mbar`` is zero (spec section 3, known problem)."""
    p = ACTUAL(3 * np.pi)
    q, nu, qr_dot = random_states(np.random.default_rng(1), 10)
    M, _ = symbolic_reduced_dynamics(q, nu, qr_dot, *zero_loads(10), p)
    np.testing.assert_allclose(M[:, 3, :], 0.0, atol=1e-12)


def test_mass_matrix_is_hessian_of_kinetic_energy():
    """Oracle: the kinetic energy summed over the bodies, ``T = 1/2 xi^T Mbar xi`` with
    ``xi = [v, omega, theta1_dot, theta2_dot]`` (an independent path through SymPy)."""
    rng = np.random.default_rng(2)
    q, nu, qr_dot = random_states(rng, 50)
    for p in (TABLE1_NOMINAL, ACTUAL(5.0)):
        M, _ = symbolic_reduced_dynamics(q, nu, qr_dot, *zero_loads(50), p)
        xi = np.hstack([nu, qr_dot])
        T, _ = kinetic_and_potential_energy(q, nu, qr_dot, p)
        np.testing.assert_allclose(T, 0.5 * np.einsum("ni,nij,nj->n", xi, M, xi), rtol=1e-12)


def test_batch_parameters_equal_single_runs():
    """Oracle: a naive loop of single-sample evaluations with scalar parameters; the
    batch path with ``(n,)`` parameter arrays must give the same numbers."""
    rng = np.random.default_rng(3)
    n = 6
    q, nu, qr_dot = random_states(rng, n)
    u = rng.normal(size=(n, 4))
    tau_d1, tau_d2 = rng.normal(size=(n, 3)), rng.normal(size=(n, 2))
    m2, I2 = rng.uniform(0.5, 4.0, n), rng.uniform(0.2, 2.0, n)
    pb = TABLE1_NOMINAL.replace(m2=m2, I2=I2)
    Mb, fb = symbolic_reduced_dynamics(q, nu, qr_dot, u, tau_d1, tau_d2, pb)
    for i in range(n):
        sl = slice(i, i + 1)
        pi = TABLE1_NOMINAL.replace(m2=float(m2[i]), I2=float(I2[i]))
        Mi, fi = symbolic_reduced_dynamics(
            q[sl], nu[sl], qr_dot[sl], u[sl], tau_d1[sl], tau_d2[sl], pi
        )
        np.testing.assert_allclose(Mb[sl], Mi, rtol=1e-15, atol=0)
        np.testing.assert_allclose(fb[sl], fi, rtol=1e-14, atol=1e-14)


# (b) energy balance -------------------------------------------------------------------


def test_energy_conserved_without_torque():
    """Oracle: conservation of energy (no torque, no disturbance, constant parameters,
    ideal rolling does no work): over 2 s from random states with non-zero velocities
    the total energy changes by less than 1e-9 of the initial kinetic energy."""
    rng = np.random.default_rng(4)
    n = 4
    q, nu, qr_dot = random_states(rng, n)
    x = np.hstack([q, nu, qr_dot])
    for p in (TABLE1_NOMINAL, ACTUAL(2.0)):
        plant = symbolic_plant(p, dt=1e-3)
        T0, V0 = kinetic_and_potential_energy(q, nu, qr_dot, p)
        X, report = x.copy(), None
        for k in range(20):
            X, report = plant.advance(0.1 * k, X, np.zeros((n, 4)), 0.1, np.ones(n, bool))
        assert np.all(report.code == 0)
        assert np.max(np.abs(X[:, 5:])) > 0.1  # still moving
        E = energy(X[:, :5], X[:, 5:7], X[:, 7:9], p)
        assert np.max(np.abs(E - (T0 + V0)) / T0) < 1e-9


def test_energy_rate_equals_input_power():
    """Oracle: the work-energy theorem, ``dE/dt = xi^T (Q_u + Q_d)`` with the
    generalised inputs and disturbances (checked with a central difference of E along
    two short RK4 steps)."""
    rng = np.random.default_rng(5)
    n = 3
    q, nu, qr_dot = random_states(rng, n)
    u = rng.normal(size=(n, 4)) * np.array([2.0, 2.0, 5.0, 5.0])
    tau_d1, tau_d2 = np.array([1.0, -2.0, 0.5]), np.array([0.3, -0.4])
    p = TABLE1_NOMINAL
    plant = symbolic_plant(p, disturbance=lambda t: (tau_d1, tau_d2), dt=1e-4)
    h, active = 1e-4, np.ones(n, bool)
    x0 = np.hstack([q, nu, qr_dot])
    x1, _ = plant.advance(0.0, x0, u, h, active)
    x2, _ = plant.advance(h, x1, u, h, active)
    E = [energy(x[:, :5], x[:, 5:7], x[:, 7:9], p) for x in (x0, x1, x2)]
    dE = (-3 * E[0] + 4 * E[1] - E[2]) / (2 * h)  # one-sided, O(h^2)
    _, f_in = symbolic_reduced_dynamics(q, nu, qr_dot, u, tau_d1, tau_d2, p)
    _, f0 = symbolic_reduced_dynamics(q, nu, qr_dot, *zero_loads(n), p)
    power = np.einsum("ni,ni->n", np.hstack([nu, qr_dot]), f_in - f0)
    np.testing.assert_allclose(dE, power, rtol=1e-5, atol=1e-6)


# (c) nonholonomic constraint along a run ----------------------------------------------


def test_no_lateral_slip_of_G_along_a_run():
    """Oracle: the constraint ``A_v q_v_dot = 0`` (``A_v = [-sin phi, cos phi, -d]``)
    evaluated with 4th-order central differences of the recorded ``x, y, phi`` history
    of a driven, disturbed run; a plant whose kinematics broke the constraint would
    show ``|d omega|`` > 0.1 m/s here, 4 orders above the tolerance."""
    p = TABLE1_NOMINAL
    rng = np.random.default_rng(6)
    n = 2
    q, nu, qr_dot = random_states(rng, n)
    plant = symbolic_plant(p, disturbance=paper_disturbance(), dt=2.5e-3)
    u = np.array([[30.0, -10.0, 3.0, -2.0], [-5.0, 20.0, -1.0, 4.0]])
    h = 0.01
    X = np.hstack([q, nu, qr_dot])
    hist = [X]
    for k in range(150):
        X, report = plant.advance(k * h, X, u, h, np.ones(n, bool))
        assert np.all(report.code == 0)
        hist.append(X)
    H = np.stack(hist, axis=1)  # (n, nstep, 9)
    qv = H[:, :, :3]
    qv_dot = (qv[:, :-4] - 8 * qv[:, 1:-3] + 8 * qv[:, 3:-1] - qv[:, 4:]) / (
        12 * h
    )  # (n, nstep-4, 3)
    phi = qv[:, 2:-2, 2]
    lateral = -np.sin(phi) * qv_dot[..., 0] + np.cos(phi) * qv_dot[..., 1] - p.d * qv_dot[..., 2]
    assert np.max(np.abs(H[:, :, 6])) * p.d > 0.1  # the check is sensitive
    assert np.max(np.abs(lateral)) < 1e-5  # finite-difference and RK4 error only


def test_kinematics_consistent_and_wheels_roll():
    """Oracle: the rolling constraints themselves. Symbolically: every point velocity
    used by Kane's method equals the time derivative of its position, G has no lateral
    velocity (``A_v S = 0``) and both wheels' contact points are at rest."""
    dv = derive()
    for name, res in dv.kinematic_residuals.items():
        assert sm.simplify(res) == sm.zeros(3, 1), name
    assert sm.simplify(dv.G_lateral_velocity) == 0
    for name, vel in dv.contact_velocities.items():
        assert sm.simplify(vel) == sm.zeros(3, 1), name


# (d) paper vs symbolic ------------------------------------------------------------------


def test_paper_and_symbolic_coincide_for_point_platform_and_inertia_only_arm():
    """Oracle: the paper's Section 6 model (:mod:`mobman.model`). With ``d = 0``,
    ``Iw = 0``, ``mw = 0``, massless links (``m1 = m2 = 0``) and an isotropic link 2
    (``link_axial_inertia = I2``) the physical robot is exactly the paper's: ``Mbar =
    [[m0,0,0,0],[0,I0+I12,I12,0],[0,I12,I12,0],[0,0,0,I2]]``, zero bias, at any state."""
    p = TABLE1_NOMINAL.replace(d=0.0, Iw=0.0, m1=0.0, m2=0.0, I1=1.3, I2=0.7)
    q, nu, qr_dot = random_states(np.random.default_rng(7), 100)
    cmp = compare_with_paper(
        q, nu, qr_dot, p, geometry_assumptions={"mw": 0.0, "link_axial_inertia": 0.7}
    )
    np.testing.assert_allclose(cmp.dMbar, 0.0, atol=1e-12)
    np.testing.assert_allclose(cmp.dbias, 0.0, atol=1e-12)
    assert abs(cmp.Mbar_symbolic[0, 1, 2] - 2.0) < 1e-12  # I12 = 1.3 + 0.7


def test_paper_and_symbolic_differ_by_rolling_wheel_terms_at_d_zero():
    """Oracle: the paper's model plus the closed-form rolling-wheel kinetic energy
    ``Iw ((v + R omega)^2 + (v - R omega)^2) / (2 r^2) + (Iw/2 + mw R^2) omega^2``:
    at ``d = 0`` the paper's lateral wheel term ``b`` is removed by the constraint, and
    the only differences are ``+2 Iw / r^2`` on ``[v, v]`` and ``+Iw + 2 mw R^2`` on
    ``[omega, omega]``; the biases agree."""
    p = TABLE1_NOMINAL.replace(d=0.0, m1=0.0, m2=0.0)
    mw = 1.5
    q, nu, qr_dot = random_states(np.random.default_rng(8), 50)
    cmp = compare_with_paper(
        q, nu, qr_dot, p, geometry_assumptions={"mw": mw, "link_axial_inertia": p.I2}
    )
    expected = np.diag([2 * p.Iw / p.r**2, p.Iw + 2 * mw * p.R**2, 0.0, 0.0])
    np.testing.assert_allclose(cmp.dMbar, np.broadcast_to(expected, (50, 4, 4)), atol=1e-12)
    np.testing.assert_allclose(cmp.dbias, 0.0, atol=1e-10)


def test_platform_alone_is_textbook_differential_drive():
    """Oracle: a differential-drive platform with its centre of mass on the axle and
    massless arm: ``Mbar = diag(m0 + 2 Iw/r^2, I0 + Iw + 2 mw R^2 + 2 Iw R^2/r^2)``
    and zero bias, whatever ``d`` is (the paper's model, with m0 at C, is not)."""
    p = TABLE1_NOMINAL.replace(m1=0.0, m2=0.0, I1=0.0, I2=0.0)
    mw = 1.0
    q, nu, qr_dot = random_states(np.random.default_rng(9), 50)
    cmp = compare_with_paper(
        q, nu, qr_dot, p, geometry_assumptions={"mw": mw, "link_axial_inertia": 0.0}
    )
    b = 2 * p.Iw / p.r**2
    expected = np.diag([p.m0 + b, p.I0 + p.Iw + 2 * mw * p.R**2 + b * p.R**2])
    np.testing.assert_allclose(
        cmp.Mbar_symbolic[:, :2, :2], np.broadcast_to(expected, (50, 2, 2)), rtol=1e-13
    )
    np.testing.assert_allclose(cmp.bias_symbolic[:, :2], 0.0, atol=1e-10)
    np.testing.assert_allclose(cmp.Mbar_symbolic[:, 2:, :], 0.0, atol=1e-14)
    # the paper's differs already in [omega, omega] by (m0 + b) d^2 (m0 put at C)
    np.testing.assert_allclose(
        cmp.dMbar[:, 1, 1], -(p.m0 + b) * p.d**2 + p.Iw + 2 * mw * p.R**2, rtol=1e-12
    )


def test_compare_with_paper_table_at_rest():
    """Oracle: the closed-form entries at ``q = 0`` with Table 1 nominal values:
    ``Mbar[v, v] = m0 + m1 + m2 + 2 Iw/r^2 = 450`` (paper 50), ``Mbar[theta2, theta2] =
    I2 + m2 l2^2 = 3.56`` (paper 1)."""
    z = np.zeros((1, 5))
    cmp = compare_with_paper(z, np.zeros((1, 2)), np.zeros((1, 2)), TABLE1_NOMINAL)
    assert cmp.Mbar_symbolic[0, 0, 0] == pytest.approx(450.0)
    assert cmp.Mbar_paper[0, 0, 0] == pytest.approx(50.0)
    assert cmp.Mbar_symbolic[0, 3, 3] == pytest.approx(3.56)
    table = cmp.table()
    assert "M[v,v]" in table and "450.0000" in table and "h[theta2]" in table


# (e) input map --------------------------------------------------------------------------


def test_generalised_inputs_are_paper_STB_and_identity():
    """Oracle: the paper's ``S^T B = (1/r) [[1, 1], [R, -R]]`` on the wheels, identity on
    the joints, and ``-S^T tau_d1``, ``-tau_d2`` for the disturbances (Eqs. 8, 10)."""
    dv = derive()
    r, R, d = dv.params["r"], dv.params["R"], dv.params["d"]
    phi = dv.q[2]
    expected_B = sm.Matrix(
        [[1 / r, 1 / r, 0, 0], [R / r, -R / r, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]
    )
    assert sm.simplify(dv.input_matrix - expected_B) == sm.zeros(4, 4)
    S = sm.Matrix([[sm.cos(phi), -d * sm.sin(phi)], [sm.sin(phi), d * sm.cos(phi)], [0, 1]])
    expected_D = -sm.diag(S.T, sm.eye(2))
    assert sm.simplify(dv.disturbance_matrix - expected_D) == sm.zeros(4, 5)
    # numerically against mobman.model at random states
    rng = np.random.default_rng(10)
    n = 20
    q, nu, qr_dot = random_states(rng, n)
    u, tau_d1, tau_d2 = rng.normal(size=(n, 4)), rng.normal(size=(n, 3)), rng.normal(size=(n, 2))
    p = ACTUAL(1.0)
    _, f = symbolic_reduced_dynamics(q, nu, qr_dot, u, tau_d1, tau_d2, p)
    _, f0 = symbolic_reduced_dynamics(q, nu, qr_dot, *zero_loads(n), p)
    np.testing.assert_allclose(
        f - f0, model.generalized_inputs(q, u, tau_d1, tau_d2, p), atol=1e-12
    )


# (f) gravity ----------------------------------------------------------------------------


@pytest.mark.parametrize("p", [TABLE1_NOMINAL, ACTUAL(4.0)])
def test_gravity_at_rest_is_paper_F2(p):
    """Oracle: the paper's F2 = ``[0, m2 g l2 sin theta2]``: at zero velocity the bias
    is exactly the paper's ``[0, 0, 0, m2 g l2 sin theta2]``."""
    q, _, _ = random_states(np.random.default_rng(11), 40)
    zeros = np.zeros((40, 2))
    h = bias(q, zeros, zeros, p)
    np.testing.assert_allclose(h, model.reduced_bias(q, zeros, zeros, p), atol=1e-12)
    np.testing.assert_allclose(h[:, 3], p.m2 * p.g * p.l2 * np.sin(q[:, 4]), rtol=1e-13)


def test_mast_height_does_not_enter_planar_dynamics():
    """Oracle: every vertical offset is constant (planar motion), so ``mast_height``
    cannot appear in ``Mbar`` or the forcing; only in the potential energy's constant."""
    dv = derive()
    h = dv.assumptions["mast_height"]
    assert h not in dv.mass_matrix.free_symbols | dv.forcing.free_symbols
    assert h in dv.potential_energy.free_symbols
    assert dv.kinetic_energy.free_symbols.isdisjoint({h})


# interface ------------------------------------------------------------------------------


def test_symbolic_plant_interface_and_validation():
    """Oracle: the paper plant's interface (:func:`mobman.plants.paper.paper_plant`)
    and the boundary validation rules (messages name the field and the value)."""
    plant = symbolic_plant(ACTUAL)
    assert plant.name == "symbolic" and plant.dt == 0.0025
    with pytest.raises(MobmanInputError, match=r"unknown keys \['wheel_mass'\]"):
        symbolic_plant(TABLE1_NOMINAL, geometry_assumptions={"wheel_mass": 1.0})
    with pytest.raises(
        MobmanInputError, match=r"params.m0 must exceed .* 2\*mw = 100.0 kg, got 40.0"
    ):
        symbolic_plant(TABLE1_NOMINAL, geometry_assumptions={"mw": 50.0})
    with pytest.raises(MobmanInputError, match=r"q must have shape \(nbatch, 5\), got \(5,\)"):
        symbolic_reduced_dynamics(
            np.zeros(5), np.zeros((1, 2)), np.zeros((1, 2)), *zero_loads(1), TABLE1_NOMINAL
        )
    assert set(symbolic.timings()) == {"derive", "lambdify"}


# drawing ----------------------------------------------------------------------------------


def test_drawing_uses_the_model_geometry(tmp_path):
    """Oracle: the symbolic model's potential energy, whose derivative with respect to a
    link mass is ``g`` times that link's centre-of-mass height (``dV/dm2 = g z_G2``),
    and geometry.py's text (C = G + d x_P, wheels at G -/+ R y_P). The drawing's points
    must agree; the PNG must be written."""
    from mobman.plants.drawing import draw_robot, robot_points
    from mobman.plants.geometry import Geometry

    geom = Geometry.from_params(TABLE1_NOMINAL)
    th1, th2 = 0.6, 0.7
    pts = robot_points(geom, th1, th2)
    q = np.array([[0.0, 0.0, 0.0, th1, th2]])
    zero = np.zeros((1, 2))
    V = {
        m: kinetic_and_potential_energy(q, zero, zero, TABLE1_NOMINAL.replace(m1=m, m2=m))[1][0]
        for m in (1.0, 2.0)
    }
    # with m1 = m2 = m, dV/dm = g (z_G1 + z_G2)
    assert (V[2.0] - V[1.0]) / TABLE1_NOMINAL.g == pytest.approx(
        pts["G1"][2] + pts["G2"][2], rel=1e-12
    )
    np.testing.assert_allclose(pts["C"] - pts["G"], [geom.d, 0.0, 0.0])
    np.testing.assert_allclose(pts["wheel_left"] - pts["wheel_right"], [0.0, 2 * geom.R, 0.0])
    np.testing.assert_allclose(np.linalg.norm(pts["G2"] - pts["J2"]), geom.l2)
    path = draw_robot(geom, tmp_path / "geometry.png")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and path.stat().st_size > 50_000
