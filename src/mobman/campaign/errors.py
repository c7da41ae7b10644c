"""What can stop a campaign command, each with its one-line message and exit status.

=============================  =========  ==============================================
exception                      exit       when
=============================  =========  ==============================================
:class:`CampaignDamaged`       2          a part or the design missing or changed on disk
:class:`CampaignLocked`        1          another process runs the same folder
:class:`CampaignStorageError`  1          a write into the folder failed (full disk)
:class:`CampaignTaskError`     1          a task could not be computed (a lost worker)
:class:`CampaignInterrupted`   130 / 143  Ctrl-C or SIGTERM stopped the run
=============================  =========  ==============================================

In every case the parts completed before are kept and ``mobman campaign resume DIR``
continues (after the cause is removed).
"""

from __future__ import annotations

import signal

from mobman.errors import MobmanInputError


class CampaignDamaged(MobmanInputError):
    """A part (or the design) is missing, or its bytes differ from their record.

    The message is one line naming the file and saying how to repair it
    (``mobman campaign resume DIR`` recomputes a part).
    """


class CampaignLocked(RuntimeError):
    """Another process holds the folder lock (a ``run`` or ``resume`` is going on).

    The message is one line naming the holder's pid, host, command and start time.
    """


class CampaignStorageError(RuntimeError):
    """Writing into the campaign folder failed (a full disk, a read-only file system).

    The message is one line; every part completed before is kept and
    ``mobman campaign resume DIR`` continues once the cause is removed.
    """


class CampaignTaskError(RuntimeError):
    """A task could not be computed (e.g. a Dask worker was lost too often)."""


class CampaignInterrupted(Exception):
    """Ctrl-C (SIGINT, exit 130) or SIGTERM (exit 143) stopped the run.

    The completed parts are on disk and ``resume`` continues.

    Parameters
    ----------
    signum : int
        The signal.
    done : int
        Tasks complete on disk.
    total : int
        Tasks of the campaign.
    """

    def __init__(self, signum: int, done: int, total: int) -> None:
        self.signum = signum
        self.exit_code = 128 + signum
        name = "interrupted" if signum == signal.SIGINT else "terminated"
        super().__init__(f"{name}: {done} of {total} tasks complete")
