"""
A small robustness campaign
===========================

A campaign runs one scenario many times over sampled uncertainty, for several
controllers on the same samples. The packaged example spec is Table 1's uncertainty
(``mobman/campaign/examples/paper_uncertainty.toml``, 10 000 samples, 20 s); here 24
samples of 3 s so that the page builds quickly.
"""

import tempfile
import tomllib
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

import mobman.campaign as mc

path = mc.example_spec("paper_uncertainty")
data = tomllib.loads(path.read_text())
data.update(samples=24, horizon_s=3.0)
spec = mc.parse_campaign(data, str(path), base_dir=path.parent)
out = Path(tempfile.mkdtemp()) / "campaign"
summary = mc.run_campaign(spec, out, jobs=1)
print(f"{summary.rows} runs, {summary.failures} failed, {summary.wall_s:.1f} s")

# %%
# One row per (sample, controller) in a Parquet dataset: metrics, outcome and the
# sampled values.
rows = pd.read_parquet(out / "rows")
print(rows.groupby("config_label")["ss_xy_rms_m"].describe()[["count", "mean", "50%", "max"]])

# %%
# Empirical distribution of the last-second x-y error, per controller (paired samples).
fig, ax = plt.subplots(figsize=(6, 4), layout="constrained")
for label, part in rows.groupby("config_label"):
    v = np.sort(part["ss_xy_rms_m"].dropna().to_numpy())
    ax.step(v, np.arange(1, v.size + 1) / v.size, where="post", label=label)
ax.set(xscale="log", xlabel="x-y RMS, steady-state window (m)", ylabel="fraction of samples")
ax.legend()
ax.grid(alpha=0.3, which="both")
