"""NetCDF-4 through xarray: one Dataset per run, dimensions ``sample`` and ``time``.

One variable per scalar series (named as the table columns) with CF ``units`` and
``long_name``; per-sample outcome variables; the layout as the global attribute
``mobman_layout``. A dict of results is one group per run, listed by the root's
``mobman_runs`` attribute.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from mobman.errors import MobmanInputError
from mobman.export import deps
from mobman.export.flatten import flatten, key_from_json, key_json
from mobman.export.model import (
    LONG_NAMES,
    STATE_LABELS,
    STATE_UNITS,
    FlatResult,
    block_from_layout,
    flat_from_parts,
)


def _outcome_variables(flat: FlatResult) -> dict[str, Any]:
    """Return the per-sample variables of a result's Dataset.

    Parameters
    ----------
    flat : FlatResult
        The result.

    Returns
    -------
    dict
        ``success`` (int8 flag), ``failed_at_s`` (s), ``failure``, ``message``,
        ``last_state (sample, state)`` and one ``metric.<name>`` per metric, as
        ``(dims, values[, attrs])`` tuples.
    """
    data: dict[str, Any] = {
        "success": (("sample",), flat.success.astype(np.int8),
                    {"flag_values": "0 1", "flag_meanings": "failed ok"}),
        "failed_at_s": (("sample",), flat.failed_at_s, {"units": "s"}),
        "failure": (("sample",), flat.failure, {"long_name": "mobman.plants.base.Failure code"}),
        "message": (("sample",), np.asarray(flat.message, dtype=object)),
        "last_state": (("sample", "state"), flat.last_state, {"units": " ".join(STATE_UNITS)}),
    }
    for k, v in flat.metrics.items():
        data[f"metric.{k}"] = (("sample",), v)
    return data


def to_xarray(result):  # -> xarray.Dataset
    """Return the :class:`xarray.Dataset` of one result (see :mod:`mobman.export`).

    Parameters
    ----------
    result : SimulationResult or FlatResult
        The result.

    Returns
    -------
    xarray.Dataset
        Dimensions ``sample``, ``time`` (and ``state``); one variable per scalar series
        with ``units`` and ``long_name``; per-sample outcome variables.

    Raises
    ------
    MissingExtraError
        Without xarray.
    """
    xr = deps.require("xarray", "xarray export")
    flat = result if isinstance(result, FlatResult) else flatten(result)
    data: dict[str, Any] = {}
    for b in flat.blocks:
        for j, c in enumerate(b.columns):
            attrs = {"units": b.units[j], "block": b.name, "component": b.labels[j],
                     "long_name": LONG_NAMES.get(c, c)}
            data[c] = (("sample", "time"), np.ascontiguousarray(b.values[..., j]), attrs)
    data.update(_outcome_variables(flat))
    coords = {
        "time": ("time", flat.t, {"units": "s", "long_name": "time"}),
        "sample": ("sample", np.arange(flat.nbatch, dtype=np.int64)),
        "label": ("sample", np.asarray(flat.sample_labels, dtype=object)),
        "state": ("state", np.asarray(STATE_LABELS, dtype=object)),
    }
    # NetCDF attributes are scalars or strings: the nested facts travel in the layout JSON
    attrs = {"mobman_layout": json.dumps(flat.layout()),
             **{k: v for k, v in flat.attrs.items()
                if isinstance(v, (str, float, int)) and not isinstance(v, bool)}}
    return xr.Dataset(data, coords=coords, attrs=attrs)


def from_xarray(ds) -> FlatResult:
    """Return the :class:`FlatResult` of a dataset made by :func:`to_xarray`.

    Parameters
    ----------
    ds : xarray.Dataset
        A dataset with the ``mobman_layout`` attribute.

    Returns
    -------
    FlatResult
        The result's view; :func:`mobman.export.read` turns it into a result.

    Raises
    ------
    MobmanInputError
        A dataset without ``mobman_layout``.
    """
    if "mobman_layout" not in ds.attrs:
        raise MobmanInputError("dataset is not a mobman export (no 'mobman_layout' attribute)")
    layout = json.loads(ds.attrs["mobman_layout"])
    nb, nt = int(layout["nbatch"]), int(layout["nt"])
    blocks = []
    for b in layout["blocks"]:
        values = np.empty((nb, nt, len(b["columns"])))
        for j, c in enumerate(b["columns"]):
            values[..., j] = ds[c].values
        blocks.append(block_from_layout(b, values))
    ps = {
        "success": ds["success"].values.astype(bool), "failed_at_s": ds["failed_at_s"].values,
        "failure": ds["failure"].values, "message": [str(m) for m in ds["message"].values],
        "sample_labels": [str(s) for s in ds["label"].values],
        "last_state": ds["last_state"].values,
        "metrics": {n[len("metric."):]: ds[n].values for n in ds.data_vars
                    if n.startswith("metric.")},
    }
    return flat_from_parts(ds["time"].values, blocks, ps, layout["attrs"])


def to_netcdf(ds, path: Path, engine: str, **kw) -> None:
    """Write a Dataset with its float variables deflated (lossless, ~25% smaller).

    Parameters
    ----------
    ds : xarray.Dataset
        The dataset.
    path : pathlib.Path
        The file (a temporary of :func:`mobman.io.atomic_path`).
    engine : str
        ``netcdf4`` or ``h5netcdf``.
    **kw
        Passed to :meth:`xarray.Dataset.to_netcdf` (``mode``, ``group``).
    """
    # the shuffle filter groups the floats' bytes by significance before zlib
    encoding = {v: {"zlib": True, "complevel": 4, "shuffle": True}
                for v in ds.variables if ds[v].dtype.kind == "f"}
    ds.to_netcdf(path, engine=engine, encoding=encoding, **kw)


def write_nc(items, is_dict: bool, path: Path) -> None:
    """Write runs to one NetCDF-4 file (a dict: one group per run).

    Parameters
    ----------
    items : list of (str, key, SimulationResult)
        The runs.
    is_dict : bool
        Whether a dict was written.
    path : pathlib.Path
        The file, written atomically.

    Raises
    ------
    MissingExtraError
        Without xarray or a NetCDF-4 library.
    """
    from mobman.io import atomic_path

    engine = deps.netcdf_engine()
    xr = deps.require("xarray", "writing NetCDF files")
    with atomic_path(path) as tmp:
        if not is_dict:
            to_netcdf(to_xarray(items[0][2]), tmp, engine)
            return
        runs = [{"name": n, "key": key_json(k)} for n, k, _ in items]
        xr.Dataset(attrs={"mobman_runs": json.dumps(runs)}).to_netcdf(tmp, engine=engine,
                                                                      mode="w")
        for name, _, res in items:
            to_netcdf(to_xarray(res), tmp, engine, mode="a", group=name)


def read_nc(path: Path) -> tuple[bool, dict]:
    """Read a NetCDF file written by :func:`write_nc`.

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
    MissingExtraError
        Without xarray or a NetCDF-4 library.
    """
    xr = deps.require("xarray", "reading NetCDF files")
    engine = deps.netcdf_engine()
    root = xr.load_dataset(path, engine=engine)
    if "mobman_runs" in root.attrs:
        out = {}
        for run in json.loads(root.attrs["mobman_runs"]):
            ds = xr.load_dataset(path, engine=engine, group=run["name"])
            out[run["name"]] = (key_from_json(run["key"]), from_xarray(ds))
        return True, out
    return False, {"": (None, from_xarray(root))}
