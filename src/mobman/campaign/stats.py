"""Statistics for campaign reports, each a closed form with its reference.

* :func:`wilson_interval` — Wilson (1927) score interval of a binomial proportion
  (Newcombe 1998, method 3; Agresti & Coull 1998);
* :func:`cvar` — conditional value at risk of the worst ``alpha`` fraction of an
  empirical distribution (Rockafellar & Uryasev 2002: the mean of the upper ``alpha``
  tail, the boundary sample weighted by its fraction);
* :func:`spearman_ci` — Spearman's rank correlation with the Fisher-z interval using the
  variance ``1.06 / (n - 3)`` of Fieller, Hartley & Pearson (1957);
* :func:`paired_difference` — paired differences between two controllers on the same
  samples: mean with a Student-t interval, median, the share where the first is lower
  (Wilson interval), Wilcoxon's signed-rank test;
* :func:`sobol_indices` — first-order and total Sobol' indices (SALib, Saltelli 2002 /
  Jansen 1999 estimators) with bootstrap intervals.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy import stats

from mobman.errors import MissingExtraError

FloatArray = npt.NDArray[np.float64]


def _salib():
    """Return the ``SALib`` module (its Sobol' sampler and analyser loaded), or an install hint.

    Raises
    ------
    MissingExtraError
        SALib is not installed (the ``campaign`` extra).
    """
    try:
        import SALib
        import SALib.analyze.sobol
        import SALib.sample.sobol
    except ImportError:
        raise MissingExtraError("SALib", "campaign",
                                "Saltelli designs and Sobol' indices") from None
    return SALib


def z_value(confidence: float = 0.95) -> float:
    """Two-sided standard-normal quantile ``z`` with ``P(|Z| <= z) = confidence``.

    Parameters
    ----------
    confidence : float, optional
        Coverage in (0, 1); default 0.95.

    Returns
    -------
    float
        ``Phi^-1(0.5 + confidence / 2)`` (1.959964 for 95 %).
    """
    return float(stats.norm.ppf(0.5 + confidence / 2.0))


def wilson_interval(k: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """Wilson score interval for ``k`` successes in ``n`` trials::

        (p + z^2/2n -/+ z sqrt(p(1-p)/n + z^2/4n^2)) / (1 + z^2/n),   p = k/n

    Parameters
    ----------
    k : int
        Successes (here: failed samples), ``0 <= k <= n``.
    n : int
        Trials.
    confidence : float, optional
        Coverage; default 0.95.

    Returns
    -------
    tuple of float
        ``(low, high)`` clipped to [0, 1]; ``(nan, nan)`` for ``n = 0``.

    Raises
    ------
    ValueError
        ``k`` outside [0, n].
    """
    if n <= 0:
        return math.nan, math.nan
    if not 0 <= k <= n:
        raise ValueError(f"k must be in [0, n], got k = {k}, n = {n}")
    z = z_value(confidence)
    p = k / n
    denom = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return max(0.0, centre - half), min(1.0, centre + half)


def cvar(x: FloatArray, alpha: float = 0.05) -> float:
    """Mean of the worst (largest) ``alpha`` fraction of ``x``: with ``k = alpha n`` the
    ``floor(k)`` largest values count fully and the next one with weight ``k - floor(k)``,
    so ``cvar`` is the expectation of the upper ``alpha`` tail of the empirical
    distribution (for ``alpha n < 1`` it is the maximum). NaNs are ignored.

    Parameters
    ----------
    x : numpy.ndarray, shape (n,)
        Samples of a loss (larger is worse).
    alpha : float, optional
        Tail fraction in (0, 1]; default 0.05.

    Returns
    -------
    float
        The tail mean; NaN when no value is finite.

    Raises
    ------
    ValueError
        ``alpha`` outside (0, 1].
    """
    x = np.asarray(x, dtype=float)
    x = np.sort(x[np.isfinite(x)])[::-1]
    n = x.size
    if n == 0:
        return math.nan
    if not 0 < alpha <= 1:
        raise ValueError(f"alpha must be in (0, 1], got {alpha}")
    k = alpha * n
    if k <= 1.0:
        return float(x[0])
    m = math.floor(k)
    total = float(np.sum(x[:m]))
    if m < n and k > m:
        total += (k - m) * float(x[m])
    return total / k


def describe(x: FloatArray, alpha: float = 0.05) -> dict[str, float]:
    """Summary statistics of the finite values of ``x``.

    Parameters
    ----------
    x : numpy.ndarray, shape (n,)
        One metric over the samples (NaN for failed samples).
    alpha : float, optional
        Tail fraction of the CVaR; default 0.05.

    Returns
    -------
    dict of str to float
        ``n``, ``mean``, ``std`` (ddof 1; NaN for one value), ``median``, ``p95`` (linear
        interpolation), ``worst`` (the maximum) and ``cvar``; NaN (and ``n = 0``) when no
        value is finite.
    """
    x = np.asarray(x, dtype=float)
    x = x[np.isfinite(x)]
    if x.size == 0:
        return {"n": 0, "mean": math.nan, "std": math.nan, "median": math.nan, "p95": math.nan,
                "worst": math.nan, "cvar": math.nan}
    return {
        "n": int(x.size), "mean": float(np.mean(x)),
        "std": float(np.std(x, ddof=1)) if x.size > 1 else math.nan,
        "median": float(np.median(x)), "p95": float(np.percentile(x, 95)),
        "worst": float(np.max(x)), "cvar": cvar(x, alpha),
    }


def ecdf(x: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Empirical distribution function of the finite values of ``x``.

    Parameters
    ----------
    x : numpy.ndarray, shape (n,)
        Samples.

    Returns
    -------
    tuple of numpy.ndarray
        Sorted finite values ``x_(i)`` and ``F(x_(i)) = i / m`` (``m`` finite values).
    """
    x = np.sort(np.asarray(x, dtype=float)[np.isfinite(x)])
    return x, np.arange(1, x.size + 1) / max(x.size, 1)


@dataclass(frozen=True)
class Correlation:
    """A rank correlation with its interval (:func:`spearman_ci`).

    Parameters
    ----------
    rho : float
        Spearman's rho.
    lo, hi : float
        The interval's limits.
    n : int
        Pairs used.
    """

    rho: float
    lo: float
    hi: float
    n: int


def spearman_ci(x: FloatArray, y: FloatArray, confidence: float = 0.95) -> Correlation:
    """Spearman's rho on the pairs where both are finite, with the interval
    ``tanh(atanh(rho) -/+ z sqrt(1.06 / (n - 3)))`` (Fieller, Hartley & Pearson 1957).

    Parameters
    ----------
    x, y : numpy.ndarray, shape (n,)
        Paired values (an input and an output); a pair with a NaN is left out.
    confidence : float, optional
        Coverage; default 0.95.

    Returns
    -------
    Correlation
        NaN rho and limits for fewer than 4 pairs or a constant side.
    """
    x, y = np.asarray(x, float), np.asarray(y, float)
    ok = np.isfinite(x) & np.isfinite(y)
    n = int(ok.sum())
    if n < 4 or np.ptp(x[ok]) == 0 or np.ptp(y[ok]) == 0:
        return Correlation(math.nan, math.nan, math.nan, n)
    rho = float(stats.spearmanr(x[ok], y[ok]).statistic)
    r = min(max(rho, -0.999999999), 0.999999999)
    half = z_value(confidence) * math.sqrt(1.06 / (n - 3))
    zr = math.atanh(r)
    return Correlation(rho, math.tanh(zr - half), math.tanh(zr + half), n)


@dataclass(frozen=True)
class PairedDifference:
    """``a - b`` on the samples where both succeeded (:func:`paired_difference`).

    Parameters
    ----------
    n : int
        Pairs.
    mean, lo, hi : float
        Mean difference and its Student-t interval.
    median : float
        Median difference.
    share_a_lower, share_lo, share_hi : float
        Share of pairs with ``a < b`` and its Wilson interval.
    wilcoxon_p : float
        Two-sided p-value of Wilcoxon's signed-rank test (1 when every difference is 0).
    """

    n: int
    mean: float
    lo: float
    hi: float
    median: float
    share_a_lower: float
    share_lo: float
    share_hi: float
    wilcoxon_p: float


def paired_difference(a: FloatArray, b: FloatArray, confidence: float = 0.95) -> PairedDifference:
    """Compare two controllers on the same samples.

    Parameters
    ----------
    a, b : numpy.ndarray, shape (n,)
        One metric of configs A and B per sample (NaN where a run failed).
    confidence : float, optional
        Coverage of the intervals; default 0.95.

    Returns
    -------
    PairedDifference
        Over the samples where both are finite; NaN fields when there are none.
    """
    a, b = np.asarray(a, float), np.asarray(b, float)
    ok = np.isfinite(a) & np.isfinite(b)
    d = a[ok] - b[ok]
    n = d.size
    if n == 0:
        return PairedDifference(0, *([math.nan] * 8))
    mean = float(d.mean())
    if n > 1:
        se = float(d.std(ddof=1)) / math.sqrt(n)
        t = float(stats.t.ppf(0.5 + confidence / 2, n - 1))
        lo, hi = mean - t * se, mean + t * se
    else:
        lo = hi = math.nan
    lower = int(np.sum(d < 0))
    slo, shi = wilson_interval(lower, n, confidence)
    try:
        p = float(stats.wilcoxon(d).pvalue) if n >= 1 and np.any(d != 0) else 1.0
    except ValueError:
        p = math.nan
    return PairedDifference(n, mean, lo, hi, float(np.median(d)), lower / n, slo, shi, p)


@dataclass(frozen=True)
class SobolIndices:
    """First-order and total Sobol' indices with their bootstrap half-widths.

    Parameters
    ----------
    names : tuple of str
        The inputs.
    S1, S1_conf : numpy.ndarray, shape (d,)
        First-order indices and the half-widths of their intervals.
    ST, ST_conf : numpy.ndarray, shape (d,)
        Total indices and half-widths.
    """

    names: tuple[str, ...]
    S1: FloatArray
    S1_conf: FloatArray
    ST: FloatArray
    ST_conf: FloatArray


def sobol_indices(names: list[str], y: FloatArray, *, second_order: bool = False, seed: int = 0,
                  confidence: float = 0.95) -> SobolIndices:
    """Sobol' indices of ``y`` (in Saltelli-design order, ``N (d + 2)`` values) on the
    inputs ``names``; the design's bounds do not enter the estimators, only its order.

    Parameters
    ----------
    names : list of str
        The ``d`` inputs, in the design's column order.
    y : numpy.ndarray, shape (N (d + 2),) or (N (2 d + 2),)
        The output, in the Saltelli design's row order (the second with
        ``second_order``).
    second_order : bool, optional
        Whether the design has the second-order rows.
    seed : int, optional
        Seed of the bootstrap.
    confidence : float, optional
        Coverage of the bootstrap intervals; default 0.95.

    Returns
    -------
    SobolIndices
        The indices.

    Raises
    ------
    MissingExtraError
        SALib is not installed.
    """
    salib = _salib()
    d = len(names)
    problem = {"num_vars": d, "names": list(names), "bounds": [[0.0, 1.0]] * d}
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = salib.analyze.sobol.analyze(problem, np.asarray(y, dtype=float),
                                          calc_second_order=second_order, conf_level=confidence,
                                          seed=seed, print_to_console=False)
    return SobolIndices(tuple(names), np.asarray(res["S1"]), np.asarray(res["S1_conf"]),
                        np.asarray(res["ST"]), np.asarray(res["ST_conf"]))
