"""Compiled step of the paper plant for a batch of episodes, each at its own time
(numba; the vector environment :mod:`mobman.envs.vector`).

The closed-loop kernel (:mod:`mobman.kernel`) runs the controller inside its loop; an
environment's agent is outside, so here one call advances every active episode over one
control period under its held torques and stops. The episodes of a vector environment
are not at the same instant (each resets when it ends), so the start time is per row:
``t0_i = k_i * control_period``. The arithmetic is that of
:class:`mobman.plants.base.ReducedODEPlant` (RK4 sub-steps of ``h = period / nsub``,
stage times ``t, t + h/2, t + h``, the state checked after each sub-step, a failed row
keeping its last good state) with the paper plant's compiled form
(:mod:`mobman.kernel.paper_plant`), so the two agree to rounding (tested).

Imported by the vector environment only when it runs the compiled path: importing it
starts numba (the compiled function is cached on disk).
"""

from __future__ import annotations

import math

from numba import njit

# The RK4 stage arithmetic and the state check are the closed-loop kernel's own (one
# definition: the vector env and the kernel agree to rounding by construction).
from mobman.kernel._loop import _axpy, _rk4
from mobman.kernel._loop import _check_state as _check
from mobman.kernel._time import disturbance_at, disturbance_rows, schedule_at, schedule_rows
from mobman.kernel.paper_plant import coeffs, derivative


@njit(error_model="numpy")
def _one(i, X, tau, k, period, nsub, checks, sched, dist, code, ftime, finfo):
    """Advance row ``i`` over one control period (the arguments of :func:`advance`).

    The parameters and the disturbance are evaluated at every RK4 stage time of the row's
    own clock ``t0 = k[i] * period``; a failing sub-step stops the row, which keeps its
    last good state, and its failure is written to ``code``, ``ftime``, ``finfo``.
    """
    sbase, smean, samp, somega, sphase, svary, sfloor = sched
    h = period / nsub
    hh = 0.5 * h
    h6 = h / 6.0
    maxc, max_speed, max_pos = checks[i, 0], checks[i, 1], checks[i, 2]
    S = schedule_rows(i, sbase, smean, samp, somega, sphase, svary, sfloor)
    D = disturbance_rows(i, dist)
    x = (X[i, 0], X[i, 1], X[i, 2], X[i, 3], X[i, 4], X[i, 5], X[i, 6], X[i, 7], X[i, 8])
    u = (tau[i, 0], tau[i, 1], tau[i, 2], tau[i, 3])
    aux = ()
    t0 = k[i] * period
    fail = 0
    tf = math.nan
    info = (0.0, 0.0, 0.0, 0.0, 0.0)
    for j in range(nsub):
        t = t0 + j * h
        st, k1, info = derivative(coeffs(schedule_at(t, S), aux, maxc), x, u, disturbance_at(t, D))
        if st != 0:
            fail, tf = st, t
            break
        tm = t + hh
        cf = coeffs(schedule_at(tm, S), aux, maxc)
        td = disturbance_at(tm, D)
        st, k2, info = derivative(cf, _axpy(x, hh, k1), u, td)
        if st != 0:
            fail, tf = st, tm
            break
        st, k3, info = derivative(cf, _axpy(x, hh, k2), u, td)
        if st != 0:
            fail, tf = st, tm
            break
        te = t + h
        cf = coeffs(schedule_at(te, S), aux, maxc)
        st, k4, info = derivative(cf, _axpy(x, h, k3), u, disturbance_at(te, D))
        if st != 0:
            fail, tf = st, te
            break
        xn = _rk4(x, h6, k1, k2, k3, k4)
        st, info = _check(xn, max_speed, max_pos)
        if st != 0:
            fail, tf = st, te
            break
        x = xn
    for m in range(9):
        X[i, m] = x[m]
    code[i] = fail
    ftime[i] = tf
    for m in range(5):
        finfo[i, m] = info[m] if fail != 0 else 0.0


@njit(nogil=True, cache=True, error_model="numpy")
def advance(X, tau, k, active, period, nsub, checks, sched, dist, code, ftime, finfo):
    """Advance the active rows of a batch over one control period, in place.

    Parameters
    ----------
    X : ndarray, shape (n, 9)
        Canonical states; the active rows are overwritten.
    tau : ndarray, shape (n, 4)
        Held torques (N m).
    k : ndarray of int64, shape (n,)
        Control step of each row: its period starts at ``k * period``.
    active : ndarray of bool, shape (n,)
        Rows to advance.
    period : float
        Control period (s).
    nsub : int
        RK4 sub-steps per period.
    checks : ndarray, shape (n, 3)
        ``max_condition, max_speed, max_position`` of each row's
        :class:`~mobman.plants.base.ODEChecks`.
    sched : tuple of 7 ndarray
        ``sbase, smean, samp, somega, sphase (n, 13)``, ``svary (13,)`` bool,
        ``sfloor (n, 13)`` (:func:`mobman.kernel._pack.pack_schedule`, one row per episode).
    dist : ndarray, shape (n, 4, 5)
        Sinusoidal disturbances (:func:`mobman.kernel._pack.pack_disturbance`).
    code : ndarray of int8, shape (n,)
        Written for active rows: :class:`~mobman.plants.base.Failure` code (0 ok).
    ftime : ndarray, shape (n,)
        Written: failure time (s, NaN if none).
    finfo : ndarray, shape (n, 5)
        Written: the failure's info row (:data:`mobman.plants.base.INFO_WIDTH`).
    """
    for i in range(X.shape[0]):
        if active[i]:
            _one(i, X, tau, k, period, nsub, checks, sched, dist, code, ftime, finfo)
