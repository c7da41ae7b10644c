"""
Exports: Parquet, NetCDF, MATLAB, CSV
=====================================

:func:`mobman.export.write` writes any result (or a dict of results) to the format its
suffix names; :func:`mobman.export.read` gives it back bit for bit. The files are plain:
pandas, xarray and MATLAB read them without mobman.
"""

import tempfile
from pathlib import Path

import pandas as pd
import xarray as xr
from scipy.io import loadmat

import mobman as mm
from mobman import export

sc = mm.paper_scenario()
res = mm.simulate(sc.plant(sc.model.default_variant), sc.controller("robust_adaptive"), sc.reference(),
                  sc.x0(), horizon=2.0)
folder = Path(tempfile.mkdtemp())
for suffix in (".parquet", ".nc", ".mat", ".csv"):
    path = export.write(res, folder / f"run{suffix}")
    print(f"{path.name:12s} {path.stat().st_size / 1e3:7.1f} kB")

# %%
# Parquet: a long table (one row per sample and time), units in the column metadata.
df = pd.read_parquet(folder / "run.parquet")
print(df[["controller", "t", "x", "y", "theta2", "tau_1", "e_arm_e_link2"]].head())

# %%
# NetCDF / xarray (CF-1.10): dimensions ``sample`` and ``time``, units as attributes;
# names with ``_`` for ``.`` (``mobman_name`` gives the column back).
ds = xr.load_dataset(folder / "run.nc")
print(ds["theta2"])
ax = ds["e_arm_e_link2"].sel(sample=0).plot()

# %%
# MATLAB: time down the rows, ``x(:, 4, 1)`` is theta1 of the first sample.
m = loadmat(folder / "run.mat", simplify_cells=True)
print(m["t"].shape, m["x"].shape, m["units"]["x"])

# %%
# And back into mobman:
back = export.read(folder / "run.mat")
print((back.x == res.x).all(), back.signals.keys())
