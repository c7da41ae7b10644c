"""Campaign folders that prove themselves (issue 13, item 8).

Oracles: the rows of an uninterrupted single-process run (bit for bit, timing aside);
``hashlib.sha256`` of each part's bytes and pyarrow's row count against the manifest;
the pid of the process that holds the folder; the files a plug-in leaves when it runs.
"""

from __future__ import annotations

import errno
import hashlib
import json
import os
import shutil
import signal
from pathlib import Path

import pytest
from test_campaign_support import (
    SMALL,
    assert_same_rows,
    cli,
    cli_paused,
    wait_for_file,
    write_spec,
)

import mobman.campaign as mc
from mobman.campaign import storage
from mobman.commands.campaign import main

BACKEND = "numpy"
DAMAGED = "rows/part-c00001-k002.parquet"  # samples 4..7 of config 2


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """An uninterrupted run: one process, chunks of 4 (12 samples x 3 configs, 0.5 s)."""
    d = tmp_path_factory.mktemp("integrity")
    spec = write_spec(d, samples=12, horizon=0.5)
    mc.run_campaign(spec, d / "run", jobs=1, chunk_size=4, backend=BACKEND)
    return spec, d / "run", storage.read_rows(d / "run")


def _damage(path: Path, how: str) -> None:
    """Flip one bit in the middle of ``path``, cut it to half, or delete it."""
    data = path.read_bytes()
    if how == "flip":
        i = len(data) // 2
        path.write_bytes(data[:i] + bytes([data[i] ^ 0x01]) + data[i + 1:])
    elif how == "truncate":
        path.write_bytes(data[: len(data) // 2])
    else:
        path.unlink()


def _stop_after(n: int):
    """An ``on_task_done`` that stops the run (as Ctrl-C does) once ``n`` tasks are stored."""
    done = []

    def hook(task) -> None:
        done.append(task)
        if len(done) == n:
            raise KeyboardInterrupt

    return hook


def _one_line(p, code: int, *words: str) -> str:
    """Wait for ``p``; assert its exit code and a single stderr line holding ``words``."""
    _, err = p.communicate(timeout=300)
    assert p.returncode == code, err
    assert err.count("\n") == 1 and "Traceback" not in err and "ArrowInvalid" not in err, err
    for w in words:
        assert w in err, err
    return err


def test_every_part_is_recorded_with_its_sha256_and_row_count(reference):
    """Oracle: hashlib.sha256 of the bytes on disk and pyarrow's row count of each part,
    against the manifest and the ledger; the design's hash against campaign.json."""
    _, root, rows = reference
    pa = storage.pyarrow()
    manifest = storage.read_json(root / storage.MANIFEST_FILE)
    assert len(manifest["parts"]) == 9 and sum(r["rows"] for r in manifest["parts"]) == len(rows)
    for rec in manifest["parts"]:
        path = root / rec["file"]
        assert rec["sha256"] == hashlib.sha256(path.read_bytes()).hexdigest()
        assert rec["rows"] == pa.parquet.ParquetFile(path).metadata.num_rows
        assert storage.ledger(root)[rec["file"]].sha256 == rec["sha256"]
    meta = storage.read_json(root / storage.CAMPAIGN_FILE)
    design = (root / storage.DESIGN_FILE).read_bytes()
    assert meta["design_sha256"] == hashlib.sha256(design).hexdigest()
    assert meta["backends"] == [BACKEND] * 3 and meta["plugins"] == []


@pytest.mark.parametrize("how", ["flip", "delete", "truncate"])
def test_a_damaged_part_is_named_by_report_and_replay_and_recomputed_by_resume(reference, tmp_path,
                                                                              how):
    """Oracle: the uninterrupted rows and hashlib of the recomputed part. One part of a
    complete campaign has a bit flipped, is deleted or cut to half: report and replay
    (of a sample in that part) refuse with one line naming it, exit 2 (no ArrowInvalid
    traceback, no report over fewer samples); resume names it, recomputes it alone and
    ends with exactly the uninterrupted rows; the report then works again."""
    _, ref_root, rows = reference
    root = tmp_path / "copy"
    shutil.copytree(ref_root, root)
    _damage(root / DAMAGED, how)
    _one_line(cli("report", str(root)), 2, DAMAGED, "resume")
    assert not (root / "report.md").exists()
    _one_line(cli("replay", str(root), "5", "--no-figure", "--no-timeseries"), 2, DAMAGED, "resume")
    p = cli("resume", str(root), "--jobs", "1", "--quiet")
    out, err = p.communicate(timeout=300)
    assert p.returncode == 0 and DAMAGED in err and "recomputing" in err, err
    assert "this session ran 1 of 9 tasks" in out, out
    assert_same_rows(storage.read_rows(root), rows)
    rec = {r["file"]: r for r in storage.read_json(root / storage.MANIFEST_FILE)["parts"]}[DAMAGED]
    assert rec["sha256"] == hashlib.sha256((root / DAMAGED).read_bytes()).hexdigest()
    assert rec["rows"] == 4
    p = cli("report", str(root))
    assert p.communicate(timeout=300) and p.returncode == 0


def test_a_flipped_byte_in_a_stopped_campaign_is_recomputed_not_kept(reference, tmp_path):
    """Oracle: the uninterrupted rows. The issue's case: a campaign stopped after three
    parts, one of them then changed on disk; ``resume`` used to keep it and write a
    manifest over the changed numbers. Now report names it and resume recomputes it."""
    spec, _, rows = reference
    s = mc.load_campaign(spec)
    root = tmp_path / "run"
    mc.create_campaign(s, s.data, root, chunk_size=4, backend=BACKEND)
    with pytest.raises(mc.CampaignInterrupted):
        mc.execute(root, jobs=1, progress=False, on_task_done=_stop_after(3))
    first = "rows/part-c00000-k000.parquet"
    _damage(root / first, "flip")
    _one_line(cli("report", str(root)), 2, first)
    notes: list[str] = []
    summary = mc.resume_campaign(root, jobs=1, on_note=notes.append)
    assert summary.repaired == [first] and summary.tasks_run == 7
    assert len(notes) == 1 and first in notes[0]
    assert_same_rows(storage.read_rows(root), rows)


def test_a_running_folder_is_locked_and_its_temporary_part_kept(reference, tmp_path):
    """Oracle: the running process's pid and the uninterrupted rows. While a run is
    paused with a part under its temporary name, a second ``resume`` and a second
    ``run`` on the folder exit 1 with one line naming the holder's pid and start time,
    and delete nothing: the first run then completes (exit 0) with exactly the rows."""
    spec, _, rows = reference
    root = tmp_path / "run"
    a, ready, go = cli_paused(tmp_path, 1, "tmp", "run", str(spec), "--out", str(root), "--jobs",
                              "1", "--chunk-size", "4", "--backend", BACKEND, "--quiet")
    wait_for_file(ready, a)
    tmps = list((root / "rows").glob(".*.tmp"))
    assert len(tmps) == 1
    _one_line(cli("resume", str(root), "--quiet"), 1, f"pid {a.pid}", "started", "in use")
    _one_line(cli("run", str(spec), "--out", str(root), "--quiet"), 1, f"pid {a.pid}", "in use")
    assert tmps[0].exists() and not storage.completed_parts(root)
    go.touch()
    _, err = a.communicate(timeout=300)
    assert a.returncode == 0, err
    assert_same_rows(storage.read_rows(root), rows)


def test_a_full_disk_while_writing_a_part_is_one_line_and_resumable(reference, tmp_path,
                                                                    monkeypatch, capsys):
    """Oracle: the uninterrupted rows. The third part's write fails with ENOSPC: exit 1,
    one line saying so and naming resume; the two parts before are kept and recorded, no
    temporary is left; resume (with space again) ends with exactly the rows."""
    spec, _, rows = reference
    root = tmp_path / "run"
    write, calls = storage._write_parquet, []

    def full(table, path):
        if Path(path).parent.name == "rows":
            calls.append(path)
            if len(calls) == 3:
                raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        write(table, path)

    monkeypatch.setattr(storage, "_write_parquet", full)
    code = main(["campaign", "run", str(spec), "--out", str(root), "--jobs", "1", "--chunk-size",
                 "4", "--backend", BACKEND, "--quiet"])
    err = capsys.readouterr().err
    assert code == 1 and err.count("\n") == 1, err
    assert "no space left on device" in err and "resume" in err, err
    assert len(storage.ledger(root)) == 2 and not list((root / "rows").glob(".*"))
    monkeypatch.setattr(storage, "_write_parquet", write)
    mc.resume_campaign(root, jobs=1)
    assert_same_rows(storage.read_rows(root), rows)


@pytest.mark.parametrize("kind", ["proc", "file", "below-a-file"])
def test_an_impossible_out_is_one_line_before_any_simulation(reference, tmp_path, monkeypatch,
                                                             capsys, kind):
    """Oracle: the CLI convention (exit 2, one line naming --out) and a simulator that
    fails the test if it is called at all."""
    from mobman.campaign import tasks

    spec, _, _ = reference

    def never(*a, **k):
        raise AssertionError("simulated before checking --out")

    monkeypatch.setattr(tasks, "simulate_chunk", never)
    (tmp_path / "f").write_text("x")
    out = {"proc": "/proc/mobman-h4/run", "file": str(tmp_path / "f"),
           "below-a-file": str(tmp_path / "f" / "x")}
    code = main(["campaign", "run", str(spec), "--out", out[kind], "--jobs", "1", "--backend",
                 BACKEND, "--quiet"])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "--out" in err, err


def test_resume_on_another_backend_is_refused_unless_allowed(tmp_path):
    """Oracle: the stored rows' backend column and bit-for-bit replay. A compiled
    campaign stopped after one part and resumed with MOBMAN_BACKEND=numpy is refused
    (exit 2, one line naming --allow-backend-change; nothing computed); with
    --allow-backend-change it completes, records the change, and every row still
    replays equal on the backend that computed it."""
    from mobman import kernel

    assert kernel.available(), "numba is part of the test environment (extra fast)"
    spec = write_spec(tmp_path, samples=8, horizon=0.3)
    s = mc.load_campaign(spec)
    root = tmp_path / "run"
    mc.create_campaign(s, s.data, root, chunk_size=4, backend="auto")
    assert storage.read_json(root / storage.CAMPAIGN_FILE)["backends"] == ["numba"] * 3
    with pytest.raises(mc.CampaignInterrupted):
        mc.execute(root, jobs=1, progress=False, on_task_done=_stop_after(1))
    env = {"MOBMAN_BACKEND": "numpy"}
    _one_line(cli("resume", str(root), "--jobs", "1", "--quiet", env=env), 2,
              "--allow-backend-change", "numba", "numpy")
    assert len(storage.ledger(root)) == 1
    p = cli("resume", str(root), "--jobs", "1", "--quiet", "--allow-backend-change", env=env)
    _, err = p.communicate(timeout=300)
    assert p.returncode == 0 and "backend changed" in err, err
    meta = storage.read_json(root / storage.CAMPAIGN_FILE)
    assert meta["backends"] == ["numpy"] * 3 and meta["backend_changes"][0]["from"] == ["numba"] * 3
    rows = storage.read_rows(root)
    first = rows[(rows["config"] == 0) & (rows["sample"] < 4)]
    assert set(first["backend"]) == {"numba"}
    assert set(rows.drop(first.index)["backend"]) == {"numpy"}
    for sample in (1, 6):  # one row of each backend
        res = mc.replay_sample(root, sample, config=0, figure=False, timeseries=False)
        assert res[0].matches, res[0].mismatches


def _plugin_campaign(tmp_path: Path) -> tuple[Path, Path, Path]:
    """A spec whose base scenario imports ``marker_plugin`` (beside it), which appends a
    line to ``imported.log`` whenever it runs."""
    from importlib import resources

    paper = resources.files("mobman.scenarios").joinpath("peng2014.toml").read_text()
    (tmp_path / "scen.toml").write_text('imports = ["marker_plugin"]\n' + paper)
    plugin = tmp_path / "marker_plugin.py"
    plugin.write_text("from pathlib import Path\n"
                      "with open(Path(__file__).with_name('imported.log'), 'a') as fh:\n"
                      "    fh.write('ran\\n')\n")
    spec = tmp_path / "spec.toml"
    spec.write_text('base = "scen.toml"\n' + SMALL.format(samples=4, horizon=0.2))
    return spec, plugin, tmp_path / "imported.log"


def test_plugins_are_recorded_by_hash_and_never_run_unless_allowed(tmp_path):
    """Oracle: hashlib of the plug-in file, and the log the plug-in writes when it runs.
    check/run refuse the spec without --allow-imports; a run with it records
    (module, path, sha256); report, replay and resume of the folder refuse to load it
    without --allow-imports, and with it once the file changed (one line naming it);
    a campaign.json that hides the import is refused too. None of the refusals runs it."""
    spec, plugin, log = _plugin_campaign(tmp_path)
    root = tmp_path / "run"
    _one_line(cli("check", str(spec)), 2, "--allow-imports")
    _one_line(cli("run", str(spec), "--out", str(root), "--quiet"), 2, "--allow-imports")
    assert not log.exists() and not (root / storage.CAMPAIGN_FILE).exists()
    p = cli("run", str(spec), "--out", str(root), "--jobs", "1", "--backend", BACKEND, "--quiet",
            "--allow-imports")
    assert p.communicate(timeout=300) and p.returncode == 0 and log.exists()
    meta = storage.read_json(root / storage.CAMPAIGN_FILE)
    assert meta["plugins"] == [{"module": "marker_plugin", "path": str(plugin.resolve()),
                                "sha256": hashlib.sha256(plugin.read_bytes()).hexdigest()}]
    log.unlink()
    commands = (("report", str(root)), ("replay", str(root), "0", "--no-figure"),
                ("resume", str(root)))
    for args in commands:
        _one_line(cli(*args), 2, "marker_plugin", "--allow-imports")
    p = cli("report", str(root), "--allow-imports")
    assert p.communicate(timeout=300) and p.returncode == 0 and log.exists()
    log.unlink()
    plugin.write_text(plugin.read_text() + "# changed\n")
    for args in commands:
        _one_line(cli(*args, "--allow-imports"), 2, "marker_plugin", "changed")
    meta["plugins"] = []
    (root / storage.CAMPAIGN_FILE).write_text(json.dumps(meta))
    _one_line(cli("report", str(root), "--allow-imports"), 2, "marker_plugin", "does not record")
    assert not log.exists()


def test_sigterm_to_a_paused_run_leaves_only_recorded_parts(reference, tmp_path):
    """Oracle: the ledger. SIGTERM while a part is under its temporary name: exit 143,
    one line, the temporary removed, the parts before it recorded and verified."""
    spec, _, rows = reference
    root = tmp_path / "run"
    p, ready, _ = cli_paused(tmp_path, 3, "tmp", "run", str(spec), "--out", str(root), "--jobs",
                             "1", "--chunk-size", "4", "--backend", BACKEND, "--quiet")
    wait_for_file(ready, p)
    p.send_signal(signal.SIGTERM)
    _one_line(p, 143, "terminated: 2 of 9 tasks complete", "resume")
    assert not list((root / "rows").glob(".*")) and len(storage.ledger(root)) == 2
    mc.resume_campaign(root, jobs=1)
    assert_same_rows(storage.read_rows(root), rows)
