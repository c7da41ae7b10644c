"""Metrics against closed forms on synthetic results."""

import numpy as np

from mobman import metrics
from mobman.simulation import SimulationResult


def _result(t, e_arm1, tau_arm1, x_offset=0.0, fail_at=None):
    nt = t.size
    z = np.zeros((1, nt, 2))
    x = np.zeros((1, nt, 9))
    x[0, :, 0] = -x_offset  # C sits x_offset behind the reference (at the origin)
    e_arm = np.zeros((1, nt, 2))
    e_arm[0, :, 0] = e_arm1
    tau = np.zeros((1, nt, 4))
    tau[0, :, 2] = tau_arm1
    x[0, :, 3] = -e_arm1  # q_rd = 0, so the link-1 error q_rd - theta1 is e_arm1
    res = SimulationResult(
        t=t, x=x, tau=tau, signals={"nu_d": z.copy(), "e_platform": np.zeros((1, nt, 3)),
                                    "e_arm": e_arm},
        controller_state=np.zeros((1, nt, 0)), q_vd=np.zeros((1, nt, 3)), nu_r=np.zeros((1, nt, 2)),
        q_rd=np.zeros((1, nt, 2)), success=np.array([fail_at is None]),
        failed_at_s=np.array([np.nan if fail_at is None else fail_at]),
        failure=np.zeros(1, np.int8),
        message=[""], last_state=np.zeros((1, 9)),
    )
    if fail_at is not None:
        k = np.searchsorted(t, fail_at)
        for a in (res.x, res.e_arm, res.tau):
            a[:, k:] = np.nan
    return res


def test_rms_of_a_sine_and_constant_distance():
    """Oracle: RMS of sin over whole periods is 1/sqrt(2); a constant offset has
    RMS = max = offset."""
    t = np.linspace(0, 20 * np.pi, 200001)
    res = _result(t, np.sin(t), np.zeros_like(t), x_offset=0.25)
    assert abs(metrics.rms_link(res, 0)[0] - 1 / np.sqrt(2)) < 1e-5
    assert abs(metrics.rms_xy(res)[0] - 0.25) < 1e-15
    assert abs(metrics.max_xy(res, window_s=5.0)[0] - 0.25) < 1e-15


def test_total_variation_of_a_square_wave():
    """Oracle: a square wave of amplitude A switching N times has total variation 2 A N."""
    t = np.arange(101) * 0.01
    tau = np.where((np.arange(101) // 10) % 2 == 0, 3.0, -3.0)  # switches every 10 samples
    res = _result(t, np.zeros_like(t), tau)
    switches = np.count_nonzero(np.diff(tau[:-1]))  # the last row is never applied
    assert metrics.total_variation(res, metrics.ARM)[0] == 6.0 * switches


def test_failed_sample_has_no_steady_state_metric():
    """Oracle: a sample that failed before the final window has NaN ss metrics and finite
    whole-run ones."""
    t = np.linspace(0, 20, 2001)
    res = _result(t, np.ones_like(t), np.zeros_like(t), fail_at=10.0)
    assert np.isnan(metrics.rms_link(res, 0, window_s=5.0)[0])
    assert metrics.rms_link(res, 0)[0] == 1.0
