"""Campaign specs: every bad case is rejected before anything runs, with one line that
names the dotted field (oracle: the expected message text); designs and seeds against
their definitions."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats as sps
from test_campaign_support import SMALL, write_spec

from mobman.campaign import example_spec, load_campaign
from mobman.campaign.design import make_design, sample_seeds
from mobman.errors import MobmanInputError

BASE = SMALL.format(samples=8, horizon=0.5)


def _load(tmp_path, text: str):
    p = tmp_path / "bad.toml"
    p.write_text(text)
    return load_campaign(p)


def _replace(old: str, new: str) -> str:
    assert old in BASE, old
    return BASE.replace(old, new, 1)


BAD = [
    ("unknown top-level key", "sampels = 3\n" + BASE, "unknown key 'sampels'"),
    (
        "bool where a number belongs",
        _replace("low = 0.8", "low = true"),
        "distributions.plant.actual.m0.low: must be a number, got True",
    ),
    (
        "string where a number belongs",
        _replace("high = 1.2", 'high = "1.2"'),
        "distributions.plant.actual.m0.high: must be a number, got '1.2'",
    ),
    (
        "string sample count",
        _replace("samples = 8", 'samples = "8"'),
        "samples: must be a whole number, got '8'",
    ),
    (
        "float sample count",
        _replace("samples = 8", "samples = 8.5"),
        "samples: must be a whole number, got 8.5",
    ),
    (
        "zero samples",
        _replace("samples = 8", "samples = 0"),
        "samples: Input should be greater than or equal to 1",
    ),
    (
        "unknown distribution",
        _replace('dist = "loguniform"', 'dist = "gamma"'),
        (
            "distributions.plant.actual.I1.dist: must be one of 'uniform', 'normal', "
            "'truncnormal', 'loguniform', got 'gamma'"
        ),
    ),
    (
        "missing dist",
        BASE + '\n[distributions."plant.actual.m1"]\nlow = 1.0\nhigh = 2.0\n',
        "distributions.plant.actual.m1.dist: required",
    ),
    (
        "unknown key in a distribution",
        _replace("low = 0.8", "lo = 0.8"),
        "unknown key 'distributions.plant.actual.m0.lo'",
    ),
    (
        "high below low",
        _replace("high = 1.2", "high = 0.7"),
        "distributions: plant.actual.m0: high must be > low, got low = 0.8, high = 0.7",
    ),
    (
        "loguniform at zero",
        _replace("low = 0.5\nhigh = 2.0", "low = 0.0\nhigh = 2.0"),
        "distributions: plant.actual.I1: low must be > 0, got 0.0",
    ),
    (
        "unknown target",
        BASE + '\n[distributions."plant.actual.mass"]\ndist = "uniform"\nlow = 1.0\nhigh = 2.0\n',
        "distributions.plant.actual.mass: unknown target",
    ),
    (
        "constant of a time-varying parameter",
        BASE + '\n[set]\n"plant.actual.I2" = 1.0\n',
        (
            "set.plant.actual.I2: I2 varies in time in the base scenario; "
            "target plant.actual.varying.I2.mean instead"
        ),
    ),
    (
        "a normal mass can be negative",
        BASE + '\n[distributions."plant.actual.m1"]\ndist = "normal"\nmean = 8.0\nstd = 1.0\n',
        "distributions.plant.actual.m1: can give -inf, below the smallest admissible value (>= 0)",
    ),
    (
        "a wheel radius of zero",
        BASE + '\n[distributions."plant.actual.r"]\ndist = "uniform"\nlow = 0.0\nhigh = 0.2\n',
        "distributions.plant.actual.r: can give 0, below the smallest admissible value (> 0)",
    ),
    (
        "nominal for a disturbance",
        BASE + '\n[distributions."disturbance.amplitude.x"]\ndist = "uniform"\nlow = 0.5\n'
        'high = 1.5\nrelative = "factor"\nabout = "nominal"\n',
        "distributions.disturbance.amplitude.x.about: 'nominal' applies to plant.actual.<param>",
    ),
    (
        "family target without its table",
        BASE
        + '\n[distributions."disturbance.noise.std.x"]\ndist = "uniform"\nlow = 0.0\nhigh = 1.0\n',
        "distributions.disturbance.noise.std.x: needs a [disturbance.noise] table",
    ),
    (
        "radius of a line",
        BASE + '\n[distributions."reference.radius"]\ndist = "uniform"\nlow = 1.0\nhigh = 2.0\n',
        "distributions.reference.radius: the 'line' reference family has no 'radius'",
    ),
    (
        "unknown controller",
        _replace('controllers = ["computed_torque", "robust_adaptive"]', 'controllers = ["pid"]'),
        "controllers: unknown controller 'pid'",
    ),
    (
        "grid of a controller not compared",
        BASE + "\n[grid.robust]\nk1 = [5.0]\n",
        "grid.robust: not one of the campaign's controllers",
    ),
    (
        "grid gain not positive definite",
        _replace(
            "kappa2 = [[100.0, 100.0], [150.0, 150.0]]", "kappa2 = [[100.0, 100.0], [-1.0, 150.0]]"
        ),
        "grid.robust_adaptive.kappa2[1]: must be positive definite",
    ),
    (
        "grid gain of the wrong type",
        _replace("kappa2 = [[100.0, 100.0], [150.0, 150.0]]", 'kappa2 = [[100.0, "a"]]'),
        "grid.robust_adaptive.kappa2[0]: must be a number, got 'a'",
    ),
    ("unknown gain", BASE + "\n[gains]\nkappa3 = 1.0\n", "gains.kappa3: unknown gain"),
    (
        "horizon not a whole number of periods",
        _replace("horizon_s = 0.5", "horizon_s = 0.015"),
        "horizon_s must be a whole multiple of the control period 0.01 s, got 0.015",
    ),
    (
        "unknown variant",
        _replace('variant = "inertia_floor"', 'variant = "nope"'),
        "variant must be one of",
    ),
    (
        "both fixed and sampled",
        BASE + '\n[set]\n"plant.actual.m0" = 50.0\n',
        "plant.actual.m0 is both in set and in distributions",
    ),
    (
        "a quasi-random design needs inputs",
        'samples = 4\ndesign = "sobol"\n',
        "design = 'sobol' needs at least one entry in distributions",
    ),
    (
        "unknown design",
        _replace("seed = 7", 'seed = 7\ndesign = "grid"'),
        "design: Input should be 'random', 'latin_hypercube', 'sobol' or 'saltelli', got 'grid'",
    ),
    (
        "base file missing",
        _replace('name = "small"', 'name = "small"\nbase = "nowhere.toml"'),
        "base: scenario file",
    ),
    (
        "a sampled value the model rejects",
        BASE + '\n[distributions."plant.actual.varying.I0.amplitude"]\n'
        'dist = "uniform"\nlow = 1.0\nhigh = 3.0\n',
        "sampled values: varying.I0 (platform yaw inertia) goes below zero",
    ),
]


@pytest.mark.parametrize("text, message", [b[1:] for b in BAD], ids=[b[0] for b in BAD])
def test_bad_spec_is_rejected_with_one_line_naming_the_field(tmp_path, text, message):
    """Oracle: the message text; the error is one line and starts with the file name."""
    with pytest.raises(MobmanInputError) as exc:
        _load(tmp_path, text)
    msg = str(exc.value)
    assert message in msg
    assert "\n" not in msg
    assert msg.startswith(str(tmp_path / "bad.toml"))


def test_bad_spec_exits_2_with_one_line_before_anything_runs(tmp_path):
    """Oracle: the CLI convention (exit 2, one stderr line) and no output folder created."""
    from mobman.commands.campaign import main

    p = tmp_path / "bad.toml"
    p.write_text(_replace("low = 0.8", "low = true"))
    import contextlib
    import io

    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        code = main(["campaign", "run", str(p), "--out", str(tmp_path / "out")])
    assert code == 2
    assert err.getvalue().count("\n") == 1 and "must be a number, got True" in err.getvalue()
    assert not (tmp_path / "out").exists()


def test_per_sample_seeds_come_from_seedsequence_spawn():
    """Oracle: the definition, ``SeedSequence(root).spawn(n)[i].generate_state(1, uint64)[0]``."""
    seeds = sample_seeds(123, 5)
    expect = [
        np.random.SeedSequence(123).spawn(5)[i].generate_state(1, np.uint64)[0] for i in range(5)
    ]
    assert seeds.tolist() == [int(e) for e in expect]
    assert len(set(sample_seeds(123, 1000).tolist())) == 1000


def test_random_design_sample_does_not_depend_on_the_sample_count(tmp_path):
    """Oracle: a random-design sample is a function of its own seed only, so the first
    rows of a 16-sample campaign are the rows of a 5-sample one."""
    a = make_design(load_campaign(write_spec(tmp_path, samples=5, name="a.toml")))
    b = make_design(load_campaign(write_spec(tmp_path, samples=16, name="b.toml")))
    assert np.array_equal(a.values, b.values[:5]) and np.array_equal(a.seed, b.seed[:5])


def test_distributions_and_relative_values_follow_their_inverse_cdf(tmp_path):
    """Oracle: scipy.stats CDFs. The sampled values pushed through the distribution's CDF
    must be the design's unit points, and factor/offset apply to the base value
    (m0 = 50 kg in Table 1's actual column, x(0) = 3 m)."""
    from mobman.campaign.design import unit_design

    spec = load_campaign(write_spec(tmp_path, samples=200))
    d = make_design(spec)
    u = unit_design(spec, d.seed)
    col = {t: d.values[:, j] for j, t in enumerate(spec.targets)}
    j = {t: i for i, t in enumerate(spec.targets)}
    assert np.allclose(
        (col["plant.actual.m0"] / 50.0 - 0.8) / 0.4, u[:, j["plant.actual.m0"]], atol=1e-12
    )
    assert np.allclose(
        sps.loguniform(0.5, 2.0).cdf(col["plant.actual.I1"]), u[:, j["plant.actual.I1"]], atol=1e-12
    )
    tn = sps.truncnorm((0.8 - 0.9) / 0.05, (1.0 - 0.9) / 0.05, loc=0.9, scale=0.05)
    assert np.allclose(
        tn.cdf(col["plant.actual.floors.I2"]), u[:, j["plant.actual.floors.I2"]], atol=1e-9
    )
    assert np.allclose(sps.norm(3.0, 0.2).cdf(col["initial.x"]), u[:, j["initial.x"]], atol=1e-12)
    assert col["plant.actual.floors.I2"].min() >= 0.8 and col["plant.actual.floors.I2"].max() <= 1.0


@pytest.mark.parametrize("design", ["latin_hypercube", "sobol"])
def test_quasi_random_designs_are_stratified(tmp_path, design):
    """Oracle: a Latin hypercube puts exactly one point in each of the n strata of every
    axis; a scrambled Sobol' set of 2^k points too (it is a (0, k, d)-net in base 2 for
    one axis)."""
    text = (
        write_spec(tmp_path, samples=16, name="x.toml")
        .read_text()
        .replace("seed = 7", f'seed = 7\ndesign = "{design}"')
    )
    (tmp_path / "x.toml").write_text(text)
    spec = load_campaign(tmp_path / "x.toml")
    from mobman.campaign.design import unit_design

    u = unit_design(spec, sample_seeds(7, 16))
    for k in range(u.shape[1]):
        assert sorted(np.floor(u[:, k] * 16).astype(int).tolist()) == list(range(16))


def test_saltelli_design_has_n_times_d_plus_2_rows(tmp_path):
    """Oracle: Saltelli's scheme, N (d + 2) rows without second-order terms."""
    text = (
        write_spec(tmp_path, samples=8)
        .read_text()
        .replace("seed = 7", 'seed = 7\ndesign = "saltelli"')
    )
    (tmp_path / "s.toml").write_text(text)
    spec = load_campaign(tmp_path / "s.toml")
    assert spec.nrows_per_config == 8 * (len(spec.targets) + 2)
    assert len(make_design(spec)) == spec.nrows_per_config


def test_gain_grid_gives_one_config_per_combination(tmp_path):
    """Oracle: the Cartesian product (2 x 3 = 6 robust-adaptive configs + 1 computed torque)."""
    text = (
        write_spec(tmp_path)
        .read_text()
        .replace(
            "kappa2 = [[100.0, 100.0], [150.0, 150.0]]",
            "kappa2 = [[100.0, 100.0], [150.0, 150.0]]\nk1 = [5.0, 10.0, 20.0]",
        )
    )
    (tmp_path / "g.toml").write_text(text)
    spec = load_campaign(tmp_path / "g.toml")
    assert [c.controller for c in spec.configs] == ["computed_torque"] + ["robust_adaptive"] * 6
    assert spec.configs[1].label == "robust_adaptive[kappa2=100, k1=5]"
    assert {(c.gains["kappa2"][0], c.gains["k1"]) for c in spec.configs[1:]} == {
        (a, b) for a in (100.0, 150.0) for b in (5.0, 10.0, 20.0)
    }


def test_packaged_example_spec_is_valid():
    """Oracle: Table 1's actual column as the centre of each distribution (m0 = 50 kg)."""
    spec = load_campaign(example_spec())
    assert spec.controllers == ["computed_torque", "robust", "robust_adaptive"]
    assert spec.model.samples >= 1000
    assert math.isclose(spec.reference_value("plant.actual.m0"), 50.0)


def _plugin_base(tmp_path, module="marker_plugin"):
    """A base scenario (the paper's) that imports a plug-in beside it; the plug-in leaves
    a file behind when it runs (its text names the folder: a plug-in already loaded in
    this process is not run again)."""
    from importlib import resources

    text = resources.files("mobman.scenarios").joinpath("peng2014.toml").read_text()
    (tmp_path / "base.toml").write_text(f'imports = ["{module}"]\n' + text)
    (tmp_path / f"{module}.py").write_text(
        f"# {tmp_path}\nfrom pathlib import Path\nPath(__file__).with_name('ran').write_text('x')\n"
    )
    return tmp_path / "ran"


def test_a_base_scenario_runs_no_code_unless_allowed(tmp_path):
    """Oracle: the plug-in's marker file. Refused in one line naming the opt-in; with
    ``allow_imports=True`` the plug-in runs from its own file beside the base scenario."""
    ran = _plugin_base(tmp_path)
    p = tmp_path / "c.toml"
    p.write_text('samples = 1\nhorizon_s = 0.1\nbase = "base.toml"\n')
    with pytest.raises(MobmanInputError, match="allow-imports") as exc:
        load_campaign(p)
    assert "\n" not in str(exc.value) and not ran.exists()
    spec = load_campaign(p, allow_imports=True)
    assert ran.exists() and [pl.module for pl in spec.scenario.plugins] == ["marker_plugin"]
