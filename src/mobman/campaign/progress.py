"""The progress display of a running campaign: samples done, samples/s, failures, ETA.

Drawn with ``rich`` on stderr (stdout keeps the one summary line a script can read);
nothing is imported or drawn when the display is off (``--quiet``).
"""

from __future__ import annotations

import time


class Progress:
    """Samples done, samples/s, failures so far and the ETA of a campaign run.

    Used as a context manager around the run; :meth:`advance` after every stored task.

    Parameters
    ----------
    tasks_done : int
        Tasks already complete when the run starts (a resume).
    tasks_total : int
        Tasks of the campaign.
    runs_done : int
        Runs (samples x configs) already complete.
    nrows : int
        Samples per config.
    nconfigs : int
        Controller configs.
    failures : int
        Failed runs among those already complete.
    show : bool
        Draw the display (False: count only).
    """

    def __init__(self, tasks_done: int, tasks_total: int, runs_done: int, nrows: int, nconfigs: int,
                 failures: int, *, show: bool) -> None:
        self.total_runs = nrows * nconfigs
        self.done_runs = 0
        self.base_runs = runs_done
        self.failures = failures
        self.show = show
        self.nconfigs = nconfigs
        self._bar = None
        self._t0 = time.perf_counter()
        self._tasks_done = tasks_done
        self._tasks_total = tasks_total

    def __enter__(self):
        """Start the display (when shown)."""
        if self.show:
            from rich.console import Console
            from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

            self._bar = Progress(
                TextColumn("campaign"), BarColumn(),
                TextColumn("{task.fields[runs]}"), TextColumn("{task.fields[rate]}"),
                TextColumn("{task.fields[fail]}"), TextColumn("ETA"), TimeRemainingColumn(),
                console=Console(stderr=True), transient=False,
            )
            self._bar.__enter__()
            self._id = self._bar.add_task("runs", total=self._tasks_total,
                                          completed=self._tasks_done, runs="", rate="", fail="")
            self._refresh()
        return self

    def __exit__(self, *exc) -> None:
        """Stop the display, leaving its last state on the terminal."""
        if self._bar is not None:
            self._bar.__exit__(*exc)

    def advance(self, samples: int, failures: int) -> None:
        """Count one stored task.

        Parameters
        ----------
        samples : int
            Its samples.
        failures : int
            How many of them failed.
        """
        self.done_runs += samples
        self.failures += failures
        self._tasks_done += 1
        if self._bar is not None:
            self._refresh()

    def _refresh(self) -> None:
        """Redraw: samples done of the total, rates per sample and per run, failures."""
        el = time.perf_counter() - self._t0
        rate = self.done_runs / el if el > 0 and self.done_runs else 0.0
        done = (self.base_runs + self.done_runs) / self.nconfigs
        self._bar.update(
            self._id, completed=self._tasks_done,
            runs=f"{done:,.0f}/{self.total_runs / self.nconfigs:,.0f} samples",
            rate=f"{rate / self.nconfigs:,.0f} samples/s ({rate:,.0f} runs/s)",
            fail=f"{self.failures} failed",
        )
