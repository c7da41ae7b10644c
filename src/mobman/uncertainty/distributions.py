"""The distributions a sampled target may follow, declared once.

:data:`KINDS` names each distribution and its parameters; :class:`Distribution` holds one
(validated by :meth:`Distribution.check`), maps unit points through its inverse CDF
(:meth:`Distribution.ppf`) and makes the value relative to a reference value
(:meth:`Distribution.relate`):

=================  ==============================  =======================================
``dist``           parameters                      inverse CDF at ``u`` in ``(0, 1)``
=================  ==============================  =======================================
``uniform``        ``low < high``                  ``low + u (high - low)``
``normal``         ``mean``, ``std > 0``           ``mean + std Phi^-1(u)``
``truncnormal``    ``mean``, ``std > 0``,          the normal's, truncated to
                   ``low < high``                  ``[low, high]``
``loguniform``     ``0 < low < high``              ``exp(log low + u (log high - log low))``
=================  ==============================  =======================================

``relative``: ``absolute`` (the value itself), ``factor`` (times the reference value) or
``offset`` (plus the reference value); ``about``: the reference value is the base
scenario's (``base``) or the controller's nominal parameter (``nominal``, plant parameters
only). The campaign spec (:mod:`mobman.campaign.spec`, a TOML schema), the Gymnasium
randomisation (:mod:`mobman.envs.randomization`, a dict) both build a
:class:`Distribution` from these names.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from mobman.errors import MobmanInputError

FloatArray = npt.NDArray[np.float64]

#: distribution name -> its parameters, in the order they are written and checked
KINDS: dict[str, tuple[str, ...]] = {
    "uniform": ("low", "high"),
    "normal": ("mean", "std"),
    "truncnormal": ("mean", "std", "low", "high"),
    "loguniform": ("low", "high"),
}
#: how a sampled value relates to the target's reference value
RELATIVE = ("absolute", "factor", "offset")
#: which reference value ``factor`` and ``offset`` refer to
ABOUT = ("base", "nominal")


@dataclass(frozen=True)
class Distribution:
    """One distribution of a sampled target.

    Parameters
    ----------
    kind : str
        A name of :data:`KINDS`.
    params : dict of str to float
        Its parameters (``low``/``high``, ``mean``/``std``), in the target's units (or
        dimensionless for ``relative = "factor"``).
    relative : str
        ``absolute``, ``factor`` or ``offset``.
    about : str
        ``base`` or ``nominal``.
    """

    kind: str
    params: Mapping[str, float] = field(default_factory=dict)
    relative: str = "absolute"
    about: str = "base"

    def check(self) -> None:
        """Check the parameters against each other.

        Raises
        ------
        ValueError
            ``std <= 0``, ``high <= low``, or a log-uniform ``low <= 0`` (the message
            names the parameter and its value).
        """
        p = self.params
        if "std" in p and not p["std"] > 0:
            raise ValueError(f"std must be > 0, got {p['std']}")
        if self.kind == "loguniform" and not p["low"] > 0:
            raise ValueError(f"low must be > 0, got {p['low']}")
        if "high" in p and not p["high"] > p["low"]:
            raise ValueError(f"high must be > low, got low = {p['low']}, high = {p['high']}")

    def support(self) -> tuple[float, float]:
        """Return the range of the distribution (before ``relative``).

        Returns
        -------
        tuple of float
            ``(low, high)``; ``(-inf, inf)`` for a normal.
        """
        if self.kind == "normal":
            return -math.inf, math.inf
        return float(self.params["low"]), float(self.params["high"])

    def ppf(self, u: FloatArray | float) -> FloatArray:
        """Return the inverse CDF at unit points (before ``relative``).

        Parameters
        ----------
        u : float or ndarray, shape (n,)
            Points in ``(0, 1)``.

        Returns
        -------
        ndarray, shape of ``u``
            The quantiles, in the target's units.
        """
        from scipy import special, stats

        p = self.params
        if self.kind == "uniform":
            return p["low"] + u * (p["high"] - p["low"])
        if self.kind == "normal":
            return p["mean"] + p["std"] * special.ndtri(u)
        if self.kind == "truncnormal":
            a, b = (p["low"] - p["mean"]) / p["std"], (p["high"] - p["mean"]) / p["std"]
            # scipy's ppf can land one ulp outside the truncation near u = 0 or 1
            q = stats.truncnorm.ppf(u, a, b, loc=p["mean"], scale=p["std"])
            return np.clip(q, p["low"], p["high"])
        lo, hi = math.log(p["low"]), math.log(p["high"])
        return np.exp(lo + u * (hi - lo))

    def relate(self, value: FloatArray | float, reference: float) -> FloatArray | float:
        """Return a quantile made relative to the reference value.

        Parameters
        ----------
        value : float or ndarray
            Quantiles from :meth:`ppf`.
        reference : float
            The target's base (or nominal) value; unused for ``absolute``.

        Returns
        -------
        float or ndarray
            ``value``, ``value * reference`` or ``value + reference``.
        """
        if self.relative == "factor":
            return value * reference
        if self.relative == "offset":
            return value + reference
        return value

    def value_bounds(self, reference: float) -> tuple[float, float]:
        """Return the range of the sampled value (after ``relative``).

        Parameters
        ----------
        reference : float
            The target's base (or nominal) value; unused for ``absolute``.

        Returns
        -------
        tuple of float
            ``(lowest, highest)``; infinite where the distribution is unbounded.
        """
        lo, hi = self.support()
        if self.relative == "factor":
            a, b = lo * reference, hi * reference
            if not (math.isfinite(a) and math.isfinite(b)):
                return -math.inf, math.inf
            return min(a, b), max(a, b)
        if self.relative == "offset":
            return lo + reference, hi + reference
        return lo, hi


def _number(where: str, key: str, value: Any) -> float:
    """A finite number (bools and strings refused: TOML ``true`` is not 1)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise MobmanInputError(f"{where}.{key} must be a finite number, got {value!r}")
    return float(value)


def parse_distribution(raw: Any, where: str, *, about: tuple[str, ...] = ABOUT) -> Distribution:
    """Validate a distribution given as a dict (``{"dist": "uniform", "low": ..., ...}``).

    Parameters
    ----------
    raw : dict
        ``dist``, its parameters (:data:`KINDS`) and optionally ``relative``, ``about``.
    where : str
        How messages name the distribution (e.g. ``randomize['plant.actual.m0']``).
    about : tuple of str
        The ``about`` values the caller accepts.

    Returns
    -------
    Distribution
        The validated distribution.

    Raises
    ------
    MobmanInputError
        Not a dict, an unknown ``dist``, ``relative`` or ``about``, an unknown or
        missing parameter, a value that is not a finite number, or parameters that
        contradict each other; one line starting with ``where``.
    """
    if not isinstance(raw, Mapping):
        raise MobmanInputError(f"{where} must be a table with 'dist', got {raw!r}")
    raw = dict(raw)
    kind = raw.pop("dist", None)
    if kind not in KINDS:
        raise MobmanInputError(f"{where}.dist must be one of {list(KINDS)}, got {kind!r}")
    relative = raw.pop("relative", "absolute")
    if relative not in RELATIVE:
        raise MobmanInputError(
            f"{where}.relative must be 'absolute', 'factor' or 'offset', got {relative!r}"
        )
    ref = raw.pop("about", "base")
    if ref not in about:
        raise MobmanInputError(f"{where}.about must be one of {list(about)}, got {ref!r}")
    need = KINDS[kind]
    unknown = sorted(set(raw) - set(need))
    if unknown:
        raise MobmanInputError(
            f"{where}: unknown key {unknown[0]!r}; a {kind} distribution takes {list(need)}"
        )
    missing = [k for k in need if k not in raw]
    if missing:
        raise MobmanInputError(f"{where}: a {kind} distribution needs {missing[0]!r}")
    dist = Distribution(kind, {k: _number(where, k, raw[k]) for k in need}, relative, ref)
    try:
        dist.check()
    except ValueError as exc:
        raise MobmanInputError(f"{where}: {exc}") from None
    return dist
