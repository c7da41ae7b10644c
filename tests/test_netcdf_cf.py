"""NetCDF exports are CF-1.10: the CF checker (``cfchecker``, run offline) finds nothing to
say about a run's file, a dict of runs (each group) or a campaign's file, with either
NetCDF-4 library; the numbers and units in the files are those of the result in memory
(the oracle: the ``SimulationResult`` arrays, the campaign's rows), read with netCDF4
itself and with xarray.

The checker (4.1, the newest release) knows CF versions up to 1.8 and calls a file whose
``Conventions`` is ``CF-1.10`` "not CF" (cedadev/cf-checker#120, open):
:func:`cf_checker` registers 1.9 and 1.10 with it so that it runs every check it has (all
those of CF-1.8), and :func:`test_the_unpatched_checker_only_refuses_the_version` shows
that the version is the only thing the unpatched checker holds against the file. What
CF-1.9 and 1.10 add concerns features mobman's files do not use (domain variables,
compression by coordinate subsampling, ...); the relaxation they use, 64-bit and
unsigned integer types (sample indices, a campaign's seeds), the checker does not object
to.

The checker downloads the CF standard-name, area-type and region tables by default;
:func:`cf_tables` writes stand-ins in the tables' XML layout (what ``cfchecker``'s parsers
read: ``version_number``, ``last_modified`` / ``date`` and ``entry`` elements) with no
entries, so it runs offline. That loses nothing: mobman writes no ``standard_name``,
``area_type`` or region (:func:`assert_cf_layout` checks it), so no table entry is ever
looked up.
"""

from __future__ import annotations

import dataclasses
import re

import numpy as np
import pytest

import mobman as mm
from mobman import export
from mobman.simulation import SimulationResult

ENGINES = ["netcdf4", "h5netcdf"]
NAME_RE = re.compile(r"[A-Za-z][A-Za-z0-9_]*\Z")


def _import_checker():
    """Import ``cfchecker.cfchecks``; it needs ``cfunits`` and the UDUNITS-2 C library
    (cfunits raises FileNotFoundError without the library)."""
    try:
        import cfunits
        from cfchecker import cfchecks
    except (ImportError, OSError) as exc:
        pytest.skip(f"the CF checker cannot be imported ({exc}): pip install cfchecker "
                    "cfunits, apt-get install libudunits2-0 libudunits2-data")
    return cfchecks, cfunits


@pytest.fixture(scope="module", autouse=True)
def _numpy_backend():
    """Short runs on the NumPy path: no JIT compilation to wait for."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("MOBMAN_BACKEND", "numpy")
        yield


@pytest.fixture(scope="module")
def cf_tables(tmp_path_factory):
    """Offline stand-ins for the three CF tables (see the module docstring)."""
    d = tmp_path_factory.mktemp("cf_tables")
    head = '<?xml version="1.0"?>\n'
    tables = {
        "standard_names": ("standard_name_table",
                           "<last_modified>2026-01-01T00:00:00Z</last_modified>"),
        "area_types": ("area_type_table", "<date>2026-01-01</date>"),
        "region_names": ("standardized_region_list", "<date>2026-01-01</date>"),
    }
    paths = {}
    for key, (root, date) in tables.items():
        paths[key] = d / f"{key}.xml"
        paths[key].write_text(f"{head}<{root}>\n<version_number>mobman-offline</version_number>\n"
                              f"{date}\n</{root}>\n")
    return paths


@pytest.fixture
def cf_checker(cf_tables, monkeypatch):
    """Return ``check(path) -> (counts, messages)``: the CF checker on CF-1.10 files."""
    cfchecks, _ = _import_checker()
    monkeypatch.setattr(cfchecks, "cfVersions",
                        [*cfchecks.cfVersions, cfchecks.CFVersion((1, 9)),
                         cfchecks.CFVersion((1, 10))])
    return lambda path: _check(cfchecks, cf_tables, path, cfchecks.CFVersion((1, 10)))


def _check(cfchecks, tables, path, version):
    checker = cfchecks.CFChecker(
        cfStandardNamesXML=str(tables["standard_names"]), cfAreaTypesXML=str(tables["area_types"]),
        cfRegionNamesXML=str(tables["region_names"]), version=version, silent=True)
    results = checker.checker(str(path))
    messages = [(cat, "global", m) for cat in ("FATAL", "ERROR", "WARN", "INFO")
                for m in results["global"].get(cat, [])]
    messages += [(cat, var, m) for var, r in results["variables"].items()
                 for cat in ("FATAL", "ERROR", "WARN", "INFO") for m in r.get(cat, [])]
    return dict(checker.get_total_counts()), messages


def assert_clean(counts, messages):
    """No fatal error, error, warning or information message at all."""
    assert messages == []
    assert {k: counts[k] for k in ("FATAL", "ERROR", "WARN", "INFO")} == dict.fromkeys(
        ("FATAL", "ERROR", "WARN", "INFO"), 0)


def assert_cf_layout(nc, cfunits):
    """What the checker does not look at: names, units parsed by UDUNITS, mobman names."""
    assert nc.getncattr("Conventions") == "CF-1.10"
    for a in ("title", "history", "source", "references"):
        assert isinstance(nc.getncattr(a), str) and nc.getncattr(a), a
    for name, v in nc.variables.items():
        attrs = v.ncattrs()
        assert NAME_RE.match(name), name
        assert "mobman_name" in attrs and "long_name" in attrs, name
        assert not {"standard_name", "area_type", "region"} & set(attrs), name
        if v.dtype.kind in "fiu" and "flag_values" not in attrs:
            assert cfunits.Units(v.units).isvalid, (name, v.units)
        if "flag_values" in attrs:
            assert v.flag_values.dtype == v.dtype and "units" not in attrs, name
            assert len(v.flag_meanings.split()) == len(v.flag_values), name


def _run(nb=2) -> SimulationResult:
    sc = mm.paper_scenario()
    x0 = np.tile(sc.x0(), (nb, 1))
    x0[:, 0] += np.linspace(0.0, 0.3, nb)
    res = mm.simulate(sc.plant("inertia_floor"), sc.controller("robust_adaptive"),
                      sc.reference(), x0, horizon=0.3, control_period=0.01,
                      labels=[f"start {i}, \"quoted\" é" for i in range(nb)])
    # sample 1 failed at 0.15 s (NaN from there on, a two-line message), as in test_export
    x = res.x.copy()
    x[1, res.t >= 0.15] = np.nan
    return dataclasses.replace(
        res, x=x, success=np.array([True, False]), failed_at_s=np.array([np.nan, 0.1525]),
        failure=np.array([0, 3], np.int8),
        message=["", "diverged at t = 0.1525 s: |v| = 1e3, m/s\nline 2"])


@pytest.fixture(scope="module")
def result() -> SimulationResult:
    return _run()


@pytest.fixture
def engine(request, monkeypatch):
    monkeypatch.setattr(export.deps, "netcdf_engine", lambda: request.param)
    return request.param


def _attrs(v) -> dict:
    """A variable's attributes, read with netCDF4 or xarray."""
    return {a: v.getncattr(a) for a in v.ncattrs()} if hasattr(v, "ncattrs") else dict(v.attrs)


def _series(variables, block: str, component: str):
    """Return the variable of one series, found by its ``block`` and ``component``
    attributes; its name is its ``mobman_name`` (the table column, ``nu_d.v_d``) with
    ``_`` for every character CF does not allow."""
    found = [n for n, v in variables.items()
             if _attrs(v).get("block") == block and _attrs(v).get("component") == component]
    assert len(found) == 1, (block, component, found)
    v = variables[found[0]]
    assert found[0] == re.sub(r"[^A-Za-z0-9_]", "_", _attrs(v)["mobman_name"]), found[0]
    return v


def _values(nc, name):
    v = nc.variables[name]
    v.set_auto_mask(False)
    return v[...]


@pytest.mark.parametrize("engine", ENGINES, indirect=True)
def test_a_run_is_cf(engine, result, tmp_path, cf_checker):
    """Oracle: the result's arrays and the units mobman declares (Table of the state,
    the paper controllers' signals, METRIC_UNITS)."""
    import netCDF4

    from mobman.metrics import METRIC_UNITS

    _, cfunits = _import_checker()
    path = export.write(result, tmp_path / "run.nc")
    assert_clean(*cf_checker(path))
    with netCDF4.Dataset(path) as nc:
        assert_cf_layout(nc, cfunits)
        v = nc.variables
        v_d = _series(v, "nu_d", "v_d")
        assert v_d.units == "m/s"
        np.testing.assert_array_equal(_values(nc, v_d.name), result.signals["nu_d"][..., 0])
        np.testing.assert_array_equal(_values(nc, "x"), result.x[..., 0])  # NaN where NaN
        assert _series(v, "tau_bar_v", "moment").units == "N m"
        assert _series(v, "controller_state", "Theta1_hat_0").units == "1"
        for j, (lab, unit) in enumerate(zip(export.STATE_LABELS, export.STATE_UNITS)):
            assert v[f"last_state_{lab}"].units == unit
            assert v[f"last_state_{lab}"].mobman_name == f"last_state.{lab}"
            np.testing.assert_array_equal(_values(nc, f"last_state_{lab}"), result.last_state[:, j])
        for k, a in result.metrics.items():
            assert v[f"metric_{k}"].mobman_name == f"metric.{k}"
            assert v[f"metric_{k}"].units == (METRIC_UNITS.get(k) or "1")
            np.testing.assert_array_equal(_values(nc, f"metric_{k}"), a)
        np.testing.assert_array_equal(v["success"].flag_values, [0, 1])
        assert v["failure"].flag_meanings.split()[3] == "diverged"
        np.testing.assert_array_equal(_values(nc, "failure"), result.failure)
        assert not [n for n in nc.dimensions if n == "state"]


@pytest.mark.parametrize("controller", ["computed_torque", "robust", "smooth_adaptive"])
def test_every_controller_is_cf(controller, tmp_path, cf_checker):
    """Oracle: the registry's signal and state units (``smooth_adaptive``'s estimates in N
    and N m: the final-state metrics carry them; the state change, over mixed units, is
    ``"1"``)."""
    import netCDF4

    sc = mm.paper_scenario()
    res = mm.simulate(sc.plant("inertia_floor"), sc.controller(controller), sc.reference(),
                      np.tile(sc.x0(), (2, 1)), horizon=0.05)
    path = export.write(res, tmp_path / "run.nc")
    assert_clean(*cf_checker(path))
    spec = mm.CONTROLLERS[controller]
    with netCDF4.Dataset(path) as nc:
        for s in spec.signals:
            for lab, unit in zip(s.labels, s.units):
                assert _series(nc.variables, s.name, lab).units == (unit or "1"), (s.name, lab)
        for lab, unit in zip(spec.state_labels, spec.state_units or ("",) * 99):
            assert nc[f"metric_final_{lab}"].units == (unit or "1"), lab
        if len(set(spec.state_units)) > 1:
            assert nc["metric_state_change_last2s"].units == "1"


def _group_as_file(src, group: str, dst) -> None:
    """Copy one group of a file, bytes as stored, into a file of its own (the checker
    reads the root group only); the root's ``Conventions`` comes along."""
    import netCDF4

    with netCDF4.Dataset(src) as f, netCDF4.Dataset(dst, "w") as out:
        g = f[group]
        out.setncatts({"Conventions": f.Conventions, **{a: g.getncattr(a) for a in g.ncattrs()}})
        for name, dim in g.dimensions.items():
            out.createDimension(name, len(dim))
        for name, v in g.variables.items():
            v.set_auto_maskandscale(False)
            v.set_auto_chartostring(False)
            attrs = {a: v.getncattr(a) for a in v.ncattrs()}
            fill = attrs.pop("_FillValue", None)
            new = out.createVariable(name, v.dtype, v.dimensions, fill_value=fill)
            new.set_auto_maskandscale(False)
            new.set_auto_chartostring(False)
            new.setncatts(attrs)
            new[...] = v[...]


@pytest.mark.parametrize("engine", ENGINES, indirect=True)
def test_a_dict_of_runs_is_cf_in_every_group(engine, result, tmp_path, cf_checker):
    """Oracle: the results in memory; groups named by CF rules, mapped back by
    ``mobman_runs``; mobman reads the dict back exactly (keys included)."""
    import json

    import netCDF4

    runs = {("robust_adaptive", "inertia_floor"): result, "one sample.v2": result.select(0)}
    path = export.write(runs, tmp_path / "runs.nc")
    assert_clean(*cf_checker(path))
    with netCDF4.Dataset(path) as nc:
        listed = json.loads(nc.mobman_runs)
        assert [r["group"] for r in listed] == ["robust_adaptive/inertia_floor", "one_sample_v2"]
        assert "Conventions" not in nc["one_sample_v2"].ncattrs()
    for i, run in enumerate(listed):
        single = tmp_path / f"group{i}.nc"
        _group_as_file(path, run["group"], single)
        assert_clean(*cf_checker(single))
    back = export.read(path)
    assert list(back) == list(runs)
    np.testing.assert_array_equal(back["one sample.v2"].signals["z"], result.select(0).signals["z"])
    np.testing.assert_array_equal(back[("robust_adaptive", "inertia_floor")].last_state,
                                  result.last_state)


@pytest.fixture(scope="module")
def campaign_dir(tmp_path_factory):
    mc = pytest.importorskip("mobman.campaign")
    spec = mc.parse_campaign({
        "samples": 3, "horizon_s": 0.2, "controllers": ["robust", "robust_adaptive"],
        "seed": 5,
        "distributions": {
            "plant.actual.m0": {"dist": "uniform", "low": 0.9, "high": 1.1,
                                "relative": "factor"},
            "initial.x": {"dist": "normal", "mean": 0.0, "std": 0.3, "relative": "offset"},
        },
    })
    out = tmp_path_factory.mktemp("campaign") / "c"
    mc.run_campaign(spec, out, jobs=1)
    return out


@pytest.mark.parametrize("engine", ENGINES, indirect=True)
def test_a_campaign_is_cf(engine, campaign_dir, tmp_path, cf_checker):
    """Oracle: the campaign's rows (``read_rows``) and the units of its targets (kg for
    m0, m for initial.x) and metrics; the file reads back to the same rows."""
    import netCDF4
    import pandas as pd

    from mobman.campaign.storage import read_rows

    _, cfunits = _import_checker()
    rows = read_rows(campaign_dir)
    path = export.write_campaign(campaign_dir, tmp_path / "c.nc")
    assert_clean(*cf_checker(path))
    with netCDF4.Dataset(path) as nc:
        assert_cf_layout(nc, cfunits)
        v = nc.variables
        by_name = {v[n].mobman_name: n for n in v}
        assert set(rows.columns) <= set(by_name)
        first = rows[rows["config"] == rows["config"].min()].sort_values("sample")
        m0 = by_name["plant.actual.m0"]
        assert v[m0].units == "kg" and v[by_name["initial.x"]].units == "m"
        np.testing.assert_array_equal(_values(nc, m0), first["plant.actual.m0"].to_numpy())
        ra = rows[rows["config_label"] == "robust_adaptive"].sort_values("sample")
        assert v["ss_xy_rms_m"].units == "m"
        np.testing.assert_array_equal(_values(nc, "ss_xy_rms_m")[1], ra["ss_xy_rms_m"].to_numpy())
        np.testing.assert_array_equal(v["success"].flag_values, [0, 1])
    pd.testing.assert_frame_equal(export.read_campaign(path), rows, check_exact=True)


def test_xarray_users_see_cf_names_and_units(result, tmp_path):
    """Oracle: the result's arrays; ``xr.open_dataset`` as a user would, no options."""
    import xarray as xr

    path = export.write(result, tmp_path / "run.nc")
    with xr.open_dataset(path) as ds:
        v_d = _series(ds.data_vars, "nu_d", "v_d")
        assert v_d.attrs["units"] == "m/s" and v_d.dims == ("sample", "time")
        np.testing.assert_array_equal(v_d.values, result.signals["nu_d"][..., 0])
        assert ds["time"].dtype == np.float64 and ds["time"].attrs["units"] == "s"
        assert list(ds["label"].values) == result.labels
        assert [str(m) for m in ds["message"].values] == result.message
        np.testing.assert_array_equal(ds["metric_rms_xy_m"].values, result.metrics["rms_xy_m"])
        assert ds["last_state_phi"].attrs["units"] == "rad"
        assert ds.attrs["Conventions"] == "CF-1.10"


def test_files_of_the_layout_before_cf_still_read(result, tmp_path):
    """Oracle: the result in memory. A file as mobman wrote it before (dotted names, no
    ``mobman_name``, ``last_state (sample, state)``, strings as NetCDF strings) reads back
    exactly."""
    ds = export.to_xarray(result)
    old = ds.rename({n: ds[n].attrs["mobman_name"] for n in ds.data_vars})
    parts = [f"last_state.{lab}" for lab in export.STATE_LABELS]
    old = old.drop_vars(parts).assign(
        last_state=(("sample", "state"), np.stack([old[p].values for p in parts], axis=1)))
    old = old.assign_coords(state=("state", np.asarray(export.STATE_LABELS, dtype=object)))
    for n in old.variables:
        old[n].attrs.pop("mobman_name", None)
    path = tmp_path / "old.nc"
    old.to_netcdf(path, engine="netcdf4")
    back = export.read(path)
    for f in dataclasses.fields(SimulationResult):
        a, b = getattr(result, f.name), getattr(back, f.name)
        if isinstance(a, np.ndarray):
            np.testing.assert_array_equal(b, a, err_msg=f.name)
        elif isinstance(a, dict):
            assert a.keys() == b.keys()
            for k in a:
                np.testing.assert_array_equal(b[k], a[k], err_msg=f"{f.name}[{k}]")
        else:
            assert a == b, f.name


def test_the_unpatched_checker_only_refuses_the_version(result, tmp_path, cf_tables):
    """Why :func:`cf_checker` registers CF-1.9 and 1.10: without them the checker's one
    complaint is the Conventions attribute it does not know (cedadev/cf-checker#120)."""
    cfchecks, _ = _import_checker()
    path = export.write(result, tmp_path / "run.nc")
    counts, messages = _check(cfchecks, cf_tables, path, cfchecks.newest_version)
    assert str(cfchecks.newest_version) == "CF-1.8"
    refusal = "(2.6.1): This netCDF file does not appear to contain CF Convention data."
    assert messages == [("ERROR", "global", refusal)]
    assert counts["ERROR"] == 1 and counts["WARN"] == counts["INFO"] == 0
