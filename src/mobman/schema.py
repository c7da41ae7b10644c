"""Schemas derived from dataclass field metadata: every parameter vocabulary declared once.

A parameter dataclass (:class:`~mobman.params.RobotParams`,
:class:`~mobman.controllers.gains.ControllerGains`, a registered controller's parameter
table) declares each field's unit, shape, bounds and meaning next to the field itself::

    m0: float = field(default=40.0, metadata=meta("kg", (), (1e-6, None), "platform mass"))

and everything else reads that one declaration: :func:`field_info` for campaign and tuning
targets (``field_info(ControllerGains)["kappa1"].shape == (2, 2)``), :func:`model_for`
for the strict pydantic schema of a scenario's TOML table, the dataclass's own
``__post_init__`` checks.

Metadata keys (all optional except where a schema is wanted, then ``shape``):

``unit`` : str
    SI unit of the value (``"kg"``, ``"m"``, ``"kg m^2"``, ``"1/s"``; ``""`` when none).
``shape`` : tuple of int
    Shape of one value (``()`` scalar, ``(4,)`` vector, ``(2, 2)`` matrix); a batch
    adds a leading axis in the Python API, never in a scenario file.
``bounds`` : (low, high) or None
    Closed interval of every entry, ``None`` on a side for unbounded.
``exclusive`` : bool
    The low bound itself is refused (``> low`` instead of ``>= low``).
``doc`` : str
    One line: what the value is.
``check`` : callable ``(name, value) -> object``
    A further check of the whole value (e.g. positive definiteness) that raises
    :class:`~mobman.errors.MobmanInputError` with a message starting with ``name``.
``choices`` : tuple of str
    The admissible words of a string field.

This module is on floor 1: it imports only :mod:`mobman.errors` and the standard
library at import time; pydantic is imported inside :func:`model_for` so that
``import mobman`` does not load it.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import typing
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from typing import Any

from mobman.errors import MobmanInputError

Bounds = tuple[float | None, float | None]


def meta(unit: str, shape: tuple[int, ...], bounds: Bounds | None, doc: str,
         **extra: object) -> dict:
    """Return the metadata dictionary of one parameter field.

    Parameters
    ----------
    unit : str
        SI unit (``""`` for none).
    shape : tuple of int
        Shape of one value (no batch axis).
    bounds : (float or None, float or None) or None
        Closed interval of every entry; ``None`` for unbounded.
    doc : str
        One line: what the value is.
    **extra : object
        Further keys (``exclusive``, ``check``, ``choices``; see the module docstring).

    Returns
    -------
    dict
        ``{"unit", "shape", "bounds", "doc", **extra}``, for ``dataclasses.field(metadata=...)``.

    Raises
    ------
    MobmanInputError
        A shape that is not a tuple of non-negative ints, or an unknown extra key.
    """
    if not isinstance(shape, tuple) or not all(isinstance(n, int) and n >= 0 for n in shape):
        raise MobmanInputError(f"shape must be a tuple of non-negative ints, got {shape!r}")
    unknown = sorted(set(extra) - {"exclusive", "check", "choices"})
    if unknown:
        raise MobmanInputError(
            f"unknown metadata key {unknown[0]!r}; expected exclusive, check or choices")
    return {"unit": unit, "shape": shape, "bounds": bounds, "doc": doc, **extra}


@dataclass(frozen=True)
class FieldInfo:
    """What one field of a parameter dataclass is, read from its metadata.

    Parameters
    ----------
    name : str
        The field's name.
    unit : str
        SI unit (``""`` when none or not declared).
    shape : tuple of int
        Shape of one value (no batch axis); from the metadata, else from the default.
    bounds : (float or None, float or None) or None
        Closed interval of every entry (``None``: none declared).
    doc : str
        One line (``""`` when not declared).
    default : object
        The default value (``default_factory`` called), ``dataclasses.MISSING`` when the
        field has none.
    exclusive : bool
        The low bound itself is refused.
    check : callable or None
        Further check of the whole value, ``(name, value) -> object``.
    choices : tuple of str or None
        The admissible words of a string field.
    declared : bool
        True when the field carries ``shape`` metadata (a schema is generated from it);
        False for a plain dataclass field (its type hint is used).
    """

    name: str
    unit: str
    shape: tuple[int, ...]
    bounds: Bounds | None
    doc: str
    default: object
    exclusive: bool = False
    check: Callable[[str, object], object] | None = None
    choices: tuple[str, ...] | None = None
    declared: bool = False

    @property
    def kind(self) -> str:
        """str: ``"bool"``, ``"choice"`` (a string field) or ``"number"`` (numbers of ``shape``)."""
        if isinstance(self.default, bool):
            return "bool"
        if self.choices is not None or isinstance(self.default, str):
            return "choice"
        return "number"

    def describe_bound(self) -> str:
        """Return the bound as words, e.g. ``"> 0"``, ``">= 1e-06"``, ``"in [0, 1]"``, ``""``.

        Returns
        -------
        str
            The admissible range of every entry (``""`` when unbounded).
        """
        if self.bounds is None:
            return ""
        low, high = self.bounds
        if low is not None and high is not None:
            return f"in {'(' if self.exclusive else '['}{low:g}, {high:g}]"
        if low is not None:
            return f"{'>' if self.exclusive else '>='} {low:g}"
        return f"<= {high:g}" if high is not None else ""


def _default(f: dataclasses.Field) -> object:
    if f.default is not dataclasses.MISSING:
        return f.default
    if f.default_factory is not dataclasses.MISSING:
        return f.default_factory()
    return dataclasses.MISSING


def _shape_of(value: object) -> tuple[int, ...]:
    """Shape of a number, a nested list/tuple or an array-like (without importing numpy)."""
    shape = getattr(value, "shape", None)
    if isinstance(shape, tuple):
        return tuple(int(n) for n in shape)
    out: list[int] = []
    while isinstance(value, (list, tuple)):
        out.append(len(value))
        if not value:
            break
        value = value[0]
    return tuple(out)


def field_info(cls: type) -> dict[str, FieldInfo]:
    """Return what each init field of a parameter dataclass is, from its metadata.

    Parameters
    ----------
    cls : type
        A dataclass (its fields may carry the metadata of :func:`meta`).

    Returns
    -------
    dict of str to FieldInfo
        ``field name -> FieldInfo``, in declaration order; fields with ``init=False``
        are left out.

    Raises
    ------
    MobmanInputError
        ``cls`` is not a dataclass.
    """
    if not (isinstance(cls, type) and dataclasses.is_dataclass(cls)):
        raise MobmanInputError(f"field_info needs a dataclass, got {cls!r}")
    out = {}
    for f in dataclasses.fields(cls):
        if not f.init:
            continue
        m: Mapping[str, Any] = f.metadata or {}
        default = _default(f)
        declared = "shape" in m
        shape = tuple(m["shape"]) if declared else (
            _shape_of(default) if default is not dataclasses.MISSING else ())
        out[f.name] = FieldInfo(
            name=f.name, unit=m.get("unit", ""), shape=shape, bounds=m.get("bounds"),
            doc=m.get("doc", ""), default=default, exclusive=bool(m.get("exclusive", False)),
            check=m.get("check"), choices=tuple(m["choices"]) if "choices" in m else None,
            declared=declared)
    return out


# --- pydantic models ----------------------------------------------------------------------


def _number_type(info: FieldInfo) -> object:
    """Annotated float with the field's bounds (pydantic's own messages name the bound)."""
    from pydantic import Field

    kw: dict[str, object] = {"allow_inf_nan": False}
    if info.bounds is not None:
        low, high = info.bounds
        if low is not None:
            kw["gt" if info.exclusive else "ge"] = low
        if high is not None:
            kw["le"] = high
    return typing.Annotated[float, Field(**kw)]


def _matrix_validator(info: FieldInfo) -> Callable[[object], list]:
    """Validator of an ``(n, n)`` field given as a list of rows or its ``n`` diagonal entries.

    pydantic's union of ``list[float] | list[list[float]]`` would name the branch in the
    error location (``kappa1.list[float].0``); one plain validator keeps the field's name
    and says both admissible forms.
    """
    n = info.shape[0]
    forms = f"a {n}x{n} matrix or its {n} diagonal entries"

    def number(x: object) -> bool:
        return isinstance(x, (int, float)) and not isinstance(x, bool)

    def validate(value: object) -> list:
        # pydantic turns a ValueError (not a TypeError) into its one-line ValidationError
        rows = list(value) if isinstance(value, (list, tuple)) else None
        if rows is None:
            raise ValueError(f"must be {forms} (a list), got {value!r}")
        if all(number(x) for x in rows):
            flat, shape = rows, (len(rows),)
        elif all(isinstance(r, (list, tuple)) and all(number(x) for x in r) for r in rows):
            flat = [x for r in rows for x in r]
            lengths = sorted({len(r) for r in rows})
            if len(lengths) > 1:
                raise ValueError(f"must be {forms}, got rows of lengths {lengths}")
            shape = (len(rows), lengths[0] if lengths else 0)
        else:
            raise ValueError(f"must be numbers, got {value!r}")
        if not all(math.isfinite(x) for x in flat):
            raise ValueError(f"must be finite numbers, got {value!r}")
        if shape not in ((n,), (n, n)):
            raise ValueError(f"must be {forms}, got shape {shape}")
        if len(shape) == 1:
            return [float(x) for x in rows]
        return [[float(x) for x in r] for r in rows]

    return validate


def _checked(info: FieldInfo) -> Callable[[object], object]:
    """After-validator running the field's own ``check`` (a MobmanInputError becomes a
    ValueError whose message drops the leading name: the location already names it)."""

    def run(value: object) -> object:
        try:
            info.check(info.name, value)  # type: ignore[misc]
        except MobmanInputError as exc:
            text = str(exc)
            raise ValueError(text.removeprefix(info.name).lstrip(" :")) from None
        return value

    return run


def _annotation(info: FieldInfo, hint: object) -> object:
    """The pydantic type of one field: from its metadata when declared, else its hint."""
    from pydantic import AfterValidator, Field, PlainValidator

    if not info.declared:
        return hint
    kind = info.kind
    if kind == "bool":
        return bool
    if kind == "choice":
        return typing.Literal[tuple(info.choices)] if info.choices else str  # type: ignore[misc]
    elem = _number_type(info)
    if info.shape == ():
        out: object = elem
    elif len(info.shape) == 1:
        n = info.shape[0]
        out = typing.Annotated[list[elem], Field(min_length=n, max_length=n)]  # type: ignore
    elif len(info.shape) == 2 and info.shape[0] == info.shape[1]:
        out = typing.Annotated[Any, PlainValidator(_matrix_validator(info))]
    else:
        raise MobmanInputError(
            f"{info.name}: no schema for shape {info.shape}; expected (), (n,) or (n, n)")
    if info.check is not None:
        out = typing.Annotated[out, AfterValidator(_checked(info))]
    return out


def _model_default(info: FieldInfo) -> object:
    """A default as plain data (lists, not arrays): a model's dump is validated again when
    a table overrides part of it."""
    value = info.default
    if value is dataclasses.MISSING:
        return ...
    if info.declared and hasattr(value, "tolist"):
        value = value.tolist()
        if len(info.shape) == 2 and isinstance(value, list):
            # a diagonal matrix is shown as its diagonal, the form the scenario files use
            n = len(value)
            if all(value[i][j] == 0 for i in range(n) for j in range(n) if i != j):
                value = [value[i][i] for i in range(n)]
    return value


# Cached: pydantic's create_model costs tens of milliseconds for a table of 18 fields, and a
# campaign or a test suite builds the same controller's table for every scenario it loads.
# The key is the class object itself, so a redefined dataclass gets a model of its own.
@functools.cache
def model_for(cls: type, *, name: str | None = None, exclude: tuple[str, ...] = (),
              base: type | None = None, doc: str | None = None) -> type:
    """Return a strict pydantic model of a parameter dataclass, generated from its metadata.

    Strict: unknown keys are refused, a bool or a string is never a number, NaN and inf
    are refused, shapes and bounds are those of the metadata (a square matrix may be
    given as its diagonal entries), a field's ``check`` runs after its type. A field
    without ``shape`` metadata (a user's plain dataclass) is validated by its type hint.

    Parameters
    ----------
    cls : type
        The dataclass.
    name : str, optional
        The model's class name; default ``cls.__name__ + "Model"``.
    exclude : tuple of str, optional
        Fields left out of the model (set elsewhere in a scenario).
    base : type, optional
        A pydantic ``BaseModel`` subclass to derive from (it carries the configuration);
        default a strict, frozen base with ``extra="forbid"``.
    doc : str, optional
        The model's docstring; default one naming ``cls``.

    Returns
    -------
    type
        A pydantic model class; its fields are the dataclass's init fields (less
        ``exclude``) with the same defaults (arrays as lists). The same arguments give
        the same class (cached).

    Raises
    ------
    MobmanInputError
        ``cls`` is not a dataclass, or a declared shape has no schema.
    """
    from pydantic import ConfigDict, create_model

    infos = field_info(cls)
    try:
        hints = typing.get_type_hints(cls)
    except (NameError, TypeError, AttributeError):  # an unresolvable hint: validated as Any
        hints = {}
    fields_ = {}
    for fname, info in infos.items():
        if fname in exclude:
            continue
        fields_[fname] = (_annotation(info, hints.get(fname, Any)), _model_default(info))
    if base is None:
        config = ConfigDict(extra="forbid", frozen=True, strict=True, arbitrary_types_allowed=True)
        model = create_model(name or f"{cls.__name__}Model", __config__=config, **fields_)
    else:
        model = create_model(name or f"{cls.__name__}Model", __base__=base, **fields_)
    model.__doc__ = doc or (f"Strict schema of :class:`{cls.__module__}.{cls.__qualname__}` "
                           "(from its field metadata).")
    return model


def parameters_doc(cls: type, *, exclude: Iterable[str] = (), header: bool = True,
                   indent: str = "    ") -> str:
    """Write the numpydoc ``Parameters`` entries of ``cls``'s fields from their metadata.

    A generated schema has the fields of its dataclass, so its documentation is generated
    from the same declaration (meaning, unit, shape) instead of being copied by hand.

    Parameters
    ----------
    cls : type
        A dataclass whose fields carry :func:`meta`.
    exclude : iterable of str, optional
        Fields left out (as in :func:`model_for`).
    header : bool, optional
        Start with the ``Parameters`` heading; False to continue an existing section.
    indent : str, optional
        Indentation of the lines (that of the docstring they are appended to).

    Returns
    -------
    str
        The lines, each ending in a newline.
    """
    skip = set(exclude)
    lines = [f"{indent}Parameters", f"{indent}----------"] if header else []
    for name, info in field_info(cls).items():
        if name in skip:
            continue
        kind = "array_like" if info.shape else "float"
        if info.choices:
            kind = "{" + ", ".join(repr(c) for c in info.choices) + "}"
        shape = f", shape ``{info.shape}``" if info.shape else ""
        unit = f" ({info.unit})" if info.unit else ""
        lines.append(f"{indent}{name} : {kind}{shape}, optional")
        lines.append(f"{indent}    {(info.doc or name).rstrip('.')}{unit}.")
    return "\n".join(lines) + "\n"


def build_dataclass(where: str, cls: type, values: Mapping[str, object]) -> object:
    """Validate a table against ``model_for(cls)`` and build the dataclass from it.

    TOML arrays of undeclared fields become tuples (a user's ``tuple[float, float]``);
    declared array fields keep the container of their default (tuple or list).

    Parameters
    ----------
    where : str
        How messages name the table (e.g. ``"controller.params.pd_gravity"``).
    cls : type
        The dataclass.
    values : mapping of str to object
        The table's keys and values.

    Returns
    -------
    object
        An instance of ``cls``.

    Raises
    ------
    MobmanInputError
        A schema error (one line, naming the key) or a value ``cls`` rejects.
    """
    from pydantic import ValidationError

    infos = field_info(cls)
    model = model_for(cls)
    plain = {k: tuple(v) if isinstance(v, list) and k in infos and not infos[k].declared else v
             for k, v in values.items()}
    try:
        checked = model.model_validate(plain)
    except ValidationError as exc:
        raise MobmanInputError(format_error(where, exc)) from None
    kw = {}
    for k in infos:
        v = getattr(checked, k)
        if infos[k].declared and isinstance(infos[k].default, tuple) and isinstance(v, list):
            v = tuple(tuple(x) if isinstance(x, list) else x for x in v)
        kw[k] = v
    try:
        return cls(**kw)
    except MobmanInputError as exc:
        raise MobmanInputError(f"{where}: {exc}") from None
    except (TypeError, ValueError) as exc:
        raise MobmanInputError(f"{where}: {exc}") from None


def format_error(source: str, exc: Any) -> str:
    """Return a pydantic ``ValidationError`` as one line naming the key.

    Parameters
    ----------
    source : str
        Prefix (the file or table).
    exc : pydantic.ValidationError
        The error; its first entry is shown.

    Returns
    -------
    str
        ``"<source>: unknown key '<loc>'"``, ``"<source>: <loc>: <message>"`` or
        ``"<source>: <loc>: <message>, got <input>"``.
    """
    err = exc.errors()[0]
    loc = ".".join(str(p) for p in err["loc"])
    msg = err["msg"]
    if err["type"] == "extra_forbidden":
        return f"{source}: unknown key '{loc}'"
    if err["type"] == "value_error":
        text = msg.removeprefix("Value error, ")
        # a whole-model check has no location: its message names the key itself
        return f"{source}: {loc}: {text}" if loc else f"{source}: {text}"
    got = err.get("input")
    shown = repr(got) if not isinstance(got, dict) else "a table"
    return f"{source}: {loc}: {msg}, got {shown}"
