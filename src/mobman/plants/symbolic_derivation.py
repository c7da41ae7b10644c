"""The symbolic derivation of the rigid-body plant (Kane's method, ``sympy.physics.mechanics``).

:func:`derive` builds the model of :mod:`mobman.plants.symbolic` (assumptions, frames,
points and the five steps of the derivation are listed in that module's docstring) and
returns it as plain SymPy expressions in a :class:`Derivation`; the numerical plant and
the compiled kernel generate code from it (``sympy.lambdify``), nothing is copied by hand.

SymPy is imported inside the functions: importing this module is cheap, and only the
first derivation of a process (about 1 s) or a missing code cache pays for SymPy.
"""

from __future__ import annotations

import functools
import time
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from mobman.params import PARAMETER_FIELDS

#: Geometry assumptions that are symbols of the derivation (``mast_height`` only enters
#: the potential energy's constant); ``caster_reach`` is accepted and does not enter.
ASSUMPTION_SYMBOLS = ("mw", "link_axial_inertia", "mast_height")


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


@functools.cache
def derive() -> Derivation:
    """Derive the model with Kane's method (cached: the first call takes about 1 s).

    The steps are listed in the docstring of :mod:`mobman.plants.symbolic`; each has its
    helper below, called in that order (the order matters only for speed: SymPy's
    results do not depend on it).

    Returns
    -------
    Derivation
        The symbolic model.
    """
    t_start = time.perf_counter()
    import sympy.physics.mechanics as me

    sy = _symbols()
    fr = _frames(sy)
    pt = _points(sy, fr)
    qs, us, qdot_rhs, kd, qdot_sub = _kinematics(sy, fr, pt)
    bodies = _bodies(sy, fr, pt)
    # Step 4: Kane's equations, M u_dot = forcing.
    kane = me.KanesMethod(fr["N"], q_ind=qs, u_ind=us, kd_eqs=kd)
    kane.kanes_equations(bodies, _loads(sy, fr, pt))
    return _results(sy, fr, pt, qs, us, qdot_rhs, qdot_sub, kane, bodies, t_start)


def _symbols() -> dict[str, Any]:
    """The symbols: coordinates and speeds (functions of time), parameters, loads.

    Returns
    -------
    dict
        ``t``; ``x, y, phi, th1, th2, psR, psL`` coordinates (psi: the cyclic wheel spin
        angles); ``v, om, w1, w2`` independent speeds; ``par`` (the
        :class:`~mobman.params.RobotParams` fields) and ``asm`` (the assumptions) by
        name; ``u_in`` the four input torques and ``tau_d`` the five disturbances.
    """
    import sympy as sm
    import sympy.physics.mechanics as me

    t = me.dynamicsymbols._t
    x, y, phi, th1, th2, psR, psL = me.dynamicsymbols("x y phi theta1 theta2 psi_right psi_left")
    v, om, w1, w2 = me.dynamicsymbols("v omega theta1_dot theta2_dot")
    par = {
        name: (sm.Symbol(name, positive=True) if name in ("r", "R", "g", "m0")
               else sm.Symbol(name, real=True))
        for name in PARAMETER_FIELDS
    }
    asm = {name: sm.Symbol(name, real=True) for name in ASSUMPTION_SYMBOLS}
    u_in = sm.symbols("tau_right tau_left tau_1 tau_2", real=True)
    tau_d = sm.symbols("tau_d1_x tau_d1_y tau_d1_phi tau_d2_1 tau_d2_2", real=True)
    return {"t": t, "x": x, "y": y, "phi": phi, "th1": th1, "th2": th2, "psR": psR, "psL": psL,
            "v": v, "om": om, "w1": w1, "w2": w2, "par": par, "asm": asm, "u_in": u_in,
            "tau_d": tau_d}


def _frames(sy: Mapping[str, Any]) -> dict[str, Any]:
    """The reference frames.

    N world, P platform (yaw phi), L1 link 1 (theta1 about z_P), L2 link 2 (theta2 about
    ``a2 = e1 x z = -y_L1``, so theta2 > 0 moves the tip along +x_L1), WR / WL wheels
    (spin psi about y_P).

    Returns
    -------
    dict
        ``N, P, L1, L2, WR, WL`` (``ReferenceFrame``) and ``a2`` (joint 2's axis).
    """
    import sympy.physics.mechanics as me

    N = me.ReferenceFrame("N")
    P = me.ReferenceFrame("P")
    P.orient_axis(N, N.z, sy["phi"])
    L1 = me.ReferenceFrame("L1")
    L1.orient_axis(P, P.z, sy["th1"])
    a2 = -L1.y  # joint 2 axis
    L2 = me.ReferenceFrame("L2")
    L2.orient_axis(L1, a2, sy["th2"])
    WR = me.ReferenceFrame("WR")
    WR.orient_axis(P, P.y, sy["psR"])
    WL = me.ReferenceFrame("WL")
    WL.orient_axis(P, P.y, sy["psL"])
    return {"N": N, "P": P, "L1": L1, "L2": L2, "WR": WR, "WL": WL, "a2": a2}


def _points(sy: Mapping[str, Any], fr: Mapping[str, Any]) -> dict[str, Any]:
    """The points (positions only; velocities come in :func:`_kinematics`).

    O ground origin; C arm base (at axle height r); G = C - d x_P (axle midpoint); wheel
    centres G -/+ R y_P; contact points r below them; J1 joint 1 on the mast top; G1, G2
    link centres of mass; J2 joint 2.

    Returns
    -------
    dict
        ``O, C, G, WRc, WLc, KR, KL, J1, G1, J2, G2`` (``Point``).
    """
    import sympy.physics.mechanics as me

    par, asm = sy["par"], sy["asm"]
    l1, l2, r, R, d = par["l1"], par["l2"], par["r"], par["R"], par["d"]
    h = asm["mast_height"]
    N, P, L1, L2 = fr["N"], fr["P"], fr["L1"], fr["L2"]
    O = me.Point("O")
    O.set_vel(N, 0)
    C = O.locatenew("C", sy["x"] * N.x + sy["y"] * N.y + r * N.z)
    G = C.locatenew("G", -d * P.x)
    WRc = G.locatenew("WRc", -R * P.y)
    WLc = G.locatenew("WLc", R * P.y)
    KR = WRc.locatenew("KR", -r * N.z)
    KL = WLc.locatenew("KL", -r * N.z)
    J1 = C.locatenew("J1", (h - r) * N.z)
    G1 = J1.locatenew("G1", l1 / 2 * L1.x)
    J2 = J1.locatenew("J2", l1 * L1.x)
    G2 = J2.locatenew("G2", -l2 * L2.z)
    return {"O": O, "C": C, "G": G, "WRc": WRc, "WLc": WLc, "KR": KR, "KL": KL, "J1": J1,
            "G1": G1, "J2": J2, "G2": G2}


def _kinematics(sy: Mapping[str, Any], fr: Mapping[str, Any], pt: Mapping[str, Any]) -> tuple:
    """Steps 1 and 2: the kinematic differential equations and every point's velocity.

    Step 1 is Eq. (12) plus rolling of both wheels; step 2 is ``v_C = d/dt(r_OC)`` with
    step 1 substituted, in P (``v x_P + d omega y_P``), and the others by
    ``v_B = v_A + w x r_AB`` on the body that carries A and B (set on the points).

    Returns
    -------
    tuple
        ``(qs, us, qdot_rhs, kd, qdot_sub)``: coordinates, speeds, the right-hand sides
        of step 1, its equations (``q_dot - rhs``) and its substitution dictionary.
    """
    import sympy as sm
    import sympy.physics.mechanics as me

    par = sy["par"]
    r, R, d = par["r"], par["R"], par["d"]
    phi, v, om, w1, w2 = sy["phi"], sy["v"], sy["om"], sy["w1"], sy["w2"]
    N, P, L1, L2, WR, WL = fr["N"], fr["P"], fr["L1"], fr["L2"], fr["WR"], fr["WL"]
    qs = [sy["x"], sy["y"], phi, sy["th1"], sy["th2"], sy["psR"], sy["psL"]]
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
    t = sy["t"]
    kd = [qi.diff(t) - rhs for qi, rhs in zip(qs, qdot_rhs)]
    qdot_sub = {qi.diff(t): rhs for qi, rhs in zip(qs, qdot_rhs)}
    C = pt["C"]
    vC = C.pos_from(pt["O"]).dt(N).subs(qdot_sub).express(P)
    vC = sum((sm.trigsimp(vC.dot(e)) * e for e in (P.x, P.y, P.z)), me.Vector(0))
    C.set_vel(N, vC)
    P.set_ang_vel(N, om * N.z)
    L1.set_ang_vel(P, w1 * P.z)
    L2.set_ang_vel(L1, w2 * fr["a2"])
    WR.set_ang_vel(P, qdot_rhs[5] * P.y)
    WL.set_ang_vel(P, qdot_rhs[6] * P.y)
    for point, base, frame in (
        ("G", "C", P), ("WRc", "G", P), ("WLc", "G", P), ("J1", "C", P),
        ("G1", "J1", L1), ("J2", "J1", L1), ("G2", "J2", L2), ("KR", "WRc", WR), ("KL", "WLc", WL),
    ):
        pt[point].v2pt_theory(pt[base], N, frame)
    return qs, us, qdot_rhs, kd, qdot_sub


def _bodies(sy: Mapping[str, Any], fr: Mapping[str, Any], pt: Mapping[str, Any]) -> list[Any]:
    """The five rigid bodies, inertia dyadics about their centres of mass.

    The wheel dyadic is written in P: it is axisymmetric about y_P, so it is the same in
    the spinning frame.

    Returns
    -------
    list of RigidBody
        Chassis, right wheel, left wheel, link 1, link 2.
    """
    import sympy.physics.mechanics as me

    par, asm = sy["par"], sy["asm"]
    m0, m1, m2 = par["m0"], par["m1"], par["m2"]
    Iw, I0, I1, I2 = par["Iw"], par["I0"], par["I1"], par["I2"]
    mw, Ja = asm["mw"], asm["link_axial_inertia"]
    P, L1, L2 = fr["P"], fr["L1"], fr["L2"]
    G, WRc, WLc, G1, G2 = pt["G"], pt["WRc"], pt["WLc"], pt["G1"], pt["G2"]
    chassis = me.RigidBody("chassis", G, P, m0 - 2 * mw, (me.inertia(P, I0 / 2, I0 / 2, I0), G))
    wheel_inertia = me.inertia(P, Iw / 2, Iw, Iw / 2)
    wheel_r = me.RigidBody("wheel_right", WRc, fr["WR"], mw, (wheel_inertia, WRc))
    wheel_l = me.RigidBody("wheel_left", WLc, fr["WL"], mw, (wheel_inertia, WLc))
    link1 = me.RigidBody("link1", G1, L1, m1, (me.inertia(L1, Ja, I1, I1), G1))
    link2 = me.RigidBody("link2", G2, L2, m2, (me.inertia(L2, I2, I2, Ja), G2))
    return [chassis, wheel_r, wheel_l, link1, link2]


def _loads(sy: Mapping[str, Any], fr: Mapping[str, Any], pt: Mapping[str, Any]) -> list[Any]:
    """Step 3: the loads.

    Gravity; wheel torques chassis<->wheel; joint torques (with the disturbances
    ``-tau_d2``) between consecutive bodies; ``-tau_d1`` on C / on P.

    Returns
    -------
    list of (Point or ReferenceFrame, Vector)
        Forces on points, torques on frames.
    """
    par, mw = sy["par"], sy["asm"]["mw"]
    m0, m1, m2, g = par["m0"], par["m1"], par["m2"], par["g"]
    tR, tL, t1, t2 = sy["u_in"]
    d1x, d1y, d1phi, d21, d22 = sy["tau_d"]
    N, P, L1, L2, a2 = fr["N"], fr["P"], fr["L1"], fr["L2"], fr["a2"]
    tau_j1 = t1 - d21
    tau_j2 = t2 - d22
    return [
        (pt["G"], -(m0 - 2 * mw) * g * N.z),
        (pt["WRc"], -mw * g * N.z),
        (pt["WLc"], -mw * g * N.z),
        (pt["G1"], -m1 * g * N.z),
        (pt["G2"], -m2 * g * N.z),
        (fr["WR"], tR * P.y),
        (fr["WL"], tL * P.y),
        (P, -(tR + tL) * P.y),
        (L1, tau_j1 * P.z),
        (P, -tau_j1 * P.z),
        (L2, tau_j2 * a2),
        (L1, -tau_j2 * a2),
        (pt["C"], -d1x * N.x - d1y * N.y),
        (P, -d1phi * N.z),
    ]


def _results(sy: Mapping[str, Any], fr: Mapping[str, Any], pt: Mapping[str, Any], qs: list[Any],
             us: list[Any], qdot_rhs: list[Any], qdot_sub: Mapping[Any, Any], kane: Any,
             bodies: list[Any], t_start: float) -> Derivation:
    """The :class:`Derivation` in plain symbols (no functions of time), with its checks.

    Returns
    -------
    Derivation
        The model.

    Raises
    ------
    RuntimeError
        A wheel spin angle or time left in the model (a derivation error).
    """
    import sympy as sm
    import sympy.physics.mechanics as me

    N, O, t = fr["N"], pt["O"], sy["t"]
    u_in, tau_d, g = sy["u_in"], sy["tau_d"], sy["par"]["g"]
    plain_q = sm.symbols("x y phi theta1 theta2", real=True)
    plain_psi = sm.symbols("psi_right psi_left", real=True)
    plain_u = sm.symbols("v omega theta1_dot theta2_dot", real=True)
    to_plain = dict(zip(qs, (*plain_q, *plain_psi))) | dict(zip(us, plain_u))

    def plain(expr: Any) -> Any:
        return me.msubs(expr, to_plain)

    M = plain(kane.mass_matrix)
    forcing = plain(kane.forcing)
    zero_loads = {s: 0 for s in (*u_in, *tau_d)}

    def residual(point: Any) -> Any:
        diff = point.pos_from(O).dt(N).subs(qdot_sub) - point.vel(N)
        return plain(diff.to_matrix(N))

    leaked = (M.free_symbols | forcing.free_symbols) & {*plain_psi, t}
    if leaked:  # pragma: no cover - a derivation error, not a user error
        raise RuntimeError(f"wheel spin angles or time left in the model: {leaked}")
    return Derivation(
        q=tuple(plain_q), speeds=tuple(plain_u), inputs=tuple(u_in), disturbances=tuple(tau_d),
        params=sy["par"], assumptions=sy["asm"], mass_matrix=M, forcing=forcing,
        input_matrix=forcing.jacobian(u_in), disturbance_matrix=forcing.jacobian(tau_d),
        bias=-forcing.subs(zero_loads),
        kinetic_energy=plain(sum(body.kinetic_energy(N) for body in bodies)),
        potential_energy=plain(sum(body.mass * g * body.masscenter.pos_from(O).dot(N.z)
                                   for body in bodies)),
        kinematics=plain(sm.Matrix(qdot_rhs)),
        kinematic_residuals={p.name: residual(p) for p in
                             (pt[n] for n in ("C", "G", "WRc", "WLc", "J1", "G1", "J2", "G2"))},
        contact_velocities={"right": plain(pt["KR"].vel(N).to_matrix(N)),
                            "left": plain(pt["KL"].vel(N).to_matrix(N))},
        G_lateral_velocity=plain(pt["G"].vel(N).dot(fr["P"].y)),
        seconds=time.perf_counter() - t_start,
    )


def argument_symbols(dv: Derivation) -> list[Any]:
    """Return the positional arguments of the generated functions, in order.

    The order in which the NumPy plant (:mod:`mobman.plants.symbolic`) and the compiled
    plant (:mod:`mobman.kernel.symbolic_plant`) pass their values: ``q`` (5), speeds (4),
    inputs (4), disturbances (5), the 13 parameters in
    :data:`~mobman.params.PARAMETER_FIELDS` order, the 3 :data:`ASSUMPTION_SYMBOLS`.

    Parameters
    ----------
    dv : Derivation
        The model.

    Returns
    -------
    list of sympy.Symbol
        34 symbols.
    """
    return [
        *dv.q, *dv.speeds, *dv.inputs, *dv.disturbances,
        *(dv.params[n] for n in PARAMETER_FIELDS), *(dv.assumptions[n] for n in ASSUMPTION_SYMBOLS),
    ]
