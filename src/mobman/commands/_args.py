"""Argument types shared by every ``mobman`` subcommand (one line naming the option on
bad input, through argparse's ``ArgumentTypeError``)."""

from __future__ import annotations

import argparse
import math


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
            raise argparse.ArgumentTypeError(f"{name} must be {what} {relation} {minimum:g}, got {text!r}")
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
