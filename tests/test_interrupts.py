"""Interrupts lose nothing and leave nothing behind (issue 8 item 3, issue 13 item 6).

Oracle: the process table (no process of the command's group is left), the exit codes of
the convention (130 Ctrl-C, 143 SIGTERM), stderr (one line, no traceback) and the files
(every file present is complete: no temporary name left, the PNGs decode, report.md
absent because it is written last).

The signal is sent at an event of the run, never after a fixed sleep: while the
forkserver imports its preload modules (the server has just appeared), while the workers
simulate (they have appeared), and while the figures are drawn (``metrics.csv``, written
just before, has appeared: matplotlib is imported then). Every test runs with both cores
busy (:func:`busy_cores`), where the issue's failures showed; one runs mobman as a
background job of a non-interactive shell, which starts it with SIGINT ignored.
"""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

POLL_S = 0.005  # how often an event is looked for (a polling interval, not a wait for time to pass)


@pytest.fixture
def busy_cores():
    """Two busy-loop processes for the duration of the test, killed after it."""
    procs = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(2)]
    try:
        yield
    finally:
        for p in procs:
            p.kill()
        for p in procs:
            p.wait()


def _stat(pid: int) -> list[str] | None:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return None


def _children(pid: int) -> list[int]:
    out = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            fields = _stat(int(d.name))
            if fields is not None and int(fields[1]) == pid:
                out.append(int(d.name))
    return out


def _cmdline(pid: int) -> str:
    try:
        raw = Path(f"/proc/{pid}/cmdline").read_bytes()
    except OSError:
        return ""
    return raw.replace(b"\0", b" ").decode(errors="replace")


def _forkserver(pid: int) -> int | None:
    """The forkserver child of ``pid``, if it has started."""
    return next((c for c in _children(pid) if "forkserver" in _cmdline(c)), None)


def _workers(pid: int) -> list[int]:
    """The pool's workers: the children of ``pid``'s forkserver."""
    server = _forkserver(pid)
    return [] if server is None else _children(server)


def _wait_for(predicate, what: str, timeout: float = 120.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(POLL_S)
    pytest.fail(f"timed out after {timeout:g} s waiting for {what}")


def _group_alive(pgid: int) -> bool:
    try:
        os.killpg(pgid, 0)
    except ProcessLookupError:
        return False
    return True


def _check_outcome(err: str, returncode: int, code: int, word: str, out: Path) -> None:
    assert returncode == code, err
    lines = [ln for ln in err.splitlines() if ln.strip() and not ln.startswith("mobman: note:")]
    assert len(lines) == 1 and word in lines[0] and "Traceback" not in err, err
    if out.exists():
        names = [p.name for p in out.iterdir()]
        assert not [n for n in names if n.endswith(".tmp")], names
        assert "report.md" not in names  # written last
        from PIL import Image

        for png in out.glob("*.png"):
            Image.open(png).verify()


def _reproduce(out: Path, *extra: str) -> list[str]:
    return [sys.executable, "-m", "mobman.cli", "reproduce", "--out", str(out), "--quiet",
            "--jobs", "2", "--no-timeseries", *extra]


WHEN = {
    # the forkserver has just started: it imports its preload modules now
    "preload": (lambda pid, out: _forkserver(pid), ()),
    # the workers are up: the simulations run now
    "simulating": (lambda pid, out: len(_workers(pid)) >= 2, ()),
    # metrics.csv is there: the figures (and matplotlib's import) come now
    "drawing": (lambda pid, out: (out / "metrics.csv").exists(), ("--horizon", "1")),
}


@pytest.mark.parametrize("when, how, code, word", [
    ("preload", "sigint_group", 130, "interrupted"),
    ("simulating", "sigint_group", 130, "interrupted"),
    ("simulating", "sigterm_parent", 143, "terminated"),
    ("drawing", "sigint_group", 130, "interrupted"),
    ("drawing", "sigterm_parent", 143, "terminated"),
])
def test_reproduce_interrupted_leaves_complete_files_and_no_process(tmp_path, busy_cores, when, how,
                                                                    code, word):
    out = tmp_path / "repro"
    event, extra = WHEN[when]
    env = {**os.environ, "MOBMAN_BACKEND": "numpy"}
    proc = subprocess.Popen(_reproduce(out, *extra), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, start_new_session=True, env=env)
    try:
        _wait_for(lambda: event(proc.pid, out) or proc.poll() is not None, when)
        assert proc.poll() is None, f"the run ended before the {when} event: {proc.communicate()}"
        if how == "sigint_group":  # what Ctrl-C in a terminal does: SIGINT to the whole group
            os.killpg(proc.pid, signal.SIGINT)
        else:  # SIGTERM to the command only: it must stop its workers itself
            os.kill(proc.pid, signal.SIGTERM)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    _wait_for(lambda: not _group_alive(proc.pid), "the command's processes to end", timeout=20)
    _check_outcome(err, proc.returncode, code, word, out)


def test_background_job_of_a_script_is_interrupted_by_sigint(tmp_path, busy_cores):
    """``bash -c "mobman ... & wait"``: the job starts with SIGINT ignored; mobman must still
    stop on SIGINT (sent to mobman alone, as a script's ``kill -INT`` does)."""
    probe = "import signal; print(signal.getsignal(signal.SIGINT) is signal.SIG_IGN)"
    inherited = subprocess.run(["bash", "-c", f"'{sys.executable}' -c '{probe}' & wait"],
                               capture_output=True, text=True, check=True).stdout
    assert inherited.strip() == "True"  # the premise: a background job inherits SIGINT as ignored
    out = tmp_path / "repro"
    command = " ".join(f"'{a}'" for a in _reproduce(out)) + " & wait $!"
    env = {**os.environ, "MOBMAN_BACKEND": "numpy"}
    shell = subprocess.Popen(["bash", "-c", command], stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True, start_new_session=True, env=env)
    try:
        mobman = _wait_for(lambda: next(iter(_children(shell.pid)), None), "mobman to start")
        _wait_for(lambda: len(_workers(mobman)) >= 2 or shell.poll() is not None, "the workers")
        assert shell.poll() is None, shell.communicate()
        os.kill(mobman, signal.SIGINT)
        _, err = shell.communicate(timeout=120)
    finally:
        if shell.poll() is None:
            os.killpg(shell.pid, signal.SIGKILL)
    _wait_for(lambda: not _group_alive(shell.pid), "the job's processes to end", timeout=20)
    _check_outcome(err, shell.returncode, 130, "interrupted", out)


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


def test_handlers_are_installed_first_and_put_back(monkeypatch):
    """Oracle: ``signal.getsignal`` before, during and after ``main`` (called with a list)."""
    import mobman.cli
    from mobman.parallel import _on_signal

    seen = {}

    def spy(args):
        seen["int"] = signal.getsignal(signal.SIGINT)
        seen["term"] = signal.getsignal(signal.SIGTERM)
        return 0

    monkeypatch.setattr(mobman.cli, "_dispatch", spy)
    before = signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # inherited as ignored
    try:
        assert mobman.cli.main(["scenario"]) == 0
        assert seen == {"int": _on_signal, "term": _on_signal}
        assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN  # put back
    finally:
        signal.signal(signal.SIGINT, before[0])
        signal.signal(signal.SIGTERM, before[1])


def test_a_swallowed_interrupt_still_ends_the_command_with_130(monkeypatch, capsys):
    """A library's ``except BaseException`` that eats the ``KeyboardInterrupt`` (the issue saw
    matplotlib's import do so) cannot make the command report success."""
    import mobman.cli

    def swallowing(args):
        try:
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(5)  # the handler raises here, at once
        except BaseException:  # noqa: BLE001 - the point of the test
            return 0
        return 0

    monkeypatch.setattr(mobman.cli, "_dispatch", swallowing)
    assert mobman.cli.main(["scenario"]) == 130
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "interrupted" in err
