"""The exclusive lock of a campaign folder: one ``run`` or ``resume`` at a time.

Why a lock: two processes running the same campaign folder would both compute every
missing task, and the second one's start-up (sweeping temporaries, removing damaged
parts) could remove a part the first one is writing. ``fcntl.flock`` on ``DIR/.lock``
is held for the whole run and released by the kernel when the holder exits in any way
(``kill -9`` included), so a stale lock never needs removing by hand. Readers
(``report``, ``replay``, exports) take no lock: every file they read was renamed into
place whole and is checked against its checksum.
"""

from __future__ import annotations

import contextlib
import json
import os
import socket
import sys
from collections.abc import Iterator
from datetime import UTC, datetime
from pathlib import Path

from mobman.campaign.errors import CampaignLocked
from mobman.campaign.storage import LOCK_FILE, os_reason
from mobman.errors import MobmanInputError


@contextlib.contextmanager
def folder_lock(root: Path, command: str | None = None) -> Iterator[Path]:
    """Hold the campaign folder's exclusive lock for the block (creating the folder).

    Why a lock: two processes running the same campaign folder would both compute every
    missing task, and the second one's start-up (sweeping temporaries) would remove the
    part the first one is writing. ``fcntl.flock`` on ``DIR/.lock`` is released by the
    kernel when the holder exits in any way (``kill -9`` included), so a stale lock never
    needs removing by hand; the file itself stays (removing a lock file races with a
    process that just opened it). The holder writes its pid, host, command and start time
    into the file, so the refused process can say who holds it.

    Parameters
    ----------
    root : pathlib.Path
        The campaign folder; created (with parents) if it does not exist.
    command : str, optional
        What the holder runs (default: this process's command line).

    Yields
    ------
    pathlib.Path
        The lock file.

    Raises
    ------
    CampaignLocked
        Another process holds the lock (one line naming it).
    MobmanInputError
        The folder cannot be created or written (one line).
    """
    root = Path(root)
    path = root / LOCK_FILE
    try:
        root.mkdir(parents=True, exist_ok=True)
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    except OSError as exc:
        raise MobmanInputError(f"{root}: cannot be created or written ({os_reason(exc)})") from None
    try:
        try:
            import fcntl
        except ImportError:  # pragma: no cover - no flock (Windows): run unlocked
            fcntl = None
        if fcntl is not None:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                raise CampaignLocked(f"{root} is in use by {_holder(path)}; wait for it to finish "
                                     "or stop it, then run  mobman campaign resume") from None
        info = {"pid": os.getpid(), "host": socket.gethostname(),
                "command": command or " ".join(sys.argv),
                "started": datetime.now(UTC).isoformat(timespec="seconds")}
        with contextlib.suppress(OSError):  # the information is a courtesy; the lock is the flock
            os.ftruncate(fd, 0)
            os.pwrite(fd, (json.dumps(info) + "\n").encode(), 0)
        yield path
    finally:
        os.close(fd)  # closing the descriptor releases the flock


def _holder(path: Path) -> str:
    """Who holds the lock at ``path``, from what it wrote there (one phrase)."""
    try:
        info = json.loads(path.read_text())
        return (f"pid {info['pid']} on {info['host']} (started {info['started']}: "
                f"{info['command']})")
    except (OSError, ValueError, KeyError, TypeError):
        return "another process (it has not written its pid yet)"
