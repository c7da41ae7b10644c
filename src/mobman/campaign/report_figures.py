"""The figures of a campaign report: ECDFs, paired ratios and the sensitivity heat map.

Each function draws one PNG into ``figures/`` with matplotlib's object API (the caller
selects the Agg backend; nothing is shown) and writes it atomically
(:func:`mobman.io.atomic_path`), so a report never links a half-written figure.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

import mobman.io as mio
from mobman.campaign import stats

PAIRED_METRICS = ("ss_xy_rms_m", "ss_heading_rms_rad", "ss_link2_rms_rad", "rms_torque_arm_Nm")
"""The metrics drawn in the paired and sensitivity figures (those of them a campaign has)."""


def _save(fig, path: Path, **kw) -> Path:
    """Write ``fig`` to ``path`` (PNG, 110 dpi) atomically and close it."""
    import matplotlib.pyplot as plt

    with mio.atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png", **kw)  # the temporary's suffix is not .png
    plt.close(fig)
    return path


def ecdf_figure(figdir: Path, by_cfg: dict, configs, metrics: list[str]) -> Path:
    """Empirical CDF of each metric, one curve per config, over the completed samples.

    Parameters
    ----------
    figdir : pathlib.Path
        The figures folder.
    by_cfg : dict of int to pandas.DataFrame
        Rows per config index (failed samples' metrics NaN).
    configs : list of ControllerConfig
        The configs, in order.
    metrics : list of str
        The metrics, one panel each (three per row).

    Returns
    -------
    pathlib.Path
        ``figdir/ecdf.png``.
    """
    import matplotlib.pyplot as plt

    n, ncol = len(metrics), 3
    nrow = max(1, math.ceil(n / ncol))
    fig, axes = plt.subplots(nrow, ncol, figsize=(4.2 * ncol, 3.0 * nrow), squeeze=False)
    for ax, m in zip(axes.ravel(), metrics):
        lo, hi = math.inf, -math.inf
        for c in configs:
            g = by_cfg.get(c.index)
            if g is None:
                continue
            x, f = stats.ecdf(g[m].to_numpy(dtype=float))
            if x.size:
                lo, hi = min(lo, x[0]), max(hi, x[-1])
                ax.step(x, f, where="post", label=c.label, lw=1.3)
        if lo > 0 and hi / lo > 20:  # metrics spanning decades (torques of chattering loops)
            from matplotlib.ticker import NullFormatter

            ax.set_xscale("log")
            ax.xaxis.set_minor_formatter(NullFormatter())
        ax.set_title(m, fontsize=9)
        ax.set_ylabel("ECDF", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.3)
    for ax in axes.ravel()[n:]:
        ax.axis("off")
    handles, labs = axes.ravel()[0].get_legend_handles_labels()
    fig.legend(handles, labs, loc="lower center", ncol=min(len(labs), 4), fontsize=8, frameon=False)
    fig.suptitle("Empirical CDF per metric (completed samples)", fontsize=11)
    fig.tight_layout(rect=(0, 0.06, 1, 0.97))
    return _save(fig, figdir / "ecdf.png")


def paired_figure(figdir: Path, by_cfg: dict, pairs: list, key: list[str]) -> Path:
    """Box plots of ``log10(A / B)`` per pair of configs on the samples both completed.

    Parameters
    ----------
    figdir : pathlib.Path
        The figures folder.
    by_cfg : dict of int to pandas.DataFrame
        Rows per config index.
    pairs : list of tuple
        ``(A, B)`` config pairs.
    key : list of str
        The campaign's key metrics (those of :data:`PAIRED_METRICS` among them are drawn).

    Returns
    -------
    pathlib.Path
        ``figdir/paired.png``.
    """
    import matplotlib.pyplot as plt

    metrics = [m for m in PAIRED_METRICS if m in key]
    fig, axes = plt.subplots(
        1, len(metrics), figsize=(3.6 * len(metrics), 3.6 + 0.12 * len(pairs)), squeeze=False
    )
    for ax, m in zip(axes.ravel(), metrics):
        data, names = [], []
        for a, b in pairs:
            ga, gb = by_cfg.get(a.index), by_cfg.get(b.index)
            if ga is None or gb is None:
                continue
            j = ga.merge(gb, on="sample", suffixes=("_a", "_b"))
            x, y = j[f"{m}_a"].to_numpy(float), j[f"{m}_b"].to_numpy(float)
            ok = np.isfinite(x) & np.isfinite(y) & (x > 0) & (y > 0)  # a ratio needs both positive
            data.append(np.log10(x[ok] / y[ok]))
            names.append(f"{a.label}\n/ {b.label}")
        if data and any(d.size for d in data):
            ax.boxplot(data, orientation="horizontal", showfliers=False)
        ax.set_yticks(range(1, len(names) + 1), names, fontsize=6)
        ax.axvline(0.0, color="k", lw=0.8)
        ax.set_title(m, fontsize=9)
        ax.set_xlabel("log10(A / B), paired", fontsize=8)
        ax.tick_params(axis="x", labelsize=7)
        ax.grid(alpha=0.3, axis="x")
    fig.suptitle("Paired ratios between configs (< 0: A lower)", fontsize=10)
    fig.tight_layout()
    return _save(fig, figdir / "paired.png")


def heat_figure(figdir: Path, heat: dict, names: list[str], outputs: list[str], what: str) -> Path:
    """Heat map of a sensitivity measure: inputs (rows) by outputs (columns), per config.

    Parameters
    ----------
    figdir : pathlib.Path
        The figures folder.
    heat : dict of str to numpy.ndarray
        Config label -> matrix ``(len(names), <= len(outputs))``, NaN where not computed.
    names : list of str
        The sampled inputs.
    outputs : list of str
        The outputs (metrics and ``failed``).
    what : str
        The measure (``"Spearman rho"``: signed colours in [-1, 1]; else [0, 1]).

    Returns
    -------
    pathlib.Path
        ``figdir/sensitivity.png``.
    """
    import matplotlib.pyplot as plt

    n = len(heat)
    fig, axes = plt.subplots(
        1,
        n,
        figsize=(1.2 + 0.9 * len(outputs) * n + 1.5 * n, 1.2 + 0.32 * len(names)),
        squeeze=False,
    )
    signed = what.startswith("Spearman")
    for ax, (label, mat) in zip(axes.ravel(), heat.items()):
        cols = outputs[: mat.shape[1]]
        im = ax.imshow(
            mat,
            cmap="RdBu_r" if signed else "viridis",
            vmin=-1 if signed else 0,
            vmax=1,
            aspect="auto",
        )
        ax.set_xticks(range(len(cols)), cols, rotation=40, ha="right", fontsize=7)
        ax.set_yticks(
            range(len(names)), names if ax is axes.ravel()[0] else [""] * len(names), fontsize=7
        )
        for i in range(mat.shape[0]):
            for j in range(mat.shape[1]):
                if np.isfinite(mat[i, j]):
                    ax.text(
                        j,
                        i,
                        f"{mat[i, j]:.2f}",
                        ha="center",
                        va="center",
                        fontsize=6,
                        color="w" if (abs(mat[i, j]) > 0.6) else "k",
                    )
        ax.set_title(label, fontsize=8)
    fig.colorbar(im, ax=axes.ravel().tolist(), shrink=0.8, label=what)
    return _save(fig, figdir / "sensitivity.png", bbox_inches="tight")
