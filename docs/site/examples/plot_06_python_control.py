"""
python-control
==============

:func:`mobman.control_interop.as_nlsys` gives the plant, the reference and a controller as
:class:`control.NonlinearIOSystem` objects with named signals, and their interconnection.
Its response is the continuous-time loop of ``mobman.simulate(..., mode="continuous")``.
The closed loop's inputs are torque disturbances (``U=0``, the default, leaves it
unperturbed), so ``resp.plot()`` draws a response; ``as_nlsys(..., smooth=eps)`` replaces
the robust laws' sign terms by a boundary layer so that tight solver tolerances finish.
"""

import control as ct
import matplotlib.pyplot as plt

import mobman as mm
from mobman.control_interop import as_nlsys

sc = mm.paper_scenario()
v = "continuous"  # the scenario's continuous-time variant (1 ms RK4 step)
ctrl = sc.controller("computed_torque")
systems = as_nlsys(sc.plant(v), ctrl, sc.reference())
print(systems.plant)
print(systems.controller.input_labels[:9], "...")

# %%
# Simulate the interconnection with python-control and with mobman.
horizon = 1.0
res = mm.simulate(sc.plant(v), ctrl, sc.reference(), sc.x0(), horizon=horizon, mode="continuous")
resp = ct.input_output_response(systems.closed_loop, res.t, X0=systems.initial_state(sc.x0()),
                                solve_ivp_method="RK45", solve_ivp_kwargs=dict(rtol=1e-9, atol=1e-9))
fig, axes = plt.subplots(1, 2, figsize=(9, 3.5), layout="constrained")
axes[0].plot(resp.time, resp.outputs[3], label="python-control")
axes[0].plot(res.t, res.x[0, :, 3], "--", label="mobman")
axes[0].set(xlabel="t (s)", ylabel="theta1 (rad)")
axes[0].legend()
axes[1].semilogy(res.t, abs(resp.outputs[3] - res.x[0, :, 3]) + 1e-16)
axes[1].set(xlabel="t (s)", ylabel="|difference| (rad)", title="mobman's RK4 truncation error")
for ax in axes:
    ax.grid(alpha=0.3)
