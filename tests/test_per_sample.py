"""Everything per sample: a sample run inside a batch equals the same sample run alone.

Oracle: the naive loop over samples (each run alone, batch of one), bit for bit; and the
parameters' own closed forms for the schedules' validation.
"""

import dataclasses
import math

import numpy as np
import pytest

import mobman as mm
from mobman.errors import MobmanInputError
from mobman.params import ParameterSchedule, RobotParams, Sinusoid
from mobman.references import Reference, Signal, SinusoidArmReference, UnicycleReference

NB = 3


def _batch_loop():
    """A closed loop where every kind of part differs between the NB samples."""
    rng = np.random.default_rng(7)
    sc = mm.paper_scenario()
    base = sc.schedule("inertia_floor")
    varying = dict(base.varying)
    varying["I0"] = Sinusoid(2.0 + 0.2 * rng.random(NB), rng.uniform(0.5, 1.0, NB),
                             rng.uniform(0.3, 0.7, NB), rng.uniform(0, math.pi, NB))
    sched = ParameterSchedule(base=base.base.replace(m0=rng.uniform(45, 55, NB)), varying=varying,
                              floors={"I2": np.array([0.9, 0.95, 1.0]), "m2": 0.1})
    amplitude = sc.disturbance().amplitude * rng.uniform(0.5, 1.5, (NB, 5))
    dist = mm.SinusoidalDisturbance(amplitude=amplitude, phase=rng.uniform(0, 2 * math.pi, (NB, 5)))
    plant = mm.paper_plant(sched, dist)
    ref = Reference(UnicycleReference(x0=2 + rng.random(NB), y0=2.0, phi0=math.pi / 4,
                                      v=Signal(rng.uniform(0.3, 0.6, NB)),
                                      omega=Signal(rng.uniform(0, 0.2, NB))),
                    SinusoidArmReference(amplitude=rng.uniform(0.5, 1.0, (NB, 2))))
    gains = mm.ControllerGains(kappa2=rng.uniform(100, 200, (NB, 2)), k1=rng.uniform(8, 12, NB),
                               Theta1_0=rng.uniform(0, 1, (NB, 4)))
    ctrl = mm.robust_adaptive_controller(sc.nominal, gains)
    x0 = np.tile(sc.x0(), (NB, 1))
    x0[:, 1] += rng.uniform(-0.5, 0.5, NB)
    return plant, ctrl, ref, x0


def _take(obj, i):
    """Sample ``i`` of a per-sample object (arrays with a leading batch axis sliced)."""
    if isinstance(obj, np.ndarray):
        return obj[i] if obj.ndim >= 1 and obj.shape[0] == NB else obj
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        kw = {}
        for f in dataclasses.fields(obj):
            if not f.init:
                continue
            v = getattr(obj, f.name)
            if isinstance(v, dict) or hasattr(v, "items"):
                v = {k: _take(x, i) for k, x in v.items()}
            elif callable(v) and not dataclasses.is_dataclass(v):
                pass
            else:
                v = _take(v, i)
            kw[f.name] = v
        return dataclasses.replace(obj, **kw)
    return obj


def _one(plant, ctrl, ref, x0, i):
    sched = _take(plant.params, i)
    dist = _take(plant.disturbance, i)
    p1 = mm.paper_plant(sched, dist)
    from mobman.controllers.gains import _BATCH_NDIM

    g = ctrl.gains
    def per_sample(name: str) -> bool:
        return name in _BATCH_NDIM and np.ndim(getattr(g, name)) == _BATCH_NDIM[name]

    kw = {f.name: getattr(g, f.name)[i] if per_sample(f.name) else getattr(g, f.name)
          for f in dataclasses.fields(g)}
    c1 = mm.robust_adaptive_controller(ctrl.nominal, mm.ControllerGains(**kw))
    return mm.simulate(p1, c1, _take(ref, i), x0[i], horizon=2.0, backend="numpy")


def test_sample_in_batch_equals_sample_alone():
    """Oracle: the naive loop over samples, bit for bit (states, torques, Theta_hat, metrics)."""
    plant, ctrl, ref, x0 = _batch_loop()
    batch = mm.simulate(plant, ctrl, ref, x0, horizon=2.0, backend="numpy")
    assert batch.success.all()
    assert len({float(v) for v in batch.x[:, -1, 0]}) == NB  # the samples really differ
    for i in range(NB):
        one = _one(plant, ctrl, ref, x0, i)
        for name in ("x", "tau", "controller_state"):
            np.testing.assert_array_equal(getattr(batch, name)[i], getattr(one, name)[0],
                                          err_msg=name)
        np.testing.assert_array_equal(batch.q_vd[i], one.q_vd[0])
        for k, v in batch.metrics.items():
            np.testing.assert_array_equal(v[i], one.metrics[k][0], err_msg=k)


def test_per_sample_figure_eight_reference_is_batch_independent():
    """Oracle: the quadrature of a varying reference depends only on the sample's parameters
    (a batch of figure-eights equals each alone), and agrees with DOP853 at rtol 1e-13."""
    from scipy.integrate import solve_ivp

    periods = np.array([15.0, 20.0, 25.0])
    rate = 2 * math.pi / periods
    j0 = mm.references.J0_ZERO
    ref = UnicycleReference(0.0, 0.0, 0.0, Signal(0.5), Signal(0.0, j0 * rate, rate))
    t = np.linspace(0, 20, 2001)
    xb, yb = ref.positions(t)
    for i in range(3):
        alone = UnicycleReference(0.0, 0.0, 0.0, Signal(0.5), Signal(0.0, j0 * rate[i], rate[i]))
        xa, ya = alone.positions(t)
        np.testing.assert_array_equal(xb[i], xa)
        np.testing.assert_array_equal(yb[i], ya)

        def rhs(tt, y, alone=alone):
            return [0.5 * math.cos(alone.phi(tt)), 0.5 * math.sin(alone.phi(tt))]

        sol = solve_ivp(rhs, (0, 20), [0, 0], method="DOP853", rtol=1e-13, atol=1e-13,
                        dense_output=True)
        np.testing.assert_allclose(np.stack([xa, ya]), sol.sol(t), atol=1e-11)


def test_batch_size_mismatch_names_the_part():
    _, ctrl, _, x0 = _batch_loop()
    expected = r"controller.gains has batch size 3, x0 has 2; expected 1 or 2"
    with pytest.raises(MobmanInputError, match=expected):
        mm.simulate(mm.paper_plant(mm.table1_actual()), ctrl, mm.Reference(), x0[:2], horizon=0.1)


@pytest.mark.parametrize("field, sinusoid, floor, ok", [
    ("I2", Sinusoid(1.0, 1.0, 0.5), None, True),          # reaches exactly 0 (Table 1): allowed
    ("I2", Sinusoid(1.0, 1.2, 0.5), None, False),         # goes below 0
    ("I2", Sinusoid(1.0, 1.2, 0.5), 0.1, True),           # ... but floored
    # one sample below
    ("m2", Sinusoid(np.array([2.0, 2.0]), np.array([2.0, 2.5]), 0.5), None, False),
    ("m0", Sinusoid(40.0, 40.0, 0.5), None, False),        # strictly positive field reaches 0
    ("l1", Sinusoid(1.0, 0.5, 0.0, -math.pi / 2), None, True),  # omega = 0: constant 0.5
])
def test_schedule_validation(field, sinusoid, floor, ok):
    """Oracle: the lowest value of mean + amplitude sin(.) is mean - |amplitude| (or the
    constant when omega = 0), floored."""
    kw = {"varying": {field: sinusoid}, "floors": {field: floor} if floor is not None else {}}
    if ok:
        ParameterSchedule(**kw)
    else:
        with pytest.raises(MobmanInputError, match=rf"varying\.{field} .* goes .*below zero"):
            ParameterSchedule(**kw)


def test_defaults_are_read_only():
    """Regression (issue 6): writing into PAPER_GAINS changed every later default controller."""
    with pytest.raises(ValueError):
        mm.PAPER_GAINS.kappa2[0, 0] = 1.0
    with pytest.raises(ValueError):
        mm.robust_adaptive_controller().gains.Gamma1[0, 0] = 1.0
    floors = {"I2": 0.9}
    sched = mm.table1_actual(floors=floors)
    floors["I2"] = 0.0  # the caller's dict does not reach into the schedule
    assert sched.floors["I2"] == 0.9
    with pytest.raises(TypeError):
        sched.floors["I2"] = 0.1
    with pytest.raises(ValueError):
        RobotParams(m0=np.array([40.0, 41.0])).m0[0] = 0.0


def test_reference_cache_lives_outside_the_frozen_object():
    """Regression (issue 6): a frozen reference dataclass mutated a cache field."""
    ref = mm.figure_eight(0.5, 20.0)
    before = dataclasses.asdict(ref)
    ref(12.3)
    assert dataclasses.asdict(ref) == before
    assert "_cache" not in {f.name for f in dataclasses.fields(ref)}
