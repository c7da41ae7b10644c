"""Time-only inputs of the closed loop as scalar code: parameter schedules,
disturbances, platform and arm references (closed forms of :mod:`mobman.params`,
:mod:`mobman.disturbances`, :mod:`mobman.references`).

Per-sample arrays have a leading axis of 1 (shared) or ``nbatch``; :func:`row` picks
the row of sample ``i``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numba.np.unsafe.ndarray import to_fixed_tuple

# offsets into the platform reference row, computed from its declared layout (the
# packing in mobman.kernel._pack fills the row from the same list)
from mobman.kernel.layout import RP_CONST, RP_D, RP_PHI0, RP_V, RP_W, RP_X0, RP_Y0


@njit(error_model="numpy")
def row(n, i):
    """Return the row of sample ``i`` in an array whose leading axis has ``n`` entries.

    Parameters
    ----------
    n : int
        Leading length of the array: 1 (shared by the batch) or nbatch.
    i : int
        Sample index.

    Returns
    -------
    int
        ``i`` for a per-sample array, 0 for a shared one (written ``i - i`` to keep the
        integer type of the index: numba then compiles one version).
    """
    return i if n > 1 else i - i  # (i - i keeps the integer type of the prange index)


@njit(error_model="numpy")
def schedule(t, i, base, smean, samp, somega, sphase, svary, sfloor, out):
    """Write the actual parameters of sample ``i`` at time ``t`` into ``out``.

    ``max(mean + amplitude sin(omega t + phase), floor)`` for the varying fields,
    ``max(base, floor)`` for the others (``floor = -inf``: none), as
    :class:`mobman.params.ParameterSchedule` evaluates them.

    Parameters
    ----------
    t : float
        Time (s).
    i : int
        Sample index.
    base, smean, samp, somega, sphase, sfloor : ndarray, shape ``(1 | nbatch, 13)``
        The schedule of :func:`mobman.kernel._pack.pack_schedule` (fields in
        :data:`mobman.params.PARAMETER_FIELDS` order, SI units; ``somega`` rad/s,
        ``sphase`` rad).
    svary : ndarray of bool, shape ``(13,)``
        Which fields vary.
    out : ndarray, shape ``(13,)``
        Written.
    """
    ib = row(base.shape[0], i)
    iv = row(smean.shape[0], i)
    i_f = row(sfloor.shape[0], i)
    for j in range(base.shape[1]):
        if svary[j]:
            v = smean[iv, j] + samp[iv, j] * math.sin(somega[iv, j] * t + sphase[iv, j])
        else:
            v = base[ib, j]
        fl = sfloor[i_f, j]
        out[j] = v if not (fl > v) else fl


@njit(error_model="numpy")
def schedule_rows(i, sbase, smean, samp, somega, sphase, svary, sfloor):
    """Return the schedule of sample ``i`` as tuples (read once per sample).

    Why tuples: :func:`schedule_at` then reads no array in the step loop (an array
    argument costs numba a reference-count update per call).

    Parameters
    ----------
    i : int
        Sample index.
    sbase, smean, samp, somega, sphase, sfloor : ndarray, shape ``(1 | nbatch, 13)``
        As in :func:`schedule`.
    svary : ndarray of bool, shape ``(13,)``
        Which fields vary.

    Returns
    -------
    tuple
        ``(base, mean, amplitude, omega, phase, floor, varying)``, 13-tuples each.
    """
    return (to_fixed_tuple(sbase[row(sbase.shape[0], i)], 13),
            to_fixed_tuple(smean[row(smean.shape[0], i)], 13),
            to_fixed_tuple(samp[row(samp.shape[0], i)], 13),
            to_fixed_tuple(somega[row(somega.shape[0], i)], 13),
            to_fixed_tuple(sphase[row(sphase.shape[0], i)], 13),
            to_fixed_tuple(sfloor[row(sfloor.shape[0], i)], 13),
            to_fixed_tuple(svary, 13))


@njit(error_model="numpy")
def schedule_at(t, S):
    """:func:`schedule` from the rows of :func:`schedule_rows`, as a 13-tuple (written out
    field by field: a helper called with a constant field index would be compiled once
    per index)."""
    base, mean, amp, omega, phase, floor, vary = S
    v0 = mean[0] + amp[0] * math.sin(omega[0] * t + phase[0]) if vary[0] else base[0]
    v1 = mean[1] + amp[1] * math.sin(omega[1] * t + phase[1]) if vary[1] else base[1]
    v2 = mean[2] + amp[2] * math.sin(omega[2] * t + phase[2]) if vary[2] else base[2]
    v3 = mean[3] + amp[3] * math.sin(omega[3] * t + phase[3]) if vary[3] else base[3]
    v4 = mean[4] + amp[4] * math.sin(omega[4] * t + phase[4]) if vary[4] else base[4]
    v5 = mean[5] + amp[5] * math.sin(omega[5] * t + phase[5]) if vary[5] else base[5]
    v6 = mean[6] + amp[6] * math.sin(omega[6] * t + phase[6]) if vary[6] else base[6]
    v7 = mean[7] + amp[7] * math.sin(omega[7] * t + phase[7]) if vary[7] else base[7]
    v8 = mean[8] + amp[8] * math.sin(omega[8] * t + phase[8]) if vary[8] else base[8]
    v9 = mean[9] + amp[9] * math.sin(omega[9] * t + phase[9]) if vary[9] else base[9]
    v10 = mean[10] + amp[10] * math.sin(omega[10] * t + phase[10]) if vary[10] else base[10]
    v11 = mean[11] + amp[11] * math.sin(omega[11] * t + phase[11]) if vary[11] else base[11]
    v12 = mean[12] + amp[12] * math.sin(omega[12] * t + phase[12]) if vary[12] else base[12]
    return (v0 if not (floor[0] > v0) else floor[0], v1 if not (floor[1] > v1) else floor[1],
            v2 if not (floor[2] > v2) else floor[2], v3 if not (floor[3] > v3) else floor[3],
            v4 if not (floor[4] > v4) else floor[4], v5 if not (floor[5] > v5) else floor[5],
            v6 if not (floor[6] > v6) else floor[6], v7 if not (floor[7] > v7) else floor[7],
            v8 if not (floor[8] > v8) else floor[8], v9 if not (floor[9] > v9) else floor[9],
            v10 if not (floor[10] > v10) else floor[10],
            v11 if not (floor[11] > v11) else floor[11],
            v12 if not (floor[12] > v12) else floor[12])


@njit(error_model="numpy")
def disturbance_rows(i, dist):
    """Return the disturbance of sample ``i`` as tuples (read once per sample).

    Parameters
    ----------
    i : int
        Sample index.
    dist : ndarray, shape ``(1 | nbatch, 4, 5)``
        Amplitude, omega (rad/s), phase (rad) and offset of the five channels
        ``[x, y, phi, theta1, theta2]`` (N, N, N m, N m, N m).

    Returns
    -------
    tuple
        ``(amplitude, omega, phase, offset)``, 5-tuples each.
    """
    r = row(dist.shape[0], i)
    return (to_fixed_tuple(dist[r, 0], 5), to_fixed_tuple(dist[r, 1], 5),
            to_fixed_tuple(dist[r, 2], 5), to_fixed_tuple(dist[r, 3], 5))


@njit(error_model="numpy")
def disturbance_at(t, D):
    """Return the disturbance at ``t`` from the rows of :func:`disturbance_rows`.

    Parameters
    ----------
    t : float
        Time (s).
    D : tuple
        ``(amplitude, omega, phase, offset)`` 5-tuples.

    Returns
    -------
    tuple of 5 float
        ``offset + amplitude sin(omega t + phase)`` on ``[x, y, phi, theta1, theta2]``
        (N, N, N m, N m, N m).
    """
    a, w, p, o = D
    return (o[0] + a[0] * math.sin(w[0] * t + p[0]), o[1] + a[1] * math.sin(w[1] * t + p[1]),
            o[2] + a[2] * math.sin(w[2] * t + p[2]), o[3] + a[3] * math.sin(w[3] * t + p[3]),
            o[4] + a[4] * math.sin(w[4] * t + p[4]))


@njit(error_model="numpy")
def disturbance(t, i, dist):
    """Return the disturbance of sample ``i`` at ``t`` (array form of :func:`disturbance_at`).

    Parameters
    ----------
    t : float
        Time (s).
    i : int
        Sample index.
    dist : ndarray, shape ``(1 | nbatch, 4, 5)``
        Amplitude, omega, phase, offset (see :func:`disturbance_rows`).

    Returns
    -------
    tuple of 5 float
        ``offset + amplitude sin(omega t + phase)`` on ``[x, y, phi, theta1, theta2]``.
    """
    r = row(dist.shape[0], i)
    return (
        dist[r, 3, 0] + dist[r, 0, 0] * math.sin(dist[r, 1, 0] * t + dist[r, 2, 0]),
        dist[r, 3, 1] + dist[r, 0, 1] * math.sin(dist[r, 1, 1] * t + dist[r, 2, 1]),
        dist[r, 3, 2] + dist[r, 0, 2] * math.sin(dist[r, 1, 2] * t + dist[r, 2, 2]),
        dist[r, 3, 3] + dist[r, 0, 3] * math.sin(dist[r, 1, 3] * t + dist[r, 2, 3]),
        dist[r, 3, 4] + dist[r, 0, 4] * math.sin(dist[r, 1, 4] * t + dist[r, 2, 4]),
    )


@njit(error_model="numpy")
def _signal(t, mean, a, w, ph):
    """Return value, derivative and integral from 0 of ``mean + a sin(w t + ph)``.

    Scalars only, so that the calls for ``v`` and ``omega`` share one compilation.

    Parameters
    ----------
    t : float
        Time (s).
    mean, a : float
        Mean and amplitude (unit of the signal).
    w : float
        Angular rate (rad/s).
    ph : float
        Phase (rad).

    Returns
    -------
    value, derivative, integral : float
        At ``t``; the integral uses the closed form (``mean t`` when ``a == 0``, which
        also avoids ``a / w`` for a constant signal with ``w == 0``).
    """
    arg = w * t + ph
    value = mean + a * math.sin(arg)
    deriv = a * w * math.cos(arg)
    if a == 0.0:
        integral = mean * t
    else:
        integral = mean * t - a / w * (math.cos(arg) - math.cos(ph))
    return value, deriv, integral


@njit(error_model="numpy")
def platform_reference(t, k, i, rpar, rpos):
    """Return the platform reference of point C at ``t = t_k``.

    The unicycle drives the axle point A; ``C_r = A + d [cos phi_r, sin phi_r]``. A's
    position is a closed form when ``v`` and ``omega`` are constant (line, circle), else
    row ``k`` of the table ``rpos`` passed in from Python.

    Parameters
    ----------
    t : float
        Time (s), ``k * period``.
    k : int
        Control step (row of ``rpos``).
    i : int
        Sample index.
    rpar : ndarray, shape ``(1 | nbatch, N_RP)``
        The row of :data:`mobman.kernel.layout.REFERENCE_PARAMS`.
    rpos : ndarray, shape ``(1 | nbatch, nt, 2)``
        Positions of A (m); empty when they are closed forms.

    Returns
    -------
    tuple of 7 float
        ``(x_r, y_r, phi_r, v_r, omega_r, v_r_dot, omega_r_dot)`` (m, m, rad, m/s, rad/s,
        m/s^2, rad/s^2).
    """
    r = row(rpar.shape[0], i)
    v, v_dot, _ = _signal(t, rpar[r, RP_V], rpar[r, RP_V + 1], rpar[r, RP_V + 2], rpar[r, RP_V + 3])
    w, w_dot, w_int = _signal(t, rpar[r, RP_W], rpar[r, RP_W + 1], rpar[r, RP_W + 2],
                              rpar[r, RP_W + 3])
    phi0, d = rpar[r, RP_PHI0], rpar[r, RP_D]
    phi = phi0 + w_int
    if rpar[r, RP_CONST] != 0.0:
        vm, wm = rpar[r, RP_V], rpar[r, RP_W]
        xa0 = rpar[r, RP_X0] - d * math.cos(phi0)
        ya0 = rpar[r, RP_Y0] - d * math.sin(phi0)
        if abs(wm * t) < 1e-9:  # straight line (and the limit of the arc)
            xa = xa0 + vm * t * math.cos(phi0)
            ya = ya0 + vm * t * math.sin(phi0)
        else:
            pp = phi0 + wm * t
            xa = xa0 + vm / wm * (math.sin(pp) - math.sin(phi0))
            ya = ya0 - vm / wm * (math.cos(pp) - math.cos(phi0))
    else:
        rq = row(rpos.shape[0], i)
        xa, ya = rpos[rq, k, 0], rpos[rq, k, 1]
    if d != 0.0:
        xa = xa + d * math.cos(phi)
        ya = ya + d * math.sin(phi)
    return (xa, ya, phi, v, w, v_dot, w_dot)


@njit(error_model="numpy")
def _arm1(t, a, w, ph, offset):
    """Return ``offset + a sin(w t + ph)`` and its first two time derivatives (one joint).

    Returns
    -------
    q, q_dot, q_ddot : float
        rad, rad/s, rad/s^2.
    """
    arg = w * t + ph
    s, c = math.sin(arg), math.cos(arg)
    return offset + a * s, a * w * c, -a * w * w * s


@njit(error_model="numpy")
def arm_reference(t, i, apar):
    """Return the arm reference of sample ``i`` at ``t``.

    Parameters
    ----------
    t : float
        Time (s).
    i : int
        Sample index.
    apar : ndarray, shape ``(1 | nbatch, 4, 2)``
        Amplitude (rad), rate (rad/s), phase (rad), offset (rad) of both joints.

    Returns
    -------
    tuple of 6 float
        ``(q_rd (2), q_rd_dot (2), q_rd_ddot (2))`` (rad, rad/s, rad/s^2).
    """
    r = row(apar.shape[0], i)
    q0, qd0, qdd0 = _arm1(t, apar[r, 0, 0], apar[r, 1, 0], apar[r, 2, 0], apar[r, 3, 0])
    q1, qd1, qdd1 = _arm1(t, apar[r, 0, 1], apar[r, 1, 1], apar[r, 2, 1], apar[r, 3, 1])
    return (q0, q1, qd0, qd1, qdd0, qdd1)


@njit(cache=True, error_model="numpy")
def tabulate_references(nsteps, period, rpar, rpos, apar, rp_tab, ra_tab):
    """Tabulate the references shared by the batch at ``t_k = k * period``.

    Cached in this file together with everything it calls, so numba's per-file cache
    check covers it.

    Parameters
    ----------
    nsteps : int
        Control steps (the tables have ``nsteps + 1`` rows).
    period : float
        Control period (s).
    rpar, rpos, apar : ndarray
        The packed reference (one shared row; see :func:`platform_reference`,
        :func:`arm_reference`).
    rp_tab : ndarray, shape ``(nsteps + 1, 7)`` or empty
        Written (when non-empty): :func:`platform_reference` per row.
    ra_tab : ndarray, shape ``(nsteps + 1, 6)`` or empty
        Written (when non-empty): :func:`arm_reference` per row.
    """
    i0 = np.int64(0)  # not a literal 0: the callees share the kernel's compilation
    for k in range(nsteps + 1):
        tk = k * period
        if rp_tab.shape[0] > 0:
            rp = platform_reference(tk, k, i0, rpar, rpos)
            for m in range(7):
                rp_tab[k, m] = rp[m]
        if ra_tab.shape[0] > 0:
            ra = arm_reference(tk, i0, apar)
            for m in range(6):
                ra_tab[k, m] = ra[m]
