"""Command line: ``mobman reproduce``, ``mobman run``, ``mobman scenario``.

Bad input exits with status 2 and one line on stderr naming the field; no traceback.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from mobman.commands._args import number, whole_number
from mobman.errors import MissingExtraError, MobmanInputError


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, exit 2 (argparse's convention)
        sys.stderr.write(f"mobman: error: {message}\n")
        raise SystemExit(2)


def _folder(text: str) -> Path:
    if not text.strip():
        raise argparse.ArgumentTypeError("must name a folder, got an empty path")
    return Path(text)


#: Modules that add subcommands: each has ``register(subparsers)`` and sets ``func``.
COMMAND_MODULES = ("mobman.commands.campaign", "mobman.commands.export", "mobman.commands.animate",
                   "mobman.commands.tune")


def build_parser() -> argparse.ArgumentParser:
    from mobman.registry import plant_names

    PLANTS = plant_names()

    p = _Parser(prog="mobman", description="Simulate and control nonholonomic mobile manipulators (Peng, Yu & Wang 2014).")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    r = sub.add_parser("reproduce", help="reproduce the paper's Figs. 2-5 with metrics.csv and report.md")
    r.add_argument("--out", type=_folder, default=Path("reproduction"), help="output folder (default: ./reproduction)")
    r.add_argument("--horizon", type=number("--horizon", what="a number of seconds"), default=None, help="simulated time in s (default: the scenario's 20 s)")
    r.add_argument("--plant", choices=PLANTS, default="paper", help="plant model (default: paper)")
    r.add_argument("--scenario", type=Path, default=None,
                   help="scenario TOML to reproduce instead of the packaged paper scenario")
    r.add_argument("--jobs", type=whole_number("--jobs"), default=None, help="parallel processes (default: one per core)")
    r.add_argument("--no-timeseries", action="store_true", help="skip the per-run time-series CSV files")
    r.add_argument("--quiet", action="store_true", help="no progress display")

    u = sub.add_parser("run", help="run every controller and variant of a scenario TOML file")
    u.add_argument("scenario", type=Path, help="scenario file (TOML); `mobman scenario` prints the paper's")
    u.add_argument("--out", type=_folder, required=True, help="output folder")
    u.add_argument("--variant", action="append", default=None, help="variant(s) to run (default: all)")
    u.add_argument("--plant", choices=PLANTS, default=None, help="override the scenario's plant model")
    u.add_argument("--horizon", type=number("--horizon", what="a number of seconds"), default=None, help="simulated time in s")
    u.add_argument("--jobs", type=whole_number("--jobs"), default=None, help="parallel processes")
    u.add_argument("--quiet", action="store_true", help="no progress display")

    c = sub.add_parser("plants", help="the three controllers on the paper, symbolic and MuJoCo plants")
    c.add_argument("--out", type=_folder, default=Path("plants"), help="output folder (default: ./plants)")
    c.add_argument("--plant", action="append", choices=PLANTS, default=None, help="plant(s) (default: all three)")
    c.add_argument("--horizon", type=number("--horizon", what="a number of seconds"), default=None, help="simulated time in s")
    c.add_argument("--jobs", type=whole_number("--jobs"), default=None, help="parallel processes (default: 2)")

    s = sub.add_parser("scenario", help="print the packaged paper scenario (a starting point for your own)")
    s.add_argument("--check", type=Path, default=None, help="validate this scenario file instead and exit")
    for parser in (r, u, c):
        parser.add_argument("--backend", choices=("auto", "numpy", "numba"), default="auto",
                            help="simulation backend (default auto: numba when installed)")
    u.add_argument("--format", choices=("parquet", "nc", "mat", "csv"), default=None,
                   help="time-series format (default parquet, compact and typed, when pyarrow is installed "
                        "(mobman[export]); csv otherwise)")
    import importlib

    for name in COMMAND_MODULES:
        try:
            module = importlib.import_module(name)
        except ImportError:
            continue  # an optional part that is not installed
        module.register(sub)
    return p


def _run(args) -> int:
    from mobman.io import atomic_path, check_output_dir
    from mobman.reporting import figures
    from mobman.reproduce import metrics_table, run_with_progress
    from mobman.scenario import load_scenario

    out = check_output_dir(args.out)
    scenario = load_scenario(args.scenario)
    variants = args.variant or scenario.variants
    for v in variants:
        if v not in scenario.variants:
            raise MobmanInputError(f"--variant must be one of {scenario.variants}, got {v!r}")
    plant = args.plant or scenario.model.plant.model
    scenario.check(variants=variants, plant=plant, horizon=args.horizon)
    runs = [(c, v) for c in scenario.model.controller.names for v in variants]
    if args.format is None:
        import importlib.util

        args.format = "parquet" if importlib.util.find_spec("pyarrow") is not None else "csv"
        if args.format == "csv" and not args.quiet:
            sys.stderr.write("mobman: note: time series as CSV (pip install 'mobman[export]' for Parquet)\n")
    if args.format != "csv":
        from mobman.export import _require

        _require({"parquet": "pyarrow", "nc": "xarray", "mat": "scipy.io"}[args.format], f"--format {args.format}")
    results = run_with_progress(scenario, runs, plant=plant, horizon=args.horizon, jobs=args.jobs, show=not args.quiet,
                                backend=args.backend)
    out.mkdir(parents=True, exist_ok=True)
    df = metrics_table(results)
    for (c, v), res in results.items():
        if args.format == "csv":
            res.to_csv(out / f"timeseries_{c}_{v}.csv")
        else:
            from mobman.export import write

            write(res, out / f"timeseries_{c}_{v}.{args.format}", args.format)
        figures.controller_figure(res, out / f"fig_{c}_{v}.png", title=f"{figures.CONTROLLER_TITLES.get(c, c)} — {scenario.name}")
    with atomic_path(out / "metrics.csv") as tmp:  # the summary last: its presence means the rest is complete
        df.to_csv(tmp, index=False)
    for v in variants:
        figures.comparison_figure({c: results[(c, v)] for c in scenario.model.controller.names},
                                  out / f"comparison_{v}.png", title=f"{scenario.name}, variant {v}, plant {plant}")
    failed = [f"{c}/{v}" for (c, v), r in results.items() if not r.success[0]]
    print(f"wrote {out}/metrics.csv and {len(results)} runs" + (f"; failed: {', '.join(failed)}" if failed else ""))
    return 0


def main(argv: list[str] | None = None) -> int:
    """The command line. Exit codes: 0 done, 2 bad input (one line naming the field),
    130 Ctrl-C, 143 SIGTERM (one line each, no traceback, no worker left running;
    outputs are complete files or absent)."""
    from mobman.parallel import Terminated, install_sigterm_handler

    args = build_parser().parse_args(argv)
    if argv is None:  # the real command line: SIGTERM ends the run cleanly
        install_sigterm_handler()
    try:
        return _dispatch(args)
    except KeyboardInterrupt:
        sys.stderr.write("mobman: interrupted (Ctrl-C); files written so far are complete, nothing else was kept\n")
        return 130
    except Terminated:
        sys.stderr.write("mobman: terminated (SIGTERM); files written so far are complete, nothing else was kept\n")
        return 143


def _dispatch(args) -> int:
    try:
        if args.command == "reproduce":
            from mobman.io import check_output_dir
            from mobman.reproduce import reproduce

            out = check_output_dir(args.out)
            scenario = None
            if args.scenario is not None:
                from mobman.scenario import load_scenario

                scenario = load_scenario(args.scenario)
                scenario.check(plant=args.plant, horizon=args.horizon)
            rep = reproduce(out, horizon=args.horizon, plant=args.plant, jobs=args.jobs, scenario=scenario,
                            progress=not args.quiet, timeseries=not args.no_timeseries, backend=args.backend)
            print(f"wrote {len(rep.files)} files to {rep.out_dir}/ in {rep.elapsed_s:.1f} s (report: {rep.out_dir / 'report.md'})")
            return 0
        if args.command == "run":
            return _run(args)
        if args.command == "plants":
            from mobman.io import check_output_dir
            from mobman.plant_comparison import compare_plants
            from mobman.registry import plant_names

            df = compare_plants(check_output_dir(args.out), plants=tuple(args.plant or plant_names()),
                                horizon=args.horizon, jobs=args.jobs, backend=args.backend)
            print(f"wrote {args.out}/plants_metrics.csv, plants_overlay.png, plants.md ({len(df)} runs)")
            return 0
        if args.command == "scenario":
            if args.check is not None:
                from mobman.scenario import load_scenario

                sc = load_scenario(args.check)
                sc.check()  # every check `mobman run` makes before it simulates
                print(f"{args.check}: ok ({sc.name}; controllers: {', '.join(sc.controllers)}; "
                      f"variants: {', '.join(sc.variants)})")
                return 0
            from importlib import resources

            print(resources.files("mobman.scenarios").joinpath("peng2014.toml").read_text(), end="")
            return 0
        if getattr(args, "func", None) is not None:
            return int(args.func(args) or 0)
    except (MobmanInputError, MissingExtraError) as exc:
        sys.stderr.write(f"mobman: error: {exc}\n")
        return 2
    return 2


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
