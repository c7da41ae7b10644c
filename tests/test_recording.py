"""Recording on demand: full, every N steps, or metrics only, with the metrics accumulated
inside the loop. Oracle: the full recording (decimated rows are its rows; the in-loop
metrics equal mobman.metrics.series_metrics of it, which the closed-form tests check).

Every metric of the one definition table (:data:`mobman.metrics.METRICS`) is checked on
both running forms: the NumPy loop's :class:`~mobman.metrics.MetricsAccumulator` and the
compiled kernel's accumulator, each against the series form of the same table.
"""

import numpy as np
import pytest

import mobman as mm
from mobman import metrics
from mobman.errors import MobmanInputError
from mobman.metrics import METRIC_NAMES, METRICS, series_metrics


def _run(variant, controller, record, horizon=10.0, backend="numpy", x0=None):
    sc = mm.paper_scenario()
    return mm.simulate(sc.plant(variant), sc.controller(controller), sc.reference(),
                       sc.x0() if x0 is None else x0, horizon=horizon, record=record,
                       backend=backend, metrics_window_s=5.0)


@pytest.mark.parametrize("variant, controller", [("inertia_floor", "robust_adaptive"),
                                                 ("faithful", "computed_torque"),
                                                 ("inertia_floor", "robust")])
def test_in_loop_metrics_equal_the_series_metrics(variant, controller):
    full = _run(variant, controller, "full")
    ser = series_metrics(full)
    assert set(ser) == set(full.metrics)
    for k, v in ser.items():
        np.testing.assert_allclose(full.metrics[k], v, rtol=1e-12, atol=0, equal_nan=True,
                                   err_msg=k)
    if variant == "faithful":
        assert not full.success[0] and np.isnan(full.metrics["ss_xy_rms_m"][0])
        assert np.isfinite(full.metrics["rms_xy_m"][0])


def test_the_definition_table_is_consistent():
    """Oracle: the table's own vocabulary (a typo would be a metric nobody computes)."""
    assert len(set(METRIC_NAMES)) == len(METRICS)
    assert metrics.METRIC_UNITS == {m.name: m.unit for m in METRICS}
    for m in METRICS:
        assert m.quantity in (*metrics.TRACKING, *metrics.TORQUES, "state"), m
        assert m.reduce in metrics.REDUCTIONS and m.window in metrics.WINDOWS, m
        assert m.doc, m
        suffix = {"m": "_m", "rad": "_rad", "N m": ""}.get(m.unit, "")
        assert m.name.endswith(suffix), m


@pytest.mark.parametrize("backend", ["numpy", "numba"])
def test_every_metric_of_the_table_on_both_running_forms(backend):
    """Oracle: ``metric_from_series`` of a full recording, for every entry of ``METRICS``,
    against the running form of that backend (NumPy accumulator, compiled kernel), with
    ``record="metrics"`` too; a sample failing before the window (``faithful`` variant)
    and a shifted start make every reduction and window count (NaN ``ss_*`` included)."""
    if backend == "numba":
        pytest.importorskip("numba")
    sc = mm.paper_scenario()
    x0 = np.tile(sc.x0(), (2, 1))
    x0[1, 0] += 0.3
    for variant in ("inertia_floor", "faithful"):
        full = _run(variant, "robust_adaptive", "full", backend=backend, x0=x0)
        only = _run(variant, "robust_adaptive", "metrics", backend=backend, x0=x0)
        assert full.backend == only.backend == backend
        names = [k for k in full.metrics if not k.startswith("final_")]
        assert names == list(METRIC_NAMES)  # every metric, in the table's column order
        for m in METRICS:
            expected = metrics.metric_from_series(m, full, 5.0)
            np.testing.assert_allclose(full.metrics[m.name], expected, rtol=1e-12, atol=1e-15,
                                       equal_nan=True, err_msg=f"{backend} {variant} {m.name}")
            np.testing.assert_array_equal(only.metrics[m.name], full.metrics[m.name],
                                          err_msg=f"{backend} {variant} {m.name}")
        if variant == "faithful":
            assert not full.success.any() and np.isnan(full.metrics["ss_xy_rms_m"]).all()


def test_the_two_running_forms_agree():
    """Oracle: the NumPy accumulator (the reference implementation) for the kernel's."""
    pytest.importorskip("numba")
    slow = _run("inertia_floor", "robust_adaptive", "metrics", backend="numpy")
    fast = _run("inertia_floor", "robust_adaptive", "metrics", backend="numba")
    assert list(fast.metrics) == list(slow.metrics)
    for name, value in slow.metrics.items():
        np.testing.assert_allclose(fast.metrics[name], value, rtol=1e-12, atol=1e-15,
                                   err_msg=name)


def test_decimated_and_metrics_only_recordings():
    full = _run("faithful", "robust_adaptive", "full")
    dec = _run("faithful", "robust_adaptive", 7)
    none = _run("faithful", "robust_adaptive", "metrics")
    idx = np.append(np.arange(0, full.t.size, 7), full.t.size - 1)
    idx = np.unique(idx)
    np.testing.assert_array_equal(dec.t, full.t[idx])
    for name in ("x", "tau", "controller_state"):
        np.testing.assert_array_equal(getattr(dec, name), getattr(full, name)[:, idx], err_msg=name)
    np.testing.assert_array_equal(dec.signals["nu_d"], full.signals["nu_d"][:, idx])
    assert none.t.size == 0 and none.x.shape == (1, 0, 9)
    for res in (dec, none):
        assert res.failed_at_s[0] == full.failed_at_s[0] and res.message == full.message
        for k in full.metrics:
            np.testing.assert_array_equal(res.metrics[k], full.metrics[k], err_msg=k)
    with pytest.raises(MobmanInputError, match="record='metrics'"):
        none.plot("never.png")


@pytest.mark.parametrize("kw, message", [
    ({"horizon": 1e9}, r"2e\+11 integration steps per sample exceed the limit 1e\+08"),
    ({"record": "some"},
     r"record must be 'full', 'metrics' or a whole number of control steps >= 1, got 'some'"),
    ({"record": True}, r"record must be 'full', 'metrics'"),
    ({"record": 0}, r"record must be 'full', 'metrics'"),
])
def test_absurd_runs_are_refused_before_any_allocation(kw, message):
    sc = mm.paper_scenario()
    with pytest.raises(MobmanInputError, match=message):
        mm.simulate(sc.plant("inertia_floor"), sc.controller("robust"), sc.reference(), sc.x0(),
                    **kw)


def test_memory_of_a_huge_recording_is_refused_with_the_number():
    sc = mm.paper_scenario()
    x0 = np.tile(sc.x0(), (200_000, 1))
    message = r"recording 200000 samples x 2001 instants x 34 values needs [0-9.]+ GiB"
    with pytest.raises(MobmanInputError, match=message):
        mm.simulate(sc.plant("inertia_floor"), sc.controller("robust_adaptive"), sc.reference(),
                    x0, horizon=20.0)


def test_plant_step_too_fine_is_refused():
    sc = mm.paper_scenario()
    plant = mm.paper_plant(sc.schedule("inertia_floor"), dt=1e-7)
    with pytest.raises(MobmanInputError, match=r"2e\+08 integration steps per sample"):
        mm.simulate(plant, sc.controller("robust"), sc.reference(), sc.x0(), horizon=20.0)
