"""``mobman export RESULT --out FILE``: convert a saved result, or a campaign, to another format.

``RESULT`` is a file written by :func:`mobman.export.write` (``.parquet``, ``.nc``,
``.mat``, ``.csv``) or a campaign folder (``mobman campaign run`` output, exported with
:func:`mobman.export.write_campaign`); the format of ``FILE`` comes from its suffix or
``--format``. ``--sample`` keeps some samples of a batch; ``--run`` one run of a file
that holds several (``controller/variant``).
"""

from __future__ import annotations

import argparse
from pathlib import Path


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
        help=f"convert a saved result ({suffixes}) or a campaign folder to another format",
        description=__doc__.split("\n\n")[0].strip("`"),
    )
    p.add_argument("result", type=Path,
                   help=f"result file written by mobman ({suffixes}) or a campaign folder")
    p.add_argument("--out", type=Path, required=True,
                   help="output file; its suffix picks the format")
    p.add_argument("--format", choices=FORMATS, default=None,
                   help="output format (default: from the suffix of --out)")
    p.add_argument("--run", default=None,
                   help="keep only this run of a multi-run file "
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
    from mobman.export import (
        format_of,
        is_campaign_dir,
        read,
        require_format,
        write,
        write_campaign,
    )

    # the output's format and its libraries are checked before the input is read
    require_format(format_of(args.out, args.format))
    if is_campaign_dir(args.result):
        if args.run is not None or args.sample is not None:
            raise MobmanInputError(
                "--run and --sample apply to result files, not to a campaign folder")
        print(f"wrote {write_campaign(args.result, args.out, args.format)}")
        return 0
    res = select(read(args.result), args.run, args.sample)
    path = write(res, args.out, args.format)
    print(f"wrote {path}")
    return 0
