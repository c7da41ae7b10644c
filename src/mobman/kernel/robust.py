"""Compiled form of the robust baseline (:func:`mobman.controllers.robust_adaptive.robust_law`):
Eqs. (41)-(46) with constant ``Theta = gains.Theta*_const``. No controller state."""

from __future__ import annotations

from numba import njit

from mobman.kernel.common import P_THETA1C, P_THETA2C, robust_output, robust_terms

NAME = "robust"
STATE_SIZE = 0


@njit
def control(t, x, rp, ra, c, par, tau, sig, cdot):
    """``tau (4)``, ``sig (13)`` from ``x (9)``, references ``rp (7)``, ``ra (6)``."""
    terms = robust_terms(x, rp, ra, par)
    robust_output(x, par, terms, par, P_THETA1C, P_THETA2C, tau, sig)
