"""Write and read results and campaigns, in the format a path names.

Each function looks its format up in :data:`mobman.export.formats.FORMAT_TABLE`, checks
the format's libraries before writing anything, creates the target's folder and sweeps
the temporaries that killed exports left in it, then calls the format's writer (which
writes atomically through :func:`mobman.io.atomic_path`).
"""

from __future__ import annotations

import os
from pathlib import Path

from mobman.errors import MobmanInputError
from mobman.export.campaign import campaign_table
from mobman.export.deps import prepare_target
from mobman.export.flatten import run_items, unflatten
from mobman.export.formats import ExportFormat, format_named, format_of, require_format


def _read_with(fmt: ExportFormat, reader, path: Path):
    """Call a format's reader, turning a library's complaint about the file into one line.

    Parameters
    ----------
    fmt : ExportFormat
        The format (named in the message).
    reader : callable
        ``reader(path)``: one of the format's readers.
    path : pathlib.Path
        The file.

    Returns
    -------
    object
        What the reader returned.

    Raises
    ------
    MobmanInputError
        The file is not what its suffix says (pyarrow, netCDF4, scipy and pandas raise
        ``OSError`` or ``ValueError`` on a foreign or damaged file, with a traceback), or
        its metadata lacks what mobman writes (``KeyError``).
    """
    try:
        return reader(path)
    except MobmanInputError:
        raise
    except (OSError, ValueError) as exc:
        reason = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
        raise MobmanInputError(
            f"{path}: cannot be read as a {fmt.title} file ({reason})") from None
    except KeyError as exc:  # metadata without a key every mobman export writes
        raise MobmanInputError(
            f"{path}: not a mobman export (its layout has no {exc})") from None


def write(result_or_results, path: str | os.PathLike, format: str | None = None) -> Path:
    """Write a result, or a dict of results, to one file.

    Parameters
    ----------
    result_or_results : SimulationResult or dict
        A result, or ``{name | (controller, variant): result}`` (one ``run`` column,
        NetCDF groups or a MATLAB ``runs`` struct).
    path : str or path-like
        The file to write (atomically; its folder is created).
    format : str, optional
        One of :data:`~mobman.export.FORMATS` (``parquet``, ``nc``, ``mat``, ``csv``);
        default from the suffix of ``path``.

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    MobmanInputError
        An unknown format or suffix, or results that cannot be written (bad keys, shapes).
    MissingExtraError
        The format's library is not installed (with its install hint).
    """
    path = Path(path)
    fmt = require_format(format_of(path, format))
    items, is_dict = run_items(result_or_results)
    prepare_target(path)
    fmt.write(items, is_dict, path)
    return path


def read_flat(path: str | os.PathLike, format: str | None = None):
    """Read a file written by :func:`write` into :class:`FlatResult` objects.

    Parameters
    ----------
    path : str or path-like
        The file.
    format : str, optional
        One of :data:`~mobman.export.FORMATS`; default from the suffix.

    Returns
    -------
    FlatResult or dict
        One view, or ``{key: FlatResult}`` for a file that holds a dict.

    Raises
    ------
    MobmanInputError
        A missing file, an unknown format, a file mobman did not write, or one that is
        not a file of its format at all.
    """
    path = Path(path)
    fmt = format_named(format_of(path, format))
    if not path.exists():
        raise MobmanInputError(f"result file {str(path)!r} does not exist")
    is_dict, runs = _read_with(fmt, fmt.read, path)
    if is_dict:
        return {key: flat for key, flat in runs.values()}
    return next(iter(runs.values()))[1]


def read(path: str | os.PathLike, format: str | None = None):
    """Read a file written by :func:`write`.

    Parameters
    ----------
    path : str or path-like
        The file.
    format : str, optional
        One of :data:`~mobman.export.FORMATS`; default from the suffix.

    Returns
    -------
    SimulationResult or dict
        The result, or the dict of results that was written (same keys).

    Raises
    ------
    MobmanInputError
        As :func:`read_flat`.
    """
    flat = read_flat(path, format)
    if isinstance(flat, dict):
        return {k: unflatten(f) for k, f in flat.items()}
    return unflatten(flat)


def write_campaign(root: str | os.PathLike, path: str | os.PathLike,
                   format: str | None = None) -> Path:
    """Export a campaign folder to one file.

    Parameters
    ----------
    root : str or path-like
        The campaign folder.
    path : str or path-like
        The file to write (atomically): the rows table (Parquet, CSV), a ``(config,
        sample)`` Dataset (NetCDF) or MATLAB matrices (``.mat``).
    format : str, optional
        One of :data:`~mobman.export.FORMATS`; default from the suffix.

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    MobmanInputError
        An unknown format or suffix, or a folder that is not a campaign.
    MissingExtraError
        The format's library is not installed.
    """
    path = Path(path)
    fmt = require_format(format_of(path, format))
    rows, meta = campaign_table(root)
    prepare_target(path)
    fmt.write_campaign(rows, meta, path)
    return path


def read_campaign(path: str | os.PathLike, format: str | None = None):
    """Read a file written by :func:`write_campaign`.

    Parameters
    ----------
    path : str or path-like
        The file.
    format : str, optional
        One of :data:`~mobman.export.FORMATS`; default from the suffix.

    Returns
    -------
    pandas.DataFrame
        The campaign's rows with their original column types, sorted by config, sample.

    Raises
    ------
    MobmanInputError
        A missing file, an unknown format, or a file that is not a campaign export.
    """
    path = Path(path)
    fmt = format_named(format_of(path, format))
    if not path.exists():
        raise MobmanInputError(f"campaign export {str(path)!r} does not exist")
    return _read_with(fmt, fmt.read_campaign, path)


def write_folder(results, folder: str | os.PathLike, format: str, *, stem: str = "timeseries",
                 tables=None) -> list[Path]:
    """Write each result of a dict to its own file of one folder, one schema for all.

    What ``mobman run`` writes: ``STEM_<controller>_<variant>.<suffix>`` per run. Parquet
    and CSV files all have the same columns, the union of the runs' series columns
    under their stored names (:mod:`mobman.export.names`), a run's missing ones null,
    and a ``controller`` column; so ``pandas.read_parquet``, polars and DuckDB read the
    folder's files as one table. ``units.csv`` (:func:`mobman.export.names.write_units`)
    describes their columns and those of ``tables``.

    Parameters
    ----------
    results : dict
        ``{(controller, variant) | name: SimulationResult}``.
    folder : str or path-like
        The folder (created).
    format : str
        One of :data:`~mobman.export.FORMATS`.
    stem : str, optional
        File name prefix.
    tables : dict of str to pandas.DataFrame, optional
        Other tables of the folder (``metrics.csv``) whose columns the units table
        also describes (by mobman's names: the metrics are already safe).

    Returns
    -------
    list of pathlib.Path
        The files written, ``units.csv`` last (Parquet and CSV only).

    Raises
    ------
    MissingExtraError
        The format's library is not installed.
    """
    import pandas as pd

    from mobman.export import names
    from mobman.export import tables as tab
    from mobman.export.flatten import flatten

    folder = Path(folder)
    fmt = require_format(format_named(format).name)
    items, _ = run_items(results)
    flats = [flatten(res) for _, _, res in items]
    columns = list(dict.fromkeys(c for f in flats for c in tab.series_columns(f)))
    prepare_target(folder / f"{stem}{fmt.suffixes[0]}")  # creates and sweeps the folder
    paths = []
    for name, _, res in items:
        path = folder / f"{stem}_{name.replace('/', '_')}{fmt.suffixes[0]}"
        if fmt.name in ("parquet", "csv"):
            writer = tab.write_parquet if fmt.name == "parquet" else tab.write_csv
            writer([("", None, res)], False, path, columns)
        else:
            fmt.write([("", None, res)], False, path)
        paths.append(path)
    if fmt.name in ("parquet", "csv"):
        layout = {"is_dict": False, "columns": names.column_names(columns),
                  "runs": [{"layout": f.layout()} for f in flats]}
        frames = [tab.series_units(layout)]
        frames += [names.units_frame({c: names.column_name(c) for c in t.columns})
                   for t in (tables or {}).values()]
        paths.append(names.write_units(folder, pd.concat(frames, ignore_index=True)))
    return paths
