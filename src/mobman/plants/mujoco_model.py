"""The MJCF model of the physical robot of :mod:`mobman.plants.geometry` (MuJoCo plant).

The builder behind :class:`mobman.plants.mujoco_plant.MujocoPlant`: the layout of the
MuJoCo model, its settings, the MJCF document and the compiled ``MjModel``.

The robot (frames, bodies, inertias) is exactly the one of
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
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from mobman.errors import MissingExtraError, MobmanInputError
from mobman.params import PARAMETER_FIELDS, RobotParams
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
        """float: the contact time constant in use (s).

        ``contact_timeconst``, or ``2 * timestep`` when it is None.
        """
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
    """A float as MJCF text: ``repr`` keeps every digit (the model is exactly the geometry)."""
    return repr(float(x))


def _check_casters(geom: Geometry, st: MujocoSettings) -> None:
    """The casters fit: not larger than the wheels, outside them.

    Raises
    ------
    MobmanInputError
        A caster radius above ``r`` or a caster reach within ``R + r``.
    """
    if not st.caster_radius <= geom.r:
        raise MobmanInputError(
            f"caster_radius must not exceed the wheel radius r = {geom.r} m, "
            f"got {st.caster_radius}"
        )
    if not geom.caster_reach > geom.R + geom.r:
        raise MobmanInputError(
            f"caster_reach must exceed R + r = {geom.R + geom.r} m (outside the wheels), "
            f"got {geom.caster_reach}"
        )


def _contact_geoms(geom: Geometry, st: MujocoSettings) -> tuple[str, str]:
    """The MJCF of the four caster spheres (one string) and of a wheel's sphere.

    Both carry ``priority="1"`` so that their own contact parameters are used (the module
    docstring says why), with the soft-contact time constant of ``st``.
    """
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
    return casters, wheel_geom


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
    _check_casters(geom, st)

    def inertial(body: str, pos: str) -> str:
        mass, (a, b, c) = inertials[body]
        return (f'<inertial pos="{pos}" mass="{_f(mass)}" '
                f'diaginertia="{_f(a)} {_f(b)} {_f(c)}"/>')

    r = geom.r
    casters, wheel_geom = _contact_geoms(geom, st)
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
