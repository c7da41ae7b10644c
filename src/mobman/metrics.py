"""Metrics: pure functions of a :class:`~mobman.simulation.SimulationResult`.

Every function returns one value per sample, shape ``(nbatch,)``. Time series are
NaN after a sample failed; the whole-run metrics use what the sample completed and a
steady-state window that the sample did not reach gives NaN (its ``success`` says why).
"""

from __future__ import annotations

import warnings

import numpy as np
import numpy.typing as npt

from mobman.simulation import THETA_CHANGE_WINDOW_S, SimulationResult, wrap_angle

FloatArray = npt.NDArray[np.float64]

STEADY_STATE_WINDOW_S = 5.0  # s, final window for the ss_* metrics


def _rms(a: FloatArray, axis: int = -1) -> FloatArray:
    with np.errstate(invalid="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return np.sqrt(np.nanmean(a * a, axis=axis)) if a.size else np.full(a.shape[0], np.nan)


def _window(res: SimulationResult, window_s: float | None) -> npt.NDArray[np.bool_]:
    if window_s is None:
        return np.ones(res.t.size, dtype=bool)
    return res.t >= res.t[-1] - window_s - 1e-12


def _window_complete(a: FloatArray, mask) -> FloatArray:
    """NaN for samples that did not complete the window (a failure inside it)."""
    complete = np.all(np.isfinite(a[:, mask].reshape(a.shape[0], -1)), axis=1)
    return complete


def xy_distance(res: SimulationResult) -> FloatArray:
    """Return the distance of C to its reference point at every recorded time.

    Parameters
    ----------
    res : SimulationResult
        A result recorded with ``record="full"`` (or every N steps).

    Returns
    -------
    ndarray, shape ``(nbatch, nt)``
        ``|C_r - C|`` (m), from the state and the reference ``q_vd``; NaN after a
        sample failed.
    """
    return np.hypot(res.q_vd[..., 0] - res.x[..., 0], res.q_vd[..., 1] - res.x[..., 1])


def heading_error(res: SimulationResult) -> FloatArray:
    """Return the heading error ``e3 = phi_r - phi`` (Eq. 13) at every recorded time.

    Computed from the state and the reference, whatever the controller emits.

    Parameters
    ----------
    res : SimulationResult
        A result recorded with ``record="full"`` (or every N steps).

    Returns
    -------
    ndarray, shape ``(nbatch, nt)``
        ``phi_r - phi`` wrapped to ``[-pi, pi)`` (rad).
    """
    return wrap_angle(res.q_vd[..., 2] - res.x[..., 2])


def link_error(res: SimulationResult, joint: int) -> FloatArray:
    """Return the tracking error ``e = q_rd - q_r`` of one link at every recorded time.

    The sign is the paper's as read in spec section 5 (Eqs. 20-23).

    Parameters
    ----------
    res : SimulationResult
        A result recorded with ``record="full"`` (or every N steps).
    joint : int
        0 (link 1) or 1 (link 2).

    Returns
    -------
    ndarray, shape ``(nbatch, nt)``
        ``q_rd - q_r`` of that joint (rad).
    """
    return res.q_rd[..., joint] - res.x[..., 3 + joint]


def _stat(res: SimulationResult, series: FloatArray, window_s: float | None, kind: str) -> FloatArray:
    mask = _window(res, window_s)
    part = series[:, mask]
    with np.errstate(invalid="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN slices of failed samples
        value = _rms(part) if kind == "rms" else np.nanmax(np.abs(part), axis=-1)
    if window_s is not None:
        value = np.where(_window_complete(series, mask), value, np.nan)
    return value


def rms_xy(res: SimulationResult, window_s: float | None = None) -> FloatArray:
    """Return the RMS x-y distance of C to its reference.

    Parameters
    ----------
    res : SimulationResult
        A result recorded with ``record="full"`` (or every N steps).
    window_s : float, optional
        Only the final ``window_s`` seconds (steady state); a sample with a non-finite
        value inside the window gives NaN. Default: the whole run (what the sample
        completed).

    Returns
    -------
    ndarray, shape ``(nbatch,)``
        RMS of :func:`xy_distance` (m).
    """
    return _stat(res, xy_distance(res), window_s, "rms")


def max_xy(res: SimulationResult, window_s: float | None = None) -> FloatArray:
    """Return the maximum x-y distance of C to its reference.

    Parameters
    ----------
    res : SimulationResult
        A result recorded with ``record="full"`` (or every N steps).
    window_s : float, optional
        Only the final ``window_s`` seconds, as in :func:`rms_xy`. Default: the whole run.

    Returns
    -------
    ndarray, shape ``(nbatch,)``
        Maximum of :func:`xy_distance` (m).
    """
    return _stat(res, xy_distance(res), window_s, "max")


def rms_heading(res: SimulationResult, window_s: float | None = None) -> FloatArray:
    """Return the RMS heading error ``e3 = phi_r - phi`` (Eq. 13), wrapped to ``[-pi, pi)``.

    Parameters
    ----------
    res : SimulationResult
        A result recorded with ``record="full"`` (or every N steps).
    window_s : float, optional
        Only the final ``window_s`` seconds, as in :func:`rms_xy`. Default: the whole run.

    Returns
    -------
    ndarray, shape ``(nbatch,)``
        RMS of :func:`heading_error` (rad).
    """
    return _stat(res, heading_error(res), window_s, "rms")


def rms_link(res: SimulationResult, joint: int, window_s: float | None = None) -> FloatArray:
    """Return the RMS tracking error ``q_rd - q_r`` of one link.

    Parameters
    ----------
    res : SimulationResult
        A result recorded with ``record="full"`` (or every N steps).
    joint : int
        0 (link 1) or 1 (link 2).
    window_s : float, optional
        Only the final ``window_s`` seconds, as in :func:`rms_xy`. Default: the whole run.

    Returns
    -------
    ndarray, shape ``(nbatch,)``
        RMS of :func:`link_error` (rad).
    """
    return _stat(res, link_error(res, joint), window_s, "rms")


def max_link(res: SimulationResult, joint: int, window_s: float | None = None) -> FloatArray:
    """Return the maximum absolute tracking error ``|q_rd - q_r|`` of one link.

    Parameters
    ----------
    res : SimulationResult
        A result recorded with ``record="full"`` (or every N steps).
    joint : int
        0 (link 1) or 1 (link 2).
    window_s : float, optional
        Only the final ``window_s`` seconds, as in :func:`rms_xy`. Default: the whole run.

    Returns
    -------
    ndarray, shape ``(nbatch,)``
        Maximum of ``|link_error|`` (rad).
    """
    return _stat(res, link_error(res, joint), window_s, "max")


def _applied_tau(res: SimulationResult) -> FloatArray:
    return res.tau[:, :-1]  # the last row is computed at the final time but never applied


def rms_torque(res: SimulationResult, channels: slice) -> FloatArray:
    """Return the RMS over time of the Euclidean norm of some torque channels.

    The last recorded torque (computed at the final time, never applied) is left out;
    non-finite values (after a failure) are skipped.

    Parameters
    ----------
    res : SimulationResult
        A result recorded with ``record="full"`` (or every N steps).
    channels : slice
        Columns of ``res.tau`` ``[tau_right, tau_left, tau_1, tau_2]``: :data:`WHEELS`
        or :data:`ARM`.

    Returns
    -------
    ndarray, shape ``(nbatch,)``
        RMS of ``|tau[channels]|`` (N m).
    """
    tau = _applied_tau(res)[..., channels]
    return _rms(np.sqrt(np.sum(tau * tau, axis=-1)))


def total_variation(res: SimulationResult, channels: slice) -> FloatArray:
    """Return the total variation of some torque channels, a chattering measure.

    ``sum_k sum_i |tau_i(k+1) - tau_i(k)|`` over the applied torques (the last recorded
    row is left out); NaN differences (after a failure) are skipped.

    Parameters
    ----------
    res : SimulationResult
        A result recorded with ``record="full"`` (or every N steps).
    channels : slice
        Columns of ``res.tau``: :data:`WHEELS` or :data:`ARM`.

    Returns
    -------
    ndarray, shape ``(nbatch,)``
        Total variation (N m).
    """
    tau = _applied_tau(res)[..., channels]
    return np.nansum(np.abs(np.diff(tau, axis=1)), axis=(1, 2))


WHEELS = slice(0, 2)
ARM = slice(2, 4)


def final_state(res: SimulationResult) -> FloatArray:
    """Return the last finite controller state of every sample.

    For the robust adaptive law this is ``[Theta1_hat, Theta2_hat]`` (Eqs. 47-48, Fig. 5).

    Parameters
    ----------
    res : SimulationResult
        A result recorded with ``record="full"`` (or every N steps).

    Returns
    -------
    ndarray, shape ``(nbatch, ns)``
        The last recorded row whose entries are all finite (NaN where none is), in the
        state's units (``res.state_labels`` names the columns).
    """
    cs = res.controller_state
    out = np.full((res.nbatch, cs.shape[-1]), np.nan)
    for i in range(res.nbatch):
        finite = np.flatnonzero(np.all(np.isfinite(cs[i]), axis=-1))
        if finite.size and cs.shape[-1]:
            out[i] = cs[i, finite[-1]]
    return out


final_theta_hat = final_state  # the robust adaptive law's state is Theta_hat


def state_change(res: SimulationResult, window_s: float = THETA_CHANGE_WINDOW_S) -> FloatArray:
    """Return how much the controller state moved over the final window.

    ``|c(T) - c(T - window_s)|`` (Euclidean norm over all entries; for the robust adaptive
    law ``Theta_hat``, Fig. 5: small when the coefficients converge); ``c(T - window_s)``
    is the first recorded row at or after that time.

    Parameters
    ----------
    res : SimulationResult
        A result recorded with ``record="full"`` (or every N steps).
    window_s : float, optional
        Window (s); default ``THETA_CHANGE_WINDOW_S`` (2 s).

    Returns
    -------
    ndarray, shape ``(nbatch,)``
        The change, NaN for a sample that failed before the end (its state is NaN) and
        for every sample of a controller without state.
    """
    cs = res.controller_state
    if cs.shape[-1] == 0:
        return np.full(res.nbatch, np.nan)
    k0 = int(np.searchsorted(res.t, res.t[-1] - window_s - 1e-12))
    return np.linalg.norm(cs[:, -1] - cs[:, k0], axis=-1)


theta_hat_change = state_change

#: Every metric of :func:`summary_metrics` with its unit.
METRIC_UNITS = {
    "ss_xy_rms_m": "m", "ss_xy_max_m": "m", "ss_heading_rms_rad": "rad", "ss_link1_rms_rad": "rad",
    "ss_link2_rms_rad": "rad", "rms_xy_m": "m", "max_xy_m": "m", "rms_heading_rad": "rad",
    "rms_link1_rad": "rad", "rms_link2_rad": "rad", "rms_torque_wheels_Nm": "N m", "rms_torque_arm_Nm": "N m",
    "tv_torque_wheels": "N m", "tv_torque_arm": "N m", "state_change_last2s": "",
}


def series_metrics(res: SimulationResult, window_s: float = STEADY_STATE_WINDOW_S) -> dict[str, FloatArray]:
    """Return every metric computed from the recorded time series.

    The oracle of the in-loop accumulation that ``res.metrics`` holds (the two agree on a
    full recording).

    Parameters
    ----------
    res : SimulationResult
        A result recorded with ``record="full"``.
    window_s : float, optional
        Steady-state window of the ``ss_*`` metrics (s); default
        ``STEADY_STATE_WINDOW_S`` (5 s).

    Returns
    -------
    dict of str to ndarray, shape ``(nbatch,)``
        The metrics of :data:`METRIC_UNITS` plus ``final_<label>`` for each controller
        state label.
    """
    cols = {
        "ss_xy_rms_m": rms_xy(res, window_s),
        "ss_xy_max_m": max_xy(res, window_s),
        "ss_heading_rms_rad": rms_heading(res, window_s),
        "ss_link1_rms_rad": rms_link(res, 0, window_s),
        "ss_link2_rms_rad": rms_link(res, 1, window_s),
        "rms_xy_m": rms_xy(res),
        "max_xy_m": max_xy(res),
        "rms_heading_rad": rms_heading(res),
        "rms_link1_rad": rms_link(res, 0),
        "rms_link2_rad": rms_link(res, 1),
        "rms_torque_wheels_Nm": rms_torque(res, WHEELS),
        "rms_torque_arm_Nm": rms_torque(res, ARM),
        "tv_torque_wheels": total_variation(res, WHEELS),
        "tv_torque_arm": total_variation(res, ARM),
        "state_change_last2s": state_change(res),
    }
    final = final_state(res)
    for j, lab in enumerate(res.state_labels):
        cols[f"final_{lab}"] = final[:, j]
    return cols


def summary_metrics(res: SimulationResult, window_s: float | None = None) -> list[dict]:
    """Return one row per sample with every metric (the columns of ``metrics.csv``).

    Parameters
    ----------
    res : SimulationResult
        Any result.
    window_s : float, optional
        When given, the metrics are recomputed from the series with this steady-state
        window (s) (needs ``record="full"``); by default the in-loop metrics of
        ``res.metrics`` are used (recomputed with the 5 s window if ``res.metrics`` is
        empty).

    Returns
    -------
    list of dict
        Per sample: ``controller``, ``plant``, ``label``, ``success``, ``failed_at_s``,
        ``failure`` (the sample's message) and every metric as a float.
    """
    cols = res.metrics if window_s is None and res.metrics else series_metrics(res, window_s or STEADY_STATE_WINDOW_S)
    rows = []
    for i in range(res.nbatch):
        row = {
            "controller": res.controller,
            "plant": res.plant,
            "label": res.labels[i] if res.labels else str(i),
            "success": bool(res.success[i]),
            "failed_at_s": float(res.failed_at_s[i]),
            "failure": res.message[i],
        }
        row.update({k: float(v[i]) for k, v in cols.items()})
        rows.append(row)
    return rows
