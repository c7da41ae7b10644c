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
    """Distance (m) of C to the reference point, ``(nbatch, nt)``."""
    return np.hypot(res.q_vd[..., 0] - res.x[..., 0], res.q_vd[..., 1] - res.x[..., 1])


def heading_error(res: SimulationResult) -> FloatArray:
    """``phi_r - phi`` wrapped to ``[-pi, pi)`` (rad), ``(nbatch, nt)`` (from the state and
    the reference, whatever the controller emits)."""
    return wrap_angle(res.q_vd[..., 2] - res.x[..., 2])


def link_error(res: SimulationResult, joint: int) -> FloatArray:
    """``q_rd - q_r`` of link ``joint`` (0 or 1), rad, ``(nbatch, nt)``."""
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
    """RMS x-y distance to the reference (m); ``window_s``: only the final window."""
    return _stat(res, xy_distance(res), window_s, "rms")


def max_xy(res: SimulationResult, window_s: float | None = None) -> FloatArray:
    """Maximum x-y distance to the reference (m)."""
    return _stat(res, xy_distance(res), window_s, "max")


def rms_heading(res: SimulationResult, window_s: float | None = None) -> FloatArray:
    """RMS heading error ``e3 = phi_r - phi`` wrapped to [-pi, pi) (rad)."""
    return _stat(res, heading_error(res), window_s, "rms")


def rms_link(res: SimulationResult, joint: int, window_s: float | None = None) -> FloatArray:
    """RMS error of link ``joint`` (0 or 1), ``q_rd - q_r`` (rad)."""
    return _stat(res, link_error(res, joint), window_s, "rms")


def max_link(res: SimulationResult, joint: int, window_s: float | None = None) -> FloatArray:
    return _stat(res, link_error(res, joint), window_s, "max")


def _applied_tau(res: SimulationResult) -> FloatArray:
    return res.tau[:, :-1]  # the last row is computed at the final time but never applied


def rms_torque(res: SimulationResult, channels: slice) -> FloatArray:
    """RMS over time of the Euclidean norm of the torque channels (N m)."""
    tau = _applied_tau(res)[..., channels]
    return _rms(np.sqrt(np.sum(tau * tau, axis=-1)))


def total_variation(res: SimulationResult, channels: slice) -> FloatArray:
    """Total variation ``sum_k sum_i |tau_i(k+1) - tau_i(k)|`` (N m): a chattering measure."""
    tau = _applied_tau(res)[..., channels]
    return np.nansum(np.abs(np.diff(tau, axis=1)), axis=(1, 2))


WHEELS = slice(0, 2)
ARM = slice(2, 4)


def final_state(res: SimulationResult) -> FloatArray:
    """Last finite controller state per sample, ``(nbatch, ns)``."""
    cs = res.controller_state
    out = np.full((res.nbatch, cs.shape[-1]), np.nan)
    for i in range(res.nbatch):
        finite = np.flatnonzero(np.all(np.isfinite(cs[i]), axis=-1))
        if finite.size and cs.shape[-1]:
            out[i] = cs[i, finite[-1]]
    return out


final_theta_hat = final_state  # the robust adaptive law's state is Theta_hat


def state_change(res: SimulationResult, window_s: float = THETA_CHANGE_WINDOW_S) -> FloatArray:
    """``|c(T) - c(T - window)|`` of the controller state (Euclidean, all entries; for the
    robust adaptive law Theta_hat, Fig. 5), NaN if failed before the end or no state."""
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
    """Every metric computed from the recorded time series (the oracle of the in-loop
    accumulation, which ``res.metrics`` holds); needs ``record="full"``."""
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
    """One dict per sample with every metric (the columns of ``metrics.csv``): the in-loop
    metrics of ``res.metrics`` (or, with ``window_s`` given, recomputed from the series)."""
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
