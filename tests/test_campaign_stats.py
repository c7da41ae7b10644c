"""Campaign statistics against closed forms and published values."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mobman.campaign import load_campaign, stats
from mobman.campaign.design import make_design


@pytest.mark.parametrize("k, n, lo, hi", [
    (81, 263, 0.2553, 0.3662),
    (15, 148, 0.0624, 0.1605),
    (0, 20, 0.0, 0.1611),
    (1, 29, 0.0061, 0.1718),
])
def test_wilson_interval_against_newcombe_1998(k, n, lo, hi):
    """Oracle: Newcombe (1998), Stat. Med. 17:857, Table I, method 3 (Wilson score),
    four decimals."""
    a, b = stats.wilson_interval(k, n)
    assert round(a, 4) == lo and round(b, 4) == hi


def test_wilson_interval_closed_form_for_zero_successes():
    """Oracle: for k = 0 the upper limit is z^2 / (n + z^2) exactly."""
    z = 1.959963984540054
    assert math.isclose(stats.wilson_interval(0, 10)[1], z * z / (10 + z * z), rel_tol=1e-12)
    assert math.isnan(stats.wilson_interval(0, 0)[0])


def test_cvar_of_known_samples():
    """Oracle: hand computation. 1..100 at 5 %: mean of 96..100 = 98; 1..10 at 25 %:
    k = 2.5 -> (10 + 9 + 0.5 * 8) / 2.5 = 9.2; alpha n < 1 gives the maximum; NaN ignored."""
    assert stats.cvar(np.arange(1, 101), 0.05) == 98.0
    assert math.isclose(stats.cvar(np.arange(1, 11), 0.25), 9.2)
    assert stats.cvar(np.array([3.0, 1.0, 2.0]), 0.05) == 3.0
    assert stats.cvar(np.array([1.0, np.nan, 5.0, 2.0, 4.0, 3.0]), 0.4) == 4.5


def test_describe_matches_numpy_definitions():
    """Oracle: numpy's mean, std (ddof 1), median and linear-interpolated 95th percentile
    of 0..100 (= 95), worst = max."""
    d = stats.describe(np.arange(0.0, 101.0))
    assert d["mean"] == 50.0 and d["median"] == 50.0 and d["p95"] == 95.0 and d["worst"] == 100.0
    assert math.isclose(d["std"], np.std(np.arange(101.0), ddof=1))


def test_spearman_against_the_rank_formula_and_fisher_interval():
    """Oracle: without ties rho = 1 - 6 sum d^2 / (n (n^2 - 1)); the interval is
    tanh(atanh(rho) -/+ 1.96 sqrt(1.06 / (n - 3))) (Fieller, Hartley & Pearson 1957)."""
    rng = np.random.default_rng(0)
    x = rng.permutation(30).astype(float)
    y = x + rng.normal(0, 8, 30)
    r = stats.spearman_ci(x, y)
    rx, ry = np.argsort(np.argsort(x)), np.argsort(np.argsort(y))
    rho = 1 - 6 * np.sum((rx - ry) ** 2) / (30 * (30**2 - 1))
    assert math.isclose(r.rho, rho, rel_tol=1e-12)
    half = 1.959963984540054 * math.sqrt(1.06 / 27)
    assert math.isclose(r.lo, math.tanh(math.atanh(rho) - half), rel_tol=1e-9)
    assert math.isclose(r.hi, math.tanh(math.atanh(rho) + half), rel_tol=1e-9)


def test_paired_difference_of_a_constant_shift():
    """Oracle: a = b - 1 exactly gives mean = median = -1 with a zero-width interval, and a
    lower on every sample (Wilson upper bound 1)."""
    b = np.linspace(1.0, 3.0, 20)
    p = stats.paired_difference(b - 1.0, b)
    assert p.n == 20 and math.isclose(p.mean, -1.0) and math.isclose(p.median, -1.0)
    assert math.isclose(p.lo, -1.0, abs_tol=1e-12) and math.isclose(p.hi, -1.0, abs_tol=1e-12)
    assert p.share_a_lower == 1.0 and p.share_hi == 1.0
    assert p.wilcoxon_p < 1e-4


def test_sobol_indices_of_the_ishigami_function(tmp_path):
    """Oracle: the Ishigami function's analytic indices (a = 7, b = 0.1; Ishigami & Homma
    1990, Sobol' & Levitan 1999): S1 = [0.3139, 0.4424, 0], ST = [0.5576, 0.4424, 0.2437],
    through the campaign's own Saltelli design (three uniform inputs on [-pi, pi])."""
    text = "\n".join([
        'samples = 1024', 'design = "saltelli"', 'seed = 3', 'horizon_s = 0.5',
        *[f'[distributions."initial.{t}"]\ndist = "uniform"\n'
          'low = -3.141592653589793\nhigh = 3.141592653589793' for t in ("theta1", "theta2", "v")],
    ])
    (tmp_path / "ishigami.toml").write_text(text + "\n")
    spec = load_campaign(tmp_path / "ishigami.toml")
    d = make_design(spec)
    x1, x2, x3 = d.values.T
    y = np.sin(x1) + 7.0 * np.sin(x2) ** 2 + 0.1 * x3**4 * np.sin(x1)
    si = stats.sobol_indices(list(spec.targets), y)
    assert np.allclose(si.S1, [0.3139, 0.4424, 0.0], atol=0.04)
    assert np.allclose(si.ST, [0.5576, 0.4424, 0.2437], atol=0.04)


def test_ecdf_steps():
    """Oracle: F(x_(i)) = i / n on the sorted finite values."""
    x, f = stats.ecdf(np.array([3.0, np.nan, 1.0, 2.0]))
    assert x.tolist() == [1.0, 2.0, 3.0] and np.allclose(f, [1 / 3, 2 / 3, 1.0])

