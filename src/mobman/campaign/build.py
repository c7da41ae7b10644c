"""From sampled values to the objects of one batch of the closed loop.

:func:`build_chunk` turns the design rows of a chunk (``values (nchunk, d)``, one column
per target, and the samples' seeds) into a plant whose actual
:class:`~mobman.params.ParameterSchedule`, disturbance and the
:class:`~mobman.references.Reference` and ``x0 (nchunk, 9)`` carry one value per sample
(fields of shape ``(nchunk,)`` / ``(nchunk, k)``, the per-sample data model of
``mobman.simulate``). Everything is elementwise in the sample axis, so a sample's inputs
do not depend on which chunk it is in.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from mobman.campaign.disturbances import (
    BandLimitedNoise,
    ImpulseDisturbance,
    StepDisturbance,
    SumDisturbance,
    noise_frequencies,
)
from mobman.campaign.spec import CHANNELS, INITIAL_FIELDS, JOINTS, CampaignSpec
from mobman.errors import MobmanInputError
from mobman.params import PARAMETER_FIELDS, ParameterSchedule, RobotParams, Sinusoid

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class ChunkInputs:
    """What ``simulate`` needs for one chunk (every controller config shares it)."""

    plant: object
    reference: object
    x0: FloatArray  # (nchunk, 9)
    nbatch: int


def _initial_base(spec: CampaignSpec) -> dict[str, float]:
    im = spec.scenario.model.initial
    vals = list(im.q) + list(im.nu) + list(im.qr_dot)
    return dict(zip(INITIAL_FIELDS, vals))  # phi_deg stays in degrees here


def _family_vectors(spec: CampaignSpec) -> dict[str, list[float]]:
    fam = spec.model.disturbance
    out: dict[str, list[float]] = {}
    if fam.step is not None:
        out["step.amplitude"], out["step.time_s"] = list(fam.step.amplitude), list(fam.step.time_s)
    if fam.impulse is not None:
        out["impulse.magnitude"], out["impulse.time_s"] = list(fam.impulse.magnitude), list(fam.impulse.time_s)
    if fam.noise is not None:
        out["noise.std"] = list(fam.noise.std)
    return out


def _reference_base(spec: CampaignSpec) -> dict[str, float | None]:
    rf = spec.model.reference
    plat = spec.scenario.model.reference.platform
    return {
        "speed": rf.speed if rf.speed is not None else plat.v.mean,
        "radius": rf.radius,
        "period_s": rf.period_s,
        "x0": rf.x0 if rf.x0 is not None else plat.x0,
        "y0": rf.y0 if rf.y0 is not None else plat.y0,
        "phi0_deg": rf.phi0_deg if rf.phi0_deg is not None else plat.phi0_deg,
    }


def base_value(spec: CampaignSpec, name: str, about: str = "base") -> float:
    """The value target ``name`` has without sampling (``about="nominal"``: the controller's
    nominal value of that parameter)."""
    parts = name.split(".")
    sc = spec.scenario
    sched = sc.schedule(spec.variant)
    if parts[:2] == ["plant", "actual"]:
        if len(parts) == 3:
            src = sc.nominal if about == "nominal" else sched.base
            return float(getattr(src, parts[2]))
        if parts[2] == "varying":
            p, f = parts[3], parts[4]
            if about == "nominal":
                return float(getattr(sc.nominal, p))
            s = sched.varying.get(p)
            if s is None:
                return float(getattr(sched.base, p)) if f == "mean" else 0.0
            return float(getattr(s, f))
        if parts[2] == "floors":
            floor = sched.floors.get(parts[3])
            return 0.0 if floor is None or not math.isfinite(float(floor)) else float(floor)
    if parts[0] == "disturbance":
        if len(parts) == 3:
            return float(getattr(sc.model.disturbance, parts[1])[CHANNELS.index(parts[2])])
        vec = _family_vectors(spec)[f"{parts[1]}.{parts[2]}"]
        return float(vec[CHANNELS.index(parts[3])])
    if parts[0] == "initial":
        return float(_initial_base(spec)[parts[1]])
    if parts[0] == "reference":
        if parts[1] == "arm":
            arm = sc.model.reference.arm
            return float(getattr(arm, parts[2])[JOINTS.index(parts[3])])
        v = _reference_base(spec)[parts[1]]
        if v is None:
            raise MobmanInputError(f"{spec.source}: distributions.{name}.relative: the base has no {parts[1]} to be "
                                   f"relative to; set [reference] {parts[1]} or use relative = 'absolute'")
        return float(v)
    raise MobmanInputError(f"{spec.source}: {name}: unknown target")  # pragma: no cover


def _values(spec: CampaignSpec, values: FloatArray) -> dict[str, float | FloatArray]:
    """Target -> value (fixed floats from ``set``, ``(nchunk,)`` columns for sampled ones)."""
    out: dict[str, float | FloatArray] = dict(spec.fixed)
    for j, name in enumerate(spec.targets):
        out[name] = np.ascontiguousarray(values[:, j])
    return out


def _vector5(base: list[float], vals: dict, prefix: str, n: int) -> FloatArray:
    """``(5,)`` when nothing is set per sample, else ``(n, 5)``."""
    keys = [f"{prefix}.{ch}" for ch in CHANNELS]
    if not any(k in vals for k in keys):
        return np.array(base, dtype=float)
    out = np.tile(np.array(base, dtype=float), (n, 1))
    for i, k in enumerate(keys):
        if k in vals:
            out[:, i] = vals[k]
    return out


def build_schedule(spec: CampaignSpec, vals: dict) -> ParameterSchedule:
    sched = spec.scenario.schedule(spec.variant)
    base_kw = {p: vals.get(f"plant.actual.{p}", getattr(sched.base, p)) for p in PARAMETER_FIELDS}
    names = set(sched.varying) | {k.split(".")[3] for k in vals if k.startswith("plant.actual.varying.")}
    varying = {}
    for p in sorted(names, key=list(PARAMETER_FIELDS).index):
        s = sched.varying.get(p)
        start = {"mean": getattr(sched.base, p), "amplitude": 0.0, "omega": 0.0, "phase": 0.0} if s is None \
            else {f: getattr(s, f) for f in ("mean", "amplitude", "omega", "phase")}
        start = {f: vals.get(f"plant.actual.varying.{p}.{f}", v) for f, v in start.items()}
        n = max((np.size(v) for v in start.values() if np.ndim(v)), default=0)
        if n:  # one field per sample: give all four per sample (same values; the compiled
            # path then never mistakes the schedule for a shared one)
            start = {f: np.broadcast_to(np.asarray(v, dtype=float), (n,)).copy() for f, v in start.items()}
        varying[p] = Sinusoid(**start)
    floors = dict(sched.floors)
    for k, v in vals.items():
        if k.startswith("plant.actual.floors."):
            floors[k.split(".")[3]] = v
    return ParameterSchedule(base=RobotParams(**base_kw), varying=varying, floors=floors)


def build_disturbance(spec: CampaignSpec, vals: dict, seeds: npt.NDArray[np.uint64]):
    from mobman.campaign.design import sample_streams
    from mobman.disturbances import SinusoidalDisturbance

    n = seeds.size
    dm = spec.scenario.model.disturbance
    sin = SinusoidalDisturbance(*(_vector5(getattr(dm, f), vals, f"disturbance.{f}", n)
                                  for f in ("amplitude", "omega", "phase", "offset")))
    fam = spec.model.disturbance
    base = _family_vectors(spec)
    parts: list = [sin]

    def batch(key: str) -> FloatArray:
        v = _vector5(base[key], vals, f"disturbance.{key}", n)
        return np.broadcast_to(v, (n, 5)) if v.ndim == 1 else v

    if fam.step is not None:
        parts.append(StepDisturbance(batch("step.amplitude"), batch("step.time_s")))
    if fam.impulse is not None:
        parts.append(ImpulseDisturbance(batch("impulse.magnitude"), batch("impulse.time_s"), fam.impulse.width_s))
    if fam.noise is not None:
        k = fam.noise.components
        phases = np.stack([BandLimitedNoise.draw_phases(sample_streams(s)[1], k) for s in seeds])
        parts.append(BandLimitedNoise(batch("noise.std"), noise_frequencies(tuple(fam.noise.band_hz), k), phases))
    return sin if len(parts) == 1 else SumDisturbance(tuple(parts))


def build_reference(spec: CampaignSpec, vals: dict):
    from mobman.references import J0_ZERO, Signal

    base = spec.scenario.reference()
    rf = spec.model.reference
    rb = _reference_base(spec)
    ref_keys = [k for k in vals if k.startswith("reference.") and not k.startswith("reference.arm.")]
    platform = base.platform
    if rf.family != "base" or ref_keys or any(getattr(rf, f) is not None for f in ("x0", "y0", "phi0_deg")):
        get = lambda f: vals.get(f"reference.{f}", rb[f])
        changes = {"x0": get("x0"), "y0": get("y0"), "phi0": np.radians(get("phi0_deg"))}
        if rf.family != "base":
            speed = get("speed")
            if rf.family == "line":
                changes["v"], changes["omega"] = Signal(speed), Signal(0.0)
            elif rf.family == "circle":
                radius = get("radius")
                if radius is None:
                    raise MobmanInputError(f"{spec.source}: reference.radius: required by the circle family")
                if np.any(np.asarray(radius) == 0):
                    raise MobmanInputError(f"{spec.source}: reference.radius: must be non-zero (m)")
                changes["v"], changes["omega"] = Signal(speed), Signal(np.asarray(speed) / radius)
            else:
                period = get("period_s")
                if period is None:
                    raise MobmanInputError(f"{spec.source}: reference.period_s: required by the figure_eight family")
                rate = 2.0 * math.pi / np.asarray(period, dtype=float)
                changes["v"], changes["omega"] = Signal(speed), Signal(0.0, J0_ZERO * rate, rate)
        scalar = lambda v: float(v) if isinstance(v, (int, float, np.floating)) or (
            isinstance(v, np.ndarray) and v.ndim == 0) else v
        platform = dataclasses.replace(platform, **{k: scalar(v) for k, v in changes.items()})
    arm = base.arm
    arm_changes = {}
    for f in ("amplitude", "rate", "phase", "offset"):
        keys = [f"reference.arm.{f}.{j}" for j in JOINTS]
        if any(k in vals for k in keys):
            n = max(np.size(vals[k]) for k in keys if k in vals)
            a = np.tile(np.asarray(getattr(arm, f), dtype=float), (n, 1))
            for i, k in enumerate(keys):
                if k in vals:
                    a[:, i] = vals[k]
            arm_changes[f] = a
    if arm_changes:
        arm = dataclasses.replace(arm, **arm_changes)
    return dataclasses.replace(base, platform=platform, arm=arm)


def build_x0(spec: CampaignSpec, vals: dict, n: int) -> FloatArray:
    base = _initial_base(spec)
    x0 = np.empty((n, 9))
    for i, f in enumerate(INITIAL_FIELDS):
        v = vals.get(f"initial.{f}", base[f])
        x0[:, i] = np.radians(v) if f == "phi_deg" else v
    return x0


def build_chunk(spec: CampaignSpec, values: FloatArray, seeds: npt.NDArray[np.uint64]) -> ChunkInputs:
    """Plant, reference and ``x0`` for the design rows ``values (nchunk, d)``."""
    from mobman.plants import make_plant

    n = seeds.size
    vals = _values(spec, values)
    schedule = build_schedule(spec, vals)
    disturbance = build_disturbance(spec, vals, seeds)
    sc = spec.scenario
    dt = sc.variant(spec.variant).dt_s or sc.model.plant.dt_s
    plant = make_plant(sc.model.plant.model, schedule, disturbance, dt=dt)
    return ChunkInputs(plant, build_reference(spec, vals), build_x0(spec, vals, n), n)


def build_controller(spec: CampaignSpec, config):
    from mobman.controllers import CONTROLLERS

    gains = spec.base_gains.replace(**config.gains) if config.gains else spec.base_gains
    entry = CONTROLLERS[config.controller]
    factory = getattr(entry, "factory", entry)  # a registry ControllerSpec or a plain factory
    return factory(spec.scenario.nominal, gains)


def check_buildable(spec: CampaignSpec) -> None:
    """Build every sample's inputs once (cheap: arrays, no simulation) so that a value the
    model rejects fails the spec before anything runs."""
    from mobman.campaign.design import make_design

    design = make_design(spec)
    spec._design = design  # reused by the runner
    try:
        build_chunk(spec, design.values, design.seed)
        for cfg in spec.configs:
            build_controller(spec, cfg)
    except MobmanInputError as exc:
        msg = str(exc)
        raise MobmanInputError(msg if msg.startswith(spec.source) else f"{spec.source}: sampled values: {msg}") from None
