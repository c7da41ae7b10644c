"""``mobman export RESULT --out FILE``: convert a saved result, a run folder or a campaign.

``RESULT`` is a file written by :func:`mobman.export.write` (``.parquet``, ``.nc``,
``.mat``, ``.csv``), a ``mobman run`` folder (every time series in it, one run each, into
one file: for ``.mat`` one struct per run under ``runs``, for NetCDF one group per run,
for Parquet and CSV one long table with a ``run`` column) or a campaign folder
(``mobman campaign run`` output, exported with :func:`mobman.export.write_campaign`);
the format of ``FILE`` comes from its suffix or ``--format``. ``--sample`` keeps some
samples of a batch; ``--run`` one run of a file or a folder that holds several
(``controller/variant``).

A run folder's time series are its files ``timeseries_<controller>_<variant>.<suffix>``
(what ``mobman run`` writes); each is run ``controller/variant`` of the export (the
controller read from the file). A run stored in several formats (two ``mobman run
--format`` into one folder) is taken once, in the order of ``--format``'s choices
(Parquet first), with a note on stderr naming the files left out.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

#: File-name prefix of the time series in a ``mobman run`` folder.
SERIES_PREFIX = "timeseries_"


def register(subparsers) -> argparse.ArgumentParser:
    """Add the subcommand to a ``mobman`` parser.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The parser's sub-parsers action.

    Returns
    -------
    argparse.ArgumentParser
        The subcommand's parser (its ``func`` default is :func:`run`).
    """
    from mobman.export import FORMAT_TABLE, FORMATS

    # the suffixes and choices come from the one format table (mobman.export.formats)
    suffixes = ", ".join(f.suffixes[0] for f in FORMAT_TABLE)
    p = subparsers.add_parser(
        "export",
        help=f"convert a saved result ({suffixes}), a run folder or a campaign folder to "
             "another format",
        description=__doc__.split("\n\n")[0].strip("`"),
    )
    p.add_argument("result", type=Path,
                   help=f"result file written by mobman ({suffixes}), a `mobman run` folder "
                        "(all its time series into one file) or a campaign folder")
    p.add_argument("--out", type=Path, required=True,
                   help="output file; its suffix picks the format")
    p.add_argument("--format", choices=FORMATS, default=None,
                   help="output format (default: from the suffix of --out)")
    p.add_argument("--run", default=None,
                   help="keep only this run of a multi-run file or a run folder "
                        "(e.g. robust_adaptive/inertia_floor)")
    p.add_argument("--sample", type=int, action="append", default=None,
                   help="keep only this sample index (repeat for several; default: all)")
    p.set_defaults(func=run)
    return p


def select(obj, run: str | None, samples: list[int] | None):
    """Return one run of a dict of results (or the result itself), then some samples.

    Parameters
    ----------
    obj : SimulationResult or dict
        What :func:`mobman.export.read` returned.
    run : str, optional
        Run name (``controller/variant``) of a dict.
    samples : list of int, optional
        Sample indices to keep.

    Returns
    -------
    SimulationResult or dict
        The selection.

    Raises
    ------
    MobmanInputError
        An unknown run, ``--run`` for a single result, ``--sample`` without ``--run`` for
        several runs, or a sample out of range.
    """
    from mobman.errors import MobmanInputError

    if isinstance(obj, dict):
        if run is not None:
            names = {("/".join(k) if isinstance(k, tuple) else k): k for k in obj}
            if run not in names:
                raise MobmanInputError(f"--run must be one of {sorted(names)}, got {run!r}")
            obj = obj[names[run]]
        elif samples is not None:
            raise MobmanInputError("--sample needs --run for a file that holds several runs")
    elif run is not None:
        raise MobmanInputError("--run given, but the file holds a single result")
    if samples is not None and not isinstance(obj, dict):
        nb = obj.x.shape[0]
        bad = [s for s in samples if not 0 <= s < nb]
        if bad:
            raise MobmanInputError(f"--sample must be in 0..{nb - 1}, got {bad[0]}")
        obj = obj.select(samples)
    return obj


def output_format(out: Path, fmt: str | None) -> str:
    """Return the format of ``--out``: ``--format``, else its suffix.

    Parameters
    ----------
    out : pathlib.Path
        The ``--out`` file.
    fmt : str, optional
        ``--format``.

    Returns
    -------
    str
        One of :data:`mobman.export.FORMATS`.

    Raises
    ------
    MobmanInputError
        No ``--format`` and a suffix that names no format (the message names ``--format``,
        the command-line option, where :func:`mobman.export.format_of` names ``format=``).
    """
    from mobman.errors import MobmanInputError
    from mobman.export import FORMATS, SUFFIXES, format_of

    if fmt is None and out.suffix.lower() not in SUFFIXES:
        raise MobmanInputError(
            f"cannot tell the format of --out {str(out)!r} from its suffix "
            f"{out.suffix.lower()!r}; expected one of {sorted(SUFFIXES)} or --format one of "
            f"{list(FORMATS)}")
    return format_of(out, fmt)


def _check_input_suffix(path: Path) -> None:
    """Check that an input file's suffix names a format mobman writes.

    Parameters
    ----------
    path : pathlib.Path
        The ``RESULT`` file.

    Raises
    ------
    MobmanInputError
        A missing path, or a suffix that names no format (``--format`` is the output's:
        the input's format is always its suffix's).
    """
    from mobman.errors import MobmanInputError
    from mobman.export import SUFFIXES

    if not path.exists():
        raise MobmanInputError(f"{str(path)!r} does not exist")
    if path.is_dir():
        raise MobmanInputError(
            f"{str(path)!r} is neither a run folder (no {SERIES_PREFIX}*"
            f"{{{','.join(sorted(SUFFIXES))}}} files, as `mobman run` writes) nor a campaign "
            "folder (no campaign.json)")
    if path.suffix.lower() not in SUFFIXES:
        raise MobmanInputError(
            f"cannot tell the format of {str(path)!r} from its suffix {path.suffix.lower()!r}; "
            f"mobman export reads the files mobman writes: {sorted(SUFFIXES)} (--format "
            "names the format of --out)")


def series_files(folder: Path) -> dict[str, Path]:
    """Return the time-series files of a ``mobman run`` folder, one per run.

    Parameters
    ----------
    folder : pathlib.Path
        The folder.

    Returns
    -------
    dict of str to pathlib.Path
        ``{file stem without the prefix: file}`` sorted by name (empty when there are
        none); a run stored in several formats keeps the first format of
        :data:`mobman.export.FORMATS`, the others named in a note on stderr.
    """
    from mobman.export import FORMATS, SUFFIXES

    found: dict[str, list[Path]] = {}
    if folder.is_dir():
        for p in sorted(folder.iterdir()):
            if p.is_file() and p.name.startswith(SERIES_PREFIX) and p.suffix.lower() in SUFFIXES:
                found.setdefault(p.name[len(SERIES_PREFIX):-len(p.suffix)], []).append(p)
    out = {}
    for stem, paths in found.items():
        paths.sort(key=lambda q: FORMATS.index(SUFFIXES[q.suffix.lower()]))
        out[stem] = paths[0]
        if len(paths) > 1:
            sys.stderr.write(f"mobman: note: run {stem} is in {len(paths)} files; exporting "
                             f"{paths[0].name}, not {', '.join(q.name for q in paths[1:])}\n")
    return out


def read_run_folder(files: dict[str, Path]) -> dict:
    """Read a run folder's time series into one dict of results.

    Parameters
    ----------
    files : dict of str to pathlib.Path
        :func:`series_files`'s answer.

    Returns
    -------
    dict
        ``{(controller, variant): SimulationResult}`` for a file
        ``timeseries_<controller>_<variant>``, keyed by its stem otherwise; a file that
        holds several runs adds each as ``(stem, run)``.
    """
    from mobman.export import read

    results: dict = {}
    for stem, path in files.items():
        res = read(path)
        if isinstance(res, dict):
            for key, r in res.items():
                results[(stem, "/".join(key) if isinstance(key, tuple) else key)] = r
            continue
        controller = str(getattr(res, "controller", ""))
        if controller and stem.startswith(controller + "_"):
            results[(controller, stem[len(controller) + 1:])] = res
        else:
            results[stem] = res
    return results


def run(args) -> int:
    """Run the subcommand.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments.

    Returns
    -------
    int
        Exit status 0 (bad input raises :class:`~mobman.errors.MobmanInputError`).
    """
    from mobman.errors import MobmanInputError
    from mobman.export import is_campaign_dir, read, require_format, write, write_campaign

    # the output's format and its libraries are checked before the input is read
    fmt = output_format(args.out, args.format)
    require_format(fmt)
    if is_campaign_dir(args.result):
        if args.run is not None or args.sample is not None:
            raise MobmanInputError(
                "--run and --sample apply to result files, not to a campaign folder")
        print(f"wrote {write_campaign(args.result, args.out, fmt)}")
        return 0
    files = series_files(args.result)
    if files:
        res = select(read_run_folder(files), args.run, args.sample)
        what = f" ({len(files)} runs of {args.result})" if isinstance(res, dict) else ""
    else:
        _check_input_suffix(args.result)
        res, what = select(read(args.result), args.run, args.sample), ""
    path = write(res, args.out, fmt)
    print(f"wrote {path}{what}")
    return 0
