"""Why the paper's scenario breaks: the sampled joint-2 loop as ``I2(t)`` shrinks.

Near the reference, joint 2 of the paper model is ``I2(t) e_ddot = -u`` (coupling and
gravity aside), and every controller of the paper applies, through Eqs. (42)-(44),
the PD law ``u = (I2_nom k + kappa2) e_dot + kappa2 k e`` (the nominal ``M22 k e_dot``
of Eq. 44 plus ``kappa2 r``), held over each control period ``T``. With the
zero-order hold the error evolves as::

    [e; e_dot]_{k+1} = A(J) [e; e_dot]_k,
    A(J) = [[1 - Kp T^2/(2J),  T - Kd T^2/(2J)],
            [  - Kp T / J,      1 - Kd T / J  ]],   Kp = kappa2 k,  Kd = I2_nom k + kappa2

which is stable only while the spectral radius of ``A`` is below one, i.e. while the
actual inertia ``J = I2(t)`` stays above a critical value (about ``Kd T / 2``).
``I2(t) = 1 + sin 0.5 t`` falls below it long before it reaches 0 at ``t = 3 pi``.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import brentq


def joint_loop_matrix(J: float, Kp: float, Kd: float, T: float) -> np.ndarray:
    """Discrete error map ``A(J)`` of the sampled PD loop on inertia ``J`` (kg m^2)."""
    return np.array([[1 - Kp * T * T / (2 * J), T - Kd * T * T / (2 * J)], [-Kp * T / J, 1 - Kd * T / J]])


def spectral_radius(J: float, Kp: float, Kd: float, T: float) -> float:
    return float(np.max(np.abs(np.linalg.eigvals(joint_loop_matrix(J, Kp, Kd, T)))))


def critical_inertia(kappa2: float = 150.0, k: float = 5.0, I_nom: float = 1.0, T: float = 0.01) -> float:
    """Smallest inertia (kg m^2) for which the sampled joint loop is stable."""
    Kp, Kd = kappa2 * k, I_nom * k + kappa2
    f = lambda J: spectral_radius(J, Kp, Kd, T) - 1.0  # noqa: E731
    return float(brentq(f, 1e-6, 100.0, xtol=1e-12))


def time_inertia_below(J: float, mean: float = 1.0, amplitude: float = 1.0, omega: float = 0.5) -> float:
    """First time (s) at which ``mean + amplitude sin(omega t)`` drops below ``J``."""
    # sin(omega t) = (J - mean) / amplitude, on the descending branch after pi/omega
    return (math.pi + math.asin((mean - J) / amplitude)) / omega
