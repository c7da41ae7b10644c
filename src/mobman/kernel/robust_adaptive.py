"""Compiled form of the robust adaptive controller (Theorem 2, Eqs. 41-48;
:func:`mobman.controllers.robust_adaptive.robust_adaptive_law`).

State ``c = [Theta1_hat (4), Theta2_hat (4)]``; ``cdot`` is its rate (Eqs. 47-48), which
the kernel integrates with forward Euler at the control period.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from mobman.kernel.common import robust_output, robust_terms
from mobman.kernel.layout import P_G1INV, P_G2INV, P_MU1, P_MU2

NAME = "robust_adaptive"
STATE_SIZE = 8


@njit(error_model="numpy")
def _adapt(par, mu, ginv, psi, norm, c, off, cdot):
    """``Gamma^-1 (Psi |.| - mu Theta)`` into ``cdot[off:off+4]`` with ``Theta = c[off:off+4]``
    (Eqs. 47-48)."""
    t0, t1, t2, t3 = c[off], c[off + 1], c[off + 2], c[off + 3]
    g0 = psi[0] * norm - (par[mu] * t0 + par[mu + 1] * t1 + par[mu + 2] * t2 + par[mu + 3] * t3)
    g1 = psi[1] * norm - (par[mu + 4] * t0 + par[mu + 5] * t1 + par[mu + 6] * t2 + par[mu + 7] * t3)
    g2 = psi[2] * norm - (par[mu + 8] * t0 + par[mu + 9] * t1 + par[mu + 10] * t2 + par[mu + 11] * t3)
    g3 = psi[3] * norm - (par[mu + 12] * t0 + par[mu + 13] * t1 + par[mu + 14] * t2 + par[mu + 15] * t3)
    for i in range(4):
        j = ginv + 4 * i
        cdot[off + i] = par[j] * g0 + par[j + 1] * g1 + par[j + 2] * g2 + par[j + 3] * g3


@njit(error_model="numpy")
def control(t, x, rp, ra, c, par, cdot):
    """``(tau (4), signals (13))`` (tuples) from ``x (9)``, ``rp (7)``, ``ra (6)`` (tuples)
    and the state ``c (8)``; writes the state rate ``cdot (8)``."""
    terms = robust_terms(x, rp, ra, par)
    out = robust_output(x, par, terms, c, 0, 4)
    qn, nudn, keq = terms[8], terms[9], terms[10]
    z0, z1 = terms[2], terms[3]
    r0, r1 = terms[1][2], terms[1][3]
    psi1 = (qn * nudn, qn * keq, qn, 1.0)  # Eq. (36)
    psi2 = (qn * keq, qn * nudn, qn, 1.0)  # Eq. (39)
    o = np.int64(0)  # offsets as int64, not literals: one compilation of _adapt for both calls
    _adapt(par, o + P_MU1, o + P_G1INV, psi1, math.sqrt(z0 * z0 + z1 * z1), c, o, cdot)  # Eq. (47)
    _adapt(par, o + P_MU2, o + P_G2INV, psi2, math.sqrt(r0 * r0 + r1 * r1), c, o + 4, cdot)  # Eq. (48)
    return out
