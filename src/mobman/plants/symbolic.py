"""A full rigid-body model of the robot, derived with Kane's method (``sympy.physics.mechanics``).

This plant implements the physical robot of :mod:`mobman.plants.geometry` exactly, and
sits behind the same interface as the paper model (:func:`mobman.model.reduced_dynamics`),
so it can replace the paper's Section 6 matrices in any simulation and be
cross-checked against the MuJoCo plant.

Coordinates, speeds and inputs (notation as in ``shared/spec/peng2014.md``)::

    q      = [x, y, phi, theta1, theta2]     (m, m, rad, rad, rad); (x, y) is C, the arm base
    u      = [v, omega, theta1_dot, theta2_dot]   generalised speeds (m/s, rad/s, rad/s, rad/s)
    u_in   = [tau_right, tau_left, tau_1, tau_2]   (N m)
    tau_d1 = generalised force on (x, y, phi) of C (N, N, N m); tau_d2 on the joints (N m)

Assumptions (the physical robot of :mod:`mobman.plants.geometry`; frames: world ``N``
with z up, ground z = 0; platform ``P`` with origin G, x_P forward, y_P left, z_P up)::

    chassis  mass m0 - 2 mw at G (axle midpoint, height r); yaw inertia I0 about the
             vertical through G, roll/pitch I0/2; rigid massless mast at C = G + d x_P,
             joint 1 on top of it at height mast_height; frictionless ball casters
             (vertical forces only: they do not enter the planar dynamics).
    wheels   right at G - R y_P, left at G + R y_P, radius r, mass mw each, spin inertia
             Iw about y_P, diametral inertia Iw/2; driven by tau_right, tau_left acting
             between chassis and wheel (torque +tau y_P on the wheel, -tau y_P on P).
    link 1   turns about the vertical through C (theta1 from x_P); horizontal bar of
             length l1, mass m1, COM at l1/2, inertia about its COM I1 about the
             vertical and about the horizontal axis across the bar, link_axial_inertia
             about its length. Torque tau_1 z between P and link 1.
    link 2   turns about the horizontal axis a = e1 x z at the end of link 1 (e1 the
             direction of link 1), theta2 = 0 hanging down, theta2 > 0 swinging the
             tip outwards; COM at l2 from joint 2, inertia I2 about both axes
             perpendicular to the link, link_axial_inertia about its length. Torque
             tau_2 a between link 1 and link 2.
    gravity  g along -z.

Derivation (:func:`derive`):

1. Kinematic differential equations (the constraints are built into the choice of
   independent speeds, so no constraint force and no Lagrange multiplier appears)::

       x_dot = v cos phi - d omega sin phi,  y_dot = v sin phi + d omega cos phi   Eq. (12)
       phi_dot = omega,  theta1_dot, theta2_dot
       psi_dot_right = (v + R omega) / r,   psi_dot_left = (v - R omega) / r       (rolling)

   With them, G moves along x_P only (``A_v q_v_dot = 0``, no lateral slip) and the
   contact points of both wheels have zero velocity (no slip). The wheel spin angles
   ``psi`` are extra coordinates; the wheels are axisymmetric so they are cyclic and
   drop out of every result (checked).
2. Velocity of C from differentiating its position and substituting step 1, expressed
   in P (``v x_P + d omega y_P``); every other point by the two-point theorem
   ``v_B = v_A + w x r_AB`` on the body that carries both (checked against the time
   derivative of the positions in the tests).
3. Loads: gravity ``-m g z`` at each centre of mass; the wheel torques and the joint
   torques as action/reaction pairs; the disturbances as ``-tau_d1`` applied at C
   (a force ``-(tau_d1x x + tau_d1y y)`` on C and a torque ``-tau_d1phi z`` on P), and
   ``-tau_d2`` as joint torque pairs.
4. Kane's equations ``Fr + Fr* = 0`` give ``M(q) u_dot = forcing(q, u, u_in, tau_d)``.
   ``M`` is the reduced mass matrix ``Mbar`` of the plant interface; the generalised
   inputs come out as ``S^T B = (1/r) [[1, 1], [R, -R]]`` on the wheels and the
   identity on the joints, the disturbances as ``-S^T tau_d1`` and ``-tau_d2``.
5. ``Mbar`` and ``forcing`` are turned into NumPy code with ``sympy.lambdify(cse=True)``
   at first use and cached: in-process (:func:`functools.lru_cache`) and on disk as
   generated source under ``$MOBMAN_CACHE_DIR`` or ``~/.cache/mobman``, keyed by the hash
   of this module and the SymPy version (first use about a second, later processes ~10 ms).
   No expression is copied by hand.

How the result differs from the paper's Section 6 model (entries of ``Mbar``, rows
and columns ``[v, omega, theta1, theta2]``; ``J1 = I1 + m1 l1^2/4 + m2 (l1 + l2 s2)^2
+ I2 s2^2 + Ja c2^2`` is link 1+2's inertia about the joint-1 axis; ``si = sin
theta_i``, ``ci = cos theta_i``, ``b = 2 Iw / r^2``)::

    entry          symbolic (this module)                          paper
    [v, v]         m0 + m1 + m2 + b                                m0 + m1 + m2
    [v, omega]     -(m1 l1/2 + m2 (l1 + l2 s2)) s1                 0
    [v, theta1]    -(m1 l1/2 + m2 (l1 + l2 s2)) s1                 0
    [v, theta2]    m2 l2 c1 c2                                     0
    [omega,omega]  I0 + Iw + 2 mw R^2 + 2 Iw R^2/r^2 + J1          I0 + I1 + I2 + 2 Iw R^2/r^2
                   + (m1 + m2) d^2 + (m1 l1 + 2 m2 (l1 + l2 s2)) d c1   + (m0 + 4 (m1 + m2) + b) d^2
    [omega,theta1] J1 + (m1 l1/2 + m2 (l1 + l2 s2)) d c1            I1 + I2
    [omega,theta2] m2 l2 d s1 c2                                   0
    [theta1,theta1] J1                                             I1 + I2
    [theta2,theta2] I2 + m2 l2^2                                   I2

The bias (velocity) terms differ accordingly; with zero velocities both models give
exactly ``[0, 0, 0, m2 g l2 sin theta2]`` (the paper's F2). Where they coincide
exactly: with ``d = 0``, ``Iw = 0``, ``mw = 0``, ``m1 = m2 = 0`` and an isotropic link 2
(``link_axial_inertia = I2``) both reduce to ``Mbar = [[m0, 0, 0, 0], [0, I0 + I12,
I12, 0], [0, I12, I12, 0], [0, 0, 0, I2]]`` with zero bias. :func:`compare_with_paper`
returns the entry-by-entry differences at any state.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import os
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from mobman import model
from mobman.disturbances import zero_disturbance
from mobman.errors import MobmanInputError
from mobman.params import PARAMETER_FIELDS, ParameterSchedule, RobotParams, as_schedule
from mobman.plants.base import ODEChecks, ReducedODEPlant
from mobman.plants.geometry import Geometry

FloatArray = npt.NDArray[np.float64]

#: Names of the rows/columns of ``Mbar`` (the reduced generalised speeds).
SPEED_NAMES = ("v", "omega", "theta1", "theta2")

#: Geometry assumptions that are symbols of the derivation (``mast_height`` only enters
#: the potential energy's constant); ``caster_reach`` is accepted and does not enter.
_ASSUMPTION_SYMBOLS = ("mw", "link_axial_inertia", "mast_height")
_GEOMETRY_DEFAULTS: dict[str, float] = {
    f.name: f.default
    for f in dataclasses.fields(Geometry)
    if f.name not in PARAMETER_FIELDS and f.default is not dataclasses.MISSING
}


# --------------------------------------------------------------------------------------
# Symbolic derivation
# --------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Derivation:
    """The symbolic model (plain SymPy symbols, no functions of time).

    ``mass_matrix u_dot = forcing`` with
    ``forcing = input_matrix u_in + disturbance_matrix [tau_d1; tau_d2] - bias``.

    Parameters
    ----------
    q : tuple of sympy.Symbol
        ``x, y, phi, theta1, theta2`` (the cyclic wheel angles drop out).
    speeds : tuple of sympy.Symbol
        ``v, omega, theta1_dot, theta2_dot``.
    inputs : tuple of sympy.Symbol
        ``tau_right, tau_left, tau_1, tau_2``.
    disturbances : tuple of sympy.Symbol
        ``tau_d1_x, tau_d1_y, tau_d1_phi, tau_d2_1, tau_d2_2``.
    params : mapping of str to sympy.Symbol
        The :class:`RobotParams` fields.
    assumptions : mapping of str to sympy.Symbol
        ``mw``, ``link_axial_inertia``, ``mast_height``.
    mass_matrix : sympy.Matrix
        ``Mbar`` (4x4).
    forcing : sympy.Matrix
        Right-hand side (4x1).
    input_matrix : sympy.Matrix
        Map of ``u_in`` into ``forcing`` (4x4): ``S^T B`` on the wheels, the identity on
        the joints.
    disturbance_matrix : sympy.Matrix
        Map of the disturbances into ``forcing`` (4x5): ``-S^T`` and ``-I``.
    bias : sympy.Matrix
        Velocity and gravity terms ``h`` (4x1).
    kinetic_energy : sympy.Expr
        ``T`` (J).
    potential_energy : sympy.Expr
        ``V`` (J), measured from the ground.
    kinematics : sympy.Matrix
        Speeds to ``[q_dot; psi_dot_right; psi_dot_left]`` (7x1).
    kinematic_residuals : mapping of str to sympy.Matrix
        Point name to the difference (3x1, world components) between the point velocity
        used by Kane's method and the time derivative of its position (zero if the
        kinematics are consistent).
    contact_velocities : mapping of str to sympy.Matrix
        Velocities (world components) of the wheels' ground-contact points (zero for
        rolling).
    G_lateral_velocity : sympy.Expr
        The y_P component of G's velocity (zero: no slip).
    seconds : float
        Wall time of the derivation (s).
    """

    q: tuple[Any, ...]
    speeds: tuple[Any, ...]
    inputs: tuple[Any, ...]
    disturbances: tuple[Any, ...]
    params: Mapping[str, Any]
    assumptions: Mapping[str, Any]
    mass_matrix: Any
    forcing: Any
    input_matrix: Any
    disturbance_matrix: Any
    bias: Any
    kinetic_energy: Any
    potential_energy: Any
    kinematics: Any
    kinematic_residuals: Mapping[str, Any]
    contact_velocities: Mapping[str, Any]
    G_lateral_velocity: Any
    seconds: float  # wall time of the derivation (s)


@functools.lru_cache(maxsize=None)
def derive() -> Derivation:
    """Derive the model with Kane's method (cached: the first call takes about 1 s).

    The steps are listed in the module docstring.

    Returns
    -------
    Derivation
        The symbolic model.
    """
    t_start = time.perf_counter()
    import sympy as sm
    import sympy.physics.mechanics as me

    t = me.dynamicsymbols._t
    # generalised coordinates (psi: wheel spin angles, cyclic) and independent speeds
    x, y, phi, th1, th2, psR, psL = me.dynamicsymbols("x y phi theta1 theta2 psi_right psi_left")
    v, om, w1, w2 = me.dynamicsymbols("v omega theta1_dot theta2_dot")
    par = {
        name: sm.Symbol(name, positive=True) if name in ("r", "R", "g", "m0") else sm.Symbol(name, real=True)
        for name in PARAMETER_FIELDS
    }
    asm = {name: sm.Symbol(name, real=True) for name in _ASSUMPTION_SYMBOLS}
    m0, m1, m2 = par["m0"], par["m1"], par["m2"]
    l1, l2, r, R, d = par["l1"], par["l2"], par["r"], par["R"], par["d"]
    Iw, I0, I1, I2, g = par["Iw"], par["I0"], par["I1"], par["I2"], par["g"]
    mw, Ja, h = asm["mw"], asm["link_axial_inertia"], asm["mast_height"]
    u_in = sm.symbols("tau_right tau_left tau_1 tau_2", real=True)
    tau_d = sm.symbols("tau_d1_x tau_d1_y tau_d1_phi tau_d2_1 tau_d2_2", real=True)
    tR, tL, t1, t2 = u_in
    d1x, d1y, d1phi, d21, d22 = tau_d

    # Frames: N world, P platform (yaw phi), L1 link 1 (theta1 about z_P), L2 link 2
    # (theta2 about a = e1 x z = -y_L1, so theta2 > 0 moves the tip along +x_L1),
    # WR / WL wheels (spin psi about y_P).
    N = me.ReferenceFrame("N")
    P = me.ReferenceFrame("P")
    P.orient_axis(N, N.z, phi)
    L1 = me.ReferenceFrame("L1")
    L1.orient_axis(P, P.z, th1)
    a2 = -L1.y  # joint 2 axis
    L2 = me.ReferenceFrame("L2")
    L2.orient_axis(L1, a2, th2)
    WR = me.ReferenceFrame("WR")
    WR.orient_axis(P, P.y, psR)
    WL = me.ReferenceFrame("WL")
    WL.orient_axis(P, P.y, psL)

    # Points: O ground origin; C arm base (at axle height r); G = C - d x_P (axle
    # midpoint); wheel centres G -/+ R y_P; contact points r below them; J1 joint 1 on
    # the mast top; G1, G2 link centres of mass; J2 joint 2.
    O = me.Point("O")
    O.set_vel(N, 0)
    C = O.locatenew("C", x * N.x + y * N.y + r * N.z)
    G = C.locatenew("G", -d * P.x)
    WRc = G.locatenew("WRc", -R * P.y)
    WLc = G.locatenew("WLc", R * P.y)
    KR = WRc.locatenew("KR", -r * N.z)
    KL = WLc.locatenew("KL", -r * N.z)
    J1 = C.locatenew("J1", (h - r) * N.z)
    G1 = J1.locatenew("G1", l1 / 2 * L1.x)
    J2 = J1.locatenew("J2", l1 * L1.x)
    G2 = J2.locatenew("G2", -l2 * L2.z)

    # Step 1: kinematic differential equations, Eq. (12) plus rolling of both wheels.
    qs = [x, y, phi, th1, th2, psR, psL]
    us = [v, om, w1, w2]
    qdot_rhs = [
        v * sm.cos(phi) - d * om * sm.sin(phi),
        v * sm.sin(phi) + d * om * sm.cos(phi),
        om,
        w1,
        w2,
        (v + R * om) / r,
        (v - R * om) / r,
    ]
    kd = [qi.diff(t) - rhs for qi, rhs in zip(qs, qdot_rhs)]
    qdot_sub = {qi.diff(t): rhs for qi, rhs in zip(qs, qdot_rhs)}

    # Step 2: v_C = d/dt(r_OC) with step 1 substituted, in P: v x_P + d omega y_P;
    # the others by v_B = v_A + w x r_AB on the body carrying A and B.
    vC = C.pos_from(O).dt(N).subs(qdot_sub).express(P)
    vC = sum((sm.trigsimp(vC.dot(e)) * e for e in (P.x, P.y, P.z)), me.Vector(0))
    C.set_vel(N, vC)
    P.set_ang_vel(N, om * N.z)
    L1.set_ang_vel(P, w1 * P.z)
    L2.set_ang_vel(L1, w2 * a2)
    WR.set_ang_vel(P, qdot_rhs[5] * P.y)
    WL.set_ang_vel(P, qdot_rhs[6] * P.y)
    for pt, base, frame in (
        (G, C, P), (WRc, G, P), (WLc, G, P), (J1, C, P),
        (G1, J1, L1), (J2, J1, L1), (G2, J2, L2), (KR, WRc, WR), (KL, WLc, WL),
    ):
        pt.v2pt_theory(base, N, frame)

    # Bodies (inertia dyadics about the centres of mass). The wheel dyadic is written
    # in P: it is axisymmetric about y_P, so it is the same in the spinning frame.
    chassis = me.RigidBody("chassis", G, P, m0 - 2 * mw, (me.inertia(P, I0 / 2, I0 / 2, I0), G))
    wheel_r = me.RigidBody("wheel_right", WRc, WR, mw, (me.inertia(P, Iw / 2, Iw, Iw / 2), WRc))
    wheel_l = me.RigidBody("wheel_left", WLc, WL, mw, (me.inertia(P, Iw / 2, Iw, Iw / 2), WLc))
    link1 = me.RigidBody("link1", G1, L1, m1, (me.inertia(L1, Ja, I1, I1), G1))
    link2 = me.RigidBody("link2", G2, L2, m2, (me.inertia(L2, I2, I2, Ja), G2))
    bodies = [chassis, wheel_r, wheel_l, link1, link2]

    # Step 3: loads. Gravity; wheel torques chassis<->wheel; joint torques (with the
    # disturbances -tau_d2) between consecutive bodies; -tau_d1 on C / on P.
    tau_j1 = t1 - d21
    tau_j2 = t2 - d22
    loads = [
        (G, -(m0 - 2 * mw) * g * N.z),
        (WRc, -mw * g * N.z),
        (WLc, -mw * g * N.z),
        (G1, -m1 * g * N.z),
        (G2, -m2 * g * N.z),
        (WR, tR * P.y),
        (WL, tL * P.y),
        (P, -(tR + tL) * P.y),
        (L1, tau_j1 * P.z),
        (P, -tau_j1 * P.z),
        (L2, tau_j2 * a2),
        (L1, -tau_j2 * a2),
        (C, -d1x * N.x - d1y * N.y),
        (P, -d1phi * N.z),
    ]

    # Step 4: Kane's equations, M u_dot = forcing.
    kane = me.KanesMethod(N, q_ind=qs, u_ind=us, kd_eqs=kd)
    kane.kanes_equations(bodies, loads)

    # Plain symbols in place of the functions of time.
    plain_q = sm.symbols("x y phi theta1 theta2", real=True)
    plain_psi = sm.symbols("psi_right psi_left", real=True)
    plain_u = sm.symbols("v omega theta1_dot theta2_dot", real=True)
    to_plain = dict(zip(qs, (*plain_q, *plain_psi))) | dict(zip(us, plain_u))

    def plain(expr: Any) -> Any:
        return me.msubs(expr, to_plain)

    M = plain(kane.mass_matrix)
    forcing = plain(kane.forcing)
    input_matrix = forcing.jacobian(u_in)
    disturbance_matrix = forcing.jacobian(tau_d)
    zero_loads = {s: 0 for s in (*u_in, *tau_d)}
    bias = -forcing.subs(zero_loads)
    T = plain(sum(body.kinetic_energy(N) for body in bodies))
    V = plain(sum(body.mass * g * body.masscenter.pos_from(O).dot(N.z) for body in bodies))

    def residual(pt: Any) -> Any:
        diff = pt.pos_from(O).dt(N).subs(qdot_sub) - pt.vel(N)
        return plain(diff.to_matrix(N))

    residuals = {pt.name: residual(pt) for pt in (C, G, WRc, WLc, J1, G1, J2, G2)}
    contacts = {"right": plain(KR.vel(N).to_matrix(N)), "left": plain(KL.vel(N).to_matrix(N))}
    G_lat = plain(G.vel(N).dot(P.y))

    leaked = (M.free_symbols | forcing.free_symbols) & {*plain_psi, t}
    if leaked:  # pragma: no cover - a derivation error, not a user error
        raise RuntimeError(f"wheel spin angles or time left in the model: {leaked}")

    return Derivation(
        q=tuple(plain_q),
        speeds=tuple(plain_u),
        inputs=tuple(u_in),
        disturbances=tuple(tau_d),
        params=par,
        assumptions=asm,
        mass_matrix=M,
        forcing=forcing,
        input_matrix=input_matrix,
        disturbance_matrix=disturbance_matrix,
        bias=bias,
        kinetic_energy=T,
        potential_energy=V,
        kinematics=plain(sm.Matrix(qdot_rhs)),
        kinematic_residuals=residuals,
        contact_velocities=contacts,
        G_lateral_velocity=G_lat,
        seconds=time.perf_counter() - t_start,
    )


@dataclass(frozen=True)
class _Numeric:
    mass_forcing: Callable[..., list[Any]]  # -> 16 entries of M (row-major), 4 of forcing
    energy: Callable[..., list[Any]]  # -> [T, V]
    seconds: float  # wall time of lambdify (s)


def _argument_symbols(dv: Derivation) -> list[Any]:
    """Positional arguments of the generated functions, in :func:`_arguments` order."""
    return [
        *dv.q, *dv.speeds, *dv.inputs, *dv.disturbances,
        *(dv.params[n] for n in PARAMETER_FIELDS), *(dv.assumptions[n] for n in _ASSUMPTION_SYMBOLS),
    ]


CACHE_ENV = "MOBMAN_CACHE_DIR"


def _cache_path() -> Path:
    """Where the generated code is kept: ``$MOBMAN_CACHE_DIR`` or ``~/.cache/mobman``, one
    file per (derivation source, SymPy version), so an edit of this module regenerates it."""
    from importlib.metadata import version

    root = Path(os.environ.get(CACHE_ENV) or Path.home() / ".cache" / "mobman")
    key = hashlib.sha256(Path(__file__).read_bytes() + version("sympy").encode()).hexdigest()[:16]
    return root / f"symbolic_plant_{key}.py"


_NUMPY_NAMESPACE = {"sin": np.sin, "cos": np.cos, "sqrt": np.sqrt, "numpy": np}


def _load_cached(path: Path) -> tuple[Callable[..., list[Any]], Callable[..., list[Any]]] | None:
    try:
        code = compile(path.read_text(), str(path), "exec")
        ns: dict[str, Any] = dict(_NUMPY_NAMESPACE)
        exec(code, ns)  # generated by _numeric below from this very module (key = its hash)
        return ns["mass_forcing"], ns["energy"]
    except (OSError, SyntaxError, KeyError, NameError):
        return None


@functools.lru_cache(maxsize=None)
def _numeric() -> _Numeric:
    """NumPy functions generated from :func:`derive` with ``lambdify(cse=True)``.

    Cached in-process and on disk (:func:`_cache_path`): the generated source is written
    once and reloaded by later processes without deriving again. A missing, unreadable or
    stale cache file only costs a new derivation.
    """
    t0 = time.perf_counter()
    path = _cache_path()
    cached = _load_cached(path) if path.exists() else None
    if cached is not None:
        return _Numeric(cached[0], cached[1], time.perf_counter() - t0)
    import inspect

    import sympy as sm

    dv = derive()
    t0 = time.perf_counter()
    args = _argument_symbols(dv)
    mass_forcing = sm.lambdify(args, [*dv.mass_matrix, *dv.forcing], "numpy", cse=True)
    energy = sm.lambdify(args, [dv.kinetic_energy, dv.potential_energy], "numpy", cse=True)
    seconds = time.perf_counter() - t0
    source = (
        "# Generated by mobman.plants.symbolic._numeric (sympy.lambdify, cse=True). Do not edit.\n"
        + inspect.getsource(mass_forcing).replace("def _lambdifygenerated(", "def mass_forcing(", 1)
        + "\n\n"
        + inspect.getsource(energy).replace("def _lambdifygenerated(", "def energy(", 1)
    )
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(source)
        os.replace(tmp, path)
    except OSError:
        pass  # read-only home: keep the in-process cache only
    return _Numeric(mass_forcing, energy, seconds)


def timings() -> dict[str, float]:
    """Return the seconds spent deriving (``derive``) and generating code (``lambdify``), once per process.

    Derives and compiles the model if that has not happened yet.

    Returns
    -------
    dict of str to float
        ``{"derive": s, "lambdify": s}``.
    """
    return {"derive": derive().seconds, "lambdify": _numeric().seconds}


# --------------------------------------------------------------------------------------
# Numerical interface
# --------------------------------------------------------------------------------------


def resolve_assumptions(geometry_assumptions: Mapping[str, float] | None = None) -> dict[str, float]:
    """Return the geometry assumptions with :class:`Geometry`'s defaults filled in.

    Parameters
    ----------
    geometry_assumptions : mapping of str to float, optional
        Some of the assumption fields of :class:`Geometry`: ``mw`` (kg), ``mast_height``
        (m), ``link_axial_inertia`` (kg m^2), ``caster_reach`` (m; accepted, but it does
        not enter the planar dynamics).

    Returns
    -------
    dict of str to float
        All four, given or default.

    Raises
    ------
    MobmanInputError
        An unknown key, or a value that is not finite and >= 0.
    """
    given = dict(geometry_assumptions or {})
    unknown = sorted(set(given) - set(_GEOMETRY_DEFAULTS))
    if unknown:
        raise MobmanInputError(
            f"geometry_assumptions has unknown keys {unknown}; expected a subset of "
            f"{sorted(_GEOMETRY_DEFAULTS)}"
        )
    out = {**_GEOMETRY_DEFAULTS, **{k: float(v) for k, v in given.items()}}
    for name, value in out.items():
        if not (np.isfinite(value) and value >= 0):
            raise MobmanInputError(f"geometry_assumptions.{name} must be a finite value >= 0, got {value}")
    return out


def _batch(name: str, value: Any, n: int | None, width: int, *, allow_single: bool = False) -> FloatArray:
    arr = np.asarray(value, dtype=float)
    if allow_single and arr.shape == (width,):
        return arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != width or (n is not None and arr.shape[0] not in (1, n)):
        expected = f"({'nbatch' if n is None else n}, {width})" + (f" or ({width},)" if allow_single else "")
        raise MobmanInputError(f"{name} must have shape {expected}, got {arr.shape}")
    return arr


def _arguments(
    q: FloatArray, nu: FloatArray, qr_dot: FloatArray, u: FloatArray,
    tau_d1: FloatArray, tau_d2: FloatArray, p: RobotParams, asm: Mapping[str, float],
) -> list[Any]:
    return [
        *q.T, *nu.T, *qr_dot.T, *u.T, *tau_d1.T, *tau_d2.T,
        *(np.asarray(getattr(p, name), dtype=float) for name in PARAMETER_FIELDS),
        *(asm[name] for name in _ASSUMPTION_SYMBOLS),
    ]


def _stack(entries: list[Any], n: int) -> FloatArray:
    """Entries (scalars or ``(n,)`` arrays) as one ``(n, len(entries))`` array."""
    out = np.empty((n, len(entries)))
    for j, e in enumerate(entries):
        out[:, j] = e
    return out


def symbolic_reduced_dynamics(
    q: FloatArray,
    nu: FloatArray,
    qr_dot: FloatArray,
    u: FloatArray,
    tau_d1: FloatArray,
    tau_d2: FloatArray,
    p: RobotParams,
    *,
    geometry_assumptions: Mapping[str, float] | None = None,
) -> tuple[FloatArray, FloatArray]:
    """Return the rigid-body plant as ``Mbar [nu_dot; qr_ddot] = f``.

    Same contract as :func:`mobman.model.reduced_dynamics` (Eqs. 8 and 10 there), with
    the matrices of Kane's method instead of Section 6's.

    Parameters
    ----------
    q : ndarray, shape ``(nbatch, 5)``
        ``[x, y, phi, theta1, theta2]`` (m, m, rad, rad, rad); ``(x, y)`` is C.
    nu : ndarray, shape ``(nbatch, 2)``
        ``[v, omega]`` (m/s, rad/s).
    qr_dot : ndarray, shape ``(nbatch, 2)``
        Joint rates (rad/s).
    u : ndarray, shape ``(nbatch, 4)``
        ``[tau_right, tau_left, tau_1, tau_2]`` (N m).
    tau_d1 : ndarray, shape ``(3,)`` or ``(nbatch, 3)``
        Disturbance on ``(x, y, phi)`` of C (N, N, N m).
    tau_d2 : ndarray, shape ``(2,)`` or ``(nbatch, 2)``
        Disturbance on the joints (N m).
    p : RobotParams
        Parameters; fields floats or ``(nbatch,)`` arrays.
    geometry_assumptions : mapping of str to float, optional
        Overrides of :class:`Geometry`'s assumption fields (see :func:`resolve_assumptions`).

    Returns
    -------
    Mbar : ndarray, shape ``(nbatch, 4, 4)``
        Reduced mass matrix (kg, kg m, kg m^2).
    f : ndarray, shape ``(nbatch, 4)``
        Right-hand side (N, N m, N m, N m).

    Raises
    ------
    MobmanInputError
        An array of another shape, or bad assumptions.
    """
    q = _batch("q", q, None, 5)
    n = q.shape[0]
    return _reduced_dynamics(
        q,
        _batch("nu", nu, n, 2),
        _batch("qr_dot", qr_dot, n, 2),
        _batch("u", u, n, 4),
        _batch("tau_d1", tau_d1, n, 3, allow_single=True),
        _batch("tau_d2", tau_d2, n, 2, allow_single=True),
        p,
        asm=resolve_assumptions(geometry_assumptions),
    )


def _reduced_dynamics(
    q: FloatArray, nu: FloatArray, qr_dot: FloatArray, u: FloatArray,
    tau_d1: FloatArray, tau_d2: FloatArray, p: RobotParams, *, asm: Mapping[str, float],
) -> tuple[FloatArray, FloatArray]:
    """:func:`symbolic_reduced_dynamics` without the boundary checks (the plant's hot
    loop); ``tau_d1``, ``tau_d2`` as ``(1|n, 3)``, ``(1|n, 2)`` or ``(3,)``, ``(2,)``."""
    n = q.shape[0]
    tau_d1 = np.atleast_2d(tau_d1)
    tau_d2 = np.atleast_2d(tau_d2)
    out = _stack(_numeric().mass_forcing(*_arguments(q, nu, qr_dot, u, tau_d1, tau_d2, p, asm)), n)
    return out[:, :16].reshape(n, 4, 4), out[:, 16:]


def energy(
    q: FloatArray,
    nu: FloatArray,
    qr_dot: FloatArray,
    p: RobotParams,
    *,
    geometry_assumptions: Mapping[str, float] | None = None,
) -> FloatArray:
    """Return the kinetic plus potential energy of the robot.

    Potential energy is measured from the ground (z = 0): chassis and wheels at
    height ``r``, link 1 at ``mast_height``, link 2's centre of mass at
    ``mast_height - l2 cos theta2``.

    Parameters
    ----------
    q : ndarray, shape ``(nbatch, 5)``
        ``[x, y, phi, theta1, theta2]`` (m, m, rad, rad, rad); ``(x, y)`` is C.
    nu : ndarray, shape ``(nbatch, 2)``
        ``[v, omega]`` (m/s, rad/s).
    qr_dot : ndarray, shape ``(nbatch, 2)``
        Joint rates (rad/s).
    p : RobotParams
        Parameters; fields floats or ``(nbatch,)`` arrays.
    geometry_assumptions : mapping of str to float, optional
        Overrides of :class:`Geometry`'s assumption fields (see :func:`resolve_assumptions`).

    Returns
    -------
    ndarray, shape ``(nbatch,)``
        ``T + V`` (J).

    Raises
    ------
    MobmanInputError
        An array of another shape, or bad assumptions.
    """
    T, V = kinetic_and_potential_energy(q, nu, qr_dot, p, geometry_assumptions=geometry_assumptions)
    return T + V


def kinetic_and_potential_energy(
    q: FloatArray,
    nu: FloatArray,
    qr_dot: FloatArray,
    p: RobotParams,
    *,
    geometry_assumptions: Mapping[str, float] | None = None,
) -> tuple[FloatArray, FloatArray]:
    """Return the kinetic and the potential energy, computed from the bodies (not from ``Mbar``).

    Parameters
    ----------
    q : ndarray, shape ``(nbatch, 5)``
        ``[x, y, phi, theta1, theta2]`` (m, m, rad, rad, rad); ``(x, y)`` is C.
    nu : ndarray, shape ``(nbatch, 2)``
        ``[v, omega]`` (m/s, rad/s).
    qr_dot : ndarray, shape ``(nbatch, 2)``
        Joint rates (rad/s).
    p : RobotParams
        Parameters; fields floats or ``(nbatch,)`` arrays.
    geometry_assumptions : mapping of str to float, optional
        Overrides of :class:`Geometry`'s assumption fields (see :func:`resolve_assumptions`).

    Returns
    -------
    T : ndarray, shape ``(nbatch,)``
        Kinetic energy (J).
    V : ndarray, shape ``(nbatch,)``
        Potential energy from the ground (J).

    Raises
    ------
    MobmanInputError
        An array of another shape, or bad assumptions.
    """
    q = _batch("q", q, None, 5)
    n = q.shape[0]
    nu = _batch("nu", nu, n, 2)
    qr_dot = _batch("qr_dot", qr_dot, n, 2)
    asm = resolve_assumptions(geometry_assumptions)
    zeros4, zeros5 = np.zeros((n, 4)), np.zeros((n, 5))
    args = _arguments(q, nu, qr_dot, zeros4, zeros5[:, :3], zeros5[:, 3:], p, asm)
    out = _stack(_numeric().energy(*args), n)
    return out[:, 0], out[:, 1]


def symbolic_plant(
    params: RobotParams | ParameterSchedule,
    disturbance: Callable[[float], tuple[FloatArray, FloatArray]] | None = None,
    *,
    dt: float = 0.0025,
    geometry_assumptions: Mapping[str, float] | None = None,
    checks: ODEChecks | None = None,
) -> ReducedODEPlant:
    """Return the rigid-body plant with actual ``params``, integrated by :class:`ReducedODEPlant`.

    Derives and compiles the model on first use (about 1 s per process).

    Parameters
    ----------
    params : RobotParams or ParameterSchedule
        The plant's actual parameters.
    disturbance : callable, optional
        ``disturbance(t) -> (tau_d1, tau_d2)``; default none.
    dt : float, optional
        RK4 step (s); default 0.0025.
    geometry_assumptions : mapping of str to float, optional
        Overrides of :class:`Geometry`'s assumption fields (``mw`` kg,
        ``link_axial_inertia`` kg m^2, ``mast_height`` m, ``caster_reach`` m).
    checks : ODEChecks, optional
        Failure thresholds.

    Returns
    -------
    ReducedODEPlant
        Named ``"symbolic"``.

    Raises
    ------
    MobmanInputError
        Bad assumptions, ``m0 <= 2 mw`` at ``t = 0``, or what :class:`ReducedODEPlant`
        rejects.
    """
    asm = resolve_assumptions(geometry_assumptions)
    p0 = as_schedule(params)(0.0)
    m0 = np.asarray(p0.m0, dtype=float)
    if np.any(m0 <= 2.0 * asm["mw"]):
        raise MobmanInputError(
            f"params.m0 must exceed the two wheel masses 2*mw = {2.0 * asm['mw']} kg, got {m0.tolist()}"
        )
    _numeric()  # derive and compile now, not inside the first control period
    return ReducedODEPlant(
        dynamics=functools.partial(_reduced_dynamics, asm=asm),
        params=params,
        disturbance=disturbance or zero_disturbance(),
        dt=dt,
        name="symbolic",
        checks=checks or ODEChecks(),
    )


# --------------------------------------------------------------------------------------
# Comparison with the paper's Section 6 model
# --------------------------------------------------------------------------------------


@dataclass(frozen=True)
class PaperComparison:
    """Both models at the same states.

    ``bias`` is the velocity and gravity terms ``h`` of ``Mbar acc + h = generalised inputs``.

    Parameters
    ----------
    Mbar_symbolic : ndarray, shape ``(nbatch, 4, 4)``
        This module's reduced mass matrix.
    Mbar_paper : ndarray, shape ``(nbatch, 4, 4)``
        :func:`mobman.model.reduced_mass_matrix`.
    bias_symbolic : ndarray, shape ``(nbatch, 4)``
        This module's ``h`` (N, N m, N m, N m).
    bias_paper : ndarray, shape ``(nbatch, 4)``
        :func:`mobman.model.reduced_bias`.
    """

    Mbar_symbolic: FloatArray
    Mbar_paper: FloatArray
    bias_symbolic: FloatArray
    bias_paper: FloatArray

    @property
    def dMbar(self) -> FloatArray:
        """ndarray, shape ``(nbatch, 4, 4)``: ``Mbar_symbolic - Mbar_paper``."""
        return self.Mbar_symbolic - self.Mbar_paper

    @property
    def dbias(self) -> FloatArray:
        """ndarray, shape ``(nbatch, 4)``: ``bias_symbolic - bias_paper``."""
        return self.bias_symbolic - self.bias_paper

    def table(self, sample: int = 0) -> str:
        """Return the upper triangle of ``Mbar`` and the bias of one sample, side by side.

        Parameters
        ----------
        sample : int, optional
            Sample index; default 0.

        Returns
        -------
        str
            A plain-text table: entry, symbolic, paper, difference.
        """
        def row(name: str, a: float, b: float) -> str:
            a, b, c = (0.0 if abs(x) < 5e-11 else float(x) for x in (a, b, a - b))
            return f"{name:<18}{a:12.4f}{b:12.4f}{c:12.4f}"

        lines = [f"{'entry':<18}{'symbolic':>12}{'paper':>12}{'difference':>12}"]
        for i in range(4):
            for j in range(i, 4):
                name = f"M[{SPEED_NAMES[i]},{SPEED_NAMES[j]}]"
                lines.append(row(name, self.Mbar_symbolic[sample, i, j], self.Mbar_paper[sample, i, j]))
        for i in range(4):
            name = f"h[{SPEED_NAMES[i]}]"
            lines.append(row(name, self.bias_symbolic[sample, i], self.bias_paper[sample, i]))
        return "\n".join(lines)


def compare_with_paper(
    q: FloatArray,
    nu: FloatArray,
    qr_dot: FloatArray,
    p: RobotParams,
    *,
    geometry_assumptions: Mapping[str, float] | None = None,
) -> PaperComparison:
    """Compare this model with :mod:`mobman.model` at the same states (zero inputs and disturbances).

    Parameters
    ----------
    q : ndarray, shape ``(nbatch, 5)``
        ``[x, y, phi, theta1, theta2]`` (m, m, rad, rad, rad); ``(x, y)`` is C.
    nu : ndarray, shape ``(nbatch, 2)``
        ``[v, omega]`` (m/s, rad/s).
    qr_dot : ndarray, shape ``(nbatch, 2)``
        Joint rates (rad/s).
    p : RobotParams
        Parameters; fields floats or ``(nbatch,)`` arrays.
    geometry_assumptions : mapping of str to float, optional
        Overrides of :class:`Geometry`'s assumption fields (see :func:`resolve_assumptions`).

    Returns
    -------
    PaperComparison
        Both ``Mbar`` and both ``h``.

    Raises
    ------
    MobmanInputError
        An array of another shape, or bad assumptions.
    """
    q = _batch("q", q, None, 5)
    n = q.shape[0]
    zeros4 = np.zeros((n, 4))
    Mbar, f = symbolic_reduced_dynamics(
        q, nu, qr_dot, zeros4, np.zeros(3), np.zeros(2), p, geometry_assumptions=geometry_assumptions
    )
    return PaperComparison(
        Mbar_symbolic=Mbar,
        Mbar_paper=model.reduced_mass_matrix(q, p),
        bias_symbolic=-f,  # f = -h when inputs and disturbances are zero
        bias_paper=model.reduced_bias(q, np.asarray(nu, float), np.asarray(qr_dot, float), p),
    )


__all__ = [
    "Derivation",
    "PaperComparison",
    "SPEED_NAMES",
    "compare_with_paper",
    "derive",
    "energy",
    "kinetic_and_potential_energy",
    "resolve_assumptions",
    "symbolic_plant",
    "symbolic_reduced_dynamics",
    "timings",
]
