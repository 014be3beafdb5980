"""Controller and plant types by name: what `type = "..."` in a scenario's [controller] and [plant] can say.

A type is a ControllerType or a PlantType: its name, its options (a frozen dataclass of taxitest.options
fields: the keys of its table, with their defaults and ranges) and the function that builds it for a run.
The built-in types are the lines of BUILTIN_CONTROLLERS and BUILTIN_PLANTS below; another package adds its
own through the entry point groups "taxitest.controllers" and "taxitest.plants", each entry point naming a
ControllerType or PlantType object (e.g. `hold = "mypackage.hold:CONTROLLER"`). Nothing else changes for a
new type: the schema reads its table by its options, taxitest.scenario.build builds it by its function.

A type's module is imported when a scenario names it (a heavy solver is imported by the runs that use it);
the entry points are looked up only for a name that is not built in (and for the lists in messages).
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from typing import Callable

from taxitest.options import is_options, option_names

BUILTIN_CONTROLLERS = {
    "mpc_cbf": "taxitest.control.mpc_options:CONTROLLER",
    "pid_cbf": "taxitest.control.pid_cbf:CONTROLLER",
}
BUILTIN_PLANTS = {
    "unicycle": "taxitest.plants.unicycle:PLANT",
    "jsbsim": "taxitest.plants.jsbsim_plant:PLANT",
}
GROUPS = {"controller": "taxitest.controllers", "plant": "taxitest.plants"}

# What a scenario can ask of a plant besides its commands; a plant type lists those it applies (PlantType.applies)
# and the scenario is refused, naming the key, when it asks one that its plant would silently not apply.
FEATURES = {
    "force": "a constant disturbance force (disturbance.force)",
    "wind": "a wind model (disturbance.wind_model)",
    "surface": "a runway surface other than dry ([surface])",
    "loading": "a payload or fuel load ([loading])",
    "delay": "a command transport delay (actuation.delay_s)",
    "tow": "a pushback by a tug (a route from a stand)",
}


@dataclass(frozen=True)
class ControllerContext:
    """What a controller is built from: the controller's model and reference, the obstacles it is given (with the
    scenario's obstacle_margin; none when obstacle_cbf is false), its period dt [s] and the corridor half-width
    w [m]. scenario: the taxitest.scenario.schema.Scenario, for messages (scenario.where(key))."""

    model: object  # taxitest.dynamics.ModelParams
    reference: object  # taxitest.interfaces.Reference
    obstacles: tuple
    dt: float
    w: float
    scenario: object


@dataclass(frozen=True)
class ControllerType:
    """name: the value of controller.type; options: its options dataclass; build(context, options) -> a
    taxitest.interfaces.Controller."""

    name: str
    options: type
    build: Callable

    def __post_init__(self):
        if not is_options(self.options):
            raise TypeError(f"controller type {self.name!r}: options must be a dataclass, got {self.options!r}")


@dataclass(frozen=True)
class PlantType:
    """name: the value of plant.type; options: its options dataclass, which has rate_hz (the plant's step is
    1 / rate_hz) with the type's own default; build(parts, options) -> a taxitest.interfaces.Plant, parts being
    the run's taxitest.scenario.build.RunParts. applies: the FEATURES the plant applies; rate_limits: the
    [actuation] rate limits it applies; start_hold_s(aircraft): how long it stands braked at a start [s];
    provenance(parts) -> a TOML-ready dict of what the plant uses beyond the scenario and the descriptor's [model]
    (taxitest.provenance records it beside the results)."""

    name: str
    options: type
    build: Callable
    applies: frozenset = frozenset()
    rate_limits: tuple[str, ...] = ()
    start_hold_s: Callable | None = None
    provenance: Callable | None = None

    def __post_init__(self):
        if not is_options(self.options) or "rate_hz" not in option_names(self.options):
            raise TypeError(f"plant type {self.name!r}: options must be a dataclass with a rate_hz option")
        unknown = set(self.applies) - set(FEATURES)
        if unknown:
            raise TypeError(f"plant type {self.name!r}: applies {sorted(unknown)}; expected some of {list(FEATURES)}")


class UnknownType(LookupError):
    """A type name that is neither built in nor an entry point; args[0] is the list of known names."""


def controller_type(name: str) -> ControllerType:
    """The controller type of that name (UnknownType when there is none)."""
    return _find("controller", name, BUILTIN_CONTROLLERS, ControllerType)


def plant_type(name: str) -> PlantType:
    """The plant type of that name (UnknownType when there is none)."""
    return _find("plant", name, BUILTIN_PLANTS, PlantType)


def controller_types() -> dict[str, ControllerType]:
    """Every controller type, built in and from entry points, by name (an entry point that cannot be loaded is
    left out with a warning: it breaks only the scenarios that name it)."""
    return _loadable("controller", BUILTIN_CONTROLLERS, ControllerType)


def plant_types() -> dict[str, PlantType]:
    """Every plant type, built in and from entry points, by name (see controller_types)."""
    return _loadable("plant", BUILTIN_PLANTS, PlantType)


def _loadable(kind: str, builtin: dict[str, str], cls) -> dict:
    from taxitest.errors import InputError, warn_input

    out = {}
    for name in _names(kind, builtin):
        try:
            out[name] = _find(kind, name, builtin, cls)
        except InputError as exc:
            warn_input(str(exc))
    return out


def _find(kind: str, name: str, builtin: dict[str, str], cls):
    target = builtin.get(name)
    if target is None:
        target = _entry_points(kind).get(name)
    if target is None:
        raise UnknownType(_names(kind, builtin))
    try:
        value = _load(target)
    except Exception as exc:  # noqa: BLE001 - another package's entry point: its failure is said in one line
        if name in builtin:
            raise
        from taxitest.errors import InputError

        raise InputError(f"{kind} type {name!r}: its entry point {target} cannot be loaded "
                         f"({type(exc).__name__}: {exc})") from None
    if not isinstance(value, cls) or value.name != name:
        raise TypeError(f"{target} is not the {cls.__name__} named {name!r}")
    return value


def _names(kind: str, builtin: dict[str, str]) -> list[str]:
    return list(builtin) + [n for n in sorted(_entry_points(kind)) if n not in builtin]


def _entry_points(kind: str) -> dict[str, str]:
    """name -> "module:attribute" of the entry points of a kind (the installed distributions on sys.path)."""
    from importlib.metadata import entry_points

    return {ep.name: ep.value for ep in entry_points(group=GROUPS[kind])}


def _load(target: str):
    module, _, attribute = target.partition(":")
    value = importlib.import_module(module)
    for part in attribute.split("."):
        value = getattr(value, part)
    return value
