"""Compiled closed loop (numba): the whole step loop of :func:`mobman.simulation.simulate`
(``mode="zoh"``) in one compiled kernel per (controller, plant) pair, no Python per step.

Covered: the paper's three controllers (``computed_torque``, ``robust``,
``robust_adaptive``; both ``tracking`` modes, ``sign`` or boundary layer) on the paper
plant and the symbolic rigid-body plant, with per-sample :class:`~mobman.params.ParameterSchedule`
sinusoids and floors, :class:`~mobman.disturbances.SinusoidalDisturbance`,
:class:`~mobman.references.UnicycleReference` (closed forms for lines and circles, the
reference's own table of positions otherwise) and :class:`~mobman.references.SinusoidArmReference`;
recording of every step, every N-th or metrics only (accumulated in the loop).

Design (``shared/conventions/performance.md``): structure of arrays, one row per sample
or one shared row; everything that depends on time only and is shared by the batch
(parameters and the plant's mass-matrix inverse and condition, disturbances,
references) is tabulated once per batch on the stage times and cached with the packed
arrays; the step loop keeps its small vectors in tuples (no allocation, no array view);
the kernel releases the GIL and :func:`run` gives disjoint sample ranges to ``threads``
threads. The compiled code is cached on disk (:mod:`mobman.kernel._build`).

API::

    available() -> bool
    unsupported_reason(plant, controller, reference, mode="zoh") -> str | None
    run(plant, controller, reference, x0, *, nsteps, control_period, record="full",
        metrics_window_s=5.0, threads=None) -> dict

Other compiled controllers and plants register with :func:`register_controller` /
:func:`register_plant` (a module with the scalar functions, see
:class:`~mobman.kernel._build.CompiledController` and ``CompiledPlant``).

Install: ``pip install mobman[fast]`` (numba).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable
from typing import Any

import numpy as np

from mobman.errors import MobmanInputError

try:  # numba is the optional "fast" extra
    import numba  # noqa: F401

    _NUMBA_ERROR: str | None = None
except ImportError as exc:  # pragma: no cover - depends on the environment
    _NUMBA_ERROR = f"numba is not installed ({exc}); install the extra: pip install 'mobman[fast]'"

__all__ = ["available", "register_controller", "register_plant", "run", "unsupported_reason"]

# name -> (matches(controller) -> bool, CompiledController)
_CONTROLLERS: dict[str, tuple[Callable[[Any], bool], Any]] = {}
# name -> (matches(plant) -> bool, CompiledPlant)
_PLANTS: dict[str, tuple[Callable[[Any], bool], Any]] = {}


def available() -> bool:
    """Whether numba can be imported (the compiled path can run at all)."""
    return _NUMBA_ERROR is None


def register_controller(name: str, matches: Callable[[Any], bool], compiled) -> None:
    """Register the compiled form of a controller: ``matches(controller)`` says whether a
    :class:`~mobman.controllers.base.Controller` is the one ``compiled`` implements."""
    _CONTROLLERS[name] = (matches, compiled)


def register_plant(name: str, matches: Callable[[Any], bool], compiled) -> None:
    """Register the compiled form of a plant (``matches(plant) -> bool``)."""
    _PLANTS[name] = (matches, compiled)


def _register_builtin() -> None:
    from mobman.kernel import _pack
    from mobman.kernel._build import CompiledController, CompiledPlant

    def law_is(modname: str, fname: str) -> Callable[[Any], bool]:
        def matches(controller) -> bool:
            law = getattr(controller, "law", None)
            return getattr(law, "__module__", None) == modname and getattr(law, "__name__", None) == fname
        return matches

    for name, modname, fname in (
        ("computed_torque", "mobman.controllers.computed_torque", "computed_torque_law"),
        ("robust", "mobman.controllers.robust_adaptive", "robust_law"),
        ("robust_adaptive", "mobman.controllers.robust_adaptive", "robust_adaptive_law"),
    ):
        register_controller(name, law_is(modname, fname), CompiledController(
            name, f"mobman.kernel.{name}", _pack.paper_controller_params, _pack.PAPER_SIGNALS))

    def is_paper(plant) -> bool:
        from mobman import model

        return getattr(plant, "dynamics", None) is model.reduced_dynamics

    def is_symbolic(plant) -> bool:
        dyn = getattr(plant, "dynamics", None)
        func = getattr(dyn, "func", None)
        return getattr(func, "__module__", None) == "mobman.plants.symbolic" and \
            getattr(func, "__name__", None) == "_reduced_dynamics"

    register_plant("paper", is_paper, CompiledPlant("paper", "mobman.kernel.paper_plant", lambda plant: np.zeros(0)))

    def symbolic_aux(plant) -> np.ndarray:
        from mobman.kernel import symbolic_plant

        return symbolic_plant.aux(plant)

    def symbolic_sources() -> str:
        from mobman.kernel import symbolic_plant

        return symbolic_plant.generated_source()

    register_plant("symbolic", is_symbolic,
                   CompiledPlant("symbolic", "mobman.kernel.symbolic_plant", symbolic_aux, symbolic_sources))


_register_builtin()


def _importable(module: str) -> bool:
    import importlib.util

    try:
        return importlib.util.find_spec(module) is not None
    except ImportError:
        return False


def _find(plant, controller):
    ctrl = next((c for m, c in _CONTROLLERS.values() if m(controller) and _importable(c.module)), None)
    pl = next((p for m, p in _PLANTS.values() if m(plant) and _importable(p.module)), None)
    return ctrl, pl


def unsupported_reason(plant, controller, reference, mode: str = "zoh") -> str | None:
    """``None`` when the compiled path covers this closed loop, else why not (one line)."""
    if _NUMBA_ERROR is not None:
        return _NUMBA_ERROR
    if mode != "zoh":
        return f"mode={mode!r} has no compiled form (only the zero-order-hold loop, mode='zoh')"
    from mobman.disturbances import SinusoidalDisturbance
    from mobman.params import ParameterSchedule, Sinusoid
    from mobman.references import SinusoidArmReference, UnicycleReference

    ctrl, pl = _find(plant, controller)
    if pl is None:
        return f"plant {getattr(plant, 'name', type(plant).__name__)!r} has no compiled form"
    if ctrl is None:
        return f"controller {getattr(controller, 'name', type(controller).__name__)!r} has no compiled form"
    if getattr(getattr(controller, "gains", None), "coriolis", False):
        return "the compiled laws do not have the coriolis option"
    params = getattr(plant, "params", None)
    if not isinstance(params, ParameterSchedule) or not all(isinstance(s, Sinusoid) for s in params.varying.values()):
        return "the plant's parameters are not a ParameterSchedule of Sinusoids"
    if not isinstance(getattr(plant, "disturbance", None), SinusoidalDisturbance):
        return f"disturbance {type(getattr(plant, 'disturbance', None)).__name__} has no compiled form"
    plat, arm = getattr(reference, "platform", None), getattr(reference, "arm", None)
    if not isinstance(plat, UnicycleReference) or not isinstance(arm, SinusoidArmReference):
        return "the reference is not a UnicycleReference with a SinusoidArmReference"
    return None


# -------------------------------------------------------------------------------------


from mobman.kernel._pack import IdentityCache

# packed arrays and shared time tables per object (the stage tables of a long run can be
# tens of MB, so only the last few plants and references are kept)
_CTRL_CACHE = IdentityCache(16)
_PLANT_CACHE = IdentityCache(4)
_REF_CACHE = IdentityCache(4)


def _plant_arrays(plant, compiled_plant, module, nb: int, nsteps: int, period: float):
    from mobman.kernel import _pack
    from mobman.plants.base import ODEChecks, check_substeps

    key = (compiled_plant.name, nb, nsteps, period)
    hit = _PLANT_CACHE.get(plant, key)
    if hit is not None:
        return hit
    nsub = check_substeps(period, plant.dt)
    h = period / nsub
    checks = getattr(plant, "checks", None) or ODEChecks()
    sched = _pack.pack_schedule(plant.params, nb)
    paux = np.asarray(compiled_plant.aux(plant), dtype=float)
    paux = np.ascontiguousarray(paux.reshape(1, module.NAUX) if paux.ndim < 2 else paux)
    dist = _pack.pack_disturbance(plant.disturbance, nb)
    shared_p = all(sched[k].shape[0] == 1 for k in ("sbase", "smean", "sfloor")) and paux.shape[0] == 1
    shared_d = dist.shape[0] == 1
    coef_tab = np.zeros((0, 0, 0))
    dist_tab = np.zeros((0, 0, 0))
    if shared_p and _pack.table_fits(nsteps, 3 * nsub, module.NCOEF):
        coef_tab = np.empty((nsteps, 3 * nsub, module.NCOEF))
    if shared_d and _pack.table_fits(nsteps, 3 * nsub, 5):
        dist_tab = np.empty((nsteps, 3 * nsub, 5))
    if coef_tab.shape[0] or dist_tab.shape[0]:
        module.tabulate_stages(nsteps, nsub, period, h, float(checks.max_condition), sched["sbase"], sched["smean"],
                               sched["samp"], sched["somega"], sched["sphase"], sched["svary"], sched["sfloor"],
                               paux, dist, coef_tab, dist_tab)
    out = dict(nsub=nsub, h=h, checks=checks, paux=paux, dist=dist, coef_tab=coef_tab, dist_tab=dist_tab, **sched)
    return _PLANT_CACHE.put(plant, key, out)


def _reference_arrays(reference, module, nb: int, nsteps: int, period: float):
    from mobman.kernel import _pack

    key = (nb, nsteps, period)
    hit = _REF_CACHE.get(reference, key)
    if hit is not None:
        return hit
    t_grid = np.arange(nsteps + 1) * period
    ref = _pack.pack_reference(reference, nb, t_grid)
    rp_tab = np.zeros((0, 7))
    ra_tab = np.zeros((0, 6))
    if ref["rpar"].shape[0] == 1 and ref["rpos"].shape[0] == 1:
        rp_tab = np.empty((nsteps + 1, 7))
    if ref["apar"].shape[0] == 1:
        ra_tab = np.empty((nsteps + 1, 6))
    if rp_tab.shape[0] or ra_tab.shape[0]:
        from mobman.kernel._time import tabulate_references

        tabulate_references(nsteps, period, ref["rpar"], ref["rpos"], ref["apar"], rp_tab, ra_tab)
    out = dict(rp_tab=rp_tab, ra_tab=ra_tab, **ref)
    return _REF_CACHE.put(reference, key, out)


_POOLS: dict[int, Any] = {}


def _launch(kernel, nb: int, args: tuple, threads: int) -> None:
    """``kernel(i0, i1, args)`` over ``0 .. nb`` on ``threads`` threads (the kernel releases
    the GIL); small batches and ``threads == 1`` run on the calling thread."""
    threads = max(1, min(threads, nb))
    if threads == 1:
        kernel(0, nb, args)
        return
    from concurrent.futures import ThreadPoolExecutor

    pool = _POOLS.get(threads)
    if pool is None:
        pool = _POOLS[threads] = ThreadPoolExecutor(max_workers=threads, thread_name_prefix="mobman-kernel")
    nchunk = min(nb, 8 * threads)
    edges = np.linspace(0, nb, nchunk + 1).astype(np.int64)
    futures = [pool.submit(kernel, int(a), int(b), args) for a, b in itertools.pairwise(edges) if b > a]
    for f in futures:
        f.result()


def run(plant, controller, reference, x0, *, nsteps: int, control_period: float, record="full",
        metrics_window_s: float = 5.0, threads: int | None = None) -> dict[str, Any]:
    """Run the closed loop compiled. ``x0 (nbatch, 9)``; ``nsteps`` control steps of
    ``control_period`` (s); ``record``: ``"full"`` (= 1), an int N (every N control steps
    and the last) or ``"metrics"`` (= 0); ``threads``: threads over the batch (default
    ``numba.get_num_threads()``, i.e. ``NUMBA_NUM_THREADS`` / ``numba.set_num_threads``).

    Returns ``x (nb, nrec, 9)``, ``tau (nb, nrec, 4)``, ``signals {name: (nb, nrec, k)}``,
    ``controller_state (nb, nrec, ns)``, ``rec_index (nrec,)``, ``code (nb,) int8``
    (:class:`~mobman.plants.base.Failure`), ``fail_time (nb,)`` (s, NaN if none),
    ``fail_info (nb, 5)`` (singular: eigenvalues lo, hi; non-finite: [0 state | 1 force,
    u0..u3]; diverged: [component, value]), ``last_state (nb, 9)``, ``reference`` (when
    the reference is shared by the batch: ``q_vd``, ``nu_r``, ``nu_r_dot``, ``q_rd``,
    ``q_rd_dot``, ``q_rd_ddot``, each ``(1, nrec, k)``), ``metrics`` =
    ``({name: (nb,)}, c_last (nb, ns))`` (the metrics of :class:`mobman.simulation.MetricsAccumulator`
    and the controller state at the last instant each sample reached).
    """
    reason = unsupported_reason(plant, controller, reference, "zoh")
    if reason is not None:
        raise MobmanInputError(f"the compiled backend cannot run this loop: {reason}")
    import numba

    from mobman.kernel import _pack
    from mobman.kernel._build import load_kernel

    x0 = np.ascontiguousarray(np.asarray(x0, dtype=float).reshape(-1, 9))
    nb = x0.shape[0]
    if not (isinstance(nsteps, (int, np.integer)) and nsteps >= 1):
        raise MobmanInputError(f"nsteps must be an int >= 1, got {nsteps!r}")
    if not (math.isfinite(control_period) and control_period > 0):
        raise MobmanInputError(f"control_period must be > 0 s, got {control_period}")
    nsteps = int(nsteps)
    ctrl_form, plant_form = _find(plant, controller)
    module = load_kernel(ctrl_form, plant_form)

    ckey = (ctrl_form.name, nb)
    cp = _CTRL_CACHE.get(controller, ckey)
    if cp is None:
        cp = _CTRL_CACHE.put(controller, ckey, ctrl_form.pack(controller, nb))
    cpar, c0 = cp
    P = _plant_arrays(plant, plant_form, module, nb, nsteps, float(control_period))
    R = _reference_arrays(reference, module, nb, nsteps, float(control_period))
    rec_index = _pack.record_rows(record, nsteps)
    rec_map = np.full(nsteps + 1, -1, dtype=np.int64)
    rec_map[rec_index] = np.arange(rec_index.size)
    kw, k0 = _pack.window_indices(nsteps, float(control_period), float(metrics_window_s))
    nsig = sum(w for _, w in ctrl_form.signals)
    ns = c0.shape[1]
    nrec = rec_index.size
    X = np.empty((nb, nrec, 9))
    TAU = np.empty((nb, nrec, 4))
    SIG = np.empty((nb, nrec, nsig))
    CS = np.empty((nb, nrec, ns))
    code = np.empty(nb, dtype=np.int8)
    ftime = np.empty(nb)
    finfo = np.empty((nb, 5))
    last = np.empty((nb, 9))
    MET = np.empty((nb, len(_pack.METRIC_NAMES) + ns))
    checks = P["checks"]
    args = (
            nsteps, P["nsub"], float(control_period), P["h"], float(checks.max_condition),
            float(checks.max_speed), float(checks.max_position), nsig,
            x0, c0, cpar,
            P["sbase"], P["smean"], P["samp"], P["somega"], P["sphase"], P["svary"], P["sfloor"], P["paux"],
            P["dist"], R["rpar"], R["rpos"], R["apar"],
            P["coef_tab"], P["dist_tab"], R["rp_tab"], R["ra_tab"],
            rec_map, rec_index, kw, k0,
            X, TAU, SIG, CS, code, ftime, finfo, last, MET,
    )
    _launch(module.kernel, nb, args, int(threads) if threads is not None else numba.get_num_threads())
    signals = {}
    col = 0
    for name, width in ctrl_form.signals:
        signals[name] = SIG[:, :, col:col + width]
        col += width
    metrics = {name: MET[:, j] for j, name in enumerate(_pack.METRIC_NAMES)}
    c_last = MET[:, len(_pack.METRIC_NAMES):]
    out = {
        "x": X, "tau": TAU, "signals": signals, "controller_state": CS, "rec_index": rec_index,
        "code": code, "fail_time": ftime, "fail_info": finfo, "last_state": last, "metrics": (metrics, c_last),
    }
    # the shared reference tables the kernel used, at the recorded instants ((1, nrec, k)),
    # so the caller need not evaluate the reference again
    if R["rp_tab"].shape[0] and R["ra_tab"].shape[0]:
        rp, ra = R["rp_tab"][rec_index], R["ra_tab"][rec_index]
        out["reference"] = {"q_vd": rp[None, :, 0:3], "nu_r": rp[None, :, 3:5], "nu_r_dot": rp[None, :, 5:7],
                            "q_rd": ra[None, :, 0:2], "q_rd_dot": ra[None, :, 2:4], "q_rd_ddot": ra[None, :, 4:6]}
    return out
