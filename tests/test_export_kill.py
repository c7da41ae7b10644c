"""Exports killed with ``kill -9``: the target is the old file or the new one, whole; a CSV
and its sidecar always read as a pair; the next export sweeps the orphan temporaries.

Oracles: the results in memory (what was there before, what was being written), read back
bit for bit. The child process is stopped at a chosen instant by a hook on ``os.replace``
(it stops itself with SIGSTOP, which the parent sees through ``waitpid(WUNTRACED)``) or,
for a write in progress, killed as soon as its temporary file appears: events, not sleeps.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from test_export import SUFFIX, assert_same_result

import mobman as mm
from mobman import export
from mobman.errors import MobmanInputError

pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="kill -9 and SIGSTOP are POSIX")

#: Child: read a result, install the stop hook, write the result to the target.
CHILD = r"""
import os, signal, sys
from mobman import export
from mobman.errors import MobmanInputError

src, target, fmt, stop_at = sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4])
res = export.read(src)
calls = [0]
replace = os.replace

def hooked(a, b, *args, **kw):
    calls[0] += 1
    if calls[0] == stop_at:
        os.kill(os.getpid(), signal.SIGSTOP)  # the parent kills us here, before this rename
    return replace(a, b, *args, **kw)

os.replace = hooked
export.write(res, target, fmt)
"""

#: Child: write a large synthetic result to a CSV (seconds of work), no hook.
BIG_CHILD = r"""
import sys
from types import SimpleNamespace
import numpy as np
from mobman import export
from mobman.errors import MobmanInputError

nb, nt = 4, 12_000
rng = np.random.default_rng(0)
a = lambda *s: rng.standard_normal(s)
res = SimpleNamespace(
    t=np.arange(nt) * 0.01, x=a(nb, nt, 9), tau=a(nb, nt, 4), q_vd=a(1, nt, 3), nu_r=a(1, nt, 2),
    q_rd=a(1, nt, 2), signals={"nu_d": a(nb, nt, 2)}, controller_state=a(nb, nt, 8),
    success=np.ones(nb, bool), failed_at_s=np.full(nb, np.nan), failure=np.zeros(nb, np.int8),
    message=[""] * nb, last_state=a(nb, 9), metrics={}, controller="robust_adaptive",
    plant="paper", labels=[], control_period=0.01, mode="zoh",
)
export.write(res, sys.argv[1])
"""


@pytest.fixture(scope="module", autouse=True)
def _numpy_backend():
    """Short runs on the NumPy path (no JIT compilation to wait for)."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("MOBMAN_BACKEND", "numpy")
        yield


def _run(horizon: float, nb: int):
    sc = mm.paper_scenario()
    x0 = np.tile(sc.x0(), (nb, 1))
    x0[:, 0] += np.linspace(0.0, 0.3, nb)
    return mm.simulate(sc.plant("inertia_floor"), sc.controller("robust_adaptive"),
                       sc.reference(), x0, horizon=horizon, labels=[f"s{i}" for i in range(nb)])


@pytest.fixture(scope="module")
def old_new(tmp_path_factory):
    """Two different results and a lossless copy of the new one for the child to read."""
    old, new = _run(0.2, 2), _run(0.3, 3)
    src = export.write(new, tmp_path_factory.mktemp("src") / "new.mat")
    return old, new, src


def _temporaries(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.endswith(".tmp"))


def _kill_at(src: Path, target: Path, fmt: str, stop_at: int) -> None:
    """Run the child until its ``stop_at``-th ``os.replace``, then ``kill -9`` it."""
    proc = subprocess.Popen([sys.executable, "-c", CHILD, str(src), str(target), fmt,
                             str(stop_at)], stderr=subprocess.PIPE)
    _, status = os.waitpid(proc.pid, os.WUNTRACED)  # returns when the child stops (or ends)
    assert os.WIFSTOPPED(status), f"the child ended first: {proc.stderr.read().decode()[-2000:]}"
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()  # reaped: its pid is free, so the sweep sees a dead writer
    proc.stderr.close()


@pytest.mark.parametrize("fmt", ["parquet", "nc", "mat", "csv"])
def test_killed_before_the_rename_keeps_the_old_file(fmt, old_new, tmp_path):
    """Oracle: the old result. Killed with the new file complete under its temporary name,
    the target is still the old file; the next export into the folder removes the orphan."""
    old, _, src = old_new
    target = tmp_path / f"run{SUFFIX[fmt]}"
    export.write(old, target)
    # the CSV's first rename is its sidecar's; its table's is the second
    _kill_at(src, target, fmt, stop_at=2 if fmt == "csv" else 1)
    assert _temporaries(tmp_path), "the killed writer left no temporary (nothing tested)"
    assert_same_result(old, export.read(target))
    export.write(old, tmp_path / "other.mat")
    assert _temporaries(tmp_path) == []
    assert_same_result(old, export.read(target))


@pytest.mark.parametrize(("stop_at", "expect"), [(1, "old"), (2, "old"), (3, "new"), (0, "new")])
def test_csv_overwrite_killed_at_each_step_leaves_a_readable_pair(stop_at, expect, old_new,
                                                                   tmp_path):
    """Oracle: the old and the new result. The overwrite renames the sidecar (describing
    both tables), then the CSV, then the sidecar (the new table only); killed before any
    of these (or not at all: 0) the pair reads back as one whole result."""
    old, new, src = old_new
    target = tmp_path / "run.csv"
    export.write(old, target)
    if stop_at:
        _kill_at(src, target, "csv", stop_at)
    else:
        subprocess.run([sys.executable, "-c", CHILD, str(src), str(target), "csv", "0"],
                       check=True)
    assert_same_result(old if expect == "old" else new, export.read(target))
    export.write(old, tmp_path / "other.parquet")
    assert _temporaries(tmp_path) == []


def test_killed_while_writing_a_large_csv(old_new, tmp_path):
    """Oracle: the old result. The child is killed as soon as its temporary appears (the
    write takes seconds): the old pair reads back whole (or, should the write have ended
    first, the new one); the next export sweeps the rest."""
    old, _, _ = old_new
    target = tmp_path / "run.csv"
    export.write(old, target)
    proc = subprocess.Popen([sys.executable, "-c", BIG_CHILD, str(target)],
                            stderr=subprocess.PIPE)
    try:
        while not _temporaries(tmp_path):
            assert proc.poll() is None, proc.stderr.read().decode()[-2000:]
            time.sleep(0.002)  # polling for the event; the write itself lasts seconds
        os.kill(proc.pid, signal.SIGKILL)
    finally:
        proc.kill()
        proc.wait()
        proc.stderr.close()
    back = export.read_flat(target)
    if back.t.size == old.t.size:  # killed mid-write, as intended: the old pair, whole
        assert _temporaries(tmp_path), "the killed writer left no temporary"
        assert_same_result(old, export.read(target))
    else:  # a machine so loaded that the whole write ended before the kill: the new pair
        assert back.t.size == 12_000 and back.nbatch == 4
    export.write(old, tmp_path / "other.csv")
    assert _temporaries(tmp_path) == []


def test_sidecar_names_its_table(old_new, tmp_path):
    """Oracle: the CSV's bytes. The sidecar records the SHA-256 of the table it describes;
    a sidecar caught mid-replacement picks the description of the table in place, and
    refuses a table that neither describes."""
    import hashlib

    old, new, _ = old_new
    target = export.write(old, tmp_path / "run.csv")
    sidecar = export.csv_sidecar(target)
    meta = json.loads(sidecar.read_text())
    assert meta["csv_sha256"] == hashlib.sha256(target.read_bytes()).hexdigest()
    assert "previous" not in meta
    # a pair in the middle of an overwrite: both descriptions, the old table in place
    other = export.write(new, tmp_path / "new.csv")
    mid = {**json.loads(export.csv_sidecar(other).read_text()), "previous": meta}
    sidecar.write_text(json.dumps(mid))
    assert_same_result(old, export.read(target))
    target.write_text(target.read_text().replace("s0", "s9", 1))  # neither table
    with pytest.raises(MobmanInputError, match="describes another table"):
        export.read(target)


def test_sidecar_without_a_hash_still_reads(old_new, tmp_path):
    """Oracle: the result in memory; a sidecar from before the hash (no ``csv_sha256``)
    reads as it always did, and an overwrite of that pair keeps it readable."""
    old, _, _ = old_new
    target = export.write(old, tmp_path / "run.csv")
    sidecar = export.csv_sidecar(target)
    meta = json.loads(sidecar.read_text())
    del meta["csv_sha256"]
    sidecar.write_text(json.dumps(meta, indent=1))
    assert_same_result(old, export.read(target))
    assert_same_result(old, export.read(export.write(old, target)))
