"""The ``mobman`` command line: builds the parser from :mod:`mobman.commands` and dispatches.

Exit codes: 0 done; 2 bad input (one line on stderr naming the field, no traceback);
1 a file could not be written (a full disk: one line), or a run failed under ``mobman run
--strict``; 130 Ctrl-C; 143 SIGTERM (one line each, no worker left running, outputs are
complete files or absent). ``mobman --version`` prints the installed version.

Signals first (issue 13, item 6): :func:`main` installs its SIGINT and SIGTERM handlers
before it imports anything but this module, :mod:`mobman.parallel` (the handlers' home,
light on purpose) and :mod:`argparse`, so no import can swallow a Ctrl-C, and an
inherited "ignored" SIGINT (a background job of a script) is replaced.
"""

from __future__ import annotations

import argparse
import errno
import sys

# the handlers' home is imported before anything heavy (it imports only the standard library)
from mobman.parallel import (
    Terminated,
    install_signal_handlers,
    received,
    restore_signal_handlers,
)

_INTERRUPTED = ("mobman: interrupted (Ctrl-C); files written so far are complete, "
                "nothing else was kept\n")
_TERMINATED = ("mobman: terminated (SIGTERM); files written so far are complete, "
               "nothing else was kept\n")
_DISK_ERRORS = (errno.ENOSPC, errno.EDQUOT, errno.EROFS, errno.EFBIG)
"""``OSError`` numbers that mean "the disk would not take the file", not a bug."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, exit 2 (argparse's convention)
        sys.stderr.write(f"mobman: error: {message}\n")
        raise SystemExit(2)


def installed_version() -> str:
    """Return mobman's installed version.

    Returns
    -------
    str
        The version of the installed distribution (``importlib.metadata``: what pip
        installed; ``mobman.__version__`` is the same number, but the front door is a floor
        above this module); ``"unknown (not installed)"`` for a source tree on
        ``sys.path`` that was never installed.
    """
    from importlib import metadata

    try:
        return metadata.version("mobman")
    except metadata.PackageNotFoundError:
        return "unknown (not installed)"


def build_parser() -> argparse.ArgumentParser:
    """Return the parser of every subcommand.

    The core subcommands are always there; an optional one whose module cannot be
    imported (a missing extra) is left out.

    Returns
    -------
    argparse.ArgumentParser
        The ``mobman`` parser; each subcommand sets the default ``func``.
    """
    import importlib

    from mobman.commands import CORE_COMMANDS, OPTIONAL_COMMANDS
    from mobman.registry import plant_names

    plants = plant_names()
    p = _Parser(prog="mobman", description="Simulate and control nonholonomic mobile "
                "manipulators (Peng, Yu & Wang 2014).")
    p.add_argument("--version", action="version", version=f"mobman {installed_version()}",
                   help="print mobman's installed version and exit")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for name in CORE_COMMANDS:
        importlib.import_module(name).register(sub, plants)
    for name in OPTIONAL_COMMANDS:
        try:
            module = importlib.import_module(name)
        except ImportError:
            continue  # an optional part that is not installed
        module.register(sub)
    return p


def _after_signal() -> int | None:
    """Exit status for a signal whose exception was swallowed on the way (by a library's
    broad ``except``), or None when none arrived."""
    sigs = received()
    if not sigs:
        return None
    import signal

    if sigs[0] == signal.SIGTERM:
        sys.stderr.write(_TERMINATED)
        return 143
    sys.stderr.write(_INTERRUPTED)
    return 130


def main(argv: list[str] | None = None) -> int:
    """Run the command line.

    Parameters
    ----------
    argv : list of str, optional
        The arguments; default ``sys.argv[1:]`` (then the signal handlers stay installed
        until the process exits; called with a list, the previous handlers are put back).

    Returns
    -------
    int
        The exit status (0, 1, 2, 130 or 143; see the module docstring).
    """
    previous = install_signal_handlers()  # first thing: see the module docstring
    try:
        args = build_parser().parse_args(argv)
        code = _dispatch(args)
        late = _after_signal()
        return code if late is None else late
    except KeyboardInterrupt:
        sys.stderr.write(_INTERRUPTED)
        return 130
    except Terminated:
        sys.stderr.write(_TERMINATED)
        return 143
    finally:
        if argv is not None:
            restore_signal_handlers(previous)
        else:
            _ignore_signals_from_now_on()


def _ignore_signals_from_now_on() -> None:
    """Ignore SIGINT and SIGTERM for the rest of the process (the real command line only).

    The outcome is decided and said; what is left is the interpreter's own shutdown. At
    its end CPython puts the default disposition back in place of a Python handler, so a
    second Ctrl-C arriving then killed the process by the signal (exit status -2 instead
    of 130) after the one line had been written. Ignored signals stay ignored.
    """
    import signal

    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, signal.SIG_IGN)


def _dispatch(args: argparse.Namespace) -> int:
    """Run the chosen subcommand; turn bad input and a full disk into one line."""
    from mobman.errors import MissingExtraError, MobmanInputError

    try:
        return int(args.func(args) or 0)
    except (MobmanInputError, MissingExtraError) as exc:
        sys.stderr.write(f"mobman: error: {exc}\n")
        return 2
    except OSError as exc:
        if exc.errno not in _DISK_ERRORS:
            raise
        where = f" {exc.filename}" if exc.filename else ""
        sys.stderr.write(f"mobman: error: cannot write{where}: {exc.strerror}\n")
        return 1


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
