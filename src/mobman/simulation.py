"""The closed-loop simulator: plant, controller and reference wired together.

One batch-first code path (a single run is a batch of one)::

    for k in 0 .. N-1:                       t_k = k * control_period
        x_k   = plant.measure(X_k)           canonical state (nbatch, 9)
        out_k = controller(t_k, x_k, reference(t_k), c_k)        sampled at t_k
        X_k+1 = plant.advance(t_k, X_k, out_k.tau, control_period)  zero-order hold;
                                              the plant integrates on its own finer step
                                              and evaluates actual parameters and
                                              disturbances continuously
        c_k+1 = c_k + control_period * out_k.state_dot

``mode="continuous"`` instead evaluates the controller at every RK4 stage of an ODE
plant and integrates its state with the plant's (the idealised continuous-time loop
the paper's proofs assume).

Failures are data: a sample whose plant reports a failure stops there; its
``success`` is False, ``failed_at_s`` and ``message`` say when and why, its time
series are NaN from the first control instant it did not reach, and its last good
state is kept in ``last_state``. The other samples run to the end.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from mobman.controllers.base import Controller
from mobman.errors import MobmanInputError
from mobman.plants.base import (
    Failure, ODEChecks, Plant, ReducedODEPlant, StepReport, check_state, check_substeps, rk4_step,
)
from mobman.references import Reference

FloatArray = npt.NDArray[np.float64]

STATE_LABELS = ("x", "y", "phi", "theta1", "theta2", "v", "omega", "theta1_dot", "theta2_dot")
STATE_UNITS = ("m", "m", "rad", "rad", "rad", "m/s", "rad/s", "rad/s", "rad/s")
TORQUE_LABELS = ("tau_right", "tau_left", "tau_1", "tau_2")


@dataclass
class SimulationResult:
    """Time series of a closed-loop batch, sampled at the control instants.

    Shapes: ``t (nt,)``; per sample ``x (nbatch, nt, 9)`` (see ``STATE_LABELS``),
    ``nu_d (nbatch, nt, 2)``, ``e_platform (nbatch, nt, 3)`` (Eq. 13),
    ``e_arm (nbatch, nt, 2)`` (``q_rd - q_r``), ``z, r (nbatch, nt, 2)``,
    ``tau (nbatch, nt, 4)`` wheel and joint torques (N m) held over
    ``[t_k, t_k+1)`` (the last row is the output at the final time, not applied),
    ``tau_bar_v (nbatch, nt, 2)`` reduced platform input (N, N m),
    ``theta_hat (nbatch, nt, ns)`` controller state; shared references
    ``q_vd (nt, 3)``, ``nu_r (nt, 2)``, ``q_rd (nt, 2)``.
    Per sample: ``success``, ``failed_at_s`` (NaN if none), ``failure`` code,
    ``message``, ``last_state (nbatch, 9)``.
    """

    t: FloatArray
    x: FloatArray
    q_vd: FloatArray
    nu_r: FloatArray
    q_rd: FloatArray
    nu_d: FloatArray
    e_platform: FloatArray
    e_arm: FloatArray
    z: FloatArray
    r: FloatArray
    tau: FloatArray
    tau_bar_v: FloatArray
    theta_hat: FloatArray
    success: npt.NDArray[np.bool_]
    failed_at_s: FloatArray
    failure: npt.NDArray[np.int8]
    message: list[str]
    last_state: FloatArray
    controller: str = ""
    plant: str = ""
    labels: list[str] = field(default_factory=list)
    control_period: float = 0.01
    mode: str = "zoh"

    @property
    def nbatch(self) -> int:
        return self.x.shape[0]

    @property
    def q(self) -> FloatArray:
        """``(nbatch, nt, 5)``"""
        return self.x[..., :5]

    @property
    def nu(self) -> FloatArray:
        """``(nbatch, nt, 2)``"""
        return self.x[..., 5:7]

    def to_pandas(self):  # -> pandas.DataFrame
        """Long table: one row per (sample, time), SI units in the column names' docs."""
        import pandas as pd

        nb, nt = self.nbatch, self.t.size
        cols: dict[str, FloatArray] = {
            "sample": np.repeat(np.arange(nb), nt),
            "label": np.repeat(np.asarray(self.labels or [str(i) for i in range(nb)], dtype=object), nt),
            "t": np.tile(self.t, nb),
        }
        for i, name in enumerate(STATE_LABELS):
            cols[name] = self.x[..., i].ravel()
        for i, name in enumerate(("x_r", "y_r", "phi_r")):
            cols[name] = np.tile(self.q_vd[:, i], nb)
        for i, name in enumerate(("theta1_d", "theta2_d")):
            cols[name] = np.tile(self.q_rd[:, i], nb)
        for i, name in enumerate(("v_d", "omega_d")):
            cols[name] = self.nu_d[..., i].ravel()
        for i, name in enumerate(("e1", "e2", "e3")):
            cols[name] = self.e_platform[..., i].ravel()
        cols["e_x"] = (self.q_vd[None, :, 0] - self.x[..., 0]).ravel()
        cols["e_y"] = (self.q_vd[None, :, 1] - self.x[..., 1]).ravel()
        cols["e_link1"] = self.e_arm[..., 0].ravel()
        cols["e_link2"] = self.e_arm[..., 1].ravel()
        for i, name in enumerate(TORQUE_LABELS):
            cols[name] = self.tau[..., i].ravel()
        cols["tau_bar_v_force"] = self.tau_bar_v[..., 0].ravel()
        cols["tau_bar_v_moment"] = self.tau_bar_v[..., 1].ravel()
        for j in range(self.theta_hat.shape[-1]):
            block, idx = divmod(j, 4)
            cols[f"Theta{block + 1}_hat_{idx}"] = self.theta_hat[..., j].ravel()
        return pd.DataFrame(cols)

    def to_csv(self, path) -> None:
        """Write :meth:`to_pandas` to ``path`` (CSV)."""
        self.to_pandas().to_csv(path, index=False)

    def plot(self, path, sample: int = 0, *, title: str | None = None):
        """The paper's panels (Figs. 2-4 layout) for one sample, written to ``path`` (PNG)."""
        from pathlib import Path

        from mobman.reporting.figures import CONTROLLER_TITLES, controller_figure

        return controller_figure(self.select(sample), Path(path),
                                 title=title or CONTROLLER_TITLES.get(self.controller, self.controller))

    def select(self, index: int | list[int]) -> SimulationResult:
        """The samples ``index`` as a new result (a batch of ``len(index)``)."""
        idx = [index] if isinstance(index, int) else list(index)
        per_sample = ("x", "nu_d", "e_platform", "e_arm", "z", "r", "tau", "tau_bar_v", "theta_hat",
                      "success", "failed_at_s", "failure", "last_state")
        kw = {f: getattr(self, f) for f in self.__dataclass_fields__}
        for name in per_sample:
            kw[name] = getattr(self, name)[idx]
        kw["message"] = [self.message[i] for i in idx]
        kw["labels"] = [self.labels[i] for i in idx] if self.labels else [str(i) for i in idx]
        return SimulationResult(**kw)

    def summary(self) -> list[str]:
        out = []
        for i in range(self.nbatch):
            label = self.labels[i] if self.labels else str(i)
            out.append(f"{label}: " + ("ok" if self.success[i] else f"FAILED at {self.failed_at_s[i]:.3f} s: {self.message[i]}"))
        return out


def _as_batch_state(x0: FloatArray) -> FloatArray:
    x0 = np.asarray(x0, dtype=float)
    if x0.ndim == 1:
        x0 = x0[None, :]
    if x0.ndim != 2 or x0.shape[1] != 9:
        raise MobmanInputError(f"x0 must have shape (9,) or (nbatch, 9), got {x0.shape}")
    if not np.all(np.isfinite(x0)):
        raise MobmanInputError("x0 must be finite")
    return x0


def initial_state(q0, nu0=(0.0, 0.0), qr_dot0=(0.0, 0.0)) -> FloatArray:
    """Canonical ``(9,)`` state from ``q0 (5,)``, ``nu0 (2,)``, ``qr_dot0 (2,)``."""
    return np.concatenate([np.asarray(q0, float), np.asarray(nu0, float), np.asarray(qr_dot0, float)])


def simulate(
    plant: Plant,
    controller: Controller,
    reference: Reference,
    x0: FloatArray,
    *,
    horizon: float = 20.0,
    control_period: float = 0.01,
    mode: str = "zoh",
    labels: list[str] | None = None,
    progress: Callable[[int, int], None] | None = None,
    observer: Callable[[int, float, FloatArray], None] | None = None,
) -> SimulationResult:
    """Simulate the closed loop for ``horizon`` seconds.

    ``x0``: canonical initial state ``(9,)`` or ``(nbatch, 9)``; ``control_period`` (s)
    the zero-order-hold period (``mode="zoh"``, the paper's 0.01 s) or the logging
    period (``mode="continuous"``); ``horizon`` (s) must be a whole number of periods.
    ``observer(k, t_k, X_k)`` is called with the plant-internal state at every control
    instant (e.g. to record MuJoCo's wheel slip); it must not modify ``X_k``.
    """
    if mode not in ("zoh", "continuous"):
        raise MobmanInputError(f"mode must be 'zoh' or 'continuous', got {mode!r}")
    if not (math.isfinite(control_period) and control_period > 0):
        raise MobmanInputError(f"control_period must be > 0 s, got {control_period}")
    if not (math.isfinite(horizon) and horizon > 0):
        raise MobmanInputError(f"horizon must be > 0 s, got {horizon}")
    nsteps = check_substeps(horizon, control_period, name="control period")
    x0 = _as_batch_state(x0)
    nb = x0.shape[0]
    if labels is not None and len(labels) != nb:
        raise MobmanInputError(f"labels must have {nb} entries, got {len(labels)}")
    if mode == "continuous":
        if not isinstance(plant, ReducedODEPlant):
            raise MobmanInputError(f"mode='continuous' needs an ODE plant, got {getattr(plant, 'name', plant)!r}")
        check_substeps(control_period, plant.dt)

    nt = nsteps + 1
    t = np.arange(nt) * control_period
    ns = controller.state_size

    def empty(k: int) -> FloatArray:
        return np.full((nb, nt, k), np.nan)

    xs, nu_d, e_p, e_a, zs, rs, taus, tbv, th = (empty(k) for k in (9, 2, 3, 2, 2, 2, 4, 2, ns))
    q_vd, nu_r, q_rd = np.empty((nt, 3)), np.empty((nt, 2)), np.empty((nt, 2))

    X = plant.initial_state(x0)
    c = controller.initial_state(nb)
    if observer is not None:
        observer(0, 0.0, X)
    active = np.ones(nb, dtype=bool)
    code = np.zeros(nb, np.int8)
    failed_at = np.full(nb, np.nan)
    message = [""] * nb
    last_state = x0.copy()

    def record(k: int, x: FloatArray, out, c_now: FloatArray) -> None:
        a = active
        xs[a, k] = x[a]
        nu_d[a, k] = out.signals["nu_d"][a]
        e_p[a, k] = out.signals["e_platform"][a]
        e_a[a, k] = out.signals["e_arm"][a]
        zs[a, k] = out.signals["z"][a]
        rs[a, k] = out.signals["r"][a]
        taus[a, k] = out.tau[a]
        tbv[a, k] = out.tau_bar_v[a]
        th[a, k] = c_now[a]

    def absorb(report: StepReport, X_now: FloatArray) -> None:
        newly = active & (report.code != Failure.OK)
        if np.any(newly):  # the plant kept each failed sample's last good sub-step state
            last_state[newly] = plant.measure(X_now)[newly]
        for i in np.flatnonzero(newly):
            code[i] = report.code[i]
            failed_at[i] = report.time[i]
            message[i] = report.detail[i]
        active[newly] = False

    checks = getattr(plant, "checks", None) or ODEChecks()
    with np.errstate(over="ignore", invalid="ignore"):
        for k in range(nsteps):
            tk = t[k]
            x = plant.measure(X)
            last_state[active] = x[active]
            ref = reference(tk)
            if mode == "zoh":
                out, c_next = controller.step(tk, x, ref, c, control_period)
                record(k, x, out, c)
                X, report = plant.advance(tk, X, out.tau, control_period, active)
            else:
                out = controller(tk, x, ref, c)
                record(k, x, out, c)
                X, c_next, report = _advance_continuous(plant, controller, reference, tk, X, c, control_period, active)
            check_state(plant.measure(X), tk + control_period, report, checks)
            absorb(report, X)
            c = np.where(active[:, None], c_next, c)
            if observer is not None:
                observer(k + 1, t[k + 1], X)
            if progress is not None:
                progress(k + 1, nsteps)
            if not np.any(active):
                break
        x = plant.measure(X)
        last_state[active] = x[active]
        ref = reference(t[-1])
        out = controller(t[-1], x, ref, c)
        if active.any():
            record(nsteps, x, out, c)
    # references at every instant, recorded once (complete even if every sample failed)
    for k in range(nt):
        rp, ra = reference(t[k])
        q_vd[k], nu_r[k], q_rd[k] = rp.q_vd, rp.nu_r, ra.q_rd

    return SimulationResult(
        t=t, x=xs, q_vd=q_vd, nu_r=nu_r, q_rd=q_rd, nu_d=nu_d, e_platform=e_p, e_arm=e_a, z=zs, r=rs,
        tau=taus, tau_bar_v=tbv, theta_hat=th, success=code == Failure.OK, failed_at_s=failed_at,
        failure=code, message=message, last_state=last_state, controller=controller.name,
        plant=getattr(plant, "name", type(plant).__name__), labels=list(labels or []),
        control_period=control_period, mode=mode,
    )


def _advance_continuous(plant: ReducedODEPlant, controller: Controller, reference: Reference,
                        t0: float, X: FloatArray, c: FloatArray, period: float, active) -> tuple:
    """RK4 on the augmented state ``[x, c]`` with the controller evaluated at every stage."""
    n = check_substeps(period, plant.dt)
    h = period / n
    report = StepReport.ok(X.shape[0])
    ns = c.shape[1]
    xa = np.concatenate([X, c], axis=1)

    def f(tt: float, za: FloatArray) -> FloatArray:
        xx, cc = za[:, :9], za[:, 9:]
        out = controller(tt, xx, reference(tt), cc)
        return np.concatenate([plant.derivative(tt, xx, out.tau, report), out.state_dot], axis=1)

    for i in range(n):
        za_new = rk4_step(f, t0 + i * h, xa, h)
        check_state(za_new[:, :9], t0 + (i + 1) * h, report, plant.checks)
        ok = active & (report.code == Failure.OK)
        xa[ok] = za_new[ok]
        if not np.any(ok):
            break
    return xa[:, :9], xa[:, 9:9 + ns], report
