"""``mobman campaign report DIR``: statistics, figures and ``report.md`` of a campaign.

Metric statistics are over the samples that completed (a failed sample's metrics are
NaN and it counts in the failure rate instead). Figures are written first
(:mod:`mobman.campaign.report_figures`), then ``summary.csv`` and ``paired.csv``, and
``report.md`` last, atomically. The rows come from parts verified against their
checksums (:func:`mobman.campaign.storage.read_rows`).

Every number in the report is a closed form of :mod:`mobman.campaign.stats` applied to the
rows; the report is a list of sections, each a function returning its Markdown lines.
"""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np

import mobman.io as mio
from mobman.campaign import stats, storage
from mobman.campaign.engine import design_arrays, open_campaign
from mobman.campaign.report_figures import PAIRED_METRICS, ecdf_figure, heat_figure, paired_figure
from mobman.errors import MobmanInputError

KEY_METRICS = (
    "ss_xy_rms_m", "ss_heading_rms_rad", "ss_link1_rms_rad", "ss_link2_rms_rad",
    "rms_xy_m", "max_xy_m", "rms_torque_wheels_Nm", "rms_torque_arm_Nm", "tv_torque_arm",
)
"""The metrics a report discusses in tables (every metric goes to ``summary.csv``)."""
UNITS = {"m": "m", "rad": "rad", "Nm": "N m"}
"""Unit suffixes of metric names and how the report writes them."""
NON_METRICS = {"sample", "seed", "config", "controller", "config_label", "success", "failed_at_s",
               "failure", "failure_code", "message", "wall_s", "backend"}
"""Row columns that are not metrics (identifiers, outcome, bookkeeping)."""
ALPHA = 0.05
"""Tail fraction of the CVaR (the mean of the worst 5 %)."""
PAIRED_TABLE = ("`ss_xy_rms_m`", "`ss_link2_rms_rad`", "`rms_torque_arm_Nm`")
"""The metrics of the paired-differences table (all pairs and metrics are in ``paired.csv``)."""


def _fmt(v: float, digits: int = 3) -> str:
    """A number for a table: ``digits`` significant digits, scientific outside [1e-3, 1e4)."""
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "–"
    if v == 0:
        return "0"
    a = abs(v)
    if a >= 1e4 or a < 1e-3:
        return f"{v:.{digits - 1}e}"
    return f"{v:.{digits}g}"


def _pvalue(p: float) -> str:
    """A p-value for a table (``< 1e-16`` below double precision's resolution)."""
    if not math.isfinite(p):
        return "–"
    return "< 1e-16" if p < 1e-16 else _fmt(p, 2)


def _pct(p: float) -> str:
    """A proportion as a percentage with one decimal."""
    return "–" if not math.isfinite(p) else f"{100 * p:.1f} %"


def _table(header: list[str], rows: list[list[str]]) -> list[str]:
    """A Markdown table: the header, the rule and one line per row."""
    out = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    out += ["| " + " | ".join(r) + " |" for r in rows]
    return out


def metric_columns(df, spec) -> list[str]:
    """The metric columns of a campaign's rows.

    Parameters
    ----------
    df : pandas.DataFrame
        The rows.
    spec : CampaignSpec
        The campaign (its targets are inputs, not metrics).

    Returns
    -------
    list of str
        Columns that are neither :data:`NON_METRICS` nor sampled inputs, in row order.
    """
    return [c for c in df.columns if c not in NON_METRICS and c not in spec.targets]


def write_report(
    root: Path, *, out: Path | None = None, bootstrap_seed: int = 0, allow_imports: bool = False
) -> Path:
    """Write ``report.md`` (and ``figures/``, ``summary.csv``, ``paired.csv``) of a campaign.

    The rows are read only from parts whose checksum matches their record: a complete
    campaign with a missing or damaged part is refused (one line naming it), never
    summarised over fewer samples.

    Parameters
    ----------
    root : pathlib.Path
        The campaign folder.
    out : pathlib.Path, optional
        Where to write (default ``root``).
    bootstrap_seed : int, optional
        Seed of the Sobol' indices' bootstrap intervals.
    allow_imports : bool, optional
        Let the base scenario's plug-ins load (their hashes checked).

    Returns
    -------
    pathlib.Path
        ``report.md``, written last (atomically).

    Raises
    ------
    MobmanInputError
        Not a campaign folder, no rows, refused plug-ins, a bad ``report.primary_metric``.
    CampaignDamaged
        A part missing or damaged (one line naming it).
    """
    import matplotlib

    matplotlib.use("Agg")
    root = Path(root)
    spec, meta = open_campaign(root, allow_imports=allow_imports)
    out = Path(out) if out is not None else root
    figdir = out / "figures"
    figdir.mkdir(parents=True, exist_ok=True)
    complete = (root / storage.MANIFEST_FILE).is_file()
    df = storage.read_rows(root)
    configs = spec.configs
    metrics = metric_columns(df, spec)
    key = [m for m in KEY_METRICS if m in metrics]
    primary = spec.model.report.primary_metric
    if primary not in metrics:
        raise MobmanInputError(f"report.primary_metric must be one of {metrics}, got {primary!r}")
    # a failed sample's whole-run metrics cover the part before it stopped: they count in
    # the failure rate, not in the statistics of the metrics
    df.loc[~df["success"], metrics] = np.nan
    by_cfg = {k: g.sort_values("sample").reset_index(drop=True) for k, g in df.groupby("config")}
    lines = _header_section(spec, meta, df, root, complete)
    lines += _inputs_section(spec)
    lines += _failures_section(by_cfg, configs)
    lines += _metrics_section(out, figdir, by_cfg, configs, metrics, key)
    lines += _paired_section(out, figdir, by_cfg, configs, key)
    lines += _ranking_section(by_cfg, configs, key)
    values = design_arrays(root, spec)[1]  # the sampled inputs, by sample id
    lines += _sensitivity_section(spec, out, figdir, by_cfg, configs, key, bootstrap_seed,
                                  values)
    lines += _worst_section(spec, by_cfg, configs, primary, root)
    lines += [
        "---",
        (f"Rows: `{storage.ROWS_DIR}/` (Parquet, one row per sample and config, each part "
         "checked against its SHA-256); written by `mobman campaign report`."),
    ]
    report = out / "report.md"
    mio.write_text(report, "\n".join(lines) + "\n")
    return report


def _header_section(spec, meta: dict, df, root: Path, complete: bool) -> list[str]:
    """Title, description, the partial-campaign note and the one-paragraph set-up.

    Parameters
    ----------
    spec : CampaignSpec
        The campaign.
    meta : dict
        Its ``campaign.json``.
    df : pandas.DataFrame
        Every verified row.
    root : pathlib.Path
        The folder (named in the resume command).
    complete : bool
        Whether the manifest exists.

    Returns
    -------
    list of str
        Markdown lines.
    """
    lines = [f"# Campaign `{spec.model.name}`", ""]
    if spec.model.description:
        lines += [spec.model.description, ""]
    nrows, nconf = meta["rows_per_config"], len(spec.configs)
    if not complete:
        done = len(df) / max(nconf, 1)
        lines += [
            (f"**Partial campaign**: no manifest yet, {len(df)} of {nrows * nconf} rows "
             f"(about {done:.0f} samples per config); `mobman campaign resume {root}` completes "
             "it."),
            "",
        ]
    lines += [
        (f"Base scenario `{spec.model.base}` variant `{spec.variant}`, horizon "
         f"{spec.horizon:g} s, control period {spec.control_period:g} s; design "
         f"`{spec.model.design}` with {nrows} samples per controller config (root seed "
         f"{spec.model.seed}); {nconf} controller configs on the same samples (paired); backend "
         f"{', '.join(sorted(df['backend'].dropna().unique()))}."),
        "",
    ]
    return lines


def _failures_section(by_cfg, configs) -> list[str]:
    """Failure rate per config with its Wilson interval, causes and median failure time.

    Parameters
    ----------
    by_cfg : dict of int to pandas.DataFrame
        Rows per config index, sorted by sample (failed samples' metrics NaN).
    configs : list of ControllerConfig
        The configs, in order.

    Returns
    -------
    list of str
        Markdown lines.
    """
    lines = [
        "## Failures",
        "",
        ("Failure rate with its 95 % Wilson score interval; a failed sample stopped at the time "
         "and for the cause recorded in its row."),
        "",
    ]
    rows = []
    for c in configs:
        g = by_cfg.get(c.index)
        if g is None:
            continue
        n, k = len(g), int((~g["success"]).sum())
        lo, hi = stats.wilson_interval(k, n)
        causes = g.loc[~g["success"], "failure"].value_counts()
        cause = ", ".join(f"{name} {cnt}" for name, cnt in causes.items()) or "–"
        ft = g.loc[~g["success"], "failed_at_s"]
        rows.append(
            [
                f"`{c.label}`",
                f"{k}/{n}",
                _pct(k / n),
                f"{_pct(lo)} – {_pct(hi)}",
                cause,
                _fmt(float(ft.median())) if len(ft) else "–",
            ]
        )
    header = ["config", "failed", "rate", "95 % Wilson", "causes", "median failure time (s)"]
    return lines + _table(header, rows) + [""]


def _metrics_section(out: Path, figdir: Path, by_cfg, configs, metrics, key) -> list[str]:
    """Per-metric statistics (key metrics as tables, all in ``summary.csv``) and the ECDFs.

    Parameters
    ----------
    out, figdir : pathlib.Path
        Where ``summary.csv`` and the figures go.
    by_cfg : dict of int to pandas.DataFrame
        Rows per config index, sorted by sample (failed samples' metrics NaN).
    configs : list of ControllerConfig
        The configs, in order.
    metrics : list of str
        Every metric column.
    key : list of str
        The metrics shown as tables and figures.

    Returns
    -------
    list of str
        Markdown lines.
    """
    lines = [
        "## Metrics per controller config",
        "",
        (f"Over the samples that completed: mean, standard deviation, median, 95th percentile, "
         f"worst case and CVaR {int(ALPHA * 100)} % (mean of the worst 5 %). Every metric is in "
         "`summary.csv`."),
        "",
    ]
    summary_rows = []
    for m in metrics:
        table_rows = []
        for c in configs:
            g = by_cfg.get(c.index)
            if g is None or m not in g:
                continue
            d = stats.describe(g[m].to_numpy(dtype=float), ALPHA)
            summary_rows.append({"config": c.index, "label": c.label, "metric": m, **d})
            table_rows.append(
                [f"`{c.label}`", str(d["n"])]
                + [_fmt(d[s]) for s in ("mean", "std", "median", "p95", "worst", "cvar")]
            )
        if m in key and table_rows:
            lines += [f"### `{m}`", ""]
            lines += _table(
                ["config", "n", "mean", "std", "median", "p95", "worst", "CVaR 5 %"], table_rows
            )
            lines.append("")
    _write_csv(out / "summary.csv", summary_rows)
    ecdf_path = ecdf_figure(figdir, by_cfg, configs, key)
    return lines + [f"![ECDFs]({ecdf_path.relative_to(out)})", ""]


def _worst_section(spec, by_cfg, configs, primary: str, root: Path) -> list[str]:
    """Per config the failed samples (earliest first), then the largest ``primary``, each
    with the command that replays it.

    Parameters
    ----------
    spec : CampaignSpec
        The campaign (``report.worst`` samples per config).
    by_cfg : dict of int to pandas.DataFrame
        Rows per config index, sorted by sample (failed samples' metrics NaN).
    configs : list of ControllerConfig
        The configs, in order.
    primary : str
        The metric that ranks completed samples.
    root : pathlib.Path
        The folder (named in the replay commands).

    Returns
    -------
    list of str
        Markdown lines.
    """
    lines = [
        "## Worst samples",
        "",
        (f"Per config, the failed samples first (earliest failure first), then the largest "
         f"`{primary}`; each line replays the sample alone, bit for bit, with its full time series "
         "and figure."),
        "",
    ]
    for c in configs:
        g = by_cfg.get(c.index)
        if g is None:
            continue
        failed = g[~g["success"]].sort_values("failed_at_s")
        ok = g[g["success"]].sort_values(primary, ascending=False)
        worst = list(failed.itertuples()) + list(ok.itertuples())
        lines += [f"**`{c.label}`**", ""]
        for r in worst[: spec.model.report.worst]:
            what = (
                f"failed at {r.failed_at_s:.3f} s ({r.failure}: {r.message})"
                if not r.success
                else f"{primary} = {_fmt(getattr(r, primary))}"
            )
            lines.append(
                f"- sample {r.sample}: {what} — "
                f"`mobman campaign replay {root} {r.sample} --config {c.index}`"
            )
        lines.append("")
    return lines


def _inputs_section(spec) -> list[str]:
    """What was sampled (distribution and range of each target), fixed and added.

    Parameters
    ----------
    spec : CampaignSpec
        The campaign.

    Returns
    -------
    list of str
        Markdown lines.
    """
    out = ["## Sampled inputs", ""]
    if not spec.targets:
        out += ["None (the samples differ only in their seed-driven parts).", ""]
    rows = []
    for name in spec.targets:
        d = spec.model.distributions[name]
        params = {k: v for k, v in d.model_dump().items() if k not in ("dist", "relative", "about")}
        desc = f"{d.dist}(" + ", ".join(f"{k}={_fmt(v, 4)}" for k, v in params.items()) + ")"
        if d.relative != "absolute":
            op = "×" if d.relative == "factor" else "+"
            desc += f" {op} {d.about} value {_fmt(spec.reference_value(name, d.about), 4)}"
        lo, hi = spec.value_bounds(name)
        rows.append([f"`{name}`", desc, f"[{_fmt(lo, 4)}, {_fmt(hi, 4)}]"])
    if rows:
        out += _table(["target", "distribution", "range"], rows) + [""]
    if spec.fixed:
        out += ["Fixed: " + ", ".join(f"`{k}` = {_fmt(v, 4)}" for k, v in spec.fixed.items()), ""]
    fam = spec.model.disturbance
    extra = [n for n in ("step", "impulse", "noise") if getattr(fam, n) is not None]
    if extra:
        out += ["Disturbance families added to the scenario's sinusoids: " + ", ".join(extra) + ".",
                ""]
    if spec.model.reference.family != "base":
        out += [f"Platform reference family: {spec.model.reference.family}.", ""]
    return out


def _write_csv(path: Path, rows: list[dict]) -> None:
    """Write ``rows`` (a list of dicts) as a CSV file atomically."""
    import pandas as pd

    with mio.atomic_path(path) as tmp:
        pd.DataFrame(rows).to_csv(tmp, index=False)


def _pair_rows(a, b, ga, gb, key) -> tuple[list[dict], list[list[str]]]:
    """``paired.csv`` rows and table rows of configs ``a`` and ``b`` on their common samples.

    Returns
    -------
    tuple of list
        ``(csv_rows, table_rows)``: one CSV row per key metric plus one of failure counts;
        one table row per key metric.
    """
    j = ga.merge(gb, on="sample", suffixes=("_a", "_b"))
    fa, fb = ~j["success_a"], ~j["success_b"]
    csv_rows, table_rows = [], []
    for m in key:
        pdm = stats.paired_difference(j[f"{m}_a"].to_numpy(float), j[f"{m}_b"].to_numpy(float))
        csv_rows.append({"A": a.label, "B": b.label, "metric": m, **pdm.__dict__})
        table_rows.append([f"`{a.label}` − `{b.label}`", f"`{m}`", str(pdm.n),
                           f"{_fmt(pdm.mean)} [{_fmt(pdm.lo)}, {_fmt(pdm.hi)}]", _fmt(pdm.median),
                           (f"{_pct(pdm.share_a_lower)} [{_pct(pdm.share_lo)}, "
                            f"{_pct(pdm.share_hi)}]"),
                           _pvalue(pdm.wilcoxon_p)])
    csv_rows.append({"A": a.label, "B": b.label, "metric": "failures", "n": len(j),
                     "both_failed": int((fa & fb).sum()), "only_A_failed": int((fa & ~fb).sum()),
                     "only_B_failed": int((~fa & fb).sum())})
    return csv_rows, table_rows


def _paired_section(out, figdir, by_cfg, configs, key) -> list[str]:
    """Every pair of configs on the same samples: differences, failures, the figure.

    Parameters
    ----------
    out, figdir : pathlib.Path
        Where ``paired.csv`` and the figure go.
    by_cfg : dict of int to pandas.DataFrame
        Rows per config index, sorted by sample (failed samples' metrics NaN).
    configs : list of ControllerConfig
        The configs, in order.
    key : list of str
        The metrics compared.

    Returns
    -------
    list of str
        Markdown lines.
    """
    lines = ["## Paired differences", ""]
    if len(configs) < 2:
        return lines + ["One controller config: nothing to pair.", ""]
    lines += [("Every pair of configs on the same samples (both completed): mean of `A - B` with "
               "its 95 % Student-t interval, median, the share of samples where A is lower (95 % "
               "Wilson) and Wilcoxon's signed-rank p-value; then how the failures pair up. All "
               "pairs and metrics are in `paired.csv`."), ""]
    csv_rows, table_rows = [], []
    pairs = list(itertools.combinations(configs, 2))
    for a, b in pairs:
        ga, gb = by_cfg.get(a.index), by_cfg.get(b.index)
        if ga is not None and gb is not None:
            c, r = _pair_rows(a, b, ga, gb, key)
            csv_rows += c
            table_rows += r
    main = [r for r in table_rows if r[1] in PAIRED_TABLE]
    header = ["A − B", "metric", "n", "mean [95 %]", "median", "A lower [95 %]", "Wilcoxon p"]
    lines += _table(header, main) + [""]
    fail_rows = [[f"`{r['A']}` / `{r['B']}`", str(r["n"]), str(r["both_failed"]),
                  str(r["only_A_failed"]), str(r["only_B_failed"])]
                 for r in csv_rows if r["metric"] == "failures"]
    header = ["A / B", "samples", "both failed", "only A failed", "only B failed"]
    lines += _table(header, fail_rows) + [""]
    _write_csv(out / "paired.csv", csv_rows)
    path = paired_figure(figdir, by_cfg, pairs, key)
    return lines + [f"![paired differences]({path.relative_to(out)})", ""]


def _ranking_section(by_cfg, configs, key) -> list[str]:
    """Configs ordered by their median per key metric, with the share of samples each is best.

    Parameters
    ----------
    by_cfg : dict of int to pandas.DataFrame
        Rows per config index, sorted by sample (failed samples' metrics NaN).
    configs : list of ControllerConfig
        The configs, in order.
    key : list of str
        The metrics ranked.

    Returns
    -------
    list of str
        Markdown lines.
    """
    lines = ["## Ranking", "", ("Configs ordered by the median over completed samples (lowest "
                                "first); the share of samples a config beats every other one on, "
                                "both completed, in brackets."), ""]
    rows = []
    samples = by_cfg[configs[0].index]["sample"] if configs and configs[0].index in by_cfg else None
    for m in key:
        med = []
        for c in configs:
            g = by_cfg.get(c.index)
            if g is not None:
                v = float(np.nanmedian(g[m].to_numpy(float))) if g[m].notna().any() else math.inf
                med.append((v, c))
        med.sort(key=lambda t: t[0])
        # the share of samples where a config is the lowest of all configs
        cols = [by_cfg[c.index].set_index("sample")[m].reindex(samples).to_numpy(float)
                for _, c in med]
        table = np.column_stack(cols) if med else np.empty((0, 0))
        ok = np.all(np.isfinite(table), axis=1) if table.size else np.zeros(0, bool)
        best = np.argmin(table[ok], axis=1) if ok.any() else np.zeros(0, int)
        parts = []
        for pos, (v, c) in enumerate(med):
            share = float(np.mean(best == pos)) if best.size else math.nan
            parts.append(f"`{c.label}` {_fmt(v)} ({_pct(share)})")
        rows.append([f"`{m}`", " < ".join(parts)])
    return lines + _table(["metric", "order by median (share of samples best)"], rows) + [""]


def sensitivity_records(spec, g, values: np.ndarray, outputs: list[str], seed: int) -> list[dict]:
    """Sensitivity of each output to each sampled input for one config, as report.md has it.

    A Saltelli design gives Sobol' indices (:func:`~mobman.campaign.stats.sobol_indices`:
    ``S1``, ``ST`` and their 95 % bootstrap half-widths); any other design Spearman's rho
    with its Fisher-z interval (:func:`~mobman.campaign.stats.spearman_ci`). The failure
    indicator (1 = failed) is an output when the config has failures; an output that is
    not finite everywhere or constant has no Sobol' indices (the estimator needs every
    sample), exactly as in the report.

    Parameters
    ----------
    spec : CampaignSpec
        The campaign (design, targets, ``second_order``).
    g : pandas.DataFrame
        The config's rows in sample order (failed samples' metrics NaN).
    values : ndarray, shape (nsamples, ntargets)
        The design's sampled values, indexed by sample id.
    outputs : list of str
        The metrics analysed.
    seed : int
        Seed of the bootstrap intervals.

    Returns
    -------
    list of dict
        Per (output, input): ``output, input`` and ``S1, S1_conf, ST, ST_conf`` (Sobol') or
        ``rho, lo, hi, n`` (Spearman).
    """
    names = list(spec.targets)
    failed = (~g["success"]).to_numpy(float)
    cols = list(outputs) + (["failed"] if failed.any() else [])
    x = values[g["sample"].to_numpy(dtype=np.int64)]
    out = []
    for m in cols:
        y = failed if m == "failed" else g[m].to_numpy(float)
        if spec.model.design == "saltelli":
            if not np.all(np.isfinite(y)) or np.ptp(y) == 0:
                continue
            si = stats.sobol_indices(names, y, second_order=spec.model.second_order, seed=seed)
            out += [{"output": m, "input": nm, "S1": float(si.S1[i]),
                     "S1_conf": float(si.S1_conf[i]), "ST": float(si.ST[i]),
                     "ST_conf": float(si.ST_conf[i])} for i, nm in enumerate(names)]
        else:
            for i, nm in enumerate(names):
                r = stats.spearman_ci(x[:, i], y)
                out.append({"output": m, "input": nm, "rho": r.rho, "lo": r.lo, "hi": r.hi,
                            "n": r.n})
    return out


def _sobol_config(spec, g, values, names, outputs, seed) -> tuple[list[list[str]], np.ndarray]:
    """Sobol' indices of one config: table rows and the ST matrix ``(inputs, outputs)``.

    An output with a failed sample (NaN) or without variance gets no indices (NaN column).
    The numbers are :func:`sensitivity_records`' (the explorer page shows the same).
    """
    recs = sensitivity_records(spec, g, values, outputs, seed)
    cols = list(outputs) + (["failed"] if (~g["success"]).any() else [])
    mat = np.full((len(names), len(cols)), np.nan)
    rows = []
    for r in recs:
        mat[names.index(r["input"]), cols.index(r["output"])] = r["ST"]
        rows.append([f"`{r['output']}`", f"`{r['input']}`",
                     f"{_fmt(r['S1'])} ± {_fmt(r['S1_conf'])}",
                     f"{_fmt(r['ST'])} ± {_fmt(r['ST_conf'])}"])
    return rows, mat


def _spearman_config(spec, g, values, names, outputs) -> tuple[list[list[str]], np.ndarray]:
    """Spearman's rho of one config: the three strongest inputs per output, and the rho matrix.

    The failure indicator (1 = failed) is an output when a sample failed. The numbers are
    :func:`sensitivity_records`' (the explorer page shows the same).
    """
    recs = sensitivity_records(spec, g, values, outputs, 0)
    cols = list(outputs) + (["failed"] if (~g["success"]).any() else [])
    mat = np.full((len(names), len(cols)), np.nan)
    rows = []
    for jcol, m in enumerate(cols):
        found = []
        for r in (r for r in recs if r["output"] == m):
            mat[names.index(r["input"]), jcol] = r["rho"]
            found.append((abs(r["rho"]) if math.isfinite(r["rho"]) else -1, r))
        found.sort(key=lambda t: -t[0])
        for _, r in found[:3]:
            rows.append([f"`{m}`", f"`{r['input']}`",
                         f"{_fmt(r['rho'])} [{_fmt(r['lo'])}, {_fmt(r['hi'])}]", str(r["n"])])
    return rows, mat


def _sensitivity_section(spec, out, figdir, by_cfg, configs, key, seed, values) -> list[str]:
    """Sobol' indices (a Saltelli design) or Spearman correlations, per config, and the heat map.

    Parameters
    ----------
    spec : CampaignSpec
        The campaign (its design and targets).
    out, figdir : pathlib.Path
        Where the figure goes.
    by_cfg : dict of int to pandas.DataFrame
        Rows per config index, sorted by sample (failed samples' metrics NaN).
    configs : list of ControllerConfig
        The configs, in order.
    key : list of str
        The campaign's key metrics (those of ``PAIRED_METRICS`` are analysed).
    seed : int
        Seed of the Sobol' bootstrap.
    values : ndarray, shape (nsamples, ntargets)
        The design's sampled inputs, by sample id.

    Returns
    -------
    list of str
        Markdown lines.
    """
    lines = ["## Sensitivity", ""]
    names = list(spec.targets)
    if not names:
        return lines + ["No sampled inputs.", ""]
    outputs = [m for m in PAIRED_METRICS if m in key]
    heat: dict[str, np.ndarray] = {}
    sobol = spec.model.design == "saltelli"
    if sobol:
        lines += [("Sobol' indices (SALib, Saltelli design): first order S1 and total ST with 95 % "
                   "bootstrap intervals. An output with failed samples (NaN) cannot enter the "
                   "estimator; the failure indicator (1 = failed) is analysed instead when there "
                   "are failures."), ""]
    else:
        lines += [("Spearman rank correlation of each output with each sampled input over the "
                   "completed samples, with 95 % Fisher-z intervals (variance 1.06/(n-3)); for the "
                   "failure indicator (1 = failed) over all samples. Largest |rho| first."), ""]
    for c in configs:
        g = by_cfg.get(c.index)
        if sobol and (g is None or len(g) != spec.nrows_per_config):
            lines += [f"`{c.label}`: incomplete, no indices.", ""]
            continue
        if g is None:
            continue
        if sobol:
            rows, heat[c.label] = _sobol_config(spec, g, values, names, outputs, seed)
            lines += [f"**`{c.label}`**", ""] + _table(["output", "input", "S1", "ST"], rows) + [""]
        else:
            rows, heat[c.label] = _spearman_config(spec, g, values, names, outputs)
            lines += [f"**`{c.label}`** (three strongest inputs per output)", ""]
            lines += _table(["output", "input", "rho [95 %]", "n"], rows) + [""]
    if heat:
        what = "total Sobol' index ST" if sobol else "Spearman rho"
        path = heat_figure(figdir, heat, names, outputs + ["failed"], what)
        lines += [f"![sensitivity]({path.relative_to(out)})", ""]
    return lines
