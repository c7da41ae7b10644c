"""Tests of the smooth adaptive law (src/mobman/controllers/smooth_adaptive.py).

Each test names its oracle: the Lyapunov inequality of docs/smooth_adaptive.md along
simulated trajectories, mobman.stability's sampled joint loop, the Routh bound of the
continuous loop, closed-form properties of the robust term and the projection, and the
published numbers of the paper's three controllers (README "Results").
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import mobman
import mobman.controllers.smooth_adaptive as sa
from mobman.controllers.gains import PAPER_GAINS
from mobman.disturbances import SinusoidalDisturbance
from mobman.errors import MobmanInputError
from mobman.params import TABLE1_NOMINAL, ParameterSchedule
from mobman.plants import make_plant
from mobman.registry import CONTROLLERS
from mobman.stability import critical_inertia, joint_loop_matrix


def _run_continuous(actual, disturbance, params, horizon=6.0):
    """Run the law in continuous mode (controller at every RK4 stage, 1 ms) and return
    the result, the reference and the recorded V ingredients."""
    sc = mobman.paper_scenario()
    plant = make_plant("paper", ParameterSchedule(actual), disturbance, dt=0.001)
    ctrl = sa.smooth_adaptive_controller(TABLE1_NOMINAL, params)
    ref = sc.reference()
    res = mobman.simulate(
        plant,
        ctrl,
        ref,
        sc.x0(),
        horizon=horizon,
        control_period=0.01,
        mode="continuous",
        record="full",
        backend="numpy",
    )
    assert res.success[0], res.message[0]
    return res, ref


def _V_and_dissipation(res, ref, params, actual, delta_true, p_true):
    n = res.t.size
    V = np.empty(n)
    wKw = np.empty(n)
    K = np.concatenate([params.kappa1, params.kappa2])
    for i, t in enumerate(res.t):
        x = res.x[:, i]
        s = res.controller_state[:, i]
        V[i] = sa.lyapunov(x, ref(float(t)), s, TABLE1_NOMINAL, params, actual, delta_true, p_true)[
            0
        ]
        w = np.concatenate([res.signals["z"][0, i], -res.signals["r"][0, i]])
        wKw[i] = float(np.sum(K * w * w))
    return V, wKw


def test_V_decreases_with_constant_remainders():
    """Oracle: docs/smooth_adaptive.md, case (a). Constant remainders inside the boxes
    (the nominal model except the gravity coefficient, l2 = 1.2 m instead of 0.8 m, and a
    constant disturbance moment on the heading and the joints) give
    V_dot = -w^T K w - sum rho s^2/(|s| + eta) <= 0: V never increases (beyond the
    integration error) and w goes to zero."""
    params = sa.SmoothAdaptiveParams()
    actual = TABLE1_NOMINAL.replace(l2=1.2)
    offset = np.array([0.0, 0.0, 2.0, 1.0, -1.5])  # tau_d on [x, y, phi, theta1, theta2]
    dist = SinusoidalDisturbance(
        amplitude=np.zeros(5), omega=np.zeros(5), phase=np.zeros(5), offset=offset
    )
    res, ref = _run_continuous(actual, dist, params)
    # the remainders the estimates converge to: delta1 = -S^T tau_d1 (moment: -tau_d[phi]),
    # delta2 = tau_d2
    delta_true = np.array([0.0, -offset[2], offset[3], offset[4]])
    p_true = float(actual.m2 * actual.g * actual.l2)
    V, wKw = _V_and_dissipation(res, ref, params, actual, delta_true, p_true)
    dV = np.diff(V)
    assert np.all(dV <= 1e-6 * V[:-1] + 1e-9), f"V increased by up to {dV.max():.3g} J"
    assert V[-1] < 1e-3 * V[0]
    # w -> 0 (the estimates need not reach the true values: that takes persistent excitation)
    assert wKw[-1] < 1e-6 * wKw[0]


def test_V_decreases_outside_the_residual_set():
    """Oracle: docs/smooth_adaptive.md, case (b). The paper's time-varying disturbance on
    the nominal plant, each reduced channel bounded by rho: V_dot <= -w^T K w + sum rho eta,
    so V decreases wherever w^T K w exceeds sum rho eta (checked on every recorded step
    whose two ends lie outside that set, with V built from delta = 0, p = p_nom)."""
    params = sa.SmoothAdaptiveParams()
    actual = TABLE1_NOMINAL
    sc = mobman.paper_scenario()
    res, ref = _run_continuous(actual, sc.disturbance(), params)
    V, wKw = _V_and_dissipation(
        res, ref, params, actual, np.zeros(4), float(actual.m2 * actual.g * actual.l2)
    )
    budget = float(np.sum(params.rho1 * params.eta1) + np.sum(params.rho2 * params.eta2))
    outside = (wKw[:-1] > budget) & (wKw[1:] > budget)
    assert outside.sum() > 50  # the check is not vacuous: the transient lies outside
    dV = np.diff(V)
    assert np.all(dV[outside] < 0), (
        f"V increased outside the residual set at t = {res.t[:-1][outside][dV[outside] >= 0]}"
    )
    # and the trajectory ends inside the residual set
    assert wKw[-1] <= budget


def test_joint_loop_matrix_reduces_to_mobman_stability():
    """Oracle: mobman.stability.joint_loop_matrix (the PD loop) is the top-left block
    when the integral rate is zero."""
    A = sa.joint_loop_matrix_pi(0.9, 750.0, 155.0, 0.0, 0.01, 5.0)
    np.testing.assert_allclose(
        A[:2, :2], joint_loop_matrix(0.9, 750.0, 155.0, 0.01), rtol=0, atol=1e-15
    )


def test_stable_range_low_edge_is_the_papers_critical_inertia():
    """Oracle: mobman.stability.critical_inertia (0.775 kg m^2 for the paper's joint 2)
    for the same PD gains (no robust slope, no integral rate)."""
    params = sa.SmoothAdaptiveParams(
        k=(5.0, 5.0), kappa2=(150.0, 150.0), rho2=(0.0, 0.0), gamma2=(0.0, 0.0)
    )
    low, high = sa.stable_inertia_range(params, 0.01)
    assert low == pytest.approx(critical_inertia(150.0, 5.0, 1.0, 0.01), rel=1e-6)
    assert high == math.inf


def test_stable_range_high_edge_matches_routh():
    """Oracle: the continuous loop J s^3 + Kd s^2 + (Kp + Ki) s + Ki k is stable for
    J < Kd (Kp + Ki) / (Ki k) (Routh); a fast sampling approaches it."""
    params = sa.SmoothAdaptiveParams()
    Kp, Kd, Ki, k = sa.joint_gains(params)
    _, high = sa.stable_inertia_range(params, 1e-5)
    assert high == pytest.approx(Kd * (Kp + Ki) / (Ki * k), rel=1e-2)


def test_default_gains_pass_the_sampled_loop_check():
    """Oracle: the ranges of the paper's uncertainty. The default joint-2 loop at 100 Hz
    is stable for every actual I2 of the campaign (floors 0.7 to 1 kg m^2, I2 up to
    2.2 kg m^2) and joint 1 for I1 + I2 in [1.6, 3.3]; the platform loops converge
    without sign alternation (one-step factor below 1) for the nominal masses."""
    chk = sa.sampled_loop_check(sa.SmoothAdaptiveParams())
    assert chk["J2_low"] < 0.7 and chk["J2_high"] > 2.2
    assert chk["J1_low"] < 1.6 and chk["J1_high"] > 3.3
    assert chk["g_v"] < 1 and chk["g_omega"] < 1
    assert chk["J2_critical_paper"] == pytest.approx(0.775, abs=1e-3)


def test_robust_term_properties():
    """Oracle: closed form. |phi| < rho, slope rho/eta at 0, and s (d - phi) <= rho eta
    for every |d| <= rho (the inequality of the Lyapunov step), on seeded random values."""
    rng = np.random.default_rng(10)
    rho, eta = np.array([40.0, 20.0]), np.array([0.02, 0.5])
    for _ in range(20):
        s = rng.normal(scale=rng.choice([1e-3, 1e-1, 10.0]), size=(50, 2))
        d = rng.uniform(-1.0, 1.0, size=(50, 2)) * rho
        phi = sa.robust_term(s, rho, eta)
        assert np.all(np.abs(phi) < rho)
        assert np.all(s * (d - phi) <= rho * eta + 1e-12)
    h = 1e-9
    np.testing.assert_allclose(
        sa.robust_term(np.full((1, 2), h), rho, eta)[0] / h, rho / eta, rtol=1e-6
    )


def test_projection_keeps_the_box_and_never_moves_away():
    """Oracle: the Euclidean projection onto a box is non-expansive: one projected step
    stays in the box and is never farther from any point of the box than the raw step."""
    rng = np.random.default_rng(11)
    low, high, T = -np.array([2.0, 5.0]), np.array([2.0, 5.0]), 0.01
    for _ in range(20):
        value = rng.uniform(-1.0, 1.0, size=(100, 2)) * high
        rate = rng.normal(scale=500.0, size=(100, 2))
        true = rng.uniform(-1.0, 1.0, size=(100, 2)) * high
        nxt = value + T * sa.project_rate(value, rate, low, high, T)
        assert np.all((nxt >= low - 1e-12) & (nxt <= high + 1e-12))
        assert np.all(np.abs(nxt - true) <= np.abs(value + T * rate - true) + 1e-12)
    inside = np.array([[0.5, -1.0]])
    np.testing.assert_array_equal(
        sa.project_rate(inside, np.array([[1.0, 2.0]]), low, high, T), [[1.0, 2.0]]
    )


def test_estimates_stay_in_their_boxes_on_the_paper_scenario():
    """Oracle: the boxes. Along the paper scenario (default variant, 20 s) every
    recorded estimate lies in its box: no drift, whatever the initial transient does."""
    sc = mobman.paper_scenario()
    P = sa.SmoothAdaptiveParams()
    res = mobman.simulate(
        sc.plant("inertia_floor"),
        sc.controller("smooth_adaptive", P),
        sc.reference(),
        sc.x0(),
        horizon=20.0,
        control_period=0.01,
        record="full",
        backend="numpy",
    )
    st = res.controller_state[0]
    assert np.all(np.abs(st[:, 0:2]) <= P.delta1_max + 1e-9)
    assert np.all(np.abs(st[:, 2:4]) <= P.delta2_max + 1e-9)
    assert np.all((st[:, 4] >= P.p_min) & (st[:, 4] <= P.p_max))
    # the default-variant targets of issue 10, against the paper's three as published in
    # README "Results" (`mobman reproduce`, same scenario): best of the three per channel
    # and 2x computed torque's torque total variation
    m = res.metrics
    best = {
        "ss_xy_rms_m": 0.000195,
        "ss_heading_rms_rad": 0.000374,
        "ss_link1_rms_rad": 0.000228,
        "ss_link2_rms_rad": 0.0101,
    }
    for key, value in best.items():
        assert m[key][0] <= value, key
    assert m["tv_torque_wheels"][0] <= 2 * 282
    assert m["tv_torque_arm"][0] <= 2 * 1860


def test_params_validation_names_the_field():
    """Oracle: the messages (pattern 5 of the style guide)."""
    with pytest.raises(
        MobmanInputError, match=r"smooth_adaptive.eta1 must be positive, got \[0.0, 0.02\]"
    ):
        sa.SmoothAdaptiveParams(eta1=(0.0, 0.02))
    with pytest.raises(MobmanInputError, match=r"smooth_adaptive.gamma1 must be >= 0"):
        sa.SmoothAdaptiveParams(gamma1=(-1.0, 1.0))
    with pytest.raises(
        MobmanInputError, match=r"smooth_adaptive.kappa1 must have shape \(2,\) or \(nbatch, 2\)"
    ):
        sa.SmoothAdaptiveParams(kappa1=(1.0, 2.0, 3.0))
    with pytest.raises(MobmanInputError, match="p_min must not exceed p_max"):
        sa.SmoothAdaptiveParams(p_min=10.0, p_max=1.0)
    with pytest.raises(MobmanInputError, match="tracking must be 'printed' or 'axle'"):
        sa.SmoothAdaptiveParams(tracking="wheel")
    with pytest.raises(MobmanInputError, match="must be numbers, got True"):
        sa.SmoothAdaptiveParams(k1=True)
    with pytest.raises(MobmanInputError, match="unknown parameter 'kappa3'"):
        sa.SmoothAdaptiveParams().replace(kappa3=1.0)


def test_registration_and_campaign_gains():
    """Oracle: the registry entry; a ControllerGains (what a campaign hands every
    controller) keeps its kinematic gains and gives the law's own defaults otherwise."""
    spec = CONTROLLERS["smooth_adaptive"]
    assert spec.params_type is sa.SmoothAdaptiveParams
    assert spec.state_labels == sa.STATE_LABELS
    ctrl = sa.smooth_adaptive_controller(TABLE1_NOMINAL, PAPER_GAINS)
    assert ctrl.gains.k3 == 4.0 and ctrl.gains.k1 == 10.0
    np.testing.assert_array_equal(ctrl.gains.gamma1, sa.SmoothAdaptiveParams().gamma1)
    np.testing.assert_allclose(ctrl.initial, [0, 0, 0, 0, 4.0 * 9.81 * 0.8])


def test_per_sample_params_equal_single_runs():
    """Oracle: single runs (pattern 4): a batch with per-sample parameters gives, sample
    by sample, the numbers of each setting run alone."""
    sc = mobman.paper_scenario()
    settings = [sa.SmoothAdaptiveParams(), sa.SmoothAdaptiveParams(rho1=(10.0, 5.0), gamma_p=100.0)]
    batch = sa.SmoothAdaptiveParams(
        rho1=np.stack([s.rho1 for s in settings]),
        gamma_p=np.array([float(s.gamma_p) for s in settings]),
    )
    kw = {"horizon": 1.0, "control_period": 0.01, "record": "metrics", "backend": "numpy"}
    plant = sc.plant("inertia_floor")
    both = mobman.simulate(
        plant,
        sc.controller("smooth_adaptive", batch),
        sc.reference(),
        np.tile(sc.x0(), (2, 1)),
        **kw,
    )
    for i, s in enumerate(settings):
        one = mobman.simulate(
            plant, sc.controller("smooth_adaptive", s), sc.reference(), sc.x0(), **kw
        )
        for key in ("rms_xy_m", "rms_link2_rad", "tv_torque_wheels"):
            assert both.metrics[key][i] == pytest.approx(one.metrics[key][0], rel=1e-12, abs=1e-15)
