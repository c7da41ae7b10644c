"""Exceptions raised at mobman's public boundary.

Numerical failures inside a simulation are *not* exceptions: they are recorded per
sample in :class:`mobman.simulation.SimulationResult` (``success``, ``failed_at_s``,
``message``).  Exceptions are reserved for bad input, which is rejected before any
work is done, with a one-line message that names the field and the expected value.
"""

from __future__ import annotations


class MobmanInputError(ValueError):
    """Bad user input: the message names the field, the expectation and the value."""


class MissingExtraError(ImportError):
    """An optional dependency is missing; the message says which extra to install."""

    def __init__(self, package: str, extra: str, purpose: str) -> None:
        super().__init__(
            f"{purpose} needs the optional package '{package}': "
            f"install it with  pip install 'mobman[{extra}]'"
        )
