"""Numbers and schedules as the report writes them: table cells, ranges, sinusoids, times.

Pure formatting of :mod:`mobman.reporting`: values in, text out, no verdicts. Every
function here is used by the report (:mod:`mobman.reporting.report`), the verdicts
(:mod:`mobman.reporting.verdicts`) or ``plants.md`` (:mod:`mobman.reporting.plants`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
import pandas as pd

from mobman.params import PARAMETER_FIELDS, Sinusoid


def cell(v) -> str:
    """Return one table cell as the report writes it.

    Parameters
    ----------
    v : bool, str, float, int or None
        The value.

    Returns
    -------
    str
        ``yes`` / ``**no**`` for a bool, the string itself, ``–`` for None or NaN, a
        float with 3 significant digits (exponent notation from 1e4), else ``str(v)``.
    """
    if isinstance(v, (bool, np.bool_)):
        return "yes" if v else "**no**"
    if isinstance(v, str):
        return v
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "–"
    if isinstance(v, float):
        return f"{v:.3g}" if abs(v) < 1e4 else f"{v:.3e}"
    return str(v)


def markdown_table(df: pd.DataFrame, columns) -> str:
    """Return rows of a table as a Markdown table.

    Parameters
    ----------
    df : pandas.DataFrame
        The rows.
    columns : sequence of tuple of (str, str)
        ``(column, heading)`` pairs, in order.

    Returns
    -------
    str
        The heading row, the separator and one row per row of ``df`` (cells by
        :func:`cell`).
    """
    head = "| " + " | ".join(c[1] for c in columns) + " |"
    sep = "|" + "|".join("---" for _ in columns) + "|"
    rows = ["| " + " | ".join(cell(r[c[0]]) for c in columns) + " |" for _, r in df.iterrows()]
    return "\n".join([head, sep, *rows])


def num(x, fmt: str = "g") -> str:
    """Return a number, or a per-sample array as one value when all agree, else its range.

    Parameters
    ----------
    x : float or array_like
        The value(s).
    fmt : str, optional
        A :func:`format` specification; default ``"g"``.

    Returns
    -------
    str
        ``"0.775"`` or ``"0.7–0.9 (per sample)"``.
    """
    a = np.asarray(x, dtype=float)
    if a.ndim == 0 or np.all(a == a.flat[0]):
        return format(float(a.flat[0]), fmt)
    return f"{format(float(a.min()), fmt)}–{format(float(a.max()), fmt)} (per sample)"


def unit_text(unit: str) -> str:
    """Return a unit with its squares as superscripts (``kg m^2`` -> ``kg m²``).

    Parameters
    ----------
    unit : str
        The unit as the parameter table spells it.

    Returns
    -------
    str
        The unit for the report.
    """
    return unit.replace("^2", "²")


def sinusoid_text(s, name: str = "I2") -> str:
    """Return a schedule as a formula: ``"I2(t) = 1 + sin 0.5t"``.

    Parameters
    ----------
    s : Sinusoid or float
        A :class:`~mobman.params.Sinusoid` (per-sample coefficients shown as ranges), or
        a constant.
    name : str, optional
        The parameter's name; default ``"I2"``.

    Returns
    -------
    str
        The formula; ``"I2 = 0.9"`` for a constant (or a sinusoid without amplitude or
        frequency), ``cos`` for a phase of pi/2.
    """
    if not isinstance(s, Sinusoid):
        return f"{name} = {num(s)}"
    mean, amp, omega, phase = (np.asarray(getattr(s, f), dtype=float)
                               for f in ("mean", "amplitude", "omega", "phase"))
    if any(a.ndim for a in (mean, amp, omega, phase)):
        return (f"{name}(t) = {num(mean)} + {num(amp)} sin({num(omega)}t + {num(phase)})"
                " (per sample)")
    mean, amp, omega, phase = float(mean), float(amp), float(omega), float(phase)
    if amp == 0.0 or omega == 0.0:
        return f"{name} = {mean + amp * math.sin(phase):g}"
    sign = "+" if amp > 0 else "-"
    coef = "" if abs(amp) == 1.0 else f"{abs(amp):g} "
    if phase == 0.0:
        arg = f"sin {omega:g}t"
    elif abs(phase - math.pi / 2) < 1e-12:
        arg = f"cos {omega:g}t"
    else:
        arg = f"sin({omega:g}t + {phase:.4g})"
    return f"{name}(t) = {mean:g} {sign} {coef}{arg}"


def time_text(t: float) -> str:
    """Return a time, as a multiple of π where it is one.

    Parameters
    ----------
    t : float
        Time (s).

    Returns
    -------
    str
        ``"3π ≈ 9.42 s"`` when ``t`` is a whole multiple of π, else ``"6.74 s"``.
    """
    n = t / math.pi
    if abs(n - round(n)) < 1e-9 and round(n) > 0:
        return f"{round(n) if round(n) != 1 else ''}π ≈ {t:.2f} s"
    return f"{t:.2f} s"


def rate_text(period_s: float) -> str:
    """Return a control period as a rate.

    Parameters
    ----------
    period_s : float
        Control period (s).

    Returns
    -------
    str
        ``"100 Hz"`` for 0.01 s.
    """
    return f"{1.0 / period_s:g} Hz"


def floors_text(floors: Mapping[str, object]) -> str:
    """Return a variant's parameter floors: ``"I2 at 0.9 kg m²"``.

    Parameters
    ----------
    floors : mapping of str to float or array_like
        ``{parameter: floor}``; a floor that is not finite everywhere (none) is left out.

    Returns
    -------
    str
        The floors, comma-separated, with the parameters' units.
    """
    return ", ".join(f"{name} at {num(v)} {unit_text(PARAMETER_FIELDS[name][0])}"
                     for name, v in floors.items()
                     if np.all(np.isfinite(np.asarray(v, dtype=float))))


def collapse(per_controller: Mapping[str, str]) -> str:
    """Return one text for all controllers when they agree, else each with its name.

    Parameters
    ----------
    per_controller : mapping of str to str
        ``{controller: text}``.

    Returns
    -------
    str
        The common text, or ``"c1: text1; c2: text2"``.
    """
    values = list(dict.fromkeys(per_controller.values()))
    if len(values) == 1:
        return values[0]
    return "; ".join(f"{c}: {v}" for c, v in per_controller.items())


def sinusoid_args(s) -> tuple:
    """Return a schedule's ``(mean, amplitude, omega, phase)``, a constant's ``(c, 0, 0, 0)``.

    The arguments of :func:`mobman.sampled_loop.time_inertia_below` and
    :func:`~mobman.sampled_loop.time_inertia_reaches`.

    Parameters
    ----------
    s : Sinusoid or float
        The schedule or the constant.

    Returns
    -------
    tuple
        Four floats or per-sample arrays.
    """
    if isinstance(s, Sinusoid):
        return (s.mean, s.amplitude, s.omega, s.phase)
    return (s, 0.0, 0.0, 0.0)
