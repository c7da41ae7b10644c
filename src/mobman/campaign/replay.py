"""Replay one sample of a campaign alone: bit-for-bit its row, then its full time series.

The sample is rebuilt from its stored values and seed as a batch of one and simulated
twice: with ``record="metrics"`` as in the campaign (its row must come out identical,
every float compared by its 64-bit pattern, NaN equal to NaN), and with
``record="full"`` for the time-series CSV and the paper-style figure
(:meth:`mobman.SimulationResult.plot`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from mobman.campaign import storage
from mobman.campaign.build import build_chunk
from mobman.campaign.engine import Task, _design_arrays, open_campaign, rows_table, simulate_chunk
from mobman.errors import MobmanInputError

#: columns that are measurements of the run, not results (excluded from the comparison)
TIMING_COLUMNS = ("wall_s",)


@dataclass
class ReplayResult:
    sample: int
    config: int
    label: str
    matches: bool
    mismatches: list[str] = field(default_factory=list)
    figure: Path | None = None
    timeseries: Path | None = None
    success: bool = True
    message: str = ""


def same_bits(a, b) -> bool:
    """Equal values column by column (floats by bit pattern, any NaN equal to any NaN)."""
    a, b = np.asarray(a), np.asarray(b)
    if a.shape != b.shape:
        return False
    if a.dtype.kind == "f" and b.dtype.kind == "f":
        a64, b64 = a.astype(np.float64), b.astype(np.float64)
        nan = np.isnan(a64) & np.isnan(b64)
        return bool(np.all(nan | (a64.view(np.uint64) == b64.view(np.uint64))))
    return bool(np.all(a == b))


def compare_rows(new: dict, old: dict) -> list[str]:
    """Names of the columns whose values differ (timing columns ignored)."""
    bad = []
    for k in sorted(set(new) | set(old)):
        if k in TIMING_COLUMNS:
            continue
        if k not in new or k not in old:
            # a column only one side has is fine if it is null there (schema union)
            v = new.get(k, old.get(k))
            if v is None or (isinstance(v, float) and np.isnan(v)):
                continue
            bad.append(k)
        elif not same_bits(np.asarray([_nan(new[k])]), np.asarray([_nan(old[k])])):
            bad.append(k)
    return bad


def _nan(v):
    return np.nan if v is None else v


def replay_sample(root: Path, sample: int, *, config: int | None = None, out: Path | None = None,
                  figure: bool = True, timeseries: bool = True) -> list[ReplayResult]:
    """Replay ``sample`` for ``config`` (default: every controller config)."""
    root = Path(root)
    spec, meta = open_campaign(root)
    nrows = meta["rows_per_config"]
    if not (isinstance(sample, (int, np.integer)) and 0 <= sample < nrows):
        raise MobmanInputError(f"SAMPLE must be a sample id in 0..{nrows - 1}, got {sample!r}")
    configs = spec.configs if config is None else [_config(spec, config)]
    seeds, values = _design_arrays(root, spec)
    s, v = seeds[sample:sample + 1], values[sample:sample + 1]
    stored = _stored_rows(root, meta, sample)
    out = Path(out) if out is not None else root / "replay" / f"sample-{sample}"
    results = []
    for cfg in configs:
        inputs = build_chunk(spec, v, s)
        res = simulate_chunk(spec, inputs, cfg, record="metrics", backend=meta.get("backend", "auto"))
        new = rows_table(spec, cfg, np.array([sample]), s, v, res, 0.0).to_pylist()[0]
        old = stored.get(cfg.index)
        mism = ["(no stored row: the campaign has not run this task yet)"] if old is None else compare_rows(new, old)
        rr = ReplayResult(sample, cfg.index, cfg.label, not mism, mism, success=bool(new["success"]),
                          message=str(new["message"]))
        if figure or timeseries:
            full = simulate_chunk(spec, build_chunk(spec, v, s), cfg, record="full", backend=meta.get("backend", "auto"))
            out.mkdir(parents=True, exist_ok=True)
            stem = f"sample{sample}_config{cfg.index}_{cfg.controller}"
            if timeseries:
                rr.timeseries = out / f"timeseries_{stem}.csv"
                storage.atomic_write(rr.timeseries, lambda p, res=full: res.to_csv(p))
            if figure:
                rr.figure = out / f"fig_{stem}.png"
                title = f"{cfg.label}, sample {sample} of {spec.model.name}"
                storage.atomic_write(rr.figure, lambda p, res=full, title=title: _plot(res, p, title))
        results.append(rr)
    return results


def _plot(res, path: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    res.plot(path, sample=0, title=title)


def _config(spec, config):
    if isinstance(config, str):
        for c in spec.configs:
            if c.label == config or c.controller == config:
                return c
        raise MobmanInputError(f"--config must be one of {[c.label for c in spec.configs]} or an index, got {config!r}")
    if not 0 <= config < len(spec.configs):
        raise MobmanInputError(f"--config must be in 0..{len(spec.configs) - 1}, got {config}")
    return spec.configs[config]


def _stored_rows(root: Path, meta: dict, sample: int) -> dict[int, dict]:
    pa = storage.pyarrow()
    chunk = sample // meta["chunk_size"]
    out = {}
    for p in sorted((root / storage.ROWS_DIR).glob(f"part-c{chunk:05d}-k*.parquet")):
        tab = pa.parquet.read_table(p)
        idx = tab.column("sample").to_pylist().index(sample) if sample in tab.column("sample").to_pylist() else None
        if idx is not None:
            row = tab.slice(idx, 1).to_pylist()[0]
            out[int(row["config"])] = row
    return out


__all__ = ["ReplayResult", "Task", "compare_rows", "replay_sample", "same_bits"]
