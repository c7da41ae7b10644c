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
    """Evaluate the robust baseline, Eqs. (41)-(46) with constant ``Theta``, for one sample.

    Parameters
    ----------
    t : float
        Time (s); unused (the law is time-invariant).
    x : tuple of 9 float
        Canonical state (m, m, rad, rad, rad, m/s, rad/s, rad/s, rad/s).
    rp : tuple of 7 float
        Platform reference ``[x_r, y_r, phi_r, v_r, omega_r, v_r_dot, omega_r_dot]``.
    ra : tuple of 6 float
        Arm reference ``[q_rd (2), q_rd_dot (2), q_rd_ddot (2)]``.
    c : ndarray, shape ``(ns,)``
        Controller state (empty: the bounds are the constants ``Theta*_const`` of ``par``).
    par : ndarray, shape ``(N_PAPER_PARAMS,)``
        Parameter row (:data:`mobman.kernel.layout.PAPER_PARAMS`).
    cdot : ndarray, shape ``(ns,)``
        State rate, not written (empty).

    Returns
    -------
    tau : tuple of 4 float
        ``[tau_right, tau_left, tau_1, tau_2]`` (N m).
    signals : tuple of 13 float
        The paper's signals (:func:`mobman.kernel.common.paper_signals`).
    """
    return robust_output(x, par, robust_terms(x, rp, ra, par), par, P_THETA1C, P_THETA2C)
