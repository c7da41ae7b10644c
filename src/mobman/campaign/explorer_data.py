"""The numbers of the campaign explorer page, computed once in Python, drawn by the page.

Everything here is a plain value (dicts, lists, NumPy arrays) that
:mod:`mobman.campaign.explorer` packs into the page; the page only draws and filters. The
statistics are those of ``report.md``: :mod:`mobman.campaign.stats` applied to the same
rows in the same way (failed samples' metrics NaN, samples in id order per config), so a
number on the page equals the number in the report.

Outcome of a sample under a config (:data:`OUTCOMES`): ``failed`` (the plant failed before
the horizon), ``finished`` (it reached the horizon but its primary metric is above the
tracking tolerance, or NaN) and ``tracked`` (it reached the horizon with its primary metric
at or below the tolerance).
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from mobman.campaign import stats

OUTCOMES = ("failed", "finished", "tracked")
"""Outcome codes 0, 1, 2 of a sample under a config; 255 marks a row not run yet."""
NOT_RUN = 255
"""Outcome code of a sample the (partial) campaign has no row for."""
DEFAULT_TOLERANCE = {"m": 0.05, "rad": 0.05}
"""Tracking tolerance of a primary metric by unit (0.05 m, 0.05 rad = 2.9 deg)."""
ECDF_POINTS = 400
"""Most points of one drawn ECDF curve (quantiles at evenly spaced ranks, ends kept)."""

FloatArray = npt.NDArray[np.float64]


def metric_unit(name: str) -> str:
    """The unit of a metric from its name's suffix (``_m``, ``_rad``, ``_Nm``), else ``""``.

    Parameters
    ----------
    name : str
        A metric column, e.g. ``ss_link2_rms_rad``.

    Returns
    -------
    str
        ``"m"``, ``"rad"``, ``"N m"`` or ``""`` (dimensionless or unknown).
    """
    for suffix, unit in (("_Nm", "N m"), ("_rad", "rad"), ("_m", "m")):
        if name.endswith(suffix):
            return unit
    return ""


def default_tolerance(primary: str, values: FloatArray) -> float:
    """The tracking tolerance of ``primary`` when none is given.

    0.05 in SI units for a metric in m or rad (:data:`DEFAULT_TOLERANCE`); for any other
    unit the median of the completed samples, so that "tracked" is the better half.

    Parameters
    ----------
    primary : str
        The primary metric.
    values : ndarray, shape (n,)
        Its values over every config (NaN where failed).

    Returns
    -------
    float
        The tolerance.
    """
    unit = metric_unit(primary)
    if unit in DEFAULT_TOLERANCE:
        return DEFAULT_TOLERANCE[unit]
    finite = values[np.isfinite(values)]
    return float(np.median(finite)) if finite.size else math.inf


def outcome_codes(success: npt.NDArray[np.bool_], primary: FloatArray, tol: float):
    """Outcome code per row: 0 failed, 1 finished above ``tol`` (or NaN), 2 tracked.

    Parameters
    ----------
    success : ndarray of bool, shape (n,)
        Whether each row reached the horizon.
    primary : ndarray, shape (n,)
        The primary metric.
    tol : float
        The tracking tolerance (same unit).

    Returns
    -------
    ndarray of uint8, shape (n,)
        Codes indexing :data:`OUTCOMES`.
    """
    tracked = np.isfinite(primary) & (primary <= tol)
    return np.where(~success, 0, np.where(tracked, 2, 1)).astype(np.uint8)


def per_sample(nsamples: int, g, column: str, fill=np.nan, dtype=float) -> np.ndarray:
    """One config's ``column`` as an array indexed by sample id (``fill`` where no row).

    Parameters
    ----------
    nsamples : int
        Samples per config.
    g : pandas.DataFrame
        The config's rows (a ``sample`` column).
    column : str
        The column.
    fill : scalar, optional
        The value of samples without a row (a partial campaign).
    dtype : numpy dtype, optional
        The array's type.

    Returns
    -------
    ndarray, shape (nsamples,)
        The values.
    """
    out = np.full(nsamples, fill, dtype=dtype)
    out[g["sample"].to_numpy(dtype=np.int64)] = g[column].to_numpy(dtype=dtype)
    return out


def parcoords_subset(failed_any: npt.NDArray[np.bool_], cap: int, seed: int = 0):
    """The samples drawn in the parallel-coordinates plot, and the sentence saying which.

    Every sample when there are at most ``cap``; else the failed ones (failed under some
    config; a uniform random ``cap // 2`` of them if there are more) and a uniform random
    choice of the others filling up to ``cap``, so that failure clusters stay visible.

    Parameters
    ----------
    failed_any : ndarray of bool, shape (n,)
        Whether each sample failed under some config.
    cap : int
        Most lines.
    seed : int, optional
        Seed of the random choice.

    Returns
    -------
    tuple
        ``(indices, note)``: sorted sample indices (int64) and a sentence for the page.
    """
    n = failed_any.size
    if n <= cap:
        return np.arange(n), f"All {n} samples drawn."
    rng = np.random.default_rng(seed)
    bad, good = np.flatnonzero(failed_any), np.flatnonzero(~failed_any)
    nbad = min(bad.size, cap // 2)
    pick_bad = rng.choice(bad, nbad, replace=False) if nbad < bad.size else bad
    pick_good = rng.choice(good, min(good.size, cap - nbad), replace=False)
    idx = np.sort(np.concatenate([pick_bad, pick_good]))
    note = (f"{idx.size} of {n} samples drawn (sampled for speed): {nbad} of the {bad.size} "
            f"samples that failed under some config and a uniform random {pick_good.size} of the "
            f"{good.size} others (seed {seed}); the failure map and every statistic use all "
            f"{n} samples.")
    return idx, note


def ecdf_curve(x: FloatArray, points: int = ECDF_POINTS) -> tuple[FloatArray, FloatArray]:
    """:func:`mobman.campaign.stats.ecdf` decimated to at most ``points`` steps.

    Parameters
    ----------
    x : ndarray, shape (n,)
        Values (NaN ignored).
    points : int, optional
        Most points kept (the first and the last always).

    Returns
    -------
    tuple of ndarray
        ``(x, F)`` at evenly spaced ranks.
    """
    xs, f = stats.ecdf(x)
    if xs.size > points:
        keep = np.unique(np.linspace(0, xs.size - 1, points).round().astype(int))
        xs, f = xs[keep], f[keep]
    return xs, f


def box_stats(d: FloatArray) -> dict[str, float]:
    """Tukey box of ``d`` (quartiles, whiskers at the furthest point within 1.5 IQR).

    The box matplotlib's ``boxplot`` draws by default, so the page and ``paired.png``
    agree on what a box means.

    Parameters
    ----------
    d : ndarray, shape (n,)
        Finite values.

    Returns
    -------
    dict
        ``q1, median, q3, lowerfence, upperfence, mean`` (NaN for no values).
    """
    if d.size == 0:
        return dict.fromkeys(("q1", "median", "q3", "lowerfence", "upperfence", "mean"), math.nan)
    q1, med, q3 = np.percentile(d, [25, 50, 75])
    iqr = q3 - q1
    inside = d[(d >= q1 - 1.5 * iqr) & (d <= q3 + 1.5 * iqr)]
    return {"q1": float(q1), "median": float(med), "q3": float(q3),
            "lowerfence": float(inside.min()), "upperfence": float(inside.max()),
            "mean": float(d.mean())}


def paired_records(a, b, ga, gb, metrics: list[str]) -> list[dict]:
    """Paired differences ``A - B`` of two configs on their common samples, per metric.

    The same join and :func:`mobman.campaign.stats.paired_difference` as ``paired.csv``,
    plus the Tukey box of the differences over the samples both completed.

    Parameters
    ----------
    a, b : ControllerConfig
        The configs.
    ga, gb : pandas.DataFrame
        Their rows (failed samples' metrics NaN).
    metrics : list of str
        The metrics.

    Returns
    -------
    list of dict
        One per metric: ``A, B, metric`` and the fields of
        :class:`~mobman.campaign.stats.PairedDifference`, and ``box``.
    """
    j = ga.merge(gb, on="sample", suffixes=("_a", "_b"))
    out = []
    for m in metrics:
        x, y = j[f"{m}_a"].to_numpy(float), j[f"{m}_b"].to_numpy(float)
        pdm = stats.paired_difference(x, y)
        ok = np.isfinite(x) & np.isfinite(y)
        out.append({"A": a.label, "B": b.label, "metric": m, **pdm.__dict__,
                    "box": box_stats(x[ok] - y[ok])})
    return out


def failure_records(by_cfg: dict, configs) -> list[dict]:
    """Failures per config with the 95 % Wilson interval, as in report.md's table.

    Parameters
    ----------
    by_cfg : dict of int to pandas.DataFrame
        Rows per config index.
    configs : list of ControllerConfig
        The configs.

    Returns
    -------
    list of dict
        ``label, failed, n, rate, lo, hi`` per config that has rows.
    """
    out = []
    for c in configs:
        g = by_cfg.get(c.index)
        if g is None:
            continue
        n, k = len(g), int((~g["success"]).sum())
        lo, hi = stats.wilson_interval(k, n)
        out.append({"label": c.label, "failed": k, "n": n, "rate": k / n, "lo": lo, "hi": hi})
    return out


def worst_records(spec, by_cfg: dict, configs, primary: str, root, count: int) -> list[dict]:
    """The worst samples per config: failed first (earliest first), then the largest primary.

    The order and the replay command of report.md's "Worst samples".

    Parameters
    ----------
    spec : CampaignSpec
        The campaign.
    by_cfg : dict of int to pandas.DataFrame
        Rows per config index.
    configs : list of ControllerConfig
        The configs.
    primary : str
        The primary metric.
    root : pathlib.Path
        The campaign folder (in the command).
    count : int
        Samples per config.

    Returns
    -------
    list of dict
        ``config, label, sample, success, failed_at_s, failure, message, value, command``.
    """
    out = []
    for c in configs:
        g = by_cfg.get(c.index)
        if g is None:
            continue
        failed = g[~g["success"]].sort_values("failed_at_s").iloc[:count]
        ok = g[g["success"]].sort_values(primary, ascending=False).iloc[:count - len(failed)]
        for r in [*failed.itertuples(), *ok.itertuples()]:
            out.append({"config": c.index, "label": c.label, "sample": int(r.sample),
                        "success": bool(r.success), "failed_at_s": _num(r.failed_at_s),
                        "failure": str(r.failure or ""), "message": str(r.message or ""),
                        "value": _num(getattr(r, primary)),
                        "command": replay_command(root, int(r.sample), c.index)})
    return out


def replay_command(root, sample: int, config: int | None = None) -> str:
    """The command line that replays ``sample`` (for one config, or every one).

    Parameters
    ----------
    root : pathlib.Path or str
        The campaign folder.
    sample : int
        Sample id.
    config : int, optional
        Config index.

    Returns
    -------
    str
        ``mobman campaign replay ROOT SAMPLE [--config K]``.
    """
    tail = "" if config is None else f" --config {config}"
    return f"mobman campaign replay {root} {sample}{tail}"


def _num(v) -> float | None:
    """A float for JSON: ``None`` for NaN, infinities and missing values."""
    try:
        f = float(v)
    except (TypeError, ValueError):
        return None
    return f if math.isfinite(f) else None


__all__ = [
    "OUTCOMES", "box_stats", "default_tolerance", "ecdf_curve", "failure_records", "metric_unit",
    "outcome_codes", "paired_records", "parcoords_subset", "per_sample", "replay_command",
    "worst_records",
]
