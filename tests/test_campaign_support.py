"""Shared pieces of the campaign tests (no tests here): small specs and row comparison."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

#: a small campaign touching every kind of target: constants, Table 1's time variation,
#: floors, sinusoid phases, initial state, reference and arm reference; one gain grid.
#: The compiled backend (when present) covers it: sinusoidal disturbances only.
SMALL = """
name = "small"
samples = {samples}
seed = 7
variant = "inertia_floor"
horizon_s = {horizon}
controllers = ["computed_torque", "robust_adaptive"]

[distributions."plant.actual.m0"]
dist = "uniform"
low = 0.8
high = 1.2
relative = "factor"

[distributions."plant.actual.I1"]
dist = "loguniform"
low = 0.5
high = 2.0

[distributions."plant.actual.varying.I2.phase"]
dist = "uniform"
low = 0.0
high = 6.283185307179586

[distributions."plant.actual.floors.I2"]
dist = "truncnormal"
mean = 0.9
std = 0.05
low = 0.8
high = 1.0

[distributions."disturbance.phase.y"]
dist = "uniform"
low = 0.0
high = 6.283185307179586

[distributions."initial.x"]
dist = "normal"
mean = 0.0
std = 0.2
relative = "offset"

[distributions."reference.speed"]
dist = "uniform"
low = 0.3
high = 0.6

[distributions."reference.arm.amplitude.theta2"]
dist = "uniform"
low = 0.5
high = 1.0

[reference]
family = "line"

[grid.robust_adaptive]
kappa2 = [[100.0, 100.0], [150.0, 150.0]]
"""

#: extra tables: the three new disturbance families and a circle reference
FAMILIES = """
[distributions."disturbance.step.amplitude.theta2"]
dist = "uniform"
low = -1.0
high = 1.0

[distributions."disturbance.impulse.time_s.x"]
dist = "uniform"
low = 0.1
high = 0.4

[distributions."disturbance.noise.std.phi"]
dist = "uniform"
low = 0.0
high = 0.5

[distributions."reference.radius"]
dist = "uniform"
low = 2.0
high = 5.0

[disturbance.step]
amplitude = [0.0, 0.0, 0.0, 0.0, 0.5]
time_s = [0.2, 0.2, 0.2, 0.2, 0.2]

[disturbance.impulse]
magnitude = [1.0, 0.0, 0.0, 0.0, 0.0]
time_s = [0.3, 0.3, 0.3, 0.3, 0.3]

[disturbance.noise]
std = [0.2, 0.2, 0.1, 0.05, 0.05]
band_hz = [0.5, 3.0]
components = 8
"""

TIMING = ("wall_s",)


def write_spec(tmp_path: Path, *, samples: int = 10, horizon: float = 0.5, extra: str = "",
               families: bool = False, name: str = "spec.toml") -> Path:
    text = SMALL.format(samples=samples, horizon=horizon)
    if families:
        text = text.replace('family = "line"', 'family = "circle"') + FAMILIES
    path = tmp_path / name
    path.write_text(text + extra)
    return path


def assert_same_rows(a, b) -> None:
    """Same rows, same columns, floats equal bit for bit (NaN = NaN); timing ignored."""
    cols_a = [c for c in a.columns if c not in TIMING]
    cols_b = [c for c in b.columns if c not in TIMING]
    assert sorted(cols_a) == sorted(cols_b)
    assert len(a) == len(b)
    a = a.sort_values(["config", "sample"]).reset_index(drop=True)
    b = b.sort_values(["config", "sample"]).reset_index(drop=True)
    for c in cols_a:
        x, y = a[c].to_numpy(), b[c].to_numpy()
        if x.dtype.kind == "f":
            nan = np.isnan(x) & np.isnan(y)
            same = nan | (x.view(np.uint64) == y.view(np.uint64))
            assert same.all(), f"column {c} differs at rows {np.flatnonzero(~same)[:5]}"
        else:
            assert (x == y).all(), f"column {c} differs"


def cli(*args: str, env: dict | None = None, **kw) -> subprocess.Popen:
    """``mobman campaign ...`` in a subprocess (the real command line, ``mobman.cli``);
    ``env`` adds variables to this process's environment."""
    env = {**os.environ, "PYTHONUNBUFFERED": "1", **(env or {})}
    return subprocess.Popen([sys.executable, "-m", "mobman.cli", "campaign", *args],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
                            **kw)


#: ``python -c PAUSED READY GO N WHERE mobman-args...``: the real command line
#: (``mobman.cli.main``) with one seam: when the N-th rows part is stored and recorded
#: (WHERE = "stored"), or written to its temporary name and not yet renamed (WHERE = "tmp"),
#: the process writes its pid into READY and waits until GO exists (or a signal arrives).
#: A test then acts at a known point of the run, however loaded the machine is, instead of
#: racing it.
PAUSED = r"""
import os, sys, time
from pathlib import Path
import mobman.campaign.storage as storage
ready, go, n, where = Path(sys.argv[1]), Path(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
count = [0]
write, record = storage._write_parquet, storage.record_part

def pause():
    ready.write_text(str(os.getpid()))
    while not go.exists():
        time.sleep(0.01)

def paused_write(table, path):
    write(table, path)
    if where == "tmp" and Path(path).parent.name == "rows":
        count[0] += 1
        if count[0] == n:
            pause()

def paused_record(root, rec):
    record(root, rec)
    if where == "stored" and rec.file.startswith("rows/"):
        count[0] += 1
        if count[0] == n:
            pause()

storage._write_parquet, storage.record_part = paused_write, paused_record
from mobman.cli import main
sys.exit(main(sys.argv[5:]))
"""


def cli_paused(tmp: Path, n: int, where: str, *args: str,
               background: bool = False) -> tuple[subprocess.Popen, Path, Path]:
    """``mobman campaign ARGS`` in a subprocess that pauses at the ``n``-th rows part.

    Returns the process, the READY file it creates (holding its pid) when it pauses and the
    GO file that lets it continue (see :data:`PAUSED`). ``background``: started as a
    background job of a non-interactive shell (``bash -c "... & wait"``), which starts it
    with SIGINT ignored; the returned process is then the shell.
    """
    ready, go = tmp / f"ready-{n}-{where}", tmp / f"go-{n}-{where}"
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    cmd = [sys.executable, "-c", PAUSED, str(ready), str(go), str(n), where, "campaign", *args]
    if background:
        cmd = ["bash", "-c", 'trap "" INT; "$@" & wait $!', "bash", *cmd]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    return proc, ready, go


def wait_for_file(path: Path, proc: subprocess.Popen, timeout: float = 300.0) -> None:
    """Block until ``path`` exists (the event a paused process signals); fail if the process
    ends first."""
    t0 = time.monotonic()
    while not path.exists():
        if proc.poll() is not None:
            _, err = proc.communicate()
            raise AssertionError(f"the process ended (exit {proc.returncode}) before {path.name}: "
                                 f"{err[-2000:]}")
        if time.monotonic() - t0 > timeout:
            raise TimeoutError(f"no {path} after {timeout} s")
        time.sleep(0.01)
