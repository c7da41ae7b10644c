"""Campaigns on a Dask cluster (``--scheduler``): a two-worker ``LocalCluster``.

Oracle: the same campaign run in one local process (rows bit for bit, timing aside).
"""

from __future__ import annotations

import os
import signal

import pytest
from test_campaign_support import assert_same_rows, write_spec

import mobman.campaign as mc
from mobman.campaign import storage

distributed = pytest.importorskip("distributed")
BACKEND = "numpy"


@pytest.fixture(scope="module")
def cluster():
    c = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                 dashboard_address=None)
    yield c
    c.close()


@pytest.fixture(scope="module")
def local(tmp_path_factory):
    d = tmp_path_factory.mktemp("local")
    spec = write_spec(d, samples=12, horizon=0.5)
    mc.run_campaign(spec, d / "run", jobs=1, chunk_size=4, backend=BACKEND)
    return spec, storage.read_rows(d / "run")


def test_local_cluster_gives_the_rows_of_a_local_run(cluster, local, tmp_path):
    """Oracle: the local single-process run (chunks of 4) against the cluster (chunks of 3)."""
    spec, rows = local
    s = mc.run_campaign(spec, tmp_path / "run", chunk_size=3, scheduler=cluster.scheduler_address,
                        backend=BACKEND)
    assert s.complete and s.rows == len(rows)
    assert_same_rows(storage.read_rows(tmp_path / "run"), rows)


def test_lost_worker_then_resume_gives_the_rows_of_a_local_run(cluster, local, tmp_path):
    """Oracle: the local run. One of the two workers is killed (SIGKILL) as soon as the
    first chunk is stored: Dask reruns its tasks elsewhere, or the run stops with one
    line naming the lost task; either way ``resume`` ends with exactly the local rows."""
    spec, rows = local
    client = distributed.Client(cluster.scheduler_address)
    pids = list(client.run(os.getpid).values())
    client.close()
    killed = []

    def kill_one(task) -> None:
        if not killed:
            os.kill(pids[0], signal.SIGKILL)
            killed.append(task)

    root = tmp_path / "run"
    spec_obj = mc.load_campaign(spec)
    mc.create_campaign(spec_obj, spec_obj.data, root, chunk_size=1, backend=BACKEND)
    try:
        mc.execute(root, scheduler=cluster.scheduler_address, progress=False, on_task_done=kill_one)
    except mc.CampaignTaskError as exc:
        assert "resume" in str(exc) and "\n" not in str(exc)
    assert killed
    mc.resume_campaign(root, scheduler=cluster.scheduler_address)
    again = storage.read_rows(root)
    assert_same_rows(again, rows)
    assert not again.duplicated(["sample", "config"]).any()


def test_unreachable_scheduler_is_one_line(tmp_path, local):
    """Oracle: the CLI convention, exit 2 with one line naming --scheduler, before any folder
    is made."""
    import contextlib
    import io

    from mobman.commands.campaign import main

    spec, _ = local
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        code = main(["campaign", "run", str(spec), "--out", str(tmp_path / "x"), "--scheduler", "tcp://127.0.0.1:9",
                     "--quiet"])
    assert code == 2 and "--scheduler" in err.getvalue() and err.getvalue().count("\n") == 1
    assert not (tmp_path / "x").exists()
