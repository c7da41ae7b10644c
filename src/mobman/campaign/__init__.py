"""Robustness campaigns: thousands of uncertain robots, paired across controllers.

A campaign spec (TOML, :mod:`mobman.campaign.spec`) names a base scenario, the
controllers (and gain grids) to compare, and distributions over the actual plant,
disturbances, initial state and reference. Samples get per-sample seeds
(:mod:`~mobman.campaign.design`), run in chunks through the batch simulator
(:mod:`~mobman.campaign.engine`), locally or on Dask, and every chunk's rows land in a
Parquet dataset written atomically (:mod:`~mobman.campaign.storage`), so a stopped
campaign resumes to exactly the rows of an uninterrupted one.
:mod:`~mobman.campaign.report` summarises it; :mod:`~mobman.campaign.replay` reruns one
sample alone with its full time series.

>>> import mobman.campaign as mc                                      # doctest: +SKIP
>>> spec = mc.load_campaign("paper_uncertainty.toml")
>>> mc.run_campaign(spec, "out")
>>> mc.write_report("out")
>>> mc.replay_sample("out", 17)
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from mobman.campaign.engine import (
    CampaignInterrupted,
    CampaignTaskError,
    RunSummary,
    create_campaign,
    execute,
)
from mobman.campaign.spec import CampaignSpec, load_campaign, parse_campaign


def run_campaign(spec: CampaignSpec | str | Path, out: str | Path, *, jobs: int | None = None,
                 chunk_size: int | None = None, scheduler: str | None = None, traces: int | None = None,
                 backend: str = "auto", progress: bool = False) -> RunSummary:
    """Create the campaign folder ``out`` and run every task (see :func:`execute`)."""
    if not isinstance(spec, CampaignSpec):
        spec = load_campaign(spec)
    create_campaign(spec, spec.data, Path(out), chunk_size=chunk_size, jobs=jobs, traces=traces, backend=backend)
    return execute(Path(out), jobs=jobs, scheduler=scheduler, progress=progress)


def resume_campaign(out: str | Path, *, jobs: int | None = None, scheduler: str | None = None,
                    progress: bool = False) -> RunSummary:
    """Run what is missing in the campaign folder ``out`` and write its manifest."""
    return execute(Path(out), jobs=jobs, scheduler=scheduler, progress=progress)


def example_spec(name: str = "paper_uncertainty") -> Path:
    """Path of a packaged example spec (``mobman/campaign/examples/<name>.toml``)."""
    return Path(str(resources.files("mobman.campaign").joinpath("examples", f"{name}.toml")))


def write_report(out: str | Path, **kw):
    from mobman.campaign.report import write_report as _write

    return _write(Path(out), **kw)


def replay_sample(out: str | Path, sample: int, **kw):
    """Rerun ``sample`` of the campaign in ``out`` alone (see :mod:`mobman.campaign.replay`;
    the function is not called ``replay``: that name is the submodule's)."""
    from mobman.campaign.replay import replay_sample as _replay

    return _replay(Path(out), sample, **kw)


__all__ = [
    "CampaignInterrupted", "CampaignSpec", "CampaignTaskError", "RunSummary", "create_campaign", "example_spec",
    "execute", "load_campaign", "parse_campaign", "replay_sample", "resume_campaign", "run_campaign", "write_report",
]
