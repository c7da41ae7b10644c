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
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from mobman.config import settings
from mobman.disturbances import zero_disturbance
from mobman.errors import MobmanInputError
from mobman.io import write_text
from mobman.model import reduced_bias, reduced_mass_matrix
from mobman.params import PARAMETER_FIELDS, ParameterSchedule, RobotParams, as_schedule
from mobman.plants.base import ODEChecks, ReducedODEPlant
from mobman.plants.geometry import Geometry
from mobman.plants.symbolic_derivation import (
    ASSUMPTION_SYMBOLS,
    Derivation,
    argument_symbols,
    derive,
)
from mobman.registry import PlantSpec, register_plant

FloatArray = npt.NDArray[np.float64]

#: Names of the rows/columns of ``Mbar`` (the reduced generalised speeds).
SPEED_NAMES = ("v", "omega", "theta1", "theta2")

_GEOMETRY_DEFAULTS: dict[str, float] = {
    f.name: f.default
    for f in dataclasses.fields(Geometry)
    if f.name not in PARAMETER_FIELDS and f.default is not dataclasses.MISSING
}


# --------------------------------------------------------------------------------------
# Generated code (the derivation itself: mobman.plants.symbolic_derivation)
# --------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Numeric:
    mass_forcing: Callable[..., list[Any]]  # -> 16 entries of M (row-major), 4 of forcing
    energy: Callable[..., list[Any]]  # -> [T, V]
    seconds: float  # wall time of lambdify (s)


def source_digest() -> str:
    """Return the hash of what the generated code is made from (16 hex digits).

    Why: the generated code is cached on disk (here and by the compiled kernel,
    :mod:`mobman.kernel.symbolic_plant`); it must be regenerated when the derivation,
    the argument order or the code generation changes, or when SymPy does.

    Returns
    -------
    str
        SHA-256 prefix of this module, :mod:`mobman.plants.symbolic_derivation` and the
        SymPy version.
    """
    from importlib.metadata import version

    from mobman.plants import symbolic_derivation

    h = hashlib.sha256()
    h.update(Path(__file__).read_bytes())
    h.update(Path(symbolic_derivation.__file__).read_bytes())
    h.update(version("sympy").encode())
    return h.hexdigest()[:16]


def _cache_path() -> Path:
    """Where the generated NumPy code is kept: one file per :func:`source_digest` in
    :attr:`mobman.config.Settings.cache_dir` (``$MOBMAN_CACHE_DIR`` or ``~/.cache/mobman``)."""
    return settings().cache_dir / f"symbolic_plant_{source_digest()}.py"


_NUMPY_NAMESPACE = {"sin": np.sin, "cos": np.cos, "sqrt": np.sqrt, "numpy": np}


def _load_cached(path: Path) -> tuple[Callable[..., list[Any]], Callable[..., list[Any]]] | None:
    """The two generated functions from a cache file; None when it is missing or broken."""
    try:
        code = compile(path.read_text(), str(path), "exec")
        ns: dict[str, Any] = dict(_NUMPY_NAMESPACE)
        # Why exec: the file is lambdify's own output, which names sin, cos, sqrt as globals
        # (not imports); it was generated by _numeric below from this very code (the file
        # name is the hash of its sources), in the user's own cache folder.
        exec(code, ns)  # noqa: S102
        return ns["mass_forcing"], ns["energy"]
    except (OSError, SyntaxError, KeyError, NameError):
        return None


@functools.cache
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
    args = argument_symbols(dv)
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
        write_text(path, source)  # atomic: a concurrent process never reads half a file
    except OSError:
        pass  # read-only home: keep the in-process cache only
    return _Numeric(mass_forcing, energy, seconds)


def timings() -> dict[str, float]:
    """Return the seconds spent deriving (``derive``) and generating code (``lambdify``).

    Once per process.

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


def resolve_assumptions(
        geometry_assumptions: Mapping[str, float] | None = None) -> dict[str, float]:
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
            raise MobmanInputError(
                f"geometry_assumptions.{name} must be a finite value >= 0, got {value}")
    return out


def _batch(name: str, value: Any, n: int | None, width: int, *,
           allow_single: bool = False) -> FloatArray:
    """``value`` as ``(1 | n, width)`` (or ``(width,)`` as one row when allowed), else raise."""
    arr = np.asarray(value, dtype=float)
    if allow_single and arr.shape == (width,):
        return arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != width or (n is not None and arr.shape[0] not in (1, n)):
        expected = (f"({'nbatch' if n is None else n}, {width})"
                    + (f" or ({width},)" if allow_single else ""))
        raise MobmanInputError(f"{name} must have shape {expected}, got {arr.shape}")
    return arr


def _arguments(
    q: FloatArray, nu: FloatArray, qr_dot: FloatArray, u: FloatArray,
    tau_d1: FloatArray, tau_d2: FloatArray, p: RobotParams, asm: Mapping[str, float],
) -> list[Any]:
    return [
        *q.T, *nu.T, *qr_dot.T, *u.T, *tau_d1.T, *tau_d2.T,
        *(np.asarray(getattr(p, name), dtype=float) for name in PARAMETER_FIELDS),
        *(asm[name] for name in ASSUMPTION_SYMBOLS),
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
            f"params.m0 must exceed the two wheel masses 2*mw = {2.0 * asm['mw']} kg, "
            f"got {m0.tolist()}"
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


def plant_assumptions(plant: Any) -> dict[str, float]:
    """Return the geometry assumptions a symbolic plant was built with.

    Parameters
    ----------
    plant : ReducedODEPlant
        A plant of :func:`symbolic_plant`.

    Returns
    -------
    dict of str to float
        ``mw`` (kg), ``link_axial_inertia`` (kg m^2), ``mast_height`` (m),
        ``caster_reach`` (m).

    Raises
    ------
    MobmanInputError
        ``plant`` was not built by :func:`symbolic_plant`.
    """
    keywords = getattr(getattr(plant, "dynamics", None), "keywords", None) or {}
    if "asm" not in keywords:
        raise MobmanInputError(f"plant {getattr(plant, 'name', plant)!r} is not a symbolic plant")
    return dict(keywords["asm"])


SPEC = register_plant(PlantSpec(
    "symbolic", symbolic_plant, title="rigid body (SymPy, Kane)",
    description="the physical robot derived with Kane's method, RK4",
    compiled="mobman.kernel.forms:SYMBOLIC_PLANT", rank=1,
    dynamics=_reduced_dynamics,
))
"""The registration of the symbolic plant (entry point ``symbolic`` of ``mobman.plants``)."""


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
                lines.append(row(name, self.Mbar_symbolic[sample, i, j],
                                 self.Mbar_paper[sample, i, j]))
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
    """Compare this model with :mod:`mobman.model` at the same states.

    Zero inputs and disturbances.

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
        q, nu, qr_dot, zeros4, np.zeros(3), np.zeros(2), p,
        geometry_assumptions=geometry_assumptions,
    )
    return PaperComparison(
        Mbar_symbolic=Mbar,
        Mbar_paper=reduced_mass_matrix(q, p),
        bias_symbolic=-f,  # f = -h when inputs and disturbances are zero
        bias_paper=reduced_bias(q, np.asarray(nu, float), np.asarray(qr_dot, float), p),
    )


__all__ = [
    "ASSUMPTION_SYMBOLS",
    "SPEED_NAMES",
    "Derivation",
    "PaperComparison",
    "argument_symbols",
    "compare_with_paper",
    "derive",
    "energy",
    "kinetic_and_potential_energy",
    "plant_assumptions",
    "resolve_assumptions",
    "source_digest",
    "symbolic_plant",
    "symbolic_reduced_dynamics",
    "timings",
]
