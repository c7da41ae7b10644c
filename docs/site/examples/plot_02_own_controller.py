"""
Your own controller
===================

A controller is one module plus one registration (see ``docs/own_controller.md`` in the
repository). ``docs/examples/pd_gravity.py`` is a complete one: PD on the arm with the
nominal gravity term, the kinematic law of Eq. (14) on the platform. Importing it
registers ``pd_gravity`` next to the paper's three controllers.
"""

import importlib.util
import sys
from pathlib import Path

import matplotlib.pyplot as plt

import mobman as mm

try:
    here = Path(__file__).resolve().parent
except NameError:  # run interactively
    here = Path.cwd()
module_path = here.parents[1] / "examples" / "pd_gravity.py"
spec = importlib.util.spec_from_file_location("pd_gravity", module_path)
pd_gravity = importlib.util.module_from_spec(spec)
sys.modules["pd_gravity"] = pd_gravity
spec.loader.exec_module(pd_gravity)  # registers the controller

from mobman.registry import controller_names, make_controller  # noqa: E402

print(controller_names())

# %%
# Run it on the paper's scenario next to the robust adaptive controller.
sc = mm.paper_scenario()
v = sc.model.default_variant
pd = make_controller("pd_gravity", sc.nominal, pd_gravity.PDGains(kp=(300.0, 300.0)))
runs = {
    "pd_gravity": mm.simulate(sc.plant(v), pd, sc.reference(), sc.x0(), horizon=6.0),
    "robust_adaptive": mm.simulate(sc.plant(v), sc.controller("robust_adaptive"), sc.reference(), sc.x0(),
                                   horizon=6.0),
}
fig, axes = plt.subplots(1, 2, figsize=(9, 3.5), layout="constrained")
for name, res in runs.items():
    axes[0].plot(res.x[0, :, 0], res.x[0, :, 1], label=name)
    axes[1].plot(res.t, res.signals["e_arm"][0, :, 1], label=name)
ref_xy = res.q_vd[0]
axes[0].plot(ref_xy[:, 0], ref_xy[:, 1], "k--", lw=1, label="reference")
axes[0].set(xlabel="x (m)", ylabel="y (m)", aspect="equal")
axes[1].set(xlabel="t (s)", ylabel="link 2 error (rad)")
for ax in axes:
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
