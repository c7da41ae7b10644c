"""``mobman campaign run|resume|replay|report|check``: robustness campaigns.

Exit codes: 0 done; 1 a replay that does not match its row, or a task lost on a cluster;
2 bad input (one line naming the field); 130 Ctrl-C; 143 SIGTERM (completed chunks are
kept, ``mobman campaign resume DIR`` continues).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from mobman.commands._args import whole_number
from mobman.errors import MissingExtraError, MobmanInputError


def _sample_id(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        v = -1
    if v < 0:
        raise argparse.ArgumentTypeError(f"SAMPLE must be a sample id >= 0, got {text!r}")
    return v


def register(subparsers) -> None:
    """Add ``campaign`` and its sub-commands to ``subparsers`` (of the ``mobman`` parser)."""
    p = subparsers.add_parser("campaign", help="robustness campaigns over sampled uncertainty (run, resume, replay, report)",
                              description="Robustness campaigns: a TOML spec of distributions over the actual plant, "
                                          "disturbances, initial state, references and gain grids, run on paired "
                                          "samples in chunks, stored as Parquet.")
    sub = p.add_subparsers(dest="campaign_command", required=True)

    r = sub.add_parser("run", help="run a campaign spec into a new folder")
    r.add_argument("spec", type=Path, help="campaign spec (TOML); see mobman/campaign/examples/paper_uncertainty.toml")
    r.add_argument("--out", type=Path, required=True, help="campaign folder to create")
    _execution_args(r)
    r.add_argument("--chunk-size", type=whole_number("--chunk-size"), default=None,
                   help="samples per chunk (default: about 4 chunks per worker, at most 1024); results do not depend on it")
    r.add_argument("--traces", type=whole_number("--traces"), default=None, metavar="N",
                   help="also store time series decimated to every N-th control step (default: metrics only)")
    r.add_argument("--backend", choices=("auto", "numpy", "numba"), default="auto",
                   help="simulator backend (default: auto = compiled when available)")
    r.add_argument("--report", action="store_true", help="write report.md when done")
    r.set_defaults(func=cmd_run)

    s = sub.add_parser("resume", help="continue a stopped campaign (Ctrl-C, kill -9, a lost worker)")
    s.add_argument("dir", type=Path, help="campaign folder")
    _execution_args(s)
    s.add_argument("--report", action="store_true", help="write report.md when done")
    s.set_defaults(func=cmd_resume)

    y = sub.add_parser("replay", help="rerun one sample alone: bit-for-bit its row, full time series and figure")
    y.add_argument("dir", type=Path, help="campaign folder")
    y.add_argument("sample", type=_sample_id, help="sample id (the 'sample' column)")
    y.add_argument("--config", default=None, help="controller config index or label (default: all)")
    y.add_argument("--out", type=Path, default=None, help="output folder (default: DIR/replay/sample-SAMPLE)")
    y.add_argument("--no-figure", action="store_true", help="skip the figure")
    y.add_argument("--no-timeseries", action="store_true", help="skip the time-series CSV")
    y.set_defaults(func=cmd_replay)

    t = sub.add_parser("report", help="write report.md and figures for a campaign folder")
    t.add_argument("dir", type=Path, help="campaign folder")
    t.set_defaults(func=cmd_report)

    c = sub.add_parser("check", help="validate a campaign spec and print what it would run")
    c.add_argument("spec", type=Path, help="campaign spec (TOML)")
    c.set_defaults(func=cmd_check)


def _execution_args(p) -> None:
    p.add_argument("--jobs", type=whole_number("--jobs"), default=None,
                   help="local worker processes (default: every core: one process whose compiled kernel "
                        "runs a thread per core, or one process per core on the NumPy path)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="run the chunks on a Dask distributed scheduler, e.g. tcp://host:8786 (extra mobman[dask])")
    p.add_argument("--quiet", action="store_true", help="no progress display")


def _guard(fn):
    """One line on stderr and the documented exit code for every expected failure."""

    def wrapped(args) -> int:
        from mobman.campaign import CampaignInterrupted, CampaignTaskError

        try:
            return fn(args)
        except (MobmanInputError, MissingExtraError) as exc:
            sys.stderr.write(f"mobman: error: {exc}\n")
            return 2
        except CampaignInterrupted as exc:
            where = getattr(args, "out", None) or getattr(args, "dir", None)
            sys.stderr.write(f"mobman: {exc}; continue with  mobman campaign resume {where}\n")
            return exc.exit_code
        except KeyboardInterrupt:
            sys.stderr.write("mobman: interrupted\n")
            return 130
        except CampaignTaskError as exc:
            sys.stderr.write(f"mobman: error: {exc}\n")
            return 1

    wrapped.__name__ = fn.__name__
    wrapped.__doc__ = fn.__doc__
    return wrapped


def _summary_line(summary, spec_configs: int) -> str:
    n = summary.rows // max(spec_configs, 1)
    return (f"wrote {summary.root}: {summary.rows} rows ({n} samples x {spec_configs} configs), "
            f"{summary.failures} failed; this session ran {summary.tasks_run} of {summary.tasks_total} tasks in "
            f"{summary.wall_s:.1f} s ({summary.runs_per_s / max(spec_configs, 1):,.0f} samples/s)")


@_guard
def cmd_run(args) -> int:
    from mobman.campaign import create_campaign, execute, load_campaign, write_report

    spec = load_campaign(args.spec)
    if args.scheduler is not None:
        from mobman.campaign.engine import check_scheduler

        check_scheduler(args.scheduler)
    create_campaign(spec, spec.data, args.out, chunk_size=args.chunk_size, jobs=args.jobs, traces=args.traces,
                    backend=args.backend)
    summary = execute(args.out, jobs=args.jobs, scheduler=args.scheduler, progress=not args.quiet)
    print(_summary_line(summary, len(spec.configs)))
    if args.report:
        print(f"report: {write_report(args.out)}")
    return 0


@_guard
def cmd_resume(args) -> int:
    from mobman.campaign import execute, write_report
    from mobman.campaign.storage import MANIFEST_FILE, check_campaign_dir

    meta = check_campaign_dir(args.dir)
    if (args.dir / MANIFEST_FILE).is_file():
        print(f"{args.dir}: complete already (manifest present); nothing to do")
    else:
        summary = execute(args.dir, jobs=args.jobs, scheduler=args.scheduler, progress=not args.quiet)
        print(_summary_line(summary, len(meta["configs"])))
    if args.report:
        print(f"report: {write_report(args.dir)}")
    return 0


@_guard
def cmd_replay(args) -> int:
    from mobman.campaign.replay import replay_sample

    config = args.config
    if config is not None and config.lstrip("-").isdigit():
        config = int(config)
    results = replay_sample(args.dir, args.sample, config=config, out=args.out, figure=not args.no_figure,
                            timeseries=not args.no_timeseries)
    bad = 0
    for r in results:
        state = "ok" if r.success else f"failed: {r.message}"
        verdict = "equals its row bit for bit" if r.matches else f"DIFFERS from its row in {', '.join(r.mismatches)}"
        files = ", ".join(str(p) for p in (r.figure, r.timeseries) if p is not None)
        print(f"sample {r.sample} config {r.config} ({r.label}): {state}; {verdict}" + (f"; wrote {files}" if files else ""))
        bad += not r.matches
    return 1 if bad else 0


@_guard
def cmd_report(args) -> int:
    from mobman.campaign import write_report

    print(f"wrote {write_report(args.dir)}")
    return 0


@_guard
def cmd_check(args) -> int:
    from mobman.campaign import load_campaign

    spec = load_campaign(args.spec)
    n = spec.nrows_per_config
    print(f"{args.spec}: ok ({spec.model.name}: {n} samples x {len(spec.configs)} configs = {n * len(spec.configs)} runs "
          f"of {spec.horizon:g} s; {len(spec.targets)} sampled inputs; design {spec.model.design})")
    for c in spec.configs:
        print(f"  config {c.index}: {c.label}")
    return 0


def main(argv: list[str] | None = None) -> int:
    """Stand-alone entry (``python -m mobman.commands.campaign ...``) until the lead wires
    ``register`` into ``mobman.cli``."""
    parser = argparse.ArgumentParser(prog="mobman")
    subs = parser.add_subparsers(dest="command", required=True)
    register(subs)
    args = parser.parse_args(argv)
    return args.func(args)


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
