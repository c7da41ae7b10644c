"""Campaign specs: a TOML file, validated before anything runs.

A campaign runs one base scenario (a scenario TOML file, or the packaged paper scenario)
many times over sampled uncertainty, for several controller configurations, on the same
samples (paired). Every error is one line that names the dotted field::

    name = "paper_uncertainty"
    base = "paper"                 # or a scenario file, relative to this spec
    variant = "faithful"           # default: the base scenario's default variant
    controllers = ["computed_torque", "robust", "robust_adaptive"]
    horizon_s = 20.0
    samples = 10000                # saltelli: the base N (rows = N (d + 2))
    design = "random"              # random | latin_hypercube | sobol | saltelli
    seed = 1

    [set]                          # fixed values of any target (no sampling)
    "plant.actual.floors.m2" = 0.1

    [distributions."plant.actual.m0"]     # one per sampled target
    dist = "uniform"               # uniform | normal | truncnormal | loguniform
    low = 0.9
    high = 1.1
    relative = "factor"            # absolute (default) | factor | offset
    about = "base"                 # base (default) | nominal (plant parameters only)

    [disturbance.noise]            # families added to the scenario's sinusoids
    std = [0.5, 0.5, 0.2, 0.1, 0.1]
    band_hz = [0.1, 2.0]

    [reference]
    family = "circle"              # base | line | circle | figure_eight
    speed = 0.5
    radius = 3.0

    [grid.robust_adaptive]         # every combination is one controller config
    kappa2 = [[100.0, 100.0], [150.0, 150.0]]

Targets (what ``set`` and ``distributions`` may name; units those of the scenario):

==========================================================  =================================
``plant.actual.<p>``                                        constant parameter ``p`` (Table 1)
``plant.actual.varying.<p>.{mean,amplitude,omega,phase}``   ``a + b sin(w t + phase)`` of ``p``
``plant.actual.floors.<p>``                                 lower bound of ``p(t)``
``disturbance.{amplitude,omega,phase,offset}.<ch>``         the scenario's sinusoids
``disturbance.step.{amplitude,time_s}.<ch>``                step of ``amplitude`` from ``time_s``
``disturbance.impulse.{magnitude,time_s}.<ch>``             impulse (N s or N m s) at ``time_s``
``disturbance.noise.std.<ch>``                              band-limited noise standard deviation
``initial.{x,y,phi_deg,theta1,theta2,v,omega,...}``         initial state
``reference.{speed,radius,period_s,x0,y0,phi0_deg}``        platform reference family
``reference.arm.{amplitude,rate,phase,offset}.<joint>``     arm reference (``theta1``, ``theta2``)
==========================================================  =================================

``<ch>`` is one of ``x, y, phi, theta1, theta2`` (the generalised coordinates).
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, ValidationError, field_validator

from mobman.errors import MobmanInputError
from mobman.params import PARAMETER_FIELDS

CHANNELS = ("x", "y", "phi", "theta1", "theta2")
JOINTS = ("theta1", "theta2")
INITIAL_FIELDS = ("x", "y", "phi_deg", "theta1", "theta2", "v", "omega", "theta1_dot", "theta2_dot")
SINUSOID_FIELDS = ("mean", "amplitude", "omega", "phase")
REFERENCE_FAMILIES = ("base", "line", "circle", "figure_eight")
#: reference targets each family accepts
REFERENCE_FIELDS = {
    "base": ("x0", "y0", "phi0_deg"),
    "line": ("speed", "x0", "y0", "phi0_deg"),
    "circle": ("speed", "radius", "x0", "y0", "phi0_deg"),
    "figure_eight": ("speed", "period_s", "x0", "y0", "phi0_deg"),
}
DESIGNS = ("random", "latin_hypercube", "sobol", "saltelli")
#: gain names that may be put on a grid (those of :class:`mobman.controllers.gains.ControllerGains`)
GAIN_FIELDS = ("k1", "k2", "k3", "k", "kappa1", "kappa2", "Gamma1", "Gamma2", "mu1", "mu2",
               "Theta1_0", "Theta2_0", "Theta1_const", "Theta2_const", "boundary_layer")
PAPER_BASE = "paper"


def _strict_number(value: Any) -> float:
    """A finite int or float; bools and strings are rejected (TOML ``true`` is not 1)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"must be a number, got {value!r}")  # noqa: TRY004 (pydantic wants ValueError)
    out = float(value)
    if not math.isfinite(out):
        raise ValueError(f"must be finite, got {value!r}")
    return out


def _strict_int(value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise ValueError(f"must be a whole number, got {value!r}")  # noqa: TRY004
    return value


Number = Annotated[float, BeforeValidator(_strict_number)]
Int = Annotated[int, BeforeValidator(_strict_int)]
Vec5 = Annotated[list[Number], Field(min_length=5, max_length=5)]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class _Dist(_Strict):
    relative: Literal["absolute", "factor", "offset"] = "absolute"
    about: Literal["base", "nominal"] = "base"


class Uniform(_Dist):
    """Uniform on ``[low, high]``."""

    dist: Literal["uniform"]
    low: Number
    high: Number

    def check(self) -> None:
        if not self.high > self.low:
            raise ValueError(f"high must be > low, got low = {self.low}, high = {self.high}")

    def support(self) -> tuple[float, float]:
        return self.low, self.high


class Normal(_Dist):
    """Normal with ``mean`` and standard deviation ``std``."""

    dist: Literal["normal"]
    mean: Number
    std: Number

    def check(self) -> None:
        if not self.std > 0:
            raise ValueError(f"std must be > 0, got {self.std}")

    def support(self) -> tuple[float, float]:
        return -math.inf, math.inf


class TruncNormal(_Dist):
    """Normal (``mean``, ``std``) truncated to ``[low, high]``."""

    dist: Literal["truncnormal"]
    mean: Number
    std: Number
    low: Number
    high: Number

    def check(self) -> None:
        if not self.std > 0:
            raise ValueError(f"std must be > 0, got {self.std}")
        if not self.high > self.low:
            raise ValueError(f"high must be > low, got low = {self.low}, high = {self.high}")

    def support(self) -> tuple[float, float]:
        return self.low, self.high


class LogUniform(_Dist):
    """``log(value)`` uniform on ``[log low, log high]``, ``0 < low < high``."""

    dist: Literal["loguniform"]
    low: Number
    high: Number

    def check(self) -> None:
        if not self.low > 0:
            raise ValueError(f"low must be > 0, got {self.low}")
        if not self.high > self.low:
            raise ValueError(f"high must be > low, got low = {self.low}, high = {self.high}")

    def support(self) -> tuple[float, float]:
        return self.low, self.high


Distribution = Annotated[Uniform | Normal | TruncNormal | LogUniform, Field(discriminator="dist")]


class StepModel(_Strict):
    """A step of ``amplitude`` (N, N, N m, N m, N m) on each channel from ``time_s``."""

    amplitude: Vec5 = Field(default_factory=lambda: [0.0] * 5)
    time_s: Vec5 = Field(default_factory=lambda: [0.0] * 5)


class ImpulseModel(_Strict):
    """A rectangular pulse of area ``magnitude`` (N s, N m s) and width ``width_s`` at ``time_s``."""

    magnitude: Vec5 = Field(default_factory=lambda: [0.0] * 5)
    time_s: Vec5 = Field(default_factory=lambda: [0.0] * 5)
    width_s: Annotated[Number, Field(gt=0)] = 0.01


class NoiseModel(_Strict):
    """Band-limited noise: ``components`` sinusoids evenly spaced in ``band_hz`` with random
    phases (from the sample's seed), scaled to standard deviation ``std`` per channel."""

    std: Vec5 = Field(default_factory=lambda: [0.0] * 5)
    band_hz: Annotated[list[Number], Field(min_length=2, max_length=2)] = Field(default_factory=lambda: [0.1, 2.0])
    components: Annotated[Int, Field(ge=1, le=1024)] = 32

    @field_validator("band_hz")
    @classmethod
    def _band(cls, v: list[float]) -> list[float]:
        if not (0 <= v[0] < v[1]):
            raise ValueError(f"must be [low, high] with 0 <= low < high (Hz), got {v}")
        return v

    @field_validator("std")
    @classmethod
    def _std(cls, v: list[float]) -> list[float]:
        if any(s < 0 for s in v):
            raise ValueError(f"must be >= 0 on every channel, got {v}")
        return v


class DisturbanceFamilies(_Strict):
    step: StepModel | None = None
    impulse: ImpulseModel | None = None
    noise: NoiseModel | None = None


class ReferenceFamily(_Strict):
    """Platform reference family; unset fields come from the base scenario (``x0, y0,
    phi0_deg``, ``speed`` = its mean ``v_r``)."""

    family: Literal["base", "line", "circle", "figure_eight"] = "base"
    speed: Number | None = None          # m/s
    radius: Number | None = None         # m, > 0 turns left
    period_s: Annotated[Number, Field(gt=0)] | None = None   # s, figure-eight period
    x0: Number | None = None             # m
    y0: Number | None = None             # m
    phi0_deg: Number | None = None       # deg


class ReportModel(_Strict):
    """What ``mobman campaign report`` ranks by (default: steady-state link-2 RMS) and how
    many worst samples it lists."""

    primary_metric: str = "ss_link2_rms_rad"
    worst: Annotated[Int, Field(ge=1, le=100)] = 5


class CampaignModel(_Strict):
    name: str = "campaign"
    description: str = ""
    base: str = PAPER_BASE
    variant: str | None = None
    controllers: Annotated[list[str], Field(min_length=1)] | None = None
    horizon_s: Annotated[Number, Field(gt=0)] | None = None
    samples: Annotated[Int, Field(ge=1, le=10_000_000)]
    design: Literal["random", "latin_hypercube", "sobol", "saltelli"] = "random"
    second_order: bool = False
    seed: Annotated[Int, Field(ge=0)] = 0
    set: dict[str, Number] = Field(default_factory=dict)
    distributions: dict[str, Distribution] = Field(default_factory=dict)
    disturbance: DisturbanceFamilies = Field(default_factory=DisturbanceFamilies)
    reference: ReferenceFamily = Field(default_factory=ReferenceFamily)
    gains: dict[str, Any] = Field(default_factory=dict)
    grid: dict[str, dict[str, Annotated[list[Any], Field(min_length=1)]]] = Field(default_factory=dict)
    report: ReportModel = Field(default_factory=ReportModel)

    @field_validator("distributions")
    @classmethod
    def _check_distributions(cls, v: dict) -> dict:
        for name, dist in v.items():
            try:
                dist.check()
            except ValueError as exc:
                raise ValueError(f"{name}: {exc}") from None
        return v


@dataclass(frozen=True)
class ControllerConfig:
    """One controller with one combination of the gain grid."""

    index: int
    controller: str
    gains: dict[str, Any]  # the grid values of this config (overrides of the base gains)

    @property
    def label(self) -> str:
        if not self.gains:
            return self.controller
        inner = ", ".join(f"{k}={_short(v)}" for k, v in self.gains.items())
        return f"{self.controller}[{inner}]"


def _short(v: Any) -> str:
    arr = np.asarray(v, dtype=float)
    if arr.ndim == 0:
        return f"{float(arr):g}"
    if arr.ndim == 1 and np.all(arr == arr[0]):
        return f"{arr[0]:g}"
    return "[" + ",".join(f"{x:g}" for x in arr.ravel()) + "]"


class CampaignSpec:
    """A validated campaign: its model, the base scenario, targets and controller configs.

    ``targets`` lists the sampled dotted paths in design order (the columns of the design);
    ``fixed`` the ``set`` values.
    """

    def __init__(self, model: CampaignModel, scenario, source: str, base_text: str, spec_text: str) -> None:
        from mobman.controllers import CONTROLLERS

        self.model = model
        self.scenario = scenario
        self.source = source
        self.base_text = base_text
        self.spec_text = spec_text
        sm = scenario.model
        self.variant = model.variant or sm.default_variant
        if self.variant not in sm.variants:
            raise MobmanInputError(f"{source}: variant must be one of {sorted(sm.variants)}, got {self.variant!r}")
        self.controllers = list(model.controllers or sm.controller.names)
        for c in self.controllers:
            if c not in CONTROLLERS:
                raise MobmanInputError(f"{source}: controllers: unknown controller {c!r}; expected one of {sorted(CONTROLLERS)}")
        if len(set(self.controllers)) != len(self.controllers):
            raise MobmanInputError(f"{source}: controllers: each controller once, got {self.controllers}")
        self.horizon = float(model.horizon_s or sm.horizon_s)
        self.control_period = scenario.control_period(self.variant)
        ratio = self.horizon / self.control_period
        if abs(ratio - round(ratio)) > 1e-9 * max(1.0, ratio):
            raise MobmanInputError(
                f"{source}: horizon_s must be a whole multiple of the control period {self.control_period} s, "
                f"got {self.horizon}"
            )
        self.targets = list(model.distributions)
        self.fixed = dict(model.set)
        for group, names in (("distributions", self.targets), ("set", list(self.fixed))):
            for name in names:
                self._check_target(group, name)
        both = set(self.targets) & set(self.fixed)
        if both:
            raise MobmanInputError(f"{source}: {min(both)} is both in set and in distributions")
        if model.design in ("latin_hypercube", "sobol", "saltelli") and not self.targets:
            raise MobmanInputError(f"{source}: design = {model.design!r} needs at least one entry in distributions")
        self._check_gains()
        self.configs = self._configs()
        self._check_supports()

    # -- validation -------------------------------------------------------------------
    def _err(self, msg: str) -> MobmanInputError:
        return MobmanInputError(f"{self.source}: {msg}")

    def _check_target(self, group: str, name: str) -> None:
        parts = name.split(".")
        where = f"{group}.{name}"
        sm = self.scenario.model
        ok = False
        if parts[:2] == ["plant", "actual"]:
            rest = parts[2:]
            if len(rest) == 1 and rest[0] in PARAMETER_FIELDS:
                if rest[0] in sm.plant.actual.varying:
                    raise self._err(f"{where}: {rest[0]} varies in time in the base scenario; "
                                    f"target plant.actual.varying.{rest[0]}.mean instead")
                ok = True
            elif len(rest) == 3 and rest[0] == "varying" and rest[1] in PARAMETER_FIELDS and rest[2] in SINUSOID_FIELDS or len(rest) == 2 and rest[0] == "floors" and rest[1] in PARAMETER_FIELDS:
                ok = True
        elif parts[0] == "disturbance":
            rest = parts[1:]
            fam = self.model.disturbance
            if len(rest) == 2 and rest[0] in ("amplitude", "omega", "phase", "offset") and rest[1] in CHANNELS:
                ok = True
            elif len(rest) == 3 and rest[2] in CHANNELS and (
                    (rest[0] == "step" and rest[1] in ("amplitude", "time_s"))
                    or (rest[0] == "impulse" and rest[1] in ("magnitude", "time_s"))
                    or (rest[0] == "noise" and rest[1] == "std")):
                if getattr(fam, rest[0]) is None:
                    raise self._err(f"{where}: needs a [disturbance.{rest[0]}] table")
                ok = True
        elif parts[0] == "initial":
            ok = len(parts) == 2 and parts[1] in INITIAL_FIELDS
        elif parts[0] == "reference":
            rest = parts[1:]
            if len(rest) == 1 and rest[0] in REFERENCE_FIELDS["figure_eight"] + ("radius",):
                fam = self.model.reference.family
                if rest[0] not in REFERENCE_FIELDS[fam]:
                    raise self._err(f"{where}: the {fam!r} reference family has no {rest[0]!r}; "
                                    f"expected one of {list(REFERENCE_FIELDS[fam])}")
                ok = True
            elif len(rest) == 3 and rest[0] == "arm" and rest[1] in ("amplitude", "rate", "phase", "offset") \
                    and rest[2] in JOINTS:
                ok = True
        if not ok:
            raise self._err(f"{where}: unknown target; expected plant.actual.<param>, "
                            "plant.actual.varying.<param>.<mean|amplitude|omega|phase>, plant.actual.floors.<param>, "
                            "disturbance.<amplitude|omega|phase|offset>.<channel>, disturbance.step|impulse|noise..., "
                            "initial.<state>, reference.<field> or reference.arm.<field>.<joint>")
        if group == "distributions":
            dist = self.model.distributions[name]
            plant_value = parts[:2] == ["plant", "actual"] and (len(parts) == 3 or parts[-1] == "mean")
            if dist.about == "nominal" and dist.relative != "absolute" and not plant_value:
                raise self._err(f"{where}.about: 'nominal' applies to plant.actual.<param> and "
                                "plant.actual.varying.<param>.mean only")

    def _check_gains(self) -> None:
        for name in self.model.gains:
            if name not in GAIN_FIELDS:
                raise self._err(f"gains.{name}: unknown gain; expected one of {list(GAIN_FIELDS)}")
        for ctrl, grid in self.model.grid.items():
            if ctrl not in self.controllers:
                raise self._err(f"grid.{ctrl}: not one of the campaign's controllers {self.controllers}")
            for name in grid:
                if name not in GAIN_FIELDS:
                    raise self._err(f"grid.{ctrl}.{name}: unknown gain; expected one of {list(GAIN_FIELDS)}")
        try:
            base = self.scenario.gains.replace(**self.model.gains)
        except MobmanInputError as exc:
            raise self._err(f"gains: {exc}") from None
        self.base_gains = base
        for ctrl, grid in self.model.grid.items():
            for name, values in grid.items():
                for i, value in enumerate(values):
                    try:
                        _check_gain_value(name, value)
                        base.replace(**{name: value})
                    except (MobmanInputError, ValueError, TypeError) as exc:
                        raise self._err(f"grid.{ctrl}.{name}[{i}]: {str(exc).removeprefix('gains.' + name + ' ')}") from None

    def _configs(self) -> list[ControllerConfig]:
        out: list[ControllerConfig] = []
        for ctrl in self.controllers:
            grid = self.model.grid.get(ctrl, {})
            names = list(grid)
            for combo in itertools.product(*(grid[n] for n in names)):
                out.append(ControllerConfig(len(out), ctrl, dict(zip(names, combo))))
        return out

    def _check_supports(self) -> None:
        """Reject a distribution that can give a physically impossible value (a negative
        mass, a wheel radius of 0) before anything runs."""
        for name in self.targets:
            lo, _ = self.value_bounds(name)
            lower = self.lower_bound(name)
            if lower is None:
                continue
            bound, strict = lower
            if lo < bound or (strict and lo <= bound):
                raise self._err(f"distributions.{name}: can give {lo:.6g}, below the smallest admissible "
                                f"value ({'>' if strict else '>='} {bound:g}); use a truncnormal or a narrower range")

    def lower_bound(self, name: str) -> tuple[float, bool] | None:
        parts = name.split(".")
        if parts[:2] == ["plant", "actual"]:
            if len(parts) == 3:
                return 0.0, parts[2] in ("m0", "r", "R", "g")
            if parts[2] == "floors":
                return 0.0, False
            if parts[2] == "varying" and parts[4] == "omega":
                return None
        if parts[0] == "disturbance" and parts[1] == "noise":
            return 0.0, False
        if parts[0] == "disturbance" and parts[-2] == "time_s":
            return 0.0, False
        if name == "reference.period_s":
            return 0.0, True
        return None

    def value_bounds(self, name: str) -> tuple[float, float]:
        """Range of the sampled value of target ``name`` (after ``relative``)."""
        dist = self.model.distributions[name]
        lo, hi = dist.support()
        if dist.relative == "absolute":
            return lo, hi
        ref = self.reference_value(name, dist.about)
        if dist.relative == "factor":
            a, b = lo * ref, hi * ref
            return (min(a, b), max(a, b)) if math.isfinite(a) and math.isfinite(b) else (-math.inf, math.inf)
        if dist.relative == "offset":
            return lo + ref, hi + ref
        return lo, hi

    # -- values -----------------------------------------------------------------------
    def reference_value(self, name: str, about: str = "base") -> float:
        """The value of target ``name`` in the base scenario (``about="base"``) or in the
        controller's nominal parameters (``about="nominal"``)."""
        from mobman.campaign.build import base_value

        return base_value(self, name, about)

    @property
    def nrows_per_config(self) -> int:
        from mobman.campaign.design import design_size

        return design_size(self)

    def fingerprint(self) -> str:
        """Hash of the spec and base scenario text: a resumed campaign must have the same."""
        h = hashlib.sha256()
        h.update(self.spec_text.encode())
        h.update(b"\0")
        h.update(self.base_text.encode())
        return h.hexdigest()[:16]

    def describe(self) -> dict:
        return {
            "name": self.model.name, "base": self.model.base, "variant": self.variant, "horizon_s": self.horizon,
            "control_period_s": self.control_period, "design": self.model.design, "samples": self.model.samples,
            "rows_per_config": self.nrows_per_config, "seed": self.model.seed, "targets": self.targets,
            "fixed": self.fixed,
            "configs": [{"index": c.index, "controller": c.controller, "label": c.label,
                         "gains": json.loads(json.dumps(c.gains))} for c in self.configs],
        }


def _check_gain_value(name: str, value: Any) -> None:
    def walk(v: Any) -> None:
        if isinstance(v, list):
            for x in v:
                walk(x)
        else:
            _strict_number(v)

    walk(value)


def _format_error(source: str, exc: ValidationError) -> str:
    errors = exc.errors()
    # an unknown key (a typo) explains the other errors of its table: report it first
    err = next((e for e in errors if e["type"] == "extra_forbidden"), errors[0])
    loc = [str(p) for p in err["loc"]]
    # drop the discriminator tag pydantic inserts for a tagged union (e.g. '...uniform.low')
    if len(loc) >= 3 and loc[0] == "distributions" and loc[2] in ("uniform", "normal", "truncnormal", "loguniform"):
        loc.pop(2)
    where = ".".join(loc)
    msg = err["msg"].removeprefix("Value error, ")
    typ = err["type"]
    if typ == "extra_forbidden":
        return f"{source}: unknown key '{where}'"
    if typ == "missing":
        return f"{source}: {where}: required"
    if typ == "union_tag_invalid":
        return f"{source}: {where}.dist: must be one of 'uniform', 'normal', 'truncnormal', 'loguniform', got {err['input'].get('dist')!r}" \
            if isinstance(err.get("input"), dict) else f"{source}: {where}: {msg}"
    if typ == "union_tag_not_found":
        return f"{source}: {where}.dist: required (uniform, normal, truncnormal or loguniform)"
    if typ == "value_error":
        return f"{source}: {where}: {msg}"
    got = err.get("input")
    shown = "a table" if isinstance(got, dict) else repr(got)
    return f"{source}: {where}: {msg}, got {shown}"


def parse_campaign(data: dict, source: str = "<campaign>", *, base_dir: Path | None = None,
                   spec_text: str | None = None, base_text: str | None = None,
                   check: bool = True) -> CampaignSpec:
    """Validate a campaign given as a dict (parsed TOML). ``base_dir``: where a relative
    ``base`` file is looked up; ``base_text``: the base scenario's TOML text (used instead
    of reading ``base``, e.g. the copy kept in a campaign folder); ``check=False`` skips
    building every sample's inputs (done once when the campaign was created)."""
    from mobman.scenario import PAPER_SCENARIO, parse_scenario

    try:
        model = CampaignModel.model_validate(data)
    except ValidationError as exc:
        raise MobmanInputError(_format_error(source, exc)) from None
    if base_text is None:
        if model.base == PAPER_BASE:
            from importlib import resources

            base_text = resources.files("mobman.scenarios").joinpath(PAPER_SCENARIO).read_text()
        else:
            path = Path(model.base)
            if not path.is_absolute():
                path = (base_dir or Path.cwd()) / path
            try:
                base_text = path.read_text()
            except OSError as exc:
                raise MobmanInputError(f"{source}: base: scenario file {str(path)!r} cannot be read: {exc.strerror}") from None
    base_source = "mobman/scenarios/" + PAPER_SCENARIO if model.base == PAPER_BASE else model.base
    try:
        base_data = tomllib.loads(base_text)
    except tomllib.TOMLDecodeError as exc:
        raise MobmanInputError(f"{source}: base: {base_source} is not valid TOML: {exc}") from None
    try:
        scenario = parse_scenario(base_data, base_source)
    except MobmanInputError as exc:
        raise MobmanInputError(f"{source}: base: {exc}") from None
    if spec_text is None:
        spec_text = json.dumps(data, sort_keys=True, default=str)
    spec = CampaignSpec(model, scenario, source, base_text, spec_text)
    spec.data = data
    if check:
        from mobman.campaign.build import check_buildable

        check_buildable(spec)
    return spec


def load_campaign(path: str | Path) -> CampaignSpec:
    """Read and validate a campaign spec TOML file (a relative ``base`` is relative to it)."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise MobmanInputError(f"campaign file {str(path)!r} cannot be read: {exc.strerror}") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise MobmanInputError(f"{path}: not valid TOML: {exc}") from None
    return parse_campaign(data, str(path), base_dir=path.parent, spec_text=text)
