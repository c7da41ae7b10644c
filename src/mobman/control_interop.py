"""python-control interoperability: mobman's plant, reference and controllers as
:class:`control.NonlinearIOSystem` objects (extra ``mobman[control]``).

The module was called ``mobman.interop``; that name stays as an alias
(:mod:`mobman.interop`), since the README and the docs site showed it.

::

    import control as ct
    import mobman as mm
    from mobman.control_interop import as_nlsys

    sc = mm.paper_scenario()
    sys = as_nlsys(sc.plant("continuous"), sc.controller("robust_adaptive"), sc.reference(),
                   x0=sc.x0(), smooth=0.05)
    resp = sys.response(T)      # = ct.input_output_response(sys.closed_loop, T,
                                #       X0=sys.initial_state())
    resp.outputs                # (13, nt): the state, then the torques
    resp.plot()                 # the outputs over the (zero) disturbance inputs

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
closed loop   ``d_right, d_left, d_1, d_2``        the plant's outputs, then the torques
              (N m): input disturbances added to   (states: the plant's, then the
              the controller's torques at the      controller's)
              plant (``U=0``, python-control's
              default, is the loop unperturbed)
============  ===================================  =========================================

The disturbance inputs make the closed loop an ordinary python-control input/output
system: ``input_output_response`` records them and ``TimeResponseData.plot()`` draws the
outputs above them (a loop without inputs cannot be plotted: python-control 0.10 raises
``input plotting requested but no inputs``). The scenario's own disturbance
(``sc.disturbance()``, on the plant's generalised forces) stays inside the plant.

**Tight tolerances** (``smooth=``): the paper's robust terms use ``sign(z)`` and
``sign(r)`` (Eqs. 45-46), so the right-hand side jumps wherever ``z`` or ``r`` crosses 0;
an adaptive solver asked for ``rtol=1e-8`` then shrinks its step at every chattering
crossing and a 3 s response does not finish. ``smooth=eps`` (in :func:`as_nlsys` and
:func:`controller_nlsys`, or :func:`smoothed` on a controller) replaces the sign by the
saturation ``clip(s / eps, -1, 1)``, the gains' ``boundary_layer`` (the same law as
``sc.controller(name, sc.gains.replace(boundary_layer=eps))`` in :func:`mobman.simulate`):
continuous, with the sign's value wherever ``|s| >= eps``. The loop is then smooth
enough for any tolerance (``rtol=1e-8`` over 3 s: about 3000 right-hand sides), and
agrees with ``mobman.simulate(..., mode="continuous")`` of the same smoothed controller
to the simulator's own RK4 error. Laws without a sign term are unaffected
(``computed_torque`` ignores the boundary layer; ``smooth_adaptive``, whose parameters
have none, is returned as it is).

**Initial state:** ``ct.input_output_response`` needs ``X0``, the closed loop's
``9 + ns`` states (the plant's, then the controller's: :meth:`MobmanSystems.initial_state`).
:meth:`MobmanSystems.response` defaults it to the ``x0`` given to :func:`as_nlsys`;
``X0=None`` given to python-control itself raises :class:`~mobman.errors.MobmanInputError`
naming ``X0`` (python-control would pass an empty state on).

The interconnection is the *continuous-time* loop (the controller evaluated at every
instant, its state integrated with the plant's), i.e. ``mobman.simulate(...,
mode="continuous")``; python-control cannot mix it with the sampled (zero-order-hold)
controller of the paper's 0.01 s loop, which :func:`mobman.simulate` runs. Only ODE
plants (``paper``, ``symbolic``) have a derivative to offer; MuJoCo steps itself.

The systems are pure: ``updfcn`` and ``outfcn`` call the plant's ``derivative`` and the
controller's law on a batch of one. The controller and the reference remember their last
evaluation only to answer python-control's repeated calls at the same instant and state
(the interconnection asks each output several times per right-hand side): the same
arguments give the same numbers, computed once.
"""

from __future__ import annotations

import dataclasses
import math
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
#: The closed loop's inputs (N m): disturbances added to the torques of :data:`TORQUE_LABELS`.
DISTURBANCE_LABELS = ("d_right", "d_left", "d_1", "d_2")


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


def _state(x, n: int, system: str) -> FloatArray:
    """Return a system's state as floats, checking that it has its ``n`` values.

    Parameters
    ----------
    x : array_like or None
        The state python-control passes.
    n : int
        Its expected number of values.
    system : str
        The system's name, for the message.

    Returns
    -------
    ndarray, shape (n,)
        The state.

    Raises
    ------
    MobmanInputError
        Another number of values: python-control was given no (or a short) initial state,
        e.g. ``X0=None``; the message names ``X0`` and how to build it.
    """
    raw = np.asarray([] if x is None else x)
    if raw.dtype == object or raw.size != n:  # X0=None reaches the systems as an object
        got = "no state" if raw.dtype == object else f"a state of {raw.size} values"
        raise MobmanInputError(
            f"system {system!r} got {got}, expected {n} values: give "
            "input_output_response the closed loop's initial state, X0=systems.initial_state("
            "x0) (the plant's 9 values, then the controller's), or call systems.response(T), "
            "which defaults X0 to the x0 given to as_nlsys (X0=None is no initial state)"
        )
    return raw.astype(float).reshape(-1)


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


def smoothed(controller, smooth: float | None):
    """Return a controller with its sign terms replaced by a boundary-layer saturation.

    Parameters
    ----------
    controller : Controller
        A mobman controller.
    smooth : float or None
        The boundary layer ``eps > 0``: ``sign(s)`` becomes ``clip(s / eps, -1, 1)``
        (the gains' ``boundary_layer``); ``None`` returns ``controller`` itself.

    Returns
    -------
    Controller
        The controller with ``gains.boundary_layer = smooth``; ``controller`` itself for
        ``None`` or for a law whose parameters have no ``boundary_layer`` (no sign term:
        ``smooth_adaptive``).

    Raises
    ------
    MobmanInputError
        ``smooth`` not a finite number > 0.
    """
    if smooth is None:
        return controller
    try:
        eps = float(smooth)
    except (TypeError, ValueError):
        eps = math.nan
    if not (math.isfinite(eps) and eps > 0):
        raise MobmanInputError(f"smooth must be a boundary layer > 0 (or None), got {smooth!r}")
    gains = getattr(controller, "gains", None)
    if not hasattr(gains, "boundary_layer"):
        return controller
    return dataclasses.replace(controller, gains=gains.replace(boundary_layer=eps))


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
        Inputs :data:`DISTURBANCE_LABELS` (torque disturbances, N m); outputs the plant
        state then the torques; states the plant's then the controller's.
    controller_initial : ndarray, shape (ns,)
        The controller's initial state.
    x0 : ndarray, shape (9,), optional
        The plant's initial state (e.g. ``scenario.x0()``), the default of
        :meth:`initial_state` and :meth:`response`.
    """

    plant: Any
    reference: Any
    controller: Any
    closed_loop: Any
    controller_initial: FloatArray
    x0: FloatArray | None = None

    def initial_state(self, x0: FloatArray | None = None) -> FloatArray:
        """Return the closed loop's initial state.

        Parameters
        ----------
        x0 : array_like, shape (9,), optional
            Canonical initial state of the plant; default the ``x0`` given to
            :func:`as_nlsys`.

        Returns
        -------
        ndarray, shape (9 + ns,)
            ``[x0, controller initial state]``.

        Raises
        ------
        MobmanInputError
            ``x0`` not of 9 components, or none given here nor to :func:`as_nlsys`.
        """
        if x0 is None:
            x0 = self.x0
        if x0 is None:
            raise MobmanInputError(
                "no initial state: pass x0 (the plant's 9 values, e.g. scenario.x0()) here "
                "or to as_nlsys(..., x0=...)")
        x0 = np.asarray(x0, dtype=float).reshape(-1)
        if x0.shape != (9,):
            raise MobmanInputError(f"x0 must have shape (9,), got {x0.shape}")
        return np.concatenate([x0, self.controller_initial])

    def response(self, T, U=0.0, X0=None, **kwargs):
        """Return the closed loop's response, ``ct.input_output_response`` with a default X0.

        Parameters
        ----------
        T : array_like, shape (nt,)
            Times, s.
        U : float or array_like, shape (4, nt), optional
            The disturbance inputs :data:`DISTURBANCE_LABELS` (N m); default 0.
        X0 : array_like, optional
            The closed loop's initial state (``9 + ns`` values); default
            :meth:`initial_state` of the ``x0`` given to :func:`as_nlsys`.
        **kwargs
            Passed to ``control.input_output_response`` (``solve_ivp_method``,
            ``solve_ivp_kwargs``, ``params`` ...).

        Returns
        -------
        control.TimeResponseData
            The response (``.plot()`` draws it).

        Raises
        ------
        MobmanInputError
            No ``X0`` and no ``x0`` given to :func:`as_nlsys`.
        """
        ct = _control()
        if X0 is None:
            try:
                X0 = self.initial_state()
            except MobmanInputError:
                raise MobmanInputError(
                    "X0 not given and as_nlsys had no x0: pass X0=systems.initial_state(x0) "
                    "or as_nlsys(..., x0=scenario.x0())") from None
        return ct.input_output_response(self.closed_loop, T, U, X0, **kwargs)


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
        A plant without a ``derivative`` (MuJoCo steps itself); when simulated, a state
        of other than 9 values (no ``X0`` given to python-control).
    MissingExtraError
        Without python-control.
    """
    ct = _control()
    if not hasattr(plant, "derivative"):
        raise MobmanInputError(
            f"plant {getattr(plant, 'name', plant)!r} has no derivative (only ODE plants such "
            "as 'paper' and 'symbolic' can be a python-control system)"
        )
    n = len(STATE_LABELS)

    def updfcn(t, x, u, params):
        # the plant is batch-first: one sample in, its derivative out
        return plant.derivative(float(t), _state(x, n, name)[None],
                                np.asarray(u, float)[None])[0]

    def outfcn(t, x, u, params):
        return _state(x, n, name)

    return ct.nlsys(updfcn, outfcn, inputs=list(TORQUE_LABELS), outputs=list(STATE_LABELS),
                    states=list(STATE_LABELS), name=name)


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
    last: dict = {}

    def outfcn(t, x, u, params):
        t = float(t)
        if last.get("t") != t:  # python-control asks several times per instant
            last["t"], last["r"] = t, reference_vector(reference, t)
        return last["r"].copy()

    return ct.nlsys(None, outfcn, inputs=0, outputs=list(REFERENCE_LABELS), name=name)


def controller_nlsys(controller, *, name: str | None = None, smooth: float | None = None):
    """Return a mobman controller as a continuous-time python-control system.

    Parameters
    ----------
    controller : Controller
        The controller; its state is integrated as ``x_dot = state_dot``.
    name : str, optional
        System name (default: the controller's name).
    smooth : float, optional
        Boundary layer replacing the law's sign terms (:func:`smoothed`); default the law
        as given.

    Returns
    -------
    control.NonlinearIOSystem
        Inputs :data:`STATE_LABELS` + :data:`REFERENCE_LABELS`, outputs
        :data:`TORQUE_LABELS`, states ``controller.state_labels`` (none for a static law).

    Raises
    ------
    MobmanInputError
        A bad ``smooth``; when simulated, a state of another size (no ``X0``).
    MissingExtraError
        Without python-control.
    """
    ct = _control()
    controller = smoothed(controller, smooth)
    ns = int(controller.state_size)
    labels = list(getattr(controller, "state_labels", ()) or [f"c{j}" for j in range(ns)])
    name = name or getattr(controller, "name", "controller")
    last: dict = {}

    def law(t, c, u):
        c, u = _state(c, ns, name), np.asarray(u, dtype=float)
        key = (float(t), c.tobytes(), u.tobytes())
        if last.get("key") != key:  # the same instant, state and inputs: the same law
            out = controller(float(t), u[None, :9], reference_samples(u[9:]), c.reshape(1, ns))
            last["key"] = key
            last["tau"] = np.array(out.tau, dtype=float)[0]
            last["state_dot"] = np.array(out.state_dot, dtype=float).reshape(1, ns)[0]
        return last

    def updfcn(t, c, u, params):
        return law(t, c, u)["state_dot"].copy()

    def outfcn(t, c, u, params):
        return law(t, c, u)["tau"].copy()

    kw = {"states": labels} if ns else {}  # a static law (no state) is an output map only
    return ct.nlsys(updfcn if ns else None, outfcn,
                    inputs=list(STATE_LABELS) + list(REFERENCE_LABELS),
                    outputs=list(TORQUE_LABELS), name=name, **kw)


def as_nlsys(plant, controller, reference, *, name: str = "mobman", x0=None,
             smooth: float | None = None):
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
    x0 : array_like, shape (9,), optional
        The plant's initial state (e.g. ``scenario.x0()``): the default initial state of
        :meth:`MobmanSystems.response` and :meth:`MobmanSystems.initial_state`.
    smooth : float, optional
        Boundary layer ``eps > 0`` replacing the controllers' sign terms by
        ``clip(s / eps, -1, 1)`` (:func:`smoothed`), so that tight solver tolerances
        finish; default the laws as given.

    Returns
    -------
    MobmanSystems or dict of str to MobmanSystems
        The systems; a dict keyed by controller name (or the dict's keys) for several.
        The closed loop's inputs are :data:`DISTURBANCE_LABELS`, added to the torques.

    Raises
    ------
    MobmanInputError
        Several controllers with the same name (pass a dict), a plant without a
        derivative, an ``x0`` not of 9 values, or a bad ``smooth``.
    MissingExtraError
        Without python-control.
    """
    kw = {"x0": x0, "smooth": smooth}
    if isinstance(controller, dict):
        return {k: as_nlsys(plant, c, reference, name=f"{name}_{k}", **kw)
                for k, c in controller.items()}
    if isinstance(controller, (list, tuple)):
        names = [getattr(c, "name", str(i)) for i, c in enumerate(controller)]
        if len(set(names)) != len(names):
            raise MobmanInputError(
                f"controllers must have distinct names, got {names}; pass a dict instead")
        return {n: as_nlsys(plant, c, reference, name=f"{name}_{n}", **kw)
                for n, c in zip(names, controller)}
    ct = _control()
    p = plant_nlsys(plant)
    r = reference_nlsys(reference)
    c = controller_nlsys(controller, smooth=smooth)
    outs = list(STATE_LABELS) + list(TORQUE_LABELS)
    # the disturbances enter the plant's inputs, summed with the controller's torques
    loop = ct.interconnect([p, r, c], inplist=[f"{p.name}.{u}" for u in TORQUE_LABELS],
                           inputs=list(DISTURBANCE_LABELS), outlist=outs, outputs=outs,
                           name=name)
    init = np.asarray(controller.initial_state(1), dtype=float)[0]
    systems = MobmanSystems(p, r, c, loop, init)
    if x0 is not None:
        systems = dataclasses.replace(systems, x0=systems.initial_state(x0)[:9])
    return systems


__all__ = ["DISTURBANCE_LABELS", "REFERENCE_LABELS", "STATE_LABELS", "TORQUE_LABELS",
           "MobmanSystems", "as_nlsys", "controller_nlsys", "plant_nlsys", "reference_nlsys",
           "reference_samples", "reference_vector", "smoothed"]
