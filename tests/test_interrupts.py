"""Interrupts lose nothing and leave nothing behind (issue 8 item 3).

Oracle: the process table (no process of the command's group is left), the exit codes of
the convention (130 Ctrl-C, 143 SIGTERM), stderr (one line, no traceback) and the files
(every file present is complete: no temporary name left, the PNGs decode, report.md
absent because it is written last).
"""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest


def _children(pid: int) -> list[int]:
    out = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                fields = (d / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid:
                out.append(int(d.name))
    return out


def _group_alive(pgid: int) -> bool:
    try:
        os.killpg(pgid, 0)
    except ProcessLookupError:
        return False
    return True


@pytest.mark.parametrize("how, code, word", [("sigint_group", 130, "interrupted"), ("sigterm_parent", 143, "terminated")])
def test_reproduce_interrupted_leaves_complete_files_and_no_process(tmp_path, how, code, word):
    out = tmp_path / "repro"
    env = {**os.environ, "MOBMAN_BACKEND": "numpy"}
    proc = subprocess.Popen([sys.executable, "-m", "mobman.cli", "reproduce", "--out", str(out), "--quiet", "--jobs", "2"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True, env=env)
    deadline = time.time() + 60
    while time.time() < deadline and len(_children(proc.pid)) < 2:  # the worker pool is up
        time.sleep(0.1)
    assert len(_children(proc.pid)) >= 2, "workers never started"
    time.sleep(1.0)
    if how == "sigint_group":  # what Ctrl-C in a terminal does: SIGINT to the whole group
        os.killpg(proc.pid, signal.SIGINT)
    else:  # SIGTERM to the command only: it must stop its workers itself
        os.kill(proc.pid, signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == code, err
    lines = [ln for ln in err.splitlines() if ln.strip() and not ln.startswith("mobman: note:")]
    assert len(lines) == 1 and word in lines[0] and "Traceback" not in err, err
    deadline = time.time() + 10
    while time.time() < deadline and _group_alive(proc.pid):
        time.sleep(0.1)
    assert not _group_alive(proc.pid), "a worker process was left running"
    if out.exists():
        names = [p.name for p in out.iterdir()]
        assert not [n for n in names if n.endswith(".tmp")], names
        assert "report.md" not in names  # written last
        from PIL import Image

        for png in out.glob("*.png"):
            Image.open(png).verify()


def test_cli_bad_output_folder_is_refused_before_simulating(tmp_path, capsys):
    from mobman.cli import main

    f = tmp_path / "file"
    f.write_text("x")
    assert main(["reproduce", "--out", str(f), "--quiet"]) == 2
    assert "is an existing file, expected a folder" in capsys.readouterr().err
    with pytest.raises(SystemExit) as info:
        main(["reproduce", "--out", "", "--quiet"])
    assert info.value.code == 2
    assert "argument --out: must name a folder, got an empty path" in capsys.readouterr().err
    assert main(["reproduce", "--out", str(f / "sub"), "--quiet"]) == 2
    assert "cannot be created" in capsys.readouterr().err
