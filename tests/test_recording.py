"""Recording on demand: full, every N steps, or metrics only, with the metrics accumulated
inside the loop. Oracle: the full recording (decimated rows are its rows; the in-loop
metrics equal mobman.metrics.series_metrics of it, which the closed-form tests check)."""

import numpy as np
import pytest

import mobman as mm
from mobman.errors import MobmanInputError
from mobman.metrics import series_metrics


def _run(variant, controller, record, horizon=10.0):
    sc = mm.paper_scenario()
    return mm.simulate(sc.plant(variant), sc.controller(controller), sc.reference(), sc.x0(), horizon=horizon,
                       record=record, backend="numpy", metrics_window_s=5.0)


@pytest.mark.parametrize("variant, controller", [("inertia_floor", "robust_adaptive"), ("faithful", "computed_torque"),
                                                 ("inertia_floor", "robust")])
def test_in_loop_metrics_equal_the_series_metrics(variant, controller):
    full = _run(variant, controller, "full")
    ser = series_metrics(full)
    assert set(ser) == set(full.metrics)
    for k, v in ser.items():
        np.testing.assert_allclose(full.metrics[k], v, rtol=1e-12, atol=0, equal_nan=True, err_msg=k)
    if variant == "faithful":
        assert not full.success[0] and np.isnan(full.metrics["ss_xy_rms_m"][0])
        assert np.isfinite(full.metrics["rms_xy_m"][0])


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
    ({"record": "some"}, r"record must be 'full', 'metrics' or a whole number of control steps >= 1, got 'some'"),
    ({"record": True}, r"record must be 'full', 'metrics'"),
    ({"record": 0}, r"record must be 'full', 'metrics'"),
])
def test_absurd_runs_are_refused_before_any_allocation(kw, message):
    sc = mm.paper_scenario()
    with pytest.raises(MobmanInputError, match=message):
        mm.simulate(sc.plant("inertia_floor"), sc.controller("robust"), sc.reference(), sc.x0(), **kw)


def test_memory_of_a_huge_recording_is_refused_with_the_number():
    sc = mm.paper_scenario()
    x0 = np.tile(sc.x0(), (200_000, 1))
    with pytest.raises(MobmanInputError, match=r"recording 200000 samples x 2001 instants x 34 values needs [0-9.]+ GiB"):
        mm.simulate(sc.plant("inertia_floor"), sc.controller("robust_adaptive"), sc.reference(), x0, horizon=20.0)


def test_plant_step_too_fine_is_refused():
    sc = mm.paper_scenario()
    plant = mm.paper_plant(sc.schedule("inertia_floor"), dt=1e-7)
    with pytest.raises(MobmanInputError, match=r"2e\+08 integration steps per sample"):
        mm.simulate(plant, sc.controller("robust"), sc.reference(), sc.x0(), horizon=20.0)
