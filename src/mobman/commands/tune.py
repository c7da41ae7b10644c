"""``mobman tune SPEC.toml --out DIR``: search controller gains with Optuna over a
campaign objective (see :mod:`mobman.tuning`); running it again resumes the study.

Options: ``--trials N`` (complete trials to reach), ``--jobs N`` (trials in parallel
threads), ``--quiet`` (no progress), ``--allow-imports`` (the campaign's base
scenario may import the plug-in modules it names: they run as Python code). The study
lives in ``DIR/study.db``, addressed from the folder's path (any folder name works).

Output: stdout gets the one summary line only; the progress (trials done, best objective
so far) goes to stderr, one updating line on a terminal and a plain line at about every
tenth of the trials otherwise (:mod:`mobman.tuning.progress`); Optuna logs warnings only,
to stderr.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from mobman.commands._args import whole_number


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
    p = subparsers.add_parser(
        "tune",
        help="tune controller gains with Optuna over a campaign objective (needs mobman[tune])",
        description=(
            "Tune a controller's gains over a campaign objective: CVaR of the error against "
            "chattering, Pareto front, best gains as a scenario file. The study lives in "
            "DIR/study.db; run the command again to resume it."
        ),
    )
    p.add_argument("spec", type=Path, help="tuning spec (TOML), see mobman.tuning")
    p.add_argument(
        "--out",
        type=Path,
        required=True,
        help="output folder (study.db, trials.csv, pareto.png, best_scenario.toml, report.md)",
    )
    p.add_argument(
        "--trials",
        type=whole_number("--trials"),
        default=None,
        help="complete trials to reach (default: the spec's)",
    )
    p.add_argument(
        "--jobs",
        type=whole_number("--jobs"),
        default=1,
        help="trials run in parallel threads (default: 1)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")
    p.add_argument(
        "--allow-imports",
        action="store_true",
        help="let the campaign's base scenario import the plug-in modules it names "
        "(imports = [...]); they run as Python code",
    )
    p.set_defaults(func=run)
    return p


def run(args) -> int:
    """Run the subcommand: tune (or resume), then print one summary line (stdout).

    The line gives the complete trials, the best scalarised objective against the paper's
    gains' (and the change in per cent) and the files written.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments: ``spec``, ``out``, ``trials``, ``jobs``, ``quiet``,
        ``allow_imports``.

    Returns
    -------
    int
        Exit status 0.

    Raises
    ------
    MobmanInputError
        An invalid spec, a base scenario with ``imports`` and no ``--allow-imports``, an
        output folder that cannot be written (the CLI prints one line, exit 2).
    MissingExtraError
        Optuna is not installed (``pip install 'mobman[tune]'``).
    """
    from mobman.tuning import tune

    r = tune(
        args.spec,
        args.out,
        trials=args.trials,
        jobs=args.jobs,
        progress=not args.quiet,
        allow_imports=getattr(args, "allow_imports", False),
    )
    change = (
        (r.baseline.objective - r.best.objective) / r.baseline.objective * 100
        if r.baseline.objective
        else 0.0
    )
    print(
        f"{r.trials} trials; best objective {r.best.objective:.4g} against "
        f"{r.baseline.objective:.4g} with the paper's gains ({abs(change):.1f} % "
        f"{'lower' if change >= 0 else 'higher'}); wrote {r.out}/report.md, "
        f"pareto.png, best_scenario.toml"
    )
    return 0
