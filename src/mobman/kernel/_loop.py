# ruff: noqa: F821
"""Template of the closed-loop kernel (not imported directly).

:mod:`mobman.kernel._build` prepends the lines that bind the compiled controller
(``_control``) and plant (``_coeffs``, ``_derivative``, ``NCOEF``, ``NAUX``) and writes
the result as one module per (controller, plant) pair, so that numba's on-disk cache
(``cache=True``) holds one specialised kernel per pair, keyed by the hash of all kernel
sources. The loop is that of :func:`mobman.simulation.simulate` (``mode="zoh"``) and
:class:`mobman.plants.base.ReducedODEPlant`, per sample::

    for k in 0 .. N:          t_k = k * control_period
        references at t_k; controller output at t_k       (recorded as row k)
        if k == N: stop       (the last row is the output at T, not applied)
        RK4 sub-steps j of h = period / nsub under the held tau, stage times
        t_j, t_j + h/2, t_j + h with t_j = t_k + j h; failure checks
        c_k+1 = c_k + period * c_dot_k
"""

import math

import numpy as np
from numba import njit

from mobman.kernel._time import arm_reference, disturbance, platform_reference, row, schedule
from mobman.kernel.common import wrap_angle as _wrap

# metric columns (mobman.kernel._pack.METRIC_NAMES)
_NMET = 15


@njit(inline='always')
def _stage(k, s, i, t, coef_tab, dist_tab, sbase, smean, samp, somega, sphase, svary, sfloor,
           aux, maxc, dist, p13, coef, td):
    """Plant coefficients ``coef`` and disturbance ``td`` at stage ``s`` of control step ``k``
    (time ``t``): copied from the shared tables (no array view in the step loop), or
    computed for sample ``i``."""
    if coef_tab.shape[0] > 0:
        for m in range(coef.shape[0]):
            coef[m] = coef_tab[k, s, m]
    else:
        schedule(t, i, sbase, smean, samp, somega, sphase, svary, sfloor, p13)
        _coeffs(p13, aux, maxc, coef)
    if dist_tab.shape[0] > 0:
        for m in range(5):
            td[m] = dist_tab[k, s, m]
    else:
        disturbance(t, i, dist, td)


@njit(cache=True)
def tabulate_stages(nsteps, nsub, period, h, maxc, sbase, smean, samp, somega, sphase, svary, sfloor,
                    paux, dist, coef_tab, dist_tab):
    """Shared stage tables: ``coef_tab (nsteps, 3 nsub, NCOEF)`` (if non-empty) and
    ``dist_tab (nsteps, 3 nsub, 5)`` at ``t_j, t_j + h/2, t_j + h``."""
    p13 = np.empty(sbase.shape[1])
    for k in range(nsteps):
        tk = k * period
        for j in range(nsub):
            t = tk + j * h
            for a in range(3):
                ts = t if a == 0 else (t + 0.5 * h if a == 1 else t + h)
                if coef_tab.shape[0] > 0:
                    schedule(ts, 0, sbase, smean, samp, somega, sphase, svary, sfloor, p13)
                    _coeffs(p13, paux[0], maxc, coef_tab[k, 3 * j + a])
                if dist_tab.shape[0] > 0:
                    disturbance(ts, 0, dist, dist_tab[k, 3 * j + a])


@njit(nogil=True, cache=True)
def kernel(i0, i1, args):
    """Samples ``i0 .. i1 - 1`` (``args``: the tuple built by :func:`mobman.kernel.run`).

    The GIL is released, and :func:`mobman.kernel.run` runs disjoint sample ranges on
    ``threads`` threads. (A ``parallel=True`` / ``prange`` wrapper computes the same, but
    numba's parfor lowering of this 40-argument signature adds about 3 s to the first
    compilation, which would put the first call over its 10 s budget.)"""
    for i in range(i0, i1):
        _sample(i, args)


@njit(cache=True)
def _sample(i, args):
    """One sample of the closed loop (see the module docstring)."""
    (nsteps, nsub, period, h, maxc, max_speed, max_pos, nsig,
     x0, c0, cpar,
     sbase, smean, samp, somega, sphase, svary, sfloor, paux, dist,
     rpar, rpos, apar,
     coef_tab, dist_tab, rp_tab, ra_tab,
     rec_map, rec_index, kw, k0,
     X, TAU, SIG, CS, code, ftime, finfo, last, MET) = args
    ns = c0.shape[1]
    nrec = rec_index.shape[0]
    hh = 0.5 * h
    h6 = h / 6.0
    # per-sample scratch, allocated once (nothing is allocated in the step loop)
    x = x0[i].copy()
    xs = np.empty(9)
    k1 = np.empty(9)
    k2 = np.empty(9)
    k3 = np.empty(9)
    k4 = np.empty(9)
    tau = np.empty(4)
    sig = np.empty(max(nsig, 1))
    c = c0[i].copy()
    cdot = np.zeros(max(ns, 1))
    cw0 = np.zeros(max(ns, 1))
    p13 = np.empty(sbase.shape[1])
    coef = np.empty(NCOEF)
    td = np.empty(5)
    rp = np.empty(7)
    ra = np.empty(6)
    info = np.zeros(5)
    work = np.empty(64)
    par = cpar[row(cpar.shape[0], i)].copy()
    aux = paux[row(paux.shape[0], i)].copy()
    fail = 0
    tfail = np.nan
    kfail = nsteps
    # metric accumulators
    s_xy = 0.0
    m_xy = 0.0
    s_hd = 0.0
    s_l1 = 0.0
    s_l2 = 0.0
    w_xy = 0.0
    wm_xy = 0.0
    w_hd = 0.0
    w_l1 = 0.0
    w_l2 = 0.0
    n_w = 0
    s_tw = 0.0
    s_ta = 0.0
    tv_w = 0.0
    tv_a = 0.0
    p0 = 0.0
    p1 = 0.0
    p2 = 0.0
    p3 = 0.0
    for k in range(nsteps + 1):
        tk = k * period
        if rp_tab.shape[0] > 0:
            for m in range(7):
                rp[m] = rp_tab[k, m]
        else:
            platform_reference(tk, k, i, rpar, rpos, rp)
        if ra_tab.shape[0] > 0:
            for m in range(6):
                ra[m] = ra_tab[k, m]
        else:
            arm_reference(tk, i, apar, ra)
        _control(tk, x, rp, ra, c, par, tau, sig, cdot)
        rrow = rec_map[k]
        if rrow >= 0:
            for m in range(9):
                X[i, rrow, m] = x[m]
            for m in range(4):
                TAU[i, rrow, m] = tau[m]
            for m in range(nsig):
                SIG[i, rrow, m] = sig[m]
            for m in range(ns):
                CS[i, rrow, m] = c[m]
        # metrics of row k (mobman.metrics.summary_metrics)
        exy = math.hypot(rp[0] - x[0], rp[1] - x[1])
        ehd = _wrap(rp[2] - x[2])
        el1 = ra[0] - x[3]
        el2 = ra[1] - x[4]
        s_xy += exy * exy
        m_xy = max(m_xy, abs(exy))
        s_hd += ehd * ehd
        s_l1 += el1 * el1
        s_l2 += el2 * el2
        if k >= kw:
            w_xy += exy * exy
            wm_xy = max(wm_xy, abs(exy))
            w_hd += ehd * ehd
            w_l1 += el1 * el1
            w_l2 += el2 * el2
            n_w += 1
        if k == k0:
            for m in range(ns):
                cw0[m] = c[m]
        if k == nsteps:
            break
        nw = math.sqrt(tau[0] * tau[0] + tau[1] * tau[1])
        na = math.sqrt(tau[2] * tau[2] + tau[3] * tau[3])
        s_tw += nw * nw
        s_ta += na * na
        if k > 0:
            tv_w += abs(tau[0] - p0) + abs(tau[1] - p1)
            tv_a += abs(tau[2] - p2) + abs(tau[3] - p3)
        p0, p1, p2, p3 = tau[0], tau[1], tau[2], tau[3]
        # plant: RK4 sub-steps under the held tau (zero-order hold)
        for j in range(nsub):
            t = tk + j * h
            tm = t + 0.5 * h
            te = t + h
            _stage(k, 3 * j, i, t, coef_tab, dist_tab, sbase, smean, samp, somega, sphase,
                            svary, sfloor, aux, maxc, dist, p13, coef, td)
            st = _derivative(coef, x, tau, td, k1, info, work)
            if st != 0:
                fail, tfail = st, t
                break
            for m in range(9):
                xs[m] = x[m] + hh * k1[m]
            _stage(k, 3 * j + 1, i, tm, coef_tab, dist_tab, sbase, smean, samp, somega,
                            sphase, svary, sfloor, aux, maxc, dist, p13, coef, td)
            st = _derivative(coef, xs, tau, td, k2, info, work)
            if st != 0:
                fail, tfail = st, tm
                break
            for m in range(9):
                xs[m] = x[m] + hh * k2[m]
            st = _derivative(coef, xs, tau, td, k3, info, work)
            if st != 0:
                fail, tfail = st, tm
                break
            for m in range(9):
                xs[m] = x[m] + h * k3[m]
            _stage(k, 3 * j + 2, i, te, coef_tab, dist_tab, sbase, smean, samp, somega,
                            sphase, svary, sfloor, aux, maxc, dist, p13, coef, td)
            st = _derivative(coef, xs, tau, td, k4, info, work)
            if st != 0:
                fail, tfail = st, te
                break
            finite = True
            for m in range(9):
                xs[m] = x[m] + h6 * (k1[m] + 2.0 * k2[m] + 2.0 * k3[m] + k4[m])
                finite = finite and math.isfinite(xs[m])
            if not finite:  # plants.base.check_state
                fail, tfail = 2, te
                for m in range(5):
                    info[m] = 0.0
                break
            big = False
            for m in range(9):
                if abs(xs[m]) > (max_speed if m >= 5 else max_pos):
                    big = True
            if big:
                jmax = 0
                rmax = -1.0
                for m in range(9):
                    rr = abs(xs[m]) / (max_speed if m >= 5 else max_pos)
                    if rr > rmax:
                        rmax, jmax = rr, m
                fail, tfail = 3, te
                info[0] = jmax
                info[1] = xs[jmax]
                for m in range(2, 5):
                    info[m] = 0.0
                break
            for m in range(9):
                x[m] = xs[m]
        if fail != 0:
            kfail = k
            break
        for m in range(ns):
            c[m] = c[m] + period * cdot[m]
    # outcome, NaN tail of the recording
    code[i] = fail
    ftime[i] = tfail
    for m in range(5):
        finfo[i, m] = info[m] if fail != 0 else 0.0
    for m in range(9):
        last[i, m] = x[m]
    if fail != 0:
        for rr in range(nrec):
            if rec_index[rr] > kfail:
                for m in range(9):
                    X[i, rr, m] = np.nan
                for m in range(4):
                    TAU[i, rr, m] = np.nan
                for m in range(nsig):
                    SIG[i, rr, m] = np.nan
                for m in range(ns):
                    CS[i, rr, m] = np.nan
    n_all = kfail + 1
    n_tau = min(kfail, nsteps - 1) + 1
    nan = np.nan
    MET[i, 0] = math.sqrt(w_xy / n_w) if fail == 0 else nan
    MET[i, 1] = wm_xy if fail == 0 else nan
    MET[i, 2] = math.sqrt(w_hd / n_w) if fail == 0 else nan
    MET[i, 3] = math.sqrt(w_l1 / n_w) if fail == 0 else nan
    MET[i, 4] = math.sqrt(w_l2 / n_w) if fail == 0 else nan
    MET[i, 5] = math.sqrt(s_xy / n_all)
    MET[i, 6] = m_xy
    MET[i, 7] = math.sqrt(s_hd / n_all)
    MET[i, 8] = math.sqrt(s_l1 / n_all)
    MET[i, 9] = math.sqrt(s_l2 / n_all)
    MET[i, 10] = math.sqrt(s_tw / n_tau)
    MET[i, 11] = math.sqrt(s_ta / n_tau)
    MET[i, 12] = tv_w
    MET[i, 13] = tv_a
    if fail == 0 and ns > 0:
        acc = 0.0
        for m in range(ns):
            dc = c[m] - cw0[m]
            acc += dc * dc
        MET[i, 14] = math.sqrt(acc)
    else:
        MET[i, 14] = nan
    for m in range(ns):
        MET[i, _NMET + m] = c[m]
