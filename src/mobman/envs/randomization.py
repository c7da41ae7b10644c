"""Parameter, disturbance and initial-state randomisation of an episode.

The syntax is the campaign spec's ``[distributions]`` table (:mod:`mobman.campaign.spec`),
as a dict: target -> distribution::

    {"plant.actual.m0": {"dist": "uniform", "low": 0.9, "high": 1.1, "relative": "factor"},
     "plant.actual.varying.I2.mean": {"dist": "normal", "mean": 1.0, "std": 0.05},
     "disturbance.amplitude.theta2": {"dist": "uniform", "low": 0.0, "high": 2.0},
     "initial.x": {"dist": "uniform", "low": -0.5, "high": 0.5, "relative": "offset"}}

Targets and distributions are those of the one target table
(:mod:`mobman.uncertainty`): every target a campaign accepts whose setter an episode has
— ``plant.actual.<p>``, ``plant.actual.varying.<p>.{mean,amplitude,omega,phase}``,
``plant.actual.floors.<p>``, ``disturbance.{amplitude,omega,phase,offset}.<ch>``
(``ch`` one of ``x, y, phi, theta1, theta2``), ``initial.<field>`` — with the same base
values and units. Distributions: ``uniform`` (``low``, ``high``), ``normal`` (``mean``,
``std``), ``truncnormal`` (``mean``, ``std``, ``low``, ``high``), ``loguniform``
(``low``, ``high``); ``relative``: ``absolute`` (default), ``factor`` or ``offset`` of
the scenario's value (``about = "nominal"``: of the controller's nominal parameter).

A value is drawn as the campaign's ``random`` design draws it: a unit point ``u`` in
``(0, 1)^d`` mapped through each distribution's inverse CDF, so an episode and a
campaign sample with the same ``u`` see the same plant (tested). For the campaign's
other families (steps, impulses, noise, reference families) pass a
:class:`mobman.campaign.spec.CampaignSpec` to the environment instead.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from mobman.errors import MobmanInputError
from mobman.uncertainty import (
    Distribution,
    Target,
    TargetContext,
    TargetError,
    expected,
    initial_state,
    parse_distribution,
    resolve,
    schedule_with,
    sinusoidal_disturbance,
)
from mobman.uncertainty import base_value as _base_value

FloatArray = npt.NDArray[np.float64]


#: one distribution (the table's; the name this module has always exported)
Dist = Distribution
_EDGE = 1e-12  # unit points are kept inside (0, 1), as the campaign keeps them


def _resolve(name: str, scenario) -> Target:
    """A target of the table that an episode can set, or one line naming it."""
    try:
        return resolve(name, TargetContext(scenario), "episode")
    except TargetError as exc:
        if exc.unknown:
            raise MobmanInputError(
                f"randomize: unknown target {name!r}{str(exc).removeprefix('unknown target')}; "
                f"expected {expected('episode')} (a CampaignSpec covers the other campaign targets)"
            ) from None
        raise MobmanInputError(f"randomize[{name!r}]: {exc}") from None


@dataclass(frozen=True)
class Randomization:
    """Validated ``target -> Distribution``, in the order given (the columns of ``u``).

    Parameters
    ----------
    distributions : dict of str to Distribution
        Target (dotted path) to its distribution.
    """

    distributions: dict[str, Distribution]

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
            The validated randomisation.

        Raises
        ------
        MobmanInputError
            A target the table does not have (or only a campaign can set), a bad
            distribution, or ``about = "nominal"`` on a target without a nominal value;
            the message names the target.
        """
        if not isinstance(spec, Mapping):
            raise MobmanInputError(
                f"randomize must be a dict of target -> distribution, got {type(spec).__name__}"
            )
        if set(spec) == {"distributions"}:
            spec = spec["distributions"]
        out = {}
        for target, raw in spec.items():
            name = str(target)
            resolved = _resolve(name, scenario)
            where = f"randomize[{name!r}]"
            dist = parse_distribution(raw, where)
            if (
                dist.about == "nominal"
                and dist.relative != "absolute"
                and not resolved.takes_nominal
            ):
                raise MobmanInputError(
                    f"{where}.about: 'nominal' applies to plant.actual.<param> and "
                    "plant.actual.varying.<param>.mean only"
                )
            out[name] = dist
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
            The value each target's ``factor`` or ``offset`` refers to
            (:meth:`references`).

        Returns
        -------
        dict of str to float
            Target to sampled value.
        """
        out = {}
        for j, (name, d) in enumerate(self.distributions.items()):
            v = float(d.ppf(np.clip(np.float64(u[j]), _EDGE, 1.0 - _EDGE)))
            out[name] = float(d.relate(v, base[name])) if d.relative != "absolute" else v
        return out

    def references(self, scenario, variant: str) -> dict[str, float]:
        """Return the value each target's ``factor`` or ``offset`` refers to.

        Parameters
        ----------
        scenario : Scenario
            The scenario.
        variant : str
            Its variant.

        Returns
        -------
        dict of str to float
            Target to its base (or, with ``about = "nominal"``, nominal) value.
        """
        about = {name: d.about for name, d in self.distributions.items()}
        return base_values(scenario, variant, self.targets, about)


def base_values(
    scenario, variant: str, targets, about: Mapping[str, str] | None = None
) -> dict[str, float]:
    """Return the scenario's value of each target.

    Parameters
    ----------
    scenario : Scenario
        The scenario.
    variant : str
        Its variant.
    targets : iterable of str
        Targets.
    about : dict of str to str, optional
        Target -> ``"nominal"`` for the controller's nominal value instead of the
        scenario's (plant parameters only); default ``"base"`` for every target.

    Returns
    -------
    dict of str to float
        Target to its value in the scenario (``phi_deg`` in degrees; no floor reads 0).
    """
    ctx = TargetContext(scenario, variant)
    out = {}
    for name in targets:
        out[name] = _base_value(ctx, _resolve(name, scenario), (about or {}).get(name, "base"))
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
        The disturbance, fields ``(5,)``.
    x0 : ndarray, shape (9,)
        Canonical initial state.
    """
    schedule = schedule_with(scenario.schedule(variant), vals)
    return schedule, sinusoidal_disturbance(scenario, vals), initial_state(scenario, vals)
