"""
Reproducing the paper (short horizon)
=====================================

The paper's Section 6 scenario ships with mobman (:func:`mobman.paper_scenario`). Here the
three controllers run on its default variant for 8 s instead of 20 s; ``mobman reproduce``
runs the full figures and report.
"""

import matplotlib.pyplot as plt
import numpy as np

import mobman as mm

sc = mm.paper_scenario()
variant = sc.model.default_variant
results = {}
for name in ("computed_torque", "robust", "robust_adaptive"):
    results[name] = mm.simulate(sc.plant(variant), sc.controller(name), sc.reference(), sc.x0(),
                                horizon=8.0, control_period=sc.control_period(variant))

# %%
# The x-y distance of the arm base C to its reference, for each controller (log scale):
# the robust laws settle well below computed torque.
fig, ax = plt.subplots(figsize=(7, 4), layout="constrained")
for name, res in results.items():
    dist = mm.metrics.xy_distance(res)[0]
    ax.semilogy(res.t, np.maximum(dist, 1e-8), label=name)
ax.set(xlabel="t (s)", ylabel="|C_r - C| (m)", title=f"paper scenario, variant {variant}")
ax.legend()
ax.grid(alpha=0.3, which="both")

# %%
# Every result carries per-sample metrics accumulated in the loop:
for name, res in results.items():
    m = res.metrics
    print(f"{name:16s} x-y RMS over the last 5 s: {m['ss_xy_rms_m'][0]:.2e} m, "
          f"link 2: {m['ss_link2_rms_rad'][0]:.2e} rad")
