"""What every ``mobman`` subcommand shares: argument types and common options.

Argument types give one line naming the option on bad input (argparse's
``ArgumentTypeError``, exit status 2). Nothing heavy is imported here: the parser of
``mobman --help`` is built from these alone.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

BACKEND_CHOICES = ("auto", "numpy", "numba")
"""The ``--backend`` choices (:data:`mobman.config.BACKENDS`, repeated so that building
the parser imports nothing)."""


def number(name: str, *, minimum: float = 0.0, inclusive: bool = False, what: str = "a number"):
    """A parser of a finite float ``> minimum`` (``>= minimum`` when ``inclusive``).

    Parameters
    ----------
    name : str
        The option, named in the message (e.g. ``"--horizon"``).
    minimum : float, optional
        Lower bound (default 0).
    inclusive : bool, optional
        Whether the bound itself is allowed.
    what : str, optional
        How the message calls the value (e.g. ``"a number of seconds"``).

    Returns
    -------
    callable
        ``parse(text) -> float`` for ``add_argument(type=...)``.
    """
    relation = ">=" if inclusive else ">"

    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            v = math.nan
        if not (math.isfinite(v) and (v >= minimum if inclusive else v > minimum)):
            raise argparse.ArgumentTypeError(
                f"{name} must be {what} {relation} {minimum:g}, got {text!r}")
        return v

    return parse


def whole_number(name: str):
    """A parser of an integer ``>= 1``.

    Parameters
    ----------
    name : str
        The option, named in the message (e.g. ``"--jobs"``).

    Returns
    -------
    callable
        ``parse(text) -> int`` for ``add_argument(type=...)``.
    """

    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            v = 0
        if v < 1:
            raise argparse.ArgumentTypeError(f"{name} must be a whole number >= 1, got {text!r}")
        return v

    return parse


def folder(text: str) -> Path:
    """Parse an output folder: any non-blank path (whether it can be written is checked
    later, before any work, by :func:`mobman.io.check_output_dir`).

    Parameters
    ----------
    text : str
        The option's value.

    Returns
    -------
    pathlib.Path
        The path.

    Raises
    ------
    argparse.ArgumentTypeError
        An empty or blank path.
    """
    if not text.strip():
        raise argparse.ArgumentTypeError("must name a folder, got an empty path")
    return Path(text)


def horizon_option(parser: argparse.ArgumentParser, help: str = "simulated time in s") -> None:
    """Add ``--horizon`` (seconds, > 0; default: the scenario's).

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The subcommand's parser.
    help : str, optional
        Its help text.
    """
    parser.add_argument("--horizon", type=number("--horizon", what="a number of seconds"),
                        default=None, help=help)


def backend_option(parser: argparse.ArgumentParser) -> None:
    """Add ``--backend {auto,numpy,numba}`` (default ``auto``).

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The subcommand's parser.
    """
    parser.add_argument("--backend", choices=BACKEND_CHOICES, default="auto",
                        help="simulation backend (default auto: numba when installed)")


def allow_imports_option(parser: argparse.ArgumentParser) -> None:
    """Add ``--allow-imports``: let a scenario file's ``imports = [...]`` run its modules.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The subcommand's parser.
    """
    parser.add_argument("--allow-imports", action="store_true",
                        help="run the Python modules a scenario file names in `imports` "
                             "(code from the scenario's folder: only for files you trust)")


def strict_option(parser: argparse.ArgumentParser) -> None:
    """Add ``--strict``: exit status 1 when any run failed (default 0: failures are data).

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The subcommand's parser.
    """
    parser.add_argument("--strict", action="store_true",
                        help="exit with status 1 when any run failed (diverged, singular mass "
                             "matrix, ...): for scripts and CI; the outputs are written all "
                             "the same")


def strict_status(args: argparse.Namespace, failed: list[str], total: int) -> int:
    """Return the exit status of a command that ran ``total`` runs, ``failed`` of them failing.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line (``args.strict``: :func:`strict_option`).
    failed : list of str
        The failed runs' names.
    total : int
        The number of runs.

    Returns
    -------
    int
        1 with ``--strict`` and a failed run (one line on stderr naming them), else 0.
    """
    if not (failed and getattr(args, "strict", False)):
        return 0
    import sys

    sys.stderr.write(f"mobman: error: --strict: {len(failed)} of {total} runs failed: "
                     f"{', '.join(failed)}\n")
    return 1


def load_scenario(path: Path, args: argparse.Namespace, *, run_plugins: bool = True):
    """Load a scenario file, passing the command's ``--allow-imports``.

    Parameters
    ----------
    path : pathlib.Path
        The TOML file.
    args : argparse.Namespace
        The parsed command line (``allow_imports`` read if present; default False).
    run_plugins : bool, optional
        False: find and hash the modules of ``imports`` but never run them (a check);
        default True.

    Returns
    -------
    Scenario
        The validated scenario.

    Raises
    ------
    MobmanInputError
        A bad file, or ``imports`` without ``--allow-imports`` (one line).
    """
    import inspect

    from mobman.scenario import load_scenario as load

    accepted = inspect.signature(load).parameters
    kwargs = {}
    if "allow_imports" in accepted:
        kwargs["allow_imports"] = bool(getattr(args, "allow_imports", False))
    if "run_plugins" in accepted:
        kwargs["run_plugins"] = run_plugins
    return load(path, **kwargs)
