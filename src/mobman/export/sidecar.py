"""A CSV file and its JSON sidecar, replaced so that every instant leaves a readable pair.

A CSV cannot carry its layout, so ``FILE.csv.json`` does (the CSV stays plain for pandas,
R and spreadsheets). Two files cannot be renamed in one step; instead the sidecar names
the table it describes by content (``csv_sha256``), and while the CSV is being replaced
it describes the table still in place too (``previous``):

1. the new CSV is written to a temporary file beside it (flushed to disk);
2. the sidecar is replaced by one describing the new table and, under ``previous``,
   the one in place;
3. the temporary is renamed onto ``FILE.csv``;
4. the sidecar is replaced by one describing the new table only.

A kill during 1 or 2 leaves the old pair (and a temporary, swept by the next export);
between 2 and 3 the old CSV, which ``previous`` describes; between 3 and 4 the new CSV,
which the sidecar describes. Readers hash the CSV only when ``previous`` is there. A
first write (no CSV in place) writes the sidecar in step 2 and skips step 4; an old CSV
without a readable sidecar gets an empty ``previous`` (it stays unreadable, as it was).
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

from mobman.errors import MobmanInputError


def csv_sidecar(path: str | os.PathLike) -> Path:
    """Return the metadata file that goes with a CSV export.

    Parameters
    ----------
    path : str or path-like
        The CSV file.

    Returns
    -------
    Path
        ``FILE.csv.json``.
    """
    path = Path(path)
    return path.with_name(path.name + ".json")


def _sha256(path: Path) -> str:
    """Return the hex SHA-256 of a file's bytes.

    Parameters
    ----------
    path : pathlib.Path
        The file.

    Returns
    -------
    str
        64 hex digits.
    """
    with open(path, "rb") as fh:
        return hashlib.file_digest(fh, "sha256").hexdigest()


def _matching(meta: dict[str, Any], path: Path) -> dict[str, Any] | None:
    """Return the description in a sidecar of the CSV now at ``path``.

    Parameters
    ----------
    meta : dict
        A parsed sidecar.
    path : pathlib.Path
        The CSV.

    Returns
    -------
    dict or None
        The sidecar without ``previous`` when it describes the CSV (always, for a sidecar
        from a completed write or from before the hash), ``previous`` when that does,
        ``None`` when neither does.
    """
    own = {k: v for k, v in meta.items() if k != "previous"}
    previous = meta.get("previous")
    if previous is None or "csv_sha256" not in own:
        return own  # a completed write: the pair belongs together, no need to hash
    digest = _sha256(path)
    for candidate in (own, previous):
        if candidate.get("csv_sha256") == digest:
            return candidate
    return None


def read_sidecar(path: str | os.PathLike) -> dict[str, Any]:
    """Return the metadata that describes the CSV now at ``path``.

    Parameters
    ----------
    path : str or path-like
        The CSV file.

    Returns
    -------
    dict
        The sidecar's description of this table (``csv_sha256`` included).

    Raises
    ------
    MobmanInputError
        A missing sidecar, or one that describes another table than the CSV beside it.
    """
    path = Path(path)
    sidecar = csv_sidecar(path)
    if not sidecar.exists():
        raise MobmanInputError(f"{path}: its metadata file {sidecar.name} is missing")
    meta = _matching(json.loads(sidecar.read_text()), path)
    if meta is None:
        raise MobmanInputError(
            f"{path}: its metadata file {sidecar.name} describes another table "
            "(the CSV was changed after it was written)")
    return meta


def write_csv_pair(path: str | os.PathLike, meta: dict[str, Any],
                   write_table: Callable[[Path], None]) -> Path:
    """Write a CSV file and its sidecar so that a kill at any instant leaves a readable pair.

    Parameters
    ----------
    path : str or path-like
        The CSV file (its folder exists).
    meta : dict
        What the sidecar says about the table (JSON-able); ``csv_sha256`` is added.
    write_table : callable
        ``write_table(tmp)`` writes the CSV to the temporary path ``tmp``.

    Returns
    -------
    Path
        ``path``.
    """
    from mobman.io import atomic_path, write_text

    path = Path(path)
    sidecar = csv_sidecar(path)
    replacing = path.exists()
    previous: dict[str, Any] = {}  # describes no table: the old CSV reads as "another table"
    if replacing and sidecar.exists():
        try:
            previous = _matching(json.loads(sidecar.read_text()), path) or {}
        except (OSError, ValueError):
            previous = {}  # an unreadable old pair: nothing to keep readable
        if previous and "csv_sha256" not in previous:
            previous = {**previous, "csv_sha256": _sha256(path)}
    with atomic_path(path) as tmp:
        write_table(tmp)
        own = {**meta, "csv_sha256": _sha256(tmp)}
        # the sidecar goes first: from here on it describes whichever CSV is in place
        first = {**own, "previous": previous} if replacing else own
        write_text(sidecar, json.dumps(first, indent=1, default=str))
    if replacing:
        write_text(sidecar, json.dumps(own, indent=1, default=str))
    return path
