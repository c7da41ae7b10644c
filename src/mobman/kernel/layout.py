"""Layouts of the kernel's flat parameter vectors, computed from one declared list.

The compiled laws read their parameters from one float64 row ``par`` by offset
(``par[P_KAPPA1 + 2]``); :func:`mobman.kernel._pack.paper_controller_params` fills that
row. Both sides use the offsets computed here from :data:`PAPER_PARAMS`, the one ordered
list of ``(name, size)``, so an entry added or resized moves every later offset on both
sides at once (no hand-numbered constant can drift from the packing code).

The module needs neither numba nor NumPy: the offsets are plain ``int`` constants, which
numba folds into the compiled code as literals (reading a module-level int in an
``@njit`` function costs nothing at run time).
"""

from __future__ import annotations

from collections.abc import Sequence


def _layout(fields: Sequence[tuple[str, int]]) -> tuple[dict[str, int], int]:
    """Offsets of consecutive fields in one flat vector.

    Parameters
    ----------
    fields : sequence of (str, int)
        ``(name, size)`` in storage order; sizes >= 1, names unique.

    Returns
    -------
    offsets : dict of str to int
        Index of each field's first entry.
    total : int
        Length of the vector (sum of the sizes).

    Raises
    ------
    ValueError
        A repeated name or a size below 1 (a programming error in the declaration).
    """
    offsets: dict[str, int] = {}
    total = 0
    for name, size in fields:
        if name in offsets or size < 1:
            raise ValueError(f"bad layout entry {name!r} (size {size})")
        offsets[name] = total
        total += size
    return offsets, total


#: The parameter row of the paper's three compiled controllers, in storage order:
#: gains (Eq. 14's k1..k3, boundary layer, tracking flag, 2x2 and 4x4 matrices row-major,
#: 4-vectors) then terms of the nominal model (closed forms of
#: :func:`mobman.model.reduced_mass_matrix` and :func:`mobman.model.reduced_bias`).
PAPER_PARAMS: tuple[tuple[str, int], ...] = (
    ("k1", 1), ("k2", 1), ("k3", 1),  # Eq. (14) gains (1/s, 1/m^2, 1/m)
    ("boundary_layer", 1),  # eps of sign_or_sat (0: the printed sign)
    ("axle", 1),  # 1.0: tracking = "axle", 0.0: "printed"
    ("k", 4), ("kappa1", 4), ("kappa2", 4),  # 2x2, row-major
    ("Theta1_const", 4), ("Theta2_const", 4),  # robust baseline's constant bounds
    ("mu1", 16), ("mu2", 16),  # 4x4 leakage of Eqs. (47)-(48)
    ("Gamma1_inv", 16), ("Gamma2_inv", 16),  # 4x4 inverse adaptation gains
    ("d", 1),  # nominal d (m)
    ("m012", 1),  # nominal m0 + m1 + m2 (kg)
    ("J33", 1),  # nominal Mbar[omega, omega] (kg m^2)
    ("I12", 1),  # nominal I1 + I2 (kg m^2)
    ("I2", 1),  # nominal I2 (kg m^2)
    ("gamma", 1),  # nominal d (b/2 + m0 + 2 m12) (kg m)
    ("m2gl2", 1),  # nominal m2 g l2 (N m)
    ("half_r", 1),  # nominal r / 2 (m)
    ("R", 1),  # nominal R (m)
)

PAPER_OFFSETS, N_PAPER_PARAMS = _layout(PAPER_PARAMS)
"""Offset of each :data:`PAPER_PARAMS` entry, and the row's length."""

P_K1 = PAPER_OFFSETS["k1"]
P_K2 = PAPER_OFFSETS["k2"]
P_K3 = PAPER_OFFSETS["k3"]
P_BL = PAPER_OFFSETS["boundary_layer"]
P_AXLE = PAPER_OFFSETS["axle"]
P_K = PAPER_OFFSETS["k"]
P_KAPPA1 = PAPER_OFFSETS["kappa1"]
P_KAPPA2 = PAPER_OFFSETS["kappa2"]
P_THETA1C = PAPER_OFFSETS["Theta1_const"]
P_THETA2C = PAPER_OFFSETS["Theta2_const"]
P_MU1 = PAPER_OFFSETS["mu1"]
P_MU2 = PAPER_OFFSETS["mu2"]
P_G1INV = PAPER_OFFSETS["Gamma1_inv"]
P_G2INV = PAPER_OFFSETS["Gamma2_inv"]
P_D = PAPER_OFFSETS["d"]
P_M012 = PAPER_OFFSETS["m012"]
P_J33 = PAPER_OFFSETS["J33"]
P_I12 = PAPER_OFFSETS["I12"]
P_I2 = PAPER_OFFSETS["I2"]
P_GAMMA = PAPER_OFFSETS["gamma"]
P_M2GL2 = PAPER_OFFSETS["m2gl2"]
P_HALF_R = PAPER_OFFSETS["half_r"]
P_R = PAPER_OFFSETS["R"]

#: Signals of the paper's controllers, in this order: nu_d (2), e_platform (3),
#: e_arm (2), z (2), r (2), tau_bar_v (2) (:data:`mobman.controllers.base.PAPER_SIGNALS`).
N_PAPER_SIGNALS = 13

#: The platform-reference row of :func:`mobman.kernel._pack.pack_reference`, in storage
#: order: the start pose, the offset d of the arm base, the two velocity signals
#: (:class:`~mobman.references.Signal`: mean, amplitude, rate, phase) and a flag.
REFERENCE_PARAMS: tuple[tuple[str, int], ...] = (
    ("x0", 1), ("y0", 1), ("phi0", 1),  # start pose of C (m, m, rad)
    ("d", 1),  # offset of the arm base C ahead of the axle point A (m)
    ("v", 4),  # v(t): mean, amplitude, rate, phase (m/s, m/s, rad/s, rad)
    ("omega", 4),  # omega(t): likewise (rad/s, rad/s, rad/s, rad)
    ("const", 1),  # 1.0: v and omega constant (closed-form positions), else 0.0
)

REFERENCE_OFFSETS, N_RP = _layout(REFERENCE_PARAMS)
"""Offset of each :data:`REFERENCE_PARAMS` entry, and the row's length."""

RP_X0 = REFERENCE_OFFSETS["x0"]
RP_Y0 = REFERENCE_OFFSETS["y0"]
RP_PHI0 = REFERENCE_OFFSETS["phi0"]
RP_D = REFERENCE_OFFSETS["d"]
RP_V = REFERENCE_OFFSETS["v"]
RP_W = REFERENCE_OFFSETS["omega"]
RP_CONST = REFERENCE_OFFSETS["const"]
