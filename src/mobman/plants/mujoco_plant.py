"""The physical robot of :mod:`mobman.plants.geometry` in MuJoCo (extra ``mobman[mujoco]``).

This plant does not integrate the reduced equations: MuJoCo integrates the full
rigid-body system (a free-floating chassis, two wheels, two links; ``nq = 11``,
``nv = 10``) and the nonholonomic constraint comes from *friction contact* of the
wheels with the ground. It therefore checks everything the reduced models assume —
rolling without slipping, a flat chassis, the Eq. (12) kinematics — instead of
building it in. The robot (frames, bodies, inertias) is exactly the one of
:mod:`mobman.plants.geometry`; the modelling choices that MuJoCo needs on top of it::

    wheels    spheres of radius r on the wheel bodies (one contact point straight below
              the axle; condim 3: normal + 2 tangential friction directions, friction
              ``friction`` (default 10), no torsional/rolling friction). A cylinder
              touches a plane in several points that fight each other: in the test
              manoeuvre its lateral slip was 0.5 m/s against 3e-3 m/s for the sphere.
    casters   4 frictionless spheres (condim 1: normal force only) fixed to the chassis
              at ``caster_reach`` from G, front/left/back/right, just touching the
              ground. They carry part of the weight and keep the chassis flat (the
              0.3 m track alone tips over with the arm reaching ~2 m) without adding
              any horizontal force, so the planar dynamics are those of the reduced
              models.
    contacts  the wheel and caster geoms have ``priority=1`` so that their own condim,
              friction, solref and solimp are used (MuJoCo otherwise takes the max of
              the two geoms' condim and friction, which would give the casters the
              floor's friction). ``solref = (contact_timeconst, 1)`` with
              ``contact_timeconst = 2 * timestep`` by default, the stiffest value MuJoCo
              allows.
    solver    elliptic friction cones (pyramidal ones slipped 20x more), Newton
              solver, RK4 integrator, timestep 1 ms (``implicitfast`` is 1st order and
              gave 3-8x larger deviations from the symbolic plant at the same step).
              ``noslip_iterations`` is left at 0: it *increased* the slip (3x) here.
    arm       link geoms are visual only (contype = conaffinity = 0).
    inertias  explicit ``<inertial pos mass diaginertia>`` on every body, the values of
              :class:`~mobman.plants.geometry.Geometry`; geoms carry no mass.

Why slip is not zero: MuJoCo's contact constraints act on accelerations ``J qacc``
and drop the ``J_dot qvel`` term (for a rolling wheel on a turning robot the
centripetal acceleration ``v omega`` of the contact point); the velocity feedback of the
soft constraint (``b = 2 / (dmax timeconst)``) then holds a steady slip velocity of about
``|J_dot qvel| / b``, i.e. proportional to ``contact_timeconst``. With the defaults it is
about 1e-3 m/s per m/s^2 of lateral acceleration (see :func:`slip_and_tilt`).

Internal state ``X (nbatch, NX)`` (one MuJoCo state per sample)::

    X[:, 0:11]   qpos: G position (3, m), chassis quaternion (4), wheel angles
                 psi_right, psi_left (rad), theta1, theta2 (rad)
    X[:, 11:21]  qvel: G velocity in the world frame (3, m/s), chassis angular velocity
                 in the chassis frame (3, rad/s), psi_dot_right, psi_dot_left,
                 theta1_dot, theta2_dot (rad/s)
    X[:, 21:31]  qacc_warmstart (the constraint solver's warm start, so that advancing
                 from X is a pure function of X)
    X[:, 31]     phi, the unwrapped heading (rad) at the last measurement (the
                 quaternion only gives phi modulo 2 pi)

Canonical state (:func:`canonical_from_mujoco`): ``(x, y)`` is C = G + d x_P,
``phi`` the heading of x_P, ``v = v_G . x_P``, ``omega`` the world-vertical component of
the chassis angular velocity, the joints as they are.

Inputs and disturbances (Eq. 4 conventions): ``u = [tau_right, tau_left, tau_1,
tau_2]`` drive four ``motor`` actuators (gear 1, no control limits); ``tau_d1`` acts as
the generalised force ``-tau_d1`` on ``(x, y, phi)`` of C, i.e. the world force
``(-tau_d1[0], -tau_d1[1], 0)`` at C plus the yaw torque ``-tau_d1[2]`` (applied with
``xfrc_applied`` at the chassis centre of mass G, with the moment ``(C - G) x F``);
``tau_d2`` as ``-tau_d2`` on the joint dofs (``qfrc_applied``). Both, and a time-varying
parameter schedule (body masses and inertias), are evaluated at the midpoint of each
physics step and held over it.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np
import numpy.typing as npt

from mobman.disturbances import zero_disturbance
from mobman.errors import MissingExtraError, MobmanInputError
from mobman.params import PARAMETER_FIELDS, ParameterSchedule, RobotParams, as_schedule
from mobman.plants.base import Failure, ODEChecks, StepReport, check_state, check_substeps
from mobman.plants.geometry import Geometry

FloatArray = npt.NDArray[np.float64]

# ---- layout of the MuJoCo model and of the internal state -------------------------------

NQ_MJ = 11  # qpos size: free joint (7) + 2 wheels + 2 joints
NV_MJ = 10  # qvel size: free joint (6) + 2 wheels + 2 joints
NX_MJ = NQ_MJ + 2 * NV_MJ + 1  # internal state size (see the module docstring)

_QPOS = slice(0, NQ_MJ)
_QVEL = slice(NQ_MJ, NQ_MJ + NV_MJ)
_WARM = slice(NQ_MJ + NV_MJ, NQ_MJ + 2 * NV_MJ)
_PHI = NQ_MJ + 2 * NV_MJ

#: Names of the MuJoCo joints in qpos order, and of the actuators in ``u`` order.
JOINT_NAMES = ("base", "wheel_right", "wheel_left", "theta1", "theta2")
ACTUATOR_NAMES = ("tau_right", "tau_left", "tau_1", "tau_2")
BODY_NAMES = ("chassis", "wheel_right", "wheel_left", "link1", "link2")

INTEGRATORS = ("RK4", "implicitfast", "implicit", "Euler")

DEFAULT_TIMESTEP = 1e-3  # s
DEFAULT_FRICTION = 10.0  # wheel-ground Coulomb coefficient (high: "no slip")
DEFAULT_CASTER_RADIUS = 0.05  # m

#: Parameters that may vary in time in the MuJoCo plant (they are body masses,
#: inertias and gravity, which MuJoCo reads from the model at every step); the
#: geometric ones (l1, l2, r, R, d) fix the kinematic tree and must be constant.
TIME_VARYING_OK = ("m0", "m1", "m2", "Iw", "I0", "I1", "I2", "g")

#: The assumption fields of :class:`Geometry` (those without a Table 1 counterpart).
_ASSUMPTION_DEFAULTS: dict[str, float] = {
    f.name: f.default
    for f in dataclasses.fields(Geometry)
    if f.name not in PARAMETER_FIELDS and f.default is not dataclasses.MISSING
}


def _import_mujoco() -> Any:
    """``import mujoco`` or raise the install hint."""
    try:
        import mujoco
    except ImportError as exc:
        raise MissingExtraError("mujoco", "mujoco", "The MuJoCo plant") from exc
    return mujoco


# ---- validation -------------------------------------------------------------------------


def _resolve_assumptions(geometry_assumptions: Mapping[str, float] | None) -> dict[str, float]:
    given = dict(geometry_assumptions or {})
    unknown = sorted(set(given) - set(_ASSUMPTION_DEFAULTS))
    if unknown:
        raise MobmanInputError(
            f"geometry_assumptions has unknown keys {unknown}; expected a subset of "
            f"{sorted(_ASSUMPTION_DEFAULTS)}"
        )
    out = {**_ASSUMPTION_DEFAULTS, **{k: float(v) for k, v in given.items()}}
    for name, value in out.items():
        if not (math.isfinite(value) and value >= 0):
            raise MobmanInputError(
                f"geometry_assumptions.{name} must be a finite value >= 0, got {value}"
            )
    return out


@dataclass(frozen=True)
class MujocoSettings:
    """Simulation settings of the MuJoCo model (not physical parameters of the robot).

    Parameters
    ----------
    timestep : float, optional
        Physics step (s), > 0; default 1e-3.
    integrator : str, optional
        One of :data:`INTEGRATORS`; default ``"RK4"``.
    friction : float, optional
        Wheel-ground Coulomb coefficient, > 0; default 10.
    contact_timeconst : float or None, optional
        Time constant of the soft contacts (s), >= ``2 * timestep``; ``None`` (default):
        ``2 * timestep``, the stiffest MuJoCo allows.
    caster_radius : float, optional
        Radius of the caster spheres (m), > 0; default 0.05.

    Raises
    ------
    MobmanInputError
        A value out of those ranges or an unknown integrator.
    """

    timestep: float = DEFAULT_TIMESTEP
    integrator: str = "RK4"
    friction: float = DEFAULT_FRICTION
    contact_timeconst: float | None = None
    caster_radius: float = DEFAULT_CASTER_RADIUS

    def __post_init__(self) -> None:
        if not (math.isfinite(self.timestep) and self.timestep > 0):
            raise MobmanInputError(
                f"timestep must be a positive number of seconds, got {self.timestep}"
            )
        if self.integrator not in INTEGRATORS:
            raise MobmanInputError(
                f"integrator must be one of {list(INTEGRATORS)}, got {self.integrator!r}"
            )
        if not (math.isfinite(self.friction) and self.friction > 0):
            raise MobmanInputError(f"friction must be a positive coefficient, got {self.friction}")
        if self.contact_timeconst is not None and not (
            math.isfinite(self.contact_timeconst) and self.contact_timeconst >= 2 * self.timestep
        ):
            raise MobmanInputError(
                f"contact_timeconst must be >= 2 * timestep = {2 * self.timestep} s (MuJoCo "
                f"clamps smaller values), got {self.contact_timeconst}"
            )
        if not (math.isfinite(self.caster_radius) and self.caster_radius > 0):
            raise MobmanInputError(
                f"caster_radius must be a positive length (m), got {self.caster_radius}"
            )

    @property
    def timeconst(self) -> float:
        """float: the contact time constant in use (s), ``contact_timeconst`` or ``2 * timestep``."""
        return 2.0 * self.timestep if self.contact_timeconst is None else self.contact_timeconst


def _body_inertials(geom: Geometry) -> dict[str, tuple[float, tuple[float, float, float]]]:
    """``{body: (mass (kg), diaginertia (kg m^2) in the body frame)}`` from :class:`Geometry`.

    Body frames: chassis and wheels x_P forward, y_P left (the wheel axle), z_P up;
    link 1 x along the bar; link 2 z along the link (hanging down at theta2 = 0).
    """
    ax = geom.link_axial_inertia
    return {
        "chassis": (geom.chassis_mass, (geom.I0 / 2, geom.I0 / 2, geom.I0)),
        "wheel_right": (geom.mw, (geom.Iw / 2, geom.Iw, geom.Iw / 2)),
        "wheel_left": (geom.mw, (geom.Iw / 2, geom.Iw, geom.Iw / 2)),
        "link1": (geom.m1, (ax, geom.I1, geom.I1)),
        "link2": (geom.m2, (geom.I2, geom.I2, ax)),
    }


def _check_inertials(inertials: Mapping[str, tuple[float, tuple[float, float, float]]]) -> None:
    """MuJoCo's compile-time rules: positive mass and inertia, triangle inequality."""
    for body, (mass, (a, b, c)) in inertials.items():
        if not (mass > 0 and min(a, b, c) > 0):
            raise MobmanInputError(
                f"the MuJoCo model needs a positive mass and inertia for body {body!r}, got "
                f"mass {mass} kg, diaginertia {[a, b, c]} kg m^2"
            )
        tol = 1e-12 * (a + b + c)
        if a + b < c - tol or a + c < b - tol or b + c < a - tol:
            raise MobmanInputError(
                f"the inertia of body {body!r} violates the triangle inequality, got diaginertia "
                f"{[a, b, c]} kg m^2 (for link 2 this means I2 < link_axial_inertia / 2)"
            )


def _f(x: float) -> str:
    return repr(float(x))


def build_mjcf(
    params: RobotParams,
    *,
    geometry_assumptions: Mapping[str, float] | None = None,
    settings: MujocoSettings | None = None,
) -> str:
    """Return the MJCF (XML) of the physical robot for scalar ``params`` (one batch element).

    The model is described in the module docstring; the robot starts at the world origin
    with heading 0 and all joints 0.

    Parameters
    ----------
    params : RobotParams
        Scalar parameters (one batch element).
    geometry_assumptions : mapping of str to float, optional
        Overrides of the assumption fields of :class:`Geometry` (``mw`` kg,
        ``mast_height`` m, ``link_axial_inertia`` kg m^2, ``caster_reach`` m).
    settings : MujocoSettings, optional
        Simulation settings; default :class:`MujocoSettings`.

    Returns
    -------
    str
        The MJCF document.

    Raises
    ------
    MobmanInputError
        Parameters or assumptions :meth:`Geometry.from_params` rejects, inadmissible body
        inertias, a caster radius above ``r`` or a caster reach within ``R + r``.
    """
    st = settings or MujocoSettings()
    geom = Geometry.from_params(params, **_resolve_assumptions(geometry_assumptions))
    inertials = _body_inertials(geom)
    _check_inertials(inertials)
    if not st.caster_radius <= geom.r:
        raise MobmanInputError(
            f"caster_radius must not exceed the wheel radius r = {geom.r} m, got {st.caster_radius}"
        )
    if not geom.caster_reach > geom.R + geom.r:
        raise MobmanInputError(
            f"caster_reach must exceed R + r = {geom.R + geom.r} m (outside the wheels), "
            f"got {geom.caster_reach}"
        )

    def inertial(body: str, pos: str) -> str:
        mass, (a, b, c) = inertials[body]
        return f'<inertial pos="{pos}" mass="{_f(mass)}" diaginertia="{_f(a)} {_f(b)} {_f(c)}"/>'

    r, rc, reach = geom.r, st.caster_radius, geom.caster_reach
    contact = f'priority="1" solref="{_f(st.timeconst)} 1" solimp="0.9 0.95 0.001 0.5 2"'
    casters = "\n".join(
        f'      <geom name="caster_{name}" type="sphere" size="{_f(rc)}" '
        f'pos="{_f(reach * cx)} {_f(reach * cy)} {_f(rc - r)}" condim="1" friction="0 0 0" '
        f'{contact} rgba="0.5 0.5 0.5 1"/>'
        for name, cx, cy in (("front", 1, 0), ("left", 0, 1), ("back", -1, 0), ("right", 0, -1))
    )
    wheel_geom = (
        f'<geom type="sphere" size="{_f(r)}" condim="3" friction="{_f(st.friction)} 0 0" '
        f'{contact} rgba="0.1 0.1 0.1 1"/>'
    )
    visual = 'contype="0" conaffinity="0"'
    return f"""<mujoco model="mobman">
  <compiler angle="radian" autolimits="true" inertiafromgeom="false"/>
  <option timestep="{_f(st.timestep)}" gravity="0 0 {_f(-geom.g)}" integrator="{st.integrator}"
          cone="elliptic" solver="Newton"/>
  <worldbody>
    <geom name="floor" type="plane" size="0 0 1" condim="1" rgba="0.8 0.8 0.8 1"/>
    <body name="chassis" pos="0 0 {_f(r)}">
      <freejoint name="base"/>
      {inertial("chassis", "0 0 0")}
      <geom name="chassis_plate" type="box" size="{_f(geom.d + 0.1)} {_f(geom.R)} 0.02"
            pos="{_f(geom.d / 2)} 0 0" {visual} rgba="0.2 0.4 0.8 1"/>
      <geom name="mast" type="capsule" size="0.02" {visual}
            fromto="{_f(geom.d)} 0 0 {_f(geom.d)} 0 {_f(geom.mast_height - r)}"/>
{casters}
      <body name="wheel_right" pos="0 {_f(-geom.R)} 0">
        <joint name="wheel_right" type="hinge" axis="0 1 0"/>
        {inertial("wheel_right", "0 0 0")}
        {wheel_geom}
      </body>
      <body name="wheel_left" pos="0 {_f(geom.R)} 0">
        <joint name="wheel_left" type="hinge" axis="0 1 0"/>
        {inertial("wheel_left", "0 0 0")}
        {wheel_geom}
      </body>
      <body name="link1" pos="{_f(geom.d)} 0 {_f(geom.mast_height - r)}">
        <joint name="theta1" type="hinge" axis="0 0 1"/>
        {inertial("link1", f"{_f(geom.l1 / 2)} 0 0")}
        <geom type="capsule" fromto="0 0 0 {_f(geom.l1)} 0 0" size="0.03" {visual}
              rgba="0.8 0.4 0.2 1"/>
        <body name="link2" pos="{_f(geom.l1)} 0 0">
          <joint name="theta2" type="hinge" axis="0 -1 0"/>
          {inertial("link2", f"0 0 {_f(-geom.l2)}")}
          <geom type="capsule" fromto="0 0 0 0 0 {_f(-geom.l2)}" size="0.025" {visual}
                rgba="0.8 0.6 0.2 1"/>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="tau_right" joint="wheel_right" gear="1"/>
    <motor name="tau_left" joint="wheel_left" gear="1"/>
    <motor name="tau_1" joint="theta1" gear="1"/>
    <motor name="tau_2" joint="theta2" gear="1"/>
  </actuator>
</mujoco>
"""


def build_model(
    params: RobotParams,
    *,
    geometry_assumptions: Mapping[str, float] | None = None,
    settings: MujocoSettings | None = None,
) -> Any:
    """Return the compiled ``mujoco.MjModel`` of :func:`build_mjcf` (layout checked).

    Parameters
    ----------
    params : RobotParams
        Scalar parameters (one batch element).
    geometry_assumptions : mapping of str to float, optional
        Overrides of the assumption fields of :class:`Geometry` (``mw`` kg,
        ``mast_height`` m, ``link_axial_inertia`` kg m^2, ``caster_reach`` m).
    settings : MujocoSettings, optional
        Simulation settings.

    Returns
    -------
    mujoco.MjModel
        The model, with MuJoCo's auto-reset after a warning disabled where the release
        has the flag.

    Raises
    ------
    MissingExtraError
        MuJoCo is not installed (``pip install 'mobman[mujoco]'``).
    MobmanInputError
        As for :func:`build_mjcf`.
    """
    mujoco = _import_mujoco()
    model = mujoco.MjModel.from_xml_string(
        build_mjcf(params, geometry_assumptions=geometry_assumptions, settings=settings)
    )
    _check_layout(mujoco, model)
    # keep the bad state after a MuJoCo warning instead of a silent reset to qpos0 (the
    # plant detects warnings either way); the flag does not exist in older releases
    autoreset = getattr(mujoco.mjtDisableBit, "mjDSBL_AUTORESET", None)
    if autoreset is not None:
        model.opt.disableflags |= int(autoreset)
    return model


def _full_mass_matrix(mujoco: Any, model: Any, data: Any, out: FloatArray) -> None:
    """Dense ``M (nv, nv)`` into ``out``: ``mj_fullM(m, d, dst)`` in MuJoCo 4, ``mj_fullM(m,
    dst, d.qM)`` in MuJoCo 3."""
    if hasattr(data, "qM"):
        mujoco.mj_fullM(model, out, data.qM)
    else:
        mujoco.mj_fullM(model, data, out)


def _check_layout(mujoco: Any, model: Any) -> None:
    """The index constants of this module match the compiled model."""
    qadr = [
        model.jnt_qposadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, n)]
        for n in JOINT_NAMES
    ]
    vadr = [
        model.jnt_dofadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, n)]
        for n in JOINT_NAMES
    ]
    bid = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, n) for n in BODY_NAMES]
    if (model.nq, model.nv, qadr, vadr, bid) != (
        NQ_MJ,
        NV_MJ,
        [0, 7, 8, 9, 10],
        [0, 6, 7, 8, 9],
        [1, 2, 3, 4, 5],
    ):
        raise RuntimeError(
            f"unexpected MuJoCo model layout: nq {model.nq}, nv {model.nv}, qpos addresses "
            f"{qadr}, dof addresses {vadr}, body ids {bid}"
        )


def _write_inertials(model: Any, geom: Geometry) -> None:
    """Body masses and inertias (and gravity) of ``model`` from ``geom`` (no checks)."""
    for body_id, (mass, inertia) in enumerate(_body_inertials(geom).values(), start=1):
        model.body_mass[body_id] = mass
        model.body_inertia[body_id] = inertia
    model.opt.gravity[2] = -geom.g


# ---- pure state conversions -------------------------------------------------------------


def _col(value: object) -> FloatArray:
    """A parameter as an array that broadcasts against the batch axis of ``(..., n)``."""
    return np.asarray(value, dtype=float)


def _rotation(quat: FloatArray) -> FloatArray:
    """Rotation matrices ``(..., 3, 3)``, body to world, of quaternions ``(..., 4)`` [w, x, y, z]."""
    w, x, y, z = np.moveaxis(quat / np.linalg.norm(quat, axis=-1, keepdims=True), -1, 0)
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
            np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
            np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
        ],
        -2,
    )


def _wrap(angle: FloatArray) -> FloatArray:
    return (angle + np.pi) % (2 * np.pi) - np.pi


def mujoco_from_canonical(x: FloatArray, p: RobotParams) -> FloatArray:
    """Return the MuJoCo internal state from the canonical state.

    The chassis is flat with G at axle height ``r`` (wheel and caster spheres exactly
    touching the ground), velocities consistent with rolling: ``v_G = v x_P``, yaw
    rate ``omega``, ``psi_dot = (v +/- R omega) / r`` (right, left); wheel angles 0,
    warm start 0.

    Parameters
    ----------
    x : ndarray, shape ``(nbatch, 9)``
        Canonical state ``[x, y, phi, theta1, theta2, v, omega, theta1_dot, theta2_dot]``
        of C (m, m, rad, rad, rad, m/s, rad/s, rad/s, rad/s).
    p : RobotParams
        Parameters (``r``, ``R``, ``d`` used); fields floats or ``(nbatch,)``.

    Returns
    -------
    ndarray, shape ``(nbatch, NX_MJ)``
        Internal state (layout in the module docstring).

    Raises
    ------
    MobmanInputError
        ``x`` of another shape.
    """
    x = np.asarray(x, dtype=float)
    if x.ndim != 2 or x.shape[1] != 9:
        raise MobmanInputError(f"x0 must have shape (nbatch, 9), got {x.shape}")
    r, R, d = _col(p.r), _col(p.R), _col(p.d)
    X = np.zeros((x.shape[0], NX_MJ))
    phi, v, omega = x[:, 2], x[:, 5], x[:, 6]
    c, s = np.cos(phi), np.sin(phi)
    X[:, 0] = x[:, 0] - d * c  # G = C - d x_P
    X[:, 1] = x[:, 1] - d * s
    X[:, 2] = r
    X[:, 3] = np.cos(phi / 2)
    X[:, 6] = np.sin(phi / 2)
    X[:, 9:11] = x[:, 3:5]
    qv = X[:, _QVEL]
    qv[:, 0] = v * c
    qv[:, 1] = v * s
    qv[:, 5] = omega
    qv[:, 6] = (v + R * omega) / r  # rolling, geometry.py
    qv[:, 7] = (v - R * omega) / r
    qv[:, 8:10] = x[:, 7:9]
    X[:, _PHI] = phi
    return X


def canonical_from_mujoco(X: FloatArray, p: RobotParams) -> FloatArray:
    """Return the canonical state from MuJoCo internal states.

    ``(x, y) = C = G + d x_P``; ``phi`` the heading of x_P, unwrapped against
    ``X[..., 31]``; ``v = v_G . x_P``; ``omega`` the vertical component of the chassis
    angular velocity; joints from qpos/qvel.

    Parameters
    ----------
    X : ndarray, shape ``(..., nbatch, NX_MJ)``
        Internal states (a run's history works).
    p : RobotParams
        Parameters (``d`` used); fields floats or ``(nbatch,)``.

    Returns
    -------
    ndarray, shape ``(..., nbatch, 9)``
        Canonical states (m, m, rad, rad, rad, m/s, rad/s, rad/s, rad/s).
    """
    X = np.asarray(X, dtype=float)
    Rm = _rotation(X[..., 3:7])
    xP = Rm[..., :, 0]
    d = _col(p.d)
    out = np.empty(X.shape[:-1] + (9,))
    out[..., 0] = X[..., 0] + d * xP[..., 0]
    out[..., 1] = X[..., 1] + d * xP[..., 1]
    yaw = np.arctan2(xP[..., 1], xP[..., 0])
    out[..., 2] = X[..., _PHI] + _wrap(yaw - X[..., _PHI])
    out[..., 3:5] = X[..., 9:11]
    qv = X[..., _QVEL]
    out[..., 5] = np.einsum("...i,...i->...", qv[..., 0:3], xP)
    out[..., 6] = np.einsum("...i,...i->...", Rm[..., 2, :], qv[..., 3:6])  # world z of R w_body
    out[..., 7:9] = qv[..., 8:10]
    return out


class SlipAndTilt(NamedTuple):
    """Constraint violations of the MuJoCo state.

    Parameters
    ----------
    lateral_slip : ndarray, shape ``(..., nbatch)``
        Lateral velocity of G, ``v_G . y_P`` (m/s); equals ``A_v q_v_dot`` at C (Eq. 3).
    wheel_slip_right : ndarray, shape ``(..., nbatch)``
        Velocity along x_P of the right wheel's material point in contact with the
        ground (m/s): ``v_center . x_P - r psi_dot`` plus the chassis rotation terms.
    wheel_slip_left : ndarray, shape ``(..., nbatch)``
        The same for the left wheel (m/s).
    tilt : ndarray, shape ``(..., nbatch)``
        Angle between z_P and the vertical (rad), roll and pitch together.
    """

    lateral_slip: FloatArray
    wheel_slip_right: FloatArray
    wheel_slip_left: FloatArray
    tilt: FloatArray


def slip_and_tilt(X: FloatArray, p: RobotParams) -> SlipAndTilt:
    """Return the constraint violations (:class:`SlipAndTilt`) of MuJoCo internal states.

    Parameters
    ----------
    X : ndarray, shape ``(..., nbatch, NX_MJ)``
        Internal states (a run's history works).
    p : RobotParams
        Parameters (``r``, ``R`` used).

    Returns
    -------
    SlipAndTilt
        Each field ``(..., nbatch)``.
    """
    X = np.asarray(X, dtype=float)
    Rm = _rotation(X[..., 3:7])
    xP, yP, zP = Rm[..., :, 0], Rm[..., :, 1], Rm[..., :, 2]
    qv = X[..., _QVEL]
    vG = qv[..., 0:3]
    w = np.einsum("...ij,...j->...i", Rm, qv[..., 3:6])  # chassis angular velocity, world
    r, R = _col(p.r)[..., None], _col(p.R)[..., None]
    down = np.broadcast_to(np.array([0.0, 0.0, -1.0]), vG.shape) * r

    def contact_speed(side: float, psi_dot: FloatArray) -> FloatArray:
        # wheel centre G + side R y_P; contact point r straight below it
        v_centre = vG + np.cross(w, side * R * yP)
        w_wheel = w + psi_dot[..., None] * yP
        v_contact = v_centre + np.cross(w_wheel, down)
        return np.einsum("...i,...i->...", v_contact, xP)

    return SlipAndTilt(
        lateral_slip=np.einsum("...i,...i->...", vG, yP),
        wheel_slip_right=contact_speed(-1.0, qv[..., 6]),
        wheel_slip_left=contact_speed(1.0, qv[..., 7]),
        tilt=np.arccos(np.clip(zP[..., 2], -1.0, 1.0)),
    )


# ---- constrained mass matrix and bias (cross-check against the reduced models) --------


def rolling_basis(phi: FloatArray, p: RobotParams) -> FloatArray:
    """Return the rolling basis ``G(q)``: ``qvel = G w`` for a flat rolling robot.

    ``w = [v, omega, theta1_dot, theta2_dot]``; MuJoCo's free joint has its linear
    velocity in the world frame and its angular velocity in the body frame.

    Parameters
    ----------
    phi : ndarray, shape ``(nbatch,)``
        Heading (rad).
    p : RobotParams
        Parameters (``r``, ``R`` used).

    Returns
    -------
    ndarray, shape ``(nbatch, NV_MJ, 4)``
        ``G`` (dimensionless; 1/m and 1 in the wheel rows).
    """
    phi = np.asarray(phi, dtype=float)
    r, R = np.broadcast_to(_col(p.r), phi.shape), np.broadcast_to(_col(p.R), phi.shape)
    G = np.zeros(phi.shape + (NV_MJ, 4))
    G[..., 0, 0] = np.cos(phi)
    G[..., 1, 0] = np.sin(phi)
    G[..., 5, 1] = 1.0
    G[..., 6, 0] = 1.0 / r
    G[..., 6, 1] = R / r
    G[..., 7, 0] = 1.0 / r
    G[..., 7, 1] = -R / r
    G[..., 8, 2] = 1.0
    G[..., 9, 3] = 1.0
    return G


def rolling_basis_dot_w(phi: FloatArray, w: FloatArray) -> FloatArray:
    """Return ``G_dot w`` along the motion (derivative of :func:`rolling_basis` times ``w``).

    Only the world-frame velocity of G turns with the heading:
    ``d/dt (v x_P) - v_dot x_P = v omega (-sin phi, cos phi, 0)``.

    Parameters
    ----------
    phi : ndarray, shape ``(nbatch,)``
        Heading (rad).
    w : ndarray, shape ``(nbatch, 4)``
        ``[v, omega, theta1_dot, theta2_dot]`` (m/s, rad/s, rad/s, rad/s).

    Returns
    -------
    ndarray, shape ``(nbatch, NV_MJ)``
        ``G_dot w`` (m/s^2 in its two non-zero entries).
    """
    phi = np.asarray(phi, dtype=float)
    out = np.zeros(phi.shape + (NV_MJ,))
    vw = w[..., 0] * w[..., 1]
    out[..., 0] = -np.sin(phi) * vw
    out[..., 1] = np.cos(phi) * vw
    return out


def _sample_params(p: RobotParams, i: int, n: int) -> RobotParams:
    """The scalar parameters of sample ``i`` of a batch of ``n``."""
    values = {}
    for name in PARAMETER_FIELDS:
        v = np.asarray(getattr(p, name), dtype=float)
        if v.ndim == 0:
            values[name] = float(v)
        elif v.shape in ((n,), (1,)):
            values[name] = float(v[i if v.shape == (n,) else 0])
        else:
            raise MobmanInputError(
                f"params.{name} must be a scalar or of shape ({n},), got {v.shape}"
            )
    new = object.__new__(RobotParams)  # values already validated (or scheduled) upstream
    for name, value in values.items():
        object.__setattr__(new, name, value)
    return new


def reduced_mass_and_bias(
    params: RobotParams,
    q: FloatArray,
    nu: FloatArray,
    qr_dot: FloatArray,
    *,
    geometry_assumptions: Mapping[str, float] | None = None,
) -> tuple[FloatArray, FloatArray]:
    """Return MuJoCo's mass matrix and bias projected onto the rolling motions.

    For each state: set the flat rolling state (:func:`mujoco_from_canonical`),
    ``mj_forward``, take the full mass matrix ``M`` (``mj_fullM``) and ``qfrc_bias``
    (Coriolis, centripetal, gravity), and with ``qvel = G w``, ``qacc = G w_dot + G_dot w``::

        Mbar = G^T M G,     h = G^T (qfrc_bias + M G_dot w)

    so that ``Mbar w_dot + h = G^T qfrc_applied``, the same form as the reduced models
    (``h = -f`` with zero input). ``G^T`` removes the contact forces (they do no work on
    rolling motions) and with them gravity on the vertical, roll and pitch dofs.
    ``G_dot w`` (:func:`rolling_basis_dot_w`) is needed because MuJoCo's free-joint
    velocity is in the world frame and turns with the heading (a test checks it against
    finite differences).

    Parameters
    ----------
    params : RobotParams
        Parameters; fields floats or ``(nbatch,)`` (one model is built per distinct sample).
    q : ndarray, shape ``(nbatch, 5)`` or ``(5,)``
        ``[x, y, phi, theta1, theta2]`` (m, m, rad, rad, rad).
    nu : ndarray, shape ``(nbatch, 2)`` or ``(2,)``
        ``[v, omega]`` (m/s, rad/s).
    qr_dot : ndarray, shape ``(nbatch, 2)`` or ``(2,)``
        Joint rates (rad/s).
    geometry_assumptions : mapping of str to float, optional
        Overrides of the assumption fields of :class:`Geometry` (``mw`` kg,
        ``mast_height`` m, ``link_axial_inertia`` kg m^2, ``caster_reach`` m).

    Returns
    -------
    Mbar : ndarray, shape ``(nbatch, 4, 4)``
        Reduced mass matrix (``(4, 4)`` for 1-D inputs).
    h : ndarray, shape ``(nbatch, 4)``
        Velocity and gravity terms (N, N m, N m, N m) (``(4,)`` for 1-D inputs).

    Raises
    ------
    MissingExtraError
        MuJoCo is not installed.
    MobmanInputError
        Arrays of other shapes, or parameters :func:`build_mjcf` rejects.
    """
    mujoco = _import_mujoco()
    single = np.ndim(q) == 1
    q, nu, qr_dot = (np.atleast_2d(np.asarray(a, dtype=float)) for a in (q, nu, qr_dot))
    n = q.shape[0]
    if q.shape[1] != 5 or nu.shape != (n, 2) or qr_dot.shape != (n, 2):
        raise MobmanInputError(
            f"q, nu, qr_dot must have shapes (n, 5), (n, 2), (n, 2), got {q.shape}, {nu.shape}, "
            f"{qr_dot.shape}"
        )
    X = mujoco_from_canonical(np.concatenate([q, nu, qr_dot], axis=1), params)
    w = np.concatenate([nu, qr_dot], axis=1)
    G = rolling_basis(q[:, 2], params)
    Gdw = rolling_basis_dot_w(q[:, 2], w)
    Mbar, h = np.empty((n, 4, 4)), np.empty((n, 4))
    M = np.zeros((NV_MJ, NV_MJ))
    model, data, key = None, None, None
    for i in range(n):
        pi = _sample_params(params, i, n)
        if model is None or pi != key:
            model = build_model(pi, geometry_assumptions=geometry_assumptions)
            data = mujoco.MjData(model)
            key = pi
        data.qpos[:] = X[i, _QPOS]
        data.qvel[:] = X[i, _QVEL]
        mujoco.mj_forward(model, data)
        _full_mass_matrix(mujoco, model, data, M)
        Mbar[i] = G[i].T @ M @ G[i]
        h[i] = G[i].T @ (data.qfrc_bias + M @ Gdw[i])
    return (Mbar[0], h[0]) if single else (Mbar, h)


# ---- the plant --------------------------------------------------------------------------


@dataclass
class MujocoStepReport(StepReport):
    """:class:`StepReport` plus the contact diagnostics of the period, per sample.

    Parameters
    ----------
    code : ndarray of int8, shape ``(nbatch,)``
        :class:`Failure` values.
    time : ndarray, shape ``(nbatch,)``
        Time of the failure (s), NaN where OK.
    detail : list of str
        Ready messages ("" where none).
    info : ndarray, shape ``(nbatch, 5)``, optional
        Numbers for the messages.
    max_lateral_slip : ndarray, shape ``(nbatch,)``, optional
        Largest ``|lateral_slip|`` over the period's physics steps (m/s); NaN for
        inactive samples.
    max_wheel_slip : ndarray, shape ``(nbatch,)``, optional
        Largest ``|wheel slip|`` of either wheel (m/s).
    max_tilt : ndarray, shape ``(nbatch,)``, optional
        Largest tilt (rad).
    substeps : ndarray, shape ``(nbatch, nsub, 5)``, optional
        With ``MujocoPlant(record_substeps=True)``: ``[t (s), lateral_slip,
        wheel_slip_right, wheel_slip_left, tilt]`` after each physics step (NaN after a
        failure); None otherwise.
    """

    max_lateral_slip: FloatArray = field(default_factory=lambda: np.zeros(0))
    max_wheel_slip: FloatArray = field(default_factory=lambda: np.zeros(0))
    max_tilt: FloatArray = field(default_factory=lambda: np.zeros(0))
    substeps: FloatArray | None = None


@dataclass
class _Sample:
    model: Any
    data: Any
    geometry: Geometry
    inadmissible: str  # why the t = 0 masses/inertias cannot be simulated ("" if they can)


class MujocoPlant:
    """The physical robot in MuJoCo, behind the :class:`~mobman.plants.base.Plant` interface.

    Any MuJoCo warning (bad qacc, ...) or a non-finite state stops a sample, keeping its
    last good state; the others continue. One ``MjModel``/``MjData`` pair per sample,
    stepped in a Python loop (``mujoco.rollout`` cannot rewrite masses or pose-dependent
    forces between steps).

    Parameters
    ----------
    params : RobotParams or ParameterSchedule
        The *actual* parameters; fields scalar or ``(nbatch,)``. Only
        :data:`TIME_VARYING_OK` may vary in time; their body masses and inertias are
        rewritten before every physics step, at the step's midpoint.
    disturbance : callable, optional
        ``disturbance(t) -> (tau_d1, tau_d2)``, applied as in the module docstring;
        default none.
    timestep : float, optional
        Physics step (s); see :class:`MujocoSettings`.
    integrator : str, optional
        See :class:`MujocoSettings`.
    friction : float, optional
        See :class:`MujocoSettings`.
    contact_timeconst : float, optional
        See :class:`MujocoSettings`.
    caster_radius : float, optional
        See :class:`MujocoSettings`.
    geometry_assumptions : mapping of str to float, optional
        Overrides of :class:`Geometry`'s assumption fields.
    checks : ODEChecks, optional
        Divergence bounds (``max_condition`` unused).
    max_tilt : float, optional
        A chassis tilt beyond it (rad) stops the sample (``Failure.PLANT_ERROR``: it has
        left the planar regime); default 0.2.
    min_mass : float, optional
        A scheduled mass at or below it (kg) stops the sample with
        ``Failure.SINGULAR_MASS_MATRIX`` (MuJoCo cannot simulate a massless moving body;
        the paper's ``m2`` reaches 0 at ``t = 3 pi``); default 1e-6.
    min_inertia : float, optional
        The same for a scheduled inertia (kg m^2) (the paper's ``I2``); default 1e-6.
    record_substeps : bool, optional
        Keep the per-physics-step diagnostics in the report; default False.

    Raises
    ------
    MissingExtraError
        MuJoCo is not installed (``pip install 'mobman[mujoco]'``).
    MobmanInputError
        A geometric parameter varying in time, bad settings or assumptions, or a
        ``max_tilt``, ``min_mass`` or ``min_inertia`` that is not positive.
    """

    name = "mujoco"

    def __init__(
        self,
        params: RobotParams | ParameterSchedule,
        disturbance: Callable[[float], tuple[FloatArray, FloatArray]] | None = None,
        *,
        timestep: float = DEFAULT_TIMESTEP,
        integrator: str = "RK4",
        friction: float = DEFAULT_FRICTION,
        contact_timeconst: float | None = None,
        caster_radius: float = DEFAULT_CASTER_RADIUS,
        geometry_assumptions: Mapping[str, float] | None = None,
        checks: ODEChecks | None = None,
        max_tilt: float = 0.2,
        min_mass: float = 1e-6,
        min_inertia: float = 1e-6,
        record_substeps: bool = False,
    ) -> None:
        self._mujoco = _import_mujoco()
        self.params = as_schedule(params)
        bad = sorted(set(self.params.varying) - set(TIME_VARYING_OK))
        if bad:
            raise MobmanInputError(
                f"the MuJoCo plant cannot vary {bad} in time (they fix the kinematic tree); "
                f"time-varying parameters must be among {list(TIME_VARYING_OK)}"
            )
        self.disturbance = disturbance or zero_disturbance()
        self.settings = MujocoSettings(
            timestep, integrator, friction, contact_timeconst, caster_radius
        )
        self.geometry_assumptions = _resolve_assumptions(geometry_assumptions)
        self.checks = checks or ODEChecks()
        for name, value in (
            ("max_tilt", max_tilt),
            ("min_mass", min_mass),
            ("min_inertia", min_inertia),
        ):
            if not (math.isfinite(value) and value > 0):
                raise MobmanInputError(f"{name} must be a positive number, got {value}")
        self.max_tilt = float(max_tilt)
        self.min_mass = float(min_mass)
        self.min_inertia = float(min_inertia)
        self.record_substeps = bool(record_substeps)
        self._samples: list[_Sample] = []

    # -- models --------------------------------------------------------------------------

    def _geometry(self, p: RobotParams) -> Geometry:
        new = object.__new__(Geometry)  # from_params without its checks (done at build)
        for f in dataclasses.fields(Geometry):
            value = (
                getattr(p, f.name)
                if f.name in PARAMETER_FIELDS
                else self.geometry_assumptions[f.name]
            )
            object.__setattr__(new, f.name, float(value))
        return new

    def _ensure_samples(self, n: int) -> list[_Sample]:
        """One model per sample, compiled from the parameters at t = 0.

        Where those are not admissible to MuJoCo's compiler (a zero mass, an inertia
        violating the triangle inequality), the model is compiled with placeholder
        values and the actual ones are written afterwards (the sample then fails at its
        first step if they cannot be simulated). Compile-time constants derived from the
        masses (``dof_invweight0``, which only scales the soft-contact regularisation)
        stay those of the compiled values.
        """
        if len(self._samples) == n:
            return self._samples
        p0 = self.params(0.0)
        asm = self.geometry_assumptions
        samples = []
        for i in range(n):
            pi = _sample_params(p0, i, n)
            geom = self._geometry(pi)
            why = self._admissible(geom)
            try:
                if why:
                    raise MobmanInputError(why)
                model = build_model(pi, geometry_assumptions=asm, settings=self.settings)
            except MobmanInputError:
                ax = asm["link_axial_inertia"]
                placeholder = pi.replace(
                    m0=max(pi.m0, 2 * asm["mw"] + 1.0),
                    m1=max(pi.m1, 1.0),
                    m2=max(pi.m2, 1.0),
                    I0=max(pi.I0, 1.0),
                    I1=max(pi.I1, ax),
                    I2=max(pi.I2, ax),
                    Iw=max(pi.Iw, 1e-3),
                )
                model = build_model(placeholder, geometry_assumptions=asm, settings=self.settings)
                _write_inertials(model, geom)
            samples.append(_Sample(model, self._mujoco.MjData(model), geom, why))
        self._samples = samples
        return samples

    def _admissible(self, geom: Geometry) -> str:
        """Why MuJoCo cannot simulate ``geom``'s masses and inertias ("" if it can)."""
        bad = []
        for name, value, floor, unit in (
            ("m0 - 2 mw", geom.chassis_mass, self.min_mass, "kg"),
            ("m1", geom.m1, self.min_mass, "kg"),
            ("m2", geom.m2, self.min_mass, "kg"),
            ("I0", geom.I0, self.min_inertia, "kg m^2"),
            ("I1", geom.I1, self.min_inertia, "kg m^2"),
            ("I2", geom.I2, self.min_inertia, "kg m^2"),
            ("Iw", geom.Iw, self.min_inertia, "kg m^2"),
        ):
            if not value > floor:
                bad.append(f"{name} = {value:.3g} {unit} <= {floor:g} {unit}")
        return ", ".join(bad)

    # -- Plant interface -----------------------------------------------------------------

    def initial_state(self, x0: FloatArray) -> FloatArray:
        """Return the internal state from the canonical state (resting on the ground, rolling, no settling).

        Builds the per-sample MuJoCo models on first use.

        Parameters
        ----------
        x0 : ndarray, shape ``(nbatch, 9)``
            Canonical state (m, m, rad, rad, rad, m/s, rad/s, rad/s, rad/s).

        Returns
        -------
        ndarray, shape ``(nbatch, NX_MJ)``
            :func:`mujoco_from_canonical` with the parameters at ``t = 0``.

        Raises
        ------
        MobmanInputError
            ``x0`` of another shape, or parameters MuJoCo cannot simulate.
        """
        x0 = np.asarray(x0, dtype=float)
        if x0.ndim != 2 or x0.shape[1] != 9:
            raise MobmanInputError(f"x0 must have shape (nbatch, 9), got {x0.shape}")
        self._ensure_samples(x0.shape[0])
        return mujoco_from_canonical(x0, self.params(0.0))

    def measure(self, X: FloatArray) -> FloatArray:
        """Return the canonical state (:func:`canonical_from_mujoco`).

        Parameters
        ----------
        X : ndarray, shape ``(nbatch, NX_MJ)``
            Internal state.

        Returns
        -------
        ndarray, shape ``(nbatch, 9)``
            Canonical state.
        """
        return canonical_from_mujoco(X, self.params(0.0))

    def slip_and_tilt(self, X: FloatArray) -> SlipAndTilt:
        """Return :func:`slip_and_tilt` of internal states with this plant's parameters.

        Parameters
        ----------
        X : ndarray, shape ``(..., nbatch, NX_MJ)``
            Internal states.

        Returns
        -------
        SlipAndTilt
            Each field ``(..., nbatch)``.
        """
        return slip_and_tilt(X, self.params(0.0))

    def advance(
        self, t0: float, X: FloatArray, u: FloatArray, period: float, active: npt.NDArray[np.bool_]
    ) -> tuple[FloatArray, MujocoStepReport]:
        """Advance the ``active`` samples from ``t0`` to ``t0 + period`` under held ``u``.

        Parameters
        ----------
        t0 : float
            Start time (s).
        X : ndarray, shape ``(nbatch, NX_MJ)``
            Internal state.
        u : ndarray, shape ``(nbatch, 4)``
            ``[tau_right, tau_left, tau_1, tau_2]`` (N m).
        period : float
            Control period (s), a whole multiple of the MuJoCo timestep.
        active : ndarray of bool, shape ``(nbatch,)``
            Samples to advance.

        Returns
        -------
        X_new : ndarray, shape ``(nbatch, NX_MJ)``
            The new state; a failed sample keeps its last good state.
        report : MujocoStepReport
            Per-sample outcome and contact diagnostics.

        Raises
        ------
        MobmanInputError
            ``X`` of another shape, or a period that is not a whole number of timesteps.
        """
        mujoco = self._mujoco
        X = np.asarray(X, dtype=float)
        n = X.shape[0]
        if X.ndim != 2 or X.shape[1] != NX_MJ:
            raise MobmanInputError(f"X must have shape (nbatch, {NX_MJ}), got {X.shape}")
        u = np.broadcast_to(np.asarray(u, dtype=float), (n, 4))
        active = np.broadcast_to(np.asarray(active, dtype=bool), (n,))
        nsub = check_substeps(period, self.settings.timestep, name="MuJoCo timestep")
        h = period / nsub
        samples = self._ensure_samples(n)
        varying = not self.params.is_constant or bool(self.params.floors)
        p_t0 = self.params(0.0)
        r = np.broadcast_to(_col(p_t0.r), (n,))
        R = np.broadcast_to(_col(p_t0.R), (n,))
        d = np.broadcast_to(_col(p_t0.d), (n,))

        report = MujocoStepReport.ok(n)
        report.max_lateral_slip = np.where(active, 0.0, np.nan)
        report.max_wheel_slip = np.where(active, 0.0, np.nan)
        report.max_tilt = np.where(active, 0.0, np.nan)
        if self.record_substeps:
            report.substeps = np.full((n, nsub, 5), np.nan)
        live = active.copy()
        bad_u = live & ~np.all(np.isfinite(u), axis=1)
        if np.any(bad_u):  # caught here rather than by MuJoCo's bad-ctrl warning
            report.flag(
                bad_u,
                Failure.NON_FINITE,
                t0,
                [
                    f"non-finite input torque u = {u[i].tolist()} at t = {t0:.4f} s"
                    for i in np.flatnonzero(bad_u)
                ],
            )
            live &= ~bad_u
        loaded = live.copy()  # the samples whose MjData holds their state from here on
        for i in np.flatnonzero(loaded):
            s = samples[i]
            s.data.qpos[:] = X[i, _QPOS]
            s.data.qvel[:] = X[i, _QVEL]
            s.data.qacc_warmstart[:] = X[i, _WARM]
            s.data.qfrc_applied[:] = 0.0
            s.data.xfrc_applied[:] = 0.0
            s.data.ctrl[:] = u[i]
            s.data.time = t0
        warn0 = np.zeros(len(mujoco.mjtWarning.__members__) - 1, dtype=np.int64)

        for k in range(nsub):
            if not np.any(live):
                break
            t_mid = t0 + (k + 0.5) * h
            t_end = t0 + (k + 1) * h
            p_t = self.params(t_mid) if varying else None
            tau_d1, tau_d2 = self.disturbance(t_mid)
            tau_d1 = np.broadcast_to(np.asarray(tau_d1, dtype=float), (n, 3))
            tau_d2 = np.broadcast_to(np.asarray(tau_d2, dtype=float), (n, 2))
            bad_d = live & ~(
                np.all(np.isfinite(tau_d1), axis=1) & np.all(np.isfinite(tau_d2), axis=1)
            )
            if np.any(bad_d):
                report.flag(
                    bad_d,
                    Failure.NON_FINITE,
                    t_mid,
                    [f"non-finite disturbance at t = {t_mid:.4f} s" for _ in np.flatnonzero(bad_d)],
                )
                live &= ~bad_d
            for i in np.flatnonzero(live):
                s = samples[i]
                m, dat = s.model, s.data
                geom = s.geometry if p_t is None else self._geometry(_sample_params(p_t, i, n))
                why = s.inadmissible if p_t is None else self._admissible(geom)
                if why:
                    report.flag(
                        _one(n, i),
                        Failure.SINGULAR_MASS_MATRIX,
                        t_mid,
                        [
                            (
                                f"the parameters give {why} at t = {t_mid:.4f} s: MuJoCo cannot "
                                "simulate a massless moving body (the paper's m2, I2 reach 0 at "
                                "t = 3 pi; see ParameterSchedule.floors)"
                            )
                        ],
                    )
                    live[i] = False
                    continue
                if p_t is not None:
                    _write_inertials(m, geom)
                # disturbances: -tau_d1 at C on the chassis, -tau_d2 on the joints
                dat.xfrc_applied[1] = disturbance_wrench(dat.qpos[3:7], d[i], tau_d1[i])
                dat.qfrc_applied[8:10] = -tau_d2[i]
                warn0[:] = [dat.warning[j].number for j in range(len(warn0))]
                qpos_prev, qvel_prev, warm_prev = (
                    dat.qpos.copy(),
                    dat.qvel.copy(),
                    dat.qacc_warmstart.copy(),
                )
                mujoco.mj_step(m, dat)
                warned = [
                    (mujoco.mjtWarning(j).name, dat.warning[j].lastinfo)
                    for j in range(len(warn0))
                    if dat.warning[j].number > warn0[j]
                ]
                finite = np.all(np.isfinite(dat.qpos)) and np.all(np.isfinite(dat.qvel))
                if warned or not finite:
                    code = Failure.NON_FINITE if not finite and not warned else Failure.PLANT_ERROR
                    what = (
                        ", ".join(f"{name} (info {info})" for name, info in warned)
                        or "non-finite state"
                    )
                    report.flag(_one(n, i), code, t_end, [f"MuJoCo: {what} at t = {t_end:.4f} s"])
                    dat.qpos[:], dat.qvel[:], dat.qacc_warmstart[:] = (
                        qpos_prev,
                        qvel_prev,
                        warm_prev,
                    )
                    live[i] = False
                    continue
                lat, slip_r, slip_l, tilt = _slip_and_tilt_data(dat, r[i], R[i])
                report.max_lateral_slip[i] = max(report.max_lateral_slip[i], abs(lat))
                report.max_wheel_slip[i] = max(report.max_wheel_slip[i], abs(slip_r), abs(slip_l))
                report.max_tilt[i] = max(report.max_tilt[i], tilt)
                if report.substeps is not None:
                    report.substeps[i, k] = (t_end, lat, slip_r, slip_l, tilt)
                if tilt > self.max_tilt:
                    report.flag(
                        _one(n, i),
                        Failure.PLANT_ERROR,
                        t_end,
                        [
                            (
                                f"chassis tilted {tilt:.3g} rad > max_tilt {self.max_tilt:g} rad "
                                f"at t = {t_end:.4f} s (the robot left the planar regime)"
                            )
                        ],
                    )
                    dat.qpos[:], dat.qvel[:], dat.qacc_warmstart[:] = (
                        qpos_prev,
                        qvel_prev,
                        warm_prev,
                    )
                    live[i] = False

        X_new = X.copy()
        for i in np.flatnonzero(loaded):
            dat = samples[i].data
            X_new[i, _QPOS] = dat.qpos
            X_new[i, _QVEL] = dat.qvel
            X_new[i, _WARM] = dat.qacc_warmstart
        X_new[active, _PHI] = canonical_from_mujoco(X_new[active], _rows(p_t0, active, n))[:, 2]
        ok = active & (report.code == Failure.OK)
        if np.any(ok):  # divergence bounds on the canonical state, as the ODE plants
            sub = StepReport.ok(int(ok.sum()))
            check_state(
                canonical_from_mujoco(X_new[ok], _rows(p_t0, ok, n)), t0 + period, sub, self.checks
            )
            idx = np.flatnonzero(ok)
            for j in np.flatnonzero(sub.code != Failure.OK):
                report.flag(_one(n, idx[j]), Failure(sub.code[j]), sub.time[j], [sub.detail[j]])
                X_new[idx[j]] = X[idx[j]]  # the last state known good: the period's start
        return np.where(active[:, None], X_new, X), report


def disturbance_wrench(quat: FloatArray, d: float, tau_d1: FloatArray) -> tuple[float, ...]:
    """Return the chassis ``xfrc_applied`` row equivalent to the generalised force ``-tau_d1`` on C.

    The force ``F = (-tau_d1[0], -tau_d1[1], 0)`` at ``C = G + d x_P`` plus the yaw
    torque ``-tau_d1[2]``, i.e. ``F`` at G with the torque ``(C - G) x F - tau_d1[2] z``
    (Eq. 4: ``tau_d1`` on the left-hand side).

    Parameters
    ----------
    quat : ndarray, shape ``(4,)``
        Chassis quaternion from qpos.
    d : float
        G to C (m).
    tau_d1 : ndarray, shape ``(3,)``
        Disturbance on ``(x, y, phi)`` of C (N, N, N m).

    Returns
    -------
    tuple of 6 float
        World force (N) and torque (N m) at the chassis centre of mass G.
    """
    xm = _quat_to_mat(quat)
    lx, ly, lz = d * xm[0], d * xm[3], d * xm[6]  # C - G = d x_P
    fx, fy = -float(tau_d1[0]), -float(tau_d1[1])
    return (fx, fy, 0.0, -lz * fy, lz * fx, lx * fy - ly * fx - float(tau_d1[2]))


def _one(n: int, i: int) -> npt.NDArray[np.bool_]:
    mask = np.zeros(n, dtype=bool)
    mask[i] = True
    return mask


def _rows(p: RobotParams, mask: npt.NDArray[np.bool_], n: int) -> RobotParams:
    """``p`` with its ``(n,)`` fields restricted to ``mask``."""
    new = object.__new__(RobotParams)
    for name in PARAMETER_FIELDS:
        v = np.asarray(getattr(p, name))
        object.__setattr__(new, name, v[mask] if v.shape == (n,) else getattr(p, name))
    return new


def _quat_to_mat(quat: FloatArray) -> tuple[float, ...]:
    """Row-major rotation matrix (9 floats) of a quaternion [w, x, y, z] (normalised here)."""
    w, x, y, z = (float(c) for c in quat)
    s = 1.0 / (w * w + x * x + y * y + z * z)
    return (
        1 - 2 * s * (y * y + z * z),
        2 * s * (x * y - w * z),
        2 * s * (x * z + w * y),
        2 * s * (x * y + w * z),
        1 - 2 * s * (x * x + z * z),
        2 * s * (y * z - w * x),
        2 * s * (x * z - w * y),
        2 * s * (y * z + w * x),
        1 - 2 * s * (x * x + y * y),
    )


def _slip_and_tilt_data(data: Any, r: float, R: float) -> tuple[float, float, float, float]:
    """:func:`slip_and_tilt` of one ``MjData``'s qpos/qvel (same formulas, scalar code).

    Uses the quaternion in qpos, not ``data.xmat``: after ``mj_step`` the latter still
    holds the pose at the start of the step."""
    xm = _quat_to_mat(data.qpos[3:7])
    xP = (xm[0], xm[3], xm[6])
    yP = (xm[1], xm[4], xm[7])
    qv = data.qvel
    wb = (qv[3], qv[4], qv[5])
    w = (  # world angular velocity of the chassis
        xm[0] * wb[0] + xm[1] * wb[1] + xm[2] * wb[2],
        xm[3] * wb[0] + xm[4] * wb[1] + xm[5] * wb[2],
        xm[6] * wb[0] + xm[7] * wb[1] + xm[8] * wb[2],
    )
    vG = (qv[0], qv[1], qv[2])
    lat = vG[0] * yP[0] + vG[1] * yP[1] + vG[2] * yP[2]

    def contact_speed(side: float, psi_dot: float) -> float:
        # v_contact . x_P with v_contact = vG + w x (side R yP) + (w + psi_dot yP) x (-r z)
        a = side * R
        c1 = (w[1] * yP[2] - w[2] * yP[1], w[2] * yP[0] - w[0] * yP[2], w[0] * yP[1] - w[1] * yP[0])
        ww = (w[0] + psi_dot * yP[0], w[1] + psi_dot * yP[1], w[2] + psi_dot * yP[2])
        c2 = (-r * ww[1], r * ww[0], 0.0)  # ww x (0, 0, -r)
        return sum((vG[j] + a * c1[j] + c2[j]) * xP[j] for j in range(3))

    tilt = math.acos(min(1.0, max(-1.0, xm[8])))
    return lat, contact_speed(-1.0, qv[6]), contact_speed(1.0, qv[7]), tilt


__all__ = [
    "ACTUATOR_NAMES",
    "DEFAULT_FRICTION",
    "DEFAULT_TIMESTEP",
    "INTEGRATORS",
    "JOINT_NAMES",
    "NX_MJ",
    "TIME_VARYING_OK",
    "MujocoPlant",
    "MujocoSettings",
    "MujocoStepReport",
    "SlipAndTilt",
    "build_mjcf",
    "build_model",
    "canonical_from_mujoco",
    "disturbance_wrench",
    "mujoco_from_canonical",
    "reduced_mass_and_bias",
    "rolling_basis",
    "rolling_basis_dot_w",
    "slip_and_tilt",
]
