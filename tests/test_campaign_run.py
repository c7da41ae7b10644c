"""Running, stopping, resuming and replaying campaigns.

Oracles: an uninterrupted single-process run (rows compared bit for bit, timing columns
aside); the stored design (seeds, values); the plant's divergence threshold.
"""

from __future__ import annotations

import os
import signal
import sys

import numpy as np
import pytest
from test_campaign_support import assert_same_rows, cli, cli_paused, wait_for_file, write_spec

import mobman.campaign as mc
from mobman.campaign import storage

BACKEND = "numpy"  # the reference implementation; the compiled path has its own test below


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """An uninterrupted run: one process, chunks of 4 (12 samples x 3 configs, 0.5 s)."""
    d = tmp_path_factory.mktemp("reference")
    spec = write_spec(d, samples=12, horizon=0.5)
    mc.run_campaign(spec, d / "run", jobs=1, chunk_size=4, backend=BACKEND)
    return spec, d / "run", storage.read_rows(d / "run")


def test_rows_do_not_depend_on_chunk_size_or_worker_count(reference, tmp_path):
    """Oracle: the single-process run with chunks of 4. Two worker processes with chunks
    of 5, and one chunk holding every sample, give the same rows bit for bit."""
    spec, _, rows = reference
    mc.run_campaign(spec, tmp_path / "a", jobs=2, chunk_size=5, backend=BACKEND)
    assert_same_rows(storage.read_rows(tmp_path / "a"), rows)
    mc.run_campaign(spec, tmp_path / "b", jobs=1, chunk_size=12, backend=BACKEND)
    assert_same_rows(storage.read_rows(tmp_path / "b"), rows)


def test_every_row_stores_its_seed_and_sampled_values_paired_across_configs(reference):
    """Oracle: design.parquet (sample, seed, values) and SeedSequence(7).spawn; every
    config sees the same samples (paired)."""
    spec, root, rows = reference
    design = storage.read_design(root)
    s = mc.load_campaign(spec)
    assert len(rows) == 12 * len(s.configs)
    expect = [int(c.generate_state(1, np.uint64)[0]) for c in np.random.SeedSequence(7).spawn(12)]
    assert design["seed"].tolist() == expect
    for k, g in rows.groupby("config"):
        g = g.sort_values("sample")
        assert g["sample"].tolist() == list(range(12))
        assert g["seed"].tolist() == expect
        for t in s.targets:
            assert np.array_equal(g[t].to_numpy(), design[t].to_numpy()), (k, t)
    manifest = storage.read_json(root / storage.MANIFEST_FILE)
    assert manifest["complete"] and manifest["rows"] == len(rows)


def test_replay_equals_its_row_bit_for_bit_with_time_series_and_figure(reference, tmp_path):
    """Oracle: the stored row (every column but wall time, floats by bit pattern); the
    full recording has one row per control instant (0.5 s / 0.01 s + 1 = 51)."""
    _, root, _ = reference
    p = cli("replay", str(root), "7", "--out", str(tmp_path / "rp"))
    out, err = p.communicate(timeout=120)
    assert p.returncode == 0, err
    assert out.count("equals its row bit for bit") == 3
    figs = sorted((tmp_path / "rp").glob("fig_*.png"))
    csvs = sorted((tmp_path / "rp").glob("timeseries_*.csv"))
    assert len(figs) == 3 and len(csvs) == 3 and all(f.stat().st_size > 10_000 for f in figs)
    import pandas as pd

    assert len(pd.read_csv(csvs[0])) == 51


def test_replay_reports_a_row_that_differs(reference, tmp_path):
    """Oracle: a row changed on disk (one metric of sample 1, config 0) must not replay equal."""
    import shutil

    _, root, _ = reference
    copy = tmp_path / "copy"
    shutil.copytree(root, copy)
    pa = storage.pyarrow()
    part = copy / "rows" / storage.part_name(0, 0)
    tab = pa.parquet.read_table(part).to_pandas()
    tab.loc[tab["sample"] == 1, "ss_link2_rms_rad"] += 1e-15
    digest = storage.write_table(part, pa.Table.from_pandas(tab, preserve_index=False))
    # recorded as if a process had computed it (e.g. on another machine): the checksum
    # passes, only the replay can tell the numbers differ
    manifest = storage.read_json(copy / storage.MANIFEST_FILE)
    for rec in manifest["parts"]:
        if rec["file"] == f"rows/{part.name}":
            rec["sha256"] = digest
    storage.write_json(copy / storage.MANIFEST_FILE, manifest)
    p = cli("replay", str(copy), "1", "--config", "0", "--no-figure", "--no-timeseries")
    out, _ = p.communicate(timeout=120)
    assert p.returncode == 1 and "DIFFERS from its row in ss_link2_rms_rad" in out


@pytest.mark.parametrize("signum, code, jobs, background", [
    (signal.SIGINT, 130, 2, False), (signal.SIGINT, 130, 2, True), (signal.SIGTERM, 143, 1, False),
    (signal.SIGKILL, -9, 1, False)], ids=["ctrl-c", "ctrl-c-background-job", "sigterm", "kill-9"])
def test_stopped_campaign_resumes_to_exactly_the_uninterrupted_rows(reference, tmp_path, signum,
                                                                    code, jobs, background):
    """Oracle: the uninterrupted run. A run is stopped once its second part is stored
    (Ctrl-C with two worker processes, SIGTERM or kill -9 in one process; the run waits at
    that point until the signal arrives, so the test does not race it on a loaded
    machine; Ctrl-C also to a run started as a background job of a script, which inherits
    SIGINT as ignored): Ctrl-C / SIGTERM print one line and exit 130 / 143 with the workers gone;
    what is on disk is the two complete, recorded parts, no temporary, no manifest;
    ``resume`` then ends with exactly the uninterrupted rows, none lost or duplicated."""
    import psutil

    from mobman.commands.campaign import main

    spec, _, rows = reference
    root = tmp_path / "run"
    p, ready, _ = cli_paused(tmp_path, 2, "stored", "run", str(spec), "--out", str(root), "--jobs",
                             str(jobs), "--chunk-size", "2", "--backend", BACKEND, "--quiet",
                             background=background)
    wait_for_file(ready, p)
    pid = int(ready.read_text())
    children = psutil.Process(pid).children(recursive=True)
    os.kill(pid, signum)
    _, err = p.communicate(timeout=60)
    assert p.returncode == code, err
    if signum != signal.SIGKILL:
        assert err.count("\n") == 1 and "campaign resume" in err, err
        psutil.wait_procs(children, timeout=10)
        assert not [c for c in children if c.is_running() and c.status() != psutil.STATUS_ZOMBIE]
    done = storage.completed_parts(root)
    assert len(done) == 2 and not (root / storage.MANIFEST_FILE).exists()
    assert len(storage.ledger(root)) == 2
    summary = mc.resume_campaign(root, jobs=1)
    assert summary.tasks_run == 18 - len(done) and not summary.repaired
    assert not list((root / "rows").glob(".*.tmp"))
    again = storage.read_rows(root)
    assert_same_rows(again, rows)
    assert not again.duplicated(["sample", "config"]).any()
    assert main(["campaign", "resume", str(root)]) == 0  # complete already: nothing to do


def test_diverging_samples_are_recorded_with_their_cause_while_the_rest_complete(tmp_path):
    """Oracle: the discrete joint-2 loop analysis (``mobman.stability``): with a constant
    link-2 inertia below the critical 0.775 kg m^2 of the 100 Hz loop the sample diverges,
    recorded as 'diverged' with its time and message and NaN metrics; well above it the
    sample completes (the others of the batch are unaffected)."""
    from mobman.stability import critical_inertia

    text = """samples = 16
seed = 1
variant = "faithful"
horizon_s = 1.0
controllers = ["computed_torque", "robust_adaptive"]
[set]
"plant.actual.varying.I2.amplitude" = 0.0
"plant.actual.floors.m2" = 0.1
[distributions."plant.actual.varying.I2.mean"]
dist = "uniform"
low = 0.2
high = 1.5
"""
    (tmp_path / "div.toml").write_text(text)
    mc.run_campaign(tmp_path / "div.toml", tmp_path / "run", jobs=1, backend=BACKEND)
    rows = storage.read_rows(tmp_path / "run")
    j = critical_inertia(kappa2=150.0, k=5.0, I_nom=1.0, T=0.01)  # paper gains: 0.775 kg m^2
    i2 = rows["plant.actual.varying.I2.mean"]
    low, high = rows[i2 < 0.9 * j], rows[i2 > 1.2 * j]
    assert len(low) and len(high)
    assert (~low["success"]).all() and (low["failure"] == "diverged").all()
    assert (low["failed_at_s"] < 1.0).all() and low["message"].str.len().gt(0).all()
    assert low["ss_link2_rms_rad"].isna().all()
    assert high["success"].all() and np.isfinite(high["ss_link2_rms_rad"]).all()
    assert (high["failure"] == "").all()


def test_traces_are_decimated_and_progress_is_shown(tmp_path):
    """Oracle: recording every 10th of 50 control steps keeps t = 0, 0.1, ..., 0.5 (6 rows
    per sample); the first row is the initial state of the design. Progress (stderr) shows
    samples done, samples/s, failures and the ETA."""
    spec = write_spec(tmp_path, samples=4, horizon=0.5)
    p = cli("run", str(spec), "--out", str(tmp_path / "run"), "--jobs", "1", "--traces", "10",
            "--backend", BACKEND)
    _, err = p.communicate(timeout=120)
    assert p.returncode == 0, err
    for word in ("samples", "samples/s", "failed", "ETA"):
        assert word in err
    pa = storage.pyarrow()
    parts = (tmp_path / "run" / "traces").glob("part-*-k000.parquet")
    tr = pa.concat_tables([pa.parquet.read_table(f) for f in parts])
    tr = tr.to_pandas()
    assert len(tr) == 4 * 6 and np.allclose(sorted(set(tr["t"])), np.linspace(0, 0.5, 6))
    design = storage.read_design(tmp_path / "run")
    first = tr[tr["t"] == 0].sort_values("sample")
    assert np.array_equal(first["x"].to_numpy(), design["initial.x"].to_numpy())


def test_run_refuses_an_existing_campaign_folder(reference):
    """Oracle: the CLI convention (exit 2, one line pointing at resume)."""
    spec, root, _ = reference
    p = cli("run", str(spec), "--out", str(root), "--quiet")
    _, err = p.communicate(timeout=60)
    assert p.returncode == 2 and "already holds a campaign" in err and err.count("\n") == 1


def test_disturbance_families_are_pure_functions_of_time(tmp_path):
    """Oracle: their definitions. Step: amplitude from its time on; impulse: area
    ``magnitude`` over ``width``; band-limited noise: deterministic per seed, time-average
    variance std^2 (sum of K sinusoids of amplitude std sqrt(2/K)); evaluating twice or in
    a batch of one gives the same numbers."""
    from mobman.campaign.disturbances import (
        BandLimitedNoise,
        ImpulseDisturbance,
        StepDisturbance,
        noise_frequencies,
    )

    st = StepDisturbance(np.array([[1.0, 0, 0, 0, 2.0]]), np.full((1, 5), 0.5))
    assert st(0.49)[0][0, 0] == 0.0 and st(0.5)[0][0, 0] == 1.0 and st(0.7)[1][0, 1] == 2.0
    im = ImpulseDisturbance(np.array([[0.3, 0, 0, 0, 0]]), np.full((1, 5), 1.0), width=0.01)
    ts = np.arange(0.0, 2.0, 1e-4)
    area = sum(im(t)[0][0, 0] for t in ts) * 1e-4
    assert abs(area - 0.3) < 1e-3
    rng = np.random.default_rng(5)
    ph = np.stack([BandLimitedNoise.draw_phases(rng, 64) for _ in range(3)])
    amplitudes = np.tile([1.0, 0.5, 0.0, 0.2, 0.1], (3, 1))
    nz = BandLimitedNoise(amplitudes, noise_frequencies((0.5, 2.0), 64), ph)
    t = np.arange(0.0, 200.0, 0.01)
    v = np.array([np.concatenate(nz(tt), axis=1) for tt in t])  # (nt, 3, 5)
    assert np.allclose(v.std(axis=0)[0], [1.0, 0.5, 0.0, 0.2, 0.1], rtol=0.05)
    one = BandLimitedNoise(np.array([[1.0, 0.5, 0.0, 0.2, 0.1]]), nz.frequencies, ph[1:2])
    assert np.array_equal(np.concatenate(one(3.7), axis=1)[0], np.concatenate(nz(3.7), axis=1)[1])
    assert np.array_equal(np.concatenate(nz(3.7), axis=1), np.concatenate(nz(3.7), axis=1))


def test_every_target_kind_builds_and_replays(tmp_path):
    """Oracle: bit-for-bit replay of a campaign that samples every target kind (steps,
    impulses, band-limited noise, a circle reference), the NumPy path."""
    spec = write_spec(tmp_path, samples=6, horizon=0.3, families=True)
    mc.run_campaign(spec, tmp_path / "run", jobs=1, chunk_size=4, backend=BACKEND)
    res = mc.replay_sample(tmp_path / "run", 5, figure=False, timeseries=False)
    assert [r.matches for r in res] == [True, True, True], [r.mismatches for r in res]


@pytest.mark.skipif(sys.platform != "linux", reason="compiled backend tested on Linux")
def test_compiled_backend_rows_do_not_depend_on_chunk_size(tmp_path):
    """Oracle: the compiled path with one chunk against chunks of 3 (bit for bit), and
    replay of one sample alone; skipped until the compiled kernel covers the loop."""
    from mobman import kernel

    if not getattr(kernel, "available", lambda: False)():
        pytest.skip("compiled backend not available")
    spec = write_spec(tmp_path, samples=8, horizon=0.5)
    s = mc.load_campaign(spec)
    from mobman.campaign.build import build_chunk, build_controller

    d = s._design
    inputs = build_chunk(s, d.values, d.seed)
    ctrl = build_controller(s, s.configs[0])
    if kernel.unsupported_reason(inputs.plant, ctrl, inputs.reference) is not None:
        pytest.skip("the compiled kernel does not cover this loop")
    mc.run_campaign(spec, tmp_path / "a", jobs=1, chunk_size=8, backend="numba")
    mc.run_campaign(spec, tmp_path / "b", jobs=1, chunk_size=3, backend="numba")
    assert_same_rows(storage.read_rows(tmp_path / "a"), storage.read_rows(tmp_path / "b"))
    res = mc.replay_sample(tmp_path / "a", 6, figure=False, timeseries=False)
    assert all(r.matches for r in res)


@pytest.mark.parametrize("family, extra", [
    ("line", ""),
    ("circle", '[distributions."reference.radius"]\ndist = "uniform"\nlow = 2.0\nhigh = 5.0\n'),
    ("figure_eight",
     '[distributions."reference.period_s"]\ndist = "uniform"\nlow = 10.0\nhigh = 30.0\n'),
])
def test_reference_families_equal_the_packaged_constructors_sample_by_sample(tmp_path, family,
                                                                             extra):
    """Oracle: ``mobman.references.straight_line / circle / figure_eight`` built for each
    sample alone from its drawn speed, radius or period and start pose; the batch
    reference must give the same q_vd and nu_r at t = 0.7 s and 3.1 s."""
    from mobman import references as R
    from mobman.campaign.build import _values, build_reference

    text = write_spec(tmp_path, samples=5).read_text()
    text = text.replace('family = "line"', f'family = "{family}"')
    text += '\n[distributions."reference.x0"]\ndist = "uniform"\nlow = -1.0\nhigh = 1.0\n' + extra
    (tmp_path / "f.toml").write_text(text)
    spec = mc.load_campaign(tmp_path / "f.toml")
    d = spec._design
    batch = build_reference(spec, _values(spec, d.values)).platform
    col = {t: d.values[:, j] for j, t in enumerate(spec.targets)}
    for i in range(5):
        v, x0 = col["reference.speed"][i], col["reference.x0"][i]
        y0, phi0 = 2.0, np.radians(45.0)  # the paper scenario's start of the reference
        if family == "line":
            one = R.straight_line(v, x0, y0, phi0)
        elif family == "circle":
            one = R.circle(v, col["reference.radius"][i], x0, y0, phi0)
        else:
            one = R.figure_eight(v, col["reference.period_s"][i], x0, y0, phi0)
        for t in (0.7, 3.1):
            a, b = batch(t), one(t)
            assert np.allclose(a.q_vd[i], b.q_vd, rtol=0, atol=1e-9)
            assert np.allclose(a.nu_r[i], b.nu_r, atol=1e-12)
