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
import os
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from mobman.controllers.base import Controller
from mobman.errors import MobmanInputError
from mobman.plants.base import (
    Failure, ODEChecks, Plant, ReducedODEPlant, StepReport, check_state, check_substeps, failure_message, rk4_step,
)
from mobman.references import Reference, ReferenceTable

THETA_CHANGE_WINDOW_S = 2.0  # s, window of the controller-state change metric (Fig. 5)


def wrap_angle(a: FloatArray) -> FloatArray:
    """Return an angle wrapped to ``[-pi, pi)``.

    Parameters
    ----------
    a : ndarray
        Angles (rad), any shape.

    Returns
    -------
    ndarray
        ``(a + pi) mod 2 pi - pi`` (rad), same shape.
    """
    return (a + np.pi) % (2 * np.pi) - np.pi

FloatArray = npt.NDArray[np.float64]

STATE_LABELS = ("x", "y", "phi", "theta1", "theta2", "v", "omega", "theta1_dot", "theta2_dot")
STATE_UNITS = ("m", "m", "rad", "rad", "rad", "m/s", "rad/s", "rad/s", "rad/s")
TORQUE_LABELS = ("tau_right", "tau_left", "tau_1", "tau_2")
TORQUE_UNITS = ("N m",) * 4

#: Largest run accepted: plant integration steps per sample, and memory of the recording
#: as a fraction of the machine's physical memory (refused before any allocation).
MAX_PLANT_STEPS = 10**8
MAX_MEMORY_FRACTION = 0.5

BACKENDS = ("auto", "numpy", "numba")


@dataclass
class SimulationResult:
    """A closed-loop batch: time series at the recorded control instants and per-sample outcomes and metrics.

    Returned by :func:`simulate`. With ``record="metrics"`` the series have ``nt = 0``;
    the time series of a failed sample are NaN from the first control instant it did not
    reach. The paper's signals are also attributes: ``nu_d``, ``e_platform``, ``e_arm``,
    ``z``, ``r``, ``tau_bar_v``, and ``theta_hat`` is the robust adaptive law's state.

    Parameters
    ----------
    t : ndarray, shape ``(nt,)``
        Recorded control instants (s).
    x : ndarray, shape ``(nbatch, nt, 9)``
        Canonical state (:data:`STATE_LABELS`, :data:`STATE_UNITS`).
    tau : ndarray, shape ``(nbatch, nt, 4)``
        ``[tau_right, tau_left, tau_1, tau_2]`` (N m) held over ``[t_k, t_k+1)``; the row
        at the final time is the output there, not applied.
    signals : dict of str to ndarray, shape ``(nbatch, nt, k)``
        What the controller declares (``signal_specs`` gives labels and units).
    controller_state : ndarray, shape ``(nbatch, nt, ns)``
        The controller state used at ``t_k`` (``state_labels``).
    q_vd : ndarray, shape ``(b, nt, 3)``
        Reference pose of C (m, m, rad); ``b = 1`` when the batch shares one reference,
        else nbatch.
    nu_r : ndarray, shape ``(b, nt, 2)``
        Reference ``[v_r, omega_r]`` (m/s, rad/s).
    q_rd : ndarray, shape ``(b, nt, 2)``
        Joint reference (rad).
    success : ndarray of bool, shape ``(nbatch,)``
        True for the samples that reached the horizon without a plant failure.
    failed_at_s : ndarray, shape ``(nbatch,)``
        Time of the failure (s); NaN where none.
    failure : ndarray of int8, shape ``(nbatch,)``
        :class:`mobman.plants.base.Failure` codes (``OK`` where none).
    message : list of str
        One line per sample saying why it failed (empty where it did not).
    last_state : ndarray, shape ``(nbatch, 9)``
        Last good canonical state of each sample.
    metrics : dict of str to ndarray, shape ``(nbatch,)``, optional
        Metrics accumulated in the loop (:data:`mobman.metrics.METRIC_UNITS` plus
        ``final_<label>`` per controller-state label).
    controller : str, optional
        Controller name.
    plant : str, optional
        Plant name.
    labels : list of str, optional
        One label per sample (variant names in a scenario run).
    control_period : float, optional
        Control period (s).
    mode : {"zoh", "continuous"}, optional
        Controller mode.
    signal_specs : tuple of SignalSpec, optional
        Labels and units of ``signals``.
    state_labels : tuple of str, optional
        Labels of the controller state.
    backend : {"numpy", "numba"}, optional
        The path that ran.
    horizon : float, optional
        Simulated time (s).
    backend_note : str, optional
        Why ``backend="auto"`` took the NumPy path ("" when it did not).
    """

    t: FloatArray
    x: FloatArray
    tau: FloatArray
    signals: dict[str, FloatArray]
    controller_state: FloatArray
    q_vd: FloatArray
    nu_r: FloatArray
    q_rd: FloatArray
    success: npt.NDArray[np.bool_]
    failed_at_s: FloatArray
    failure: npt.NDArray[np.int8]
    message: list[str]
    last_state: FloatArray
    metrics: dict[str, FloatArray] = field(default_factory=dict)
    controller: str = ""
    plant: str = ""
    labels: list[str] = field(default_factory=list)
    control_period: float = 0.01
    mode: str = "zoh"
    signal_specs: tuple = ()
    state_labels: tuple[str, ...] = ()
    backend: str = "numpy"
    horizon: float = 0.0
    backend_note: str = ""

    @property
    def nbatch(self) -> int:
        """int: the number of samples."""
        return self.success.shape[0]

    @property
    def q(self) -> FloatArray:
        """ndarray, shape ``(nbatch, nt, 5)``: generalised coordinates ``[x, y, phi, theta1, theta2]`` (m, m, rad, rad, rad)."""
        return self.x[..., :5]

    @property
    def nu(self) -> FloatArray:
        """ndarray, shape ``(nbatch, nt, 2)``: platform velocity ``[v, omega]`` (m/s, rad/s)."""
        return self.x[..., 5:7]

    def signal(self, name: str) -> FloatArray:
        """Return one recorded controller signal.

        Parameters
        ----------
        name : str
            Signal name (e.g. ``"nu_d"``).

        Returns
        -------
        ndarray, shape ``(nbatch, nt, k)``
            ``signals[name]``.

        Raises
        ------
        MobmanInputError
            The controller does not emit it (the message lists what it emits).
        """
        try:
            return self.signals[name]
        except KeyError:
            raise MobmanInputError(
                f"controller {self.controller!r} does not emit {name!r}; it emits {sorted(self.signals)}"
            ) from None

    nu_d = property(lambda self: self.signal("nu_d"), doc="ndarray, shape ``(nbatch, nt, 2)``: desired velocity ``nu_d`` of Eq. (14) (m/s, rad/s).")
    e_platform = property(lambda self: self.signal("e_platform"), doc="ndarray, shape ``(nbatch, nt, 3)``: platform errors ``[e1, e2, e3]`` of Eq. (13) (m, m, rad).")
    e_arm = property(lambda self: self.signal("e_arm"), doc="ndarray, shape ``(nbatch, nt, 2)``: arm errors ``q_rd - q_r`` of Eq. (20) (rad).")
    z = property(lambda self: self.signal("z"), doc="ndarray, shape ``(nbatch, nt, 2)``: velocity error ``z = nu - nu_d`` of Eq. (16) (m/s, rad/s).")
    r = property(lambda self: self.signal("r"), doc="ndarray, shape ``(nbatch, nt, 2)``: filtered arm error ``r = e_dot + k e`` of Eq. (21) (rad/s).")
    tau_bar_v = property(lambda self: self.signal("tau_bar_v"), doc="ndarray, shape ``(nbatch, nt, 2)``: reduced platform input ``tau_bar_v`` of Eq. (41) (N, N m).")

    @property
    def theta_hat(self) -> FloatArray:
        """ndarray, shape ``(nbatch, nt, ns)``: the controller state.

        The adaptive estimates ``[Theta1_hat, Theta2_hat]`` of the robust adaptive law
        (Eqs. 47-48, Fig. 5); ``ns = 0`` for a static law.
        """
        return self.controller_state

    def reference_of(self, i: int) -> tuple[FloatArray, FloatArray]:
        """Return the references of one sample.

        Parameters
        ----------
        i : int
            Sample index.

        Returns
        -------
        q_vd : ndarray, shape ``(nt, 3)``
            Reference pose of C (m, m, rad).
        q_rd : ndarray, shape ``(nt, 2)``
            Joint reference (rad).
        """
        b = self.q_vd.shape[0]
        return self.q_vd[i if b > 1 else 0], self.q_rd[i if self.q_rd.shape[0] > 1 else 0]

    def to_pandas(self):  # -> pandas.DataFrame
        """Return the series as a long table, one row per (sample, time).

        Returns
        -------
        pandas.DataFrame
            Columns ``sample``, ``label``, ``t``, the state (:data:`STATE_LABELS`), the
            reference (``x_r``, ``y_r``, ``phi_r``, ``theta1_d``, ``theta2_d``), ``e_x``,
            ``e_y``, the torques (:data:`TORQUE_LABELS`), the controller's signals (their
            labels, prefixed with the signal name on a clash) and state; SI units.
        """
        import pandas as pd

        nb, nt = self.nbatch, self.t.size
        cols: dict[str, FloatArray] = {
            "sample": np.repeat(np.arange(nb), nt),
            "label": np.repeat(np.asarray(self.labels or [str(i) for i in range(nb)], dtype=object), nt),
            "t": np.tile(self.t, nb),
        }
        for i, name in enumerate(STATE_LABELS):
            cols[name] = self.x[..., i].ravel()
        q_vd = np.broadcast_to(self.q_vd, (nb, nt, 3))
        q_rd = np.broadcast_to(self.q_rd, (nb, nt, 2))
        for i, name in enumerate(("x_r", "y_r", "phi_r")):
            cols[name] = q_vd[..., i].ravel()
        for i, name in enumerate(("theta1_d", "theta2_d")):
            cols[name] = q_rd[..., i].ravel()
        cols["e_x"] = (q_vd[..., 0] - self.x[..., 0]).ravel()
        cols["e_y"] = (q_vd[..., 1] - self.x[..., 1]).ravel()
        for i, name in enumerate(TORQUE_LABELS):
            cols[name] = self.tau[..., i].ravel()
        for spec in self.signal_specs:
            arr = self.signals[spec.name]
            for j, lab in enumerate(spec.labels):
                key = lab if lab not in cols else f"{spec.name}_{lab}"
                cols[key] = arr[..., j].ravel()
        for j, lab in enumerate(self.state_labels):
            cols[lab] = self.controller_state[..., j].ravel()
        return pd.DataFrame(cols)

    def to_csv(self, path) -> None:
        """Write :meth:`to_pandas` to ``path`` (CSV), atomically.

        Parameters
        ----------
        path : str or os.PathLike
            The CSV file.
        """
        from mobman.io import atomic_path

        with atomic_path(path) as tmp:
            self.to_pandas().to_csv(tmp, index=False)

    def plot(self, path, sample: int = 0, *, title: str | None = None):
        """Draw the paper's panels (Figs. 2-4 layout) for one sample into ``path`` (PNG).

        Drawn by :mod:`mobman.reporting.figures`, which registers itself as the plotter
        (the simulation layer does not import the reporting layer).

        Parameters
        ----------
        path : str or os.PathLike
            The PNG file.
        sample : int, optional
            Sample index in ``[-nbatch, nbatch)``; default 0.
        title : str, optional
            Figure title.

        Returns
        -------
        object
            What the plotter returns.

        Raises
        ------
        MobmanInputError
            ``sample`` not an integer in range, a result recorded with
            ``record="metrics"``, or no plotter registered.
        """
        if isinstance(sample, (bool, np.bool_)) or not isinstance(sample, (int, np.integer)) \
                or not -self.nbatch <= sample < self.nbatch:
            raise MobmanInputError(f"sample must be an integer in [0, {self.nbatch}), got {sample!r}")
        if self.t.size == 0:
            raise MobmanInputError("plot needs recorded time series; this result was run with record='metrics'")
        if _PLOTTER is None:  # pragma: no cover  (``import mobman`` registers it)
            raise MobmanInputError("no plotter registered: import mobman (mobman.reporting.figures registers it)")
        return _PLOTTER(self, path, int(sample) % self.nbatch, title)

    def select(self, index: int | list[int]) -> SimulationResult:
        """Return some samples as a new result.

        Parameters
        ----------
        index : int or list of int
            Sample indices.

        Returns
        -------
        SimulationResult
            A batch of ``len(index)`` (1 for an int); shared references stay shared.

        Raises
        ------
        MobmanInputError
            A string or a bool, or an index that is not an integer in ``[-nbatch, nbatch)``.
        """
        if isinstance(index, (str, bytes, bool, np.bool_)):
            raise MobmanInputError(f"index must be sample numbers in [0, {self.nbatch}), got {index!r}")
        idx = [index] if isinstance(index, (int, np.integer)) else list(index)
        for i in idx:
            if isinstance(i, (bool, np.bool_)) or not isinstance(i, (int, np.integer)) or not -self.nbatch <= i < self.nbatch:
                raise MobmanInputError(f"index must be in [0, {self.nbatch}), got {i}")
        kw = {f: getattr(self, f) for f in self.__dataclass_fields__}
        for name in ("x", "tau", "controller_state", "success", "failed_at_s", "failure", "last_state"):
            kw[name] = getattr(self, name)[idx]
        for name in ("q_vd", "nu_r", "q_rd"):
            arr = getattr(self, name)
            kw[name] = arr[idx] if arr.shape[0] > 1 else arr
        kw["signals"] = {k: v[idx] for k, v in self.signals.items()}
        kw["metrics"] = {k: v[idx] for k, v in self.metrics.items()}
        kw["message"] = [self.message[i] for i in idx]
        kw["labels"] = [self.labels[i] for i in idx] if self.labels else [str(i) for i in idx]
        return SimulationResult(**kw)

    def summary(self) -> list[str]:
        """Return one line per sample: ``"<label>: ok"`` or when and why it failed.

        Returns
        -------
        list of str
            The lines.
        """
        out = []
        for i in range(self.nbatch):
            label = self.labels[i] if self.labels else str(i)
            out.append(f"{label}: " + ("ok" if self.success[i] else f"FAILED at {self.failed_at_s[i]:.3f} s: {self.message[i]}"))
        return out


_PLOTTER: Callable | None = None


def register_plotter(fn: Callable) -> None:
    """Set the function behind :meth:`SimulationResult.plot`.

    Parameters
    ----------
    fn : callable
        ``fn(result, path, sample, title)``.
    """
    global _PLOTTER
    _PLOTTER = fn


def _as_batch_state(x0: FloatArray) -> FloatArray:
    if isinstance(x0, (str, bytes)) or x0 is None:
        raise MobmanInputError(f"x0 must be an array of shape (9,) or (nbatch, 9), got {x0!r}")
    if np.asarray(x0).dtype == bool:
        raise MobmanInputError("x0 must be numbers (the canonical state), got booleans")
    try:
        x0 = np.array(x0, dtype=float)
    except (TypeError, ValueError):
        raise MobmanInputError(f"x0 must be an array of numbers of shape (9,) or (nbatch, 9), got {x0!r}") from None
    if x0.ndim == 1:
        x0 = x0[None, :]
    if x0.ndim != 2 or x0.shape[1] != 9:
        raise MobmanInputError(f"x0 must have shape (9,) or (nbatch, 9), got {x0.shape}")
    if x0.shape[0] == 0:
        raise MobmanInputError("x0 must hold at least one sample, got shape (0, 9)")
    if not np.all(np.isfinite(x0)):
        raise MobmanInputError("x0 must be finite")
    return x0


def initial_state(q0, nu0=(0.0, 0.0), qr_dot0=(0.0, 0.0)) -> FloatArray:
    """Return the canonical state from its three parts.

    Parameters
    ----------
    q0 : array_like, shape ``(5,)``
        ``[x, y, phi, theta1, theta2]`` (m, m, rad, rad, rad).
    nu0 : array_like, shape ``(2,)``, optional
        ``[v, omega]`` (m/s, rad/s); default zeros.
    qr_dot0 : array_like, shape ``(2,)``, optional
        Joint rates (rad/s); default zeros.

    Returns
    -------
    ndarray, shape ``(9,)``
        ``[x, y, phi, theta1, theta2, v, omega, theta1_dot, theta2_dot]``.

    Raises
    ------
    MobmanInputError
        A part that is not numbers of its shape.
    """
    parts = []
    for name, v, n in (("q0", q0, 5), ("nu0", nu0, 2), ("qr_dot0", qr_dot0, 2)):
        try:
            a = np.asarray(v, dtype=float)
        except (TypeError, ValueError):
            raise MobmanInputError(f"{name} must be {n} numbers, got {v!r}") from None
        if a.shape != (n,):
            raise MobmanInputError(f"{name} must have shape ({n},), got {a.shape}")
        parts.append(a)
    return np.concatenate(parts)


def _record_every(record) -> int:
    """0 for metrics only, else the decimation N (1 = full)."""
    if record == "full":
        return 1
    if record == "metrics":
        return 0
    if isinstance(record, (int, np.integer)) and not isinstance(record, (bool, np.bool_)) and record >= 1:
        return int(record)
    raise MobmanInputError(f"record must be 'full', 'metrics' or a whole number of control steps >= 1, got {record!r}")


def _batch_sizes(plant, controller, reference) -> dict[str, int]:
    """Batch sizes of the per-sample fields of the closed loop's parts."""
    from mobman.params import PARAMETER_FIELDS

    sizes: dict[str, int] = {}

    def note(where: str, value) -> None:
        if np.ndim(value):
            sizes.setdefault(where, int(np.shape(value)[0]))

    sched = getattr(plant, "params", None)
    if sched is not None and hasattr(sched, "base"):
        for f in PARAMETER_FIELDS:
            note(f"plant.params.{f}", getattr(sched.base, f))
        for f, sin in sched.varying.items():
            for k in ("mean", "amplitude", "omega", "phase"):
                note(f"plant.params.varying.{f}.{k}", getattr(sin, k))
        for f, fl in sched.floors.items():
            note(f"plant.params.floors.{f}", fl)
    dist = getattr(plant, "disturbance", None)
    nbd = getattr(dist, "nbatch", None)
    if isinstance(nbd, int):
        sizes["plant.disturbance"] = nbd
    nbr = reference.nbatch
    if nbr is not None:
        sizes["reference"] = nbr
    nbg = getattr(controller.gains, "nbatch", None)
    if isinstance(nbg, int):
        sizes["controller.gains"] = nbg
    for f in PARAMETER_FIELDS:
        note(f"controller.nominal.{f}", getattr(controller.nominal, f))
    if controller.initial.ndim == 2:
        sizes["controller.initial"] = controller.initial.shape[0]
    return sizes


def _physical_memory() -> int:
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):  # pragma: no cover
        return 8 * 2**30


def _bytes(n: float) -> str:
    for unit, size in (("PiB", 2**50), ("TiB", 2**40), ("GiB", 2**30), ("MiB", 2**20)):
        if n >= size:
            return f"{n / size:.3g} {unit}"
    return f"{n:.0f} bytes"


def check_run_size(nbatch: int, nsteps: int, substeps: int, width: int, every: int) -> None:
    """Refuse a run whose plant step count or recording memory is absurd, before allocating.

    Parameters
    ----------
    nbatch : int
        Samples.
    nsteps : int
        Control steps.
    substeps : int
        Plant integration steps per control step.
    width : int
        Recorded values per sample and instant.
    every : int
        Decimation of the recording (0: metrics only).

    Raises
    ------
    MobmanInputError
        More than :data:`MAX_PLANT_STEPS` integration steps per sample, or a recording
        larger than :data:`MAX_MEMORY_FRACTION` of the physical memory; the message gives
        the count or the memory needed.
    """
    plant_steps = nsteps * substeps
    nrec = (nsteps // every + 1) if every else 0
    need = nbatch * nrec * width * 8
    if plant_steps > MAX_PLANT_STEPS:
        full = nbatch * (nsteps + 1) * width * 8
        raise MobmanInputError(
            f"horizon / plant step: {nsteps:.3g} control steps, {plant_steps:.3g} integration steps per sample "
            f"exceed the limit {MAX_PLANT_STEPS:.0e} (a full recording would need {_bytes(full)}); "
            "horizon or dt_s out of range?"
        )
    avail = _physical_memory()
    if need > MAX_MEMORY_FRACTION * avail:
        raise MobmanInputError(
            f"recording {nbatch} samples x {nrec} instants x {width} values needs {need / 2**30:.3g} GiB, more than "
            f"half of this machine's {avail / 2**30:.3g} GiB; use record='metrics' or a decimation (record=N)"
        )


def simulate(
    plant: Plant,
    controller: Controller,
    reference: Reference,
    x0: FloatArray,
    *,
    horizon: float = 20.0,
    control_period: float = 0.01,
    mode: str = "zoh",
    record: str | int = "full",
    metrics_window_s: float = 5.0,
    backend: str = "auto",
    threads: int | None = None,
    labels: list[str] | None = None,
    progress: Callable[[int, int], None] | None = None,
    observer: Callable[[int, float, FloatArray], None] | None = None,
) -> SimulationResult:
    """Simulate the closed loop for ``horizon`` seconds.

    The loop of the module docstring. Per-sample parts (parameters, disturbances,
    reference, gains, initial state) must have batch size 1 (shared) or ``nbatch``.
    Every argument is checked before any work.

    Parameters
    ----------
    plant : Plant
        The plant (:func:`mobman.plants.make_plant`).
    controller : Controller
        The controller (:func:`mobman.registry.make_controller`).
    reference : Reference
        Platform and arm references.
    x0 : array_like, shape ``(9,)`` or ``(nbatch, 9)``
        Canonical initial state ``[x, y, phi, theta1, theta2, v, omega, theta1_dot,
        theta2_dot]`` (m, m, rad, rad, rad, m/s, rad/s, rad/s, rad/s).
    horizon : float, optional
        Simulated time (s), a whole number of control periods; default 20.
    control_period : float, optional
        The zero-order-hold period (``mode="zoh"``, the paper's 0.01 s) or the logging
        period (``mode="continuous"``) (s); a whole multiple of the plant step.
    mode : {"zoh", "continuous"}, optional
        ``"zoh"`` (default): sampled controller; ``"continuous"``: the controller at every
        RK4 stage of an ODE plant.
    record : {"full", "metrics"} or int, optional
        ``"full"`` (every control instant, default), ``N`` >= 1 (every N-th instant and
        the last) or ``"metrics"`` (no time series).
    metrics_window_s : float, optional
        Steady-state window of the in-loop metrics (s); default 5.
    backend : {"auto", "numpy", "numba"}, optional
        ``"numpy"`` (the reference implementation), ``"numba"`` (compiled, extra
        ``mobman[fast]``) or ``"auto"`` (numba when installed and the plant and
        controller have a compiled form, otherwise NumPy with a one-line note; the
        environment variable ``MOBMAN_BACKEND=numpy|numba`` pins what ``auto`` means).
    threads : int, optional
        Numba threads.
    labels : list of str, optional
        One label per sample.
    progress : callable, optional
        ``progress(done, total)`` during the NumPy loop.
    observer : callable, optional
        ``observer(k, t_k, X_k)`` with the plant-internal state at every control instant
        (NumPy path only; e.g. to record MuJoCo's wheel slip); it must not modify ``X_k``.

    Returns
    -------
    SimulationResult
        Series, per-sample outcomes (``success``, ``failed_at_s``, ``message``) and metrics.

    Raises
    ------
    MobmanInputError
        Plant and controller swapped or of the wrong type, a reference that is not a
        :class:`~mobman.references.Reference`, an unknown mode, backend or record, a
        period, horizon or window that is not a positive number, a horizon that is not
        a whole number of periods or a period not a whole number of plant steps, a bad
        ``x0``, labels of another length, parts of another batch size, ``"continuous"``
        with a plant that is not an ODE plant, ``backend="numba"`` where the compiled
        path cannot run, or an absurd run size (:func:`check_run_size`).
    """
    # -- validation, before any work -------------------------------------------------
    if isinstance(plant, Controller) and not isinstance(controller, Controller):
        raise MobmanInputError("plant and controller are swapped: simulate(plant, controller, reference, x0, ...)")
    if not isinstance(plant, Plant):
        raise MobmanInputError(f"plant must be a plant (mobman.make_plant(...)), got {type(plant).__name__}")
    if not isinstance(controller, Controller):
        raise MobmanInputError(f"controller must be a Controller (mobman.make_controller(...)), got {type(controller).__name__}")
    if not isinstance(reference, Reference):
        raise MobmanInputError(f"reference must be a mobman.Reference, got {type(reference).__name__}")
    if mode not in ("zoh", "continuous"):
        raise MobmanInputError(f"mode must be 'zoh' or 'continuous', got {mode!r}")
    if backend not in BACKENDS:
        raise MobmanInputError(f"backend must be one of {list(BACKENDS)}, got {backend!r}")
    for name, value in (("control_period", control_period), ("horizon", horizon), ("metrics_window_s", metrics_window_s)):
        if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.floating, np.integer)):
            raise MobmanInputError(f"{name} must be a number of seconds, got {value!r}")
        if not (math.isfinite(value) and value > 0):
            raise MobmanInputError(f"{name} must be > 0 s, got {value}")
    every = _record_every(record)
    nsteps = check_substeps(horizon, control_period, name="control period")
    x0 = _as_batch_state(x0)
    nb = x0.shape[0]
    if labels is not None and len(labels) != nb:
        raise MobmanInputError(f"labels must have {nb} entries, got {len(labels)}")
    for where, size in _batch_sizes(plant, controller, reference).items():
        if size not in (1, nb):
            raise MobmanInputError(f"{where} has batch size {size}, x0 has {nb}; expected 1 or {nb}")
    if getattr(controller.gains, "tracking", "printed") == "axle":
        d_ref = np.asarray(reference.platform.d, dtype=float)
        d_nom = np.asarray(controller.nominal.d, dtype=float)
        if not np.allclose(d_ref, d_nom):  # the axle error dynamics need the virtual robot's d
            raise MobmanInputError(
                f"reference.platform.d must equal the controller's nominal d = {d_nom.tolist()} m for "
                f"tracking='axle' (a virtual robot's trajectory), got {d_ref.tolist()}"
            )
    dt = getattr(plant, "dt", control_period)
    if mode == "continuous":
        if not isinstance(plant, ReducedODEPlant):
            raise MobmanInputError(f"mode='continuous' needs an ODE plant, got {getattr(plant, 'name', plant)!r}")
    substeps = check_substeps(control_period, dt) if isinstance(plant, ReducedODEPlant) else 1
    width = 9 + 4 + sum(sp.size for sp in controller.signals) + controller.state_size
    check_run_size(nb, nsteps, substeps, width, every)

    # -- backend -----------------------------------------------------------------------
    chosen = "numpy"
    note = ""
    if backend == "auto" and os.environ.get("MOBMAN_BACKEND") in ("numpy", "numba"):
        backend = os.environ["MOBMAN_BACKEND"]  # pin the backend for a whole process
    if backend != "numpy":
        reason = _kernel_reason(plant, controller, reference, mode)
        if observer is not None:
            reason = reason or "an observer needs the NumPy path"
        if reason is None:
            chosen = "numba"
        elif backend == "numba":
            raise MobmanInputError(f"backend='numba' cannot run this loop: {reason}")
        else:
            _note_fallback(reason)
            note = reason
    t = np.arange(nsteps + 1) * control_period
    if chosen == "numba":
        from mobman import kernel

        raw = kernel.run(plant, controller, reference, x0, nsteps=nsteps, control_period=control_period,
                         record=every, metrics_window_s=metrics_window_s, threads=threads)
        if progress is not None:
            progress(nsteps, nsteps)
    else:
        raw = _run_numpy(plant, controller, reference, x0, t, nsteps, control_period, mode, every,
                         metrics_window_s, progress, observer)
    res = _result(raw, plant, controller, reference, t, every, labels, control_period, mode, chosen, horizon)
    res.backend_note = note
    return res


_NOTED: set[str] = set()


def _kernel_reason(plant, controller, reference, mode) -> str | None:
    """Why the compiled path cannot run this loop (``None``: it can)."""
    try:
        from mobman import kernel
    except ImportError as exc:  # the kernel package itself failed to import
        return f"the compiled backend did not import ({exc})"
    if not kernel.available():
        return "numba is not installed (pip install 'mobman[fast]')"
    return kernel.unsupported_reason(plant, controller, reference, mode)


#: Worker processes of a pool set this: their notes travel back in ``backend_note`` and the
#: parent prints them once (not once per worker).
QUIET_NOTES = False


def _note_fallback(reason: str) -> None:
    """One line on stderr, once per reason and process, when ``auto`` takes the NumPy path."""
    if reason not in _NOTED and not QUIET_NOTES:
        _NOTED.add(reason)
        import sys

        sys.stderr.write(f"mobman: note: using the NumPy path ({reason})\n")


def _rec_index(nsteps: int, every: int) -> npt.NDArray[np.intp]:
    if every == 0:
        return np.zeros(0, dtype=np.intp)
    idx = np.arange(0, nsteps + 1, every)
    if idx[-1] != nsteps:
        idx = np.append(idx, nsteps)
    return idx


def _run_numpy(plant, controller, reference, x0, t, nsteps, period, mode, every, window_s, progress, observer) -> dict:
    """The reference implementation of the loop; returns the raw arrays of a run."""
    nb = x0.shape[0]
    ns = controller.state_size
    specs = controller.signals
    rec_idx = _rec_index(nsteps, every)
    slot = np.full(nsteps + 1, -1, dtype=np.intp)
    slot[rec_idx] = np.arange(rec_idx.size)
    nrec = rec_idx.size
    # np.empty: only a failed sample's tail is written with NaN, at the end
    xs = np.empty((nb, nrec, 9))
    taus = np.empty((nb, nrec, 4))
    sig = {sp.name: np.empty((nb, nrec, sp.size)) for sp in specs}
    cst = np.empty((nb, nrec, ns))
    filled = np.zeros(nb, dtype=np.intp)  # recorded rows per sample
    table = reference.table(t)
    acc = MetricsAccumulator(nb, t, window_s, ns)

    X = plant.initial_state(x0)
    c = controller.initial_state(nb)
    if observer is not None:
        observer(0, 0.0, X)
    active = np.ones(nb, dtype=bool)
    report_all = StepReport.ok(nb)
    last_state = x0.copy()

    def record(k: int, x: FloatArray, out, c_now: FloatArray, ref_k) -> None:
        if k == 0:
            _check_output(controller, out, nb)
        acc.update(k, x, ref_k, out.tau, c_now, active)
        j = slot[k]
        if j < 0:
            return
        a = slice(None) if active.all() else active
        xs[a, j] = x[a]
        taus[a, j] = out.tau[a]
        for sp in specs:
            sig[sp.name][a, j] = out.signals[sp.name][a]
        cst[a, j] = c_now[a]
        filled[a] = j + 1

    def absorb(report: StepReport, X_now: FloatArray) -> None:
        newly = active & (report.code != Failure.OK)
        if np.any(newly):  # the plant kept each failed sample's last good sub-step state
            last_state[newly] = plant.measure(X_now)[newly]
            report_all.code[newly] = report.code[newly]
            report_all.time[newly] = report.time[newly]
            report_all.info[newly] = report.info[newly]
            for i in np.flatnonzero(newly):
                report_all.detail[i] = report.detail[i]
            active[newly] = False

    with np.errstate(over="ignore", invalid="ignore"):
        for k in range(nsteps):
            tk = t[k]
            x = plant.measure(X)
            ref_k = table.sample(k)
            if mode == "zoh":
                out, c_next = controller.step(tk, x, ref_k, c, period)
                record(k, x, out, c, ref_k)
                X, report = plant.advance(tk, X, out.tau, period, active)
            else:
                out = controller(tk, x, ref_k, c)
                record(k, x, out, c, ref_k)
                X, c_next, report = _advance_continuous(plant, controller, reference, tk, X, c, period, active)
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
        if active.any():
            ref_k = table.sample(nsteps)
            out = controller(t[-1], x, ref_k, c)
            record(nsteps, x, out, c, ref_k)
    for i in np.flatnonzero(filled < nrec):  # NaN from the first instant a sample did not reach
        for arr in (xs, taus, cst, *sig.values()):
            arr[i, filled[i]:] = np.nan
    return {
        "x": xs, "tau": taus, "signals": sig, "controller_state": cst, "rec_index": rec_idx,
        "code": report_all.code, "fail_time": report_all.time, "fail_info": report_all.info,
        "detail": report_all.detail, "last_state": last_state, "metrics": acc.result(),
    }


def _check_output(controller: Controller, out, nb: int) -> None:
    """The first output of a controller against what it declares (one clear error)."""
    name = controller.name
    tau = getattr(out, "tau", None)
    if tau is None or np.shape(tau) != (nb, 4):
        raise MobmanInputError(f"controller {name!r} must return tau of shape ({nb}, 4), got {np.shape(tau)}")
    for sp in controller.signals:
        if sp.name not in out.signals:
            raise MobmanInputError(
                f"controller {name!r} declares signal {sp.name!r} but did not return it (returned {sorted(out.signals)})"
            )
        if np.shape(out.signals[sp.name]) != (nb, sp.size):
            raise MobmanInputError(
                f"controller {name!r}: signal {sp.name!r} must have shape ({nb}, {sp.size}), got {np.shape(out.signals[sp.name])}"
            )
    if np.shape(out.state_dot) != (nb, controller.state_size):
        raise MobmanInputError(
            f"controller {name!r}: state_dot must have shape ({nb}, {controller.state_size}), got {np.shape(out.state_dot)}"
        )


class MetricsAccumulator:
    """The metrics of :mod:`mobman.metrics` accumulated one control instant at a time.

    Memory does not grow with the horizon (the oracle: ``summary_metrics`` of a full
    recording, ``tests/test_recording.py``). ``update(k, x, ref_k, tau, c, active)`` at
    every control instant ``k = 0..N`` (the row a full recording would hold); samples not
    ``active`` are skipped (their series are NaN).

    Parameters
    ----------
    nb : int
        Batch size.
    t : ndarray, shape ``(N + 1,)``
        All control instants (s).
    window_s : float
        Steady-state window (s).
    ns : int
        Size of the controller state.
    """

    def __init__(self, nb: int, t: FloatArray, window_s: float, ns: int) -> None:
        self.N = t.size - 1
        self.in_window = t >= t[-1] - window_s - 1e-12
        self.k0_state = int(np.searchsorted(t, t[-1] - THETA_CHANGE_WINDOW_S - 1e-12))
        z = lambda: np.zeros(nb)  # noqa: E731
        self.n_all, self.n_win = z(), z()
        self.sum_xy, self.sum_head, self.sum_l1, self.sum_l2 = z(), z(), z(), z()
        self.max_xy = np.full(nb, np.nan)
        self.w_xy, self.w_head, self.w_l1, self.w_l2 = z(), z(), z(), z()
        self.w_max_xy = np.full(nb, np.nan)
        self.n_tau, self.sum_tw, self.sum_ta, self.tv_w, self.tv_a = z(), z(), z(), z(), z()
        self.prev_tau = np.full((nb, 4), np.nan)
        self.c_k0 = np.full((nb, ns), np.nan)
        self.c_last = np.full((nb, ns), np.nan)
        self.c_final = np.full((nb, ns), np.nan)

    def update(self, k: int, x: FloatArray, ref_k, tau: FloatArray, c: FloatArray, active) -> None:
        """Add control instant ``k``.

        Parameters
        ----------
        k : int
            Index of the instant, ``0..N``.
        x : ndarray, shape ``(nbatch, 9)``
            Canonical state at ``t_k``.
        ref_k : tuple of (PlatformReferenceSample, ArmReferenceSample)
            The reference at ``t_k``.
        tau : ndarray, shape ``(nbatch, 4)``
            Torques computed at ``t_k`` (N m); the one at ``k = N`` is not applied and
            not counted.
        c : ndarray, shape ``(nbatch, ns)``
            Controller state used at ``t_k``.
        active : ndarray of bool, shape ``(nbatch,)``
            Samples still running.
        """
        a = slice(None) if active.all() else active
        rp, ra = ref_k
        q_vd = np.broadcast_to(rp.q_vd, x[:, :3].shape)
        q_rd = np.broadcast_to(ra.q_rd, x[:, 3:5].shape)
        dxy = np.hypot(q_vd[:, 0] - x[:, 0], q_vd[:, 1] - x[:, 1])
        head = wrap_angle(q_vd[:, 2] - x[:, 2])
        l1 = q_rd[:, 0] - x[:, 3]
        l2 = q_rd[:, 1] - x[:, 4]
        self.n_all[a] += 1
        self.sum_xy[a] += dxy[a] ** 2
        self.sum_head[a] += head[a] ** 2
        self.sum_l1[a] += l1[a] ** 2
        self.sum_l2[a] += l2[a] ** 2
        self.max_xy[a] = np.fmax(self.max_xy[a], dxy[a])
        if self.in_window[k]:
            self.n_win[a] += 1
            self.w_xy[a] += dxy[a] ** 2
            self.w_head[a] += head[a] ** 2
            self.w_l1[a] += l1[a] ** 2
            self.w_l2[a] += l2[a] ** 2
            self.w_max_xy[a] = np.fmax(self.w_max_xy[a], dxy[a])
        if k < self.N:  # applied torques only
            ta = tau[a]
            self.n_tau[a] += 1
            self.sum_tw[a] += ta[:, 0] ** 2 + ta[:, 1] ** 2
            self.sum_ta[a] += ta[:, 2] ** 2 + ta[:, 3] ** 2
            if k > 0:
                dtau = np.abs(ta - self.prev_tau[a])
                self.tv_w[a] += np.nan_to_num(dtau[:, 0]) + np.nan_to_num(dtau[:, 1])
                self.tv_a[a] += np.nan_to_num(dtau[:, 2]) + np.nan_to_num(dtau[:, 3])
            self.prev_tau[a] = ta
        if k == self.k0_state:
            self.c_k0[a] = c[a]
        if k == self.N:
            self.c_final[a] = c[a]
        self.c_last[a] = c[a]

    def result(self) -> dict[str, FloatArray]:
        """Return the accumulated metrics.

        Returns
        -------
        metrics : dict of str to ndarray, shape ``(nbatch,)``
            The metrics of :data:`mobman.metrics.METRIC_UNITS` (the ``ss_*`` ones NaN for
            a sample that did not complete the window).
        c_last : ndarray, shape ``(nbatch, ns)``
            The last controller state each sample reached.
        """
        with np.errstate(invalid="ignore", divide="ignore"):
            done = self.n_win == self.in_window.sum()  # completed the window (did not fail)
            rms = lambda s, n: np.where(n > 0, np.sqrt(s / np.where(n > 0, n, 1)), np.nan)  # noqa: E731
            win = lambda s: np.where(done, np.sqrt(s / np.maximum(self.n_win, 1)), np.nan)  # noqa: E731
            out = {
                "ss_xy_rms_m": win(self.w_xy),
                "ss_xy_max_m": np.where(done, self.w_max_xy, np.nan),
                "ss_heading_rms_rad": win(self.w_head),
                "ss_link1_rms_rad": win(self.w_l1),
                "ss_link2_rms_rad": win(self.w_l2),
                "rms_xy_m": rms(self.sum_xy, self.n_all),
                "max_xy_m": self.max_xy,
                "rms_heading_rad": rms(self.sum_head, self.n_all),
                "rms_link1_rad": rms(self.sum_l1, self.n_all),
                "rms_link2_rad": rms(self.sum_l2, self.n_all),
                "rms_torque_wheels_Nm": rms(self.sum_tw, self.n_tau),
                "rms_torque_arm_Nm": rms(self.sum_ta, self.n_tau),
                "tv_torque_wheels": self.tv_w,
                "tv_torque_arm": self.tv_a,
            }
            ns = self.c_final.shape[1]
            out["state_change_last2s"] = (np.linalg.norm(self.c_final - self.c_k0, axis=1) if ns
                                          else np.full(self.c_final.shape[0], np.nan))
        return out, self.c_last


def _result(raw: dict, plant, controller, reference, t, every, labels, period, mode, backend, horizon) -> SimulationResult:
    rec = raw["rec_index"]
    t_rec = t[rec]
    ref = raw.get("reference")  # the compiled path returns the tabulated reference it used
    table = (ReferenceTable(t_rec, ref["q_vd"], ref["nu_r"], ref["nu_r_dot"], ref["q_rd"], ref["q_rd_dot"],
                            ref["q_rd_ddot"]) if ref is not None else reference.table(t_rec))
    code = np.asarray(raw["code"], dtype=np.int8)
    checks = getattr(plant, "checks", None) or ODEChecks()
    detail = raw.get("detail") or [""] * code.size
    message = [
        (detail[i] or failure_message(int(code[i]), float(raw["fail_time"][i]), raw["fail_info"][i], checks))
        if code[i] != Failure.OK else ""
        for i in range(code.size)
    ]
    metrics, c_last = raw["metrics"]
    metrics = dict(metrics)
    for j, lab in enumerate(controller.state_labels):
        metrics[f"final_{lab}"] = c_last[:, j]
    failed_at = np.where(code != Failure.OK, raw["fail_time"], np.nan)
    return SimulationResult(
        t=t_rec, x=raw["x"], tau=raw["tau"], signals=raw["signals"], controller_state=raw["controller_state"],
        q_vd=table.q_vd, nu_r=table.nu_r, q_rd=table.q_rd, success=code == Failure.OK, failed_at_s=failed_at,
        failure=code, message=message, last_state=raw["last_state"], metrics=metrics, controller=controller.name,
        plant=getattr(plant, "name", type(plant).__name__), labels=list(labels or []), control_period=period,
        mode=mode, signal_specs=tuple(controller.signals), state_labels=tuple(controller.state_labels),
        backend=backend, horizon=float(t[-1]),
    )


def _advance_continuous(plant: ReducedODEPlant, controller: Controller, reference: Reference,
                        t0: float, X: FloatArray, c: FloatArray, period: float, active) -> tuple:
    """RK4 on the augmented state ``[x, c]`` with the controller evaluated at every stage."""
    n = check_substeps(period, plant.dt)
    h = period / n
    report = StepReport.ok(X.shape[0])
    ns = c.shape[1]
    xa = np.concatenate([X, c], axis=1)
    cache: dict = {}

    def f(tt: float, za: FloatArray) -> FloatArray:
        xx, cc = za[:, :9], za[:, 9:]
        out = controller(tt, xx, reference(tt), cc)
        return np.concatenate([plant.derivative(tt, xx, out.tau, report, cache), out.state_dot], axis=1)

    for i in range(n):
        za_new = rk4_step(f, t0 + i * h, xa, h)
        check_state(za_new[:, :9], t0 + (i + 1) * h, report, plant.checks)
        ok = active & (report.code == Failure.OK)
        xa[ok] = za_new[ok]
        if not np.any(ok):
            break
    return xa[:, :9], xa[:, 9:9 + ns], report
