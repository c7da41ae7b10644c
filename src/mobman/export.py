"""Exports of simulation results: Parquet, xarray / NetCDF, MATLAB ``.mat`` and CSV.

One result (:class:`~mobman.simulation.SimulationResult`, a batch of ``nbatch``
samples) or a dict of results (``{name or (controller, variant): result}``, e.g. what
:func:`mobman.runner.run_scenario` returns) is written to one file::

    mobman.export.write(result_or_results, "run.parquet")        # format from the suffix
    back = mobman.export.read("run.parquet")                     # a result, or the dict

Every format keeps every number bit for bit (a round trip returns equal arrays) and
records its layout (which columns form which block, labels, units) so :func:`read`
rebuilds the result. Files are written whole or not at all (a temporary name in the
same folder, then ``os.replace``).

Layouts (the user's view; ``k`` is a block's number of components):

``parquet`` (default) and ``csv``
    A long table, one row per (``run``,) ``sample``, ``t``: columns ``sample``,
    ``label``, ``t`` then the state (``x, y, phi, theta1, theta2, v, omega,
    theta1_dot, theta2_dot``), the torques (``tau_right, tau_left, tau_1, tau_2``), the
    references (``x_r, y_r, phi_r, v_r, omega_r, theta1_d, theta2_d``), the controller
    signals as ``<signal>.<label>`` (``nu_d.v_d``, ``e_arm.e_link1``, ...) and the
    controller state (``Theta1_hat_0`` ...). Parquet stores each column's unit in its
    field metadata (``unit``) and the per-sample outcome (``success``, ``failed_at_s``,
    ``message``, ``metrics``) in the schema metadata key ``mobman`` (JSON); CSV keeps
    these in a sidecar ``FILE.csv.json`` (the CSV itself stays plain for pandas, R and
    spreadsheets, and is written after the sidecar, so its presence means both are
    complete). Read it with ``pandas.read_parquet`` / ``pandas.read_csv``, DuckDB,
    polars, R ``arrow``, or MATLAB ``parquetread`` (R2019a+).
``nc`` (NetCDF-4, via xarray)
    A :class:`xarray.Dataset` with dimensions ``sample`` and ``time``: one variable per
    scalar series, named as the table columns, with ``units`` and ``long_name``
    attributes (CF style: ``ds["theta1"].sel(sample=0).plot()`` labels its axes);
    coordinates ``time`` (s), ``sample`` and ``label``; per-sample variables
    ``success``, ``failed_at_s``, ``failure``, ``message``, ``last_state (sample,
    state)``, ``metric.<name>``; run facts as global attributes.
    ``ds[["x", "y", "phi"]].to_array("signal")`` gives a ``(signal, sample, time)``
    stack. A dict of results goes into one group
    per run (``xr.open_dataset(path, group="robust_adaptive/inertia_floor")``).
``mat`` (MATLAB, ``scipy.io.savemat``, format 5)
    Time along the first dimension as MATLAB's own ``lsim`` / ``step`` do: ``t``
    ``(nt, 1)`` column vector (s); ``x (nt, 9, nbatch)``, ``tau (nt, 4, nbatch)``,
    ``q_vd (nt, 3, nbatch)``, ``nu_r``, ``q_rd``, ``controller_state (nt, ns,
    nbatch)``, and a struct ``signals`` with one ``(nt, k, nbatch)`` field per
    controller signal (MATLAB drops the trailing singleton: one sample is ``(nt, k)``).
    Structs ``labels`` and ``units`` mirror these names with cell arrays of strings
    (``units.x{3}`` is ``'rad'``). Per sample (rows): ``sample_labels`` (cellstr,
    ``(nbatch, 1)``), ``success`` (logical), ``failed_at_s``, ``failure`` (int8),
    ``message`` (cellstr), ``last_state (nbatch, 9)``, struct ``metrics`` of
    ``(nbatch, 1)`` columns; struct ``info`` (``controller``, ``plant``,
    ``control_period`` (s), ``mode``, ``mobman_version``). A dict of results is one
    struct per run under ``runs`` (field names made MATLAB-safe, ``run_names`` maps them
    back).

Campaigns (a ``mobman campaign run`` folder; :func:`write_campaign`, :func:`read_campaign`,
``mobman export CAMPAIGN_DIR --out FILE``): the rows table, one row per (config, sample),
as one Parquet or CSV file; a NetCDF Dataset with dimensions ``config`` and ``sample``
(outcomes and metrics ``(config, sample)``, sampled inputs ``(sample,)``); MATLAB struct
``outcomes`` of ``(nsample, nconfig)`` matrices (column j is config j,
``config_labels{j}``), struct ``inputs`` of ``(nsample, 1)`` columns. Each keeps the
campaign's ``campaign.json`` and column types, and reads back to the same rows.

Optional dependencies raise :class:`~mobman.errors.MissingExtraError` with an install
hint: ``pyarrow`` (parquet), ``xarray`` and ``netCDF4`` or ``h5netcdf`` (nc); extra
``mobman[export]``. ``.mat`` and ``.csv`` need only scipy and pandas.
"""

from __future__ import annotations

import contextlib
import dataclasses
import io
import json
import os
import re
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from mobman.errors import MissingExtraError, MobmanInputError

FloatArray = npt.NDArray[np.float64]

FORMATS = ("parquet", "nc", "mat", "csv")
#: Default format of ``mobman run`` time series: Parquet (see :data:`DEFAULT_FORMAT_REASON`).
DEFAULT_FORMAT = "parquet"
DEFAULT_FORMAT_REASON = (
    "Parquet: columnar and compressed (zstd), typed, one self-describing file with units, "
    "read by pandas, polars, DuckDB, R and MATLAB (parquetread) alike; needs only pyarrow, "
    "where NetCDF needs xarray plus a NetCDF library"
)
SUFFIXES = {".parquet": "parquet", ".pq": "parquet", ".nc": "nc", ".nc4": "nc", ".mat": "mat", ".csv": "csv"}
FORMAT_VERSION = 1

STATE_LABELS = ("x", "y", "phi", "theta1", "theta2", "v", "omega", "theta1_dot", "theta2_dot")
STATE_UNITS = ("m", "m", "rad", "rad", "rad", "m/s", "rad/s", "rad/s", "rad/s")
TORQUE_LABELS = ("tau_right", "tau_left", "tau_1", "tau_2")
REFERENCE_BLOCKS = {
    "q_vd": (("x_r", "y_r", "phi_r"), ("m", "m", "rad")),
    "nu_r": (("v_r", "omega_r"), ("m/s", "rad/s")),
    "q_rd": (("theta1_d", "theta2_d"), ("rad", "rad")),
}
#: Labels and units of the paper controllers' signals, used when the controller's
#: registry entry does not declare them (results from before the registry).
KNOWN_SIGNALS = {
    "nu_d": (("v_d", "omega_d"), ("m/s", "rad/s")),
    "e_platform": (("e1", "e2", "e3"), ("m", "m", "rad")),
    "e_arm": (("e_link1", "e_link2"), ("rad", "rad")),
    "z": (("z_v", "z_omega"), ("m/s", "rad/s")),
    "r": (("r1", "r2"), ("rad/s", "rad/s")),
    "tau_bar_v": (("force", "moment"), ("N", "N m")),
}
LONG_NAMES = {
    "x": "x of the arm base C", "y": "y of the arm base C", "phi": "platform heading",
    "theta1": "joint 1 angle", "theta2": "joint 2 angle", "v": "forward speed of C",
    "omega": "yaw rate", "theta1_dot": "joint 1 rate", "theta2_dot": "joint 2 rate",
    "tau_right": "right wheel torque", "tau_left": "left wheel torque",
    "tau_1": "joint 1 torque", "tau_2": "joint 2 torque",
    "x_r": "reference x of C", "y_r": "reference y of C", "phi_r": "reference heading",
    "v_r": "reference speed", "omega_r": "reference yaw rate",
    "theta1_d": "joint 1 reference", "theta2_d": "joint 2 reference",
}
_LEGACY_SIGNALS = ("nu_d", "e_platform", "e_arm", "z", "r", "tau_bar_v")
_RESERVED_COLUMNS = ("run", "sample", "label", "t")


# --------------------------------------------------------------------------- model


@dataclass(frozen=True)
class Block:
    """One group of columns of a result (the state, the torques, a reference, a signal).

    Parameters
    ----------
    name : str
        Block name: ``x``, ``tau``, ``q_vd``, ``nu_r``, ``q_rd``, a signal name, or
        ``controller_state``.
    kind : str
        ``state``, ``input``, ``reference``, ``signal`` or ``controller_state``.
    values : ndarray, shape (nbatch, nt, k)
        The numbers, SI units.
    labels : tuple of str, length k
        Component labels (``v_d``, ``omega_d``, ...).
    units : tuple of str, length k
        Component units (``m/s``, ``rad/s``, ...; ``""`` when unknown).
    columns : tuple of str, length k
        The table column of each component (``x``, ``nu_d.v_d``, ...).
    description : str, optional
        What the block is (a signal's registry description).
    """

    name: str
    kind: str
    values: FloatArray
    labels: tuple[str, ...]
    units: tuple[str, ...]
    columns: tuple[str, ...]
    description: str = ""


@dataclass
class FlatResult:
    """A format-neutral view of one :class:`~mobman.simulation.SimulationResult`.

    Parameters
    ----------
    t : ndarray, shape (nt,)
        Recorded instants, s.
    blocks : list of Block
        The time series, in table order.
    success : ndarray of bool, shape (nbatch,)
        Whether each sample ran to the end.
    failed_at_s : ndarray, shape (nbatch,)
        Failure time, s (NaN where none).
    failure : ndarray of int8, shape (nbatch,)
        :class:`mobman.plants.base.Failure` code per sample.
    message : list of str
        Failure message per sample (``""`` where none).
    sample_labels : list of str
        Label per sample.
    last_state : ndarray, shape (nbatch, 9)
        Last good canonical state per sample.
    metrics : dict of str to ndarray, shape (nbatch,)
        Per-sample metrics accumulated by the simulator.
    attrs : dict
        Run facts: controller, plant, control period (s), mode, reference batch sizes,
        mobman version, other scalar fields of the result.
    """

    t: FloatArray
    blocks: list[Block]
    success: npt.NDArray[np.bool_]
    failed_at_s: FloatArray
    failure: npt.NDArray[np.int8]
    message: list[str]
    sample_labels: list[str]
    last_state: FloatArray
    metrics: dict[str, FloatArray]
    attrs: dict[str, Any]

    @property
    def nbatch(self) -> int:
        """int: Number of samples."""
        return int(self.success.shape[0])

    def block(self, name: str) -> Block:
        """Return the block called ``name``.

        Parameters
        ----------
        name : str
            Block name (``x``, ``tau``, ``q_vd``, a signal name, ...).

        Returns
        -------
        Block
            The block; ``KeyError`` when there is none.
        """
        for b in self.blocks:
            if b.name == name:
                return b
        raise KeyError(name)

    def layout(self) -> dict[str, Any]:
        """Return the JSON-able layout from which a reader rebuilds the result.

        Returns
        -------
        dict
            Format version, ``nt``, ``nbatch``, each block's name, kind, labels, units,
            columns and description, and ``attrs``.
        """
        return {
            "format_version": FORMAT_VERSION,
            "nt": int(self.t.size),
            "nbatch": self.nbatch,
            "blocks": [
                {"name": b.name, "kind": b.kind, "labels": list(b.labels), "units": list(b.units),
                 "columns": list(b.columns), "description": b.description}
                for b in self.blocks
            ],
            "attrs": self.attrs,
        }

    def per_sample(self) -> dict[str, Any]:
        """Return the per-sample outcome as JSON-able lists.

        Returns
        -------
        dict
            ``sample_labels``, ``success``, ``failed_at_s``, ``failure``, ``message``,
            ``last_state`` and ``metrics`` (floats round-trip exactly through ``repr``).
        """
        return {
            "sample_labels": list(self.sample_labels),
            "success": [bool(s) for s in self.success],
            "failed_at_s": [float(v) for v in self.failed_at_s],
            "failure": [int(v) for v in self.failure],
            "message": list(self.message),
            "last_state": self.last_state.tolist(),
            "metrics": {k: [float(v) for v in np.asarray(a, float).ravel()] for k, a in self.metrics.items()},
        }


def _controller_spec(controller: str):
    """The controller's registry entry (``None`` if unregistered or no registry)."""
    try:
        from mobman import registry  # absent in trees from before the registry
    except ImportError:
        return None
    controllers = getattr(registry, "CONTROLLERS", {})
    try:
        return controllers[controller] if controller in controllers else None
    except Exception:  # noqa: BLE001 - a broken third-party entry point must not stop an export
        return None


def _signal_specs(specs) -> dict[str, tuple[tuple[str, ...], tuple[str, ...], str]]:
    """Labels, units and description of each ``SignalSpec`` in ``specs``."""
    return {s.name: (tuple(s.labels), tuple(s.units), getattr(s, "description", "")) for s in (specs or ())}


def _default_state_labels(ns: int) -> tuple[str, ...]:
    if ns == 8:
        return tuple(f"Theta{b + 1}_hat_{j}" for b in range(2) for j in range(4))
    return tuple(f"c{j}" for j in range(ns))


def _broadcast_reference(a: FloatArray, nb: int, nt: int, k: int, name: str) -> FloatArray:
    """``(nbatch, nt, k)`` from a per-sample ``(nbatch|1, nt, k)`` or a shared ``(nt, k)`` reference."""
    a = np.asarray(a, float)
    if a.ndim == 2:  # shared reference (nt, k) of results from before per-sample references
        a = a[None]
    if a.ndim != 3 or a.shape[1:] != (nt, k) or a.shape[0] not in (1, nb):
        raise MobmanInputError(f"result.{name} must have shape (nbatch|1, {nt}, {k}), got {a.shape}")
    return np.broadcast_to(a, (nb, nt, k))


def flatten(result) -> FlatResult:
    """Return the :class:`FlatResult` of a simulation result.

    Parameters
    ----------
    result : SimulationResult
        A result with ``signals`` / ``controller_state`` / per-sample references
        ``(nbatch|1, nt, k)``, or an older one (``nu_d``, ..., ``theta_hat``, shared
        ``(nt, k)`` references).

    Returns
    -------
    FlatResult
        Its blocks with labels and units (from the result's ``signal_specs``, else the
        controller's registry entry, else the paper's signals), outcome and facts.
    """
    t = np.asarray(result.t, float)
    x = np.asarray(result.x, float)
    if x.ndim != 3 or x.shape[2] != 9 or x.shape[1] != t.size:
        raise MobmanInputError(f"result.x must have shape (nbatch, {t.size}, 9), got {x.shape}")
    nb, nt = x.shape[:2]
    controller = str(getattr(result, "controller", "") or "")
    blocks = [Block("x", "state", x, STATE_LABELS, STATE_UNITS, STATE_LABELS),
              Block("tau", "input", np.asarray(result.tau, float), TORQUE_LABELS, ("N m",) * 4, TORQUE_LABELS)]
    ref_batch = {}
    for name, (labels, units) in REFERENCE_BLOCKS.items():
        raw = np.asarray(getattr(result, name), float)
        values = _broadcast_reference(raw, nb, nt, len(labels), name)
        ref_batch[name] = 0 if raw.ndim == 2 else int(raw.shape[0])
        blocks.append(Block(name, "reference", np.ascontiguousarray(values), labels, units, labels))

    signals = getattr(result, "signals", None)
    if not isinstance(signals, Mapping):
        signals = {k: getattr(result, k) for k in _LEGACY_SIGNALS if getattr(result, k, None) is not None}
    spec = _controller_spec(controller)
    # labels and units: what the result says, else the registry, else the paper's signals
    specs = {**{k: (*v, "") for k, v in KNOWN_SIGNALS.items()}, **_signal_specs(getattr(spec, "signals", ())),
             **_signal_specs(getattr(result, "signal_specs", ()))}
    for name, arr in signals.items():
        arr = np.asarray(arr, float)
        if arr.ndim != 3 or arr.shape[:2] != (nb, nt):
            raise MobmanInputError(f"result.signals[{name!r}] must have shape ({nb}, {nt}, k), got {arr.shape}")
        k = arr.shape[2]
        labels, units, description = specs.get(name, (tuple(f"{j}" for j in range(k)), ("",) * k, ""))
        if len(labels) != k:
            labels, units = tuple(f"{j}" for j in range(k)), ("",) * k
        blocks.append(Block(name, "signal", arr, tuple(labels), tuple(units),
                            tuple(f"{name}.{lab}" for lab in labels), description))

    cs = getattr(result, "controller_state", None)
    if cs is None:
        cs = getattr(result, "theta_hat", np.zeros((nb, nt, 0)))
    cs = np.asarray(cs, float)
    ns = cs.shape[-1]
    state_labels = tuple(getattr(result, "state_labels", None) or getattr(spec, "state_labels", None) or ())
    if len(state_labels) != ns:
        state_labels = _default_state_labels(ns)
    state_units = tuple(getattr(result, "state_units", None) or getattr(spec, "state_units", None) or ())
    if len(state_units) != ns:
        state_units = ("",) * ns
    blocks.append(Block("controller_state", "controller_state", cs, state_labels, state_units, state_labels))
    _check_columns(blocks)

    metrics = getattr(result, "metrics", None) or {}
    attrs = {
        "controller": controller,
        "plant": str(getattr(result, "plant", "") or ""),
        "control_period": float(getattr(result, "control_period", float("nan"))),
        "mode": str(getattr(result, "mode", "") or ""),
        "reference_batch": ref_batch,
        "has_signals_dict": isinstance(getattr(result, "signals", None), Mapping),
        "labels_given": bool(getattr(result, "labels", None)),
        "mobman_version": _version(),
        "extra": _extra_fields(result),
    }
    labels = list(getattr(result, "labels", None) or [str(i) for i in range(nb)])
    return FlatResult(
        t=t, blocks=blocks, success=np.asarray(result.success, bool),
        failed_at_s=np.asarray(result.failed_at_s, float), failure=np.asarray(result.failure, np.int8),
        message=[str(m) for m in result.message], sample_labels=labels,
        last_state=np.asarray(result.last_state, float),
        metrics={k: np.asarray(v, float) for k, v in metrics.items()}, attrs=attrs,
    )


_HANDLED_FIELDS = {"t", "x", "tau", "signals", "controller_state", "q_vd", "nu_r", "q_rd", "success", "failed_at_s",
                   "failure", "message", "last_state", "metrics", "controller", "plant", "labels", "control_period",
                   "mode", "signal_specs", "state_labels", "theta_hat", *_LEGACY_SIGNALS}


def _extra_fields(result) -> dict[str, Any]:
    """Scalar dataclass fields this module does not know by name (``backend``, ``horizon``...),
    kept so a round trip returns them."""
    if not dataclasses.is_dataclass(result):
        return {}
    out = {}
    for f in dataclasses.fields(result):
        v = getattr(result, f.name)
        if f.name not in _HANDLED_FIELDS and isinstance(v, (str, int, float, bool)) and not isinstance(v, np.generic):
            out[f.name] = v
    return out


def _check_columns(blocks: list[Block]) -> None:
    seen: dict[str, str] = {}
    for b in blocks:
        for c in b.columns:
            if c in _RESERVED_COLUMNS or c in seen:
                other = seen.get(c, "the table's index columns")
                raise MobmanInputError(
                    f"column {c!r} of block {b.name!r} collides with {other}; rename the "
                    f"controller's signal or state label"
                )
            seen[c] = f"block {b.name!r}"


def _version() -> str:
    try:
        from mobman import __version__
    except ImportError:  # pragma: no cover
        return ""
    return __version__


def _unflatten(flat: FlatResult):
    """A :class:`~mobman.simulation.SimulationResult` from a :class:`FlatResult`.

    Fills the fields the installed ``SimulationResult`` declares (the signals-dict
    layout or the older one with ``nu_d``, ..., ``theta_hat``).
    """
    from mobman.simulation import SimulationResult

    fields = {f.name: f for f in dataclasses.fields(SimulationResult)}
    blocks = {b.name: b for b in flat.blocks}
    ref_batch = flat.attrs.get("reference_batch", {})
    kw: dict[str, Any] = {"t": flat.t, "x": blocks["x"].values, "tau": blocks["tau"].values}
    new_layout = "signals" in fields
    for name in REFERENCE_BLOCKS:
        v = blocks[name].values
        nb_ref = ref_batch.get(name, 1)
        if not new_layout or nb_ref == 0:
            v = v[0]  # shared reference (nt, k)
        elif nb_ref == 1:
            v = v[:1]
        kw[name] = np.ascontiguousarray(v)
    signals = {b.name: b.values for b in flat.blocks if b.kind == "signal"}
    cs = blocks["controller_state"]
    if new_layout:
        kw["signals"] = signals
        if "controller_state" in fields:
            kw["controller_state"] = cs.values
        if "state_labels" in fields:
            kw["state_labels"] = tuple(cs.labels)
    else:
        for name in _LEGACY_SIGNALS:
            if name in signals:
                kw[name] = signals[name]
        kw["theta_hat"] = cs.values
    a = flat.attrs
    kw.update(
        success=flat.success, failed_at_s=flat.failed_at_s, failure=flat.failure, message=list(flat.message),
        last_state=flat.last_state, controller=a.get("controller", ""), plant=a.get("plant", ""),
        labels=list(flat.sample_labels) if a.get("labels_given", True) else [],
        control_period=a.get("control_period", 0.01), mode=a.get("mode", "zoh"),
    )
    if "metrics" in fields:
        kw["metrics"] = dict(flat.metrics)
    if "signal_specs" in fields:
        from mobman.registry import SignalSpec

        kw["signal_specs"] = tuple(SignalSpec(b.name, tuple(b.labels), tuple(b.units), b.description)
                                   for b in flat.blocks if b.kind == "signal")
    for name, value in (a.get("extra") or {}).items():
        kw.setdefault(name, value)
    kw = {k: v for k, v in kw.items() if k in fields}
    missing = [n for n, f in fields.items() if n not in kw and f.default is dataclasses.MISSING
               and f.default_factory is dataclasses.MISSING and f.init]
    if missing:
        raise MobmanInputError(f"cannot rebuild a SimulationResult: the file has no {', '.join(missing)}")
    return SimulationResult(**kw)


# --------------------------------------------------------------------------- helpers


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary path next to ``path``, moved onto ``path`` on success.

    On an exception the temporary file is removed and ``path`` is untouched (written
    whole or not at all); the temporary name keeps the suffix for writers that read it.

    Parameters
    ----------
    path : str or path-like
        The final file; its folder is created if needed.

    Yields
    ------
    Path
        The temporary file to write.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    # same folder (os.replace stays atomic), hidden, and the suffix kept for writers that read it
    tmp = path.with_name(f".{path.stem}.{os.getpid()}.tmp{path.suffix}")
    try:
        yield tmp
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    finally:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()


def format_of(path: str | os.PathLike, format: str | None = None) -> str:
    """Return the export format of a path.

    Parameters
    ----------
    path : str or path-like
        The file; its suffix names the format (``.parquet``/``.pq``, ``.nc``/``.nc4``,
        ``.mat``, ``.csv``).
    format : str, optional
        One of :data:`FORMATS`; wins over the suffix.

    Returns
    -------
    str
        ``parquet``, ``nc``, ``mat`` or ``csv``.
    """
    if format is not None:
        if format not in FORMATS:
            raise MobmanInputError(f"format must be one of {list(FORMATS)}, got {format!r}")
        return format
    suffix = Path(path).suffix.lower()
    if suffix not in SUFFIXES:
        raise MobmanInputError(
            f"cannot tell the format of {str(path)!r} from its suffix {suffix!r}; "
            f"expected one of {sorted(SUFFIXES)} or format= one of {list(FORMATS)}"
        )
    return SUFFIXES[suffix]


def _require(module: str, purpose: str, extra: str = "export"):
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError:
        raise MissingExtraError(module, extra, purpose) from None


def _netcdf_engine() -> str:
    """``netcdf4`` if installed, else ``h5netcdf`` (both write NetCDF-4 with groups)."""
    import importlib.util

    for engine, module in (("netcdf4", "netCDF4"), ("h5netcdf", "h5netcdf")):
        if importlib.util.find_spec(module) is not None:
            if module == "h5netcdf" and importlib.util.find_spec("h5py") is None:
                continue
            return engine
    raise MissingExtraError("netCDF4", "export", "writing NetCDF files")


def _run_items(results) -> tuple[list[tuple[str, Any, Any]], bool]:
    """``[(run_name, original_key, result)]`` and whether the input was a dict."""
    if isinstance(results, Mapping):
        if not results:
            raise MobmanInputError("results must not be empty")
        items = []
        for key, res in results.items():
            if isinstance(key, str):
                name = key
            elif isinstance(key, tuple) and all(isinstance(k, str) for k in key):
                name = "/".join(key)
            else:
                raise MobmanInputError(f"result keys must be strings or tuples of strings, got {key!r}")
            items.append((name, key, res))
        names = [n for n, _, _ in items]
        if len(set(names)) != len(names):
            raise MobmanInputError(f"run names must be unique, got {names}")
        return items, True
    if not hasattr(results, "x") or not hasattr(results, "t"):
        raise MobmanInputError(f"expected a SimulationResult or a dict of them, got {type(results).__name__}")
    return [("", None, results)], False


def _key_json(key) -> Any:
    return list(key) if isinstance(key, tuple) else key


def _key_from_json(key) -> Any:
    return tuple(key) if isinstance(key, list) else key


# --------------------------------------------------------------------------- tables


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
    nb, nt = int(layout["nbatch"]), int(layout["nt"])
    if len(df) != nb * nt:
        raise MobmanInputError(f"table has {len(df)} rows, the layout says {nb} samples x {nt} times")
    sample = df["sample"].to_numpy()
    if not np.array_equal(sample, np.repeat(np.arange(nb), nt)):
        raise MobmanInputError("table rows must be ordered by sample, then time, as written")
    t = df["t"].to_numpy(dtype=float)[:nt].copy()
    blocks = []
    for b in layout["blocks"]:
        k = len(b["columns"])
        values = np.empty((nb, nt, k))
        for j, c in enumerate(b["columns"]):
            values[..., j] = df[c].to_numpy(dtype=float).reshape(nb, nt)
        blocks.append(_block_from_layout(b, values))
    return _flat_from_parts(t, blocks, per_sample, layout["attrs"])


def _block_from_layout(b: dict, values: FloatArray) -> Block:
    return Block(b["name"], b["kind"], values, tuple(b["labels"]), tuple(b["units"]), tuple(b["columns"]),
                 b.get("description", ""))


def _flat_from_parts(t, blocks, ps: dict, attrs: dict) -> FlatResult:
    nb = len(ps["success"])
    return FlatResult(
        t=np.asarray(t, float), blocks=blocks, success=np.asarray(ps["success"], bool),
        failed_at_s=np.asarray(ps["failed_at_s"], float), failure=np.asarray(ps["failure"], np.int8),
        message=list(ps["message"]), sample_labels=list(ps["sample_labels"]),
        last_state=np.asarray(ps["last_state"], float).reshape(nb, -1),
        metrics={k: np.asarray(v, float) for k, v in ps["metrics"].items()}, attrs=dict(attrs),
    )


def _write_table(items, is_dict: bool, path: Path, fmt: str) -> None:
    import pandas as pd

    frames, manifest_runs = [], []
    for name, key, res in items:
        flat = flatten(res)
        frames.append(to_table(flat, run=name if is_dict else None))
        manifest_runs.append({"name": name, "key": _key_json(key), "layout": flat.layout(),
                              "per_sample": flat.per_sample()})
    manifest = {"mobman_format": FORMAT_VERSION, "is_dict": is_dict, "runs": manifest_runs}
    df = frames[0] if len(frames) == 1 else pd.concat(frames, ignore_index=True)
    if fmt == "parquet":
        pa = _require("pyarrow", "writing Parquet files")
        pq = _require("pyarrow.parquet", "writing Parquet files")
        units = {}
        for run in manifest_runs:
            for b in run["layout"]["blocks"]:
                units.update(zip(b["columns"], b["units"]))
        units["t"] = "s"
        table = pa.Table.from_pandas(df, preserve_index=False)
        fields = [f.with_metadata({"unit": units[f.name]}) if units.get(f.name) else f for f in table.schema]
        meta = {**(table.schema.metadata or {}), b"mobman": json.dumps(manifest).encode()}
        table = table.cast(pa.schema(fields, metadata=meta))
        floats = [f.name for f in table.schema if pa.types.is_floating(f.type)]
        with atomic_path(path) as tmp:
            # byte-stream-split floats compress ~35% better under zstd than dictionary pages
            pq.write_table(table, tmp, compression="zstd", use_dictionary=[c for c in ("run", "label") if c in df],
                           use_byte_stream_split=floats)
    else:
        sidecar = csv_sidecar(path)
        with atomic_path(sidecar) as tmp:
            tmp.write_text(json.dumps(manifest, indent=1))
        with atomic_path(path) as tmp:
            df.to_csv(tmp, index=False, na_rep="NaN")  # floats as repr: they read back exactly


def csv_sidecar(path: str | os.PathLike) -> Path:
    """Return the metadata file that goes with a CSV export.

    Parameters
    ----------
    path : str or path-like
        The CSV file.

    Returns
    -------
    Path
        ``FILE.csv.json``.
    """
    path = Path(path)
    return path.with_name(path.name + ".json")


def _read_table(path: Path, fmt: str):
    import pandas as pd

    if fmt == "parquet":
        pq = _require("pyarrow.parquet", "reading Parquet files")
        table = pq.read_table(path)
        raw = (table.schema.metadata or {}).get(b"mobman")
        if raw is None:
            raise MobmanInputError(f"{path}: not a mobman export (no 'mobman' schema metadata)")
        manifest = json.loads(raw)
        df = table.to_pandas()
    else:
        sidecar = csv_sidecar(path)
        if not sidecar.exists():
            raise MobmanInputError(f"{path}: its metadata file {sidecar.name} is missing")
        manifest = json.loads(sidecar.read_text())
        numeric = [c for run in manifest["runs"] for b in run["layout"]["blocks"] for c in b["columns"]]
        # only numeric columns parse "NaN"; a sample label "NA" stays a string
        # pandas >= 3 parses floats exactly by default and deprecates the option
        exact = {"float_precision": "round_trip"} if int(pd.__version__.split(".")[0]) < 3 else {}
        df = pd.read_csv(path, keep_default_na=False, na_values={c: ["NaN"] for c in numeric},
                         dtype={"label": str, "run": str}, **exact)
    out = {}
    for run in manifest["runs"]:
        part = df[df["run"] == run["name"]].reset_index(drop=True) if manifest["is_dict"] else df
        out[run["name"]] = (_key_from_json(run["key"]), _from_table(part, run["layout"], run["per_sample"]))
    return manifest["is_dict"], out


# --------------------------------------------------------------------------- xarray


def to_xarray(result):  # -> xarray.Dataset
    """Return the :class:`xarray.Dataset` of one result (see the module docstring).

    Parameters
    ----------
    result : SimulationResult or FlatResult
        The result.

    Returns
    -------
    xarray.Dataset
        Dimensions ``sample``, ``time`` (and ``state``); one variable per scalar series
        with ``units`` and ``long_name``; per-sample outcome variables.
    """
    xr = _require("xarray", "xarray export")
    flat = result if isinstance(result, FlatResult) else flatten(result)
    nb = flat.nbatch
    data: dict[str, Any] = {}
    for b in flat.blocks:
        for j, c in enumerate(b.columns):
            attrs = {"units": b.units[j], "block": b.name, "component": b.labels[j],
                     "long_name": LONG_NAMES.get(c, c)}
            data[c] = (("sample", "time"), np.ascontiguousarray(b.values[..., j]), attrs)
    data["success"] = (("sample",), flat.success.astype(np.int8), {"flag_values": "0 1", "flag_meanings": "failed ok"})
    data["failed_at_s"] = (("sample",), flat.failed_at_s, {"units": "s"})
    data["failure"] = (("sample",), flat.failure, {"long_name": "mobman.plants.base.Failure code"})
    data["message"] = (("sample",), np.asarray(flat.message, dtype=object))
    data["last_state"] = (("sample", "state"), flat.last_state, {"units": " ".join(STATE_UNITS)})
    for k, v in flat.metrics.items():
        data[f"metric.{k}"] = (("sample",), v)
    coords = {
        "time": ("time", flat.t, {"units": "s", "long_name": "time"}),
        "sample": ("sample", np.arange(nb, dtype=np.int64)),
        "label": ("sample", np.asarray(flat.sample_labels, dtype=object)),
        "state": ("state", np.asarray(STATE_LABELS, dtype=object)),
    }
    attrs = {"mobman_layout": json.dumps(flat.layout()),
             **{k: v for k, v in flat.attrs.items() if isinstance(v, (str, float, int)) and not isinstance(v, bool)}}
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
        The result's view; :func:`read` turns it into a result.
    """
    if "mobman_layout" not in ds.attrs:
        raise MobmanInputError("dataset is not a mobman export (no 'mobman_layout' attribute)")
    layout = json.loads(ds.attrs["mobman_layout"])
    blocks = []
    for b in layout["blocks"]:
        nb, nt = int(layout["nbatch"]), int(layout["nt"])
        values = np.empty((nb, nt, len(b["columns"])))
        for j, c in enumerate(b["columns"]):
            values[..., j] = ds[c].values
        blocks.append(_block_from_layout(b, values))
    ps = {
        "success": ds["success"].values.astype(bool), "failed_at_s": ds["failed_at_s"].values,
        "failure": ds["failure"].values, "message": [str(m) for m in ds["message"].values],
        "sample_labels": [str(s) for s in ds["label"].values], "last_state": ds["last_state"].values,
        "metrics": {n[len("metric."):]: ds[n].values for n in ds.data_vars if n.startswith("metric.")},
    }
    return _flat_from_parts(ds["time"].values, blocks, ps, layout["attrs"])


def _to_netcdf(ds, path: Path, engine: str, **kw) -> None:
    """Float variables deflated with the shuffle filter (lossless, ~25% smaller)."""
    encoding = {v: {"zlib": True, "complevel": 4, "shuffle": True}
                for v in ds.variables if ds[v].dtype.kind == "f"}
    ds.to_netcdf(path, engine=engine, encoding=encoding, **kw)


def _write_nc(items, is_dict: bool, path: Path) -> None:
    engine = _netcdf_engine()
    _require("xarray", "writing NetCDF files")
    with atomic_path(path) as tmp:
        if not is_dict:
            _to_netcdf(to_xarray(items[0][2]), tmp, engine)
            return
        import xarray as xr

        index = xr.Dataset(attrs={"mobman_runs": json.dumps([{"name": n, "key": _key_json(k)} for n, k, _ in items])})
        index.to_netcdf(tmp, engine=engine, mode="w")
        for name, _, res in items:
            _to_netcdf(to_xarray(res), tmp, engine, mode="a", group=name)


def _read_nc(path: Path):
    xr = _require("xarray", "reading NetCDF files")
    engine = _netcdf_engine()
    root = xr.load_dataset(path, engine=engine)
    if "mobman_runs" in root.attrs:
        out = {}
        for run in json.loads(root.attrs["mobman_runs"]):
            ds = xr.load_dataset(path, engine=engine, group=run["name"])
            out[run["name"]] = (_key_from_json(run["key"]), from_xarray(ds))
        return True, out
    return False, {"": (None, from_xarray(root))}


# --------------------------------------------------------------------------- MATLAB


def _cellstr(items) -> np.ndarray:
    arr = np.empty((len(items), 1), dtype=object)
    for i, s in enumerate(items):
        arr[i, 0] = str(s)
    return arr


def _time_first(values: FloatArray) -> FloatArray:
    """``(nbatch, nt, k)`` -> MATLAB's ``(nt, k, nbatch)``."""
    return np.ascontiguousarray(np.transpose(values, (1, 2, 0)))


def _matlab_name(name: str, taken: set[str]) -> str:
    base = re.sub(r"\W", "_", name)
    if not base or not base[0].isalpha():
        base = "r_" + base
    base = base[:60]
    out, i = base, 1
    while out in taken:
        out, i = f"{base[:56]}_{i}", i + 1
    taken.add(out)
    return out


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
        the per-sample columns (module docstring).
    """
    flat = result if isinstance(result, FlatResult) else flatten(result)
    nb = flat.nbatch
    out: dict[str, Any] = {"t": flat.t.reshape(-1, 1)}
    labels: dict[str, Any] = {"t": _cellstr(["t"])}
    units: dict[str, Any] = {"t": _cellstr(["s"])}
    signals, sig_labels, sig_units = {}, {}, {}
    for b in flat.blocks:
        if b.kind == "signal":
            signals[b.name] = _time_first(b.values)
            sig_labels[b.name], sig_units[b.name] = _cellstr(b.labels), _cellstr(b.units)
        else:
            out[b.name] = _time_first(b.values)
            labels[b.name], units[b.name] = _cellstr(b.labels), _cellstr(b.units)
    out["signals"], labels["signals"], units["signals"] = signals, sig_labels, sig_units
    out["labels"], out["units"] = labels, units
    out["sample_labels"] = _cellstr(flat.sample_labels)
    out["success"] = flat.success.reshape(nb, 1)
    out["failed_at_s"] = flat.failed_at_s.reshape(nb, 1)
    out["failure"] = flat.failure.reshape(nb, 1)
    out["message"] = _cellstr(flat.message)
    out["last_state"] = flat.last_state
    out["metrics"] = {k: np.asarray(v, float).reshape(nb, 1) for k, v in flat.metrics.items()}
    a = flat.attrs
    out["info"] = {"controller": a["controller"], "plant": a["plant"], "control_period": a["control_period"],
                   "mode": a["mode"], "mobman_version": a["mobman_version"],
                   "layout": json.dumps(flat.layout()), "per_sample": json.dumps(flat.per_sample())}
    return out


def _write_mat(items, is_dict: bool, path: Path) -> None:
    from scipy.io import savemat

    if is_dict:
        taken: set[str] = set()
        runs, names = {}, []
        for name, key, res in items:
            field = _matlab_name(name, taken)
            runs[field] = to_mat_dict(res)
            names.append({"field": field, "name": name, "key": _key_json(key)})
        mdict = {"runs": runs, "run_names": _cellstr([n["name"] for n in names]),
                 "run_fields": _cellstr([n["field"] for n in names]), "mobman_runs": json.dumps(names)}
    else:
        mdict = to_mat_dict(items[0][2])
    buf = io.BytesIO()
    savemat(buf, mdict, do_compression=True, oned_as="column", long_field_names=True)
    with atomic_path(path) as tmp:
        tmp.write_bytes(buf.getvalue())


def _from_mat_struct(m: dict) -> FlatResult:
    info = m["info"]
    layout = json.loads(info["layout"])
    per_sample = json.loads(info["per_sample"])
    nb, nt = int(layout["nbatch"]), int(layout["nt"])
    blocks = []
    for b in layout["blocks"]:
        k = len(b["columns"])
        raw = m["signals"][b["name"]] if b["kind"] == "signal" else m[b["name"]]
        values = np.transpose(np.asarray(raw, float).reshape(nt, k, nb), (2, 0, 1))
        blocks.append(_block_from_layout(b, np.ascontiguousarray(values)))
    # the numbers come from the MATLAB variables, the JSON only carries strings and flags
    ps = dict(per_sample)
    ps["failed_at_s"] = np.asarray(m["failed_at_s"], float).reshape(nb)
    ps["last_state"] = np.asarray(m["last_state"], float).reshape(nb, -1)
    ps["metrics"] = {k: np.asarray(v, float).reshape(nb) for k, v in (m.get("metrics") or {}).items()}
    ps["success"] = np.asarray(m["success"], bool).reshape(nb)
    return _flat_from_parts(np.asarray(m["t"], float).reshape(nt), blocks, ps, layout["attrs"])


def _read_mat(path: Path):
    from scipy.io import loadmat

    m = loadmat(path, simplify_cells=True)
    if "mobman_runs" in m:
        out = {}
        for run in json.loads(m["mobman_runs"]):
            out[run["name"]] = (_key_from_json(run["key"]), _from_mat_struct(m["runs"][run["field"]]))
        return True, out
    if "info" not in m or "layout" not in m["info"]:
        raise MobmanInputError(f"{path}: not a mobman export (no info.layout)")
    return False, {"": (None, _from_mat_struct(m))}


# --------------------------------------------------------------------------- API


def write(result_or_results, path: str | os.PathLike, format: str | None = None) -> Path:
    """Write a result, or a dict of results, to one file.

    Parameters
    ----------
    result_or_results : SimulationResult or dict
        A result, or ``{name | (controller, variant): result}`` (one ``run`` column,
        NetCDF groups or a MATLAB ``runs`` struct).
    path : str or path-like
        The file to write (atomically).
    format : str, optional
        One of :data:`FORMATS` (``parquet``, ``nc``, ``mat``, ``csv``); default from the
        suffix of ``path``.

    Returns
    -------
    Path
        ``path``.
    """
    path = Path(path)
    fmt = format_of(path, format)
    items, is_dict = _run_items(result_or_results)
    if fmt in ("parquet", "csv"):
        _write_table(items, is_dict, path, fmt)
    elif fmt == "nc":
        _write_nc(items, is_dict, path)
    else:
        _write_mat(items, is_dict, path)
    return path


def read_flat(path: str | os.PathLike, format: str | None = None):
    """Read a file written by :func:`write` into :class:`FlatResult` objects.

    Parameters
    ----------
    path : str or path-like
        The file.
    format : str, optional
        One of :data:`FORMATS`; default from the suffix.

    Returns
    -------
    FlatResult or dict
        One view, or ``{key: FlatResult}`` for a file that holds a dict.
    """
    path = Path(path)
    fmt = format_of(path, format)
    if not path.exists():
        raise MobmanInputError(f"result file {str(path)!r} does not exist")
    if fmt in ("parquet", "csv"):
        is_dict, runs = _read_table(path, fmt)
    elif fmt == "nc":
        is_dict, runs = _read_nc(path)
    else:
        is_dict, runs = _read_mat(path)
    if is_dict:
        return {key: flat for key, flat in runs.values()}
    return next(iter(runs.values()))[1]


def read(path: str | os.PathLike, format: str | None = None):
    """Read a file written by :func:`write`.

    Parameters
    ----------
    path : str or path-like
        The file.
    format : str, optional
        One of :data:`FORMATS`; default from the suffix.

    Returns
    -------
    SimulationResult or dict
        The result, or the dict of results that was written (same keys).
    """
    flat = read_flat(path, format)
    if isinstance(flat, dict):
        return {k: _unflatten(f) for k, f in flat.items()}
    return _unflatten(flat)


# --------------------------------------------------------------------------- campaigns


def is_campaign_dir(path: str | os.PathLike) -> bool:
    """Return whether a path is a campaign folder (``mobman campaign run`` output).

    Parameters
    ----------
    path : str or path-like
        A file or folder.

    Returns
    -------
    bool
        True when it is a folder with a ``campaign.json``.
    """
    return Path(path).is_dir() and (Path(path) / "campaign.json").is_file()


def campaign_table(root: str | os.PathLike):
    """Return every row of a campaign and its metadata.

    Parameters
    ----------
    root : str or path-like
        The campaign folder.

    Returns
    -------
    rows : pandas.DataFrame
        One row per (config, sample), sorted by config then sample.
    meta : dict
        The folder's ``campaign.json``.
    """
    from mobman.campaign import storage

    meta = storage.check_campaign_dir(Path(root))
    return storage.read_rows(Path(root)), meta


def _campaign_columns(rows, meta) -> tuple[list[str], list[str]]:
    """``(inputs, outcomes)``: per-sample columns (the design) and per-(config, sample) ones."""
    config_cols = {"config", "controller", "config_label"}
    inputs = ["seed"] + [c for c in meta.get("targets", []) if c in rows.columns]
    outcomes = [c for c in rows.columns if c not in config_cols and c not in inputs and c != "sample"]
    return inputs, outcomes


def _campaign_grid(rows, meta):
    """Sample ids ``(ns,)``, configs ``[(index, controller, label)]`` and a function giving a
    column as ``(nconfig, ns)`` (missing rows of an unfinished campaign: NaN / "")."""
    configs = [(int(c["index"]), str(c["controller"]), str(c["label"])) for c in meta["configs"]]
    samples = np.array(sorted(set(rows["sample"].astype(np.int64))), dtype=np.int64)
    pos = {s: i for i, s in enumerate(samples)}
    cpos = {c[0]: j for j, c in enumerate(configs)}
    ci = np.array([cpos[int(c)] for c in rows["config"]])
    si = np.array([pos[int(s)] for s in rows["sample"]])

    def grid(col: str):
        v = rows[col].to_numpy()
        if v.dtype.kind in "fiub":
            out = np.full((len(configs), samples.size), np.nan if v.dtype.kind == "f" else 0, dtype=v.dtype)
        else:
            out = np.full((len(configs), samples.size), "", dtype=object)
            v = np.asarray([("" if x is None else str(x)) for x in v], dtype=object)
        out[ci, si] = v
        return out

    return samples, configs, grid


def _campaign_meta(meta: dict, rows) -> dict:
    return {"mobman_campaign_format": FORMAT_VERSION, "campaign": meta,
            "dtypes": {c: str(rows[c].dtype) for c in rows.columns}}


def campaign_to_xarray(rows, meta):  # -> xarray.Dataset
    """Return a campaign's rows as a Dataset over (config, sample).

    Parameters
    ----------
    rows : pandas.DataFrame
        The rows (:func:`campaign_table`).
    meta : dict
        The campaign's ``campaign.json``.

    Returns
    -------
    xarray.Dataset
        Outcomes and metrics ``(config, sample)`` (units from
        :data:`mobman.metrics.METRIC_UNITS`), sampled inputs ``(sample,)``, ``controller``
        and ``config_label`` per config.
    """
    xr = _require("xarray", "xarray export")
    try:
        from mobman.metrics import METRIC_UNITS
    except ImportError:  # pragma: no cover
        METRIC_UNITS = {}
    samples, configs, grid = _campaign_grid(rows, meta)
    inputs, outcomes = _campaign_columns(rows, meta)
    data = {}
    first = rows["config"] == configs[0][0]
    by_sample = rows[first].set_index("sample").reindex(samples)
    for c in inputs:
        data[c] = (("sample",), by_sample[c].to_numpy(), {"long_name": f"sampled value of {c}"})
    for c in outcomes:
        g = grid(c)
        if g.dtype == bool:
            g = g.astype(np.int8)
        attrs = {"units": METRIC_UNITS[c]} if c in METRIC_UNITS and isinstance(METRIC_UNITS[c], str) else {}
        data[c] = (("config", "sample"), g, attrs)
    coords = {"sample": ("sample", samples), "config": ("config", np.array([c[0] for c in configs], np.int64)),
              "controller": ("config", np.array([c[1] for c in configs], dtype=object)),
              "config_label": ("config", np.array([c[2] for c in configs], dtype=object))}
    return xr.Dataset(data, coords=coords, attrs={"mobman_campaign": json.dumps(_campaign_meta(meta, rows), default=str)})


def campaign_to_mat_dict(rows, meta) -> dict[str, Any]:
    """Return a campaign's rows as MATLAB variables.

    Parameters
    ----------
    rows : pandas.DataFrame
        The rows (:func:`campaign_table`).
    meta : dict
        The campaign's ``campaign.json``.

    Returns
    -------
    dict
        ``sample (ns, 1)``, ``config_labels`` and ``controllers`` (cellstr), struct
        ``inputs`` of ``(ns, 1)`` columns (``input_names`` maps the field names back),
        struct ``outcomes`` of ``(ns, nconfig)`` matrices (column j is config j), ``info``.
    """
    samples, configs, grid = _campaign_grid(rows, meta)
    inputs, outcomes = _campaign_columns(rows, meta)
    first = rows["config"] == configs[0][0]
    by_sample = rows[first].set_index("sample").reindex(samples)
    taken: set[str] = set()
    in_fields, in_names = {}, []
    for c in inputs:
        f = _matlab_name(c, taken)
        in_fields[f] = by_sample[c].to_numpy().reshape(-1, 1)
        in_names.append(c)
    taken = set()
    out_fields, out_names = {}, []
    for c in outcomes:
        f = _matlab_name(c, taken)
        g = grid(c).T
        out_fields[f] = g if g.dtype != object else np.asarray(g, dtype=object)
        out_names.append(c)
    return {
        "sample": samples.reshape(-1, 1), "config_labels": _cellstr([c[2] for c in configs]),
        "controllers": _cellstr([c[1] for c in configs]), "inputs": in_fields,
        "input_names": _cellstr(in_names), "input_fields": _cellstr(list(in_fields)),
        "outcomes": out_fields, "outcome_names": _cellstr(out_names), "outcome_fields": _cellstr(list(out_fields)),
        "info": {"name": str(meta.get("name", "")), "json": json.dumps(_campaign_meta(meta, rows), default=str)},
    }


def write_campaign(root: str | os.PathLike, path: str | os.PathLike, format: str | None = None) -> Path:
    """Export a campaign folder to one file.

    Parameters
    ----------
    root : str or path-like
        The campaign folder.
    path : str or path-like
        The file to write (atomically): the rows table (Parquet, CSV), a ``(config,
        sample)`` Dataset (NetCDF) or MATLAB matrices (``.mat``).
    format : str, optional
        One of :data:`FORMATS`; default from the suffix.

    Returns
    -------
    Path
        ``path``.
    """
    path = Path(path)
    fmt = format_of(path, format)
    rows, meta = campaign_table(root)
    extra = _campaign_meta(meta, rows)
    if fmt == "parquet":
        pa = _require("pyarrow", "writing Parquet files")
        pq = _require("pyarrow.parquet", "writing Parquet files")
        table = pa.Table.from_pandas(rows, preserve_index=False)
        table = table.replace_schema_metadata({**(table.schema.metadata or {}),
                                               b"mobman_campaign": json.dumps(extra, default=str).encode()})
        with atomic_path(path) as tmp:
            pq.write_table(table, tmp, compression="zstd")
    elif fmt == "csv":
        with atomic_path(csv_sidecar(path)) as tmp:
            tmp.write_text(json.dumps(extra, indent=1, default=str))
        with atomic_path(path) as tmp:
            rows.to_csv(tmp, index=False, na_rep="NaN")
    elif fmt == "nc":
        engine = _netcdf_engine()
        ds = campaign_to_xarray(rows, meta)
        with atomic_path(path) as tmp:
            _to_netcdf(ds, tmp, engine)
    else:
        from scipy.io import savemat

        buf = io.BytesIO()
        savemat(buf, campaign_to_mat_dict(rows, meta), do_compression=True, oned_as="column", long_field_names=True)
        with atomic_path(path) as tmp:
            tmp.write_bytes(buf.getvalue())
    return path


def read_campaign(path: str | os.PathLike, format: str | None = None):
    """Read a file written by :func:`write_campaign`.

    Parameters
    ----------
    path : str or path-like
        The file.
    format : str, optional
        One of :data:`FORMATS`; default from the suffix.

    Returns
    -------
    pandas.DataFrame
        The campaign's rows with their original column types, sorted by config, sample.
    """
    import pandas as pd

    path = Path(path)
    fmt = format_of(path, format)
    if fmt == "parquet":
        pq = _require("pyarrow.parquet", "reading Parquet files")
        table = pq.read_table(path)
        raw = (table.schema.metadata or {}).get(b"mobman_campaign")
        if raw is None:
            raise MobmanInputError(f"{path}: not a mobman campaign export")
        extra = json.loads(raw)
        df = table.to_pandas()
    elif fmt == "csv":
        extra = json.loads(csv_sidecar(path).read_text())
        dtypes = extra["dtypes"]
        num = [c for c, d in dtypes.items() if d.startswith(("float", "int", "uint", "bool"))]
        df = pd.read_csv(path, keep_default_na=False, na_values={c: ["NaN"] for c in num},
                         dtype={c: d for c, d in dtypes.items() if not d.startswith(("float", "bool"))
                                and d != "object" and not d.startswith("str")})
        for c, d in dtypes.items():
            if d == "bool":
                df[c] = df[c].astype(bool)
            elif d == "object" or d.startswith("str"):
                df[c] = df[c].astype(str).astype(d if d.startswith("str") else object)
        return df.sort_values(["config", "sample"], kind="stable").reset_index(drop=True)
    elif fmt == "nc":
        xr = _require("xarray", "reading NetCDF files")
        ds = xr.load_dataset(path, engine=_netcdf_engine())
        extra = json.loads(ds.attrs["mobman_campaign"])
        df = _campaign_from_grids(extra, ds["sample"].values, list(ds["config"].values), list(ds["controller"].values),
                                  list(ds["config_label"].values),
                                  lambda c: ds[c].values, lambda c: ds[c].values)
    else:
        from scipy.io import loadmat

        m = loadmat(path, simplify_cells=True)
        extra = json.loads(m["info"]["json"])
        configs = extra["campaign"]["configs"]
        names_in = dict(zip(np.atleast_1d(m["input_names"]), np.atleast_1d(m["input_fields"])))
        names_out = dict(zip(np.atleast_1d(m["outcome_names"]), np.atleast_1d(m["outcome_fields"])))
        ns = np.atleast_1d(m["sample"]).size
        df = _campaign_from_grids(
            extra, np.atleast_1d(m["sample"]).reshape(ns), [c["index"] for c in configs],
            [c["controller"] for c in configs], [c["label"] for c in configs],
            lambda c: np.asarray(m["inputs"][names_in[c]]).reshape(ns),
            lambda c: np.asarray(m["outcomes"][names_out[c]], dtype=object if _is_text(extra, c) else None)
            .reshape(ns, len(configs)).T)
    return _restore_dtypes(df, extra["dtypes"])


def _is_text(extra: dict, col: str) -> bool:
    d = extra["dtypes"].get(col, "")
    return d == "object" or d.startswith("str")


def _campaign_from_grids(extra, samples, config_idx, controllers, labels, get_input, get_outcome):
    import pandas as pd

    meta = extra["campaign"]
    dtypes = extra["dtypes"]
    columns = list(dtypes)
    rows_like = pd.DataFrame({c: [] for c in columns})
    inputs, outcomes = _campaign_columns(rows_like, meta)
    ns, nc = len(samples), len(config_idx)
    cols: dict[str, Any] = {
        "sample": np.tile(np.asarray(samples, dtype=np.int64), nc),
        "config": np.repeat(np.asarray(config_idx, dtype=np.int64), ns),
        "controller": np.repeat(np.asarray([str(c) for c in controllers], dtype=object), ns),
        "config_label": np.repeat(np.asarray([str(c) for c in labels], dtype=object), ns),
    }
    for c in inputs:
        cols[c] = np.tile(np.asarray(get_input(c)), nc)
    for c in outcomes:
        g = np.asarray(get_outcome(c))
        cols[c] = g.reshape(nc * ns) if g.dtype != object else np.asarray([_text(x) for x in g.reshape(nc * ns)],
                                                                          dtype=object)
    return pd.DataFrame({c: cols[c] for c in columns})


def _text(x) -> str:
    """A string from a loaded cell: MATLAB's empty char array comes back as an empty array."""
    if isinstance(x, np.ndarray):
        return "" if x.size == 0 else str(x.item() if x.size == 1 else "".join(map(str, x.ravel())))
    return "" if x is None else str(x)


def _restore_dtypes(df, dtypes: dict):
    for c, d in dtypes.items():
        if c not in df:
            continue
        if d == "bool":
            df[c] = df[c].astype(bool)
        elif d == "object" or d.startswith("str"):
            df[c] = df[c].astype(object).where(df[c].notna(), "").astype(str).astype(d if d.startswith("str") else object)
        else:
            df[c] = df[c].astype(d)
    return df.sort_values(["config", "sample"], kind="stable").reset_index(drop=True)


__all__ = [
    "DEFAULT_FORMAT", "FORMATS", "Block", "FlatResult", "atomic_path", "campaign_table", "campaign_to_mat_dict",
    "campaign_to_xarray", "csv_sidecar", "flatten", "format_of", "from_xarray", "is_campaign_dir", "read",
    "read_campaign", "read_flat", "to_mat_dict", "to_table", "to_xarray", "write", "write_campaign",
]
