"""Parameter, disturbance and initial-state randomisation of an episode.

The syntax is the campaign spec's ``[distributions]`` table (:mod:`mobman.campaign.spec`),
as a dict: target -> distribution::

    {"plant.actual.m0": {"dist": "uniform", "low": 0.9, "high": 1.1, "relative": "factor"},
     "plant.actual.varying.I2.mean": {"dist": "normal", "mean": 1.0, "std": 0.05},
     "disturbance.amplitude.theta2": {"dist": "uniform", "low": 0.0, "high": 2.0},
     "initial.x": {"dist": "uniform", "low": -0.5, "high": 0.5, "relative": "offset"}}

Targets (units those of the scenario): ``plant.actual.<p>`` (a constant Table 1
parameter), ``plant.actual.varying.<p>.{mean,amplitude,omega,phase}``,
``plant.actual.floors.<p>``, ``disturbance.{amplitude,omega,phase,offset}.<ch>``
(``ch`` one of ``x, y, phi, theta1, theta2``), ``initial.<field>`` (``x, y, phi_deg,
theta1, theta2, v, omega, theta1_dot, theta2_dot``). Distributions: ``uniform`` (``low``,
``high``), ``normal`` (``mean``, ``std``), ``truncnormal`` (``mean``, ``std``, ``low``,
``high``), ``loguniform`` (``low``, ``high``); ``relative``: ``absolute`` (default),
``factor`` or ``offset`` of the base scenario's value.

A value is drawn as the campaign's ``random`` design draws it: a unit point ``u`` in
``(0, 1)^d`` mapped through each distribution's inverse CDF, so an episode and a
campaign sample with the same ``u`` see the same plant (tested where
:mod:`mobman.campaign` is installed). For the campaign's other families (steps,
impulses, noise, reference families) pass a :class:`mobman.campaign.spec.CampaignSpec`
to the environment instead.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from mobman.errors import MobmanInputError
from mobman.params import PARAMETER_FIELDS, ParameterSchedule, Sinusoid

FloatArray = npt.NDArray[np.float64]

CHANNELS = ("x", "y", "phi", "theta1", "theta2")
INITIAL_FIELDS = ("x", "y", "phi_deg", "theta1", "theta2", "v", "omega", "theta1_dot", "theta2_dot")
SINUSOID_FIELDS = ("mean", "amplitude", "omega", "phase")
DISTRIBUTIONS = {"uniform": ("low", "high"), "normal": ("mean", "std"),
                 "truncnormal": ("mean", "std", "low", "high"), "loguniform": ("low", "high")}
_EDGE = 1e-12  # unit points are kept inside (0, 1), as the campaign keeps them


@dataclass(frozen=True)
class Dist:
    """One distribution (fields as in the campaign spec).

    Parameters
    ----------
    dist : str
        ``uniform``, ``normal``, ``truncnormal`` or ``loguniform``.
    params : dict of str to float
        ``low``/``high``, ``mean``/``std`` as the distribution takes them.
    relative : str
        ``absolute``, ``factor`` or ``offset`` (of the scenario's value).
    """

    dist: str
    params: dict[str, float]
    relative: str = "absolute"

    def ppf(self, u: float) -> float:
        """Return the inverse CDF at a unit point (before ``relative``).

        Parameters
        ----------
        u : float
            Point in ``(0, 1)``.

        Returns
        -------
        float
            The quantile.
        """
        from scipy import special, stats

        p = self.params
        if self.dist == "uniform":
            return p["low"] + u * (p["high"] - p["low"])
        if self.dist == "normal":
            return p["mean"] + p["std"] * float(special.ndtri(u))
        if self.dist == "truncnormal":
            a, b = (p["low"] - p["mean"]) / p["std"], (p["high"] - p["mean"]) / p["std"]
            v = float(stats.truncnorm.ppf(u, a, b, loc=p["mean"], scale=p["std"]))
            return min(max(v, p["low"]), p["high"])
        lo, hi = math.log(p["low"]), math.log(p["high"])
        return math.exp(lo + u * (hi - lo))


def _parse_dist(target: str, raw: Any) -> Dist:
    where = f"randomize[{target!r}]"
    if not isinstance(raw, Mapping):
        raise MobmanInputError(f"{where} must be a table with 'dist', got {raw!r}")
    raw = dict(raw)
    kind = raw.pop("dist", None)
    if kind not in DISTRIBUTIONS:
        raise MobmanInputError(f"{where}.dist must be one of {list(DISTRIBUTIONS)}, got {kind!r}")
    relative = raw.pop("relative", "absolute")
    if relative not in ("absolute", "factor", "offset"):
        raise MobmanInputError(f"{where}.relative must be 'absolute', 'factor' or 'offset', got {relative!r}")
    about = raw.pop("about", "base")
    if about != "base":
        raise MobmanInputError(f"{where}.about: only 'base' is supported here (a CampaignSpec takes 'nominal'), got {about!r}")
    need = DISTRIBUTIONS[kind]
    unknown = sorted(set(raw) - set(need))
    if unknown:
        raise MobmanInputError(f"{where}: unknown key {unknown[0]!r}; a {kind} distribution takes {list(need)}")
    missing = [k for k in need if k not in raw]
    if missing:
        raise MobmanInputError(f"{where}: a {kind} distribution needs {missing[0]!r}")
    params = {}
    for k in need:
        v = raw[k]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise MobmanInputError(f"{where}.{k} must be a finite number, got {v!r}")
        params[k] = float(v)
    if "std" in params and not params["std"] > 0:
        raise MobmanInputError(f"{where}.std must be > 0, got {params['std']}")
    if "high" in params and not params["high"] > params["low"]:
        raise MobmanInputError(f"{where}: high must be > low, got low = {params['low']}, high = {params['high']}")
    if kind == "loguniform" and not params["low"] > 0:
        raise MobmanInputError(f"{where}.low must be > 0, got {params['low']}")
    return Dist(kind, params, relative)


@dataclass(frozen=True)
class Randomization:
    """Validated ``target -> Dist``, in the order given (the columns of ``u``).

    Parameters
    ----------
    distributions : dict of str to Dist
        Target (dotted path) to its distribution.
    """

    distributions: dict[str, Dist]

    @classmethod
    def parse(cls, spec: Mapping[str, Any], scenario) -> Randomization:
        """Validate a randomisation given as a dict.

        Parameters
        ----------
        spec : dict
            ``{target: {"dist": ..., ...}}`` or ``{"distributions": {...}}``.
        scenario : Scenario
            The scenario the targets refer to.

        Returns
        -------
        Randomization
            The validated randomisation; a bad target or distribution raises
            :class:`~mobman.errors.MobmanInputError` naming it.
        """
        if not isinstance(spec, Mapping):
            raise MobmanInputError(f"randomize must be a dict of target -> distribution, got {type(spec).__name__}")
        if set(spec) == {"distributions"}:
            spec = spec["distributions"]
        out = {}
        for target, raw in spec.items():
            _check_target(str(target), scenario)
            out[str(target)] = _parse_dist(str(target), raw)
        return cls(out)

    @property
    def targets(self) -> tuple[str, ...]:
        """tuple of str: The targets, in order."""
        return tuple(self.distributions)

    def values(self, u: FloatArray, base: Mapping[str, float]) -> dict[str, float]:
        """Return the target values of a unit point.

        Parameters
        ----------
        u : ndarray, shape (d,)
            A point in ``(0, 1)^d``, one coordinate per target.
        base : dict of str to float
            The scenario's value of each target (what ``factor`` and ``offset`` refer to).

        Returns
        -------
        dict of str to float
            Target to sampled value.
        """
        out = {}
        for j, (name, d) in enumerate(self.distributions.items()):
            v = d.ppf(float(np.clip(u[j], _EDGE, 1.0 - _EDGE)))
            if d.relative == "factor":
                v *= base[name]
            elif d.relative == "offset":
                v += base[name]
            out[name] = v
        return out


def _check_target(name: str, scenario) -> None:
    parts = name.split(".")
    sm = scenario.model
    ok = False
    if parts[:2] == ["plant", "actual"]:
        rest = parts[2:]
        if len(rest) == 1 and rest[0] in PARAMETER_FIELDS:
            if rest[0] in sm.plant.actual.varying:
                raise MobmanInputError(f"randomize[{name!r}]: {rest[0]} varies in time in the scenario; "
                                       f"target plant.actual.varying.{rest[0]}.mean instead")
            ok = True
        elif len(rest) == 3 and rest[0] == "varying" and rest[1] in PARAMETER_FIELDS and rest[2] in SINUSOID_FIELDS:
            ok = True
        elif len(rest) == 2 and rest[0] == "floors" and rest[1] in PARAMETER_FIELDS:
            ok = True
    elif parts[0] == "disturbance":
        ok = len(parts) == 3 and parts[1] in ("amplitude", "omega", "phase", "offset") and parts[2] in CHANNELS
    elif parts[0] == "initial":
        ok = len(parts) == 2 and parts[1] in INITIAL_FIELDS
    if not ok:
        raise MobmanInputError(
            f"randomize: unknown target {name!r}; expected plant.actual.<param>, "
            "plant.actual.varying.<param>.<mean|amplitude|omega|phase>, plant.actual.floors.<param>, "
            "disturbance.<amplitude|omega|phase|offset>.<channel> or initial.<field> "
            "(a CampaignSpec covers the other campaign targets)"
        )


def base_values(scenario, variant: str, targets) -> dict[str, float]:
    """Return the scenario's value of each target.

    Parameters
    ----------
    scenario : Scenario
        The scenario.
    variant : str
        Its variant.
    targets : iterable of str
        Targets.

    Returns
    -------
    dict of str to float
        Target to its value in the scenario (``phi_deg`` in degrees).
    """
    sched = scenario.schedule(variant)
    dm = scenario.model.disturbance
    im = scenario.model.initial
    init = dict(zip(INITIAL_FIELDS, list(im.q) + list(im.nu) + list(im.qr_dot)))
    out = {}
    for name in targets:
        parts = name.split(".")
        if parts[0] == "plant" and len(parts) == 3:
            out[name] = float(getattr(sched.base, parts[2]))
        elif parts[0] == "plant" and parts[2] == "varying":
            s = sched.varying.get(parts[3])
            default = {"mean": float(getattr(sched.base, parts[3])), "amplitude": 0.0, "omega": 0.0, "phase": 0.0}
            out[name] = float(getattr(s, parts[4])) if s is not None else default[parts[4]]
        elif parts[0] == "plant":
            out[name] = float(sched.floors.get(parts[3], -math.inf))
        elif parts[0] == "disturbance":
            out[name] = float(getattr(dm, parts[1])[CHANNELS.index(parts[2])])
        else:
            out[name] = float(init[parts[1]])
    return out


def apply(scenario, variant: str, vals: Mapping[str, float]):
    """Return the scenario's plant inputs with sampled values.

    Parameters
    ----------
    scenario : Scenario
        The scenario.
    variant : str
        Its variant.
    vals : dict of str to float
        Target to value (see the module docstring).

    Returns
    -------
    schedule : ParameterSchedule
        Actual parameters.
    disturbance : SinusoidalDisturbance
        The disturbance.
    x0 : ndarray, shape (9,)
        Canonical initial state.
    """
    from mobman.disturbances import SinusoidalDisturbance

    sched = scenario.schedule(variant)
    base = {p: vals.get(f"plant.actual.{p}", getattr(sched.base, p)) for p in PARAMETER_FIELDS}
    varying = dict(sched.varying)
    for k, v in vals.items():
        if k.startswith("plant.actual.varying."):
            p, f = k.split(".")[3:5]
            s = varying.get(p) or Sinusoid(float(getattr(sched.base, p)), 0.0, 0.0, 0.0)
            varying[p] = dataclasses.replace(s, **{f: v})
    floors = dict(sched.floors)
    floors.update({k.split(".")[3]: v for k, v in vals.items() if k.startswith("plant.actual.floors.")})
    schedule = ParameterSchedule(base=dataclasses.replace(sched.base, **base), varying=varying, floors=floors)
    dm = scenario.model.disturbance
    vec = {}
    for f in ("amplitude", "omega", "phase", "offset"):
        a = np.array(getattr(dm, f), dtype=float)
        for i, ch in enumerate(CHANNELS):
            a[i] = vals.get(f"disturbance.{f}.{ch}", a[i])
        vec[f] = a
    disturbance = SinusoidalDisturbance(vec["amplitude"], vec["omega"], vec["phase"], vec["offset"])
    im = scenario.model.initial
    init = dict(zip(INITIAL_FIELDS, list(im.q) + list(im.nu) + list(im.qr_dot)))
    x0 = np.array([vals.get(f"initial.{f}", init[f]) for f in INITIAL_FIELDS], dtype=float)
    x0[2] = math.radians(x0[2])
    return schedule, disturbance, x0
