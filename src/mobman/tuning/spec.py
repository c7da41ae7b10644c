"""Tuning specs: the TOML file of :mod:`mobman.tuning` as data, validated with its campaign."""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from mobman.errors import MobmanInputError
from mobman.uncertainty import TargetError, gain_fields, resolve_gain


def _controller_gains() -> type:
    """The paper's controllers' parameter dataclass."""
    from mobman.controllers.gains import ControllerGains

    return ControllerGains


#: ControllerGains fields a search may name and their shapes, from the field metadata of
#: the one gain vocabulary (:func:`mobman.uncertainty.targets.gain_fields`); a scalar
#: search value v becomes v, [v] * n for a vector, or v * I for a matrix
GAIN_SHAPES: dict[str, tuple[int, ...]] = {
    n: f.shape for n, f in gain_fields(_controller_gains()).items()
}


def params_type(controller: str) -> type:
    """Return the parameter dataclass of a registered controller.

    Parameters
    ----------
    controller : str
        Registered name (an unknown one gives ControllerGains; the campaign refuses it).

    Returns
    -------
    type
        Its ``params_type``: the fields a search may name.
    """
    from mobman.controllers import CONTROLLERS

    if controller not in CONTROLLERS:
        return _controller_gains()
    return CONTROLLERS[controller].params_type


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


Finite = Annotated[float, Field(allow_inf_nan=False)]


class SearchRange(_Strict):
    """The search range of one gain (a scalar: matrix gains are ``value * I``).

    Parameters
    ----------
    low, high : float
        Bounds, in the gain's units.
    log : bool
        Search on a log scale (needs ``low > 0``).
    """

    low: Finite
    high: Finite
    log: bool = False

    @model_validator(mode="after")
    def _check(self):
        if not self.high > self.low:
            raise ValueError(f"high must be > low, got low = {self.low}, high = {self.high}")
        if self.log and not self.low > 0:
            raise ValueError(f"log = true needs low > 0, got {self.low}")
        return self


class ObjectiveModel(_Strict):
    """The campaign objective (see the module docstring).

    Parameters
    ----------
    error : list of str
        Per-sample metrics summed into the error (:data:`mobman.metrics.METRIC_UNITS` names).
    cvar_alpha : float
        CVaR level in ``[0, 1)``: the mean of the worst ``1 - alpha`` fraction.
    chattering : list of str
        Metrics summed into the chattering (total variations of the torques, N m).
    chattering_weight : float
        Weight of the chattering in the scalarised objective.
    failure_error : float
        Error of a failed sample.
    """

    error: list[str] = Field(default_factory=lambda: ["ss_xy_rms_m"], min_length=1)
    cvar_alpha: Annotated[float, Field(ge=0.0, lt=1.0)] = 0.8
    chattering: list[str] = Field(
        default_factory=lambda: ["tv_torque_wheels", "tv_torque_arm"], min_length=1
    )
    chattering_weight: Annotated[float, Field(ge=0.0, allow_inf_nan=False)] = 1e-6
    failure_error: Annotated[float, Field(gt=0.0, allow_inf_nan=False)] = 10.0


class TuneModel(_Strict):
    """A tuning spec as data (the TOML file; unknown keys are errors).

    Parameters
    ----------
    name : str
        Study name (also its name in ``study.db``).
    campaign : str
        A packaged example campaign name or a campaign TOML file (relative to the spec).
    controller : str
        Controller whose gains are searched.
    samples : int, optional
        Campaign samples per trial (default: the campaign's).
    horizon_s : float, optional
        Simulated time, s (default: the campaign's).
    trials : int
        Complete trials to reach.
    holdout_samples : int
        Fresh samples (campaign seed + 1) on which the best gains are checked (0: none).
    seed : int
        Seed of the sampler.
    sampler : str
        ``tpe``, ``nsga2`` or ``random``.
    objective : ObjectiveModel
        The objective.
    search : dict of str to SearchRange
        Gain name to its range.
    """

    name: str = "tuning"
    campaign: str = "paper_uncertainty"
    controller: str = "robust_adaptive"
    samples: Annotated[int, Field(ge=1, le=100_000)] | None = None
    horizon_s: Annotated[float, Field(gt=0, allow_inf_nan=False)] | None = None
    trials: Annotated[int, Field(ge=1, le=100_000)] = 40
    holdout_samples: Annotated[int, Field(ge=0, le=100_000)] = 0
    seed: Annotated[int, Field(ge=0)] = 0
    sampler: Literal["tpe", "nsga2", "random"] = "tpe"
    objective: ObjectiveModel = Field(default_factory=ObjectiveModel)
    search: dict[str, SearchRange] = Field(min_length=1)


@dataclass
class TuneSpec:
    """A validated tuning spec with its campaign.

    Parameters
    ----------
    model : TuneModel
        The spec.
    campaign : CampaignSpec
        The campaign whose samples every trial runs.
    source : str
        Where the spec came from (for messages).
    campaign_data : dict, optional
        The campaign's data as used (for the hold-out campaign).
    campaign_path : Path, optional
        The campaign file.
    allow_imports : bool
        Whether the base scenario may import its plug-ins.
    """

    model: TuneModel
    campaign: Any
    source: str
    campaign_data: dict | None = None
    campaign_path: Path | None = None
    allow_imports: bool = False

    def holdout(self):
        """Return the hold-out campaign: ``holdout_samples`` fresh samples (campaign seed + 1).

        Returns
        -------
        CampaignSpec or None
            ``None`` when the spec asks for no hold-out check.
        """
        from mobman.campaign.spec import parse_campaign

        n = self.model.holdout_samples
        if not n or self.campaign_data is None:
            return None
        data = {
            **self.campaign_data,
            "samples": n,
            "seed": int(self.campaign_data.get("seed", 0)) + 1,
        }
        return parse_campaign(
            data,
            f"{self.campaign_path} (hold-out)",
            base_dir=self.campaign_path.parent,
            allow_imports=self.allow_imports,
        )

    @property
    def name(self) -> str:
        """str: The study's name."""
        return self.model.name


def _format_error(source: str, exc: ValidationError) -> str:
    """One line for pydantic's first error, naming the dotted field."""
    err = exc.errors()[0]
    loc = ".".join(str(p) for p in err["loc"])
    if err["type"] == "extra_forbidden":
        return f"{source}: unknown key '{loc}'"
    msg = err["msg"].removeprefix("Value error, ")
    got = err.get("input")
    return f"{source}: {loc}: {msg}" + ("" if err["type"] == "value_error" else f", got {got!r}")


def parse_tune(
    data: dict, source: str = "<tune>", *, base_dir: Path | None = None, allow_imports: bool = False
) -> TuneSpec:
    """Validate a tuning spec given as a dict (parsed TOML).

    Parameters
    ----------
    data : dict
        The spec.
    source : str
        Where it came from (for messages).
    base_dir : Path, optional
        Folder a relative campaign file is looked up in (default: the working directory).
    allow_imports : bool
        Let the campaign's base scenario import its plug-ins.

    Returns
    -------
    TuneSpec
        The validated spec.

    Raises
    ------
    MobmanInputError
        An invalid field, a gain the controller does not have, an unknown metric, a
        campaign that cannot be read or is invalid; one line naming the field.
    """
    from mobman.campaign import example_spec
    from mobman.campaign.spec import parse_campaign
    from mobman.metrics import METRIC_UNITS

    try:
        model = TuneModel.model_validate(data)
    except ValidationError as exc:
        raise MobmanInputError(_format_error(source, exc)) from None
    for name in model.search:
        try:
            resolve_gain(name, params_type(model.controller))
        except TargetError as exc:
            raise MobmanInputError(f"{source}: search.{name}: {exc}") from None
    for group in ("error", "chattering"):
        for metric in getattr(model.objective, group):
            if metric not in METRIC_UNITS:
                raise MobmanInputError(
                    f"{source}: objective.{group}: unknown metric {metric!r}; "
                    f"expected one of {sorted(METRIC_UNITS)}"
                )
    path = Path(model.campaign)
    if path.suffix != ".toml":
        path = example_spec(model.campaign)
        if not path.exists():
            raise MobmanInputError(
                f"{source}: campaign: no packaged example {model.campaign!r} and not a .toml file"
            )
    elif not path.is_absolute():
        path = (base_dir or Path.cwd()) / path
    try:
        cdata = tomllib.loads(path.read_text())
    except OSError as exc:
        raise MobmanInputError(
            f"{source}: campaign: {str(path)!r} cannot be read: {exc.strerror}"
        ) from None
    cdata["controllers"] = [model.controller]
    cdata.pop("grid", None)
    if model.samples is not None:
        cdata["samples"] = model.samples
    if model.horizon_s is not None:
        cdata["horizon_s"] = model.horizon_s
    if cdata.get("design", "random") == "saltelli":
        cdata["design"] = "random"  # a Saltelli design serves sensitivity analysis, not tuning
    spec = parse_campaign(cdata, str(path), base_dir=path.parent, allow_imports=allow_imports)
    return TuneSpec(model, spec, source, cdata, path, allow_imports)


def load_tune(path: str | Path, *, allow_imports: bool = False) -> TuneSpec:
    """Read and validate a tuning spec TOML file.

    Parameters
    ----------
    path : str or Path
        The spec file.
    allow_imports : bool
        Let the campaign's base scenario import its plug-ins.

    Returns
    -------
    TuneSpec
        The validated spec.

    Raises
    ------
    MobmanInputError
        An unreadable file, invalid TOML, or any error of :func:`parse_tune`.
    """
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except OSError as exc:
        raise MobmanInputError(
            f"tuning spec {str(path)!r} cannot be read: {exc.strerror}"
        ) from None
    except tomllib.TOMLDecodeError as exc:
        raise MobmanInputError(f"{path}: not valid TOML: {exc}") from None
    return parse_tune(data, str(path), base_dir=path.parent, allow_imports=allow_imports)
