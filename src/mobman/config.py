"""Process-wide settings, read from the environment once, in this module only.

Every environment variable mobman honours is read here, the first time
:func:`settings` is called, and handed down as plain values; no other module reads
``os.environ`` for mobman's own settings (a layout test checks it). This keeps the
behaviour of a long-lived process fixed after start-up, and makes the variables one
documented list instead of lookups scattered through the code.

============================  =============================================================
variable                      meaning
============================  =============================================================
``MOBMAN_BACKEND``            pins ``backend="auto"`` to ``"numpy"`` or ``"numba"`` for a
                              process
``MOBMAN_CACHE_DIR``          root of mobman's caches (default ``~/.cache/mobman``)
``MOBMAN_KERNEL_CACHE_DIR``   where compiled kernels are kept (default ``<cache>/kernel``)
============================  =============================================================
"""

from __future__ import annotations

import functools
import os
from dataclasses import dataclass
from pathlib import Path

from mobman.errors import MobmanInputError

BACKENDS = ("auto", "numpy", "numba")
"""The simulation backends a user can name (``simulate(backend=...)``, ``--backend``)."""


@dataclass(frozen=True)
class Settings:
    """What the environment said when the process first asked.

    Parameters
    ----------
    backend_pin : str or None
        ``"numpy"`` or ``"numba"`` when ``MOBMAN_BACKEND`` pins ``backend="auto"``, else None.
    cache_dir : pathlib.Path
        Root of the caches (generated SymPy code, compiled kernels).
    kernel_cache_dir : pathlib.Path
        Where numba keeps the compiled kernels.
    """

    backend_pin: str | None
    cache_dir: Path
    kernel_cache_dir: Path


def _read(environ: dict[str, str]) -> Settings:
    pin = environ.get("MOBMAN_BACKEND") or None
    if pin is not None and pin not in ("numpy", "numba"):
        raise MobmanInputError(f"MOBMAN_BACKEND must be 'numpy' or 'numba', got {pin!r}")
    root = Path(environ.get("MOBMAN_CACHE_DIR") or Path.home() / ".cache" / "mobman")
    kernel = environ.get("MOBMAN_KERNEL_CACHE_DIR")
    return Settings(backend_pin=pin, cache_dir=root,
                    kernel_cache_dir=Path(kernel) if kernel else root / "kernel")


@functools.cache
def settings() -> Settings:
    """Return the process's settings, read from the environment on the first call.

    Returns
    -------
    Settings
        The same object for the rest of the process.

    Raises
    ------
    MobmanInputError
        ``MOBMAN_BACKEND`` set to something other than ``numpy`` or ``numba``.
    """
    return _read(dict(os.environ))
