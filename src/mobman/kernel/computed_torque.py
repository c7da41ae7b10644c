"""Compiled form of the computed-torque baseline (:mod:`mobman.controllers.computed_torque`).

``[tau_bar_v; tau_r] = Mbar_nom [nu_d_dot; q_rd_ddot + k e_dot] + h_nom + [-kappa1 z; kappa2 r]``
with the closed forms of :func:`mobman.model.reduced_mass_matrix` and
:func:`mobman.model.reduced_bias` (nominal parameters). No controller state.
"""

from __future__ import annotations

import math

from numba import njit

from mobman.kernel.common import arm, kinematic, paper_signals, wheel_torques
from mobman.kernel.layout import (
    P_GAMMA,
    P_I2,
    P_I12,
    P_J33,
    P_KAPPA1,
    P_KAPPA2,
    P_M012,
    P_M2GL2,
)

NAME = "computed_torque"
STATE_SIZE = 0


@njit(error_model="numpy")
def control(t, x, rp, ra, c, par, cdot):
    """Evaluate the computed-torque law for one sample (module docstring).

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
        Controller state (empty: a static law).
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
    kin = kinematic(x, rp, par)
    ar = arm(x, ra, par)
    nudd_v, nudd_w = kin[5], kin[6]
    v, w = x[5], x[6]
    m012, J33, I12, I2, gamma = par[P_M012], par[P_J33], par[P_I12], par[P_I2], par[P_GAMMA]
    tr0 = m012 * nudd_v + -gamma * w * w  # Mbar acc + h, h = [-gamma w^2, gamma w v, 0, F2]
    tr1 = J33 * nudd_w + I12 * ar[4] + gamma * w * v
    tr2 = I12 * nudd_w + I12 * ar[4]
    tr3 = I2 * ar[5] + par[P_M2GL2] * math.sin(x[4])
    z0 = v - kin[3]
    z1 = w - kin[4]
    a = P_KAPPA1
    tbv0 = tr0 - (par[a] * z0 + par[a + 1] * z1)
    tbv1 = tr1 - (par[a + 2] * z0 + par[a + 3] * z1)
    r0, r1 = ar[2], ar[3]
    b = P_KAPPA2
    tau2 = tr2 + (par[b] * r0 + par[b + 1] * r1)
    tau3 = tr3 + (par[b + 2] * r0 + par[b + 3] * r1)
    tau0, tau1 = wheel_torques(tbv0, tbv1, par)
    return (tau0, tau1, tau2, tau3), paper_signals(kin, ar, z0, z1, tbv0, tbv1)
