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
    assert s.closed_loop.ninputs == 0 and s.closed_loop.nstates == 9 + 8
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
