"""Scenarios are data: a TOML file describes plant, controllers, references, disturbance,
initial state, horizon and named variants. Validation is strict (pydantic, unknown keys
forbidden, NaN/inf rejected, physical bounds, positive-definite gains) and every error
is one line naming the field, what was expected and what was given.

The paper's scenario ships as ``mobman/scenarios/peng2014.toml`` (:func:`paper_scenario`).
"""

from __future__ import annotations

import math
import tomllib
from importlib import resources
from pathlib import Path
from typing import Annotated, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator

from mobman.controllers import CONTROLLERS, Controller
from mobman.controllers.gains import ControllerGains, check_positive_definite
from mobman.disturbances import SinusoidalDisturbance
from mobman.errors import MobmanInputError
from mobman.params import PARAMETER_FIELDS, ParameterSchedule, RobotParams, Sinusoid
from mobman.references import Reference, Signal, SinusoidArmReference, UnicycleReference

Finite = Annotated[float, Field(allow_inf_nan=False)]
Positive = Annotated[float, Field(gt=0, allow_inf_nan=False)]
NonNegative = Annotated[float, Field(ge=0, allow_inf_nan=False)]
Vec2 = Annotated[list[Finite], Field(min_length=2, max_length=2)]
Vec4 = Annotated[list[NonNegative], Field(min_length=4, max_length=4)]
Vec5 = Annotated[list[Finite], Field(min_length=5, max_length=5)]
Matrix = list[Finite] | list[list[Finite]]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class ParamsModel(_Strict):
    """Physical parameters (SI); every field optional, defaults from Table 1 nominal."""

    m0: Positive = 40.0
    m1: NonNegative = 6.0
    m2: NonNegative = 4.0
    l1: NonNegative = 1.1
    l2: NonNegative = 0.8
    r: Positive = 0.1
    R: Positive = 0.15
    d: NonNegative = 0.3
    Iw: NonNegative = 2.0
    I0: NonNegative = 2.0
    I1: NonNegative = 1.0
    I2: NonNegative = 1.0
    g: Positive = 9.81

    def build(self) -> RobotParams:
        return RobotParams(**self.model_dump())


class SinusoidModel(_Strict):
    """``mean + amplitude sin(omega t + phase)`` (units of the parameter; rad/s; rad)."""

    mean: Finite
    amplitude: Finite = 0.0
    omega: Finite = 0.0
    phase: Finite = 0.0


class ActualParamsModel(ParamsModel):
    """Actual plant parameters: constants, time variations and floors."""

    varying: dict[str, SinusoidModel] = Field(default_factory=dict)
    floors: dict[str, NonNegative] = Field(default_factory=dict)

    @field_validator("varying", "floors")
    @classmethod
    def _known(cls, v: dict) -> dict:
        for name in v:
            if name not in PARAMETER_FIELDS:
                raise ValueError(f"unknown parameter {name!r}; expected one of {sorted(PARAMETER_FIELDS)}")
        return v

    def build(self, extra_floors: dict[str, float] | None = None) -> ParameterSchedule:
        base = RobotParams(**self.model_dump(exclude={"varying", "floors"}))
        return ParameterSchedule(
            base=base,
            varying={k: Sinusoid(s.mean, s.amplitude, s.omega, s.phase) for k, s in self.varying.items()},
            floors={**self.floors, **(extra_floors or {})},
        )


class PlantModel(_Strict):
    model: Literal["paper", "symbolic", "mujoco"] = "paper"
    dt_s: Positive = 0.005
    actual: ActualParamsModel = Field(default_factory=ActualParamsModel)


class DisturbanceModel(_Strict):
    """``offset + amplitude sin(omega t + phase)`` on ``[x, y, phi, theta1, theta2]``."""

    amplitude: Vec5 = Field(default_factory=lambda: [0.0] * 5)
    omega: Vec5 = Field(default_factory=lambda: [1.0] * 5)
    phase: Vec5 = Field(default_factory=lambda: [0.0] * 5)
    offset: Vec5 = Field(default_factory=lambda: [0.0] * 5)

    def build(self) -> SinusoidalDisturbance:
        return SinusoidalDisturbance(*(np.array(getattr(self, k)) for k in ("amplitude", "omega", "phase", "offset")))


class SignalModel(_Strict):
    mean: Finite = 0.0
    amplitude: Finite = 0.0
    rate: Finite = 0.0
    phase: Finite = 0.0


class PlatformRefModel(_Strict):
    x0: Finite = 2.0
    y0: Finite = 2.0
    phi0_deg: Finite = 45.0
    v: SignalModel = Field(default_factory=lambda: SignalModel(mean=0.5))
    omega: SignalModel = Field(default_factory=SignalModel)


class ArmRefModel(_Strict):
    amplitude: Vec2 = Field(default_factory=lambda: [1.0, 1.0])
    rate: Vec2 = Field(default_factory=lambda: [1.0, 1.0])
    phase: Vec2 = Field(default_factory=lambda: [0.0, math.pi / 2])
    offset: Vec2 = Field(default_factory=lambda: [0.0, 0.0])


class ReferenceModel(_Strict):
    platform: PlatformRefModel = Field(default_factory=PlatformRefModel)
    arm: ArmRefModel = Field(default_factory=ArmRefModel)

    def build(self) -> Reference:
        p = self.platform
        sig = lambda s: Signal(s.mean, s.amplitude, s.rate, s.phase)  # noqa: E731
        plat = UnicycleReference(p.x0, p.y0, math.radians(p.phi0_deg), sig(p.v), sig(p.omega))
        a = self.arm
        arm = SinusoidArmReference(tuple(a.amplitude), tuple(a.rate), tuple(a.phase), tuple(a.offset))
        return Reference(plat, arm)


class InitialModel(_Strict):
    """``q = [x, y, phi_deg, theta1, theta2]`` (m, m, deg, rad, rad); ``nu``; ``qr_dot``."""

    q: Vec5 = Field(default_factory=lambda: [3.0, 1.0, 0.0, 0.5, 0.5])
    nu: Vec2 = Field(default_factory=lambda: [0.0, 0.0])
    qr_dot: Vec2 = Field(default_factory=lambda: [0.0, 0.0])

    def build(self) -> np.ndarray:
        q = list(self.q)
        q[2] = math.radians(q[2])
        return np.concatenate([q, self.nu, self.qr_dot])


class GainsModel(_Strict):
    k1: Positive = 10.0
    k2: Positive = 5.0
    k3: Positive = 4.0
    k: Matrix = Field(default_factory=lambda: [5.0, 5.0])
    kappa1: Matrix = Field(default_factory=lambda: [50.0, 50.0])
    kappa2: Matrix = Field(default_factory=lambda: [150.0, 150.0])
    Gamma1: Matrix = Field(default_factory=lambda: [5.0] * 4)
    Gamma2: Matrix = Field(default_factory=lambda: [5.0] * 4)
    mu1: Matrix = Field(default_factory=lambda: [0.5] * 4)
    mu2: Matrix = Field(default_factory=lambda: [0.5] * 4)
    Theta1_0: Vec4 = Field(default_factory=lambda: [0.0] * 4)
    Theta2_0: Vec4 = Field(default_factory=lambda: [0.0] * 4)
    Theta1_const: Vec4 = Field(default_factory=lambda: [1.0] * 4)
    Theta2_const: Vec4 = Field(default_factory=lambda: [1.0] * 4)
    boundary_layer: NonNegative = 0.0

    @field_validator("k", "kappa1", "kappa2", "Gamma1", "Gamma2", "mu1", "mu2")
    @classmethod
    def _pd(cls, v, info):
        size = 2 if info.field_name in ("k", "kappa1", "kappa2") else 4
        try:
            check_positive_definite(info.field_name, v, size)
        except MobmanInputError as exc:
            raise ValueError(str(exc).split(" ", 1)[1]) from None
        return v

    def build(self) -> ControllerGains:
        return ControllerGains(**self.model_dump())


class ControllerModel(_Strict):
    names: list[Literal["computed_torque", "robust", "robust_adaptive"]] = Field(
        default_factory=lambda: ["computed_torque", "robust", "robust_adaptive"], min_length=1
    )
    gains: GainsModel = Field(default_factory=GainsModel)


class VariantModel(_Strict):
    """Overrides of the base scenario under a name (e.g. ``faithful``, ``inertia_floor``)."""

    description: str = ""
    floors: dict[str, NonNegative] = Field(default_factory=dict)
    control_period_s: Positive | None = None
    dt_s: Positive | None = None
    mode: Literal["zoh", "continuous"] | None = None

    @field_validator("floors")
    @classmethod
    def _known(cls, v: dict) -> dict:
        for name in v:
            if name not in PARAMETER_FIELDS:
                raise ValueError(f"unknown parameter {name!r}; expected one of {sorted(PARAMETER_FIELDS)}")
        return v


class ScenarioModel(_Strict):
    name: str = "scenario"
    description: str = ""
    horizon_s: Positive = 20.0
    control_period_s: Positive = 0.01
    mode: Literal["zoh", "continuous"] = "zoh"
    default_variant: str = "baseline"
    plant: PlantModel = Field(default_factory=PlantModel)
    nominal: ParamsModel = Field(default_factory=ParamsModel)
    disturbance: DisturbanceModel = Field(default_factory=DisturbanceModel)
    reference: ReferenceModel = Field(default_factory=ReferenceModel)
    initial: InitialModel = Field(default_factory=InitialModel)
    controller: ControllerModel = Field(default_factory=ControllerModel)
    variants: dict[str, VariantModel] = Field(default_factory=lambda: {"baseline": VariantModel()})


class Scenario:
    """A validated scenario with builders for every object of the closed loop."""

    def __init__(self, model: ScenarioModel, source: str = "<scenario>") -> None:
        if model.default_variant not in model.variants:
            raise MobmanInputError(
                f"{source}: default_variant must name one of the variants {sorted(model.variants)}, "
                f"got {model.default_variant!r}"
            )
        self.model = model
        self.source = source
        self.gains = model.controller.gains.build()
        self.nominal = model.nominal.build()
        model.plant.actual.build()  # validate the schedule now, not mid-run

    @property
    def name(self) -> str:
        return self.model.name

    @property
    def variants(self) -> list[str]:
        return list(self.model.variants)

    def variant(self, name: str) -> VariantModel:
        try:
            return self.model.variants[name]
        except KeyError:
            raise MobmanInputError(f"variant must be one of {sorted(self.model.variants)}, got {name!r}") from None

    def control_period(self, variant: str) -> float:
        return self.variant(variant).control_period_s or self.model.control_period_s

    def mode(self, variant: str) -> str:
        return self.variant(variant).mode or self.model.mode

    def schedule(self, variant: str) -> ParameterSchedule:
        return self.model.plant.actual.build(self.variant(variant).floors)

    def disturbance(self) -> SinusoidalDisturbance:
        return self.model.disturbance.build()

    def reference(self) -> Reference:
        return self.model.reference.build()

    def x0(self) -> np.ndarray:
        return self.model.initial.build()

    def controller(self, name: str, gains: ControllerGains | None = None) -> Controller:
        if name not in CONTROLLERS:
            raise MobmanInputError(f"controller must be one of {sorted(CONTROLLERS)}, got {name!r}")
        return CONTROLLERS[name](self.nominal, gains or self.gains)

    def plant(self, variant: str, model: str | None = None):
        """The plant of ``model`` (default: the scenario's) for ``variant``."""
        from mobman.plants import make_plant

        v = self.variant(variant)
        return make_plant(
            model or self.model.plant.model, self.schedule(variant), self.disturbance(),
            dt=v.dt_s or self.model.plant.dt_s,
        )


def _format_error(source: str, exc: ValidationError) -> str:
    err = exc.errors()[0]
    loc = ".".join(str(p) for p in err["loc"])
    msg = err["msg"]
    if err["type"] == "extra_forbidden":
        return f"{source}: unknown key '{loc}'"
    if err["type"] == "value_error":
        return f"{source}: {loc}: {msg.removeprefix('Value error, ')}"
    got = err.get("input")
    shown = repr(got) if not isinstance(got, dict) else "a table"
    return f"{source}: {loc}: {msg}, got {shown}"


def parse_scenario(data: dict, source: str = "<scenario>") -> Scenario:
    """Validate a scenario given as a dict (e.g. parsed TOML)."""
    try:
        model = ScenarioModel.model_validate(data)
    except ValidationError as exc:
        raise MobmanInputError(_format_error(source, exc)) from None
    return Scenario(model, source)


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario TOML file."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise MobmanInputError(f"scenario file {str(path)!r} cannot be read: {exc.strerror}") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise MobmanInputError(f"{path}: not valid TOML: {exc}") from None
    return parse_scenario(data, str(path))


PAPER_SCENARIO = "peng2014.toml"


def paper_scenario() -> Scenario:
    """The packaged scenario of Peng, Yu & Wang (2014), Section 6."""
    text = resources.files("mobman.scenarios").joinpath(PAPER_SCENARIO).read_text()
    return parse_scenario(tomllib.loads(text), f"mobman/scenarios/{PAPER_SCENARIO}")
