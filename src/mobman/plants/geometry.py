"""The physical robot of the paper's Fig. 1, defined precisely (shared by the
SymPy-derived plant and the MuJoCo plant; the paper's Section 6 model does not use it).

Frames: world ``W`` (z up, ground plane z = 0). Platform frame ``P``: origin at G, the
midpoint of the driven-wheel axle, at axle height ``r``; ``x_P`` forward (heading
``phi``), ``y_P`` to the left, ``z_P`` up.

Bodies and the Table 1 parameter each one carries:

========  ==========================================================================
chassis   mass ``m0 - 2 mw`` with its centre of mass at G; yaw inertia about the
          vertical through G ``I0`` (minus nothing: wheel yaw inertia is extra);
          roll/pitch inertias ``I0/2`` (irrelevant to the planar motion).
          Carries a rigid mast at C = G + d x_P whose top, at height ``mast_height``,
          is joint 1. Passive support: four frictionless ball casters (radius 0.05 m,
          normal force only, just touching the ground) at ``caster_reach`` from G,
          ahead, left, behind and right of it; they keep the 0.3 m-track chassis from
          tipping under an arm reaching ~2 m and do not enter the planar dynamics
          (MuJoCo measures tilt < 1e-5 rad).
wheels    two, at G -/+ R y_P (right wheel at -R, as the paper's B: a positive
          right-wheel torque turns the platform counter-clockwise), radius ``r``,
          mass ``mw`` each, spin inertia ``Iw`` about the axle, diametral inertia
          ``Iw / 2`` (thin disc). Driven by ``tau_right``, ``tau_left`` acting between
          chassis and wheel. Roll without slipping: no lateral slip of G and
          ``psi_dot_right = (v + R omega) / r``, ``psi_dot_left = (v - R omega) / r``.
link 1    turns about the vertical axis through C (``theta1`` measured from ``x_P``);
          a horizontal bar of length ``l1``, mass ``m1``, centre of mass at ``l1/2``
          from the axis, inertia about its centre of mass ``I1`` about the vertical
          and about the horizontal axis across the bar, ``link_axial_inertia``
          about its own length.
link 2    turns about a horizontal axis at the outer end of link 1, perpendicular to
          link 1 (``theta2 = 0`` hanging straight down, positive swinging the tip
          outwards/upwards in the vertical plane that contains link 1), so gravity
          acts on joint 2 only, as in the paper's F2; the axis is ``-y`` of link 1's
          frame (``e_link1 x z``), so a positive ``tau_2`` lifts the tip outwards. Mass
          ``m2`` with its centre of mass at ``l2`` from joint 2 (the paper's lever arm in
          F2 = m2 g l2 sin theta2), inertia about its centre of mass ``I2`` about both axes
          perpendicular to the link, ``link_axial_inertia`` about its length.
========  ==========================================================================

Physical admissibility (the paper's numbers are taken as they are, and flagged):

* ``Iw = 2 kg m^2`` on a 1 kg wheel of radius 0.1 m is 200 times what a solid disc
  can have; read it as wheel plus reflected motor/gearbox inertia. Its diametral
  share ``Iw / 2`` still adds ``Iw + 2 mw R^2`` of yaw inertia.
* link 2's principal inertias ``(I2, I2, link_axial_inertia)`` satisfy the triangle
  inequality only while ``I2 >= link_axial_inertia / 2``; Table 1's ``I2(t)`` violates
  it just before ``t = 3 pi`` (MuJoCo then stops the sample), another reason for a
  floor on ``I2``.

What this changes against the paper's Section 6 model (reported, not hidden):

* The paper puts ``m0`` at C and ``m1 + m2`` at a point ``d`` ahead of C; here the
  chassis mass is at G (a distance ``d`` *behind* C) and the arm masses move with the
  joints.
* The paper's wheel term ``b = 2 Iw / r^2`` acts laterally (``b sin^2 phi`` in the x-x
  entry); rolling wheels resist *forward* motion, so here it acts along ``x_P``.
* The paper's arm inertia is constant (``M22 = diag(I1 + I2, I2)``) and couples to the
  platform only through ``I12`` on ``phi``; here joint 2 sees ``I2 + m2 l2^2`` and
  joint 1 a yaw inertia that depends on ``theta2``, with Coriolis and centripetal
  coupling to the platform.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mobman.errors import MobmanInputError
from mobman.params import RobotParams


@dataclass(frozen=True)
class Geometry:
    """Dimensions and inertias of the physical robot (SI units), from :class:`RobotParams`.

    The fields after ``g`` are assumptions the paper does not give; their defaults are
    stated choices (see the module docstring). Every field is a float (one robot, not a
    batch).

    Parameters
    ----------
    m0 : float
        Platform total mass, chassis and both wheels (kg).
    m1 : float
        Link 1 mass (kg).
    m2 : float
        Link 2 mass (kg).
    l1 : float
        Link 1 length, joint 1 axis to joint 2 axis (m).
    l2 : float
        Joint 2 axis to link 2's centre of mass (m).
    r : float
        Wheel radius (m).
    R : float
        Half track (m).
    d : float
        G to C (m).
    Iw : float
        Wheel spin inertia (kg m^2).
    I0 : float
        Chassis yaw inertia about G (kg m^2).
    I1 : float
        Link 1 inertia about its centre of mass (kg m^2).
    I2 : float
        Link 2 inertia about its centre of mass (kg m^2).
    g : float
        Gravity (m/s^2).
    mw : float, optional
        Mass of one wheel, taken out of ``m0`` (kg); default 1.
    mast_height : float, optional
        Height of joint 1 (and link 1) above the ground (m); default 1.6.
    link_axial_inertia : float, optional
        Inertia of a link about its own length (kg m^2); default 1e-3.
    caster_reach : float, optional
        Distance of the outrigger casters from G (m); default 1.5.
    """

    m0: float  # kg, platform total mass (chassis + both wheels)
    m1: float  # kg
    m2: float  # kg
    l1: float  # m, link 1 length (joint 1 axis to joint 2 axis)
    l2: float  # m, joint 2 axis to link 2 centre of mass
    r: float  # m, wheel radius
    R: float  # m, half track
    d: float  # m, G to C
    Iw: float  # kg m^2, wheel spin inertia
    I0: float  # kg m^2, chassis yaw inertia about G
    I1: float  # kg m^2, link 1 inertia about its centre of mass
    I2: float  # kg m^2, link 2 inertia about its centre of mass
    g: float  # m/s^2
    mw: float = 1.0  # kg, mass of one wheel (taken out of m0)
    mast_height: float = 1.6  # m, height of joint 1 (and link 1) above the ground
    link_axial_inertia: float = 1e-3  # kg m^2, inertia of a link about its own length
    caster_reach: float = 1.5  # m, distance of the outrigger casters from G

    @classmethod
    def from_params(cls, p: RobotParams, **assumptions: float) -> Geometry:
        """Return the geometry of one robot from scalar parameters (a batch element, not a batch).

        Parameters
        ----------
        p : RobotParams
            Parameters whose fields are floats.
        **assumptions : float
            Values for ``mw``, ``mast_height``, ``link_axial_inertia``, ``caster_reach``.

        Returns
        -------
        Geometry
            The geometry.

        Raises
        ------
        MobmanInputError
            A parameter that is a batch array, ``m0 <= 2 mw``, or ``mast_height <=
            l2 + 0.05`` (link 2 would touch the ground).
        """
        values = {}
        for name in ("m0", "m1", "m2", "l1", "l2", "r", "R", "d", "Iw", "I0", "I1", "I2", "g"):
            v = np.asarray(getattr(p, name), dtype=float)
            if v.ndim != 0:
                raise MobmanInputError(
                    "Geometry.from_params needs scalar parameters, "
                    f"got params.{name} of shape {v.shape}"
                )
            values[name] = float(v)
        geom = cls(**values, **assumptions)
        if geom.m0 <= 2 * geom.mw:
            raise MobmanInputError(
                f"params.m0 must exceed the two wheel masses 2*mw = {2 * geom.mw} kg, got {geom.m0}"
            )
        if geom.mast_height <= geom.l2 + 0.05:
            raise MobmanInputError(
                f"mast_height must exceed l2 + 0.05 m = {geom.l2 + 0.05} m so link 2 clears "
                f"the ground, got {geom.mast_height}"
            )
        return geom

    @property
    def chassis_mass(self) -> float:
        """float: the chassis mass ``m0 - 2 mw`` (kg), at G."""
        return self.m0 - 2.0 * self.mw
