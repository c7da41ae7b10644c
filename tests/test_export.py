"""Exports: every format returns the result it was given (the oracle is the result in
memory), MATLAB / xarray / Parquet layouts as documented, atomic writes, install hints."""

from __future__ import annotations

import dataclasses
import json
import sys
from types import SimpleNamespace

import numpy as np
import pytest

import mobman as mm
from mobman import export
from mobman.errors import MissingExtraError, MobmanInputError
from mobman.simulation import SimulationResult

FORMATS = ["parquet", "nc", "mat", "csv"]
SUFFIX = {"parquet": ".parquet", "nc": ".nc", "mat": ".mat", "csv": ".csv"}


@pytest.fixture(scope="module", autouse=True)
def _numpy_backend():
    """Short runs on the NumPy path: no JIT compilation to wait for (the two backends are
    tested against each other in the kernel's tests)."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("MOBMAN_BACKEND", "numpy")
        yield


def _run(horizon=0.3, control_period=0.01, controller="robust_adaptive", nb=2,
         variant="inertia_floor") -> SimulationResult:
    sc = mm.paper_scenario()
    x0 = np.tile(sc.x0(), (nb, 1))
    x0[:, 0] += np.linspace(0.0, 0.3, nb)
    return mm.simulate(sc.plant(variant), sc.controller(controller), sc.reference(), x0,
                       horizon=horizon, control_period=control_period,
                       labels=[f"start {i}, \"quoted\" é" for i in range(nb)])


def _with_failure(res: SimulationResult) -> SimulationResult:
    """Sample 1 failed at 0.15 s: NaN series from there on, as the simulator records it."""
    x = res.x.copy()
    cut = res.t >= 0.15
    x[1, cut] = np.nan
    kw = {
        "x": x,
        "success": np.array([True, False]),
        "failed_at_s": np.array([np.nan, 0.1525]),
        "failure": np.array([0, 3], np.int8),
        "message": ["", "diverged at t = 0.1525 s: |v| = 1e3, m/s\nline 2"],
    }
    if hasattr(res, "metrics"):
        kw["metrics"] = {k: np.asarray(v, float) for k, v in res.metrics.items()}
    return dataclasses.replace(res, **kw)


@pytest.fixture(scope="module")
def result() -> SimulationResult:
    return _with_failure(_run())


def assert_same_result(a: SimulationResult, b: SimulationResult) -> None:
    """Every field equal: arrays bit for bit (NaN where NaN), the rest by ==."""
    for f in dataclasses.fields(SimulationResult):
        va, vb = getattr(a, f.name), getattr(b, f.name)
        if isinstance(va, np.ndarray):
            assert va.shape == vb.shape, f.name
            assert va.dtype == vb.dtype or va.dtype.kind == vb.dtype.kind, f.name
            np.testing.assert_allclose(vb, va, rtol=1e-15, atol=0, equal_nan=True, err_msg=f.name)
            np.testing.assert_array_equal(vb, va, err_msg=f.name)  # in fact bit for bit
        elif isinstance(va, dict):
            assert va.keys() == vb.keys(), f.name
            for k in va:
                np.testing.assert_array_equal(
                    np.asarray(vb[k]), np.asarray(va[k]), err_msg=f"{f.name}[{k}]"
                )
        else:
            assert list(va) == list(vb) if isinstance(va, (list, tuple)) else va == vb, f.name


@pytest.mark.parametrize("fmt", FORMATS)
def test_round_trip_one_result(fmt, result, tmp_path):
    """Oracle: the result in memory; write then read gives every field back exactly."""
    path = export.write(result, tmp_path / f"run{SUFFIX[fmt]}")
    back = export.read(path)
    assert_same_result(result, back)
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")], (
        "temporary file left behind"
    )


@pytest.mark.parametrize("engine", ["netcdf4", "h5netcdf"])
def test_round_trip_netcdf_engines(engine, result, tmp_path, monkeypatch):
    """Oracle: the result in memory, through each NetCDF-4 library (either may be installed)."""
    import importlib.util

    if importlib.util.find_spec({"netcdf4": "netCDF4", "h5netcdf": "h5py"}[engine]) is None:
        pytest.skip(f"{engine} not installed")
    monkeypatch.setattr(export.deps, "netcdf_engine", lambda: engine)
    back = export.read(export.write({"a": result, "b": result.select(0)}, tmp_path / "runs.nc"))
    assert_same_result(result, back["a"])
    assert_same_result(result.select(0), back["b"])


@pytest.mark.parametrize("fmt", FORMATS)
def test_round_trip_dict_of_results(fmt, tmp_path):
    """Oracle: the dict in memory; runs of different lengths and control periods (the
    scenario's fast_control variant) and tuple keys come back as written."""
    results = {
        ("robust_adaptive", "inertia_floor"): _run(horizon=0.2),
        ("robust", "fast_control"): _run(
            horizon=0.02, control_period=0.001, controller="robust", nb=1, variant="fast_control"
        ),
    }
    back = export.read(export.write(results, tmp_path / f"runs{SUFFIX[fmt]}"))
    assert list(back) == list(results)
    for key, res in results.items():
        assert_same_result(res, back[key])


def test_matlab_layout(result, tmp_path):
    """Oracle: the documented MATLAB layout — t a column vector, (nt, k, nbatch) arrays,
    units and labels as cell arrays of strings, per-sample columns."""
    from scipy.io import loadmat

    path = export.write(result, tmp_path / "run.mat")
    m = loadmat(path, squeeze_me=False)
    nt, nb = result.t.size, result.nbatch
    assert m["t"].shape == (nt, 1)
    np.testing.assert_array_equal(m["t"][:, 0], result.t)
    assert m["x"].shape == (nt, 9, nb)
    # theta1 of sample 1 = x(:, 4, 1)
    np.testing.assert_array_equal(m["x"][:, 3, 0], result.x[0, :, 3])
    assert m["tau"].shape == (nt, 4, nb)
    assert m["signals"]["e_arm"][0, 0].shape == (nt, 2, nb)
    assert [c[0] for c in m["units"]["x"][0, 0][:, 0]] == list(export.STATE_UNITS)
    assert [c[0] for c in m["labels"]["tau"][0, 0][:, 0]] == list(export.TORQUE_LABELS)
    assert m["success"].shape == (nb, 1) and m["success"][:, 0].tolist() == [1, 0]
    from scipy.io import whosmat

    assert ("success", (nb, 1), "logical") in whosmat(path)  # MATLAB class logical
    assert m["message"][1, 0][0].startswith("diverged")
    assert m["info"]["controller"][0, 0][0] == "robust_adaptive"
    assert float(m["info"]["control_period"][0, 0][0, 0]) == 0.01


def test_parquet_is_a_plain_long_table_with_units(result, tmp_path):
    """Oracle: the result's arrays; pandas reads the file without mobman, one row per
    (sample, time); each column's unit sits in its Arrow field metadata."""
    import pandas as pd
    import pyarrow.parquet as pq

    path = export.write(result, tmp_path / "run.parquet")
    df = pd.read_parquet(path)
    assert len(df) == result.nbatch * result.t.size
    np.testing.assert_array_equal(df["theta2"].to_numpy(), result.x[..., 4].ravel())
    # stored names are SQL-safe (mobman.export.names): e_arm.e_link1 -> e_arm_e_link1
    np.testing.assert_array_equal(df["e_arm_e_link1"].to_numpy(), result.e_arm[..., 0].ravel())
    assert set(df["controller"]) == {"robust_adaptive"}
    schema = pq.read_schema(path)
    assert schema.field("e_arm_e_link1").metadata[b"mobman_name"] == b"e_arm.e_link1"
    assert schema.field("phi").metadata[b"unit"] == b"rad"
    assert schema.field("tau_1").metadata[b"unit"] == b"N m"
    assert schema.field("t").metadata[b"unit"] == b"s"
    manifest = json.loads(schema.metadata[b"mobman"])
    assert manifest["runs"][0]["per_sample"]["success"] == [True, False]


def test_xarray_dataset_dims_and_units(result, tmp_path):
    """Oracle: the result's arrays; named dims (sample, time), units as attributes,
    stackable into (signal, sample, time)."""
    ds = export.to_xarray(result)
    assert ds["theta1"].dims == ("sample", "time")
    assert ds["theta1"].attrs["units"] == "rad" and ds["v"].attrs["units"] == "m/s"
    assert ds["time"].attrs["units"] == "s"
    np.testing.assert_array_equal(ds["theta1"].sel(sample=0).values, result.x[0, :, 3])
    stack = ds[["x", "y", "phi"]].to_array("signal")
    assert stack.dims == ("signal", "sample", "time")
    np.testing.assert_array_equal(stack.values, np.moveaxis(result.x[..., :3], -1, 0))
    assert list(ds["label"].values) == result.labels
    import xarray as xr

    path = export.write(result, tmp_path / "run.nc")
    on_disk = xr.load_dataset(path)
    assert on_disk["tau_2"].attrs["units"] == "N m"


def test_flatten_reads_the_signals_dict_layout():
    """Oracle: hand-built arrays in the layout of INTERFACES.md (signals dict,
    controller_state with state_labels, per-sample references (1, nt, 3))."""
    nb, nt = 2, 5
    rng = np.random.default_rng(3)

    def arr(*s):
        return rng.standard_normal(s)

    res = SimpleNamespace(
        t=np.arange(nt) * 0.01, x=arr(nb, nt, 9), tau=arr(nb, nt, 4), q_vd=arr(1, nt, 3),
        nu_r=arr(nb, nt, 2), q_rd=arr(1, nt, 2),
        signals={"nu_d": arr(nb, nt, 2), "mine": arr(nb, nt, 3)},
        controller_state=arr(nb, nt, 2), state_labels=("a_hat", "b_hat"),
        success=np.ones(nb, bool), failed_at_s=np.full(nb, np.nan), failure=np.zeros(nb, np.int8),
        message=["", ""], last_state=arr(nb, 9), metrics={"rms_xy_m": arr(nb)},
        controller="mine", plant="paper", labels=[], control_period=0.01, mode="zoh",
    )
    flat = export.flatten(res)
    np.testing.assert_array_equal(flat.block("q_vd").values[1], res.q_vd[0])
    np.testing.assert_array_equal(flat.block("nu_r").values, res.nu_r)
    assert flat.block("mine").columns == ("mine.0", "mine.1", "mine.2")
    assert flat.block("nu_d").units == ("m/s", "rad/s")
    assert flat.block("controller_state").columns == ("a_hat", "b_hat")
    assert flat.attrs["reference_batch"] == {"q_vd": 1, "nu_r": 2, "q_rd": 1}
    df = export.to_table(flat)
    np.testing.assert_array_equal(df["b_hat"].to_numpy(), res.controller_state[..., 1].ravel())


def test_atomic_write_keeps_the_old_file_on_failure(tmp_path):
    """A writer that fails half-way leaves the previous file untouched and no temp file."""
    path = tmp_path / "run.parquet"
    path.write_bytes(b"old")
    with pytest.raises(RuntimeError), export.atomic_path(path) as tmp:
        tmp.write_bytes(b"half")
        raise RuntimeError("disk full")
    assert path.read_bytes() == b"old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.parquet"]


def test_missing_pyarrow_gives_install_hint(result, tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "pyarrow", None)
    monkeypatch.setitem(sys.modules, "pyarrow.parquet", None)
    with pytest.raises(MissingExtraError, match=r"pip install 'mobman\[export\]'"):
        export.write(result, tmp_path / "run.parquet")
    assert not (tmp_path / "run.parquet").exists()


def test_missing_xarray_gives_install_hint(result, tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "xarray", None)
    with pytest.raises(MissingExtraError, match=r"'xarray'.*pip install 'mobman\[export\]'"):
        export.write(result, tmp_path / "run.nc")


def test_bad_format_and_suffix_messages(result, tmp_path):
    with pytest.raises(
        MobmanInputError,
        match=r"format must be one of \['parquet', 'nc', 'mat', 'csv'\], got 'xls'",
    ):
        export.write(result, tmp_path / "run.parquet", "xls")
    with pytest.raises(MobmanInputError, match=r"cannot tell the format of .*'.h5'"):
        export.write(result, tmp_path / "run.h5")
    with pytest.raises(
        MobmanInputError, match="result keys must be strings or tuples of strings, got 3"
    ):
        export.write({3: result}, tmp_path / "run.mat")
    with pytest.raises(MobmanInputError, match="does not exist"):
        export.read(tmp_path / "nothing.nc")


def test_export_command_converts_and_selects(result, tmp_path):
    """Oracle: ``result.select(1)`` written directly; the subcommand converts Parquet to
    MATLAB keeping sample 1 only."""
    import argparse

    from mobman.commands import export as export_cmd

    parser = argparse.ArgumentParser(prog="mobman")
    export_cmd.register(parser.add_subparsers(dest="command"))
    src = export.write(result, tmp_path / "run.parquet")
    args = parser.parse_args(
        ["export", str(src), "--out", str(tmp_path / "one.mat"), "--sample", "1"]
    )
    assert args.func(args) == 0
    assert_same_result(result.select(1), export.read(tmp_path / "one.mat"))
    args = parser.parse_args(
        ["export", str(src), "--out", str(tmp_path / "x.mat"), "--sample", "5"]
    )
    with pytest.raises(MobmanInputError, match="--sample must be in 0..1, got 5"):
        args.func(args)


@pytest.mark.parametrize("fmt", FORMATS)
def test_round_trip_metrics_only_result(fmt, tmp_path):
    """Oracle: a ``record="metrics"`` result (no time series, ``nt = 0``): outcomes and
    metrics come back exactly."""
    sc = mm.paper_scenario()
    x0 = np.tile(sc.x0(), (3, 1))
    res = mm.simulate(
        sc.plant("inertia_floor"),
        sc.controller("robust"),
        sc.reference(),
        x0,
        horizon=0.2,
        record="metrics",
    )
    assert res.t.size == 0
    back = export.read(export.write(res, tmp_path / f"m{SUFFIX[fmt]}"))
    assert_same_result(res, back)


@pytest.fixture(scope="module")
def campaign_dir(tmp_path_factory):
    mc = pytest.importorskip("mobman.campaign")
    spec = mc.parse_campaign(
        {
            "samples": 4,
            "horizon_s": 0.3,
            "controllers": ["robust", "robust_adaptive"],
            "seed": 3,
            "distributions": {
                "plant.actual.m0": {
                    "dist": "uniform",
                    "low": 0.9,
                    "high": 1.1,
                    "relative": "factor",
                },
                "initial.x": {"dist": "normal", "mean": 0.0, "std": 0.3, "relative": "offset"},
            },
        }
    )
    out = tmp_path_factory.mktemp("campaign") / "c"
    mc.run_campaign(spec, out, jobs=1)
    return out


@pytest.mark.parametrize("fmt", FORMATS)
def test_campaign_round_trip(fmt, campaign_dir, tmp_path):
    """Oracle: the campaign's own rows (``mobman.campaign.storage.read_rows``): every
    value and column type back, exactly."""
    import pandas as pd

    from mobman.campaign.storage import read_rows

    rows = read_rows(campaign_dir)
    path = export.write_campaign(campaign_dir, tmp_path / f"campaign{SUFFIX[fmt]}")
    pd.testing.assert_frame_equal(export.read_campaign(path), rows, check_exact=True)


def test_campaign_layouts(campaign_dir, tmp_path):
    """MATLAB: outcomes ``(nsample, nconfig)`` with column j = config j; xarray: dims
    (config, sample), units from the metric table."""
    from scipy.io import loadmat

    from mobman.campaign.storage import read_rows

    rows = read_rows(campaign_dir)
    m = loadmat(export.write_campaign(campaign_dir, tmp_path / "c.mat"), squeeze_me=True)
    ra = rows[rows["config_label"] == "robust_adaptive"].sort_values("sample")
    assert m["outcomes"]["ss_xy_rms_m"].item().shape == (4, 2)
    np.testing.assert_array_equal(
        m["outcomes"]["ss_xy_rms_m"].item()[:, 1], ra["ss_xy_rms_m"].to_numpy()
    )
    np.testing.assert_array_equal(
        m["inputs"]["plant_actual_m0"].item(), ra["plant.actual.m0"].to_numpy()
    )
    ds = export.campaign_to_xarray(rows, json.loads((campaign_dir / "campaign.json").read_text()))
    assert (
        ds["ss_xy_rms_m"].dims == ("config", "sample") and ds["ss_xy_rms_m"].attrs["units"] == "m"
    )
    assert list(ds["config_label"].values) == ["robust", "robust_adaptive"]


def test_export_command_on_a_campaign_folder(campaign_dir, tmp_path):
    import argparse

    import pandas as pd

    from mobman.campaign.storage import read_rows
    from mobman.commands import export as export_cmd

    parser = argparse.ArgumentParser(prog="mobman")
    export_cmd.register(parser.add_subparsers(dest="command"))
    args = parser.parse_args(["export", str(campaign_dir), "--out", str(tmp_path / "c.nc")])
    assert args.func(args) == 0
    pd.testing.assert_frame_equal(
        export.read_campaign(tmp_path / "c.nc"), read_rows(campaign_dir), check_exact=True
    )


#: Every public name ``mobman.export`` had as one module (before it became a package).
FORMER_PUBLIC_NAMES = (
    "DEFAULT_FORMAT", "DEFAULT_FORMAT_REASON", "FORMATS", "FORMAT_VERSION", "KNOWN_SIGNALS",
    "LONG_NAMES", "REFERENCE_BLOCKS", "STATE_LABELS", "STATE_UNITS", "SUFFIXES", "TORQUE_LABELS",
    "Block", "FlatResult", "FloatArray", "atomic_path", "campaign_table", "campaign_to_mat_dict",
    "campaign_to_xarray", "csv_sidecar", "flatten", "format_of", "from_xarray",
    "is_campaign_dir", "read", "read_campaign", "read_flat", "to_mat_dict", "to_table",
    "to_xarray", "write", "write_campaign",
)


def test_every_former_public_name_is_still_there():
    missing = [n for n in FORMER_PUBLIC_NAMES if not hasattr(export, n)]
    assert not missing
    assert set(export.__all__) <= set(dir(export))


def test_formats_are_one_table():
    """Oracle: the table's rows. The names, the suffixes, the suffix inference and the
    ``--format`` choices of ``mobman export`` are the table's; each row's writer and
    reader are those of its format."""
    import argparse

    from mobman.commands import export as export_cmd

    table = export.FORMAT_TABLE
    assert export.FORMATS == tuple(f.name for f in table) == tuple(FORMATS)
    assert export.DEFAULT_FORMAT == table[0].name == "parquet"
    assert export.SUFFIXES == {s: f.name for f in table for s in f.suffixes}
    for f in table:
        for s in f.suffixes:
            assert export.format_of(f"run{s.upper()}") == f.name
        assert f.write.__module__.startswith("mobman.export.")
        assert f.read.__module__ == f.write.__module__
    parser = argparse.ArgumentParser(prog="mobman")
    sub = parser.add_subparsers(dest="command")
    export_cmd.register(sub)
    fmt_action = next(a for a in sub.choices["export"]._actions if a.dest == "format")
    assert tuple(fmt_action.choices) == export.FORMATS


@pytest.mark.parametrize("fmt", ["parquet", "nc"])
def test_require_format_names_the_extra(fmt, monkeypatch):
    """Oracle: the table's ``needs`` and ``extra``; a missing library of the format is
    named with its install hint before anything is written."""
    row = next(f for f in export.FORMAT_TABLE if f.name == fmt)
    for module in row.needs:
        monkeypatch.setitem(sys.modules, module, None)
    with pytest.raises(MissingExtraError, match=rf"'{row.needs[0]}'.*mobman\[{row.extra}\]"):
        export.require_format(fmt)


@pytest.mark.parametrize("fmt", FORMATS)
def test_a_foreign_file_is_one_line(fmt, result, tmp_path):
    """Oracle: the file's true content. A file that is not of its suffix's format (or not a
    mobman export) is one MobmanInputError, never a library's traceback."""
    other = {"parquet": "mat", "nc": "mat", "mat": "parquet", "csv": "parquet"}[fmt]
    path = tmp_path / f"run{SUFFIX[fmt]}"
    path.write_bytes(export.write(result, tmp_path / f"x{SUFFIX[other]}").read_bytes())
    if fmt == "csv":
        export.csv_sidecar(path).write_text("{}")
    with pytest.raises(MobmanInputError, match=r"cannot be read as a|not a mobman export"):
        export.read(path)
    with pytest.raises(MobmanInputError, match=r"cannot be read as a|not a mobman export"):
        export.read_campaign(path)
