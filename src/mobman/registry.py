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
    """A signal a controller emits at every control instant.

    The result stores it as ``SimulationResult.signals[name]`` of shape
    ``(nbatch, nt, k)``, ``k = len(labels)``.

    Parameters
    ----------
    name : str
        Key of the signal (for example ``"nu_d"``, Eq. 14).
    labels : tuple of str
        Labels of its ``k`` components (CSV column suffixes, figure legends).
    units : tuple of str
        Unit of each component (``"m/s"``, ``"rad"``, ...), as long as ``labels``.
    description : str, optional
        One line for reports.

    Raises
    ------
    MobmanInputError
        ``labels`` empty or of another length than ``units``.
    """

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
        """int: the number ``k`` of components."""
        return len(self.labels)


@dataclass(frozen=True)
class ControllerSpec:
    """A registered controller: its name, how to build it and what it emits.

    Parameters
    ----------
    name : str
        Registry key, a Python identifier (scenario files and the CLI use it).
    factory : callable
        ``factory(nominal: RobotParams, params) -> Controller``.
    params_type : type
        Its own frozen parameter dataclass; ``params_type()`` gives the defaults.
    signals : tuple of SignalSpec, optional
        What it emits besides the torques (always recorded).
    state_labels : tuple of str, optional
        Labels of its internal state (for example the adaptive estimates
        ``Theta1_hat_0..3, Theta2_hat_0..3``), empty for a static law.
    state_units : tuple of str, optional
        Unit of each state entry; empty, or as long as ``state_labels``.
    title : str, optional
        Display name; default ``name`` with ``_`` turned into spaces.
    description : str, optional
        One line for reports.

    Raises
    ------
    MobmanInputError
        ``name`` not an identifier, ``params_type`` not a dataclass, ``state_units`` of
        another length than ``state_labels``.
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
        """Build the controller.

        Parameters
        ----------
        nominal : RobotParams, optional
            The controller's nominal model; default Table 1's nominal column.
        params : params_type, optional
            Its parameters; default ``params_type()``.

        Returns
        -------
        Controller
            What ``factory(nominal, params)`` returns.

        Raises
        ------
        MobmanInputError
            ``params`` not an instance of ``params_type``.
        """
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
    """A registered plant: its name and how to build it.

    Parameters
    ----------
    name : str
        Registry key, a Python identifier.
    factory : callable
        ``factory(params, disturbance, *, dt) -> Plant`` (``dt`` only when ``has_dt``).
    title : str, optional
        Display name; default ``name``.
    description : str, optional
        One line for reports.
    extra : str or None, optional
        The optional dependency group it needs (for the install hint), e.g. ``"mujoco"``.
    has_dt : bool, optional
        Whether the factory takes the integration step ``dt``; default True.

    Raises
    ------
    MobmanInputError
        ``name`` not an identifier.
    """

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
        """Build the plant.

        Parameters
        ----------
        params : RobotParams or ParameterSchedule
            The plant's actual parameters.
        disturbance : callable, optional
            ``disturbance(t) -> (tau_d1, tau_d2)``; the factory's default when None.
        dt : float, optional
            Integration step (s); passed only when given (non-zero) and ``has_dt``.

        Returns
        -------
        Plant
            What the factory returns.
        """
        kw = {"dt": dt} if (dt and self.has_dt) else {}
        return self.factory(params, disturbance, **kw)


def _check_name(kind: str, name: str) -> None:
    if not (isinstance(name, str) and name.isidentifier()):
        raise MobmanInputError(f"{kind} name must be a Python identifier (letters, digits, _), got {name!r}")


S = TypeVar("S")


@dataclass
class Registry(Mapping[str, S], Generic[S]):
    """Name to spec, in registration order, filled also from an entry-point group.

    The entry points of ``entry_point_group`` are loaded (each imports a module that
    registers) the first time a name is missing, or the registry is iterated or sized.
    Lookup errors are :class:`~mobman.errors.MobmanInputError` naming the choices.

    Parameters
    ----------
    kind : str
        ``"controller"`` or ``"plant"``, for messages.
    entry_point_group : str
        Group of third-party registrations, e.g. ``"mobman.controllers"``.
    _specs : dict, optional
        Internal: the specs by name.
    _loaded_entry_points : bool, optional
        Internal: whether the entry points were loaded.
    """

    kind: str
    entry_point_group: str
    _specs: dict[str, S] = field(default_factory=dict)
    _loaded_entry_points: bool = False

    def register(self, spec: S, *, replace: bool = False) -> S:
        """Add a spec under its ``name``.

        Parameters
        ----------
        spec : ControllerSpec or PlantSpec
            The spec.
        replace : bool, optional
            Allow replacing a different spec of the same name; registering an equal spec
            again is always allowed.

        Returns
        -------
        ControllerSpec or PlantSpec
            ``spec``.

        Raises
        ------
        MobmanInputError
            The name is taken by a different spec and ``replace`` is False.
        """
        name = spec.name  # type: ignore[attr-defined]
        if name in self._specs and not replace and self._specs[name] != spec:
            raise MobmanInputError(f"{self.kind} {name!r} is already registered (pass replace=True to override)")
        self._specs[name] = spec
        return spec

    def unregister(self, name: str) -> None:
        """Remove a spec (nothing happens if ``name`` is not registered).

        Parameters
        ----------
        name : str
            Registry key.
        """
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
        """Return the registered names, in registration order (entry points loaded).

        Returns
        -------
        list of str
            The names.
        """
        return list(self)


CONTROLLERS: Registry[ControllerSpec] = Registry("controller", "mobman.controllers")
PLANTS: Registry[PlantSpec] = Registry("plant", "mobman.plants")


def register_controller(spec: ControllerSpec, *, replace: bool = False) -> ControllerSpec:
    """Register a controller in :data:`CONTROLLERS` (see the module docstring).

    Parameters
    ----------
    spec : ControllerSpec
        The controller.
    replace : bool, optional
        Allow replacing a different spec of the same name.

    Returns
    -------
    ControllerSpec
        ``spec``.

    Raises
    ------
    MobmanInputError
        ``spec`` not a :class:`ControllerSpec`, or its name taken.
    """
    if not isinstance(spec, ControllerSpec):
        raise MobmanInputError(f"register_controller needs a ControllerSpec, got {type(spec).__name__}")
    return CONTROLLERS.register(spec, replace=replace)


def register_plant(spec: PlantSpec, *, replace: bool = False) -> PlantSpec:
    """Register a plant in :data:`PLANTS`.

    Parameters
    ----------
    spec : PlantSpec
        The plant.
    replace : bool, optional
        Allow replacing a different spec of the same name.

    Returns
    -------
    PlantSpec
        ``spec``.

    Raises
    ------
    MobmanInputError
        ``spec`` not a :class:`PlantSpec`, or its name taken.
    """
    if not isinstance(spec, PlantSpec):
        raise MobmanInputError(f"register_plant needs a PlantSpec, got {type(spec).__name__}")
    return PLANTS.register(spec, replace=replace)


def make_controller(name: str, nominal: Any = None, params: Any = None) -> Any:
    """Build a registered controller by name.

    Parameters
    ----------
    name : str
        Registry key (``"computed_torque"``, ``"robust"``, ``"robust_adaptive"``, or one
        registered by a plugin).
    nominal : RobotParams, optional
        The controller's nominal model; default Table 1's nominal column.
    params : dataclass, optional
        The controller's parameters (its spec's ``params_type``); default its defaults.

    Returns
    -------
    Controller
        The controller.

    Raises
    ------
    MobmanInputError
        An unknown name (the message lists the choices), or ``params`` of another type.
    """
    _ensure_builtin()
    return CONTROLLERS[name].build(nominal, params)


def _ensure_builtin() -> None:
    import mobman.controllers  # noqa: F401  (registers the paper's controllers)
    import mobman.plants  # noqa: F401  (registers the plants)


def controller_names() -> list[str]:
    """Return the names of the registered controllers (built-in ones first).

    Returns
    -------
    list of str
        The names, in registration order.
    """
    _ensure_builtin()
    return CONTROLLERS.names()


def plant_names() -> list[str]:
    """Return the names of the registered plants (built-in ones first).

    Returns
    -------
    list of str
        The names, in registration order.
    """
    _ensure_builtin()
    return PLANTS.names()
