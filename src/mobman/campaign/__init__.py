"""Robustness campaigns: thousands of uncertain robots, paired across controllers.

A campaign spec (TOML, :mod:`mobman.campaign.spec`) names a base scenario, the
controllers (and gain grids) to compare, and distributions over the actual plant,
disturbances, initial state and reference. Samples get per-sample seeds
(:mod:`~mobman.campaign.design`), run in chunks through the batch simulator
(:mod:`~mobman.campaign.engine`, :mod:`~mobman.campaign.tasks`), locally or on Dask
(:mod:`~mobman.campaign.cluster`), and every chunk's rows land in a Parquet part written
atomically and recorded with its SHA-256 (:mod:`~mobman.campaign.storage`), so a stopped
or damaged campaign resumes to exactly the rows of an uninterrupted one.
:mod:`~mobman.campaign.report` summarises it (:mod:`~mobman.campaign.stats`);
:mod:`~mobman.campaign.replay` reruns one sample alone with its full time series.

Modules, lowest first (each imports only those above it in this list): ``errors``,
``storage``, ``lock``, ``spec``/``build``/``design``/``disturbances``, ``tasks``, ``cluster``,
``progress``, ``engine``, ``replay``, ``stats``, ``report_figures``, ``report``; this package
only re-exports.

>>> import mobman.campaign as mc                                      # doctest: +SKIP
>>> spec = mc.load_campaign("paper_uncertainty.toml")
>>> mc.run_campaign(spec, "out")
>>> mc.write_report("out")
>>> mc.replay_sample("out", 17)
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

import mobman.io as mio
from mobman.campaign.engine import RunSummary, create_campaign, execute
from mobman.campaign.errors import (
    CampaignDamaged,
    CampaignInterrupted,
    CampaignLocked,
    CampaignStorageError,
    CampaignTaskError,
)
from mobman.campaign.lock import folder_lock
from mobman.campaign.spec import CampaignSpec, load_campaign, parse_campaign
from mobman.campaign.tasks import load_spec


def run_campaign(spec: CampaignSpec | str | Path, out: str | Path, *, jobs: int | None = None,
                 chunk_size: int | None = None, scheduler: str | None = None,
                 traces: int | None = None, backend: str = "auto", progress: bool = False,
                 allow_imports: bool = False) -> RunSummary:
    """Create the campaign folder ``out`` and run every task.

    The folder is checked and locked before anything is simulated; the lock is held from
    the creation of the folder to its manifest.

    Parameters
    ----------
    spec : CampaignSpec or str or pathlib.Path
        The spec, or its TOML file.
    out : str or pathlib.Path
        The folder to create.
    jobs, chunk_size, scheduler, traces, backend, progress
        As :func:`~mobman.campaign.engine.create_campaign` and
        :func:`~mobman.campaign.engine.execute` take them.
    allow_imports : bool, optional
        Let the base scenario's plug-ins load.

    Returns
    -------
    RunSummary
        What the run did.

    Raises
    ------
    MobmanInputError
        A bad spec or option, an unwritable ``out``, a folder holding a campaign.
    CampaignLocked, CampaignStorageError, CampaignInterrupted, CampaignTaskError
        As :func:`~mobman.campaign.engine.execute`.
    """
    if not isinstance(spec, CampaignSpec):
        spec = load_spec(spec, allow_imports=allow_imports)
    out = Path(out)
    if scheduler is not None:
        from mobman.campaign.cluster import check_scheduler

        check_scheduler(scheduler)
    mio.check_output_dir(out)
    with folder_lock(out, "run_campaign"):
        create_campaign(spec, spec.data, out, chunk_size=chunk_size, jobs=jobs, traces=traces,
                        backend=backend, locked=True)
        return execute(out, jobs=jobs, scheduler=scheduler, progress=progress,
                       allow_imports=allow_imports, locked=True)


def resume_campaign(out: str | Path, *, jobs: int | None = None, scheduler: str | None = None,
                    progress: bool = False, allow_imports: bool = False,
                    allow_backend_change: bool = False, on_note=None) -> RunSummary:
    """Recompute what is missing or damaged in the campaign folder ``out``; write its manifest.

    Parameters
    ----------
    out : str or pathlib.Path
        The campaign folder.
    jobs, scheduler, progress, allow_imports, allow_backend_change, on_note
        As :func:`~mobman.campaign.engine.execute` takes them.

    Returns
    -------
    RunSummary
        What this execution did (``tasks_run == 0``: it was complete and verified).

    Raises
    ------
    MobmanInputError, CampaignLocked, CampaignStorageError, CampaignInterrupted, CampaignTaskError
        As :func:`~mobman.campaign.engine.execute`.
    """
    return execute(Path(out), jobs=jobs, scheduler=scheduler, progress=progress,
                   allow_imports=allow_imports, allow_backend_change=allow_backend_change,
                   on_note=on_note)


def example_spec(name: str = "paper_uncertainty") -> Path:
    """Path of a packaged example spec.

    Parameters
    ----------
    name : str, optional
        ``mobman/campaign/examples/<name>.toml``; default ``paper_uncertainty``.

    Returns
    -------
    pathlib.Path
        The file.
    """
    return Path(str(resources.files("mobman.campaign").joinpath("examples", f"{name}.toml")))


def write_report(out: str | Path, **kw) -> Path:
    """Write ``report.md`` of the campaign in ``out`` (:func:`mobman.campaign.report.write_report`).

    Parameters
    ----------
    out : str or pathlib.Path
        The campaign folder.
    **kw
        ``out``, ``bootstrap_seed``, ``allow_imports``.

    Returns
    -------
    pathlib.Path
        The report.
    """
    from mobman.campaign.report import write_report as _write

    return _write(Path(out), **kw)


def replay_sample(out: str | Path, sample: int, **kw):
    """Rerun ``sample`` of the campaign in ``out`` alone
    (:func:`mobman.campaign.replay.replay_sample`).

    The function is not called ``replay``: that name is the submodule's.

    Parameters
    ----------
    out : str or pathlib.Path
        The campaign folder.
    sample : int
        Sample id.
    **kw
        ``config``, ``out``, ``figure``, ``timeseries``, ``allow_imports``.

    Returns
    -------
    list of ReplayResult
        One per config.
    """
    from mobman.campaign.replay import replay_sample as _replay

    return _replay(Path(out), sample, **kw)


__all__ = [
    "CampaignDamaged", "CampaignInterrupted", "CampaignLocked", "CampaignSpec",
    "CampaignStorageError", "CampaignTaskError", "RunSummary", "create_campaign", "example_spec",
    "execute", "load_campaign", "parse_campaign", "replay_sample", "resume_campaign",
    "run_campaign", "write_report",
]
