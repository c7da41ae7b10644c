"""Compiled form of the robust baseline (:func:`mobman.controllers.robust_adaptive.robust_law`):
Eqs. (41)-(46) with constant ``Theta = gains.Theta*_const``. No controller state."""

from __future__ import annotations

from numba import njit

from mobman.kernel.common import robust_output, robust_terms
from mobman.kernel.layout import P_THETA1C, P_THETA2C

NAME = "robust"
STATE_SIZE = 0


@njit(error_model="numpy")
def control(t, x, rp, ra, c, par, cdot):
    """``(tau (4), signals (13))`` (tuples) from ``x (9)``, references ``rp (7)``, ``ra (6)``
    (tuples) and the parameters ``par``; no state."""
    return robust_output(x, par, robust_terms(x, rp, ra, par), par, P_THETA1C, P_THETA2C)
