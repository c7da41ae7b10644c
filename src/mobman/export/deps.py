"""What the writers need before they write: optional libraries and a clean target folder.

:func:`require` imports an optional library or raises
:class:`~mobman.errors.MissingExtraError` with its install hint; :func:`netcdf_engine`
picks the NetCDF-4 library; :func:`prepare_target` creates the target's folder and
sweeps the temporaries that killed exports left there (:func:`mobman.io.sweep_temporaries`).
"""

from __future__ import annotations

import importlib
import importlib.util
from pathlib import Path
from types import ModuleType

from mobman.errors import MissingExtraError


def require(module: str, purpose: str, extra: str = "export") -> ModuleType:
    """Import an optional module or say how to install it.

    Parameters
    ----------
    module : str
        Import name (``pyarrow``, ``pyarrow.parquet``, ``xarray``, ...).
    purpose : str
        What needs it, starting the message (``"writing Parquet files"``).
    extra : str, optional
        The mobman extra that installs it (default ``export``).

    Returns
    -------
    module
        The imported module.

    Raises
    ------
    MissingExtraError
        When it cannot be imported: ``pip install 'mobman[extra]'``.
    """
    try:
        return importlib.import_module(module)
    except ImportError:
        raise MissingExtraError(module, extra, purpose) from None


def netcdf_engine() -> str:
    """Return the xarray engine that writes NetCDF-4 files here.

    Returns
    -------
    str
        ``netcdf4`` if netCDF4 is installed, else ``h5netcdf`` (with h5py); both write
        NetCDF-4 with groups.

    Raises
    ------
    MissingExtraError
        When neither library is installed.
    """
    for engine, module in (("netcdf4", "netCDF4"), ("h5netcdf", "h5netcdf")):
        if importlib.util.find_spec(module) is not None:
            if module == "h5netcdf" and importlib.util.find_spec("h5py") is None:
                continue
            return engine
    raise MissingExtraError("netCDF4", "export", "writing NetCDF files")


def prepare_target(path: Path) -> None:
    """Create the folder of a file about to be written and sweep its stale temporaries.

    Every write goes through :func:`mobman.io.atomic_path` (a ``.<name>.<pid>.tmp``
    beside the target, renamed onto it). A ``kill -9`` skips its clean-up and leaves the
    temporary, which can be as large as the export; the next export into the folder
    removes those of processes that no longer run (and any untouched for an hour, the
    sweep's default age).

    Parameters
    ----------
    path : pathlib.Path
        The file about to be written.
    """
    from mobman.io import sweep_temporaries

    path.parent.mkdir(parents=True, exist_ok=True)
    sweep_temporaries(path.parent)
