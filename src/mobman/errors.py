"""Exceptions raised at mobman's public boundary.

Numerical failures inside a simulation are *not* exceptions: they are recorded per
sample in :class:`mobman.simulation.SimulationResult` (``success``, ``failed_at_s``,
``message``).  Exceptions are reserved for bad input, which is rejected before any
work is done, with a one-line message that names the field and the expected value.
"""

from __future__ import annotations


class MobmanInputError(ValueError):
    """Bad user input, rejected before any work is done.

    The one-line message names the field (or argument), the expectation and the value.
    A subclass of :class:`ValueError`.
    """


class MissingExtraError(ImportError):
    """An optional dependency is missing; the message says which extra to install.

    A subclass of :class:`ImportError`.

    Parameters
    ----------
    package : str
        The missing package (import name), e.g. ``"mujoco"``.
    extra : str
        The mobman extra that installs it (``pip install 'mobman[extra]'``).
    purpose : str
        What needs it, starting the message (e.g. ``"The MuJoCo plant"``).
    """

    def __init__(self, package: str, extra: str, purpose: str) -> None:
        super().__init__(
            f"{purpose} needs the optional package '{package}': "
            f"install it with  pip install 'mobman[{extra}]'"
        )
