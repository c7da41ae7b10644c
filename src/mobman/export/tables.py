"""Parquet and CSV: one long table, one row per (``run``,) ``sample``, ``t``.

Columns ``[run,] sample, label, t`` then every block's columns (the module docstring of
:mod:`mobman.export`). Parquet keeps the layout and per-sample outcome in its schema
metadata (key ``mobman``) and each column's unit in its field metadata; CSV keeps them in
the sidecar ``FILE.csv.json`` (:mod:`mobman.export.sidecar`).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from mobman.errors import MobmanInputError
from mobman.export.deps import require
from mobman.export.flatten import flatten, key_from_json, key_json
from mobman.export.model import (
    FORMAT_VERSION,
    FlatResult,
    block_from_layout,
    flat_from_parts,
)
from mobman.export.sidecar import read_sidecar, write_csv_pair


def to_table(flat_or_result, run: str | None = None):  # -> pandas.DataFrame
    """Return the long table of one result: one row per (sample, time).

    Parameters
    ----------
    flat_or_result : FlatResult or SimulationResult
        The result.
    run : str, optional
        Value of a leading ``run`` column (results of a dict in one table).

    Returns
    -------
    pandas.DataFrame
        Columns ``[run,] sample, label, t`` then every block's columns (module docstring).
    """
    import pandas as pd

    flat = flat_or_result if isinstance(flat_or_result, FlatResult) else flatten(flat_or_result)
    nb, nt = flat.nbatch, flat.t.size
    cols: dict[str, Any] = {}
    if run is not None:
        cols["run"] = np.full(nb * nt, run, dtype=object)
    cols["sample"] = np.repeat(np.arange(nb, dtype=np.int64), nt)
    cols["label"] = np.repeat(np.asarray(flat.sample_labels, dtype=object), nt)
    cols["t"] = np.tile(flat.t, nb)
    for b in flat.blocks:
        for j, c in enumerate(b.columns):
            cols[c] = b.values[..., j].reshape(-1)
    return pd.DataFrame(cols)


def _from_table(df, layout: dict, per_sample: dict) -> FlatResult:
    """Return the :class:`FlatResult` of one run's rows.

    Parameters
    ----------
    df : pandas.DataFrame
        The run's rows, ordered by sample then time as written.
    layout : dict
        The run's :meth:`FlatResult.layout`.
    per_sample : dict
        The run's :meth:`FlatResult.per_sample`.

    Returns
    -------
    FlatResult
        The view.

    Raises
    ------
    MobmanInputError
        A row count or order that the layout does not describe.
    """
    nb, nt = int(layout["nbatch"]), int(layout["nt"])
    if len(df) != nb * nt:
        raise MobmanInputError(
            f"table has {len(df)} rows, the layout says {nb} samples x {nt} times")
    sample = df["sample"].to_numpy()
    if not np.array_equal(sample, np.repeat(np.arange(nb), nt)):
        raise MobmanInputError("table rows must be ordered by sample, then time, as written")
    t = df["t"].to_numpy(dtype=float)[:nt].copy()
    blocks = []
    for b in layout["blocks"]:
        values = np.empty((nb, nt, len(b["columns"])))
        for j, c in enumerate(b["columns"]):
            values[..., j] = df[c].to_numpy(dtype=float).reshape(nb, nt)
        blocks.append(block_from_layout(b, values))
    return flat_from_parts(t, blocks, per_sample, layout["attrs"])


def _table_and_manifest(items, is_dict: bool):
    """Return the long table of every run and the manifest that describes it.

    Parameters
    ----------
    items : list of (str, key, SimulationResult)
        The runs (:func:`mobman.export.flatten.run_items`).
    is_dict : bool
        Whether a dict was written (then a leading ``run`` column).

    Returns
    -------
    df : pandas.DataFrame
        All runs' rows, run after run.
    manifest : dict
        ``mobman_format``, ``is_dict`` and per run its name, key, layout and outcome.
    """
    import pandas as pd

    frames, manifest_runs = [], []
    for name, key, res in items:
        flat = flatten(res)
        frames.append(to_table(flat, run=name if is_dict else None))
        manifest_runs.append({"name": name, "key": key_json(key), "layout": flat.layout(),
                              "per_sample": flat.per_sample()})
    manifest = {"mobman_format": FORMAT_VERSION, "is_dict": is_dict, "runs": manifest_runs}
    df = frames[0] if len(frames) == 1 else pd.concat(frames, ignore_index=True)
    return df, manifest


def write_parquet(items, is_dict: bool, path: Path) -> None:
    """Write runs to one Parquet file (zstd; units in the field metadata).

    Parameters
    ----------
    items : list of (str, key, SimulationResult)
        The runs.
    is_dict : bool
        Whether a dict was written.
    path : pathlib.Path
        The file, written atomically.
    """
    from mobman.io import atomic_path

    pa = require("pyarrow", "writing Parquet files")
    pq = require("pyarrow.parquet", "writing Parquet files")
    df, manifest = _table_and_manifest(items, is_dict)
    units = {}
    for run in manifest["runs"]:
        for b in run["layout"]["blocks"]:
            units.update(zip(b["columns"], b["units"]))
    units["t"] = "s"
    table = pa.Table.from_pandas(df, preserve_index=False)
    fields = [f.with_metadata({"unit": units[f.name]}) if units.get(f.name) else f
              for f in table.schema]
    meta = {**(table.schema.metadata or {}), b"mobman": json.dumps(manifest).encode()}
    table = table.cast(pa.schema(fields, metadata=meta))
    floats = [f.name for f in table.schema if pa.types.is_floating(f.type)]
    with atomic_path(path) as tmp:
        # byte-stream-split floats compress ~35% better under zstd than dictionary pages
        pq.write_table(table, tmp, compression="zstd",
                       use_dictionary=[c for c in ("run", "label") if c in df],
                       use_byte_stream_split=floats)


def write_csv(items, is_dict: bool, path: Path) -> None:
    """Write runs to one CSV file and its sidecar ``FILE.csv.json``.

    Parameters
    ----------
    items : list of (str, key, SimulationResult)
        The runs.
    is_dict : bool
        Whether a dict was written.
    path : pathlib.Path
        The CSV; the pair is replaced as :mod:`mobman.export.sidecar` describes.
    """
    df, manifest = _table_and_manifest(items, is_dict)
    # floats as repr (pandas' default): they read back exactly
    write_csv_pair(path, manifest, lambda tmp: df.to_csv(tmp, index=False, na_rep="NaN"))


def _runs_of(df, manifest: dict) -> tuple[bool, dict]:
    """Split a table read back into its runs.

    Parameters
    ----------
    df : pandas.DataFrame
        The whole table.
    manifest : dict
        Its manifest.

    Returns
    -------
    is_dict : bool
        Whether a dict was written.
    runs : dict
        ``{run name: (original key, FlatResult)}``.
    """
    out = {}
    for run in manifest["runs"]:
        part = df[df["run"] == run["name"]].reset_index(drop=True) if manifest["is_dict"] else df
        out[run["name"]] = (key_from_json(run["key"]),
                            _from_table(part, run["layout"], run["per_sample"]))
    return manifest["is_dict"], out


def read_parquet(path: Path) -> tuple[bool, dict]:
    """Read a Parquet file written by :func:`write_parquet`.

    Parameters
    ----------
    path : pathlib.Path
        The file.

    Returns
    -------
    is_dict : bool
        Whether a dict was written.
    runs : dict
        ``{run name: (original key, FlatResult)}``.

    Raises
    ------
    MobmanInputError
        A Parquet file without mobman's schema metadata.
    """
    pq = require("pyarrow.parquet", "reading Parquet files")
    table = pq.read_table(path)
    raw = (table.schema.metadata or {}).get(b"mobman")
    if raw is None:
        raise MobmanInputError(f"{path}: not a mobman export (no 'mobman' schema metadata)")
    return _runs_of(table.to_pandas(), json.loads(raw))


def read_csv(path: Path) -> tuple[bool, dict]:
    """Read a CSV file written by :func:`write_csv` (with its sidecar).

    Parameters
    ----------
    path : pathlib.Path
        The CSV.

    Returns
    -------
    is_dict : bool
        Whether a dict was written.
    runs : dict
        ``{run name: (original key, FlatResult)}``.

    Raises
    ------
    MobmanInputError
        A missing sidecar or one that describes another table.
    """
    import pandas as pd

    manifest = read_sidecar(path)
    numeric = [c for run in manifest["runs"] for b in run["layout"]["blocks"]
               for c in b["columns"]]
    # only numeric columns parse "NaN"; a sample label "NA" stays a string
    # pandas >= 3 parses floats exactly by default and deprecates the option
    exact = {"float_precision": "round_trip"} if int(pd.__version__.split(".")[0]) < 3 else {}
    df = pd.read_csv(path, keep_default_na=False, na_values={c: ["NaN"] for c in numeric},
                     dtype={"label": str, "run": str}, **exact)
    return _runs_of(df, manifest)
