"""The scenario's traffic tables: `[[traffic]]` aircraft, `[[vehicles]]` ground vehicles, `[coordination]`.

    [[traffic]]                  # another aircraft under its own controller
    name = "b737"                # its logs are traffic/<name>.csv; "ego" is the scenario's own aircraft
    aircraft = "737"             # default: the ego's
    from = "..."; to = "..."     # or nodes = [...] or line = [[x0, y0], [x1, y1]], as in [route]
    start_time = 40.0            # [s] it stands at its start until then
    speed = 3.0                  # and the other [route] keys; default: the ego's [route] values
    cooperative = true           # it broadcasts its plan (else the others predict it at constant velocity)
    [traffic.controller]         # optional: keys over the ego's [controller] (default: the ego's; another type
                                 # inherits only the ego's keys that it has, e.g. w, not horizon)
    [traffic.plant]              # optional: keys over the ego's [plant]
    [traffic.model]              # optional: [model] overrides (default: the ego's when the aircraft is the same)

    [[vehicles]]                 # a ground vehicle on a scripted path
    name = "tug"
    path = [[x, y], ...]         # local [m]; or latlon = [[lat, lon], ...]; or nodes = [...] (airport nodes);
                                 # or service_roads = "FILE.apt.dat" with from/to (1201 node ids or names)
    speed = 3.0; start_time = 0.0; accel = 1.0; turn_radius = 3.0; length_m = 6.0; width_m = 2.5
    cooperative = false          # true: the aircraft know its scripted path (else: constant velocity)

    [coordination]
    resolution = true            # re-time references to clear conflicts before the barriers must act
    priority = "first_come"      # or a list of names, highest priority first
    runway_first = true          # crossing a runway gives way to the aircraft on it
    clearance_m = 3.0            # Δ of a pair = both bounding radii + this, unless separation_m / pairs say
    separation_m = 40.0          # optional: one Δ [m] for every pair
    pairs = {"ego~tug" = 20.0}   # optional: Δ [m] of named pairs
    buffer_m = 16.0              # optional: tracks keep Δ + this [m]; default: the pair's corridor half-widths
    hold_decel = 0.5             # [m/s²] braking into and pulling away from a hold
    max_hold_s = 600.0           # [s] the longest single hold
    cooperative = true           # the ego broadcasts its plan
    deadlock_s = 15.0            # [s] a mutual stop this long is a deadlock

Each parser of another table (route, controller, plant, model) is passed in, so that every entry is checked
by exactly the rules of the ego's tables.
"""

from __future__ import annotations

import copy
import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from taxitest.toml_input import Table
from taxitest.traffic.sizes import pair_key

EGO = "ego"
NAME_PATTERN = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,63}$")  # also a file name: traffic/<name>.csv
ROUTE_KEYS = ("from", "to", "nodes", "line", "speed", "turn_radius", "max_turn_deg", "max_lateral_accel", "decel",
              "stop_at_end", "allow_runways", "sample_dt")
MAX_TRAFFIC = 16  # aircraft besides the ego: each adds a controller and CBF rows to every other one
MAX_VEHICLES = 32
MAX_TIME_S = 4 * 3600.0  # [s] start times
MAX_SPEED = 30.0  # [m/s]
MAX_PATH_POINTS = 2_000
LOCAL_EXTENT_M = 20_000.0


@dataclass(frozen=True)
class TrafficAircraftSpec:
    name: str
    aircraft: str
    route: object  # taxitest.scenario.schema.RouteSpec
    start_time: float  # [s]
    cooperative: bool
    controller: object  # ControllerSpec
    plant: object  # PlantSpec
    model: dict[str, float]
    key: str  # dotted key for messages: traffic[0]
    raw_controller: dict
    raw_plant: dict


@dataclass(frozen=True)
class VehicleEntrySpec:
    name: str
    path: tuple[tuple[float, float], ...] | None  # local [m]
    latlon: tuple[tuple[float, float], ...] | None  # [deg]
    nodes: tuple[str, ...] | None
    service_roads: str | None
    start: str | None  # service-road node
    goal: str | None
    speed: float
    start_time: float
    accel: float
    turn_radius: float
    length_m: float
    width_m: float
    cooperative: bool  # it broadcasts its scripted path (else the aircraft predict it at constant velocity)
    key: str


@dataclass(frozen=True)
class CoordinationSpec:
    resolution: bool = True
    priority: tuple[str, ...] = ()  # empty: first come
    runway_first: bool = True
    clearance_m: float = 3.0
    separation_m: float | None = None
    pairs: tuple[tuple[str, float], ...] = ()
    buffer_m: float | None = None
    hold_decel: float = 0.5
    max_hold_s: float = 600.0
    cooperative: bool = True
    deadlock_s: float = 15.0


@dataclass(frozen=True)
class TrafficSpec:
    aircraft: tuple[TrafficAircraftSpec, ...]
    vehicles: tuple[VehicleEntrySpec, ...]
    coordination: CoordinationSpec

    @property
    def names(self) -> list[str]:
        return [EGO] + [a.name for a in self.aircraft] + [v.name for v in self.vehicles]


@dataclass(frozen=True)
class Parsers:
    """The scenario's own table readers, each taking a Table and finishing it."""

    route: Callable
    controller: Callable
    plant: Callable
    model: Callable


def without_traffic(scenario, command: str):
    """The scenario, refused with one line if it has traffic (commands that drive one aircraft only)."""
    if getattr(scenario, "traffic", None) is not None:
        from taxitest.errors import InputError

        raise InputError(f"{scenario.source}: key traffic: `taxitest {command}` drives one aircraft; this scenario has "
                         f"[[traffic]] or [[vehicles]] (run it with `taxitest run`)")
    return scenario


def parse_traffic(top: Table, raw: dict, ego_aircraft: str, parsers: Parsers,
                  base_dir: Path | None = None) -> TrafficSpec | None:
    """The traffic tables of a scenario (None when it has none). raw: the scenario's data as read (for the
    ego's [route], [controller], [plant] and [model] tables that entries default to); base_dir: the scenario
    file's folder, against which a relative service_roads path is found."""
    items = top.take("traffic", list, [])
    vehicle_items = top.take("vehicles", list, [])
    coord_table = top.table("coordination")
    if not items and not vehicle_items:
        if raw.get("coordination"):
            top.fail("coordination", "is given without [[traffic]] or [[vehicles]]; expected traffic to coordinate")
        return None
    if len(items) > MAX_TRAFFIC:
        top.fail("traffic", f"{len(items)} aircraft are too many; expected at most {MAX_TRAFFIC}")
    if len(vehicle_items) > MAX_VEHICLES:
        top.fail("vehicles", f"{len(vehicle_items)} vehicles are too many; expected at most {MAX_VEHICLES}")
    seen = {EGO: "the scenario's own aircraft"}
    aircraft = []
    for i, item in enumerate(items):
        spec = _aircraft_entry(Table(item, top.source, f"traffic[{i}]"), raw, ego_aircraft, parsers, seen)
        aircraft.append(spec)
    vehicles = [_vehicle_entry(Table(item, top.source, f"vehicles[{i}]"), seen, base_dir)
                for i, item in enumerate(vehicle_items)]
    coordination = _coordination(coord_table, set(seen))
    return TrafficSpec(tuple(aircraft), tuple(vehicles), coordination)


def _name(t: Table, seen: dict[str, str]) -> str:
    name = t.take("name", str)
    if not NAME_PATTERN.match(name):
        t.fail("name", f"{name!r} is not a usable name; expected 1 to 64 letters, digits, '_', '.', '-' "
                       "(it names the file traffic/<name>.csv), starting with a letter or digit")
    if name in seen:
        t.fail("name", f"{name!r} is already {seen[name]}; expected a name of its own")
    folded = {n.casefold(): n for n in seen}
    if name.casefold() in folded:  # traffic/b.csv and traffic/B.csv are one file where names ignore case
        other = folded[name.casefold()]
        t.fail("name", f"{name!r} is already {seen[other]} ({other!r}, in other case; file names may ignore case); "
                       "expected a name of its own")
    seen[name] = t.prefix
    return name


def _finite(t: Table, key: str, value):
    """A number the older Table.take lets through (NaN passes its bounds) refused here too."""
    if value is not None and isinstance(value, float) and not math.isfinite(value):
        t.fail(key, f"{value!r} is not finite; expected a finite number")
    return value


def _aircraft_entry(t: Table, raw: dict, ego_aircraft: str, parsers: Parsers, seen: dict) -> TrafficAircraftSpec:
    name = _name(t, seen)
    aircraft = t.take("aircraft", str, ego_aircraft)
    start_time = _finite(t, "start_time", t.take("start_time", float, 0.0, low=0.0, high=MAX_TIME_S))
    cooperative = t.take("cooperative", bool, True)
    route_raw = {k: v for k, v in copy.deepcopy(raw.get("route", {})).items()
                 if k not in ("from", "to", "nodes", "line")}
    for key in ROUTE_KEYS:
        if t.has(key):
            route_raw[key] = t.take(key, object)  # the route parser checks it
    route = parsers.route(Table(route_raw, t.source, t.prefix))
    ego_plant = raw.get("plant", {}) if isinstance(raw.get("plant"), dict) else {}
    own_plant = t.take("plant", dict, {})
    own_controller = t.take("controller", dict, {})
    controller_raw = _merged(raw.get("controller", {}), own_controller)
    plant_raw = _merged(ego_plant, own_plant)
    for table, merged, own in (("controller", controller_raw, own_controller), ("plant", plant_raw, own_plant)):
        retype(table, merged, table_type(raw, table), own)
    if "rate_hz" not in own_plant and plant_raw.get("type", "unicycle") != ego_plant.get("type", "unicycle"):
        plant_raw.pop("rate_hz", None)  # another plant type than the ego's: that type's default rate
    controller = parsers.controller(Table(controller_raw, t.source, t.key("controller")))
    plant = parsers.plant(Table(plant_raw, t.source, t.key("plant")))
    same_aircraft = aircraft == ego_aircraft
    model_raw = t.take("model", dict, copy.deepcopy(raw.get("model", {})) if same_aircraft else {})
    model = parsers.model(Table(model_raw, t.source, t.key("model")))
    ratio = plant.rate_hz / controller.rate_hz
    if round(ratio) < 1 or abs(ratio - round(ratio)) > 1e-9:
        t.fail("plant", f"rate_hz {plant.rate_hz} Hz is not a whole multiple of the controller's "
                        f"{controller.rate_hz} Hz; expected e.g. {controller.rate_hz * max(1, round(ratio))}")
    t.finish()
    return TrafficAircraftSpec(name, aircraft, route, start_time, cooperative, controller, plant, model, t.prefix,
                               controller_raw, plant_raw)


def retype(table: str, merged: dict, ego_type: str | None, own: dict) -> None:
    """An entry of another controller or plant type than the ego's inherits the ego's keys that its type has, not
    the ego's type's own options (the retype rule, taxitest.scenario.schema.drop_replaced_options); its own table's
    keys are all checked against its type."""
    from taxitest.scenario.schema import drop_replaced_options

    drop_replaced_options({table: merged}, table, ego_type, keep=set(own))


def table_type(raw: dict, table: str) -> str | None:
    from taxitest.scenario.schema import table_type as of

    return of(raw, table)


def _merged(base: dict, over: dict) -> dict:
    """base with over's keys on top, one level of sub-tables deep (e.g. [controller.pid])."""
    out = copy.deepcopy(base) if isinstance(base, dict) else {}
    for k, v in (over or {}).items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = {**out[k], **v}
        else:
            out[k] = copy.deepcopy(v)
    return out


def _points(t: Table, key: str, low: float, high: float, what: str) -> tuple[tuple[float, float], ...] | None:
    value = t.take(key, list, None)
    if value is None:
        return None
    ok = 2 <= len(value) <= MAX_PATH_POINTS and all(
        isinstance(p, list) and len(p) == 2 and all(isinstance(c, (int, float)) and not isinstance(c, bool)
                                                    and math.isfinite(c) for c in p) for p in value)
    if not ok:
        t.fail(key, f"expected a list of 2 to {MAX_PATH_POINTS} points [{what}], got {str(value)[:80]}")
    pts = tuple((float(p[0]), float(p[1])) for p in value)
    for i, p in enumerate(pts):
        if not all(low <= c <= high for c in p):
            t.fail(f"{key}[{i}]", f"{list(p)} is out of range; expected {what} within ±{high:g}")
    for i in range(1, len(pts)):
        if math.dist(pts[i - 1], pts[i]) < 1e-6:
            t.fail(f"{key}[{i}]", "repeats the point before it; expected distinct consecutive points")
    return pts


def _vehicle_entry(t: Table, seen: dict, base_dir: Path | None) -> VehicleEntrySpec:
    name = _name(t, seen)
    path = _points(t, "path", -LOCAL_EXTENT_M, LOCAL_EXTENT_M, "x, y in local metres")
    latlon = _points(t, "latlon", -180.0, 180.0, "lat, lon in degrees")
    if latlon is not None and any(abs(p[0]) > 90 for p in latlon):
        t.fail("latlon", "a latitude is beyond ±90°; expected [lat, lon] pairs in degrees")
    nodes = t.take("nodes", list, None)
    if nodes is not None:
        if not (2 <= len(nodes) <= MAX_PATH_POINTS and all(isinstance(n, str) for n in nodes)):
            t.fail("nodes", f"expected a list of at least two airport node names, got {str(nodes)[:80]}")
        nodes = tuple(nodes)
    roads = t.take("service_roads", str, None)
    if roads is not None and base_dir is not None and not Path(roads).is_absolute():
        try:
            candidate = (base_dir / roads).resolve()
            roads = str(candidate) if candidate.exists() else roads
        except OSError:  # a name too long for the file system: the reader says so
            pass
    start, goal = t.take("from", str, None), t.take("to", str, None)
    given = [k for k, v in (("path", path), ("latlon", latlon), ("nodes", nodes), ("service_roads", roads)) if v]
    if len(given) != 1:
        t.fail("path", f"give exactly one of path, latlon, nodes or service_roads; got {', '.join(given) or 'none'}")
    if roads is not None and (start is None or goal is None):
        t.fail("from" if start is None else "to", "service_roads needs from and to (1201 node ids or names)")
    if roads is None and (start is not None or goal is not None):
        t.fail("from" if start is not None else "to", "from/to go with service_roads; expected path, latlon or nodes")
    spec = VehicleEntrySpec(
        name=name, path=path, latlon=latlon, nodes=nodes, service_roads=roads, start=start, goal=goal,
        speed=_finite(t, "speed", t.take("speed", float, 3.0, low=0.1, high=MAX_SPEED)),
        start_time=_finite(t, "start_time", t.take("start_time", float, 0.0, low=0.0, high=MAX_TIME_S)),
        accel=_finite(t, "accel", t.take("accel", float, 1.0, low=0.05, high=10.0)),
        turn_radius=_finite(t, "turn_radius", t.take("turn_radius", float, 3.0, low=0.1, high=500.0)),
        length_m=_finite(t, "length_m", t.take("length_m", float, 6.0, low=0.0, high=100.0)),
        width_m=_finite(t, "width_m", t.take("width_m", float, 2.5, low=0.0, high=100.0)),
        cooperative=t.take("cooperative", bool, False),
        key=t.prefix,
    )
    t.finish()
    return spec


def _coordination(t: Table, names: set[str]) -> CoordinationSpec:
    priority = t.take("priority", object, "first_come")
    if isinstance(priority, str):
        if priority != "first_come":
            t.fail("priority", f"{priority!r}; expected \"first_come\" or a list of names, highest priority first")
        order: tuple[str, ...] = ()
    else:
        if not isinstance(priority, list) or not priority or not all(isinstance(n, str) for n in priority) \
                or len(set(priority)) != len(priority):
            t.fail("priority", f"expected a list of distinct names, got {str(priority)[:80]}")
        for n in priority:
            if n not in names:
                t.fail("priority", f"{n!r} is neither the ego nor a [[traffic]] or [[vehicles]] name; "
                                   f"expected one of {', '.join(sorted(names))}")
        order = tuple(priority)
    pairs_raw = t.take("pairs", dict, {})
    pairs, given = [], {}
    for key, value in pairs_raw.items():
        a, sep, b = key.partition("~")
        if not sep or a not in names or b not in names or a == b:
            t.fail(f"pairs.{key}", f"expected a pair of two names joined by '~' (e.g. \"ego~{sorted(names)[-1]}\") "
                                   f"from {', '.join(sorted(names))}")
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not (0 < value <= 1000) \
                or not math.isfinite(value):
            t.fail(f"pairs.{key}", f"{value!r}; expected a safe distance in metres, above 0 and at most 1000")
        same = pair_key(a, b)  # "ego~b" and "b~ego" are one pair
        if same in given:
            t.fail(f"pairs.{key}", f"is the pair already given as \"{given[same]}\"; expected each pair once")
        given[same] = key
        pairs.append((same, float(value)))
    separation = _finite(t, "separation_m", t.take("separation_m", float, None, low=0.01, high=1000.0))
    buffer = _finite(t, "buffer_m", t.take("buffer_m", float, None, low=0.0, high=1000.0))
    spec = CoordinationSpec(
        resolution=t.take("resolution", bool, True),
        priority=order,
        runway_first=t.take("runway_first", bool, True),
        clearance_m=_finite(t, "clearance_m", t.take("clearance_m", float, 3.0, low=0.0, high=100.0)),
        separation_m=separation,
        pairs=tuple(pairs),
        buffer_m=buffer,
        hold_decel=_finite(t, "hold_decel", t.take("hold_decel", float, 0.5, low=0.05, high=10.0)),
        max_hold_s=_finite(t, "max_hold_s", t.take("max_hold_s", float, 600.0, low=1.0, high=MAX_TIME_S)),
        cooperative=t.take("cooperative", bool, True),
        deadlock_s=_finite(t, "deadlock_s", t.take("deadlock_s", float, 15.0, low=1.0, high=3600.0)),
    )
    t.finish()
    return spec


def resolved_traffic(spec: TrafficSpec, resolved_route: Callable, resolved_controller: Callable,
                     resolved_plant: Callable) -> dict:
    """The traffic tables with every default filled in (None values are left out by the caller)."""
    c = spec.coordination
    return {
        "traffic": [
            {"name": a.name, "aircraft": a.aircraft, "start_time": a.start_time, "cooperative": a.cooperative,
             **{k: v for k, v in resolved_route(a.route).items() if k != "sample_dt"},
             "controller": resolved_controller(a.controller), "plant": resolved_plant(a.plant), "model": dict(a.model)}
            for a in spec.aircraft
        ],
        "vehicles": [
            {"name": v.name, "path": [list(p) for p in v.path] if v.path else None,
             "latlon": [list(p) for p in v.latlon] if v.latlon else None,
             "nodes": list(v.nodes) if v.nodes else None, "service_roads": v.service_roads, "from": v.start,
             "to": v.goal, "speed": v.speed, "start_time": v.start_time, "accel": v.accel,
             "turn_radius": v.turn_radius, "length_m": v.length_m, "width_m": v.width_m,
             "cooperative": v.cooperative}
            for v in spec.vehicles
        ],
        "coordination": {
            "resolution": c.resolution, "priority": list(c.priority) if c.priority else "first_come",
            "runway_first": c.runway_first, "clearance_m": c.clearance_m, "separation_m": c.separation_m,
            "pairs": dict(c.pairs), "buffer_m": c.buffer_m, "hold_decel": c.hold_decel, "max_hold_s": c.max_hold_s,
            "cooperative": c.cooperative, "deadlock_s": c.deadlock_s,
        },
    }
