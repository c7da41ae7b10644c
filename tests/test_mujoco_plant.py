"""Tests of the MuJoCo plant (:mod:`mobman.plants.mujoco_plant`).

Each test names its oracle. The MuJoCo tests are skipped only when ``mujoco`` cannot be
imported (CI installs it); the install-hint test runs always.
"""

from __future__ import annotations

import math
import sys

import numpy as np
import pytest

from mobman import model
from mobman.disturbances import paper_disturbance
from mobman.errors import MissingExtraError, MobmanInputError
from mobman.params import ParameterSchedule, RobotParams, Sinusoid, table1_actual
from mobman.plants.base import Failure, Plant

# Table 1's actual constants (m2, I0, I2 at their means): an asymmetric, heavy-armed robot.
P_ACTUAL = RobotParams(m0=50.0, m1=8.0, m2=2.0, l1=1.2, l2=1.2, I0=2.0, I2=1.0)
PERIOD = 0.01  # s, the paper's control period
X0 = np.array([[3.0, 1.0, 0.3, 0.5, 0.5, 0.2, 0.1, 0.0, 0.0]])


@pytest.fixture(scope="module")
def mj():
    """The MuJoCo plant module (skips the test when mujoco is not importable)."""
    pytest.importorskip("mujoco")
    from mobman.plants import mujoco_plant

    return mujoco_plant


def open_loop_torques(t: float) -> np.ndarray:
    """A smooth, moderate open-loop input ``[tau_right, tau_left, tau_1, tau_2]`` (N m):
    the platform accelerates to ~1.4 m/s and turns at up to ~2 rad/s, the arm swings."""
    return np.array(
        [20 * np.sin(2 * t) + 10, 15 * np.cos(1.5 * t) + 10, 30 * np.sin(t), 20 * np.cos(2 * t)]
    )


def run_pair(plant_a, plant_b, x0, t0, duration):
    """Advance both plants with the same held torques; canonical trajectories ``(nstep, 9)``
    and the MuJoCo reports."""
    Xa, Xb = plant_a.initial_state(x0), plant_b.initial_state(x0)
    active = np.ones(x0.shape[0], bool)
    xa, xb, reports = [], [], []
    for k in range(round(duration / PERIOD)):
        t = t0 + k * PERIOD
        u = open_loop_torques(t)[None]
        Xa, rep = plant_a.advance(t, Xa, u, PERIOD, active)
        Xb, _ = plant_b.advance(t, Xb, u, PERIOD, active)
        assert rep.code[0] == Failure.OK, rep.detail
        xa.append(plant_a.measure(Xa)[0])
        xb.append(plant_b.measure(Xb)[0])
        reports.append(rep)
    return np.array(xa), np.array(xb), reports, Xa


# ---- (a) the model ------------------------------------------------------------------------


def random_poses(mj, m, d, p, seed: int, n: int):
    """Yield ``n`` random canonical states at rest, with ``d`` posed there (kinematics and
    com positions computed)."""
    import mujoco

    rng = np.random.default_rng(seed)
    for _ in range(n):
        x = np.concatenate([rng.uniform(-2, 2, 2), rng.uniform(-4, 4, 3), np.zeros(4)])[None]
        d.qpos[:] = mj.mujoco_from_canonical(x, p)[0, :11]
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        yield x, rng


def test_mjcf_inertials_match_geometry(mj):
    """Oracle: the body table of :mod:`mobman.plants.geometry` (masses, COM positions,
    inertias written out by hand), total mass ``m0 + m1 + m2``, and textbook entries of
    the reduced mass matrix at rest: ``Mbar[v, v] = m0 + m1 + m2 + 2 Iw / r^2`` (rolling
    wheels) and ``Mbar[theta2, theta2] = I2 + m2 l2^2`` (pendulum about its pivot)."""
    import mujoco

    p, ax, mw = P_ACTUAL, 1e-3, 1.0
    m = mujoco.MjModel.from_xml_string(mj.build_mjcf(p))
    expected = {
        "chassis": (p.m0 - 2 * mw, [0, 0, 0], [p.I0 / 2, p.I0 / 2, p.I0]),
        "wheel_right": (mw, [0, 0, 0], [p.Iw / 2, p.Iw, p.Iw / 2]),
        "wheel_left": (mw, [0, 0, 0], [p.Iw / 2, p.Iw, p.Iw / 2]),
        "link1": (p.m1, [p.l1 / 2, 0, 0], [ax, p.I1, p.I1]),
        "link2": (p.m2, [0, 0, -p.l2], [p.I2, p.I2, ax]),
    }
    for body, (mass, ipos, inertia) in expected.items():
        b = m.body(body)
        assert b.mass[0] == pytest.approx(mass, rel=1e-12)
        np.testing.assert_allclose(b.ipos, ipos, atol=1e-12)
        np.testing.assert_allclose(b.inertia, inertia, rtol=1e-12)
        np.testing.assert_allclose(b.iquat, [1, 0, 0, 0], atol=1e-12)  # principal axes = body axes
    assert mujoco.mj_getTotalmass(m) == pytest.approx(p.m0 + p.m1 + p.m2, rel=1e-12)
    np.testing.assert_allclose(m.body("wheel_right").pos, [0, -p.R, 0])  # right wheel at -R y_P
    np.testing.assert_allclose(
        m.body("link1").pos, [p.d, 0, 1.6 - p.r]
    )  # joint 1 at C, mast_height
    assert m.opt.timestep == mj.DEFAULT_TIMESTEP and m.opt.gravity[2] == -p.g

    Mbar, h = mj.reduced_mass_and_bias(p, np.zeros(5), np.zeros(2), np.zeros(2))
    assert Mbar[0, 0] == pytest.approx(p.m0 + p.m1 + p.m2 + 2 * p.Iw / p.r**2, rel=1e-12)
    assert Mbar[3, 3] == pytest.approx(p.I2 + p.m2 * p.l2**2, rel=1e-12)
    np.testing.assert_allclose(h, 0.0, atol=1e-9)  # at rest, hanging: no bias


def test_link2_sign_and_wheel_torque_sign(mj):
    """Oracle: geometry.py's sign conventions — theta2 > 0 swings link 2's COM outwards
    and up; the paper's B: a positive right-wheel torque gives a forward force
    ``tau / r`` and the yaw moment ``+R tau / r`` (mobman.model.reduced_wheel_torques)."""
    import mujoco

    p = P_ACTUAL
    m = mj.build_model(p)
    d = mujoco.MjData(m)
    d.qpos[:] = mj.mujoco_from_canonical(np.array([[0, 0, 0, 0, 0.3, 0, 0, 0, 0]]), p)[0, :11]
    mujoco.mj_kinematics(m, d)
    com = d.xipos[m.body("link2").id]
    C_top = np.array([0.0, 0.0, 1.6])  # the canonical (x, y) = (0, 0) is C
    np.testing.assert_allclose(
        com - C_top, [p.l1 + p.l2 * math.sin(0.3), 0, -p.l2 * math.cos(0.3)], atol=1e-12
    )

    G = mj.rolling_basis(np.zeros(1), p)[0]
    actuator_to_qfrc = np.zeros((4, 10))
    actuator_to_qfrc[[0, 1, 2, 3], [6, 7, 8, 9]] = 1.0  # motors, gear 1
    u = np.array([[2.0, 0.0, 0.0, 0.0]])
    reduced = G.T @ (actuator_to_qfrc.T @ u[0])
    np.testing.assert_allclose(reduced[:2], model.reduced_wheel_torques(u[:, :2], p)[0], rtol=1e-12)


def test_rolling_basis_gives_zero_contact_velocity(mj):
    """Oracle: rolling without slipping — with ``qvel = G w`` the material points of both
    wheels at the ground have zero velocity (MuJoCo's point Jacobian ``mj_jac``), and G
    moves along x_P only (``A_v S = 0``)."""
    import mujoco

    p = P_ACTUAL
    m = mj.build_model(p)
    d = mujoco.MjData(m)
    for x, _ in random_poses(mj, m, d, p, seed=3, n=5):
        G = mj.rolling_basis(x[:, 2], p)[0]
        for body in ("wheel_right", "wheel_left"):
            point = d.xpos[m.body(body).id] - np.array([0, 0, p.r])
            jacp = np.zeros((3, 10))
            mujoco.mj_jac(m, d, jacp, None, point, m.body(body).id)
            np.testing.assert_allclose(jacp @ G, 0.0, atol=1e-12)
        yP = np.array([-math.sin(x[0, 2]), math.cos(x[0, 2]), 0.0])
        np.testing.assert_allclose(yP @ G[0:3], 0.0, atol=1e-15)


def test_rolling_basis_dot_matches_finite_difference(mj):
    """Oracle: central finite differences of ``G(phi(t)) w`` along ``phi_dot = omega``
    (the ``G_dot w`` term of the reduced bias)."""
    p = P_ACTUAL
    rng = np.random.default_rng(4)
    phi = rng.uniform(-4, 4, 6)
    w = rng.normal(size=(6, 4))
    eps = 1e-6
    Gp = mj.rolling_basis(phi + eps * w[:, 1], p)
    Gm = mj.rolling_basis(phi - eps * w[:, 1], p)
    fd = np.einsum("nij,nj->ni", (Gp - Gm) / (2 * eps), w)
    np.testing.assert_allclose(mj.rolling_basis_dot_w(phi, w), fd, atol=1e-8)


# ---- (b) symbolic vs MuJoCo: reduced mass matrix and bias -------------------------------


@pytest.mark.parametrize(
    "assumptions",
    [None, {"mw": 3.0, "link_axial_inertia": 0.05, "mast_height": 2.0, "caster_reach": 2.0}],
)
def test_reduced_mass_and_bias_match_symbolic(mj, assumptions):
    """Oracle: the independent Kane's-method derivation
    (:func:`mobman.plants.symbolic.symbolic_reduced_dynamics`, bias ``h = -f`` at zero
    input and disturbance) at 8 seeded random states, relative error < 1e-9 (measured
    ~1e-15), for the default and for non-default geometry assumptions."""
    from mobman.plants.symbolic import symbolic_reduced_dynamics

    rng = np.random.default_rng(0)
    n = 8
    q = np.column_stack([rng.uniform(-3, 3, (n, 2)), rng.uniform(-np.pi, np.pi, (n, 3))])
    nu = rng.uniform(-1.5, 1.5, (n, 2))
    qr_dot = rng.uniform(-2, 2, (n, 2))
    p = P_ACTUAL.replace(m2=np.full(n, 2.0) + rng.uniform(0, 1, n))  # a batch of parameters
    Mbar, h = mj.reduced_mass_and_bias(p, q, nu, qr_dot, geometry_assumptions=assumptions)
    Ms, fs = symbolic_reduced_dynamics(
        q,
        nu,
        qr_dot,
        np.zeros((n, 4)),
        np.zeros(3),
        np.zeros(2),
        p,
        geometry_assumptions=assumptions,
    )
    scale_M = np.abs(Ms).max(axis=(1, 2), keepdims=True)
    scale_h = np.abs(fs).max(axis=1, keepdims=True)
    assert np.max(np.abs(Mbar - Ms) / scale_M) < 1e-9
    assert np.max(np.abs(h + fs) / scale_h) < 1e-9
    # the G_dot w term matters: without it the bias is off by about m v omega
    import mujoco

    m = mj.build_model(mj._sample_params(p, 0, n), geometry_assumptions=assumptions)
    d = mujoco.MjData(m)
    X = mj.mujoco_from_canonical(np.concatenate([q, nu, qr_dot], axis=1)[:1], p)
    d.qpos[:], d.qvel[:] = X[0, :11], X[0, 11:21]
    mujoco.mj_forward(m, d)
    h_without = mj.rolling_basis(q[:1, 2], p)[0].T @ d.qfrc_bias
    assert np.max(np.abs(h_without + fs[0]) / scale_h[0]) > 1e-2


def test_disturbance_wrench_is_the_generalised_force(mj):
    """Oracle: MuJoCo's ``mj_applyFT`` of the force ``-tau_d1[:2]`` and torque
    ``-tau_d1[2] z`` at the point C, and the paper's reduced disturbance ``-S^T tau_d1``
    (Eq. 8) after projection onto the rolling motions."""
    import mujoco

    p = P_ACTUAL
    m = mj.build_model(p)
    d = mujoco.MjData(m)
    for x, rng in random_poses(mj, m, d, p, seed=5, n=4):
        tau_d1 = rng.normal(size=3)
        wrench = np.array(mj.disturbance_wrench(d.qpos[3:7], p.d, tau_d1))
        q_plant, q_oracle = np.zeros(10), np.zeros(10)
        mujoco.mj_applyFT(m, d, wrench[:3], wrench[3:], d.xipos[1], 1, q_plant)
        C = d.xipos[1] + p.d * np.array([math.cos(x[0, 2]), math.sin(x[0, 2]), 0.0])
        mujoco.mj_applyFT(
            m, d, np.r_[-tau_d1[:2], 0.0], np.array([0, 0, -tau_d1[2]]), C, 1, q_oracle
        )
        np.testing.assert_allclose(q_plant, q_oracle, atol=1e-12)
        G = mj.rolling_basis(x[:, 2], p)[0]
        np.testing.assert_allclose(
            G.T[:2] @ q_plant, -model.S(x[:, 2], p)[0].T @ tau_d1, atol=1e-12
        )


# ---- (c), (d) trajectories, slip, tilt --------------------------------------------------


@pytest.fixture(scope="module")
def constant_params_run(mj):
    """3 s of open-loop torques from X0: MuJoCo (RK4, 1 ms) and the symbolic plant (RK4, 1 ms)."""
    from mobman.plants.symbolic import symbolic_plant

    mjp = mj.MujocoPlant(P_ACTUAL, record_substeps=True)
    return run_pair(mjp, symbolic_plant(P_ACTUAL, dt=0.001), X0, 0.0, 3.0) + (mjp,)


def test_open_loop_trajectory_matches_symbolic(constant_params_run):
    """Oracle: the symbolic (Kane) plant integrated with RK4 under the same held torques.
    Stated tolerances over 3 s (measured max deviations in brackets): positions 1.5e-3 m
    (7e-4), angles 3e-3 rad (1.5e-3), speeds 2.5e-3 m/s (7e-4), rates 6e-3 rad/s (2.7e-3).
    The remaining deviation comes from the contact creep (see test_slip...) and RK4 with
    held contact forces."""
    xa, xb, _, _, _ = constant_params_run
    err = np.max(np.abs(xa - xb), axis=0)
    tol = np.array([1.5e-3, 1.5e-3, 3e-3, 3e-3, 3e-3, 2.5e-3, 6e-3, 6e-3, 6e-3])
    assert np.all(err < tol), f"max deviation {err} exceeds {tol}"
    assert np.max(np.abs(xb[:, 5])) > 1.0 and np.max(np.abs(xb[:, 6])) > 1.5  # a real manoeuvre


def test_slip_small_and_chassis_flat(mj, constant_params_run):
    """Oracle: the nonholonomic constraint ``A_v q_v_dot = 0`` and a flat chassis (the
    casters). In the manoeuvre above (lateral acceleration up to ~3 m/s^2) the lateral
    slip of G stays below 4e-3 m/s (measured 3.2e-3, the soft-contact creep
    ``~ v omega * timeconst / 2``), wheel slip below 1e-3 m/s (5e-4), tilt below 1e-5 rad
    (1.6e-6). The per-step report agrees with :func:`slip_and_tilt` of the final state."""
    _, _, reports, X_end, plant = constant_params_run
    lat = max(r.max_lateral_slip[0] for r in reports)
    wheel = max(r.max_wheel_slip[0] for r in reports)
    tilt = max(r.max_tilt[0] for r in reports)
    assert lat < 4e-3 and wheel < 1e-3 and tilt < 1e-5, (lat, wheel, tilt)
    diag = plant.slip_and_tilt(X_end)
    last = reports[-1].substeps[0, -1]
    np.testing.assert_allclose(
        [diag.lateral_slip[0], diag.wheel_slip_right[0], diag.wheel_slip_left[0], diag.tilt[0]],
        last[1:],
        rtol=1e-9,
        atol=1e-12,
    )


def test_time_varying_params_and_disturbance_match_symbolic(mj):
    """Oracle: the symbolic plant with the same Table 1 actual schedule (m2, I0, I2 varying;
    MuJoCo rewrites body masses/inertias every physics step) and the paper's disturbance,
    2 s from t = 1 s. Stated tolerance: 5e-3 on every canonical coordinate (measured
    max ~2e-3)."""
    from mobman.plants.symbolic import symbolic_plant

    sched, dist = table1_actual(), paper_disturbance()
    xa, xb, reports, _ = run_pair(
        mj.MujocoPlant(sched, dist), symbolic_plant(sched, dist, dt=0.001), X0, 1.0, 2.0
    )
    err = np.max(np.abs(xa - xb), axis=0)
    assert np.all(err < 5e-3), err
    assert max(r.max_lateral_slip[0] for r in reports) < 4e-3


def test_starts_at_rest_on_the_ground(mj):
    """Oracle: static equilibrium — standing with the arm hanging and no torque, the robot
    does not move (the contacts start exactly touching; no settling)."""
    plant = mj.MujocoPlant(P_ACTUAL)
    x0 = np.array([[1.0, -2.0, 2.5, 0.4, 0.0, 0, 0, 0, 0]])
    X = plant.initial_state(x0)
    for k in range(50):
        X, rep = plant.advance(k * PERIOD, X, np.zeros((1, 4)), PERIOD, np.ones(1, bool))
        assert rep.code[0] == Failure.OK
    np.testing.assert_allclose(plant.measure(X), x0, atol=1e-5)
    assert abs(X[0, 2] - P_ACTUAL.r) < 1e-5  # axle height: sinks by less than 10 um


def test_canonical_round_trip_and_heading_unwrap(mj):
    """Oracle: identity — ``measure(initial_state(x0)) == x0`` including headings beyond
    pi, rolling wheel speeds ``(v +/- R omega) / r`` (geometry.py); and the heading stays
    continuous through +pi while spinning on the spot (``phi(t) ~ phi0 + omega t``)."""
    p = P_ACTUAL
    plant = mj.MujocoPlant(p)
    x0 = np.array(
        [[1.0, 2.0, 7.0, -4.0, 0.3, 0.4, -0.2, 0.1, -0.3], [0, 0, -3.5, 0, 0, 0, 0.0, 0, 0]]
    )
    X = plant.initial_state(x0)
    np.testing.assert_allclose(plant.measure(X), x0, atol=1e-12)
    np.testing.assert_allclose(X[0, 17:19], [(0.4 - p.R * 0.2) / p.r, (0.4 + p.R * 0.2) / p.r])
    spin = plant.initial_state(np.array([[0, 0, 3.0, 0, 0, 0, 1.0, 0, 0]]))
    for k in range(40):  # phi 3.0 -> ~3.4 > pi
        spin, _ = plant.advance(k * PERIOD, spin, np.zeros((1, 4)), PERIOD, np.ones(1, bool))
    phi = plant.measure(spin)[0, 2]
    assert 3.2 < phi < 3.5


# ---- failures as data, batch ------------------------------------------------------------


def test_nonpositive_mass_from_schedule_is_reported_with_time(mj):
    """Oracle: the closed form of Table 1's actual I2 = 1 + sin(t/2) and m2 = 2 + 2 sin(t/2),
    which reach 0 at t = 3 pi: the sample stops with SINGULAR_MASS_MATRIX within 3 ms of
    3 pi, keeps a finite last good state, and nothing raises."""
    plant = mj.MujocoPlant(table1_actual())
    X = plant.initial_state(np.array([[0, 0, 0, 0.5, 0.5, 0, 0, 0, 0]]))
    active = np.ones(1, bool)
    failures = []
    for k in range(10):
        t = 9.38 + k * PERIOD
        X, rep = plant.advance(t, X, np.zeros((1, 4)), PERIOD, active)
        if rep.code[0] != Failure.OK:
            failures.append((rep.code[0], rep.time[0], rep.detail[0]))
            active[:] = False
    assert len(failures) == 1
    code, when, detail = failures[0]
    assert code == Failure.SINGULAR_MASS_MATRIX
    assert abs(when - 3 * math.pi) < 3e-3
    assert "I2" in detail and "3 pi" in detail and f"t = {when:.4f} s" in detail
    assert np.all(np.isfinite(X))
    # with a floor (the named resolution) the same window runs through
    floored = mj.MujocoPlant(table1_actual(floors={"m2": 0.1, "I2": 0.05}))
    Xf = floored.initial_state(np.array([[0, 0, 0, 0.5, 0.5, 0, 0, 0, 0]]))
    for k in range(10):
        Xf, rep = floored.advance(9.38 + k * PERIOD, Xf, np.zeros((1, 4)), PERIOD, np.ones(1, bool))
        assert rep.code[0] == Failure.OK


def test_batch_equals_single_runs_and_failures_stay_per_sample(mj, monkeypatch, tmp_path):
    """Oracle: naive single-sample runs, bit for bit. A batch of 4 with per-sample
    parameters: sample 1 gets a NaN torque (NON_FINITE at t0, caught before MuJoCo),
    sample 3 a huge one (MuJoCo's bad-ctrl warning: PLANT_ERROR after the first physics
    step); both keep their start state, and samples 0 and 2 equal their solo runs."""
    monkeypatch.chdir(tmp_path)  # MuJoCo writes MUJOCO_LOG.TXT on a warning
    assert isinstance(mj.MujocoPlant(P_ACTUAL), Plant)
    p = P_ACTUAL.replace(m1=np.array([8.0, 6.0, 4.0, 5.0]))
    x0 = np.repeat(X0, 4, axis=0)
    u = np.array([[10.0, 5, 1, 2], [np.nan, 0, 0, 0], [3.0, 8, -2, 1], [0, 0, 0, 1e12]])
    batch = mj.MujocoPlant(p)
    X = batch.initial_state(x0)
    X_start = X.copy()
    for k in range(5):
        active = np.array([True, k == 0, True, k == 0])
        X, rep = batch.advance(k * PERIOD, X, u, PERIOD, active)
        if k == 0:
            assert list(rep.code) == [
                Failure.OK,
                Failure.NON_FINITE,
                Failure.OK,
                Failure.PLANT_ERROR,
            ]
            assert "non-finite input torque" in rep.detail[1] and rep.time[1] == 0.0
            assert "mjWARN_BADCTRL" in rep.detail[3] and rep.time[3] == pytest.approx(0.001)
    np.testing.assert_array_equal(X[[1, 3]], X_start[[1, 3]])
    for i in (0, 2):
        solo = mj.MujocoPlant(P_ACTUAL.replace(m1=float(p.m1[i])))
        Xs = solo.initial_state(x0[i : i + 1])
        for k in range(5):
            Xs, _ = solo.advance(k * PERIOD, Xs, u[i : i + 1], PERIOD, np.ones(1, bool))
        np.testing.assert_array_equal(X[i], Xs[0])


def test_input_validation_messages(mj):
    """Oracle: the messages name the argument, the expectation and the value."""
    with pytest.raises(MobmanInputError, match="must be a whole multiple of the MuJoCo timestep"):
        plant = mj.MujocoPlant(P_ACTUAL, timestep=0.003)
        plant.advance(0.0, plant.initial_state(X0), np.zeros((1, 4)), PERIOD, np.ones(1, bool))
    with pytest.raises(MobmanInputError, match=r"integrator must be one of .* got 'rk4'"):
        mj.MujocoPlant(P_ACTUAL, integrator="rk4")
    with pytest.raises(MobmanInputError, match=r"cannot vary \['l2'\] in time"):
        mj.MujocoPlant(ParameterSchedule(base=P_ACTUAL, varying={"l2": Sinusoid(1.0, 0.1, 1.0)}))
    with pytest.raises(MobmanInputError, match=r"unknown keys \['mast'\]"):
        mj.build_mjcf(P_ACTUAL, geometry_assumptions={"mast": 1.0})
    with pytest.raises(MobmanInputError, match="triangle inequality"):
        mj.build_mjcf(P_ACTUAL.replace(I2=1e-4))


# ---- (f) install hint ---------------------------------------------------------------------


def test_missing_mujoco_gives_install_hint(monkeypatch):
    """Oracle: the documented install hint (``pip install 'mobman[mujoco]'``) when the
    import of mujoco fails (simulated by a None entry in sys.modules)."""
    monkeypatch.setitem(sys.modules, "mujoco", None)
    from mobman.plants import mujoco_plant

    with pytest.raises(MissingExtraError, match=r"pip install 'mobman\[mujoco\]'"):
        mujoco_plant.MujocoPlant(P_ACTUAL)
    with pytest.raises(
        MissingExtraError, match="The MuJoCo plant needs the optional package 'mujoco'"
    ):
        mujoco_plant.build_model(P_ACTUAL)
