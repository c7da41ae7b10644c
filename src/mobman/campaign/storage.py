"""A campaign folder: files written whole or not at all, each proving itself, the manifest last.

Layout of ``DIR``::

    campaign.json       what is being run: spec and base scenario text, fingerprint,
                        design size and checksum, chunk size, controller configs, the
                        backend of every config, the plug-ins by content hash
                        (written first)
    design.parquet      one row per sample: sample, seed, sampled values (written first)
    rows/part-cCCCCC-kKKK.parquet
                        the rows of chunk C for controller config K, one per sample
    traces/part-....parquet   decimated time series (only with ``traces``)
    parts.jsonl         the ledger: one line per part written, ``{"file", "rows",
                        "sha256"}``, appended after the part is on disk
    manifest.json       written last, when every part is there and verified: its
                        presence means the campaign is complete; it repeats every
                        part's row count and SHA-256
    .lock               the folder lock of the process running the campaign
                        (:mod:`mobman.campaign.lock`)
    units.csv           per column of the tables: its SQL-safe stored name (one schema for
                        all parts), unit, description, mobman's name (``plant.actual.R``:
                        what read_rows and read_design give back); mobman.export.names
    report.md, figures/ written by ``mobman campaign report``

Every file is written to a hidden temporary name in its folder, flushed and
``fsync``-ed, then ``os.replace``-d onto its name (:mod:`mobman.io`), so a reader only
ever sees complete files; Parquet readers skip names starting with ``.``.

Why checksums: an atomic rename protects against a writer that stops half-way, not
against what happens to a file afterwards (a flipped bit on a disk or in a copy, a file
truncated by a full disk during ``cp``, a part deleted by hand). Half of the single-byte
flips of a Parquet part still decode, to different numbers. Every part's SHA-256 and
row count are therefore recorded when it is written, and :func:`check_parts` compares
the bytes on disk against the record before anything reads them: ``resume`` recomputes
a part that fails, ``report`` and ``replay`` refuse it with one line naming it.
"""

from __future__ import annotations

import errno
import hashlib
import json
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

import mobman.io as mio
from mobman.campaign.errors import CampaignDamaged, CampaignStorageError
from mobman.errors import MissingExtraError, MobmanInputError

FORMAT_VERSION = 3
"""Version of the folder layout (2: parts with checksums, a lock; 3: safe names, units.csv)."""
READ_FORMATS = (2, 3)
"""Versions this mobman reads (report, replay, export); it resumes only its own."""
CAMPAIGN_FILE = "campaign.json"
DESIGN_FILE = "design.parquet"
MANIFEST_FILE = "manifest.json"
LEDGER_FILE = "parts.jsonl"
LOCK_FILE = ".lock"
ROWS_DIR = "rows"
TRACES_DIR = "traces"


def pyarrow():
    """Return the ``pyarrow`` module (with ``pyarrow.parquet`` loaded).

    Returns
    -------
    module
        ``pyarrow``.

    Raises
    ------
    MissingExtraError
        pyarrow is not installed (the ``campaign`` extra).
    """
    try:
        import pyarrow as pa
        import pyarrow.parquet
    except ImportError:
        raise MissingExtraError("pyarrow", "campaign", "storing campaign results") from None
    return pa


# --- JSON and Parquet, written atomically -------------------------------------------------

def _json_default(o):
    """JSON form of NumPy scalars and arrays (``json.dumps``' ``default`` hook)."""
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def write_json(path: Path, data: dict) -> None:
    """Write ``data`` as indented JSON to ``path`` atomically (NumPy values allowed).

    Parameters
    ----------
    path : pathlib.Path
        The file.
    data : dict
        The document.

    Raises
    ------
    OSError
        Writing failed (the old file, if any, is unchanged).
    """
    mio.write_json(path, data, default=_json_default)


def read_json(path: Path) -> dict:
    """Read a JSON document of a campaign folder.

    Parameters
    ----------
    path : pathlib.Path
        The file.

    Returns
    -------
    dict
        Its content.

    Raises
    ------
    CampaignDamaged
        The file cannot be read or is not valid JSON (one line naming it).
    """
    try:
        return json.loads(Path(path).read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise CampaignDamaged(f"{path}: cannot be read ({_why(exc)})") from None


def _why(exc: BaseException) -> str:
    """The short reason of an exception (``strerror`` of an ``OSError``)."""
    text = str(exc).strip()
    return getattr(exc, "strerror", None) or (text.splitlines()[0] if text else type(exc).__name__)


def sha256_of(path: Path) -> str:
    """SHA-256 of a file's bytes, as 64 hexadecimal digits.

    Parameters
    ----------
    path : pathlib.Path
        The file.

    Returns
    -------
    str
        ``hashlib.sha256(bytes).hexdigest()``.

    Raises
    ------
    OSError
        The file cannot be read.
    """
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _write_parquet(table, path: Path) -> None:
    """Write ``table`` to ``path`` as zstd-compressed Parquet (not atomic by itself)."""
    pyarrow().parquet.write_table(table, path, compression="zstd")


def write_table(path: Path, table) -> str:
    """Write a ``pyarrow.Table`` to ``path`` (Parquet) atomically.

    The checksum is taken from the temporary file before the rename, so it is the
    checksum of exactly the bytes that get the final name.

    Parameters
    ----------
    path : pathlib.Path
        The final file; its folder is created if needed.
    table : pyarrow.Table
        The rows.

    Returns
    -------
    str
        SHA-256 of the written file (:func:`sha256_of`).

    Raises
    ------
    OSError
        Writing failed (e.g. ``ENOSPC``); no file of that name was created or changed.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with mio.atomic_path(path) as tmp:
        _write_parquet(table, tmp)
        digest = sha256_of(tmp)
    return digest


def read_table(path: Path, columns: list[str] | None = None):
    """Read a Parquet file of a campaign folder.

    Parameters
    ----------
    path : pathlib.Path
        The file.
    columns : list of str, optional
        Only these columns.

    Returns
    -------
    pyarrow.Table
        Its rows.

    Raises
    ------
    CampaignDamaged
        The file cannot be read or decoded (truncated, not Parquet); one line naming it
        instead of pyarrow's ``ArrowInvalid`` traceback.
    """
    pa = pyarrow()
    try:
        return pa.parquet.read_table(path, columns=columns)
    except (OSError, pa.ArrowException) as exc:
        root = Path(path).parent.parent
        raise CampaignDamaged(
            f"{path}: cannot be read as Parquet ({_why(exc)}); "
            f"mobman campaign resume {root} recomputes a part"
        ) from None


def part_name(chunk: int, config: int) -> str:
    """File name of the rows (or traces) of chunk ``chunk`` for config ``config``.

    Parameters
    ----------
    chunk : int
        Chunk index (samples ``chunk * chunk_size`` onwards).
    config : int
        Controller config index.

    Returns
    -------
    str
        ``part-cCCCCC-kKKK.parquet``.
    """
    return f"part-c{chunk:05d}-k{config:03d}.parquet"


# --- the ledger: what was written, with its checksum ----------------------------------------

@dataclass(frozen=True)
class PartRecord:
    """What was recorded of one part when it was written.

    Parameters
    ----------
    file : str
        Path relative to the campaign folder (``rows/part-....parquet``).
    rows : int
        Number of rows.
    sha256 : str
        SHA-256 of the file's bytes.
    """

    file: str
    rows: int
    sha256: str


def record_part(root: Path, record: PartRecord) -> None:
    """Append a part's record to the folder's ledger (``parts.jsonl``) and flush it to disk.

    The part itself is already on disk under its final name. A process killed between
    the rename and this append leaves a part without a record, which :func:`check_parts`
    reports as ``unrecorded`` and ``resume`` recomputes: a part is trusted only once its
    record is durable. Only the lock holder appends, so lines never interleave; a line
    torn by a crash is skipped by :func:`ledger`.

    Parameters
    ----------
    root : pathlib.Path
        The campaign folder.
    record : PartRecord
        What was written.

    Raises
    ------
    OSError
        The ledger cannot be written (e.g. ``ENOSPC``).
    """
    line = json.dumps({"file": record.file, "rows": record.rows, "sha256": record.sha256}) + "\n"
    with open(Path(root) / LEDGER_FILE, "a", encoding="utf-8") as fh:
        fh.write(line)
        fh.flush()
        os.fsync(fh.fileno())


def ledger(root: Path) -> dict[str, PartRecord]:
    """The parts recorded in the ledger, the last record of a file winning.

    Parameters
    ----------
    root : pathlib.Path
        The campaign folder.

    Returns
    -------
    dict of str to PartRecord
        Keyed by the part's relative path; empty without a ledger.
    """
    out: dict[str, PartRecord] = {}
    try:
        text = (Path(root) / LEDGER_FILE).read_text(encoding="utf-8", errors="replace")
    except FileNotFoundError:
        return out
    for line in text.splitlines():
        try:
            d = json.loads(line)
            out[str(d["file"])] = PartRecord(str(d["file"]), int(d["rows"]), str(d["sha256"]))
        except (ValueError, KeyError, TypeError):
            continue  # a line torn by a crash: that part counts as unrecorded
    return out


def rewrite_ledger(root: Path, recs: list[PartRecord]) -> None:
    """Replace the ledger by ``recs`` (atomically), e.g. the manifest's records before a repair.

    Parameters
    ----------
    root : pathlib.Path
        The campaign folder.
    recs : list of PartRecord
        The records to keep.

    Raises
    ------
    OSError
        The ledger cannot be written.
    """
    text = "".join(json.dumps({"file": r.file, "rows": r.rows, "sha256": r.sha256}) + "\n"
                   for r in recs)
    mio.write_text(Path(root) / LEDGER_FILE, text)


def records(root: Path) -> dict[str, PartRecord]:
    """The parts on record: the manifest's when the campaign is complete, else the ledger's.

    Parameters
    ----------
    root : pathlib.Path
        The campaign folder.

    Returns
    -------
    dict of str to PartRecord
        Keyed by the part's relative path.

    Raises
    ------
    CampaignDamaged
        An unreadable manifest.
    """
    root = Path(root)
    if (root / MANIFEST_FILE).is_file():
        parts = read_json(root / MANIFEST_FILE).get("parts", [])
        out = {}
        for p in parts:
            try:
                out[str(p["file"])] = PartRecord(str(p["file"]), int(p["rows"]), str(p["sha256"]))
            except (KeyError, TypeError, ValueError):
                raise CampaignDamaged(f"{root / MANIFEST_FILE}: a part without its rows and "
                                      "sha256") from None
        return out
    return ledger(root)


@dataclass
class PartCheck:
    """The state of the expected parts of a folder (:func:`check_parts`).

    Parameters
    ----------
    ok : list of str
        Parts whose bytes match their record and whose record has the expected rows.
    missing : list of str
        Recorded (or expected in a complete campaign) but not on disk.
    damaged : dict of str to str
        Part -> why (checksum or row count differs from the record).
    unrecorded : list of str
        On disk without a record (the writer was killed before recording it).
    absent : list of str
        Neither on disk nor recorded (not computed yet).
    """

    ok: list[str] = field(default_factory=list)
    missing: list[str] = field(default_factory=list)
    damaged: dict[str, str] = field(default_factory=dict)
    unrecorded: list[str] = field(default_factory=list)
    absent: list[str] = field(default_factory=list)

    @property
    def bad(self) -> list[str]:
        """Parts that were complete once and are not now (missing or damaged)."""
        return sorted(self.missing) + sorted(self.damaged)

    def problem(self, root: Path) -> str | None:
        """One line naming the first missing or damaged part (and how many more), or None.

        Parameters
        ----------
        root : pathlib.Path
            The campaign folder (named in the message).

        Returns
        -------
        str or None
            The line, or None when nothing is missing or damaged.
        """
        if not self.bad:
            return None
        first = self.bad[0]
        why = self.damaged.get(first, "is missing")
        more = (f" (and {len(self.bad) - 1} more damaged or missing parts)" if len(self.bad) > 1
                else "")
        return f"{root}: {first} {why}{more}"


def check_parts(root: Path, expected: dict[str, int | None], *,
                complete: bool | None = None) -> PartCheck:
    """Compare the parts on disk with their records, byte for byte (SHA-256).

    Parameters
    ----------
    root : pathlib.Path
        The campaign folder.
    expected : dict of str to int or None
        Relative part path -> the rows it must have (from the task plan; None: any).
    complete : bool, optional
        Whether every expected part must exist (a complete campaign: an absent part is
        ``missing``); default: whether the manifest exists.

    Returns
    -------
    PartCheck
        Every expected part in exactly one of its lists.

    Raises
    ------
    CampaignDamaged
        An unreadable manifest.
    """
    root = Path(root)
    if complete is None:
        complete = (root / MANIFEST_FILE).is_file()
    rec = records(root)
    out = PartCheck()
    for rel, nrows in expected.items():
        path = root / rel
        r = rec.get(rel)
        if not path.is_file():
            (out.missing if (r is not None or complete) else out.absent).append(rel)
        elif r is None:
            (out.damaged.__setitem__(rel, "has no checksum on record") if complete
             else out.unrecorded.append(rel))
        elif nrows is not None and r.rows != nrows:
            out.damaged[rel] = f"is recorded with {r.rows} rows, expected {nrows}"
        else:
            try:
                digest = sha256_of(path)
            except OSError as exc:
                out.damaged[rel] = f"cannot be read ({_why(exc)})"
                continue
            if digest != r.sha256:
                out.damaged[rel] = ("is damaged (its SHA-256 differs from the one recorded when it "
                                    "was written)")
            else:
                out.ok.append(rel)
    return out


def sweep(root: Path) -> None:
    """Remove the temporaries that dead writers left in the folder and its part folders.

    Called by the lock holder only; :func:`mobman.io.sweep_temporaries` never removes a
    temporary of a running process, so even a writer that does not take the lock (a
    ``report``) keeps its file.

    Parameters
    ----------
    root : pathlib.Path
        The campaign folder.
    """
    for sub in (root, root / ROWS_DIR, root / TRACES_DIR, root / "figures"):
        mio.sweep_temporaries(sub)


def storage_error(exc: OSError, root: Path, what: str) -> CampaignStorageError:
    """The one-line error of a failed write into a campaign folder.

    Parameters
    ----------
    exc : OSError
        What the write raised.
    root : pathlib.Path
        The campaign folder.
    what : str
        What was being written (a relative path).

    Returns
    -------
    CampaignStorageError
        To be raised (``from None``).
    """
    return CampaignStorageError(
        f"writing {root / what} failed: {os_reason(exc)}; the completed "
        f"parts are kept, continue with  mobman campaign resume {root}"
    )


def os_reason(exc: OSError) -> str:
    """The reason of a failed write in words (``"no space left on device"`` for ENOSPC).

    Parameters
    ----------
    exc : OSError
        What the write raised.

    Returns
    -------
    str
        One phrase.
    """
    if exc.errno in (errno.ENOSPC, errno.EDQUOT):
        return "no space left on device"
    return _why(exc)


# --- the folder as a whole --------------------------------------------------------------------

def completed_parts(root: Path) -> set[str]:
    """Names of the row parts on disk (``part-*.parquet`` in ``rows/``), verified or not.

    Parameters
    ----------
    root : pathlib.Path
        The campaign folder.

    Returns
    -------
    set of str
        File names (not paths).
    """
    d = Path(root) / ROWS_DIR
    return {p.name for p in d.glob("part-*.parquet")} if d.is_dir() else set()


def check_campaign_dir(root: Path) -> dict:
    """Read ``campaign.json`` of ``root`` and check its format.

    Parameters
    ----------
    root : pathlib.Path
        The campaign folder.

    Returns
    -------
    dict
        The campaign's metadata.

    Raises
    ------
    MobmanInputError
        Not a campaign folder, or a format this version does not read (one line).
    """
    root = Path(root)
    path = root / CAMPAIGN_FILE
    if not path.is_file():
        raise MobmanInputError(f"{root} is not a campaign folder (no {CAMPAIGN_FILE})")
    meta = read_json(path)
    fmt = meta.get("format")
    if fmt not in READ_FORMATS:
        raise MobmanInputError(f"{path}: format {fmt!r} is not supported (expected "
                               f"{FORMAT_VERSION}: parts with checksums); run the spec again with "
                               "mobman campaign run")
    return meta


def expected_parts(meta: dict) -> dict[str, int]:
    """Every row part a campaign has when complete, with its row count.

    Parameters
    ----------
    meta : dict
        ``campaign.json`` (``rows_per_config``, ``chunk_size``, ``configs``).

    Returns
    -------
    dict of str to int
        ``rows/part-....parquet`` -> rows, in chunk then config order.
    """
    n, size, nconf = int(meta["rows_per_config"]), int(meta["chunk_size"]), len(meta["configs"])
    out = {}
    for c, start in enumerate(range(0, n, size)):
        for k in range(nconf):
            out[f"{ROWS_DIR}/{part_name(c, k)}"] = min(start + size, n) - start
    return out


def verified_row_parts(root: Path, meta: dict | None = None) -> list[Path]:
    """The row parts a reader may use, after checking them against their records.

    A complete campaign (manifest present) must have every part, each matching the
    manifest; a partial one gives the recorded parts that match (parts written by a
    process killed before it recorded them are left out: ``resume`` recomputes them).

    Parameters
    ----------
    root : pathlib.Path
        The campaign folder.
    meta : dict, optional
        Its ``campaign.json`` (read when not given).

    Returns
    -------
    list of pathlib.Path
        Part files, sorted.

    Raises
    ------
    CampaignDamaged
        A part missing or damaged (one line naming it and the command that repairs it).
    """
    root = Path(root)
    meta = meta if meta is not None else check_campaign_dir(root)
    check = check_parts(root, expected_parts(meta))
    problem = check.problem(root)
    if problem is not None:
        raise CampaignDamaged(f"{problem}; mobman campaign resume {root} recomputes it")
    return sorted(root / rel for rel in check.ok)


def read_rows(root: Path, columns: list[str] | None = None):
    """Every verified row of a campaign as a pandas DataFrame, sorted by (config, sample).

    Parameters
    ----------
    root : pathlib.Path
        The campaign folder.
    columns : list of str, optional
        Only these columns (``config`` and ``sample`` are always read).

    Returns
    -------
    pandas.DataFrame
        One row per (config, sample) of the verified parts.

    Raises
    ------
    CampaignDamaged
        A part missing or damaged (:func:`verified_row_parts`).
    MobmanInputError
        Not a campaign folder, or no rows yet.
    """
    pa = pyarrow()
    root = Path(root)
    files = verified_row_parts(root)
    if not files:
        raise MobmanInputError(f"{root}: no result rows yet")
    if columns is not None:
        columns = list(dict.fromkeys(["config", "sample", *columns]))
    tables = [_by_mobman_names(f, columns) for f in files]
    table = pa.concat_tables(tables, promote_options="default")  # format 2: parts differ
    df = table.to_pandas()
    return df.sort_values(["config", "sample"], kind="stable").reset_index(drop=True)


def _by_mobman_names(path: Path, columns: list[str] | None):
    """A part (only ``columns`` when given) under mobman's names (:mod:`mobman.export.names`)."""
    from mobman.export.names import stored_columns, to_mobman_names

    return to_mobman_names(read_table(path, columns=stored_columns(path, columns)))


def read_design(root: Path):
    """The design (one row per sample: sample, seed, values) after checking its checksum.

    Parameters
    ----------
    root : pathlib.Path
        The campaign folder.

    Returns
    -------
    pandas.DataFrame
        The design.

    Raises
    ------
    CampaignDamaged
        ``design.parquet`` missing, or its bytes differ from the checksum in
        ``campaign.json`` (one line).
    """
    root = Path(root)
    path = root / DESIGN_FILE
    want = check_campaign_dir(root).get("design_sha256")
    try:
        got = sha256_of(path)
    except OSError as exc:
        raise CampaignDamaged(f"{path}: cannot be read ({_why(exc)})") from None
    if want is not None and got != want:
        raise CampaignDamaged(
            f"{path} is damaged (its SHA-256 differs from the one in "
            f"{CAMPAIGN_FILE}); the campaign must be run again"
        )
    return _by_mobman_names(path, None).to_pandas()
