"""Scenarios are data: a TOML file describes plant, controllers, references, disturbance,
initial state, horizon and named variants. Validation is strict (pydantic, unknown keys
forbidden, NaN/inf rejected, physical bounds, positive-definite gains) and every error
is one line naming the field, what was expected and what was given.

The paper's scenario ships as ``mobman/scenarios/peng2014.toml`` (:func:`paper_scenario`).
"""

from __future__ import annotations

import dataclasses
import math
import re
import tomllib
from importlib import resources
from pathlib import Path
from typing import Annotated, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator

from mobman.controllers import Controller
from mobman.controllers.gains import ControllerGains, check_positive_definite
from mobman.plants.base import check_substeps
from mobman.registry import CONTROLLERS, controller_names, plant_names
from mobman.disturbances import SinusoidalDisturbance
from mobman.errors import MobmanInputError
from mobman.params import PARAMETER_FIELDS, ParameterSchedule, RobotParams, Sinusoid
from mobman.references import Reference, Signal, SinusoidArmReference, UnicycleReference

Finite = Annotated[float, Field(allow_inf_nan=False)]
Positive = Annotated[float, Field(gt=0, allow_inf_nan=False)]
#: Strictly positive physical sizes: below 1e-6 the model's 1/r^2 terms lose all precision.
Size = Annotated[float, Field(ge=1e-6, allow_inf_nan=False)]
NonNegative = Annotated[float, Field(ge=0, allow_inf_nan=False)]
Vec2 = Annotated[list[Finite], Field(min_length=2, max_length=2)]
Vec4 = Annotated[list[NonNegative], Field(min_length=4, max_length=4)]
Vec5 = Annotated[list[Finite], Field(min_length=5, max_length=5)]
Matrix = list[Finite] | list[list[Finite]]


class _Strict(BaseModel):
    # strict: no silent coercion (a boolean or a string where a number belongs is an error)
    model_config = ConfigDict(extra="forbid", frozen=True, strict=True)


class ParamsModel(_Strict):
    """Schema of the ``[nominal]`` table: physical parameters (SI), Table 1 nominal by default.

    Parameters
    ----------
    m0 : float, optional
        Platform mass (kg), > 0; default 40.
    m1, m2 : float, optional
        Link masses (kg), >= 0; default 6, 4.
    l1, l2 : float, optional
        Link lengths (m), >= 0; default 1.1, 0.8.
    r : float, optional
        Drive-wheel radius (m), >= 1e-6; default 0.1.
    R : float, optional
        Half the track width (m), >= 1e-6; default 0.15.
    d : float, optional
        Distance from the axle midpoint G to the arm base C (m), >= 0; default 0.3.
    Iw : float, optional
        Wheel spin inertia (kg m^2), >= 0; default 2.
    I0, I1, I2 : float, optional
        Platform yaw and link inertias (kg m^2), >= 0; default 2, 1, 1.
    g : float, optional
        Gravity (m/s^2), > 0; default 9.81.
    """

    m0: Positive = 40.0
    m1: NonNegative = 6.0
    m2: NonNegative = 4.0
    l1: NonNegative = 1.1
    l2: NonNegative = 0.8
    r: Size = 0.1
    R: Size = 0.15
    d: NonNegative = 0.3
    Iw: NonNegative = 2.0
    I0: NonNegative = 2.0
    I1: NonNegative = 1.0
    I2: NonNegative = 1.0
    g: Positive = 9.81

    def build(self) -> RobotParams:
        """Return the parameters as a :class:`~mobman.params.RobotParams`.

        Returns
        -------
        RobotParams
            The validated parameters.

        Raises
        ------
        MobmanInputError
            A value :class:`~mobman.params.RobotParams` rejects (e.g. ``r`` below 1e-6).
        """
        return RobotParams(**self.model_dump())


class SinusoidModel(_Strict):
    """Schema of one ``plant.actual.varying.<field>`` table: ``mean + amplitude sin(omega t + phase)``.

    Parameters
    ----------
    mean : float
        Mean, in the parameter's unit.
    amplitude : float, optional
        Amplitude, same unit; default 0.
    omega : float, optional
        Angular frequency (rad/s); default 0.
    phase : float, optional
        Phase (rad); default 0.
    """

    mean: Finite
    amplitude: Finite = 0.0
    omega: Finite = 0.0
    phase: Finite = 0.0


class ActualParamsModel(ParamsModel):
    """Schema of ``[plant.actual]``: the plant's constant parameters, time variations and floors.

    Parameters
    ----------
    m0 : float, optional
        Platform mass (kg), > 0; default 40.
    m1, m2 : float, optional
        Link masses (kg), >= 0; default 6, 4.
    l1, l2 : float, optional
        Link lengths (m), >= 0; default 1.1, 0.8.
    r : float, optional
        Drive-wheel radius (m), >= 1e-6; default 0.1.
    R : float, optional
        Half the track width (m), >= 1e-6; default 0.15.
    d : float, optional
        Distance from the axle midpoint G to the arm base C (m), >= 0; default 0.3.
    Iw : float, optional
        Wheel spin inertia (kg m^2), >= 0; default 2.
    I0, I1, I2 : float, optional
        Platform yaw and link inertias (kg m^2), >= 0; default 2, 1, 1.
    g : float, optional
        Gravity (m/s^2), > 0; default 9.81.
    varying : dict of str to SinusoidModel, optional
        Parameters that vary in time, by field name.
    floors : dict of str to float, optional
        Lower bounds (>= 0) applied after the variation, by field name.
    """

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
        """Return the actual parameters as a :class:`~mobman.params.ParameterSchedule`.

        Parameters
        ----------
        extra_floors : dict of str to float, optional
            Floors added over ``floors`` (a variant's), in the fields' units.

        Returns
        -------
        ParameterSchedule
            The schedule.

        Raises
        ------
        MobmanInputError
            Parameters or a schedule the :mod:`mobman.params` classes reject (e.g. a
            variation below zero).
        """
        base = RobotParams(**self.model_dump(exclude={"varying", "floors"}))
        return ParameterSchedule(
            base=base,
            varying={k: Sinusoid(s.mean, s.amplitude, s.omega, s.phase) for k, s in self.varying.items()},
            floors={**self.floors, **(extra_floors or {})},
        )


class PlantModel(_Strict):
    """Schema of ``[plant]``: which plant, its integration step and its actual parameters.

    Parameters
    ----------
    model : str, optional
        Registered plant name; default ``"paper"``.
    dt_s : float, optional
        Integration step (s), > 0; default 0.005.
    actual : ActualParamsModel, optional
        The plant's actual parameters.
    """

    model: str = "paper"
    dt_s: Positive = 0.005
    actual: ActualParamsModel = Field(default_factory=ActualParamsModel)

    @field_validator("model")
    @classmethod
    def _registered(cls, v: str) -> str:
        names = plant_names()
        if v not in names:
            raise ValueError(f"must be one of {names}, got {v!r}")
        return v


class DisturbanceModel(_Strict):
    """Schema of ``[disturbance]``: ``offset + amplitude sin(omega t + phase)`` on ``[x, y, phi, theta1, theta2]``.

    Parameters
    ----------
    amplitude : list of 5 float, optional
        Amplitudes (N, N, N m, N m, N m); default zeros.
    omega : list of 5 float, optional
        Angular frequencies (rad/s); default ones.
    phase : list of 5 float, optional
        Phases (rad); default zeros.
    offset : list of 5 float, optional
        Constant parts (N, N, N m, N m, N m); default zeros.
    """

    amplitude: Vec5 = Field(default_factory=lambda: [0.0] * 5)
    omega: Vec5 = Field(default_factory=lambda: [1.0] * 5)
    phase: Vec5 = Field(default_factory=lambda: [0.0] * 5)
    offset: Vec5 = Field(default_factory=lambda: [0.0] * 5)

    def build(self) -> SinusoidalDisturbance:
        """Return the disturbance.

        Returns
        -------
        SinusoidalDisturbance
            With ``(5,)`` fields.
        """
        return SinusoidalDisturbance(*(np.array(getattr(self, k)) for k in ("amplitude", "omega", "phase", "offset")))


class SignalModel(_Strict):
    """Schema of ``reference.platform.v`` and ``.omega``: ``mean + amplitude sin(rate t + phase)``.

    Parameters
    ----------
    mean : float, optional
        Mean (m/s or rad/s); default 0.
    amplitude : float, optional
        Amplitude, same unit; default 0.
    rate : float, optional
        Angular frequency (rad/s); non-zero when ``amplitude`` is; default 0.
    phase : float, optional
        Phase (rad); default 0.
    """

    mean: Finite = 0.0
    amplitude: Finite = 0.0
    rate: Finite = 0.0
    phase: Finite = 0.0


class PlatformRefModel(_Strict):
    """Schema of ``[reference.platform]``: the unicycle reference of C (paper values by default).

    Parameters
    ----------
    x0, y0 : float, optional
        Start of C (m); default 2, 2.
    phi0_deg : float, optional
        Start heading (degrees); default 45.
    v : SignalModel, optional
        Forward speed ``v_r(t)`` (m/s); default constant 0.5.
    omega : SignalModel, optional
        Yaw rate ``omega_r(t)`` (rad/s); default 0.
    """

    x0: Finite = 2.0
    y0: Finite = 2.0
    phi0_deg: Finite = 45.0
    v: SignalModel = Field(default_factory=lambda: SignalModel(mean=0.5))
    omega: SignalModel = Field(default_factory=SignalModel)


class ArmRefModel(_Strict):
    """Schema of ``[reference.arm]``: ``q_rd = offset + amplitude sin(rate t + phase)`` per joint.

    Parameters
    ----------
    amplitude : list of 2 float, optional
        Amplitudes (rad); default ``[1, 1]``.
    rate : list of 2 float, optional
        Angular frequencies (rad/s); default ``[1, 1]``.
    phase : list of 2 float, optional
        Phases (rad); default ``[0, pi/2]`` (the paper's ``[sin t, cos t]``).
    offset : list of 2 float, optional
        Constant parts (rad); default ``[0, 0]``.
    """

    amplitude: Vec2 = Field(default_factory=lambda: [1.0, 1.0])
    rate: Vec2 = Field(default_factory=lambda: [1.0, 1.0])
    phase: Vec2 = Field(default_factory=lambda: [0.0, math.pi / 2])
    offset: Vec2 = Field(default_factory=lambda: [0.0, 0.0])


class ReferenceModel(_Strict):
    """Schema of ``[reference]``: platform and arm references.

    Parameters
    ----------
    platform : PlatformRefModel, optional
        Reference of C.
    arm : ArmRefModel, optional
        Joint reference.
    """

    platform: PlatformRefModel = Field(default_factory=PlatformRefModel)
    arm: ArmRefModel = Field(default_factory=ArmRefModel)

    def build(self) -> Reference:
        """Return the reference (platform reference with ``d = 0``, the printed one).

        Returns
        -------
        Reference
            Platform and arm references; :meth:`Scenario.reference` sets ``d`` for
            ``tracking = "axle"``.

        Raises
        ------
        MobmanInputError
            A signal with a non-zero amplitude and a zero rate.
        """
        p = self.platform
        sig = lambda s: Signal(s.mean, s.amplitude, s.rate, s.phase)  # noqa: E731
        plat = UnicycleReference(p.x0, p.y0, math.radians(p.phi0_deg), sig(p.v), sig(p.omega))
        a = self.arm
        arm = SinusoidArmReference(tuple(a.amplitude), tuple(a.rate), tuple(a.phase), tuple(a.offset))
        return Reference(plat, arm)


class InitialModel(_Strict):
    """Schema of ``[initial]``: the initial state (paper values by default).

    Parameters
    ----------
    q : list of 5 float, optional
        ``[x, y, phi_deg, theta1, theta2]`` (m, m, degrees, rad, rad); default
        ``[3, 1, 0, 0.5, 0.5]``.
    nu : list of 2 float, optional
        ``[v, omega]`` (m/s, rad/s); default zeros.
    qr_dot : list of 2 float, optional
        Joint rates (rad/s); default zeros.
    """

    q: Vec5 = Field(default_factory=lambda: [3.0, 1.0, 0.0, 0.5, 0.5])
    nu: Vec2 = Field(default_factory=lambda: [0.0, 0.0])
    qr_dot: Vec2 = Field(default_factory=lambda: [0.0, 0.0])

    def build(self) -> np.ndarray:
        """Return the canonical initial state (heading converted to radians).

        Returns
        -------
        ndarray, shape ``(9,)``
            ``[x, y, phi, theta1, theta2, v, omega, theta1_dot, theta2_dot]``
            (m, m, rad, rad, rad, m/s, rad/s, rad/s, rad/s).
        """
        q = list(self.q)
        q[2] = math.radians(q[2])
        return np.concatenate([q, self.nu, self.qr_dot])


class GainsModel(_Strict):
    """Schema of ``[controller.gains]``: the gains of the paper's three controllers.

    Matrices are given as a full matrix (list of rows) or as their diagonal entries; see
    :class:`~mobman.controllers.gains.ControllerGains` for the meaning and units.

    Parameters
    ----------
    k1, k2, k3 : float, optional
        Kinematic gains of Eq. (14) (1/s, rad/m^2, 1/m), > 0; default 10, 5, 4.
    k : list of float or list of list of float, optional
        Arm filter gain (1/s), 2x2 positive definite; default diagonal ``[5, 5]``.
    kappa1 : list of float or list of list of float, optional
        Eq. (41) feedback, 2x2 positive definite; default diagonal ``[50, 50]``.
    kappa2 : list of float or list of list of float, optional
        Eq. (42) feedback, 2x2 positive definite; default diagonal ``[150, 150]``.
    Gamma1, Gamma2 : list of float or list of list of float, optional
        Adaptation gains of Eqs. (47)-(48), 4x4 positive definite; default diagonal 5.
    mu1, mu2 : list of float or list of list of float, optional
        Sigma-modification of Eqs. (47)-(48), 4x4 positive definite; default diagonal 0.5.
    Theta1_0, Theta2_0 : list of 4 float, optional
        Initial adaptive estimates (>= 0); default zeros.
    Theta1_const, Theta2_const : list of 4 float, optional
        Constant bounds of the robust baseline (>= 0); default ones.
    boundary_layer : float, optional
        0: ``sign`` as printed; > 0: saturation width; default 0.
    """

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
        """Return the gains (``tracking`` and ``coriolis`` at their defaults).

        Returns
        -------
        ControllerGains
            The validated gains.
        """
        return ControllerGains(**self.model_dump())


class ControllerModel(_Strict):
    """Schema of ``[controller]``: which controllers run, their gains and parameters.

    Parameters
    ----------
    names : list of str, optional
        Controllers to run (names from :data:`mobman.registry.CONTROLLERS`, no
        duplicates, at least one); default the paper's three.
    tracking : {"printed", "axle"}, optional
        How to track the platform reference: ``printed`` as in the paper (default),
        ``axle`` for curved paths (see ``ControllerGains.tracking``).
    coriolis : bool, optional
        Robust laws: add the nominal ``C11bar nu`` to Eq. (43); default False.
    gains : GainsModel, optional
        Gains of the paper's three controllers.
    params : dict of str to dict, optional
        ``params.<name>``: parameters of a registered controller (fields of its own
        parameter dataclass; for the paper's three, gains overriding ``gains``).
    """

    names: list[str] = Field(default_factory=lambda: ["computed_torque", "robust", "robust_adaptive"], min_length=1)
    tracking: Literal["printed", "axle"] = "printed"
    coriolis: bool = False
    gains: GainsModel = Field(default_factory=GainsModel)
    params: dict[str, dict] = Field(default_factory=dict)

    @field_validator("names")
    @classmethod
    def _registered(cls, v: list[str]) -> list[str]:
        known = controller_names()
        for name in v:
            if name not in known:
                raise ValueError(f"unknown controller {name!r}; expected one of {known}")
        dup = sorted({n for n in v if v.count(n) > 1})
        if dup:
            raise ValueError(f"duplicate controller names {dup}")
        return v

    @field_validator("params")
    @classmethod
    def _params_known(cls, v: dict) -> dict:
        known = controller_names()
        for name in v:
            if name not in known:
                raise ValueError(f"unknown controller {name!r}; expected one of {known}")
        return v


_FILE_SAFE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,63}$")


def _variant_name(name: str) -> str:
    if not _FILE_SAFE.match(name) or name.endswith("."):
        raise ValueError(
            f"variant name {name!r} cannot be used in file names; expected letters, digits, '_', '-', '.' "
            "(starting with a letter or digit, at most 64 characters)"
        )
    return name


class VariantModel(_Strict):
    """Schema of one ``[variants.<name>]`` table: overrides of the base scenario under a name.

    For example ``faithful`` or ``inertia_floor``. The name must be usable in file names.

    Parameters
    ----------
    description : str, optional
        One line for reports.
    floors : dict of str to float, optional
        Floors (>= 0) on actual parameters, by field name, added to ``plant.actual.floors``.
    control_period_s : float, optional
        Control period (s), > 0; default the scenario's.
    dt_s : float, optional
        Plant integration step (s), > 0; default ``plant.dt_s``.
    mode : {"zoh", "continuous"}, optional
        Controller mode; default the scenario's.
    """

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
    """Schema of a whole scenario file (strict: unknown keys, coercions, NaN and inf are errors).

    Parameters
    ----------
    name : str, optional
        Non-empty name; default ``"scenario"``.
    description : str, optional
        One line for reports.
    imports : list of str, optional
        Modules to import first (they register controllers or plants).
    horizon_s : float, optional
        Simulated time (s), > 0; default 20.
    control_period_s : float, optional
        Control period (s), > 0; default 0.01 (the paper's 100 Hz).
    mode : {"zoh", "continuous"}, optional
        Controller mode: sampled with zero-order hold (default) or continuous.
    default_variant : str, optional
        Variant run by default; default ``"baseline"``.
    plant : PlantModel, optional
        ``[plant]``.
    nominal : ParamsModel, optional
        ``[nominal]``: the controllers' parameters.
    disturbance : DisturbanceModel, optional
        ``[disturbance]``.
    reference : ReferenceModel, optional
        ``[reference]``.
    initial : InitialModel, optional
        ``[initial]``.
    controller : ControllerModel, optional
        ``[controller]``.
    variants : dict of str to VariantModel, optional
        Named variants, at least one, names usable in file names; default one
        ``baseline`` without overrides.
    """

    name: str = "scenario"
    description: str = ""
    imports: list[str] = Field(default_factory=list)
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

    @field_validator("variants")
    @classmethod
    def _variant_names(cls, v: dict) -> dict:
        if not v:
            raise ValueError("at least one variant is needed")
        for name in v:
            _variant_name(name)
        return v

    @field_validator("name")
    @classmethod
    def _name(cls, v: str) -> str:
        if not v.strip():
            raise ValueError("must not be empty")
        return v


#: Sections a scenario file must have (an empty file or a missing section is an error, not
#: a silent default).
REQUIRED_SECTIONS = ("plant", "nominal", "reference", "initial", "controller")


class Scenario:
    """A validated scenario with builders for every object of the closed loop.

    Every cross-field check (a variant's control period against its plant step and the
    horizon, the actual schedule with each variant's floors, every controller's
    parameters) runs here, at load time.

    Parameters
    ----------
    model : ScenarioModel
        The validated schema.
    source : str, optional
        Where it came from (file name), prefixed to messages.
    base_dir : pathlib.Path, optional
        The scenario's folder, searched first for its ``imports``.

    Raises
    ------
    MobmanInputError
        A ``default_variant`` that is not a variant, or any failed check; the message
        starts with ``source``.
    """

    def __init__(self, model: ScenarioModel, source: str = "<scenario>", base_dir: Path | None = None) -> None:
        if model.default_variant not in model.variants:
            raise MobmanInputError(
                f"{source}: default_variant must name one of the variants {sorted(model.variants)}, "
                f"got {model.default_variant!r}"
            )
        self.model = model
        self.source = source
        self.base_dir = base_dir
        try:
            self.gains = model.controller.gains.build().replace(tracking=model.controller.tracking,
                                                                coriolis=model.controller.coriolis)
            self.nominal = model.nominal.build()
            model.plant.actual.build()  # validate the schedule now, not mid-run
            self._params = {name: self._build_params(name) for name in model.controller.names}
            for v in model.variants:  # every cross-field check at load time
                self._check_variant(v)
        except MobmanInputError as exc:
            raise MobmanInputError(f"{source}: {exc}") from None

    def _check_variant(self, name: str) -> None:
        vm = self.model.variants[name]
        period = self.control_period(name)
        dt = vm.dt_s or self.model.plant.dt_s
        if vm.control_period_s is None and vm.dt_s is None:
            try:
                check_substeps(self.model.control_period_s, self.model.plant.dt_s)
            except MobmanInputError:
                raise MobmanInputError(
                    f"control_period_s {self.model.control_period_s} s must be a whole multiple of plant.dt_s "
                    f"{self.model.plant.dt_s} s (ratio {self.model.control_period_s / self.model.plant.dt_s:.6g})"
                ) from None
        if self.mode(name) == "continuous" and self.model.plant.model == "mujoco":
            raise MobmanInputError(f"variants.{name}.mode: 'continuous' needs an ODE plant, plant.model is 'mujoco'")
        try:
            check_substeps(period, dt)
        except MobmanInputError:
            raise MobmanInputError(
                f"variants.{name}: control_period_s {period} s must be a whole multiple of dt_s {dt} s "
                f"(ratio {period / dt:.6g})"
            ) from None
        try:
            check_substeps(self.model.horizon_s, period, name="control period")
        except MobmanInputError:
            raise MobmanInputError(
                f"variants.{name}: horizon_s {self.model.horizon_s} s must be a whole multiple of the "
                f"control period {period} s"
            ) from None
        self.model.plant.actual.build(vm.floors)

    def _build_params(self, name: str):
        spec = CONTROLLERS[name]
        given = self.model.controller.params.get(name)
        if spec.params_type is ControllerGains:
            if given:
                try:
                    gm = GainsModel.model_validate({**self.model.controller.gains.model_dump(), **given})
                except ValidationError as exc:
                    raise MobmanInputError(_format_error(f"controller.params.{name}", exc)) from None
                return gm.build().replace(tracking=self.model.controller.tracking, coriolis=self.model.controller.coriolis)
            return self.gains
        return _build_dataclass(f"controller.params.{name}", spec.params_type, given or {})

    def __getstate__(self) -> dict:
        return self.__dict__

    def __setstate__(self, state: dict) -> None:  # in a worker process: register plugins again
        self.__dict__.update(state)
        import_plugins(self.model.imports, self.base_dir)

    @property
    def name(self) -> str:
        """str: the scenario's name."""
        return self.model.name

    @property
    def variants(self) -> list[str]:
        """list of str: the variant names, in file order."""
        return list(self.model.variants)

    @property
    def controllers(self) -> list[str]:
        """list of str: the controllers to run (``controller.names``)."""
        return list(self.model.controller.names)

    def variant(self, name: str) -> VariantModel:
        """Return the overrides of one variant.

        Parameters
        ----------
        name : str
            Variant name.

        Returns
        -------
        VariantModel
            Its table.

        Raises
        ------
        MobmanInputError
            An unknown variant (the message lists the choices).
        """
        try:
            return self.model.variants[name]
        except KeyError:
            raise MobmanInputError(f"variant must be one of {sorted(self.model.variants)}, got {name!r}") from None

    def control_period(self, variant: str) -> float:
        """Return the control period of a variant.

        Parameters
        ----------
        variant : str
            Variant name.

        Returns
        -------
        float
            The variant's ``control_period_s``, else the scenario's (s).

        Raises
        ------
        MobmanInputError
            An unknown variant.
        """
        return self.variant(variant).control_period_s or self.model.control_period_s

    def dt(self, variant: str) -> float:
        """Return the plant integration step of a variant.

        Parameters
        ----------
        variant : str
            Variant name.

        Returns
        -------
        float
            The variant's ``dt_s``, else ``plant.dt_s`` (s).

        Raises
        ------
        MobmanInputError
            An unknown variant.
        """
        return self.variant(variant).dt_s or self.model.plant.dt_s

    def mode(self, variant: str) -> str:
        """Return the controller mode of a variant.

        Parameters
        ----------
        variant : str
            Variant name.

        Returns
        -------
        str
            ``"zoh"`` or ``"continuous"``: the variant's, else the scenario's.

        Raises
        ------
        MobmanInputError
            An unknown variant.
        """
        return self.variant(variant).mode or self.model.mode

    def schedule(self, variant: str) -> ParameterSchedule:
        """Return the plant's actual parameters for a variant.

        Parameters
        ----------
        variant : str
            Variant name.

        Returns
        -------
        ParameterSchedule
            ``plant.actual`` with the variant's floors over its own.

        Raises
        ------
        MobmanInputError
            An unknown variant.
        """
        return self.model.plant.actual.build(self.variant(variant).floors)

    def disturbance(self) -> SinusoidalDisturbance:
        """Return the scenario's disturbance.

        Returns
        -------
        SinusoidalDisturbance
            ``(5,)`` fields shared by the batch.
        """
        return self.model.disturbance.build()

    def reference(self) -> Reference:
        """Return the scenario's reference.

        With ``controller.tracking = "axle"`` the platform reference is a virtual robot's
        trajectory: ``d`` is set to the nominal ``d``.

        Returns
        -------
        Reference
            Platform and arm references.
        """
        ref = self.model.reference.build()
        if self.model.controller.tracking == "axle":  # a virtual robot's trajectory (same d)
            ref = dataclasses.replace(ref, platform=dataclasses.replace(ref.platform, d=self.nominal.d))
        return ref

    def x0(self) -> np.ndarray:
        """Return the initial state.

        Returns
        -------
        ndarray, shape ``(9,)``
            ``[x, y, phi, theta1, theta2, v, omega, theta1_dot, theta2_dot]``
            (m, m, rad, rad, rad, m/s, rad/s, rad/s, rad/s).
        """
        return self.model.initial.build()

    def controller(self, name: str, gains=None) -> Controller:
        """Build a registered controller with the scenario's nominal parameters and its parameters.

        Parameters
        ----------
        name : str
            Registered controller name.
        gains : object, optional
            Parameters overriding the scenario's (an instance of the controller's
            ``params_type``, e.g. :class:`ControllerGains`).

        Returns
        -------
        Controller
            The controller.

        Raises
        ------
        MobmanInputError
            An unknown controller, or ``gains`` of another type.
        """
        spec = CONTROLLERS[name]
        params = gains if gains is not None else self._params.get(name) or self._build_params(name)
        return spec.build(self.nominal, params)

    def check(self, *, variants: list[str] | None = None, plant: str | None = None,
              horizon: float | None = None) -> None:
        """Run every check that ``mobman run`` makes before simulating, without simulating.

        Each controller can be built, no (variant, controller) run has an absurd step
        count or recording size (:func:`mobman.simulation.check_run_size`), and the
        plant's optional dependency is installed.

        Parameters
        ----------
        variants : list of str, optional
            Variants to check; default all.
        plant : str, optional
            Registered plant name; default the scenario's ``plant.model``.
        horizon : float, optional
            Simulated time (s); default the scenario's ``horizon_s``.

        Raises
        ------
        MobmanInputError
            An unknown variant, controller or plant, a horizon or period that is not a
            whole multiple of the next step, or an absurd run size.
        MissingExtraError
            The plant needs an optional dependency that is not installed.
        """
        from mobman.simulation import check_run_size

        horizon = horizon or self.model.horizon_s
        for v in variants or self.variants:
            self.variant(v)
            period, dt = self.control_period(v), self.dt(v)
            nsteps = check_substeps(horizon, period, name="control period")
            substeps = check_substeps(period, dt)
            for c in self.controllers:
                ctrl = self.controller(c)
                width = 13 + sum(sp.size for sp in ctrl.signals) + ctrl.state_size
                try:
                    check_run_size(1, nsteps, substeps, width, 1)
                except MobmanInputError as exc:
                    raise MobmanInputError(f"{self.source}: variants.{v}: {exc}") from None
        name = plant or self.model.plant.model
        from mobman.registry import PLANTS

        spec = PLANTS[name]
        if spec.extra:  # optional dependency: say so now, not after the other runs
            import importlib.util

            if importlib.util.find_spec(spec.extra) is None:
                from mobman.errors import MissingExtraError

                raise MissingExtraError(spec.extra, spec.extra, f"plant {name!r}")

    def plant(self, variant: str, model: str | None = None):
        """Build the plant for a variant.

        Parameters
        ----------
        variant : str
            Variant name (its floors and ``dt_s``).
        model : str, optional
            Registered plant name; default the scenario's ``plant.model``.

        Returns
        -------
        Plant
            The plant with the variant's schedule and the scenario's disturbance.

        Raises
        ------
        MobmanInputError
            An unknown variant or plant.
        """
        from mobman.plants import make_plant

        return make_plant(model or self.model.plant.model, self.schedule(variant), self.disturbance(), dt=self.dt(variant))


def _build_dataclass(where: str, cls: type, values: dict):
    """A parameter dataclass from a TOML table, strictly validated (pydantic, no coercion;
    TOML arrays become tuples)."""
    import typing

    from pydantic import create_model

    hints = typing.get_type_hints(cls)
    fields_ = {}
    for f in dataclasses.fields(cls):
        default = f.default if f.default is not dataclasses.MISSING else (
            f.default_factory() if f.default_factory is not dataclasses.MISSING else ...)
        fields_[f.name] = (hints.get(f.name, typing.Any), default)
    model = create_model(f"{cls.__name__}Model", __config__=ConfigDict(extra="forbid", strict=True,
                                                                        arbitrary_types_allowed=True), **fields_)
    tupled = {k: tuple(v) if isinstance(v, list) else v for k, v in values.items()}
    try:
        checked = model.model_validate(tupled)
        return cls(**{k: getattr(checked, k) for k in fields_})
    except ValidationError as exc:
        raise MobmanInputError(_format_error(where, exc)) from None
    except (TypeError, ValueError) as exc:
        raise MobmanInputError(f"{where}: {exc}") from None


def import_plugins(modules: list[str], base_dir: Path | None = None) -> None:
    """Import the scenario's ``imports`` (modules that register controllers or plants).

    Parameters
    ----------
    modules : list of str
        Module names.
    base_dir : pathlib.Path, optional
        The scenario's folder, put first on ``sys.path``.

    Raises
    ------
    MobmanInputError
        A module that cannot be imported.
    """
    import importlib
    import sys

    for name in modules:
        if base_dir is not None and str(base_dir) not in sys.path:
            sys.path.insert(0, str(base_dir))
        try:
            importlib.import_module(name)
        except ImportError as exc:
            raise MobmanInputError(f"imports: module {name!r} cannot be imported: {exc}") from None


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


def parse_scenario(data: dict, source: str = "<scenario>", base_dir: Path | None = None) -> Scenario:
    """Validate a scenario given as a dict (e.g. parsed TOML).

    Parameters
    ----------
    data : dict
        The scenario's tables; the sections of :data:`REQUIRED_SECTIONS` must be present.
    source : str, optional
        Where it came from, prefixed to messages.
    base_dir : pathlib.Path, optional
        The scenario's folder, searched first for its ``imports``.

    Returns
    -------
    Scenario
        The validated scenario.

    Raises
    ------
    MobmanInputError
        An empty scenario, a missing section, a schema error (one line naming the key)
        or a failed cross-field check.
    """
    if not isinstance(data, dict) or not data:
        raise MobmanInputError(f"{source}: the scenario is empty; expected the sections {list(REQUIRED_SECTIONS)}")
    missing = [k for k in REQUIRED_SECTIONS if k not in data]
    if missing:
        raise MobmanInputError(f"{source}: missing section [{missing[0]}] (a scenario needs {list(REQUIRED_SECTIONS)})")
    imports = data.get("imports", [])
    if isinstance(imports, list) and all(isinstance(m, str) for m in imports):
        import_plugins(imports, base_dir)
    try:
        model = ScenarioModel.model_validate(data)
    except ValidationError as exc:
        raise MobmanInputError(_format_error(source, exc)) from None
    return Scenario(model, source, base_dir)


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario TOML file.

    Parameters
    ----------
    path : str or pathlib.Path
        The file; its folder is searched first for the scenario's ``imports``.

    Returns
    -------
    Scenario
        The validated scenario.

    Raises
    ------
    MobmanInputError
        An empty path, a folder, an unreadable or non-UTF-8 file, invalid TOML, or
        anything :func:`parse_scenario` rejects.
    """
    if isinstance(path, str) and not path.strip():
        raise MobmanInputError("scenario path must not be empty")
    path = Path(path)
    try:
        raw = path.read_bytes()
    except IsADirectoryError:
        raise MobmanInputError(f"scenario file {str(path)!r} is a directory, expected a TOML file") from None
    except OSError as exc:
        raise MobmanInputError(f"scenario file {str(path)!r} cannot be read: {exc.strerror}") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise MobmanInputError(f"{path}: not a UTF-8 text file (byte {exc.start}); expected a TOML scenario") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise MobmanInputError(f"{path}: not valid TOML: {exc}") from None
    return parse_scenario(data, str(path), path.resolve().parent)


PAPER_SCENARIO = "peng2014.toml"


def paper_scenario() -> Scenario:
    """Return the packaged scenario of Peng, Yu & Wang (2014), Section 6.

    Returns
    -------
    Scenario
        ``mobman/scenarios/peng2014.toml``.
    """
    text = resources.files("mobman.scenarios").joinpath(PAPER_SCENARIO).read_text()
    return parse_scenario(tomllib.loads(text), f"mobman/scenarios/{PAPER_SCENARIO}")
