"""Tests written to kill mutants that survived a mutation run (mutmut) of the model,
stability analysis, metrics, report, plant checks and simulator. Each names its oracle;
each was checked to fail on the mutant it targets (listed in its docstring as
``mutant:``).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.linalg import expm

import mobman as mm
from mobman import metrics, model
from mobman import sampled_loop as stability
from mobman.controllers.base import Controller, ControlOutput
from mobman.plants.base import ODEChecks, ReducedODEPlant
from mobman.reporting import loop_prediction
from mobman.simulation import SimulationResult

# --- the discrete joint-2 loop (mobman.sampled_loop) ------------------------------------------


@pytest.mark.parametrize(
    "kappa2, k, I_nom, T",
    [
        (150.0, 5.0, 1.0, 0.01),
        (150.0, 5.0, 1.0, 0.001),
        (100.0, 3.0, 2.0, 0.02),
        (150.0, 5.0, 4.0, 0.01),
        (40.0, 0.5, 0.3, 0.05),
    ],
)
def test_critical_inertia_is_Kd_T_over_2(kappa2, k, I_nom, T):
    """Oracle: Jury's test on ``A(J)`` in closed form. ``det A = 1 - Kd T/J + Kp T^2/(2J)``,
    ``tr A = 2 - Kd T/J - Kp T^2/(2J)``; ``1 - tr + det = Kp T^2/J > 0`` always, ``|det| < 1``
    while ``Kp T < 2 Kd`` (true for these gains), and ``1 + tr + det = 4 - 2 Kd T/J`` vanishes
    at ``J = Kd T/2``: the critical inertia is exactly ``(I_nom k + kappa2) T / 2``, independent
    of ``Kp``. mutants: ``Kd = I_nom / k + kappa2``, ``xtol`` dropped."""
    assert kappa2 * k * T < 2 * (I_nom * k + kappa2)
    assert stability.critical_inertia(kappa2, k, I_nom, T) == pytest.approx(
        (I_nom * k + kappa2) * T / 2, rel=1e-9
    )


def test_critical_inertia_defaults_are_the_paper_loop():
    """Oracle: Table 1 / Section 6 gains, ``Kd = 1 * 5 + 150 = 155`` N m s, ``T = 0.01`` s:
    ``Kd T / 2 = 0.775`` kg m^2 (README). mutants: any default changed (150 -> 151, 5 -> 6,
    1 -> 2, 0.01 -> 1.01), i.e. ``Kd = 150`` instead of 155."""
    assert stability.critical_inertia() == pytest.approx(0.775, rel=1e-9)
    assert stability.critical_inertia() != pytest.approx(0.75, rel=1e-3)


@pytest.mark.parametrize("J", [0.3, 0.775, 2.0])
def test_joint_loop_matrix_is_the_exact_zero_order_hold_map(J):
    """Oracle: the exact discretisation of ``J e_ddot = -u`` with ``u = Kp e + Kd e_dot``
    held over ``T``: ``expm`` of the augmented system ``[e, e_dot, u]``. mutants: any
    coefficient of ``A(J)`` (``2 J -> 3 J``, ``T - ... -> T + ...``)."""
    Kp, Kd, T = 750.0, 155.0, 0.01
    F = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, -1.0 / J], [0.0, 0.0, 0.0]])
    Phi = expm(F * T)
    A = Phi[:2, :2] + np.outer(Phi[:2, 2], [Kp, Kd])
    np.testing.assert_allclose(stability.joint_loop_matrix(J, Kp, Kd, T), A, rtol=1e-12, atol=1e-14)


@pytest.mark.parametrize(
    "J, mean, amplitude, omega",
    [(0.775, 1.0, 1.0, 0.5), (1.2, 2.0, 1.5, 0.7), (0.5, 1.0, 0.8, 2.0)],
)
def test_time_inertia_below_is_the_first_descending_crossing(J, mean, amplitude, omega):
    """Oracle: the closed form ``t = (pi + asin((mean - J)/amplitude)) / omega`` and its
    definition: ``mean + amplitude sin(omega t) = J`` there, decreasing, and above ``J``
    before. mutant: ``(mean - J) * amplitude``."""
    t = stability.time_inertia_below(J, mean, amplitude, omega)
    assert t == pytest.approx((math.pi + math.asin((mean - J) / amplitude)) / omega, rel=1e-12)
    assert mean + amplitude * math.sin(omega * t) == pytest.approx(J, abs=1e-12)
    assert amplitude * omega * math.cos(omega * t) < 0
    before = np.linspace(0, t, 1000, endpoint=False)
    assert np.all(mean + amplitude * np.sin(omega * before) > J - 1e-12)


def _joint2_run(J: float, horizon: float):
    """Computed torque on the paper model whose actual ``I2`` is the constant ``J`` (all
    else nominal, no disturbance), arm started on its reference: joint 2 is the sampled
    PD loop of the analysis (``Kd = I2_nom k + kappa2``, ``Kp = kappa2 k``; F2 cancelled)."""
    sc = mm.paper_scenario()
    plant = mm.paper_plant(mm.TABLE1_NOMINAL.replace(I2=J))
    _, arm = sc.reference()(0.0)
    x0 = sc.x0().copy()
    x0[3:5], x0[7:9] = arm.q_rd, arm.q_rd_dot
    return mm.simulate(
        plant,
        sc.controller("computed_torque"),
        sc.reference(),
        x0,
        horizon=horizon,
        backend="numpy",
    )


def test_simulated_joint2_loop_is_stable_exactly_above_the_analysed_critical_inertia():
    """Oracle: the discrete-loop analysis, on the simulator. With a constant actual ``I2``
    1 % above ``critical_inertia`` (0.775 kg m^2 for the paper gains at 100 Hz) the loop
    stays bounded for 6 s; 3 % below it diverges on joint 2 (predicted spectral radius
    1.06 per step: 1e6 growth in about 2.5 s). The analysis with ``Kd = 150`` (0.75 kg m^2)
    would put the stable run at 0.758 kg m^2, 2 % below the true limit, where it diverges
    in about 3 s: this test tells Kd = 150 from 155, which the faithful failure-time test
    (1 s tolerance) does not. mutants: ``Kd = I_nom / k + kappa2`` and the defaults."""
    Jc = stability.critical_inertia(150.0, 5.0, 1.0, 0.01)
    assert stability.spectral_radius(0.97 * Jc, 750.0, 155.0, 0.01) > 1.05
    stable = _joint2_run(1.01 * Jc, 6.0)
    assert stable.success[0], stable.message[0]
    assert np.nanmax(np.abs(stable.x[0, :, 8])) < 10.0  # theta2_dot (rad/s) bounded
    unstable = _joint2_run(0.97 * Jc, 6.0)
    assert not unstable.success[0]
    assert "theta2" in unstable.message[0]


# --- metrics ---------------------------------------------------------------------------------


def _state_result(t: np.ndarray, state: np.ndarray) -> SimulationResult:
    """A synthetic result whose only content is a controller-state history ``(1, nt, ns)``."""
    nt = t.size
    z = np.zeros((1, nt, 2))
    return SimulationResult(
        t=t,
        x=np.zeros((1, nt, 9)),
        tau=np.zeros((1, nt, 4)),
        signals={"nu_d": z.copy(), "e_platform": np.zeros((1, nt, 3)), "e_arm": z.copy()},
        controller_state=state,
        q_vd=np.zeros((1, nt, 3)),
        nu_r=np.zeros((1, nt, 2)),
        q_rd=np.zeros((1, nt, 2)),
        success=np.array([True]),
        failed_at_s=np.array([np.nan]),
        failure=np.zeros(1, np.int8),
        message=[""],
        last_state=np.zeros((1, 9)),
    )


def test_theta_hat_change_of_a_linear_history_is_slope_times_window():
    """Oracle: closed form. ``Theta_hat(t) = a + b t`` (8 entries) sampled at 0.01 s on
    [0, 20] s: the change over the last 2 s is ``|b| * 2`` (Euclidean), over the last 5 s
    ``|b| * 5``; a constant history has change 0; no state gives NaN. mutants: window
    offset, ``searchsorted`` side, the norm, ``-1`` -> ``-2``,
    ``cs[:, k0]`` -> ``cs[:, k0 + 1]``."""
    t = np.arange(2001) * 0.01
    rng = np.random.default_rng(5)
    a, b = rng.normal(size=8), rng.normal(size=8)
    res = _state_result(t, (a + t[:, None] * b)[None])
    change = getattr(metrics, "state_change", None) or metrics.theta_hat_change
    assert change(res)[0] == pytest.approx(2.0 * np.linalg.norm(b), rel=1e-9)
    assert change(res, window_s=5.0)[0] == pytest.approx(5.0 * np.linalg.norm(b), rel=1e-9)
    assert change(_state_result(t, np.broadcast_to(a, (1, t.size, 8)).copy()))[0] == 0.0
    assert np.isnan(change(_state_result(t, np.zeros((1, t.size, 0))))[0])


# --- plant checks (ODEChecks) ----------------------------------------------------------------


def _constant_plant(Mbar_diag, f=(0.0, 0.0, 0.0, 0.0), checks=None):
    """A plant whose reduced dynamics are ``diag(Mbar_diag) acc = f`` whatever the input."""
    diag = np.asarray(Mbar_diag, dtype=float)
    force = np.asarray(f, dtype=float)

    def dynamics(q, nu, qr_dot, u, tau_d1, tau_d2, p):
        n = q.shape[0]
        return np.broadcast_to(np.diag(diag), (n, 4, 4)).copy(), np.broadcast_to(
            force, (n, 4)
        ).copy()

    return ReducedODEPlant(
        dynamics=dynamics,
        params=mm.TABLE1_NOMINAL,
        dt=0.005,
        name="constant",
        checks=checks or ODEChecks(),
    )


def _hold(plant, x0, horizon=0.02):
    sc = mm.paper_scenario()
    return mm.simulate(
        plant,
        sc.controller("computed_torque"),
        sc.reference(),
        np.asarray(x0, float),
        horizon=horizon,
        backend="numpy",
    )


def test_check_defaults_are_the_documented_thresholds():
    """Oracle: the README ("condition number passes 1e8 ... a velocity passes 1e3 (m/s,
    rad/s) or a coordinate 1e4"). mutants: the defaults."""
    c = ODEChecks()
    assert (c.max_condition, c.max_speed, c.max_position) == (1e8, 1e3, 1e4)


@pytest.mark.parametrize("factor, fails", [(1.0 - 1e-6, False), (1.0 + 1e-6, True)])
def test_condition_number_limit_is_sharp(factor, fails):
    """Oracle: the definition of the check, ``lambda_max <= max_condition * lambda_min``:
    a constant mass matrix ``diag(1, 1, 1, 1/kappa)`` with ``kappa`` 1e-6 below / above 1e8
    passes / fails at the first evaluation. mutants: ``<=`` -> ``<`` is beyond this
    resolution, but ``1e8 -> 1e9``, ``hi <= c * lo`` -> ``hi <= c / lo`` and a dropped
    check are not."""
    res = _hold(_constant_plant([1.0, 1.0, 1.0, 1.0 / (1e8 * factor)]), mm.paper_scenario().x0())
    assert bool(res.success[0]) == (not fails), res.message[0]
    if fails:
        assert res.failed_at_s[0] == pytest.approx(0.0, abs=1e-12)
        assert "condition" in res.message[0] or "singular" in res.message[0]


@pytest.mark.parametrize(
    "index, value, fails",
    [
        (5, 999.999, False),
        (5, 1000.0, False),
        (5, 1000.001, True),  # v (m/s)
        (8, -1000.0, False),
        (8, -1000.001, True),  # theta2_dot (rad/s)
    ],
)
def test_speed_limit_is_sharp(index, value, fails):
    """Oracle: the check's definition, a sample diverges when ``|speed| > max_speed``
    (1e3, strict): zero acceleration keeps the speed exactly ``value``; 1000.0 passes,
    1000.001 fails at the end of the first RK4 step (0.005 s). mutants: ``>`` -> ``>=``,
    ``1e3 -> 1001``, the scale of speeds taken as ``max_position``."""
    x0 = np.zeros(9)
    x0[index] = value
    if index == 5:  # keep the position small: the platform drives 10 m in 0.01 s
        x0[0] = -5.0
    res = _hold(_constant_plant([1.0, 1.0, 1.0, 1.0]), x0, horizon=0.01)
    assert bool(res.success[0]) == (not fails), res.message[0]
    if fails:
        assert res.failed_at_s[0] == pytest.approx(0.005, abs=1e-12)
        assert ("theta2_dot" if index == 8 else "|v|") in res.message[0]


@pytest.mark.parametrize("value, fails", [(9999.0, False), (10000.0, False), (10000.5, True)])
def test_position_limit_is_sharp(value, fails):
    """Oracle: ``|coordinate| > max_position`` (1e4, strict) at rest. mutants: ``>`` ->
    ``>=``, the default, positions scaled by ``max_speed``."""
    x0 = np.zeros(9)
    x0[1] = value
    res = _hold(_constant_plant([1.0, 1.0, 1.0, 1.0]), x0, horizon=0.01)
    assert bool(res.success[0]) == (not fails), res.message[0]


# --- the continuous-mode update of the controller state ----------------------------------------


def _decaying_state_controller(rate: float) -> Controller:
    """Zero torques and a controller state obeying ``c_dot = -rate * c`` (1/s)."""

    def law(t, x, ref, state, nominal, gains):
        return ControlOutput(tau=np.zeros((x.shape[0], 4)), state_dot=-rate * state)

    return Controller(
        "decay", law, mm.TABLE1_NOMINAL, None, state_size=2, initial=np.array([1.0, -3.0])
    )


@pytest.mark.parametrize("mode", ["continuous", "zoh"])
def test_controller_state_is_integrated_with_the_plant(mode):
    """Oracle: closed forms. A controller state with ``c_dot = -2 c``: in continuous mode
    it is integrated by the plant's RK4 (step 0.005 s), so ``c(t) = c0 exp(-2 t)`` to the
    RK4 truncation ``(2 h)^5 / 120`` per step (< 1e-9 over 1 s); in ZOH mode it is forward
    Euler at the control period, ``c_k = c0 (1 - 2 T)^k`` exactly. mutants: the state
    slice returned by the continuous step, the state left at its initial value, Euler
    instead of RK4."""
    sc = mm.paper_scenario()
    plant = mm.paper_plant(mm.TABLE1_NOMINAL, dt=0.005)
    res = mm.simulate(
        plant,
        _decaying_state_controller(2.0),
        sc.reference(),
        sc.x0(),
        horizon=1.0,
        control_period=0.01,
        mode=mode,
        backend="numpy",
    )
    c = res.controller_state[0]
    c0 = np.array([1.0, -3.0])
    if mode == "continuous":
        np.testing.assert_allclose(c, c0 * np.exp(-2.0 * res.t)[:, None], rtol=0, atol=1e-9)
    else:
        k = np.arange(res.t.size)
        np.testing.assert_allclose(c, c0 * (1 - 2.0 * 0.01) ** k[:, None], rtol=1e-12, atol=0)


def test_robust_adaptive_state_in_continuous_mode_matches_a_naive_rk4_loop():
    """Oracle: a naive reference loop. The robust adaptive controller in continuous mode
    over 0.05 s equals, bit for bit up to 1e-12, RK4 on ``[x, Theta_hat]`` written out here
    from ``plant.derivative`` and the controller's own ``state_dot`` (Eqs. 47-48). mutants:
    as above, with the paper's controller and plant."""
    sc = mm.paper_scenario()
    plant = mm.paper_plant(mm.TABLE1_NOMINAL, dt=0.005)
    ctrl = sc.controller("robust_adaptive")
    ref = sc.reference()
    res = mm.simulate(
        plant,
        ctrl,
        ref,
        sc.x0(),
        horizon=0.05,
        control_period=0.01,
        mode="continuous",
        backend="numpy",
    )
    z = np.concatenate([sc.x0()[None], ctrl.initial_state(1)], axis=1)
    h = 0.005

    def f(t, za):
        out = ctrl(t, za[:, :9], ref(t), za[:, 9:])
        return np.concatenate([plant.derivative(t, za[:, :9], out.tau), out.state_dot], axis=1)

    t = 0.0
    for _ in range(10):
        k1 = f(t, z)
        k2 = f(t + h / 2, z + h / 2 * k1)
        k3 = f(t + h / 2, z + h / 2 * k2)
        k4 = f(t + h, z + h * k3)
        z = z + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        t += h
    assert np.abs(z[0, 9:]).max() > 1e-6  # Theta_hat moved
    np.testing.assert_allclose(res.controller_state[0, -1], z[0, 9:], rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(res.x[0, -1], z[0, :9], rtol=1e-10, atol=1e-12)


# --- the model --------------------------------------------------------------------------------


def test_q_dot_uses_the_heading():
    """Oracle: Eq. (12), ``q_dot = [S(phi) nu; qr_dot]`` with phi = q[2] (not a joint
    angle). mutant: ``S(q[:, 3])`` (|q_dot| is phi-independent, so the controllers' Psi
    cannot see it)."""
    q = np.array([[0.0, 0.0, 0.4, 1.3, -0.2], [1.0, 2.0, -2.0, 0.0, 0.5]])
    nu, qr_dot = np.array([[0.7, -0.3], [0.2, 0.1]]), np.array([[0.1, 0.2], [0.0, -1.0]])
    p = mm.TABLE1_NOMINAL
    d = p.d
    expected = [
        [
            v * math.cos(phi) - w * d * math.sin(phi),
            v * math.sin(phi) + w * d * math.cos(phi),
            w,
            *rd,
        ]
        for (phi, (v, w), rd) in zip(q[:, 2], nu, qr_dot)
    ]
    out = model.q_dot(q, nu, qr_dot, p)
    assert out.shape == (2, 5)
    np.testing.assert_allclose(out, expected, rtol=1e-14)


# --- the steady-state window and statistics (metrics) ------------------------------------------


def _series_result(t: np.ndarray, e_link1: np.ndarray, xy: np.ndarray) -> SimulationResult:
    """Synthetic batch: link-1 error ``e_link1 (nb, nt)`` and x-y distance ``xy (nb, nt)``
    (C on the x axis behind the reference at the origin)."""
    nb, nt = e_link1.shape
    x = np.zeros((nb, nt, 9))
    x[..., 0] = -xy
    x[..., 3] = -e_link1  # q_rd = 0
    z = np.zeros((nb, nt, 2))
    e_arm = np.zeros((nb, nt, 2))
    e_arm[..., 0] = e_link1
    return SimulationResult(
        t=t,
        x=x,
        tau=np.zeros((nb, nt, 4)),
        signals={"nu_d": z.copy(), "e_platform": np.zeros((nb, nt, 3)), "e_arm": e_arm},
        controller_state=np.zeros((nb, nt, 0)),
        q_vd=np.zeros((1, nt, 3)),
        nu_r=np.zeros((1, nt, 2)),
        q_rd=np.zeros((1, nt, 2)),
        success=np.ones(nb, bool),
        failed_at_s=np.full(nb, np.nan),
        failure=np.zeros(nb, np.int8),
        message=[""] * nb,
        last_state=np.zeros((nb, 9)),
    )


def test_steady_state_window_is_the_closed_interval_of_the_last_5_s():
    """Oracle: the definition "last 5 s" = samples with ``t >= T - 5`` (T = 20 s, 0.01 s
    grid, 501 samples, the one at exactly 15 s included). Values: 7 on [14, 15), 5 on the
    sample just before 15 s, 3 at 15 s, 1 after: RMS ``sqrt((9 + 500) / 501)``, max 3,
    whole-run RMS and max from all samples. mutants: ``>=`` tolerance sign, ``t[-1]`` ->
    ``t[-2]`` / ``t[+1]``, ``1e-12`` -> ``1.000000000001``, the window dropped, ``"rms"``
    read as max."""
    t = np.arange(2001) * 0.01
    e = np.zeros(t.size)
    e[1400:1500] = 7.0
    e[1499] = 5.0
    e[1500] = 3.0
    e[1501:] = 1.0
    res = _series_result(t, e[None], e[None])
    want = math.sqrt((9.0 + 500.0) / 501.0)
    assert metrics.rms_link(res, 0, 5.0)[0] == pytest.approx(want, rel=1e-12)
    assert metrics.rms_xy(res, 5.0)[0] == pytest.approx(want, rel=1e-12)
    assert metrics.max_xy(res, 5.0)[0] == 3.0
    assert metrics.max_link(res, 0, 5.0)[0] == 3.0
    assert metrics.max_xy(res)[0] == 7.0
    assert metrics.rms_xy(res)[0] == pytest.approx(
        math.sqrt((99 * 49 + 25 + 9 + 500) / 2001), rel=1e-12
    )


def test_window_statistics_are_per_sample():
    """Oracle: one value per sample. A batch of two whose second sample failed at 17 s
    (NaN from there): sample 0 keeps its numbers, sample 1's steady-state metrics are NaN
    (window not completed) while its whole-run max uses what it completed. mutants: the
    completeness test over the whole batch (``axis=None``), ``nanmax`` over the batch."""
    t = np.arange(2001) * 0.01
    a = np.where(t >= 15.0, 2.0, 0.5)
    b = np.where(t >= 15.0, 4.0, 1.5)
    b[t >= 17.0] = np.nan
    res = _series_result(t, np.stack([a, b]), np.stack([a, b]))
    np.testing.assert_allclose(metrics.rms_xy(res, 5.0), [2.0, np.nan])
    np.testing.assert_allclose(metrics.max_xy(res, 5.0), [2.0, np.nan])
    np.testing.assert_allclose(metrics.max_xy(res), [2.0, 4.0])


def test_torque_statistics_of_a_single_instant_are_nan_per_sample():
    """Oracle: the definition (the last torque row is never applied): a result with one
    instant has no applied torque, so its RMS torque is NaN for each of its samples, shape
    ``(nbatch,)``. mutants: the empty-branch shape (``a.shape[1]``), its fill value."""
    res = _series_result(np.array([0.0]), np.zeros((3, 1)), np.zeros((3, 1)))
    out = metrics.rms_torque(res, metrics.WHEELS)
    assert out.shape == (3,) and np.all(np.isnan(out))


# --- the claims' verdict inputs (reporting.report) ------------------------------------------------


def test_theta_relative_change_by_hand():
    """Oracle: hand computation. ``Theta_hat`` entries ``0.2 + 0.01 t`` and ``3 - 0.1 t``
    on [0, 20] s: over the last 2 s the changes are 0.02 and -0.2, relative to the final
    values 0.4 and 1.0: 5 % and 20 %; slopes 0.01/s and -0.1/s; verdict "does not hold"
    (median 12.5 % > 1 %). mutants: the 1e-12 floor of the denominator raised to 1
    (entries below 1 in magnitude), the slope's guard."""
    from mobman.reporting import report

    t = np.arange(2001) * 0.01
    th = np.stack([0.2 + 0.01 * t, 3.0 - 0.1 * t], axis=1)
    rel, slope = report.theta_relative_change(t, th, 2.0)
    np.testing.assert_allclose(rel, [0.05, 0.2], rtol=1e-9)
    np.testing.assert_allclose(slope, [0.01, -0.1], rtol=1e-9)
    assert report.convergence_verdict(rel) == report.DOES_NOT_HOLD
    rel0, slope0 = report.theta_relative_change(t, th, 0.0)
    np.testing.assert_array_equal(rel0, [0.0, 0.0])
    assert np.all(np.isnan(slope0))


@pytest.mark.parametrize("name", ["m0", "m1", "m2", "d", "Iw", "r", "R", "I0", "I1", "I2"])
def test_batched_mass_matrix_equals_single_samples(name):
    """Oracle: a naive loop, batch equals single evaluations. One field batched over three
    samples (the others shared) gives ``reduced_mass_matrix_of (3, 4, 4)`` whose rows are the
    scalar-parameter matrices. mutants: the batch size taken from a subset of the fields
    (``r`` or ``R`` left out), from the wrong axis, or ignored."""
    base = mm.TABLE1_NOMINAL
    values = np.array([0.5, 1.0, 2.0]) * float(getattr(base, name))
    batched = model.reduced_mass_matrix_of(base.replace(**{name: values}))
    assert batched.shape == (3, 4, 4)
    for i, v in enumerate(values):
        single = model.reduced_mass_matrix(np.zeros((1, 5)), base.replace(**{name: float(v)}))
        np.testing.assert_allclose(batched[i], single[0], rtol=1e-14)


def test_applied_torque_statistics_by_hand():
    """Oracle: hand computation. Wheel torques ``[3, 4]`` (norm 5) on every row but the
    second-to-last, ``[6, 8]`` (norm 10) there, and ``[300, 400]`` on the last row, which is
    computed at the final time and never applied: RMS ``sqrt((4 * 25 + 100) / 5)`` over the 5
    applied rows, total variation ``3 + 4`` (one jump, onto the last applied row). mutants:
    ``tau[:, :-2]``, ``tau / tau``."""
    t = np.arange(6) * 0.01
    res = _series_result(t, np.zeros((1, 6)), np.zeros((1, 6)))
    res.tau[0, :, 0], res.tau[0, :, 1] = 3.0, 4.0
    res.tau[0, 4, :2] = [6.0, 8.0]
    res.tau[0, 5, :2] = [300.0, 400.0]
    assert metrics.rms_torque(res, metrics.WHEELS)[0] == pytest.approx(
        math.sqrt((4 * 25 + 100) / 5), rel=1e-14
    )
    assert metrics.total_variation(res, metrics.WHEELS)[0] == pytest.approx(3 + 4, rel=1e-14)


def test_heading_error_is_wrapped():
    """Oracle: Eq. (13) ``e3 = phi_r - phi`` wrapped to [-pi, pi): ``phi_r = 3.1``,
    ``phi = -3.1`` is an error of ``6.2 - 2 pi = -0.0832`` rad, not 6.2. mutants: no
    wrapping, the window."""
    t = np.arange(11) * 0.5
    res = _series_result(t, np.zeros((1, 11)), np.zeros((1, 11)))
    res.q_vd[..., 2] = 3.1
    res.x[..., 2] = -3.1
    assert metrics.rms_heading(res)[0] == pytest.approx(2 * math.pi - 6.2, rel=1e-12)
    assert metrics.rms_heading(res, 5.0)[0] == pytest.approx(2 * math.pi - 6.2, rel=1e-12)


def test_final_state_is_the_last_finite_row_per_sample():
    """Oracle: the definition. Sample 0 finishes (last row), sample 1 fails after row 3
    (NaN from row 4: its final state is row 3), a stateless controller gives ``(nbatch, 0)``.
    mutants: the row index, the finiteness test per row."""
    t = np.arange(8) * 0.01
    cs = np.stack([np.arange(16.0).reshape(8, 2), 100 + np.arange(16.0).reshape(8, 2)])
    cs[1, 4:] = np.nan
    res = _state_result(t, cs[:1])
    final = getattr(metrics, "final_state", None) or metrics.final_theta_hat
    np.testing.assert_array_equal(final(res), [[14.0, 15.0]])
    both = _state_result(t, cs[:1])
    both = SimulationResult(
        **{
            **{f: getattr(both, f) for f in ("t", "tau", "q_vd", "nu_r", "q_rd")},
            "x": np.zeros((2, 8, 9)),
            "signals": {k: np.concatenate([v, v]) for k, v in both.signals.items()},
            "controller_state": cs,
            "success": np.array([True, False]),
            "failed_at_s": np.array([np.nan, 0.035]),
            "failure": np.zeros(2, np.int8),
            "message": ["", "x"],
            "last_state": np.zeros((2, 9)),
        }
    )
    np.testing.assert_array_equal(final(both), [[14.0, 15.0], [106.0, 107.0]])


# --- claims' verdicts from hand-made metric rows -------------------------------------------------

_SS = ("ss_xy_rms_m", "ss_heading_rms_rad", "ss_link1_rms_rad", "ss_link2_rms_rad")


def _row(ctrl, values, variant="inertia_floor", success=True, failed_at=math.nan, failure=""):
    return {
        "controller": ctrl,
        "variant": variant,
        "success": success,
        "failed_at_s": failed_at,
        "failure": failure,
        **dict(zip(_SS, values)),
        "rms_xy_m": 0.5,
        "tv_torque_wheels": 1.0,
        "tv_torque_arm": 1.0,
    }


def test_improvement_verdict_divides_by_each_baseline():
    """Oracle: hand-computed ratios. Robust adaptive ``[0.3, 0.3, 0.3, 0.3]`` against
    computed torque ``[2, 2, 0.5, 0.5]`` and robust ``[1, 1, 1, 0.5]``: ratios to CT 0.15,
    0.15, 0.6, 0.6 and to robust 0.3, 0.3, 0.3, 0.6; a channel counts when both are < 0.5,
    so 2 of 4: "partly holds". mutant: ``ra * ct`` for the CT ratio (0.6, 0.6, 0.15, 0.15
    would also count 2, but different ones; with CT ``[2, 2, 2, 2]`` it counts 0 instead
    of 3)."""
    from mobman.reporting import report

    ra = dict(zip(_SS, (0.3,) * 4))
    verdict, better, _ = report.improvement_verdict(
        ra, dict(zip(_SS, (2.0, 2.0, 0.5, 0.5))), dict(zip(_SS, (1.0, 1.0, 1.0, 0.5)))
    )
    assert (verdict, better) == (report.PARTLY_HOLDS, 2)
    verdict, better, _ = report.improvement_verdict(
        ra, dict(zip(_SS, (2.0,) * 4)), dict(zip(_SS, (1.0, 1.0, 1.0, 0.5)))
    )
    assert (verdict, better) == (report.PARTLY_HOLDS, 3)


@pytest.mark.parametrize("which", ["ct", "robust"])
def test_improvement_ratio_of_exactly_one_half_does_not_count(which):
    """Oracle: the stated reading, "significantly" = *below* 0.5x both baselines: a ratio of
    exactly 0.5 to either baseline does not count. mutants: ``<`` -> ``<=`` on either ratio."""
    from mobman.reporting import report

    ra = dict(zip(_SS, (0.5,) * 4))
    half, far = dict(zip(_SS, (1.0,) * 4)), dict(zip(_SS, (100.0,) * 4))
    ct, rb = (half, far) if which == "ct" else (far, half)
    assert report.improvement_verdict(ra, ct, rb)[:2] == (report.DOES_NOT_HOLD, 0)


def _claims_table(ra_values=(0.001,) * 4):
    import pandas as pd

    base = (0.01, 0.02, 0.004, 0.03)
    return pd.DataFrame(
        [_row("computed_torque", base), _row("robust", base), _row("robust_adaptive", ra_values)]
    )


def test_claim_4_without_a_theta_history_cannot_be_judged():
    """Oracle: the report's rule, no verdict from missing data: a robust adaptive run with an
    empty ``Theta_hat`` history (``(nt, 0)``) gives "cannot be judged" for claim 4, with
    the claim's own text and the reason. mutants: the emptiness test (``size == 1``,
    ``asarray(None)``), the claim text dropped."""
    from mobman.reporting import report

    t = np.arange(2001) * 0.01
    out = report.claims(
        _claims_table(), "inertia_floor", horizon_s=20.0, theta=(t, np.zeros((t.size, 0)))
    )
    c = next(c for c in out if c.claim == report.CLAIM_TEXT["theta"])
    assert c.verdict == report.CANNOT_JUDGE
    assert "Θ̂" in c.evidence


def _prediction(mode: str, t_fail: float):
    from mobman.reporting.loop_prediction import Joint2Prediction

    fields = {f.name for f in __import__("dataclasses").fields(Joint2Prediction)}
    kw = {
        "period_s": 0.01,
        "mode": mode,
        "critical_inertia": 0.775 if mode == "zoh" else math.nan,
        "I2": 1.0,
        "floor": -math.inf,
        "t_below_s": t_fail,
        "t_singular_s": math.inf,
    }
    pred = Joint2Prediction(**{k: v for k, v in kw.items() if k in fields})
    return pred


@pytest.mark.parametrize("mode, qualified", [("zoh", True), ("continuous", False)])
def test_theorem2_verdict_is_qualified_only_for_a_sampled_loop(mode, qualified):
    """Oracle: the verdict's wording rule: "for the sampled loop" only when the faithful
    variant's robust adaptive loop is zero-order hold, not for the continuous loop of the
    paper's proof. Faithful rows that finish 20 s, past any predicted failure.
    mutants: ``pred is not None or ...``, ``sampled or True``."""
    import pandas as pd

    from mobman.reporting import report

    df = pd.concat(
        [
            _claims_table(),
            pd.DataFrame(
                [
                    _row(c, (0.01,) * 4, variant="faithful")
                    for c in ("computed_torque", "robust", "robust_adaptive")
                ]
            ),
        ]
    )
    pred = _prediction(mode, math.inf)
    out = report.claims(df, "inertia_floor", horizon_s=20.0, faithful={"robust_adaptive": pred})
    c = next(c for c in out if c.claim == report.CLAIM_TEXT["theorem2"])
    assert c.verdict == (report.HOLDS + (" for the sampled loop" if qualified else ""))


def test_theorem2_without_prediction_and_short_horizon_cannot_be_judged():
    """Oracle: the report's rule. Faithful rows that all finish a 3 s horizon, shorter than
    the 5 s steady-state window, with no prediction at all: "cannot be judged", naming the
    window. mutants: the horizon check dropped, ``t_exp`` computed from a missing
    prediction."""
    import pandas as pd

    from mobman.reporting import report

    df = pd.concat(
        [
            _claims_table(),
            pd.DataFrame(
                [
                    _row(c, (0.01,) * 4, variant="faithful")
                    for c in ("computed_torque", "robust", "robust_adaptive")
                ]
            ),
        ]
    )
    c = next(
        c
        for c in report.claims(df, "inertia_floor", horizon_s=3.0)
        if c.claim == report.CLAIM_TEXT["theorem2"]
    )
    assert c.verdict == report.CANNOT_JUDGE
    assert "steady-state window" in c.evidence


# --- the joint-2 prediction for a scenario's variants --------------------------------------------


def _brute_first_time(J, mean, amplitude, omega, phase, floor, strict, t_max, n=400001):
    """Naive oracle: the first grid time where ``max(s(t), floor)`` is below (``strict``) or
    at most ``J``; ``inf`` if none on ``[0, t_max]``."""
    t = np.linspace(0.0, t_max, n)
    s = np.maximum(mean + amplitude * np.sin(omega * t + phase), floor)
    hit = np.flatnonzero(s < J if strict else s <= J)
    return math.inf if hit.size == 0 else float(t[hit[0]])


@pytest.mark.parametrize(
    "J, mean, amplitude, omega, phase, floor",
    [
        (0.775, 1.0, 1.0, 0.5, 0.0, -math.inf),  # Table 1's I2 and the 100 Hz limit: 6.74 s
        (0.775, 1.0, 1.0, 0.5, 0.0, 0.9),  # inertia_floor: never
        (0.775, 1.0, 1.0, 0.5, 0.0, 0.5),  # a floor below the limit: the schedule decides
        (0.5, 1.0, -0.8, 2.0, 0.3, -math.inf),  # negative amplitude
        (0.5, 1.0, 0.8, -2.0, 0.3, -math.inf),  # negative rate
        (1.5, 1.0, 0.3, 1.0, 0.0, -math.inf),  # always below
        (0.5, 1.0, 0.3, 1.0, 0.0, -math.inf),  # never below
        (0.8, 1.0, 0.0, 0.0, 0.0, -math.inf),  # a constant above
    ],
)
def test_first_times_against_a_dense_grid(J, mean, amplitude, omega, phase, floor):
    """Oracle: a naive loop over a 0.1 ms-spaced grid (tolerance one grid step).
    ``time_inertia_below`` (strictly below) and ``time_inertia_reaches`` (at most) of the
    floored schedule ``max(mean + amplitude sin(omega t + phase), floor)``. mutants: the
    branches for negative amplitude or rate, the constant case, the floor comparisons,
    the wrap of the phase into the first period."""
    t_max = 40.0
    for fn, strict in (
        (stability.time_inertia_below, True),
        (stability.time_inertia_reaches, False),
    ):
        got = fn(J, mean, amplitude, omega, phase, floor=floor)
        want = _brute_first_time(J, mean, amplitude, omega, phase, floor, strict, t_max)
        if math.isinf(want):
            assert math.isinf(got) or got > t_max, (fn.__name__, got)
        else:
            assert got == pytest.approx(want, abs=2e-4), fn.__name__


def test_touching_the_minimum_reaches_but_is_never_below():
    """Oracle: the definitions at the boundary. ``1 + sin 0.5t`` touches 0 at ``3 pi``: it
    *reaches* 0 there (the paper model's singular mass matrix) but is never *below* 0; a
    floor equal to ``J`` is reached at once and never below. mutants: ``<`` / ``<=`` swapped
    between the two, the floor test ``f >= j`` / ``f > j``."""
    assert stability.time_inertia_reaches(0.0) == pytest.approx(3 * math.pi, rel=1e-12)
    assert math.isinf(stability.time_inertia_below(0.0))
    assert math.isinf(stability.time_inertia_below(0.5, floor=0.5))
    assert stability.time_inertia_reaches(0.5, floor=0.5) == pytest.approx(
        (math.pi + math.asin(0.5)) / 0.5, rel=1e-12
    )


def test_predicted_joint2_loop_of_each_paper_variant():
    """Oracle: hand computation from the scenario's numbers. ``faithful`` (100 Hz, no
    floor): limit 0.775 kg m^2 crossed at ``(pi + asin 0.225) / 0.5 = 6.74`` s, singular at
    ``3 pi``; ``inertia_floor`` (floor 0.9 > 0.775): never below, never singular;
    ``fast_control`` (1 kHz, floor 0.1): limit 0.0775, below the floor, so never crossed
    and never singular;
    ``continuous``: no sampled-loop limit (NaN), never singular. mutants: the floor read
    from the variant, the schedule's shape, the period, the singularity time."""
    sc = mm.paper_scenario()
    p = {v: loop_prediction.predict_joint2_loop(sc, "robust_adaptive", v) for v in sc.variants}
    f = p["faithful"]
    assert f.critical_inertia == pytest.approx(0.775, rel=1e-9)
    assert f.t_below_s == pytest.approx((math.pi + math.asin(0.225)) / 0.5, rel=1e-9)
    assert f.t_singular_s == pytest.approx(3 * math.pi, rel=1e-12)
    assert f.floor == -math.inf and f.period_s == 0.01 and f.mode == "zoh"
    g = p["inertia_floor"]
    assert g.floor == 0.9 and math.isinf(g.t_below_s) and math.isinf(g.t_singular_s)
    h = p["fast_control"]
    assert h.critical_inertia == pytest.approx(0.0775, rel=1e-9) and h.period_s == 0.001
    assert math.isinf(h.t_below_s) and math.isinf(h.t_singular_s)  # floor 0.1 > 0.0775
    c = p["continuous"]
    assert math.isnan(c.critical_inertia) and math.isnan(c.t_below_s) and math.isinf(c.t_singular_s)


def test_predicted_joint2_loop_of_a_constant_inertia():
    """Oracle: a constant actual ``I2`` (no ``varying.I2``) is a schedule ``(I2, 0, 0, 0)``:
    below the limit from t = 0 when ``I2 = 0.5 < 0.775``, never when ``I2 = 1``; never
    singular. mutants: the constant schedule's shape."""
    import tomllib
    from importlib import resources

    from mobman.scenario import parse_scenario

    data = tomllib.loads(resources.files("mobman.scenarios").joinpath("peng2014.toml").read_text())
    del data["plant"]["actual"]["varying"]["I2"]
    for I2, below in ((0.5, 0.0), (1.0, math.inf)):
        data["plant"]["actual"]["I2"] = I2
        pred = loop_prediction.predict_joint2_loop(
            parse_scenario(data, "s.toml"), "robust_adaptive", "faithful"
        )
        assert pred.t_below_s == below and math.isinf(pred.t_singular_s)
