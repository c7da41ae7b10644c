"""Curved references: the printed law's steady error in closed form, and ``tracking="axle"``.

Why the printed law cannot track a circle exactly (``docs/curved_references.md``): Eq. (14)
and its unicycle reference live at C, ``d`` ahead of the no-slip axle, but C of the robot
is not a unicycle point (``C_dot = v [cos phi, sin phi] + d omega [-sin phi, cos phi]``).
Setting ``e_dot = 0`` in the error dynamics of ``kinematic_control`` with ``omega = omega_r``
and ``nu = nu_d + z`` gives the equilibrium::

    sin e3 = omega_r (d - z_v/k1 - omega_r z_w/(k1 k2 v_r)) / (v_r + k3 omega_r^2/(k1 k2))
    e2 = -(k3 sin e3 + z_w/v_r) / k2,    e1 = (omega_r e2 - z_v) / k1,
    |C_r - C| = hypot(e1, e2)            (Eq. 13 is a rotation of C_r - C)

``tracking="axle"`` applies the same law to the axle points (no ``- d omega`` term, the
``d`` becomes 0 above), so ``e = 0`` is the equilibrium when ``z = 0``.
"""

from __future__ import annotations

import dataclasses
import math
import sys
from pathlib import Path

import numpy as np
import pytest

import mobman as mm
from mobman.controllers.gains import ControllerGains
from mobman.controllers.kinematic import kinematic_control
from mobman.references import PlatformReferenceSample

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "docs"))
from curved_references import steady_errors  # noqa: E402  (the formula of the docs, one copy)

START = {"x0": 2.0, "y0": 2.0, "phi0": math.pi / 4}  # the paper's reference start
V_R, RADIUS = 0.5, 2.5  # omega_r = 0.2 rad/s
D = 0.3  # m, Table 1 d
CONTROLLERS = ("computed_torque", "robust", "robust_adaptive")
HORIZON = 40.0  # s
# Means over a whole number of the periods in the scenario: disturbance and arm
# reference 2 pi s, Table 1 parameters 4 pi s; a 5 s window biases the mean of these
# oscillations by up to 3 mrad in e3.
MEAN_WINDOW = 4 * math.pi  # s
SS_WINDOW = 5.0  # s, the steady-state window of the reports


def _controller(name: str, gains: ControllerGains):
    return getattr(mm, f"{name}_controller")(mm.TABLE1_NOMINAL, gains)


def _simulate(plant, name: str, platform, gains: ControllerGains, horizon: float = HORIZON):
    res = mm.simulate(plant, _controller(name, gains), mm.Reference(platform=platform),
                      mm.paper_scenario().x0(), horizon=horizon, backend="numpy")
    assert res.success[0], res.message[0]
    return res


def _exact_plant():
    """The paper model with the controller's own (nominal) parameters, no disturbance."""
    return mm.paper_plant(mm.TABLE1_NOMINAL)


def _scenario_plant():
    sc = mm.paper_scenario()
    return sc.plant(sc.model.default_variant)


def _window(res, seconds: float) -> np.ndarray:
    return res.t >= res.t[-1] - seconds - 1e-9


def _xy(res) -> np.ndarray:
    q_vd = np.asarray(res.q_vd)
    q_vd = q_vd if q_vd.ndim == 3 else q_vd[None]
    return np.hypot(q_vd[..., 0] - res.x[..., 0], q_vd[..., 1] - res.x[..., 1])[0]


def _heading(res) -> np.ndarray:
    q_vd = np.asarray(res.q_vd)
    q_vd = q_vd if q_vd.ndim == 3 else q_vd[None]
    return ((q_vd[..., 2] - res.x[..., 2] + np.pi) % (2 * np.pi) - np.pi)[0]


def _rms(a: np.ndarray) -> float:
    return float(np.sqrt(np.mean(a * a)))


def _gains(tracking: str) -> ControllerGains:
    """The scenario's gains with the printed law, or the consistent option for curved
    paths: axle tracking plus the nominal Coriolis term in Eq. (43) (``coriolis=True``;
    without it the robust laws' sign relay, bounded by Theta^T Psi of about 4 N m, cannot
    supply the steady yaw moment gamma omega v of about 8 N m on the circle, leaving
    ``z_w`` of about -0.08 rad/s and 3-5 cm of x-y error)."""
    g = mm.paper_scenario().gains
    return g.replace(tracking="axle", coriolis=True) if tracking == "axle" else g.replace(tracking=tracking)


# --- the formula --------------------------------------------------------------------------


@pytest.mark.parametrize("omega_r", [0.2, -0.35, 0.05])
@pytest.mark.parametrize("z", [(0.0, 0.0), (0.03, -0.12)])
def test_closed_form_is_an_equilibrium_of_the_error_dynamics(omega_r, z):
    """Oracle: the definition of an equilibrium. Placing C at the closed-form errors from
    the reference (Eq. 13 inverted), with ``omega = omega_r`` and ``v`` such that
    ``nu = nu_d + z``, ``kinematic_control`` returns ``e_dot = 0`` and ``omega_d = omega_r - z_w``."""
    k1, k2, k3 = 10.0, 5.0, 4.0
    p = steady_errors(V_R, omega_r, D, k1, k2, k3, z_v=z[0], z_w=z[1])
    e1, e2, e3 = p["e1"], p["e2"], p["e3"]
    x_r, y_r, phi_r = 1.0, -2.0, 0.7
    phi = phi_r - e3
    c, s = math.cos(phi), math.sin(phi)
    x, y = x_r - (c * e1 - s * e2), y_r - (s * e1 + c * e2)  # e = R(phi)^T (C_r - C)
    ref = PlatformReferenceSample(np.array([x_r, y_r, phi_r]), np.array([V_R, omega_r]), np.zeros(2))
    v = V_R * math.cos(e3) + k1 * e1 + z[0]
    out = kinematic_control(np.array([[x, y, phi]]), np.array([[v, omega_r]]), ref, k1, k2, k3, D)
    np.testing.assert_allclose(out.e[0], [e1, e2, e3], atol=1e-12)
    np.testing.assert_allclose(out.e_dot[0], 0.0, atol=1e-12)
    np.testing.assert_allclose(out.nu_d[0], [v - z[0], omega_r - z[1]], atol=1e-12)
    assert p["xy"] == pytest.approx(math.hypot(x_r - x, y_r - y), abs=1e-12)


def test_closed_form_numbers_for_the_issue_circle():
    """Oracle: hand evaluation of the formula for Table 1 gains, ``v_r = 0.5``,
    ``omega_r = 0.2``, ``d = 0.3``: ``sin e3 = 0.06 / 0.5032``; close to the geometric
    lag ``atan(d omega_r / v_r) = 0.1194`` of C's velocity behind the heading."""
    p = steady_errors(V_R, V_R / RADIUS, D, 10.0, 5.0, 4.0)
    assert math.sin(p["e3"]) == pytest.approx(0.06 / 0.5032, rel=1e-12)
    assert p["e3"] == pytest.approx(0.11952, abs=1e-5)
    assert p["e2"] == pytest.approx(-0.8 * 0.06 / 0.5032, rel=1e-12)
    assert p["e1"] == pytest.approx(0.02 * p["e2"], rel=1e-12)
    assert p["xy"] == pytest.approx(0.09541, abs=1e-5)
    assert abs(p["e3"] - math.atan(D * 0.2 / V_R)) < 1e-3
    zero = steady_errors(V_R, V_R / RADIUS, D, 10.0, 5.0, 4.0, tracking="axle")
    assert zero == {"e1": 0.0, "e2": 0.0, "e3": 0.0, "xy": 0.0}


# --- the printed law, simulated --------------------------------------------------------------


def test_printed_law_circle_on_exact_model_has_the_closed_form_steady_error():
    """Oracle: the closed form with ``z = 0``. Computed torque on the exact model without
    disturbance tracks ``nu_d`` exactly (linear error ODE), so the printed kinematic law
    sits at its equilibrium: mean errors over the last 4 pi s equal ``(e1, e2, e3)`` to
    1e-4 (observed: 1e-5, the ZOH at 100 Hz), and the x-y distance is constant."""
    res = _simulate(_exact_plant(), "computed_torque", mm.circle(V_R, RADIUS, **START), _gains("printed"))
    w = _window(res, MEAN_WINDOW)
    p = steady_errors(V_R, V_R / RADIUS, D, 10.0, 5.0, 4.0)
    np.testing.assert_allclose(res.e_platform[0, w].mean(axis=0), [p["e1"], p["e2"], p["e3"]], atol=1e-4)
    xy = _xy(res)[w]
    assert _rms(xy) == pytest.approx(p["xy"], abs=1e-4)
    assert xy.max() - xy.min() < 1e-4
    np.testing.assert_allclose(res.z[0, w].mean(axis=0), 0.0, atol=1e-4)


@pytest.mark.parametrize("name", CONTROLLERS)
def test_printed_law_circle_steady_error_of_each_controller_follows_closed_form(name):
    """Oracle: the closed form. On the paper scenario's default plant (Table 1
    uncertainty, disturbances) every controller keeps the heading error the formula
    predicts with ``z = 0`` (0.1195 rad; observed within 1 mrad: ``z`` enters only through
    ``z_v / k1`` and ``omega_r z_w / (k1 k2 v_r)``, a few 1e-3 of ``d``), tolerance 2 mrad;
    and the x-y error the formula predicts from the controller's own steady velocity error
    ``z`` (mean over the last 4 pi s; the robust laws leave ``z_w`` of -0.08 to -0.13 rad/s
    because Eq. 43 omits the Coriolis term), within 5 % (observed <= 1.5 %; the adaptive
    law's Theta_hat still drifts)."""
    res = _simulate(_scenario_plant(), name, mm.circle(V_R, RADIUS, **START), _gains("printed"))
    w = _window(res, MEAN_WINDOW)
    e = res.e_platform[0, w].mean(axis=0)
    z = res.z[0, w].mean(axis=0)
    p0 = steady_errors(V_R, V_R / RADIUS, D, 10.0, 5.0, 4.0)
    pz = steady_errors(V_R, V_R / RADIUS, D, 10.0, 5.0, 4.0, z_v=float(z[0]), z_w=float(z[1]))
    assert abs(e[2] - p0["e3"]) < 2e-3
    assert abs(_heading(res)[w].mean() - p0["e3"]) < 2e-3
    assert _rms(_xy(res)[w]) == pytest.approx(pz["xy"], rel=0.05)
    assert e[1] == pytest.approx(pz["e2"], rel=0.05)
    assert abs(e[0] - pz["e1"]) < 5e-4


# --- the consistent option -----------------------------------------------------------------


def test_printed_is_the_default_and_the_reference_of_a_line_does_not_depend_on_d():
    """Oracle: the contract of the option. ``tracking`` defaults to ``"printed"`` (also in
    the paper scenario), and on a straight line (``omega_r = 0``) a reference whose C is
    ``d`` ahead of its unicycle is the printed reference itself (C_r(0) = (x0, y0), same
    heading), so the paper's figures cannot change through the reference."""
    assert ControllerGains().tracking == "printed"
    assert mm.paper_scenario().gains.tracking == "printed"
    line = mm.straight_line()
    shifted = dataclasses.replace(line, d=D)
    for t in (0.0, 1.3, 7.0, 19.99):
        np.testing.assert_allclose(shifted(t).q_vd, line(t).q_vd, atol=1e-12)


def _paths(d: float) -> dict:
    return {
        "circle": dataclasses.replace(mm.circle(V_R, RADIUS, **START), d=d),
        "figure-eight": dataclasses.replace(mm.figure_eight(V_R, period=20.0, **START), d=d),
    }


@pytest.mark.parametrize("path", ["circle", "figure-eight"])
@pytest.mark.parametrize("name", CONTROLLERS)
def test_axle_tracking_converges_to_zero_steady_error(name, path):
    """Oracle: the equilibrium ``e = 0`` of the unicycle error dynamics at the axle
    (Kanayama's law, asymptotically stable for ``v_r > 0``) and exact dynamics: with
    ``tracking="axle"``, a reference whose unicycle drives the axle (``d = 0.3``), the exact
    model and no disturbance, the last-5-s RMS of the x-y distance of C is below 1 mm and
    of the heading below 1 mrad (the report's "visible error" threshold) on a circle and on
    a figure-eight of period 20 s. Observed with the Coriolis feed-forward of the axle
    option: 0.03-0.17 mm and 0.05-0.3 mrad (the robust law's sign relay at 100 Hz is the
    largest); the printed law leaves 4-20 cm and 0.12-0.26 rad on the same runs."""
    res = _simulate(_exact_plant(), name, _paths(D)[path], _gains("axle"))
    w = _window(res, SS_WINDOW)
    assert _rms(_xy(res)[w]) < 1e-3
    assert _rms(_heading(res)[w]) < 1e-3


@pytest.mark.parametrize("name", CONTROLLERS)
def test_printed_default_on_the_paper_line_is_unchanged_by_the_option(name):
    """Oracle: the closed form for ``omega_r = 0`` (zero equilibrium for both options) and
    the option's contract: on the paper's straight line and the exact model, the printed
    default and the axle option both end below 1 mm / 1 mrad
    (observed 0.06-0.2 mm; they differ only in the transient)."""
    out = {}
    for tracking, d in (("printed", 0.0), ("axle", D)):
        res = _simulate(_exact_plant(), name, dataclasses.replace(mm.straight_line(), d=d), _gains(tracking),
                        horizon=20.0)
        w = _window(res, SS_WINDOW)
        out[tracking] = (_rms(_xy(res)[w]), _rms(_heading(res)[w]))
        assert out[tracking][0] < 1e-3 and out[tracking][1] < 1e-3, (tracking, out[tracking])
