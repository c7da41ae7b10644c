"""Registries of controllers and plants: the one place where their names are declared.

A controller or a plant is one module plus one registration (the pattern of
Gymnasium's ``register`` / ``make``)::

    from mobman.registry import ControllerSpec, SignalSpec, register_controller
    register_controller(ControllerSpec(
        name="pd_gravity", factory=pd_gravity_controller, params_type=PDGains,
        signals=(SignalSpec("e_arm", ("e_link1", "e_link2"), ("rad", "rad")),),
        title="PD + nominal gravity"))

The scenario schema (controller names and their parameter tables), the CLI's choices,
the result's columns, the reports and the figures read these registries. Third-party
packages register through the entry-point groups ``mobman.controllers`` and
``mobman.plants`` (each entry point names a module to import, which registers).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from typing import Any, Generic, TypeVar

from mobman.errors import MobmanInputError


@dataclass(frozen=True)
class SignalSpec:
    """A signal a controller emits at every control instant: ``name`` and the labels and
    units of its ``k`` components (the result stores it as ``(nbatch, nt, k)``)."""

    name: str
    labels: tuple[str, ...]
    units: tuple[str, ...]
    description: str = ""

    def __post_init__(self) -> None:
        if len(self.labels) != len(self.units) or not self.labels:
            raise MobmanInputError(
                f"signal {self.name!r}: labels and units must be non-empty and of equal length, "
                f"got {len(self.labels)} labels and {len(self.units)} units"
            )

    @property
    def size(self) -> int:
        return len(self.labels)


@dataclass(frozen=True)
class ControllerSpec:
    """A registered controller.

    ``factory(nominal: RobotParams, params) -> Controller``; ``params_type`` is its own
    frozen parameter dataclass (``params_type()`` gives the defaults); ``signals`` what it
    emits (besides the torques, always recorded); ``state_labels`` the labels of its
    internal state (e.g. the adaptive estimates), empty for a static law.
    """

    name: str
    factory: Callable[..., Any]
    params_type: type
    signals: tuple[SignalSpec, ...] = ()
    state_labels: tuple[str, ...] = ()
    state_units: tuple[str, ...] = ()
    title: str = ""
    description: str = ""

    def __post_init__(self) -> None:
        _check_name("controller", self.name)
        if not dataclasses.is_dataclass(self.params_type):
            raise MobmanInputError(f"controller {self.name!r}: params_type must be a dataclass, got {self.params_type!r}")
        if self.state_units and len(self.state_units) != len(self.state_labels):
            raise MobmanInputError(f"controller {self.name!r}: state_units must match state_labels")
        object.__setattr__(self, "title", self.title or self.name.replace("_", " "))

    def build(self, nominal: Any = None, params: Any = None) -> Any:
        """The controller with ``nominal`` parameters (default Table 1 nominal) and ``params``
        (default ``params_type()``)."""
        from mobman.params import TABLE1_NOMINAL

        if params is not None and not isinstance(params, self.params_type):
            raise MobmanInputError(
                f"params for controller {self.name!r} must be a {self.params_type.__name__}, got {type(params).__name__}"
            )
        ctrl = self.factory(TABLE1_NOMINAL if nominal is None else nominal,
                            self.params_type() if params is None else params)
        return ctrl


@dataclass(frozen=True)
class PlantSpec:
    """A registered plant: ``factory(params, disturbance, *, dt) -> Plant``; ``extra``
    names the optional dependency group it needs (for the install hint)."""

    name: str
    factory: Callable[..., Any]
    title: str = ""
    description: str = ""
    extra: str | None = None
    has_dt: bool = True  # the factory takes the integration step

    def __post_init__(self) -> None:
        _check_name("plant", self.name)
        object.__setattr__(self, "title", self.title or self.name)

    def build(self, params: Any, disturbance: Any = None, *, dt: float | None = None) -> Any:
        kw = {"dt": dt} if (dt and self.has_dt) else {}
        return self.factory(params, disturbance, **kw)


def _check_name(kind: str, name: str) -> None:
    if not (isinstance(name, str) and name.isidentifier()):
        raise MobmanInputError(f"{kind} name must be a Python identifier (letters, digits, _), got {name!r}")


S = TypeVar("S")


@dataclass
class Registry(Mapping[str, S], Generic[S]):
    """Name -> spec, in registration order. Lookup errors name the choices."""

    kind: str
    entry_point_group: str
    _specs: dict[str, S] = field(default_factory=dict)
    _loaded_entry_points: bool = False

    def register(self, spec: S, *, replace: bool = False) -> S:
        name = spec.name  # type: ignore[attr-defined]
        if name in self._specs and not replace and self._specs[name] != spec:
            raise MobmanInputError(f"{self.kind} {name!r} is already registered (pass replace=True to override)")
        self._specs[name] = spec
        return spec

    def unregister(self, name: str) -> None:
        self._specs.pop(name, None)

    def _load_entry_points(self) -> None:
        if self._loaded_entry_points:
            return
        self._loaded_entry_points = True
        from importlib.metadata import entry_points

        for ep in entry_points(group=self.entry_point_group):
            ep.load()  # the module registers itself

    def __getitem__(self, name: str) -> S:
        if name not in self._specs:
            self._load_entry_points()
        try:
            return self._specs[name]
        except KeyError:
            raise MobmanInputError(f"{self.kind} must be one of {list(self._specs)}, got {name!r}") from None

    def __iter__(self) -> Iterator[str]:
        self._load_entry_points()
        return iter(list(self._specs))

    def __len__(self) -> int:
        self._load_entry_points()
        return len(self._specs)

    def __contains__(self, name: object) -> bool:
        if name not in self._specs:
            self._load_entry_points()
        return name in self._specs

    def names(self) -> list[str]:
        return list(self)


CONTROLLERS: Registry[ControllerSpec] = Registry("controller", "mobman.controllers")
PLANTS: Registry[PlantSpec] = Registry("plant", "mobman.plants")


def register_controller(spec: ControllerSpec, *, replace: bool = False) -> ControllerSpec:
    """Register a controller (see the module docstring)."""
    if not isinstance(spec, ControllerSpec):
        raise MobmanInputError(f"register_controller needs a ControllerSpec, got {type(spec).__name__}")
    return CONTROLLERS.register(spec, replace=replace)


def register_plant(spec: PlantSpec, *, replace: bool = False) -> PlantSpec:
    """Register a plant."""
    if not isinstance(spec, PlantSpec):
        raise MobmanInputError(f"register_plant needs a PlantSpec, got {type(spec).__name__}")
    return PLANTS.register(spec, replace=replace)


def make_controller(name: str, nominal: Any = None, params: Any = None) -> Any:
    """A registered controller by name."""
    _ensure_builtin()
    return CONTROLLERS[name].build(nominal, params)


def _ensure_builtin() -> None:
    import mobman.controllers  # noqa: F401  (registers the paper's controllers)
    import mobman.plants  # noqa: F401  (registers the plants)


def controller_names() -> list[str]:
    _ensure_builtin()
    return CONTROLLERS.names()


def plant_names() -> list[str]:
    _ensure_builtin()
    return PLANTS.names()
