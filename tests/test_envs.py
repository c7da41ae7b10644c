"""The Gymnasium environment: passes Gymnasium's checker, reproduces ``mobman.simulate``
with a mobman controller as the policy, is seeded, randomises as specified, terminates on
the simulator's failure and truncates at the time limit."""

from __future__ import annotations

import importlib
import inspect
import sys
import warnings

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")

import mobman as mm
import mobman.envs
from mobman.envs import OBS_LABELS, PaperTrackingEnv, controller_policy
from mobman.errors import MissingExtraError, MobmanInputError

ENV_ID = "mobman/PaperTracking-v0"


@pytest.fixture(scope="module", autouse=True)
def _numpy_backend():
    """Short runs on the NumPy path: no JIT compilation to wait for (the two backends are
    tested against each other in the kernel's tests)."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("MOBMAN_BACKEND", "numpy")
        yield


def _numpy_backend() -> dict:
    return {"backend": "numpy"} if "backend" in inspect.signature(mm.simulate).parameters else {}


def _episode(env, policy, *, seed=None, max_steps=None):
    obs, info = env.reset(seed=seed)
    if hasattr(policy, "reset"):
        policy.reset()
    states, actions, rewards = [obs[:9].copy()], [], []
    while True:
        a = policy(obs, info)
        obs, r, terminated, truncated, info = env.step(a)
        states.append(obs[:9].copy())
        actions.append(np.asarray(a, float).copy())
        rewards.append(r)
        if terminated or truncated or (max_steps and len(actions) >= max_steps):
            return (
                np.array(states),
                np.array(actions),
                np.array(rewards),
                terminated,
                truncated,
                info,
            )


def test_passes_gymnasium_env_checker():
    env = gym.make(ENV_ID)
    with warnings.catch_warnings():
        # recommendations (normalised Box, finite observation bounds), not failures: the
        # action is a physical torque in N m (RescaleAction gives [-1, 1])
        warnings.simplefilter("ignore", UserWarning)
        from gymnasium.utils.env_checker import check_env

        check_env(env.unwrapped)
        check_env(
            gym.make(ENV_ID, render_mode="rgb_array", time_limit_s=1.0).unwrapped
        )  # with its render check
    assert env.observation_space.shape == (len(OBS_LABELS),)
    np.testing.assert_array_equal(env.action_space.high, [200.0, 200.0, 500.0, 500.0])


def test_robust_adaptive_policy_reproduces_the_simulator():
    """Oracle: ``mobman.simulate`` (NumPy path) on the same plant, reference and x0 — the
    same zero-order hold at 0.01 s gives the same trajectory and torques bit for bit."""
    sc = mm.paper_scenario()
    v = sc.model.default_variant
    horizon = 2.0
    res = mm.simulate(
        sc.plant(v),
        sc.controller("robust_adaptive"),
        sc.reference(),
        sc.x0(),
        horizon=horizon,
        control_period=sc.control_period(v),
        **_numpy_backend(),
    )
    env = gym.make(ENV_ID, time_limit_s=horizon)
    states, actions, rewards, terminated, truncated, _ = _episode(
        env, controller_policy(sc.controller("robust_adaptive"), sc.control_period(v))
    )
    assert truncated and not terminated and len(actions) == res.t.size - 1
    assert not np.any(
        [np.any(np.abs(a) > env.action_space.high) for a in actions]
    )  # nothing clipped
    np.testing.assert_array_equal(states, res.x[0])
    np.testing.assert_array_equal(actions, res.tau[0, :-1])
    assert np.all(rewards < 0)


def test_seeded_runs_are_identical_and_seeds_differ():
    randomize = {
        "plant.actual.m0": {"dist": "uniform", "low": 0.9, "high": 1.1, "relative": "factor"},
        "disturbance.amplitude.theta2": {"dist": "uniform", "low": 0.0, "high": 3.0},
        "initial.x": {"dist": "normal", "mean": 0.0, "std": 0.2, "relative": "offset"},
    }

    def run(seed):
        env = gym.make(ENV_ID, time_limit_s=0.3, randomize=randomize)
        env.action_space.seed(seed)
        obs, info = env.reset(seed=seed)
        seq = [obs]
        for _ in range(30):
            obs, r, _, _, _ = env.step(env.action_space.sample())
            seq.append(np.append(obs, r))
        return info["sample_values"], seq

    vals_a, seq_a = run(7)
    vals_b, seq_b = run(7)
    vals_c, seq_c = run(8)
    assert vals_a == vals_b and vals_a != vals_c
    for a, b in zip(seq_a, seq_b):
        np.testing.assert_array_equal(a, b)
    assert not np.array_equal(seq_a[-1], seq_c[-1])


def test_randomisation_closed_form():
    """Oracle: the environment's generator is Gymnasium's ``PCG64(SeedSequence(seed))``;
    a uniform factor gives ``base * (low + u (high - low))``, an offset ``base + value``."""
    randomize = {
        "plant.actual.m0": {"dist": "uniform", "low": 0.9, "high": 1.1, "relative": "factor"},
        "initial.y": {"dist": "uniform", "low": -1.0, "high": 1.0, "relative": "offset"},
        "plant.actual.varying.I2.mean": {"dist": "loguniform", "low": 0.5, "high": 2.0},
    }
    env = PaperTrackingEnv(randomize=randomize, time_limit_s=0.1)
    obs, info = env.reset(seed=11)
    u = np.random.Generator(np.random.PCG64(np.random.SeedSequence(11))).random(3)
    sc = mm.paper_scenario()
    m0 = sc.schedule(
        sc.model.default_variant
    ).base.m0  # the actual (not nominal) m0 of the scenario
    assert info["sample_values"]["plant.actual.m0"] == pytest.approx(
        m0 * (0.9 + 0.2 * u[0]), rel=1e-15
    )
    assert env._plant.params.base.m0 == info["sample_values"]["plant.actual.m0"]
    assert obs[1] == pytest.approx(1.0 + (-1.0 + 2.0 * u[1]), rel=1e-15)  # scenario y0 = 1 m
    assert env._plant.params.varying["I2"].mean == pytest.approx(
        np.exp(np.log(0.5) + u[2] * np.log(4.0)), rel=1e-14
    )


def test_randomisation_matches_the_campaign_sampler():
    """Oracle: the campaign's own inverse-CDF transform (:mod:`mobman.campaign.design`)
    on the same unit point."""
    campaign = pytest.importorskip("mobman.campaign.spec")
    design = importlib.import_module("mobman.campaign.design")
    dists = {
        "plant.actual.m0": {"dist": "uniform", "low": 0.9, "high": 1.1, "relative": "factor"},
        "plant.actual.varying.I2.mean": {
            "dist": "truncnormal",
            "mean": 1.0,
            "std": 0.3,
            "low": 0.5,
            "high": 1.5,
        },
        "disturbance.offset.phi": {"dist": "normal", "mean": 0.0, "std": 2.0, "relative": "offset"},
        "initial.theta1": {"dist": "loguniform", "low": 0.1, "high": 1.0},
    }
    spec = campaign.parse_campaign({"samples": 1, "distributions": dists})
    from mobman.envs import randomization as rnd

    sc = mm.paper_scenario()
    ours = rnd.Randomization.parse(dists, sc)
    u = np.array([[0.1, 0.7, 0.33, 0.9]])
    theirs = design.transform(spec, u)[0]
    mine = ours.values(u[0], rnd.base_values(sc, sc.model.default_variant, ours.targets))
    np.testing.assert_allclose(list(mine.values()), theirs, rtol=1e-14)


def test_campaign_spec_as_randomisation():
    """A CampaignSpec draws with the campaign's builder; the same seed, the same episode."""
    campaign = pytest.importorskip("mobman.campaign.spec")
    spec = campaign.parse_campaign(
        {
            "samples": 1,
            "distributions": {
                "plant.actual.m0": {
                    "dist": "uniform",
                    "low": 0.9,
                    "high": 1.1,
                    "relative": "factor",
                }
            },
        }
    )
    env = PaperTrackingEnv(randomize=spec, time_limit_s=0.1)
    _, a = env.reset(seed=3)
    _, b = env.reset(seed=3)
    assert a["sample_values"] == b["sample_values"] and a["sample_seed"] == b["sample_seed"]
    sc = mm.paper_scenario()
    m0 = sc.schedule(sc.model.default_variant).base.m0
    assert 0.9 * m0 <= env._plant.params.base.m0 <= 1.1 * m0


def test_terminates_where_the_simulator_fails():
    """Oracle: the simulator's failure of the faithful Table 1 variant (about 7.2 s):
    the episode terminates on that control step with the same failure code. (The torque
    bounds are lifted: the simulator has none, and the default bounds clip the diverging
    torques.)"""
    sc = mm.paper_scenario()
    res = mm.simulate(
        sc.plant("faithful"),
        sc.controller("robust_adaptive"),
        sc.reference(),
        sc.x0(),
        horizon=8.0,
        **_numpy_backend(),
    )
    assert not res.success[0]
    env = gym.make(ENV_ID, variant="faithful", time_limit_s=8.0, torque_limit=[1e12] * 4)
    _, actions, rewards, terminated, truncated, info = _episode(
        env, controller_policy(sc.controller("robust_adaptive"))
    )
    assert terminated and not truncated
    assert info["failure"] == int(res.failure[0])
    # the failing step is the one whose interval holds the failure time
    assert (len(actions) - 1) * 0.01 <= res.failed_at_s[0] <= len(actions) * 0.01 + 1e-12
    assert rewards[-1] < -100.0


def test_module_prefixed_id_imports_the_package():
    env = gym.make("mobman.envs:mobman/PaperTracking-v0", time_limit_s=0.1)
    assert env.spec.id == ENV_ID and isinstance(env.unwrapped, PaperTrackingEnv)


def test_truncates_at_the_time_limit_and_refuses_more_steps():
    env = gym.make(ENV_ID, time_limit_s=0.05)
    env.reset(seed=0)
    flags = [env.step(np.zeros(4))[2:4] for _ in range(5)]
    assert flags == [(False, False)] * 4 + [(False, True)]
    with pytest.raises(MobmanInputError, match=r"step\(\) called after the episode ended"):
        env.step(np.zeros(4))


def test_render_rgb_array():
    env = gym.make(ENV_ID, render_mode="rgb_array", time_limit_s=1.0)
    env.reset(seed=0)
    first = env.render()
    for _ in range(20):
        env.step(np.array([100.0, -100.0, 0.0, 0.0]))
    later = env.render()
    assert first.shape == later.shape and first.shape[2] == 3 and np.any(first != later)


def test_input_errors():
    with pytest.raises(MobmanInputError, match="randomize: unknown target 'plant.actual.mass'"):
        PaperTrackingEnv(randomize={"plant.actual.mass": {"dist": "uniform", "low": 1, "high": 2}})
    with pytest.raises(
        MobmanInputError,
        match=r"m2 varies in time in the scenario; target plant.actual.varying.m2.mean",
    ):
        PaperTrackingEnv(randomize={"plant.actual.m2": {"dist": "uniform", "low": 1, "high": 2}})
    with pytest.raises(MobmanInputError, match=r"high must be > low, got low = 2.0, high = 1.0"):
        PaperTrackingEnv(randomize={"plant.actual.m0": {"dist": "uniform", "low": 2, "high": 1}})
    with pytest.raises(
        MobmanInputError, match="time_limit_s must be a whole multiple of the control period 0.01 s"
    ):
        PaperTrackingEnv(time_limit_s=0.015)
    with pytest.raises(MobmanInputError, match="torque_limit must be 4 finite numbers > 0"):
        PaperTrackingEnv(torque_limit=[1, 2, 3])
    with pytest.raises(MobmanInputError, match="mode='continuous'"):
        PaperTrackingEnv(variant="continuous")


def test_missing_gymnasium_gives_install_hint(monkeypatch):
    for name in [m for m in sys.modules if m == "mobman.envs" or m.startswith("mobman.envs.")]:
        monkeypatch.delitem(sys.modules, name)
    monkeypatch.setitem(sys.modules, "gymnasium", None)
    with pytest.raises(MissingExtraError, match=r"pip install 'mobman\[gym\]'"):
        importlib.import_module("mobman.envs")


def test_registered_max_episode_steps_truncates_there():
    """Oracle: the spec's ``max_episode_steps`` (the paper scenario's 20 s at 0.01 s) is
    Gymnasium's TimeLimit: with a longer episode of its own (30 s), ``make`` truncates at
    exactly that step; ``max_episode_steps=`` to ``make`` replaces it."""
    sc = mm.paper_scenario()
    v = sc.model.default_variant
    spec = gym.spec(ENV_ID)
    assert spec.max_episode_steps == mobman.envs.MAX_EPISODE_STEPS
    assert spec.max_episode_steps == round(sc.model.horizon_s / sc.control_period(v)) == 2000
    env = gym.make(ENV_ID, time_limit_s=30.0, torque_limit=[1e-9] * 4)
    env.reset(seed=0)
    flags = [env.step(np.zeros(4))[2:4] for _ in range(2000)]
    assert flags[-1] == (False, True) and set(flags[:-1]) == {(False, False)}
    short = gym.make(ENV_ID, max_episode_steps=7)
    short.reset(seed=0)
    flags = [short.step(np.zeros(4))[2:4] for _ in range(7)]
    assert flags == [(False, False)] * 6 + [(False, True)]


def test_controller_policy_of_a_made_env_reproduces_the_simulator():
    """``controller_policy(env)`` on a ``gymnasium.make`` env (wrappers: TimeLimit,
    OrderEnforcing, PassiveEnvChecker) builds the scenario's robust adaptive controller at
    the env's period. Oracle: ``mobman.simulate`` bit for bit, as with the controller."""
    sc = mm.paper_scenario()
    v = sc.model.default_variant
    res = mm.simulate(
        sc.plant(v),
        sc.controller("robust_adaptive"),
        sc.reference(),
        sc.x0(),
        horizon=0.5,
        control_period=sc.control_period(v),
        **_numpy_backend(),
    )
    env = gym.make(ENV_ID, time_limit_s=0.5)
    assert not isinstance(env, PaperTrackingEnv)  # wrapped
    policy = controller_policy(env)
    assert policy.control_period == env.unwrapped.control_period
    states, actions, *_ = _episode(env, policy)
    np.testing.assert_array_equal(states, res.x[0])
    np.testing.assert_array_equal(actions, res.tau[0, :-1])
    assert policy.controller.name == "robust_adaptive"
    assert controller_policy(env, controller="computed_torque").controller.name == (
        "computed_torque"
    )
    with pytest.raises(MobmanInputError, match="takes a mobman controller or a mobman env"):
        controller_policy(object())


_RANDOMIZE = {
    "plant.actual.m0": {"dist": "uniform", "low": 0.8, "high": 1.2, "relative": "factor"},
    "plant.actual.varying.I2.mean": {
        "dist": "uniform",
        "low": 0.8,
        "high": 1.2,
        "relative": "factor",
    },
    "disturbance.amplitude.theta2": {"dist": "uniform", "low": 0.0, "high": 3.0},
    "initial.x": {"dist": "uniform", "low": -0.1, "high": 0.1, "relative": "offset"},
}


#: the compiled step and NumPy's agree to rounding: a few ulps per step, grown by the
#: closed loop over tens of steps
_ROUNDING = 1e-11


def _compare_vector_envs(num_envs, nsteps, *, backend="auto", reset_at=None, **kwargs):
    """Step mobman's vector env and Gymnasium's SyncVectorEnv of single envs with the same
    seeds and actions; return the number of episode ends seen (autoresets)."""
    fast = gym.make_vec(
        ENV_ID,
        num_envs=num_envs,
        vectorization_mode="vector_entry_point",
        backend=backend,
        **kwargs,
    )
    sync = gym.make_vec(ENV_ID, num_envs=num_envs, vectorization_mode="sync", **kwargs)
    assert type(fast).__name__ == "PaperTrackingVectorEnv"
    assert isinstance(sync, gym.vector.SyncVectorEnv)
    o1, i1 = fast.reset(seed=5)
    o2, i2 = sync.reset(seed=5)
    np.testing.assert_array_equal(o1, o2)
    for name in kwargs.get("randomize", {}):
        np.testing.assert_array_equal(i1["sample_values"][name], i2["sample_values"][name])
    rng = np.random.default_rng(0)
    high = fast.single_action_space.high
    ends = 0
    for k in range(nsteps):
        a = rng.uniform(-1.2 * high, 1.2 * high, (num_envs, 4))  # some clipped
        if reset_at is not None and k == reset_at:
            mask = np.zeros(num_envs, dtype=bool)
            mask[num_envs // 2] = True
            r1 = fast.reset(options={"reset_mask": mask})
            r2 = sync.reset(options={"reset_mask": mask.copy()})
            np.testing.assert_allclose(r1[0], r2[0], rtol=_ROUNDING, atol=_ROUNDING)
        obs1, rew1, term1, trunc1, info1 = fast.step(a)
        obs2, rew2, term2, trunc2, info2 = sync.step(a)
        np.testing.assert_allclose(obs1, obs2, rtol=_ROUNDING, atol=_ROUNDING)
        np.testing.assert_allclose(rew1, rew2, rtol=_ROUNDING, atol=_ROUNDING)
        np.testing.assert_array_equal(term1, term2)
        np.testing.assert_array_equal(trunc1, trunc2)
        np.testing.assert_array_equal(info1["_t"], info2["_t"])
        np.testing.assert_allclose(info1["t"][info1["_t"]], info2["t"][info2["_t"]], rtol=1e-15)
        ends += int(np.sum(term1 | trunc1))
    fast.close()
    sync.close()
    return ends


def test_vector_env_matches_64_single_envs():
    """Oracle: Gymnasium's SyncVectorEnv of 64 single environments (``make_vec(...,
    vectorization_mode="sync")``) with the same seeds (``s + i``) and actions: the same
    observations and rewards (to rounding: the compiled step's sums against NumPy's), the
    same terminations (|C_r - C| beyond 1.45 m), truncations (20 steps) and
    next-step autoresets, and a partial reset of one env (``reset_mask``)."""
    ends = _compare_vector_envs(
        64, 45, reset_at=10, time_limit_s=0.2, max_xy_error_m=1.45, randomize=_RANDOMIZE
    )
    assert ends > 64  # every env truncated once at least, some terminated


def test_vector_env_numpy_path_and_same_step_autoreset():
    """The NumPy fallback (each episode's own plant step) against the same oracle, and the
    SAME_STEP mode: the ended episode's last observation in ``final_obs``, its first
    observation returned at once, as SyncVectorEnv does."""
    assert (
        _compare_vector_envs(4, 12, backend="numpy", time_limit_s=0.05, randomize=_RANDOMIZE) == 8
    )
    mode = gym.vector.AutoresetMode.SAME_STEP
    fast = gym.make_vec(ENV_ID, num_envs=3, time_limit_s=0.03, autoreset_mode=mode)
    sync = gym.make_vec(
        ENV_ID,
        vectorization_mode="sync",
        vector_kwargs={"autoreset_mode": mode},
        num_envs=3,
        time_limit_s=0.03,
    )
    assert fast.metadata["autoreset_mode"] == mode
    fast.reset(seed=1)
    sync.reset(seed=1)
    for _ in range(3):
        a = np.full((3, 4), 50.0)
        r1, r2 = fast.step(a), sync.step(a)
    np.testing.assert_allclose(r1[0], r2[0], rtol=1e-12, atol=1e-12)
    assert r1[3].all() and r2[3].all()
    for i in range(3):
        np.testing.assert_allclose(
            r1[4]["final_obs"][i], r2[4]["final_obs"][i], rtol=1e-12, atol=1e-12
        )


def test_make_vec_default_is_the_vector_entry_point():
    env = gym.make_vec(ENV_ID, num_envs=2, time_limit_s=0.1)
    assert isinstance(env.unwrapped, mobman.envs.vector.PaperTrackingVectorEnv)
    assert env.metadata["autoreset_mode"] == gym.vector.AutoresetMode.NEXT_STEP
    assert env.observation_space.shape == (2, len(OBS_LABELS))
    assert env.action_space.shape == (2, 4)
    with pytest.raises(MobmanInputError, match=r"step\(\) called before reset\(\)"):
        env.step(np.zeros((2, 4)))
    with pytest.raises(MobmanInputError, match="num_envs must be a whole number >= 1"):
        mobman.envs.vector.PaperTrackingVectorEnv(0)
