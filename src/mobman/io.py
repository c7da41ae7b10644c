"""Files written whole or not at all: mobman's one atomic-write helper (style pattern 14).

``with atomic_path(path) as tmp: write(tmp)`` writes to a temporary name in the same
folder and renames it onto ``path`` only when the block succeeds; an interrupted or
failed write leaves the old file (or none), never a partial one.

The temporary of ``folder/name`` is ``folder/.name.<pid>.tmp``: in the target folder, so
the final ``os.replace`` is a rename within one file system (atomic on POSIX), hidden
(a leading dot), and named after the writing process, so :func:`sweep_temporaries` can
tell a temporary that a killed process left (``kill -9``, a power cut: no ``finally``
runs) from one that a running process is still writing.

==========================  ==========================================================
:func:`atomic_path`         context manager: a temporary path, renamed on success
:func:`write_text`          a text file, atomically
:func:`write_bytes`         a binary file, atomically
:func:`write_json`          a JSON document (indented, ending in a newline), atomically
:func:`sweep_temporaries`   remove the temporaries dead or old writers left in a folder
:func:`check_output_dir`    refuse an output folder that cannot be written, before work
==========================  ==========================================================
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import time
from collections.abc import Callable, Iterator
from pathlib import Path

_TEMPORARY = re.compile(r"^\..+\.(\d+)\.tmp$")
"""The name of a temporary: ``.<name>.<pid>.tmp`` (the pid is the writer's)."""


def temporary_name(path: str | os.PathLike) -> Path:
    """Return the temporary path :func:`atomic_path` writes ``path`` through.

    Parameters
    ----------
    path : str or os.PathLike
        The final file.

    Returns
    -------
    pathlib.Path
        ``path``'s folder / ``.<name>.<pid>.tmp`` for this process.
    """
    path = Path(path)
    return path.with_name(f".{path.name}.{os.getpid()}.tmp")


def _fsync_folder(folder: Path) -> None:
    """Flush a folder's entry list (the rename) to disk; best effort (not every file
    system lets a folder be opened for it)."""
    with contextlib.suppress(OSError):
        fd = os.open(folder, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[Path]:
    """Give a temporary path beside ``path``, renamed onto it (``os.replace``) on success.

    Used as ``with atomic_path(path) as tmp: write(tmp)``. The temporary file
    ``.<name>.<pid>.tmp`` in the same folder is flushed to disk (``fsync``) and renamed
    when the block ends without an exception; it is removed on every other way out
    (an error, ``KeyboardInterrupt``, SIGTERM's exception, a full disk during the
    flush), so a failed or interrupted write leaves the old file (or none), never a
    partial one. If the block writes nothing, ``os.replace`` raises
    :class:`FileNotFoundError`.

    Parameters
    ----------
    path : str or os.PathLike
        The final file.

    Yields
    ------
    pathlib.Path
        The temporary path to write to.

    Raises
    ------
    OSError
        What writing, flushing or renaming raised (e.g. ``ENOSPC``); the temporary is
        gone and ``path`` untouched.
    """
    path = Path(path)
    tmp = temporary_name(path)
    try:
        yield tmp
        if tmp.exists():
            with open(tmp, "rb") as fh:
                os.fsync(fh.fileno())  # the data on disk before the name points at it
        os.replace(tmp, path)
        _fsync_folder(path.parent)
    finally:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()


def _write(path: str | os.PathLike, write: Callable[[Path], object]) -> Path:
    with atomic_path(path) as tmp:
        write(tmp)
    return Path(path)


def write_text(path: str | os.PathLike, text: str, *, encoding: str = "utf-8") -> Path:
    """Write ``text`` to ``path`` atomically (see :func:`atomic_path`).

    Parameters
    ----------
    path : str or os.PathLike
        The file.
    text : str
        Its content.
    encoding : str, optional
        Default UTF-8.

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    return _write(path, lambda tmp: tmp.write_text(text, encoding=encoding))


def write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically (see :func:`atomic_path`).

    Parameters
    ----------
    path : str or os.PathLike
        The file.
    data : bytes
        Its content.

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    return _write(path, lambda tmp: tmp.write_bytes(data))


def write_json(path: str | os.PathLike, data: object, *, indent: int | None = 2,
               sort_keys: bool = False, default: Callable[[object], object] | None = None) -> Path:
    """Write ``data`` as JSON to ``path`` atomically, ending in a newline.

    Parameters
    ----------
    path : str or os.PathLike
        The file.
    data : object
        A JSON-serialisable value.
    indent : int or None, optional
        ``json.dumps``' indent; default 2.
    sort_keys : bool, optional
        Sort the keys of every object; default False (insertion order).
    default : callable, optional
        ``json.dumps``' hook for values it cannot serialise.

    Returns
    -------
    pathlib.Path
        ``path``.

    Raises
    ------
    TypeError
        A value JSON cannot represent (nothing is written).
    """
    text = json.dumps(data, indent=indent, sort_keys=sort_keys, default=default) + "\n"
    return write_text(path, text)


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)  # signal 0: the existence check, nothing is sent
    except ProcessLookupError:
        return False
    except PermissionError:
        return True  # someone else's process
    return True


def sweep_temporaries(folder: str | os.PathLike, max_age_s: float = 3600.0) -> list[Path]:
    """Remove the temporaries (``.<name>.<pid>.tmp``) that dead or stale writers left.

    A temporary is removed when the process named in it is no longer running, or when
    it was last modified more than ``max_age_s`` ago (a pid can be reused by an
    unrelated process; an hour without a write is no writer). This process's own
    recent temporaries are kept. Called at the start of a run that writes into
    ``folder`` (:func:`check_output_dir` does). Folders and other names are left alone.

    Parameters
    ----------
    folder : str or os.PathLike
        The folder; nothing happens if it does not exist.
    max_age_s : float, optional
        Age (s) after which a temporary is removed whoever wrote it; default 3600.

    Returns
    -------
    list of pathlib.Path
        What was removed.
    """
    folder = Path(folder)
    removed: list[Path] = []
    try:
        entries = list(os.scandir(folder))
    except (FileNotFoundError, NotADirectoryError, PermissionError):
        return removed
    now = time.time()
    for entry in entries:
        m = _TEMPORARY.match(entry.name)
        if m is None:
            continue
        try:
            if not entry.is_file(follow_symlinks=False):
                continue
            age = now - entry.stat(follow_symlinks=False).st_mtime
        except FileNotFoundError:
            continue  # its writer renamed or removed it meanwhile
        pid = int(m.group(1))
        if age > max_age_s or (pid != os.getpid() and not _pid_alive(pid)):
            with contextlib.suppress(FileNotFoundError):
                os.unlink(entry.path)
                removed.append(Path(entry.path))
    return removed


def check_output_dir(path: str | os.PathLike | None, *, name: str = "--out") -> Path:
    """Check, before any work, that an output folder exists or can be created.

    Nothing is created: the nearest existing ancestor must be a writable folder. An
    existing folder is swept of stale temporaries (:func:`sweep_temporaries`).

    Parameters
    ----------
    path : str or os.PathLike or None
        The output folder.
    name : str, optional
        How messages name it (the CLI option); default ``"--out"``.

    Returns
    -------
    pathlib.Path
        ``path``.

    Raises
    ------
    MobmanInputError
        An empty (or None) path, an existing regular file, or a folder that cannot be
        created or written (an ancestor that is a file, no write permission, a file
        system such as ``/proc`` where nothing can be created); one line naming ``name``.
    """
    from mobman.errors import MobmanInputError

    if path is None or not str(path).strip():
        raise MobmanInputError(f"{name} must name a folder, got an empty path")
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise MobmanInputError(f"{name} {str(p)!r} is an existing file, expected a folder")
    probe = p
    while not probe.exists():
        parent = probe.parent
        if parent == probe:
            break
        probe = parent
    if probe.exists() and not probe.is_dir():
        raise MobmanInputError(f"{name} {str(p)!r} cannot be created: {str(probe)!r} is a file")
    if not os.access(probe, os.W_OK | os.X_OK) or not _can_create_in(probe):
        raise MobmanInputError(
            f"{name} {str(p)!r} cannot be created or written (no permission on {str(probe)!r})")
    if p.is_dir():
        sweep_temporaries(p)
    return p


def _can_create_in(folder: Path) -> bool:
    """Whether a file can really be created in ``folder``.

    ``os.access`` says yes for root, or for pseudo file systems (``/proc``, ``/sys``)
    whose permission bits do not mean what they say: creating (and removing) a probe
    file is the only honest test.
    """
    probe = folder / f".mobman-probe.{os.getpid()}.tmp"
    try:
        fd = os.open(probe, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o600)
    except OSError:
        return False
    os.close(fd)
    with contextlib.suppress(OSError):
        os.unlink(probe)
    return True
