"""MATLAB ``.mat`` (format 5, ``scipy.io.savemat``): time along the first dimension.

``t (nt, 1)``; each block ``(nt, k, nbatch)`` as MATLAB's ``lsim`` / ``step`` lay out
their outputs; structs ``signals``, ``labels``, ``units``, ``metrics``, ``info``; the
per-sample outcome as ``(nbatch, 1)`` columns, with ``failure_codes`` and
``failure_meanings`` (the legend of the ``failure`` codes). A dict of results is one struct per run
under ``runs`` with MATLAB-safe field names (``run_names`` maps them back).
"""

from __future__ import annotations

import io
import json
import re
from pathlib import Path
from typing import Any

import numpy as np

from mobman.errors import MobmanInputError
from mobman.export.flatten import flatten, key_from_json, key_json
from mobman.export.model import FlatResult, FloatArray, block_from_layout, flat_from_parts

#: ``savemat`` options of every mobman ``.mat`` file (compressed, 1-D arrays as columns).
SAVEMAT_OPTIONS = {"do_compression": True, "oned_as": "column", "long_field_names": True}


def cellstr(items) -> np.ndarray:
    """Return strings as a MATLAB cell array column (``cellstr``).

    Parameters
    ----------
    items : iterable of str
        The strings.

    Returns
    -------
    ndarray of object, shape (n, 1)
        ``savemat`` writes it as an ``n x 1`` cell of char arrays.
    """
    items = list(items)
    arr = np.empty((len(items), 1), dtype=object)
    for i, s in enumerate(items):
        arr[i, 0] = str(s)
    return arr


def _time_first(values: FloatArray) -> FloatArray:
    """Return ``(nbatch, nt, k)`` values as MATLAB's ``(nt, k, nbatch)``.

    Parameters
    ----------
    values : ndarray, shape (nbatch, nt, k)
        A block's numbers.

    Returns
    -------
    ndarray, shape (nt, k, nbatch)
        A contiguous copy.
    """
    return np.ascontiguousarray(np.transpose(values, (1, 2, 0)))


def matlab_name(name: str, taken: set[str]) -> str:
    """Return a MATLAB-safe, unique struct field name for ``name``.

    Parameters
    ----------
    name : str
        A run or column name (``robust/inertia_floor``, ``plant.actual.m0``).
    taken : set of str
        Names already used in the struct; the result is added to it.

    Returns
    -------
    str
        Letters, digits and ``_``, starting with a letter, at most 60 characters
        (``savemat``'s ``long_field_names`` limit is 63), suffixed ``_1``, ``_2`` ... when
        taken.
    """
    base = re.sub(r"\W", "_", name)
    if not base or not base[0].isalpha():
        base = "r_" + base
    base = base[:60]
    out, i = base, 1
    while out in taken:
        out, i = f"{base[:56]}_{i}", i + 1
    taken.add(out)
    return out


def failure_legend() -> tuple[np.ndarray, np.ndarray]:
    """Return the legend of the ``failure`` codes: :class:`mobman.plants.base.Failure`.

    Returns
    -------
    failure_codes : ndarray of int8, shape (n, 1)
        ``0 .. 4``.
    failure_meanings : ndarray of object, shape (n, 1)
        The members' names, lower case (``ok``, ``singular_mass_matrix``, ``non_finite``,
        ``diverged``, ``plant_error``; the NetCDF ``flag_meanings``), as a cellstr:
        ``failure_meanings{failure(i) + 1}`` in MATLAB names sample ``i``'s code.
    """
    from mobman.plants.base import Failure

    codes = np.array([[f.value] for f in Failure], dtype=np.int8)
    return codes, cellstr(f.name.lower() for f in Failure)


def to_mat_dict(result) -> dict[str, Any]:
    """Return the MATLAB variables of one result, as ``scipy.io.savemat`` takes them.

    Parameters
    ----------
    result : SimulationResult or FlatResult
        The result.

    Returns
    -------
    dict
        ``t (nt, 1)``, ``x``, ``tau``, references and ``controller_state`` as ``(nt, k,
        nbatch)``, structs ``signals``, ``labels``, ``units``, ``metrics``, ``info``, and
        the per-sample columns (:mod:`mobman.export`) with the legend of ``failure``
        (``failure_codes``, ``failure_meanings``: :func:`failure_legend`).
    """
    flat = result if isinstance(result, FlatResult) else flatten(result)
    nb = flat.nbatch
    out: dict[str, Any] = {"t": flat.t.reshape(-1, 1)}
    labels: dict[str, Any] = {"t": cellstr(["t"])}
    units: dict[str, Any] = {"t": cellstr(["s"])}
    signals, sig_labels, sig_units = {}, {}, {}
    for b in flat.blocks:
        if b.kind == "signal":
            signals[b.name] = _time_first(b.values)
            sig_labels[b.name], sig_units[b.name] = cellstr(b.labels), cellstr(b.units)
        else:
            out[b.name] = _time_first(b.values)
            labels[b.name], units[b.name] = cellstr(b.labels), cellstr(b.units)
    out["signals"], labels["signals"], units["signals"] = signals, sig_labels, sig_units
    out["labels"], out["units"] = labels, units
    out["sample_labels"] = cellstr(flat.sample_labels)
    out["success"] = flat.success.reshape(nb, 1)
    out["failed_at_s"] = flat.failed_at_s.reshape(nb, 1)
    out["failure"] = flat.failure.reshape(nb, 1)
    out["failure_codes"], out["failure_meanings"] = failure_legend()
    out["message"] = cellstr(flat.message)
    out["last_state"] = flat.last_state
    out["metrics"] = {k: np.asarray(v, float).reshape(nb, 1) for k, v in flat.metrics.items()}
    a = flat.attrs
    out["info"] = {"controller": a["controller"], "plant": a["plant"],
                   "control_period": a["control_period"], "mode": a["mode"],
                   "mobman_version": a["mobman_version"],
                   "layout": json.dumps(flat.layout()),
                   "per_sample": json.dumps(flat.per_sample())}
    return out


def save_mat(mdict: dict[str, Any], path: Path) -> None:
    """Write MATLAB variables to a ``.mat`` file, atomically.

    Parameters
    ----------
    mdict : dict
        Variables as ``scipy.io.savemat`` takes them.
    path : pathlib.Path
        The file.
    """
    from scipy.io import savemat

    from mobman.io import atomic_path

    # serialised in memory first: a savemat error then leaves not even a temporary
    buf = io.BytesIO()
    savemat(buf, mdict, **SAVEMAT_OPTIONS)
    with atomic_path(path) as tmp:
        tmp.write_bytes(buf.getvalue())


def write_mat(items, is_dict: bool, path: Path) -> None:
    """Write runs to one ``.mat`` file (a dict: one struct per run under ``runs``).

    Parameters
    ----------
    items : list of (str, key, SimulationResult)
        The runs.
    is_dict : bool
        Whether a dict was written.
    path : pathlib.Path
        The file, written atomically.
    """
    if is_dict:
        taken: set[str] = set()
        runs, names = {}, []
        for name, key, res in items:
            field = matlab_name(name, taken)
            runs[field] = to_mat_dict(res)
            names.append({"field": field, "name": name, "key": key_json(key)})
        mdict = {"runs": runs, "run_names": cellstr([n["name"] for n in names]),
                 "run_fields": cellstr([n["field"] for n in names]),
                 "mobman_runs": json.dumps(names)}
    else:
        mdict = to_mat_dict(items[0][2])
    save_mat(mdict, path)


def _from_mat_struct(m: dict) -> FlatResult:
    """Return the :class:`FlatResult` of one run's MATLAB variables.

    Parameters
    ----------
    m : dict
        The variables, as ``loadmat(..., simplify_cells=True)`` gives them.

    Returns
    -------
    FlatResult
        The view.
    """
    info = m["info"]
    layout = json.loads(info["layout"])
    per_sample = json.loads(info["per_sample"])
    nb, nt = int(layout["nbatch"]), int(layout["nt"])
    blocks = []
    for b in layout["blocks"]:
        k = len(b["columns"])
        raw = m["signals"][b["name"]] if b["kind"] == "signal" else m[b["name"]]
        # MATLAB drops trailing singletons: reshape restores (nt, k, nbatch) first
        values = np.transpose(np.asarray(raw, float).reshape(nt, k, nb), (2, 0, 1))
        blocks.append(block_from_layout(b, np.ascontiguousarray(values)))
    # the numbers come from the MATLAB variables, the JSON only carries strings and flags
    ps = dict(per_sample)
    ps["failed_at_s"] = np.asarray(m["failed_at_s"], float).reshape(nb)
    ps["last_state"] = np.asarray(m["last_state"], float).reshape(nb, -1)
    ps["metrics"] = {k: np.asarray(v, float).reshape(nb)
                     for k, v in (m.get("metrics") or {}).items()}
    ps["success"] = np.asarray(m["success"], bool).reshape(nb)
    return flat_from_parts(np.asarray(m["t"], float).reshape(nt), blocks, ps, layout["attrs"])


def read_mat(path: Path) -> tuple[bool, dict]:
    """Read a ``.mat`` file written by :func:`write_mat`.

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
        A ``.mat`` file without mobman's ``info.layout``.
    """
    from scipy.io import loadmat

    m = loadmat(path, simplify_cells=True)
    if "mobman_runs" in m:
        out = {}
        for run in json.loads(m["mobman_runs"]):
            out[run["name"]] = (key_from_json(run["key"]),
                                _from_mat_struct(m["runs"][run["field"]]))
        return True, out
    if "info" not in m or "layout" not in m["info"]:
        raise MobmanInputError(f"{path}: not a mobman export (no info.layout)")
    return False, {"": (None, _from_mat_struct(m))}
