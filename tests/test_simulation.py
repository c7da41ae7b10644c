"""The simulator against closed forms, a naive loop and the paper's known problem."""

import math

import numpy as np
import pytest
from scipy.linalg import expm

from mobman import model
from mobman.controllers import (
    Controller,
    ControllerGains,
    ControlOutput,
    computed_torque_controller,
    robust_adaptive_controller,
)
from mobman.disturbances import paper_disturbance, zero_disturbance
from mobman.errors import MobmanInputError
from mobman.params import TABLE1_NOMINAL, ParameterSchedule, RobotParams, Sinusoid, table1_actual
from mobman.plants.base import Failure, ReducedODEPlant
from mobman.plants.paper import paper_plant
from mobman.references import Reference
from mobman.scenario import paper_scenario
from mobman.simulation import initial_state, simulate


def _coasting(q, nu, qr_dot, u, td1, td2, p):
    """Dynamics with zero acceleration: nu stays constant."""
    n = q.shape[0]
    return np.broadcast_to(np.eye(4), (n, 4, 4)).copy(), np.zeros((n, 4))


def _zero_controller() -> Controller:
    def law(t, x, ref, state, nominal, gains):
        n = x.shape[0]
        sig = {k: np.zeros((n, m)) for k, m in (("nu_d", 2), ("e_platform", 3), ("e_arm", 2),
                                                ("z", 2), ("r", 2))}
        return ControlOutput(np.zeros((n, 4)), np.zeros((n, 0)), sig)

    return Controller("zero", law, TABLE1_NOMINAL, ControllerGains())


def test_constant_velocity_gives_circular_arc():
    """Oracle: closed form — with constant (v, omega), G runs on a circle of radius v/omega
    and C = G + d (cos phi, sin phi) (Eq. 12 integrated exactly)."""
    p = TABLE1_NOMINAL
    plant = ReducedODEPlant(_coasting, p, zero_disturbance(), dt=0.01)
    v, w, phi0 = 0.8, 0.5, 0.3
    x0 = initial_state([1.0, 2.0, phi0, 0.0, 0.0], [v, w])
    res = simulate(plant, _zero_controller(), Reference(), x0, horizon=10.0)
    t = res.t
    phi = phi0 + w * t
    gx0, gy0 = 1.0 - p.d * math.cos(phi0), 2.0 - p.d * math.sin(phi0)
    gx = gx0 + v / w * (np.sin(phi) - math.sin(phi0))
    gy = gy0 - v / w * (np.cos(phi) - math.cos(phi0))
    np.testing.assert_allclose(res.x[0, :, 2], phi, atol=1e-12)
    np.testing.assert_allclose(res.x[0, :, 0], gx + p.d * np.cos(phi), atol=1e-9)
    np.testing.assert_allclose(res.x[0, :, 1], gy + p.d * np.sin(phi), atol=1e-9)


def test_computed_torque_on_exact_model_gives_linear_error_dynamics():
    """Oracle: with the exact model and no disturbance, w = [z; -r] obeys
    Mbar w_dot = -diag(kappa1, kappa2) w (computed_torque module docstring), so
    w(t) = expm(-Mbar^-1 K t) w(0). Continuous-time controller mode."""
    p = TABLE1_NOMINAL
    ctrl = computed_torque_controller(p)
    plant = paper_plant(p, zero_disturbance(), dt=0.001)
    x0 = initial_state([3.0, 1.0, 0.0, 0.5, 0.5], [0.2, -0.1], [0.3, 0.0])
    res = simulate(plant, ctrl, Reference(), x0, horizon=0.5, control_period=0.01,
                   mode="continuous")
    Mbar = model.reduced_mass_matrix(np.zeros((1, 5)), p)[0]
    K = np.diag([50.0, 50.0, 150.0, 150.0])
    A = -np.linalg.solve(Mbar, K)
    w0 = np.concatenate([res.z[0, 0], -res.r[0, 0]])
    for k in (10, 25, 50):
        w_expected = expm(A * res.t[k]) @ w0
        w = np.concatenate([res.z[0, k], -res.r[0, k]])
        np.testing.assert_allclose(w, w_expected, atol=2e-7 * np.abs(w0).max())
    assert np.abs(w - w0).max() > 0.3 * np.abs(w0).max()  # the errors really moved


def test_batch_equals_single_runs_bit_for_bit():
    """Oracle: a naive loop of single runs (style pattern 4, MuJoCo rollout_test)."""
    ctrl = robust_adaptive_controller()
    sched = table1_actual({"I2": 0.9})
    plant = paper_plant(sched, paper_disturbance())
    rng = np.random.default_rng(3)
    x0 = np.tile(initial_state([3.0, 1.0, 0.0, 0.5, 0.5]), (3, 1))
    x0[:, :5] += rng.normal(scale=0.2, size=(3, 5))
    batch = simulate(plant, ctrl, Reference(), x0, horizon=1.0)
    for i in range(3):
        single = simulate(plant, ctrl, Reference(), x0[i], horizon=1.0)
        for name in ("x", "tau", "theta_hat", "e_arm", "e_platform", "nu_d"):
            np.testing.assert_array_equal(getattr(batch, name)[i], getattr(single, name)[0],
                                          err_msg=name)


def test_faithful_variant_failure_detected_with_time_and_reason():
    """Oracle: the paper's own numbers — the 100 Hz joint-2 loop is unstable once
    I2(t) < 0.775 kg m^2 (t > 6.74 s, mobman.stability) and the plant is singular at 3 pi;
    the failure is data (time, reason) and the floored sample of the same batch finishes."""
    sched = table1_actual({"I2": np.array([0.0, 0.9])})
    plant = paper_plant(sched, paper_disturbance())
    x0 = np.tile(initial_state([3.0, 1.0, 0.0, 0.5, 0.5]), (2, 1))
    res = simulate(plant, robust_adaptive_controller(), Reference(), x0, horizon=10.0,
                   labels=["faithful", "floor"])
    assert not res.success[0] and res.success[1]
    assert 6.74 < res.failed_at_s[0] < 3 * math.pi
    assert res.failure[0] == Failure.DIVERGED
    assert "diverged at t = " in res.message[0]
    k = int(np.ceil(res.failed_at_s[0] / 0.01)) + 1
    assert np.all(np.isnan(res.x[0, k:])) and np.all(np.isfinite(res.x[1]))
    assert np.all(np.isfinite(res.last_state[0]))


def test_singular_mass_matrix_reported_and_other_samples_continue():
    """Oracle: I2(t) = 1 - t/2 reaches 0 at t = 2 s; the reduced mass matrix is singular
    there (its smallest eigenvalue is I2) and the sample stops with that reason."""
    # a linear ramp as a sinusoid of tiny rate: 1 - 0.5e6 sin(1e-6 t) = 1 - t/2 to 1e-13
    sched = ParameterSchedule(base=TABLE1_NOMINAL, varying={"I2": Sinusoid(1.0, -0.5e6, 1e-6)},
                              floors={"I2": np.array([0.0, 0.5])})
    plant = paper_plant(sched, zero_disturbance(), dt=0.01)
    x0 = np.tile(initial_state([0, 0, 0, 0, 0]), (2, 1))
    res = simulate(plant, _zero_controller(), Reference(), x0, horizon=3.0)
    assert res.failure[0] == Failure.SINGULAR_MASS_MATRIX
    assert abs(res.failed_at_s[0] - 2.0) < 0.01
    assert "reduced mass matrix singular or ill-conditioned at t = " in res.message[0]
    assert res.success[1]


def test_control_period_must_be_multiple_of_plant_step():
    """Oracle: spec section 8 — a non-integer ratio is an error, not a silent rounding."""
    plant = paper_plant(TABLE1_NOMINAL, dt=0.003)
    message = r"control period 0.01 s must be a whole multiple of the plant dt 0.003 s"
    with pytest.raises(MobmanInputError, match=message):
        simulate(plant, robust_adaptive_controller(), Reference(),
                 initial_state([3, 1, 0, 0.5, 0.5]), horizon=1.0)


def test_plant_step_convergence():
    """Oracle: RK4 self-convergence — halving the plant step changes the 5 s run by < 1e-6."""
    sc = paper_scenario()
    x0 = sc.x0()
    out = []
    for dt in (0.005, 0.0025):
        plant = paper_plant(sc.schedule("inertia_floor"), sc.disturbance(), dt=dt)
        out.append(simulate(plant, sc.controller("computed_torque"), sc.reference(), x0,
                            horizon=5.0).x)
    assert np.max(np.abs(out[0] - out[1])) < 1e-6


def test_time_varying_parameters_are_continuous_in_the_plant():
    """Oracle: Table 1 — the schedule returns 2 + 2 sin 0.5t, 2 + cos 0.5t, 1 + sin 0.5t."""
    s = table1_actual()
    for t in (0.0, 1.234, 7.0):
        p = s(t)
        assert p.m2 == pytest.approx(2 + 2 * math.sin(0.5 * t))
        assert p.I0 == pytest.approx(2 + math.cos(0.5 * t))
        assert p.I2 == pytest.approx(1 + math.sin(0.5 * t))
        assert p.m0 == 50.0 and p.l2 == 1.2


def test_result_exports(tmp_path):
    """Oracle: the CSV round-trips the arrays of the result (e.g. x and tau of sample 0)."""
    import pandas as pd

    res = simulate(paper_plant(TABLE1_NOMINAL), robust_adaptive_controller(), Reference(),
                   initial_state([3, 1, 0, 0.5, 0.5]), horizon=0.2)
    res.to_csv(tmp_path / "ts.csv")
    df = pd.read_csv(tmp_path / "ts.csv")
    np.testing.assert_allclose(df["x"].to_numpy(), res.x[0, :, 0], rtol=1e-12)
    np.testing.assert_allclose(df["tau_2"].to_numpy(), res.tau[0, :, 3], rtol=1e-12)
    np.testing.assert_allclose(df["Theta2_hat_3"].to_numpy(), res.theta_hat[0, :, 7], rtol=1e-12,
                               atol=1e-300)


def test_params_validation_names_field():
    """Oracle: style pattern 5 — the message names the field, the bound and the value."""
    with pytest.raises(MobmanInputError,
                       match=r"params.m0 \(platform mass\) must be > 0 kg, got -1.0"):
        RobotParams(m0=-1.0)
    with pytest.raises(MobmanInputError, match=r"params.I2 must be finite, got nan"):
        RobotParams(I2=float("nan"))


def test_regression_nonfinite_torque_is_not_called_singular():
    """Regression (review): an infinite input torque was reported as a singular mass matrix.
    Oracle: the mass matrix is regular (eigenvalues ~1 .. 60), so the cause is the input."""
    plant = paper_plant(TABLE1_NOMINAL, dt=0.01)
    X = np.tile(initial_state([0, 0, 0, 0, 0]), (2, 1))
    u = np.zeros((2, 4))
    u[1, 2] = np.inf
    X1, report = plant.advance(0.0, X, u, 0.01, np.ones(2, bool))
    assert report.code[0] == Failure.OK and report.code[1] == Failure.NON_FINITE
    assert "non-finite generalised force" in report.messages()[1]
    np.testing.assert_array_equal(X1[1], X[1])


def test_regression_batch_nominal_d():
    """Regression (review): a batch array in the nominal parameters (here d) broke the laws.
    Oracle: row i of the batch equals the single run with the scalar d_i."""
    ref = Reference()
    x0 = np.tile(initial_state([3.0, 1.0, 0.0, 0.5, 0.5]), (2, 1))
    ds = np.array([0.3, 0.4])
    plant = paper_plant(TABLE1_NOMINAL.replace(d=ds))
    batch = simulate(plant, robust_adaptive_controller(TABLE1_NOMINAL.replace(d=ds)), ref, x0,
                     horizon=0.3)
    for i, d in enumerate(ds):
        single = simulate(paper_plant(TABLE1_NOMINAL.replace(d=d)),
                          robust_adaptive_controller(TABLE1_NOMINAL.replace(d=d)),
                          ref, x0[i], horizon=0.3)
        np.testing.assert_allclose(batch.x[i], single.x[0], rtol=1e-12, atol=1e-12)


def test_regression_last_state_is_last_good_substep():
    """Regression (review): last_state was the state at the start of the failing period.
    Oracle: replaying the failing period with the plant alone gives the state it kept."""
    sched = table1_actual()
    plant = paper_plant(sched, paper_disturbance(), dt=0.002)
    res = simulate(plant, robust_adaptive_controller(), Reference(),
                   initial_state([3.0, 1.0, 0.0, 0.5, 0.5]), horizon=9.0)
    assert not res.success[0]
    k = int(np.floor(res.failed_at_s[0] / 0.01 - 1e-9))  # the period in which it failed
    X_kept, report = plant.advance(res.t[k], res.x[0, k:k + 1], res.tau[0, k:k + 1], 0.01,
                                   np.ones(1, bool))
    assert report.code[0] != Failure.OK
    np.testing.assert_array_equal(res.last_state[0], X_kept[0])
    assert np.all(np.isfinite(res.last_state[0]))


@pytest.mark.parametrize("period", [0.01, 0.001])
def test_faithful_failure_time_follows_discrete_loop_analysis(period):
    """Oracle: mobman.stability — the ZOH joint-2 loop loses stability when I2(t) drops below
    Kd T / 2; the faithful run must fail after that crossing and within 1 s of it, at both
    the paper's 100 Hz and at 1 kHz (crossings 6.74 s and 8.63 s)."""
    from mobman.stability import critical_inertia, time_inertia_below

    sc = paper_scenario()
    plant = paper_plant(sc.schedule("faithful"), sc.disturbance(),
                        dt=min(0.005, period))
    t_cross = time_inertia_below(critical_inertia(T=period))
    res = simulate(plant, sc.controller("robust_adaptive"), sc.reference(), sc.x0(),
                   horizon=round(t_cross + 1.5, 2), control_period=period)
    assert not res.success[0]
    assert t_cross < res.failed_at_s[0] < t_cross + 1.0
    assert "theta2_dot" in res.message[0]


def test_importing_the_simulator_loads_nothing_heavy():
    """Oracle: ``sys.modules`` of a fresh interpreter. The compiled path (numba), the
    figures (matplotlib) and the schemas (pydantic) load when used, not on import."""
    import subprocess
    import sys

    code = ("import sys, mobman.simulation\n"
            "print(','.join(m for m in ('numba', 'matplotlib', 'pydantic') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.strip()
    assert out == ""


def test_backend_pin_comes_from_the_process_settings(monkeypatch):
    """Oracle: ``mobman.config.settings().backend_pin`` (``MOBMAN_BACKEND``, read once):
    ``auto`` means the pinned path, an explicit backend wins over the pin."""
    from mobman.config import settings

    sc = paper_scenario()
    parts = (sc.plant("inertia_floor"), sc.controller("robust"), sc.reference(), sc.x0())
    monkeypatch.setenv("MOBMAN_BACKEND", "numpy")
    settings.cache_clear()
    try:
        assert settings().backend_pin == "numpy"
        assert simulate(*parts, horizon=0.05).backend == "numpy"
        monkeypatch.setenv("MOBMAN_BACKEND", "numba")  # read once: no effect until cleared
        assert simulate(*parts, horizon=0.05).backend == "numpy"
    finally:
        monkeypatch.delenv("MOBMAN_BACKEND")
        settings.cache_clear()
