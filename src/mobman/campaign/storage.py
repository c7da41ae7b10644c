"""A campaign folder: files written whole or not at all, the manifest last.

Layout of ``DIR``::

    campaign.json       what is being run: spec and base scenario text, fingerprint,
                        design size, chunk size, controller configs (written first)
    design.parquet      one row per sample: sample, seed, sampled values (written first)
    rows/part-cCCCCC-kKKK.parquet
                        the rows of chunk C for controller config K, one per sample
    traces/part-....parquet   decimated time series (only with ``traces``)
    manifest.json       written last, when every part is there: its presence means the
                        campaign is complete
    report.md, figures/ written by ``mobman campaign report``

Every file is written to a hidden temporary name in its folder, flushed and
``fsync``-ed, then ``os.replace``-d onto its name, so a reader (or ``resume``) only ever
sees complete files. Parquet readers skip names starting with ``.``.
"""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Callable
from pathlib import Path

import numpy as np

from mobman.errors import MissingExtraError, MobmanInputError

FORMAT_VERSION = 1
CAMPAIGN_FILE = "campaign.json"
DESIGN_FILE = "design.parquet"
MANIFEST_FILE = "manifest.json"
ROWS_DIR = "rows"
TRACES_DIR = "traces"


def pyarrow():
    """The ``pyarrow`` module, or an install hint."""
    try:
        import pyarrow as pa
        import pyarrow.parquet
    except ImportError:
        raise MissingExtraError("pyarrow", "campaign", "storing campaign results") from None
    return pa


def atomic_write(path: Path, write: Callable[[Path], None]) -> None:
    """``write(tmp)`` to a hidden temporary file beside ``path``, fsync, rename onto ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".tmp-{path.stem}-", suffix=path.suffix, dir=path.parent)
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        write(tmp_path)
        with open(tmp_path, "rb+") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp_path, path)
    except BaseException:
        tmp_path.unlink(missing_ok=True)
        raise


def atomic_write_text(path: Path, text: str) -> None:
    atomic_write(path, lambda p: p.write_text(text))


def write_json(path: Path, data: dict) -> None:
    atomic_write_text(path, json.dumps(data, indent=2, sort_keys=False, default=_json_default) + "\n")


def _json_default(o):
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def write_table(path: Path, table) -> None:
    """Write a ``pyarrow.Table`` to ``path`` (Parquet) atomically."""
    pa = pyarrow()
    atomic_write(path, lambda p: pa.parquet.write_table(table, p, compression="zstd"))


def read_json(path: Path) -> dict:
    return json.loads(Path(path).read_text())


def part_name(chunk: int, config: int) -> str:
    return f"part-c{chunk:05d}-k{config:03d}.parquet"


def clean_temporaries(root: Path) -> int:
    """Remove the temporary files a killed run left behind; returns how many."""
    n = 0
    for sub in (root, root / ROWS_DIR, root / TRACES_DIR):
        if sub.is_dir():
            for p in sub.glob(".tmp-*"):
                p.unlink(missing_ok=True)
                n += 1
    return n


def completed_parts(root: Path) -> set[str]:
    d = Path(root) / ROWS_DIR
    return {p.name for p in d.glob("part-*.parquet")} if d.is_dir() else set()


def check_campaign_dir(root: Path) -> dict:
    """``campaign.json`` of ``root``, or a one-line error."""
    root = Path(root)
    path = root / CAMPAIGN_FILE
    if not path.is_file():
        raise MobmanInputError(f"{root} is not a campaign folder (no {CAMPAIGN_FILE})")
    meta = read_json(path)
    if meta.get("format") != FORMAT_VERSION:
        raise MobmanInputError(f"{path}: format {meta.get('format')!r} is not supported (expected {FORMAT_VERSION})")
    return meta


def read_rows(root: Path, columns: list[str] | None = None):
    """Every row of a campaign as a pandas DataFrame, sorted by (config, sample)."""
    pa = pyarrow()
    root = Path(root)
    files = sorted((root / ROWS_DIR).glob("part-*.parquet"))
    if not files:
        raise MobmanInputError(f"{root}: no result rows yet")
    if columns is not None:
        columns = list(dict.fromkeys(["config", "sample", *columns]))
    tables = [pa.parquet.read_table(f, columns=columns) for f in files]
    table = pa.concat_tables(tables, promote_options="default")  # configs differ in state metrics
    df = table.to_pandas()
    return df.sort_values(["config", "sample"], kind="stable").reset_index(drop=True)


def read_design(root: Path):
    pa = pyarrow()
    return pa.parquet.read_table(Path(root) / DESIGN_FILE).to_pandas()
