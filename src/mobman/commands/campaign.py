"""``mobman campaign run|resume|replay|report|check``: robustness campaigns.

Exit codes: 0 done; 1 a replay that does not match its row, a task lost on a cluster, a
folder in use by another process (one line naming it) or a write that failed (a full
disk: one line, completed parts kept); 2 bad input (one line naming the field), a part
missing or damaged (one line naming it: ``resume`` recomputes it), refused plug-ins or a
changed backend; 130 Ctrl-C; 143 SIGTERM (completed chunks are kept,
``mobman campaign resume DIR`` continues).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from mobman.commands._args import allow_imports_option, whole_number
from mobman.errors import MissingExtraError, MobmanInputError


def _sample_id(text: str) -> int:
    """Parse a sample id (an integer >= 0) for ``replay``.

    Parameters
    ----------
    text : str
        The argument.

    Returns
    -------
    int
        The id.

    Raises
    ------
    argparse.ArgumentTypeError
        Not an integer >= 0.
    """
    try:
        v = int(text)
    except ValueError:
        v = -1
    if v < 0:
        raise argparse.ArgumentTypeError(f"SAMPLE must be a sample id >= 0, got {text!r}")
    return v


def register(subparsers) -> None:
    """Add ``campaign`` and its sub-commands to ``subparsers`` (of the ``mobman`` parser).

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The ``mobman`` parser's sub-commands.
    """
    p = subparsers.add_parser(
        "campaign",
        help="robustness campaigns over sampled uncertainty (run, resume, replay, report)",
        description="Robustness campaigns: a TOML spec of distributions over the actual plant, "
                    "disturbances, initial state, references and gain grids, run on paired "
                    "samples in chunks, stored as Parquet parts that carry their checksums.")
    sub = p.add_subparsers(dest="campaign_command", required=True)

    r = sub.add_parser("run", help="run a campaign spec into a new folder")
    r.add_argument("spec", help="campaign spec: a TOML file, or the name of a packaged example "
                                "(e.g. paper_uncertainty, in mobman/campaign/examples/)")
    r.add_argument("--out", type=Path, required=True, help="campaign folder to create")
    _samples_option(r)
    _execution_args(r)
    r.add_argument("--chunk-size", type=whole_number("--chunk-size"), default=None,
                   help="samples per chunk (default: about 4 chunks per worker, at most 1024); "
                        "results do not depend on it")
    r.add_argument("--traces", type=whole_number("--traces"), default=None, metavar="N",
                   help="also store time series decimated to every N-th control step "
                        "(default: metrics only)")
    r.add_argument("--backend", choices=("auto", "numpy", "numba"), default="auto",
                   help="simulator backend (default: auto = compiled when available); recorded "
                        "in the folder, a resume keeps it")
    r.add_argument("--report", action="store_true", help="write report.md when done")
    r.set_defaults(func=cmd_run)

    s = sub.add_parser("resume", help="continue a stopped campaign (Ctrl-C, kill -9, a lost "
                                      "worker) and recompute missing or damaged parts")
    s.add_argument("dir", type=Path, help="campaign folder")
    _execution_args(s)
    s.add_argument("--allow-backend-change", action="store_true",
                   help="continue on another backend than the one the folder records "
                        "(MOBMAN_BACKEND, numba installed or not); its rows then differ in the "
                        "last digits")
    s.add_argument("--report", action="store_true", help="write report.md when done")
    s.set_defaults(func=cmd_resume)

    y = sub.add_parser("replay", help="rerun one sample alone: bit-for-bit its row, full time "
                                      "series and figure")
    y.add_argument("dir", type=Path, help="campaign folder")
    y.add_argument("sample", type=_sample_id, help="sample id (the 'sample' column)")
    y.add_argument("--config", default=None, help="controller config index or label (default: all)")
    y.add_argument("--out", type=Path, default=None,
                   help="output folder (default: DIR/replay/sample-SAMPLE)")
    y.add_argument("--no-figure", action="store_true", help="skip the figure")
    y.add_argument("--no-timeseries", action="store_true", help="skip the time-series CSV")
    allow_imports_option(y)
    y.set_defaults(func=cmd_replay)

    t = sub.add_parser("report", help="write report.md and figures for a campaign folder")
    t.add_argument("dir", type=Path, help="campaign folder")
    t.add_argument("--html", action="store_true",
                   help="also write report.html: one self-contained page (offline, plotly) to "
                        "explore the campaign (extra mobman[campaign])")
    t.add_argument("--tracked-below", type=float, default=None, metavar="VALUE",
                   help="with --html: a completed sample 'tracked' when its primary metric is at "
                        "most VALUE, in the metric's unit (default 0.05 m or 0.05 rad)")
    t.add_argument("--stored", type=int, default=None, metavar="K",
                   help="with --html: the page carries the time series of the K worst samples "
                        "per config, re-simulated (default: the spec's report.worst; 0: none)")
    allow_imports_option(t)
    t.set_defaults(func=cmd_report)

    c = sub.add_parser("check", help="validate a campaign spec and print what it would run")
    c.add_argument("spec", help="campaign spec: a TOML file or a packaged example's name")
    _samples_option(c)
    allow_imports_option(c)
    c.set_defaults(func=cmd_check)


def _samples_option(p) -> None:
    """Add ``--samples N`` (the spec's ``samples`` replaced) to ``run`` or ``check``.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The sub-command's parser.
    """
    p.add_argument("--samples", type=whole_number("--samples"), default=None, metavar="N",
                   help="samples per controller config instead of the spec's (for a Saltelli "
                        "design its base N); the folder's copy of the spec says N")


def spec_path(text: str) -> Path:
    """The spec file ``text`` names: a file, else a packaged example of that name.

    A file wins over a packaged example of the same name.

    Parameters
    ----------
    text : str
        The ``SPEC`` argument: a path, or ``NAME`` / ``NAME.toml`` of
        ``mobman/campaign/examples/``.

    Returns
    -------
    pathlib.Path
        The file to read.

    Raises
    ------
    MobmanInputError
        Neither a file nor a packaged example (one line naming the packaged ones).
    """
    from mobman.campaign import example_spec

    path = Path(text)
    if path.is_file():
        return path
    folder = example_spec("x").parent
    names = sorted(f.stem for f in folder.glob("*.toml"))
    stem = text.removesuffix(".toml")
    if stem in names and "/" not in text:
        return example_spec(stem)
    raise MobmanInputError(f"campaign spec {text!r} is neither a file nor a packaged example "
                           f"({', '.join(names)})")


def load_spec_arg(args):
    """The spec of ``args.spec`` (a file or a packaged name), with ``--samples`` applied.

    The override rewrites the spec's ``samples = ...`` line, so the campaign folder's copy
    of the spec is the spec that ran.

    Parameters
    ----------
    args : argparse.Namespace
        ``spec``, ``samples`` and ``allow_imports``.

    Returns
    -------
    CampaignSpec
        The validated spec.

    Raises
    ------
    MobmanInputError
        An unknown spec, an invalid spec (one line).
    """
    import re
    import tomllib

    from mobman.campaign.spec import parse_campaign
    from mobman.campaign.tasks import load_spec

    path = spec_path(args.spec)
    spec = load_spec(path, allow_imports=args.allow_imports)
    if args.samples is None or args.samples == spec.model.samples:
        return spec
    text, n = re.subn(r"(?m)^samples\s*=\s*[0-9_]+[ \t]*(#.*)?$", f"samples = {args.samples}",
                      path.read_text())
    data = tomllib.loads(text) if n == 1 else {**spec.data, "samples": args.samples}
    return parse_campaign(data, str(path), base_dir=path.parent,
                          spec_text=text if n == 1 else None, allow_imports=args.allow_imports)


def _execution_args(p) -> None:
    """Add the options of ``run`` and ``resume``.

    ``--jobs``, ``--scheduler``, ``--quiet`` and ``--allow-imports``.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The sub-command's parser.
    """
    p.add_argument("--jobs", type=whole_number("--jobs"), default=None,
                   help="local worker processes (default: every core: one process whose compiled "
                        "kernel runs a thread per core, or one process per core on the NumPy path)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="run the chunks on a Dask distributed scheduler, e.g. tcp://host:8786 "
                        "(extra mobman[dask])")
    p.add_argument("--quiet", action="store_true", help="no progress display")
    allow_imports_option(p)


def _note(line: str) -> None:
    """Print a one-line note of a run (a repaired part, a backend change) on stderr.

    Parameters
    ----------
    line : str
        The note.
    """
    sys.stderr.write(f"mobman: note: {line}\n")


def _guard(fn):
    """Give ``fn`` one line on stderr and the documented exit code for every expected failure.

    Parameters
    ----------
    fn : callable
        A ``cmd_*`` function of ``args``.

    Returns
    -------
    callable
        The guarded function.
    """

    def wrapped(args) -> int:
        from mobman.campaign.errors import (
            CampaignInterrupted,
            CampaignLocked,
            CampaignStorageError,
            CampaignTaskError,
        )

        try:
            return fn(args)
        except (MobmanInputError, MissingExtraError) as exc:
            sys.stderr.write(f"mobman: error: {exc}\n")
            return 2
        except CampaignInterrupted as exc:
            where = getattr(args, "out", None) or getattr(args, "dir", None)
            sys.stderr.write(f"mobman: {exc}; continue with  mobman campaign resume {where}\n")
            _forget_signal()
            return exc.exit_code
        except (CampaignTaskError, CampaignLocked, CampaignStorageError) as exc:
            sys.stderr.write(f"mobman: error: {exc}\n")
            return 1

    wrapped.__name__ = fn.__name__
    wrapped.__doc__ = fn.__doc__
    return wrapped


def _forget_signal() -> None:
    """Clear the record of the signal this command has just reported.

    Why: :func:`mobman.cli.main` prints a line of its own for any signal it recorded, to
    catch one that a library swallowed; a campaign's interrupt was not swallowed but
    reported here with the ``resume`` command to run, and a second line would only
    repeat it. Re-installing the handlers (the same ones) is how the record is cleared.
    A Ctrl-C outside the run itself (while the spec loads) is left to ``main``.
    """
    from mobman.parallel import install_signal_handlers

    install_signal_handlers()


def _summary_line(summary, spec_configs: int) -> str:
    """The one summary line of a run on stdout.

    Parameters
    ----------
    summary : RunSummary
        What the run did.
    spec_configs : int
        Controller configs (rows per sample).

    Returns
    -------
    str
        Rows, samples, failures, tasks run and samples/s.
    """
    n = summary.rows // max(spec_configs, 1)
    rate = summary.runs_per_s / max(spec_configs, 1)
    return (f"wrote {summary.root}: {summary.rows} rows ({n} samples x {spec_configs} configs), "
            f"{summary.failures} failed; this session ran {summary.tasks_run} of "
            f"{summary.tasks_total} tasks in {summary.wall_s:.1f} s ({rate:,.0f} samples/s)")


@_guard
def cmd_run(args) -> int:
    """``mobman campaign run SPEC --out DIR``: check everything, create the folder, run it.

    The spec, the scheduler and ``--out`` are checked before the folder is created; the
    folder lock is held from its creation to its manifest, so no ``resume`` can start in
    between.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        Exit status (0 done; errors via :func:`_guard`).
    """
    import mobman.io as mio
    from mobman.campaign.engine import create_campaign, execute
    from mobman.campaign.lock import folder_lock
    spec = load_spec_arg(args)
    if args.scheduler is not None:
        from mobman.campaign.cluster import check_scheduler

        check_scheduler(args.scheduler)
    mio.check_output_dir(args.out)
    with folder_lock(args.out):
        create_campaign(spec, spec.data, args.out, chunk_size=args.chunk_size, jobs=args.jobs,
                        traces=args.traces, backend=args.backend, locked=True)
        summary = execute(args.out, jobs=args.jobs, scheduler=args.scheduler,
                          progress=not args.quiet, allow_imports=args.allow_imports, on_note=_note,
                          locked=True)
    print(_summary_line(summary, len(spec.configs)))
    if args.report:
        from mobman.campaign.report import write_report

        print(f"report: {write_report(args.out, allow_imports=args.allow_imports)}")
    return 0


@_guard
def cmd_resume(args) -> int:
    """``mobman campaign resume DIR``: verify every part, recompute what is missing or damaged.

    A complete campaign whose parts all match their checksums is left as it is
    ("nothing to do"); a damaged one is named (one note line) and repaired.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        Exit status (0 done; errors via :func:`_guard`).
    """
    from mobman.campaign.engine import execute

    summary = execute(args.dir, jobs=args.jobs, scheduler=args.scheduler, progress=not args.quiet,
                      allow_imports=args.allow_imports,
                      allow_backend_change=args.allow_backend_change, on_note=_note)
    if summary.tasks_run == 0:
        print(f"{args.dir}: complete already (manifest present, every part verified); "
              "nothing to do")
    else:
        print(_summary_line(summary, summary.extra["manifest"]["configs"]))
    if args.report:
        from mobman.campaign.report import write_report

        print(f"report: {write_report(args.dir, allow_imports=args.allow_imports)}")
    return 0


@_guard
def cmd_replay(args) -> int:
    """``mobman campaign replay DIR SAMPLE``: rerun one sample alone and compare it with its row.

    One line per config replayed: its state, the verdict (bit for bit equal, or the
    columns that differ) and the files written.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        Exit status (0 every row equal; 1 a row differs).
    """
    from mobman.campaign.replay import replay_sample

    config = args.config
    if config is not None and config.lstrip("-").isdigit():
        config = int(config)
    results = replay_sample(args.dir, args.sample, config=config, out=args.out,
                            figure=not args.no_figure, timeseries=not args.no_timeseries,
                            allow_imports=args.allow_imports)
    bad = 0
    for r in results:
        state = "ok" if r.success else f"failed: {r.message}"
        verdict = ("equals its row bit for bit" if r.matches
                   else f"DIFFERS from its row in {', '.join(r.mismatches)}")
        files = ", ".join(str(p) for p in (r.figure, r.timeseries) if p is not None)
        print(f"sample {r.sample} config {r.config} ({r.label}): {state}; {verdict}"
              + (f"; wrote {files}" if files else ""))
        bad += not r.matches
    return 1 if bad else 0


@_guard
def cmd_report(args) -> int:
    """``mobman campaign report DIR [--html]``: write report.md (verified rows only).

    With ``--html`` also ``report.html``, the explorer page
    (:func:`mobman.campaign.explorer.write_explorer`), written before report.md.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        Exit status (0 written; 2 a damaged or missing part, named).
    """
    from mobman.campaign.report import write_report

    if args.html:  # the page first: report.md last, its presence means the rest is there
        from mobman.campaign.explorer import write_explorer

        page = write_explorer(args.dir, tracked_below=args.tracked_below, stored=args.stored,
                              allow_imports=args.allow_imports)
        print(f"wrote {page}")
    print(f"wrote {write_report(args.dir, allow_imports=args.allow_imports)}")
    return 0


@_guard
def cmd_check(args) -> int:
    """``mobman campaign check SPEC``: validate the spec and print what it would run.

    Nothing is simulated; plug-ins load only with ``--allow-imports``.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        Exit status (0 valid; 2 invalid, one line naming the field).
    """
    spec = load_spec_arg(args)
    n = spec.nrows_per_config
    print(f"{spec.source}: ok ({spec.model.name}: {n} samples x {len(spec.configs)} configs = "
          f"{n * len(spec.configs)} runs of {spec.horizon:g} s; {len(spec.targets)} sampled "
          f"inputs; design {spec.model.design})")
    for c in spec.configs:
        print(f"  config {c.index}: {c.label}")
    return 0


def main(argv: list[str] | None = None) -> int:
    """Stand-alone entry: ``python -m mobman.commands.campaign campaign ...``.

    Parameters
    ----------
    argv : list of str, optional
        Arguments (default ``sys.argv[1:]``).

    Returns
    -------
    int
        Exit status.
    """
    parser = argparse.ArgumentParser(prog="mobman")
    subs = parser.add_subparsers(dest="command", required=True)
    register(subs)
    args = parser.parse_args(argv)
    return args.func(args)


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
