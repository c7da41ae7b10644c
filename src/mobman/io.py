"""Files written whole or not at all (style pattern 14).

``with atomic_path(path) as tmp: write(tmp)`` writes to a temporary name in the same
folder and renames it onto ``path`` only when the block succeeds; an interrupted or
failed write leaves the old file (or none), never a partial one.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator
from pathlib import Path


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[Path]:
    """Give a temporary path beside ``path``, renamed onto it (``os.replace``) on success.

    Used as ``with atomic_path(path) as tmp: write(tmp)``. The temporary file
    ``.<name>.<pid>.tmp`` in the same folder is flushed to disk (``fsync``) and renamed
    when the block ends without an exception; it is removed in every case, so a failed
    or interrupted write leaves the old file (or none), never a partial one. If the
    block writes nothing, ``os.replace`` raises :class:`FileNotFoundError`.

    Parameters
    ----------
    path : str or os.PathLike
        The final file.

    Yields
    ------
    pathlib.Path
        The temporary path to write to.
    """
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        yield tmp
        if tmp.exists():
            with open(tmp, "rb") as fh:
                os.fsync(fh.fileno())
        os.replace(tmp, path)
    finally:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()


def write_text(path: str | os.PathLike, text: str) -> Path:
    """Write ``text`` to ``path`` atomically (see :func:`atomic_path`).

    Parameters
    ----------
    path : str or os.PathLike
        The file.
    text : str
        Its content.

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    with atomic_path(path) as tmp:
        tmp.write_text(text)
    return Path(path)


def check_output_dir(path: str | os.PathLike | None, *, name: str = "--out") -> Path:
    """Check, before any work, that an output folder exists or can be created.

    Nothing is created: the nearest existing ancestor must be a writable folder.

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
        created or written (an ancestor that is a file, no write permission); one line
        naming ``name``.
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
    if not os.access(probe, os.W_OK | os.X_OK):
        raise MobmanInputError(f"{name} {str(p)!r} cannot be created or written (no permission on {str(probe)!r})")
    return p
