"""The export formats, declared once: name, suffixes, writers, readers, what each needs.

Everything else reads :data:`FORMAT_TABLE`: :data:`FORMATS` and :data:`SUFFIXES`, the
format a path's suffix names (:func:`format_of`), the install hint of a missing library
(:func:`require_format`), the ``--format`` choices of ``mobman export`` and ``mobman
run``, and the dispatch of :func:`mobman.export.write`, :func:`~mobman.export.read`,
:func:`~mobman.export.write_campaign` and :func:`~mobman.export.read_campaign`.

Adding a format is one :class:`ExportFormat` row with its four functions.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mobman.errors import MobmanInputError
from mobman.export import campaign, deps, matlab, netcdf, tables


@dataclass(frozen=True)
class ExportFormat:
    """One export format.

    Parameters
    ----------
    name : str
        The format's name (``format=`` and ``--format``).
    suffixes : tuple of str
        File suffixes that name it, lower case with the dot; the first is the usual one.
    write : callable
        ``write(items, is_dict, path)``: runs (:func:`mobman.export.flatten.run_items`)
        to one file, atomically.
    read : callable
        ``read(path) -> (is_dict, {run name: (key, FlatResult)})``.
    write_campaign : callable
        ``write_campaign(rows, meta, path)``: a campaign's rows and ``campaign.json``.
    read_campaign : callable
        ``read_campaign(path) -> pandas.DataFrame``: the rows with their column types.
    needs : tuple of str
        Libraries it imports (checked before anything is written).
    extra : str or None
        The mobman extra that installs ``needs`` (``None``: the core install has them).
    netcdf : bool
        Whether it also needs a NetCDF-4 library (netCDF4, or h5netcdf with h5py).
    title : str
        Its common name, for messages (``"writing Parquet files"``).
    """

    name: str
    suffixes: tuple[str, ...]
    write: Callable[[list, bool, Path], None]
    read: Callable[[Path], tuple[bool, dict]]
    write_campaign: Callable[[Any, dict, Path], None]
    read_campaign: Callable[[Path], Any]
    needs: tuple[str, ...]
    extra: str | None
    netcdf: bool = False
    title: str = ""


#: Every export format, the default first.
FORMAT_TABLE: tuple[ExportFormat, ...] = (
    ExportFormat("parquet", (".parquet", ".pq"), tables.write_parquet, tables.read_parquet,
                 campaign.write_campaign_parquet, campaign.read_campaign_parquet,
                 needs=("pyarrow",), extra="export", title="Parquet"),
    ExportFormat("nc", (".nc", ".nc4"), netcdf.write_nc, netcdf.read_nc,
                 campaign.write_campaign_nc, campaign.read_campaign_nc,
                 needs=("xarray",), extra="export", netcdf=True, title="NetCDF"),
    ExportFormat("mat", (".mat",), matlab.write_mat, matlab.read_mat,
                 campaign.write_campaign_mat, campaign.read_campaign_mat,
                 needs=("scipy.io",), extra=None, title="MATLAB"),
    ExportFormat("csv", (".csv",), tables.write_csv, tables.read_csv,
                 campaign.write_campaign_csv, campaign.read_campaign_csv,
                 needs=("pandas",), extra=None, title="CSV"),
)

#: Format names, in table order.
FORMATS = tuple(f.name for f in FORMAT_TABLE)
#: Suffix (lower case, with the dot) to format name.
SUFFIXES = {s: f.name for f in FORMAT_TABLE for s in f.suffixes}
#: Default format of ``mobman run`` time series: Parquet (see :data:`DEFAULT_FORMAT_REASON`).
DEFAULT_FORMAT = FORMAT_TABLE[0].name
#: Why Parquet is the default.
DEFAULT_FORMAT_REASON = (
    "Parquet: columnar and compressed (zstd), typed, one self-describing file with units, "
    "read by pandas, polars, DuckDB, R and MATLAB (parquetread) alike; needs only pyarrow, "
    "where NetCDF needs xarray plus a NetCDF library"
)
_BY_NAME = {f.name: f for f in FORMAT_TABLE}


def format_named(name: str) -> ExportFormat:
    """Return the table row of a format.

    Parameters
    ----------
    name : str
        One of :data:`FORMATS`.

    Returns
    -------
    ExportFormat
        Its row.

    Raises
    ------
    MobmanInputError
        An unknown name, listing the formats.
    """
    if name not in _BY_NAME:
        raise MobmanInputError(f"format must be one of {list(FORMATS)}, got {name!r}")
    return _BY_NAME[name]


def format_of(path: str | os.PathLike, format: str | None = None) -> str:
    """Return the export format of a path.

    Parameters
    ----------
    path : str or path-like
        The file; its suffix names the format (``.parquet``/``.pq``, ``.nc``/``.nc4``,
        ``.mat``, ``.csv``: :data:`SUFFIXES`).
    format : str, optional
        One of :data:`FORMATS`; wins over the suffix.

    Returns
    -------
    str
        ``parquet``, ``nc``, ``mat`` or ``csv``.

    Raises
    ------
    MobmanInputError
        An unknown ``format``, or no ``format`` and a suffix that names none.
    """
    if format is not None:
        return format_named(format).name
    suffix = Path(path).suffix.lower()
    if suffix not in SUFFIXES:
        raise MobmanInputError(
            f"cannot tell the format of {str(path)!r} from its suffix {suffix!r}; "
            f"expected one of {sorted(SUFFIXES)} or format= one of {list(FORMATS)}"
        )
    return SUFFIXES[suffix]


def require_format(name: str, purpose: str | None = None) -> ExportFormat:
    """Check that a format's libraries are installed, before any work is done.

    Parameters
    ----------
    name : str
        One of :data:`FORMATS`.
    purpose : str, optional
        What needs them, starting the message (default ``"writing <title> files"``).

    Returns
    -------
    ExportFormat
        The format's row.

    Raises
    ------
    MobmanInputError
        An unknown name.
    MissingExtraError
        A missing library: ``pip install 'mobman[export]'``.
    """
    fmt = format_named(name)
    purpose = purpose or f"writing {fmt.title} files"
    for module in fmt.needs:
        deps.require(module, purpose, fmt.extra or "export")
    if fmt.netcdf:
        deps.netcdf_engine()
    return fmt
