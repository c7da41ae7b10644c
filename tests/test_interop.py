"""python-control systems: named signals, and the interconnection's response against
mobman's continuous-time simulator."""

from __future__ import annotations

import sys

import numpy as np
import pytest

ct = pytest.importorskip("control")

import mobman as mm
from mobman import control_interop as interop
from mobman.errors import MissingExtraError, MobmanInputError
from mobman.plants import make_plant

VARIANT = "continuous"  # the paper scenario's continuous-time variant (1 ms RK4 step)


def _controller(sc):
    # a boundary layer makes the law continuous: with sign() (the paper's) the right-hand
    # side is discontinuous and an adaptive ODE solver stalls on the chattering
    return sc.controller("robust_adaptive", sc.gains.replace(boundary_layer=0.05))


def test_named_signals_and_states():
    sc = mm.paper_scenario()
    s = interop.as_nlsys(sc.plant(VARIANT), _controller(sc), sc.reference())
    assert s.plant.input_labels == list(interop.TORQUE_LABELS)
    assert s.plant.output_labels == s.plant.state_labels == list(interop.STATE_LABELS)
    assert s.reference.ninputs == 0 and s.reference.nstates == 0
    assert s.controller.input_labels == list(interop.STATE_LABELS) + list(interop.REFERENCE_LABELS)
    assert s.controller.output_labels == list(interop.TORQUE_LABELS)
    assert s.controller.state_labels == [f"Theta{b}_hat_{j}" for b in (1, 2) for j in range(4)]
    assert s.closed_loop.input_labels == list(interop.DISTURBANCE_LABELS)
    assert s.closed_loop.nstates == 9 + 8
    assert s.closed_loop.output_labels == list(interop.STATE_LABELS) + list(interop.TORQUE_LABELS)
    # the reference system returns mobman's reference at t (oracle: the Reference itself)
    rp, ra = sc.reference()(1.3)
    np.testing.assert_array_equal(s.reference.output(1.3, [], [])[:3], np.ravel(rp.q_vd))
    np.testing.assert_array_equal(s.reference.output(1.3, [], [])[7:9], np.ravel(ra.q_rd))


def test_input_output_response_matches_the_continuous_simulator():
    """Oracle: python-control's RK45 at rtol = atol = 1e-10 stands for the exact solution;
    mobman's ``mode="continuous"`` (classical RK4) must differ from it by its own
    truncation error: the Richardson estimate ``16/15 |x_h - x_h/2|`` (ratio 1 within
    10 %), shrinking 16-fold when the step is halved (fourth order)."""
    sc = mm.paper_scenario()
    ctrl = _controller(sc)
    horizon = 0.3
    runs = {}
    for dt in (0.001, 0.0005):
        plant = make_plant("paper", sc.schedule(VARIANT), sc.disturbance(), dt=dt)
        runs[dt] = mm.simulate(
            plant,
            ctrl,
            sc.reference(),
            sc.x0(),
            horizon=horizon,
            control_period=0.01,
            mode="continuous",
        )
    s = interop.as_nlsys(sc.plant(VARIANT), ctrl, sc.reference())
    resp = ct.input_output_response(
        s.closed_loop,
        runs[0.001].t,
        X0=s.initial_state(sc.x0()),
        solve_ivp_method="RK45",
        solve_ivp_kwargs={"rtol": 1e-10, "atol": 1e-10},
    )
    exact = resp.states[:9].T
    err_h = np.abs(exact - runs[0.001].x[0]).max(axis=0)
    err_h2 = np.abs(exact - runs[0.0005].x[0]).max(axis=0)
    richardson = 16 / 15 * np.abs(runs[0.001].x[0] - runs[0.0005].x[0]).max(axis=0)
    np.testing.assert_allclose(err_h / richardson, 1.0, atol=0.1)
    assert np.all((err_h2 / err_h > 1 / 20) & (err_h2 / err_h < 1 / 12))
    assert err_h.max() < 1e-5  # rad/s on theta2_dot, the largest
    # the adaptive estimates and the torques follow as well
    np.testing.assert_allclose(resp.states[9:].T, runs[0.001].controller_state[0], atol=1e-5)
    np.testing.assert_allclose(
        resp.outputs[9:, :-1].T, runs[0.001].tau[0, :-1], rtol=1e-4, atol=1e-3
    )


def test_static_controller_has_no_states():
    """Oracle: at t = 0 the controller system's output is the mobman law's torque."""
    sc = mm.paper_scenario()
    ctrl = sc.controller("computed_torque")
    s = interop.as_nlsys(sc.plant(VARIANT), ctrl, sc.reference())
    assert s.controller.nstates == 0 and s.closed_loop.nstates == 9
    x0 = sc.x0()
    u = np.concatenate([x0, interop.reference_vector(sc.reference(), 0.0)])
    out = ctrl(0.0, x0[None], sc.reference()(0.0), ctrl.initial_state(1))
    np.testing.assert_allclose(s.controller.output(0.0, [], u), out.tau[0], rtol=1e-14)


def test_several_controllers_give_one_loop_each():
    sc = mm.paper_scenario()
    loops = interop.as_nlsys(
        sc.plant(VARIANT), [sc.controller("computed_torque"), _controller(sc)], sc.reference()
    )
    assert list(loops) == ["computed_torque", "robust_adaptive"]
    assert (
        loops["computed_torque"].closed_loop.nstates == 9
        and loops["robust_adaptive"].closed_loop.nstates == 17
    )
    with pytest.raises(MobmanInputError, match="controllers must have distinct names"):
        interop.as_nlsys(sc.plant(VARIANT), [_controller(sc), _controller(sc)], sc.reference())


def test_errors(monkeypatch):
    class NoDerivative:
        name = "engine"

    with pytest.raises(MobmanInputError, match="plant 'engine' has no derivative"):
        interop.plant_nlsys(NoDerivative())
    monkeypatch.setitem(sys.modules, "control", None)
    sc = mm.paper_scenario()
    with pytest.raises(MissingExtraError, match=r"pip install 'mobman\[control\]'"):
        interop.as_nlsys(sc.plant(VARIANT), _controller(sc), sc.reference())


def test_the_former_module_name_is_an_alias():
    """Oracle: ``mobman.control_interop`` itself; the README's and the docs' former name
    ``mobman.interop`` gives the very same objects, every public name of them."""
    import mobman.interop as alias

    assert sorted(alias.__all__) == sorted(interop.__all__)
    for name in interop.__all__:
        assert getattr(alias, name) is getattr(interop, name), name


def test_disturbance_inputs_add_to_the_torques():
    """Oracle: the plant's own ``derivative`` at the controller's torque plus the
    disturbance; the controller's state rate does not see the disturbance."""
    sc = mm.paper_scenario()
    plant = sc.plant(VARIANT)
    s = interop.as_nlsys(plant, _controller(sc), sc.reference(), x0=sc.x0())
    x = s.initial_state()
    d = np.array([1.5, -0.5, 2.0, -3.0])
    tau = s.closed_loop.output(0.2, x, np.zeros(4))[9:]
    np.testing.assert_array_equal(s.closed_loop.output(0.2, x, d)[9:], tau)
    rhs0, rhs = s.closed_loop.dynamics(0.2, x, np.zeros(4)), s.closed_loop.dynamics(0.2, x, d)
    np.testing.assert_allclose(
        rhs[:9], plant.derivative(0.2, x[None, :9], (tau + d)[None])[0], rtol=1e-13, atol=1e-13)
    np.testing.assert_array_equal(rhs[9:], rhs0[9:])



@pytest.mark.filterwarnings("ignore:Tight layout not applied")  # 17 rows in a default figure
def test_response_plots():
    """The closed loop's response plots (python-control 0.10 refused a loop without
    inputs: ``input plotting requested but no inputs``); oracle: each drawn line is the
    response's own output or input row, labelled with its signal name."""
    matplotlib = pytest.importorskip("matplotlib")
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sc = mm.paper_scenario()
    s = interop.as_nlsys(sc.plant(VARIANT), _controller(sc), sc.reference(), x0=sc.x0())
    T = np.linspace(0.0, 0.05, 6)
    resp = s.response(T)
    np.testing.assert_array_equal(resp.inputs, np.zeros((4, 6)))
    try:
        axes = np.asarray(resp.plot().axes).reshape(-1)
        assert [ax.get_ylabel() for ax in axes] == (
            list(interop.STATE_LABELS) + list(interop.TORQUE_LABELS)
            + list(interop.DISTURBANCE_LABELS))
        for ax, row in zip(axes, list(resp.outputs) + list(resp.inputs), strict=True):
            np.testing.assert_array_equal(ax.get_lines()[0].get_xdata(), T)
            np.testing.assert_array_equal(ax.get_lines()[0].get_ydata(), row)
    finally:
        plt.close("all")


class _CountingPlant:
    """A plant whose ``derivative`` counts its calls and stops past a budget (bounded work:
    a solver that stalls fails the test at once instead of running for minutes)."""

    def __init__(self, plant, budget: int):
        self.plant, self.budget, self.calls = plant, budget, 0

    def derivative(self, t, x, u):
        """The wrapped plant's derivative, counted."""
        self.calls += 1
        if self.calls > self.budget:
            raise RuntimeError(f"more than {self.budget} right-hand sides")
        return self.plant.derivative(t, x, u)


def test_smoothed_loop_finishes_at_tight_tolerance():
    """``smooth=0.05`` lets ``rtol = atol = 1e-8`` finish a 3 s response of the paper's
    robust adaptive law (its sign terms stalled the solver: more than 600 s) in bounded
    work: about 3000 right-hand sides, budget 4000. Oracle: mobman's own continuous-time
    simulator of the same law (``gains.replace(boundary_layer=0.05)``), classical RK4 at
    h = 2 ms, whose truncation error bounds the difference: below 1e-6 on the
    positions and angles, 2e-4 on the speeds (7e-5 rad/s on theta2_dot, the largest;
    16 times less at h = 1 ms), 5e-5 on the adaptive estimates."""
    sc = mm.paper_scenario()
    assert sc.gains.boundary_layer == 0.0  # the paper's sign()
    plant = _CountingPlant(sc.plant(VARIANT), budget=4000)
    s = interop.as_nlsys(plant, sc.controller("robust_adaptive"), sc.reference(), x0=sc.x0(),
                         smooth=0.05)
    T = np.arange(301) * 0.01
    resp = s.response(T, solve_ivp_kwargs={"rtol": 1e-8, "atol": 1e-8})
    assert resp.success and resp.time[-1] == pytest.approx(3.0)
    assert 1000 < plant.calls <= 4000
    ctrl = sc.controller("robust_adaptive", sc.gains.replace(boundary_layer=0.05))
    rk4 = make_plant("paper", sc.schedule(VARIANT), sc.disturbance(), dt=0.002)
    run = mm.simulate(rk4, ctrl, sc.reference(), sc.x0(), horizon=3.0, control_period=0.01,
                      mode="continuous")
    np.testing.assert_array_equal(run.t, T)
    err = np.abs(resp.states[:9].T - run.x[0]).max(axis=0)
    assert err[:5].max() < 1e-6 and err[5:].max() < 2e-4, err
    np.testing.assert_allclose(resp.states[9:].T, run.controller_state[0], atol=5e-5)


def test_smoothed_controller():
    """Oracle: the controller built with ``gains.replace(boundary_layer=eps)``."""
    sc = mm.paper_scenario()
    ctrl = sc.controller("robust_adaptive")
    smooth = interop.smoothed(ctrl, 0.05)
    assert smooth.gains.boundary_layer == 0.05 and ctrl.gains.boundary_layer == 0.0
    oracle = sc.controller("robust_adaptive", sc.gains.replace(boundary_layer=0.05))
    x0 = sc.x0()[None]
    ref = sc.reference()(0.7)
    np.testing.assert_array_equal(smooth(0.7, x0, ref, smooth.initial_state(1)).tau,
                                  oracle(0.7, x0, ref, oracle.initial_state(1)).tau)
    assert interop.smoothed(ctrl, None) is ctrl
    smooth_law = sc.controller("smooth_adaptive")  # no sign term, no boundary layer
    assert interop.smoothed(smooth_law, 0.05) is smooth_law
    for bad in (0, -0.1, float("nan"), float("inf"), "wide"):
        with pytest.raises(MobmanInputError, match="smooth must be a boundary layer > 0"):
            interop.smoothed(ctrl, bad)
    loop = interop.as_nlsys(sc.plant(VARIANT), ctrl, sc.reference(), smooth=0.05)
    u = np.concatenate([sc.x0(), interop.reference_vector(sc.reference(), 0.7)])
    np.testing.assert_array_equal(
        loop.controller.output(0.7, oracle.initial_state(1)[0], u),
        oracle(0.7, x0, ref, oracle.initial_state(1)).tau[0])


def test_initial_state_defaults_and_x0_none():
    """``response`` defaults X0 to the ``x0`` given to ``as_nlsys`` (oracle: the response
    from the explicit X0); ``X0=None`` given to python-control names X0 instead of
    ``cannot reshape array of size 0``."""
    sc = mm.paper_scenario()
    T = np.linspace(0.0, 0.02, 3)
    for name in ("robust_adaptive", "computed_torque"):
        ctrl = sc.controller(name, sc.gains.replace(boundary_layer=0.05))
        bare = interop.as_nlsys(sc.plant(VARIANT), ctrl, sc.reference())
        with pytest.raises(MobmanInputError, match=r"X0=systems\.initial_state\(x0\)"):
            ct.input_output_response(bare.closed_loop, T, X0=None)
        with pytest.raises(MobmanInputError, match="X0 not given and as_nlsys had no x0"):
            bare.response(T)
        with pytest.raises(MobmanInputError, match="no initial state: pass x0"):
            bare.initial_state()
        s = interop.as_nlsys(sc.plant(VARIANT), ctrl, sc.reference(), x0=sc.x0())
        np.testing.assert_array_equal(s.initial_state(), bare.initial_state(sc.x0()))
        explicit = ct.input_output_response(bare.closed_loop, T, X0=bare.initial_state(sc.x0()))
        np.testing.assert_array_equal(s.response(T).outputs, explicit.outputs)
    with pytest.raises(MobmanInputError, match=r"x0 must have shape \(9,\)"):
        interop.as_nlsys(sc.plant(VARIANT), _controller(sc), sc.reference(), x0=[0.0, 1.0])
