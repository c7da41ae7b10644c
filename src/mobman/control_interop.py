"""python-control interoperability: mobman's plant, reference and controllers as
:class:`control.NonlinearIOSystem` objects (extra ``mobman[control]``).

The module was called ``mobman.interop``; that name stays as an alias
(:mod:`mobman.interop`), since the README and the docs site showed it.

::

    import control as ct
    import mobman as mm
    from mobman.control_interop import as_nlsys

    sc = mm.paper_scenario()
    sys = as_nlsys(sc.plant("continuous"), sc.controller("robust_adaptive"), sc.reference())
    resp = ct.input_output_response(sys.closed_loop, T, X0=sys.initial_state(sc.x0()))
    resp.outputs  # (13, nt): the state, then the torques

Signals are connected by name (python-control's ``interconnect`` matches them):

============  ===================================  =========================================
system        inputs                               outputs (states)
============  ===================================  =========================================
plant         ``tau_right, tau_left, tau_1,        ``x, y, phi, theta1, theta2, v, omega,
              tau_2`` (N m)                        theta1_dot, theta2_dot`` (the state, also
                                                   its outputs; m, rad, m/s, rad/s)
reference     none (a function of time)            ``x_r, y_r, phi_r, v_r, omega_r, v_r_dot,
                                                   omega_r_dot, theta1_d, theta2_d,
                                                   theta1_d_dot, theta2_d_dot, theta1_d_ddot,
                                                   theta2_d_ddot``
controller    the plant's outputs and the          the torques (states: the controller's own,
              reference's outputs                  e.g. ``Theta1_hat_0 .. Theta2_hat_3``)
============  ===================================  =========================================

The interconnection is the *continuous-time* loop (the controller evaluated at every
instant, its state integrated with the plant's), i.e. ``mobman.simulate(...,
mode="continuous")``; python-control cannot mix it with the sampled (zero-order-hold)
controller of the paper's 0.01 s loop, which :func:`mobman.simulate` runs. Only ODE
plants (``paper``, ``symbolic``) have a derivative to offer; MuJoCo steps itself.

The systems are pure: ``updfcn`` and ``outfcn`` call the plant's ``derivative`` and the
controller's law on a batch of one, with no state kept between calls.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from mobman.errors import MissingExtraError, MobmanInputError

FloatArray = npt.NDArray[np.float64]

STATE_LABELS = ("x", "y", "phi", "theta1", "theta2", "v", "omega", "theta1_dot", "theta2_dot")
TORQUE_LABELS = ("tau_right", "tau_left", "tau_1", "tau_2")
REFERENCE_LABELS = ("x_r", "y_r", "phi_r", "v_r", "omega_r", "v_r_dot", "omega_r_dot",
                    "theta1_d", "theta2_d", "theta1_d_dot", "theta2_d_dot", "theta1_d_ddot",
                    "theta2_d_ddot")


def _control():
    """Return the ``control`` module (python-control).

    Returns
    -------
    module
        ``control``.

    Raises
    ------
    MissingExtraError
        When python-control is not installed: ``pip install 'mobman[control]'``.
    """
    try:
        import control
    except ImportError:
        raise MissingExtraError("control", "control",
                                "mobman.control_interop (python-control systems)") from None
    return control


def reference_vector(reference, t: float) -> FloatArray:
    """Return the 13 reference signals at a time.

    Parameters
    ----------
    reference : Reference
        A mobman reference (one sample).
    t : float
        Time, s.

    Returns
    -------
    ndarray, shape (13,)
        :data:`REFERENCE_LABELS` in order.
    """
    rp, ra = reference(t)
    parts = [(rp.q_vd, 3), (rp.nu_r, 2), (rp.nu_r_dot, 2), (ra.q_rd, 2), (ra.q_rd_dot, 2),
             (ra.q_rd_ddot, 2)]
    return np.concatenate([np.asarray(a, dtype=float).reshape(-1, n)[0] for a, n in parts])


def reference_samples(r: FloatArray):
    """Return the reference samples a controller takes, from the 13 reference signals.

    Parameters
    ----------
    r : array_like, shape (13,)
        :data:`REFERENCE_LABELS` in order.

    Returns
    -------
    tuple of (PlatformReferenceSample, ArmReferenceSample)
        Arrays ``(1, k)``.
    """
    from mobman.references import ArmReferenceSample, PlatformReferenceSample

    r = np.asarray(r, dtype=float)

    def p(i, j):
        return r[None, i:j]  # a batch of one: the controllers are batch-first

    return (PlatformReferenceSample(p(0, 3), p(3, 5), p(5, 7)),
            ArmReferenceSample(p(7, 9), p(9, 11), p(11, 13)))


@dataclass(frozen=True)
class MobmanSystems:
    """The three systems and their interconnection.

    Parameters
    ----------
    plant : control.NonlinearIOSystem
        Inputs the torques, states and outputs the canonical state.
    reference : control.NonlinearIOSystem
        No inputs, no states; outputs the reference signals.
    controller : control.NonlinearIOSystem
        Inputs state and reference, outputs the torques, states the controller's own.
    closed_loop : control.InterconnectedSystem
        No inputs; outputs the plant state then the torques; states the plant's then the
        controller's.
    controller_initial : ndarray, shape (ns,)
        The controller's initial state.
    """

    plant: Any
    reference: Any
    controller: Any
    closed_loop: Any
    controller_initial: FloatArray

    def initial_state(self, x0: FloatArray) -> FloatArray:
        """Return the closed loop's initial state.

        Parameters
        ----------
        x0 : array_like, shape (9,)
            Canonical initial state of the plant.

        Returns
        -------
        ndarray, shape (9 + ns,)
            ``[x0, controller initial state]``.

        Raises
        ------
        MobmanInputError
            ``x0`` not of 9 components.
        """
        x0 = np.asarray(x0, dtype=float).reshape(-1)
        if x0.shape != (9,):
            raise MobmanInputError(f"x0 must have shape (9,), got {x0.shape}")
        return np.concatenate([x0, self.controller_initial])


def plant_nlsys(plant, *, name: str = "plant"):
    """Return a plant as a python-control system.

    Parameters
    ----------
    plant : ReducedODEPlant
        An ODE plant (``paper`` or ``symbolic``): it has a ``derivative``.
    name : str
        System name.

    Returns
    -------
    control.NonlinearIOSystem
        Inputs :data:`TORQUE_LABELS` (N m); states and outputs :data:`STATE_LABELS`.

    Raises
    ------
    MobmanInputError
        A plant without a ``derivative`` (MuJoCo steps itself).
    MissingExtraError
        Without python-control.
    """
    ct = _control()
    if not hasattr(plant, "derivative"):
        raise MobmanInputError(
            f"plant {getattr(plant, 'name', plant)!r} has no derivative (only ODE plants such "
            "as 'paper' and 'symbolic' can be a python-control system)"
        )

    def updfcn(t, x, u, params):
        # the plant is batch-first: one sample in, its derivative out
        return plant.derivative(float(t), np.asarray(x, float)[None],
                                np.asarray(u, float)[None])[0]

    return ct.nlsys(updfcn, lambda t, x, u, params: x, inputs=list(TORQUE_LABELS),
                    outputs=list(STATE_LABELS), states=list(STATE_LABELS), name=name)


def reference_nlsys(reference, *, name: str = "reference"):
    """Return a reference as a static python-control system of time.

    Parameters
    ----------
    reference : Reference
        A mobman reference (one sample).
    name : str
        System name.

    Returns
    -------
    control.NonlinearIOSystem
        No inputs, no states; outputs :data:`REFERENCE_LABELS`.

    Raises
    ------
    MissingExtraError
        Without python-control.
    """
    ct = _control()
    return ct.nlsys(None, lambda t, x, u, params: reference_vector(reference, float(t)),
                    inputs=0, outputs=list(REFERENCE_LABELS), name=name)


def controller_nlsys(controller, *, name: str | None = None):
    """Return a mobman controller as a continuous-time python-control system.

    Parameters
    ----------
    controller : Controller
        The controller; its state is integrated as ``x_dot = state_dot``.
    name : str, optional
        System name (default: the controller's name).

    Returns
    -------
    control.NonlinearIOSystem
        Inputs :data:`STATE_LABELS` + :data:`REFERENCE_LABELS`, outputs
        :data:`TORQUE_LABELS`, states ``controller.state_labels`` (none for a static law).

    Raises
    ------
    MissingExtraError
        Without python-control.
    """
    ct = _control()
    ns = int(controller.state_size)
    labels = list(getattr(controller, "state_labels", ()) or [f"c{j}" for j in range(ns)])

    def law(t, c, u):
        u = np.asarray(u, dtype=float)
        return controller(float(t), u[None, :9], reference_samples(u[9:]),
                          np.asarray(c, float).reshape(1, ns))

    def updfcn(t, c, u, params):
        return np.asarray(law(t, c, u).state_dot, dtype=float)[0]

    def outfcn(t, c, u, params):
        return np.asarray(law(t, c, u).tau, dtype=float)[0]

    kw = {"states": labels} if ns else {}  # a static law (no state) is an output map only
    return ct.nlsys(updfcn if ns else None, outfcn,
                    inputs=list(STATE_LABELS) + list(REFERENCE_LABELS),
                    outputs=list(TORQUE_LABELS),
                    name=name or getattr(controller, "name", "controller"), **kw)


def as_nlsys(plant, controller, reference, *, name: str = "mobman"):
    """Return the plant, the reference and a controller as python-control systems and their loop.

    Parameters
    ----------
    plant : ReducedODEPlant
        An ODE plant.
    controller : Controller, list or dict of Controller
        One controller, or several (one closed loop each).
    reference : Reference
        The reference.
    name : str
        Name of the closed loop (prefix of each loop's name for several controllers).

    Returns
    -------
    MobmanSystems or dict of str to MobmanSystems
        The systems; a dict keyed by controller name (or the dict's keys) for several.

    Raises
    ------
    MobmanInputError
        Several controllers with the same name (pass a dict), or a plant without a
        derivative.
    MissingExtraError
        Without python-control.
    """
    if isinstance(controller, dict):
        return {k: as_nlsys(plant, c, reference, name=f"{name}_{k}")
                for k, c in controller.items()}
    if isinstance(controller, (list, tuple)):
        names = [getattr(c, "name", str(i)) for i, c in enumerate(controller)]
        if len(set(names)) != len(names):
            raise MobmanInputError(
                f"controllers must have distinct names, got {names}; pass a dict instead")
        return {n: as_nlsys(plant, c, reference, name=f"{name}_{n}")
                for n, c in zip(names, controller)}
    ct = _control()
    p = plant_nlsys(plant)
    r = reference_nlsys(reference)
    c = controller_nlsys(controller)
    outs = list(STATE_LABELS) + list(TORQUE_LABELS)
    loop = ct.interconnect([p, r, c], inplist=[], outlist=outs, outputs=outs, name=name)
    init = np.asarray(controller.initial_state(1), dtype=float)[0]
    return MobmanSystems(p, r, c, loop, init)


__all__ = ["REFERENCE_LABELS", "STATE_LABELS", "TORQUE_LABELS", "MobmanSystems", "as_nlsys",
           "controller_nlsys", "plant_nlsys", "reference_nlsys", "reference_samples",
           "reference_vector"]
