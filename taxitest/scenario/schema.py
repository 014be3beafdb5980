"""Scenario files: strict reading into typed, fully-resolved settings.

A scenario names an airport and a route, the aircraft, the controller, the plant, disturbances and
obstacles. Every key is checked: unknown keys (with the nearest valid key), wrong types, values out of
range and missing fields are InputErrors of one line naming the file and the dotted key. `resolved`
holds the whole scenario with every default filled in; it is written beside the results.
"""

from __future__ import annotations

import copy
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

from taxitest import registry
from taxitest.actuation import ActuationSpec
from taxitest.control.options import ControllerCommon
from taxitest.dynamics import model_bounds
from taxitest.errors import InputError, warn_input
from taxitest.options import option_names, options_dict, read_options
from taxitest.plants.loading import LoadingSpec
from taxitest.plants.surface import SurfaceSpec
from taxitest.scenario import sensing_tables
from taxitest.sensors import SensorSpec
from taxitest.toml_input import Origin, Table, check_number, check_text, loads_toml, read_toml, where

DEFAULT_CONTROLLER = "mpc_cbf"  # controller.type and plant.type when not given (taxitest.registry has the types)
DEFAULT_PLANT = "unicycle"
DEFAULTS = {"controller": DEFAULT_CONTROLLER, "plant": DEFAULT_PLANT}
WIND_MODELS = ("none", "side_force", "jsbsim")
EXPECTATIONS = ("safe", "unsafe", "no_goal")  # what `taxitest batch` expects of a run (taxitest.commands.batch)

# Bounds on what a scenario may ask for; each is far beyond any real taxi run and keeps a run finite.
# [m] local coordinates (route.line, obstacles xy) lie within this of the airport's reference point
LOCAL_EXTENT_M = 20_000.0
MIN_LINE_M = 10.0  # [m] the shortest straight route.line (a shorter one "arrives" at its start)
MAX_DURATION_S = 4 * 3600.0  # [s] the longest run, given or derived from the reference
MAX_CONTROL_STEPS = 1_000_000  # rows of log.csv (duration x controller.rate_hz); about 300 MB
MAX_OBSTACLES = 50  # each obstacle adds CBF rows to every predicted step of the MPC
MAX_ROUTE_NODES = 2_000
MAX_GOAL_TOLERANCE_M = 25.0  # [m] a goal is a point on a taxiway, not a region of the airport
MAX_OBSTACLE_SPEED = 100.0  # [m/s] ground vehicles and aircraft rolling; a take-off is about 80 m/s
MAX_NAME_CHARS = 200
MAX_PATH_CHARS = 4_096
TURN_RADIUS_RANGE_M = (0.5, 1000.0)  # [m] route.turn_radius, and `plan --turn-radius`
MAX_TURN_RANGE_DEG = (0.0, 179.0)  # [deg] route.max_turn_deg, and `plan --max-turn`
MAX_SET_CHARS = 100_000  # one --set KEY=VALUE (a list of obstacles fits)


@dataclass(frozen=True)
class RouteSpec:
    """How the reference is made. Exactly one of (start, goal), nodes, or line is used."""

    start: str | None
    goal: str | None
    nodes: tuple[str, ...] | None
    line: tuple[tuple[float, float], tuple[float, float]] | None  # local [m] start and end
    speed: float  # v_ref [m/s]
    turn_radius: float | None  # q [m]; None = the aircraft's
    max_turn_deg: float | None
    max_lateral_accel: float | None  # [m/s²], enables the slow-for-turns profile
    decel: float | None  # [m/s²]
    stop_at_end: bool
    allow_runways: tuple[str, ...]
    sample_dt: float  # spacing of reference samples for obstacle placement [s]


@dataclass(frozen=True)
class ControllerSpec:
    """[controller]: its type (taxitest.registry), the keys every type has, and the type's own options."""

    kind: str
    common: ControllerCommon
    options: object  # the type's options dataclass, e.g. taxitest.control.mpc_options.MpcCbfOptions

    @property
    def rate_hz(self) -> float:
        return self.common.rate_hz

    @property
    def w(self) -> float:
        return self.common.w

    @property
    def obstacle_cbf(self) -> bool:
        return self.common.obstacle_cbf

    @property
    def obstacle_margin(self) -> float:
        return self.common.obstacle_margin


@dataclass(frozen=True)
class PlantSpec:
    """[plant]: its type (taxitest.registry) and the type's options (rate_hz among them)."""

    kind: str
    options: object

    @property
    def rate_hz(self) -> float:
        return self.options.rate_hz


@dataclass(frozen=True)
class DisturbanceSpec:
    force: tuple[float, float]  # constant force on the model [N], the paper's crosswind (local ENU)
    wind_model: str  # JSBSim plant: how a wind is applied
    wind_speed: float  # [m/s]
    wind_from_deg: float  # true direction the wind blows FROM [deg]


@dataclass(frozen=True)
class ObstacleSpec:
    name: str
    at_sample: int | None
    at_distance: float | None  # [m] along the path
    offset: float  # lateral offset from the reference, left positive [m]
    xy: tuple[float, float] | None
    latlon: tuple[float, float] | None
    velocity: tuple[float, float]
    safe_distance: float
    key: str  # dotted key for messages, e.g. obstacles[1]


@dataclass(frozen=True)
class Scenario:
    name: str
    description: str
    source: str
    duration: float | None  # [s]; None = from the reference
    seed: int
    goal_tolerance: float  # [m]
    airport: str
    aircraft: str
    route: RouteSpec
    controller: ControllerSpec
    plant: PlantSpec
    disturbance: DisturbanceSpec
    obstacles: tuple[ObstacleSpec, ...]
    model: dict[str, float]  # overrides of the aircraft's [model] (the controller's unicycle and the unicycle plant)
    plots: bool
    sensors: SensorSpec = SensorSpec()  # what the controller sees (sensing_tables.py)
    actuation: ActuationSpec = ActuationSpec()
    surface: SurfaceSpec = SurfaceSpec()
    loading: LoadingSpec = LoadingSpec()
    expect: str = "safe"  # the outcome a batch expects: safe | unsafe | no_goal (a documented failure is a finding)
    traffic: object | None = None  # taxitest.traffic.schema.TrafficSpec: other aircraft and ground vehicles
    resolved: dict = field(repr=False, compare=False, default_factory=dict)
    origin: Origin | None = field(repr=False, compare=False, default=None)

    def where(self, key: str) -> str:
        """The file or --set flag that gave a dotted key, for error messages."""
        return where(self.origin or self.source, key)


def load_scenario(path: str | Path, overrides: list[str] = ()) -> Scenario:
    """Read and check a scenario file; overrides are `dotted.key=value` (TOML values) applied first.

    An error in a value that an override gave names that --set flag, not the file. A flag that changes
    controller.type or plant.type (or a traffic entry's) leaves out the file's options of its old type that the new
    one does not have (drop_replaced_options), with a warning naming them; the resolved scenario holds what the run
    used."""
    path = Path(path)
    data = read_toml(path)
    before = _typed_tables(data)
    applied = tuple(apply_override(data, item, str(path)) for item in overrides)
    after = _typed_tables(data)
    origin = Origin(str(path), applied)
    for where_key, (old, _) in before.items():
        table, (new, values) = where_key.rsplit(".", 1)[-1], after.get(where_key, (None, None))
        if values is None or new == old or any(where_key == k or where_key.startswith((k + ".", k + "["))
                                               for k, _ in applied):
            continue  # unchanged, or the whole table given by a flag: nothing in it is the file's
        given = {key[len(where_key) + 1:].split(".")[0].split("[")[0] for key, _ in applied
                 if key.startswith(where_key + ".")}
        dropped = drop_replaced_options({table: values}, table, old, keep=given)
        if dropped:
            shown = ", ".join(f"{where_key}.{k.split('.', 1)[1]}" for k in dropped)
            warn_input(f"{where(origin, where_key + '.type')}: the file's {shown} (options of {table}.type = "
                       f"\"{old}\") are left out: they are not options of \"{new}\"")
    return parse_scenario(data, origin, base_dir=path.parent)


def _typed_tables(data: dict) -> dict[str, tuple[str | None, dict | None]]:
    """(type, raw table) of [controller], [plant] and each [[traffic]] entry's own controller and plant tables (an
    entry's type defaults to the ego's), by dotted key: what drop_replaced_options compares before and after --set."""
    out = {table: (table_type(data, table), data.get(table) if isinstance(data.get(table), dict) else None)
           for table in DEFAULTS}
    entries = data.get("traffic")
    for i, entry in enumerate(entries if isinstance(entries, list) else []):
        for table in DEFAULTS:
            own = entry.get(table) if isinstance(entry, dict) else None
            if isinstance(own, dict):
                kind = own.get("type", out[table][0])
                out[f"traffic[{i}].{table}"] = (kind if isinstance(kind, str) else None, own)
    return out


def parse_scenario(data: dict, source: str | Origin, base_dir: Path | None = None) -> Scenario:
    origin = source if isinstance(source, Origin) else Origin(str(source))
    source = origin.file
    data = copy.deepcopy(data)
    top = Table(data, origin)
    name = top.take("name", str, Path(source).stem, max_chars=MAX_NAME_CHARS)
    if not name.strip():
        top.fail("name", "is empty; expected the run's name (it names its results folder)")
    description = top.take("description", str, "")
    duration = top.take("duration", float, 0.0, low=0.0, high=MAX_DURATION_S)
    seed = top.take("seed", int, 0, low=0, high=2**32 - 1)
    goal_tolerance = top.take("goal_tolerance", float, 3.0, low=0.01, high=MAX_GOAL_TOLERANCE_M)
    if not top.has("airport"):
        top.fail("airport", 'missing; expected an airport name (e.g. airport = "KLAF") or the path of an airport file')
    airport = top.take("airport", str, max_chars=MAX_PATH_CHARS)
    aircraft = top.take("aircraft", str, "unicycle", max_chars=MAX_PATH_CHARS)
    expect = top.take("expect", str, "safe", choices=EXPECTATIONS)

    route = _route(top.table("route", required=True))
    controller = _controller(top.table("controller"))
    plant = _plant(top.table("plant"))
    disturbance = _disturbance(top.table("disturbance"))
    obstacles = _obstacles(top, origin)
    model = _model(top.table("model"))
    sensing = {
        "sensors": sensing_tables.parse_sensors(top.table("sensors")),
        "actuation": sensing_tables.parse_actuation(top.table("actuation")),
        "surface": sensing_tables.parse_surface(top.table("surface"), LOCAL_EXTENT_M),
        "loading": sensing_tables.parse_loading(top.table("loading")),
    }
    out = top.table("output")
    plots = out.take("plots", bool, True)
    out.finish()
    traffic = _traffic(top, data, aircraft, base_dir)
    top.take("provenance", dict, {})  # what produced a results folder's scenario.toml (taxitest.provenance): not input
    top.finish()

    ratio = plant.rate_hz / controller.rate_hz
    if round(ratio) < 1 or abs(ratio - round(ratio)) > 1e-9:
        raise InputError(
            f"{origin.of('plant.rate_hz')}: key plant.rate_hz: {plant.rate_hz} Hz is not a whole multiple of "
            f"controller.rate_hz {controller.rate_hz} Hz; expected e.g. {controller.rate_hz * max(1, round(ratio))}"
        )
    delay = sensing["actuation"].delay_s
    if delay and round(delay * plant.rate_hz) == 0:  # the plants and the EKF round the delay to whole steps
        raise InputError(
            f"{origin.of('actuation.delay_s')}: key actuation.delay_s: {delay:g} s rounds to no delay: the delay "
            f"line moves in plant steps ({1000.0 / plant.rate_hz:.3g} ms at {plant.rate_hz:g} Hz); expected 0 or at "
            "least one plant step"
        )
    if duration:
        check_run_length(origin, duration, controller.rate_hz, "duration")
    if not airport.strip():
        top.fail("airport", "is empty; expected an airport name (e.g. \"KLAF\") or the path of an airport file")
    if base_dir is not None and ("/" in airport or airport.endswith((".geojson", ".dat", ".xml"))):
        try:
            candidate = (base_dir / airport).resolve()
            airport = str(candidate) if candidate.exists() else airport
        except OSError:  # e.g. a name too long for the file system: the airport loader says so
            pass

    scenario = Scenario(
        name=name,
        description=description,
        source=source,
        duration=duration or None,
        seed=seed,
        goal_tolerance=goal_tolerance,
        airport=airport,
        aircraft=aircraft,
        route=route,
        controller=controller,
        plant=plant,
        disturbance=disturbance,
        obstacles=obstacles,
        model=model,
        plots=plots,
        **sensing,
        traffic=traffic,
        origin=origin,
        expect=expect,
    )
    object.__setattr__(scenario, "resolved", resolved_dict(scenario))
    return scenario


def _traffic(top: Table, data: dict, aircraft: str, base_dir: Path | None):
    """[[traffic]], [[vehicles]] and [coordination] (taxitest.traffic.schema), each entry read by this file's
    own table readers; None when the scenario has no traffic."""
    if not any(k in data for k in ("traffic", "vehicles", "coordination")):
        return None  # what parse_traffic says of it, without importing the traffic package
    from taxitest.traffic.schema import Parsers, parse_traffic

    return parse_traffic(top, data, aircraft, Parsers(_route, _controller, _plant, _model), base_dir)


def check_run_length(source, duration: float, control_rate_hz: float, key: str):
    """A run of `duration` [s] must fit MAX_DURATION_S and MAX_CONTROL_STEPS; key names what set the duration."""
    steps = duration * control_rate_hz
    if not (duration <= MAX_DURATION_S and steps <= MAX_CONTROL_STEPS):
        raise InputError(
            f"{where(source, key)}: key {key}: a run of {duration:.6g} s at {control_rate_hz:g} Hz "
            f"({steps:.3g} control steps) is too long; expected at most {MAX_DURATION_S:g} s and "
            f"{MAX_CONTROL_STEPS} control steps"
        )


def _pair(table: Table, name: str, default=..., *, low=None, high=None):
    return table.take_numbers(name, 2, default, low=low, high=high, what="numbers [a, b]")


def _route(t: Table) -> RouteSpec:
    start = t.take("from", str, None, max_chars=MAX_NAME_CHARS)
    goal = t.take("to", str, None, max_chars=MAX_NAME_CHARS)
    nodes = t.take("nodes", list, None)
    line = t.take("line", list, None)
    chosen = [k for k, v in (("from/to", start or goal), ("nodes", nodes), ("line", line)) if v]
    if len(chosen) != 1:
        t.fail("from", f"give exactly one of from + to, nodes, or line; got {' and '.join(chosen) or 'none'}")
    if (start is None) != (goal is None):
        t.fail("to" if goal is None else "from", "from and to go together; expected both")
    if nodes is not None:
        if not 2 <= len(nodes) <= MAX_ROUTE_NODES or not all(isinstance(n, str) for n in nodes):
            t.fail("nodes", f"expected a list of 2 to {MAX_ROUTE_NODES} node names, got {_short(nodes)}")
        for i, n in enumerate(nodes):
            check_text(n, lambda m, i=i: t.fail(f"nodes[{i}]", m), MAX_NAME_CHARS)
        nodes = tuple(nodes)
    if line is not None:
        line = _line(t, line)
    allow_runways = t.take("allow_runways", list, [])
    if len(allow_runways) > 100 or not all(isinstance(r, str) for r in allow_runways):
        t.fail("allow_runways", f"expected a list of runway designators (strings), got {_short(allow_runways)}")
    for i, r in enumerate(allow_runways):
        check_text(r, lambda m, i=i: t.fail(f"allow_runways[{i}]", m), 40)
    spec = RouteSpec(
        start=start,
        goal=goal,
        nodes=nodes,
        line=line,
        speed=t.take("speed", float, 3.0, low=0.1, high=30.0),
        turn_radius=t.take("turn_radius", float, None, low=TURN_RADIUS_RANGE_M[0], high=TURN_RADIUS_RANGE_M[1]),
        max_turn_deg=t.take("max_turn_deg", float, None, low=MAX_TURN_RANGE_DEG[0], high=MAX_TURN_RANGE_DEG[1]),
        max_lateral_accel=t.take("max_lateral_accel", float, None, low=0.01, high=20.0),
        decel=t.take("decel", float, None, low=0.01, high=20.0),
        stop_at_end=t.take("stop_at_end", bool, False),
        allow_runways=tuple(allow_runways),
        sample_dt=t.take("sample_dt", float, 0.1, low=1e-3, high=10.0),
    )
    t.finish()
    return spec


def _line(t: Table, line: list):
    """[[x0, y0], [x1, y1]] in local metres, each within LOCAL_EXTENT_M, at least MIN_LINE_M long."""
    if len(line) != 2 or not all(isinstance(p, list) and len(p) == 2 for p in line):
        t.fail("line", f"expected [[x0, y0], [x1, y1]] in local metres, got {_short(line)}")
    points = tuple(
        tuple(check_number(c, lambda m, i=i, j=j: t.fail(f"line[{i}][{j}]", m),
                           low=-LOCAL_EXTENT_M, high=LOCAL_EXTENT_M)
              for j, c in enumerate(p))
        for i, p in enumerate(line)
    )
    length = math.dist(points[0], points[1])
    if not length >= MIN_LINE_M:
        t.fail("line", f"is {length:.3g} m long; expected a straight line of at least {MIN_LINE_M:g} m")
    return points


def _short(value, limit: int = 80) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _controller(t: Table) -> ControllerSpec:
    """[controller]: the type, the keys every type has (ControllerCommon), then the type's own options."""
    kind = _type(t, "controller", DEFAULT_CONTROLLER)
    kind_type = registry.controller_type(kind)
    common = read_options(ControllerCommon, t)
    options = read_options(kind_type.options, t)
    _refuse_other_types(t, "controller", kind, option_names(ControllerCommon))
    t.finish()
    return ControllerSpec(kind, common, options)


def _plant(t: Table) -> PlantSpec:
    """[plant]: the type, then its options (each type its own default rate_hz)."""
    kind = _type(t, "plant", DEFAULT_PLANT)
    options = read_options(registry.plant_type(kind).options, t)
    _refuse_other_types(t, "plant", kind, ())
    t.finish()
    return PlantSpec(kind, options)


def _type(t: Table, table: str, default: str) -> str:
    """The table's type = "...", one of the registered types (taxitest.registry)."""
    kind = t.take("type", str, default, max_chars=MAX_NAME_CHARS)
    find = registry.controller_type if table == "controller" else registry.plant_type
    try:
        find(kind)
    except registry.UnknownType as exc:
        t.fail("type", f"{kind!r} is not one of {', '.join(map(repr, exc.args[0]))}")
    except InputError as exc:  # another package's type that cannot be loaded
        t.fail("type", str(exc))
    return kind


def _refuse_other_types(t: Table, table: str, kind: str, common: tuple[str, ...]) -> None:
    """A key left in the table that is an option of another type would not apply to this one: refused naming both
    types. Any other key left is the table's unknown-key error (Table.finish)."""
    left = t.remaining()
    if not left:
        return
    types = _types(table)
    own = common + option_names(types[kind].options)
    for key in left:
        owners = [name for name, other in types.items() if name != kind and key in option_names(other.options)]
        if owners:
            quoted = " or ".join(f'"{name}"' for name in owners)
            t.fail(key, f'is an option of {table}.type = {quoted}, not of "{kind}"; "{kind}" takes {", ".join(own)}')


def table_type(data: dict, table: str) -> str | None:
    """The type a raw [controller] or [plant] table names (its default when it names none); None when it is not a
    table or its type is not a string (the schema says so)."""
    values = data.get(table, {})
    kind = values.get("type", DEFAULTS[table]) if isinstance(values, dict) else None
    return kind if isinstance(kind, str) else None


def drop_replaced_options(data: dict, table: str, old: str | None, keep=()) -> list[str]:
    """The retype rule: when a [controller] or [plant] table's type was replaced over a base table (a --set of
    controller.type over the file, a campaign parameter of it, a traffic entry's type over the ego's table), the
    base's options of its old type that the new type does not have are taken out of data[table] and returned
    (dotted keys), so that they neither refuse the new type nor apply to it. keep: the keys given together with the
    new type (by --set flags, a campaign's parameters, the entry's own table); they stay, and an option of another
    type among them is refused naming both types. Nothing is dropped when the type is unchanged or unknown."""
    values = data.get(table)
    new = table_type(data, table)
    if not isinstance(values, dict) or new == old:
        return []
    types = _types(table)
    if new not in types or old not in types:
        return []
    own = set(option_names(types[new].options)) | set(option_names(ControllerCommon) if table == "controller" else ())
    dropped = [k for k in values if k in option_names(types[old].options) and k not in own and k not in keep]
    for k in dropped:
        del values[k]
    return [f"{table}.{k}" for k in dropped]


def _types(table: str) -> dict:
    return registry.controller_types() if table == "controller" else registry.plant_types()


def _disturbance(t: Table) -> DisturbanceSpec:
    spec = DisturbanceSpec(
        force=_pair(t, "force", [0.0, 0.0], low=-1e7, high=1e7),
        wind_model=t.take("wind_model", str, "none", choices=WIND_MODELS),
        wind_speed=t.take("wind_speed", float, 0.0, low=0.0, high=40.0),
        wind_from_deg=t.take("wind_from_deg", float, 0.0, low=-360.0, high=360.0),
    )
    t.finish()
    return spec


def _model(t: Table) -> dict[str, float]:
    """Optional overrides of the aircraft descriptor's [model] values (same names, units and lower bounds;
    the bounds' order is checked once they are applied to the descriptor's values)."""
    values = {k: t.take(k, float, None, low=low, high=high) for k, (low, high) in model_bounds().items()}
    t.finish()
    return {k: v for k, v in values.items() if v is not None}


def _obstacles(top: Table, source: Origin) -> tuple[ObstacleSpec, ...]:
    items = top.take("obstacles", list, [])
    if len(items) > MAX_OBSTACLES:
        top.fail("obstacles", f"{len(items)} obstacles are too many; expected at most {MAX_OBSTACLES}")
    specs = []
    for i, item in enumerate(items):
        key = f"obstacles[{i}]"
        t = Table(item, source, key)
        at_sample = t.take("at_sample", int, None, low=0, high=10**7)
        at_distance = t.take("at_distance", float, None, low=0.0, high=1e5)
        xy = _pair(t, "xy", None, low=-LOCAL_EXTENT_M, high=LOCAL_EXTENT_M)
        latlon = _pair(t, "latlon", None)
        if latlon is not None and not (abs(latlon[0]) <= 90.0 and abs(latlon[1]) <= 180.0):
            t.fail("latlon", f"{list(latlon)} is not a position; expected [lat, lon] in degrees, |lat| ≤ 90, "
                             "|lon| ≤ 180")
        given = (("at_sample", at_sample), ("at_distance", at_distance), ("xy", xy), ("latlon", latlon))
        placements = [k for k, v in given if v is not None]
        if len(placements) != 1:
            t.fail("at_sample", "place the obstacle with exactly one of at_sample, at_distance, xy, latlon; "
                   f"got {', '.join(placements) or 'none'}")
        offset = t.take("offset", float, 0.0, low=-1000.0, high=1000.0)
        if offset and xy is not None or offset and latlon is not None:
            t.fail("offset", "offset applies to at_sample / at_distance placements only")
        velocity = _pair(t, "velocity", [0.0, 0.0], low=-MAX_OBSTACLE_SPEED, high=MAX_OBSTACLE_SPEED)
        if math.hypot(*velocity) > MAX_OBSTACLE_SPEED:
            t.fail("velocity", f"{list(velocity)} is {math.hypot(*velocity):.7g} m/s; expected at most "
                               f"{MAX_OBSTACLE_SPEED:g} m/s")
        specs.append(
            ObstacleSpec(
                name=t.take("name", str, f"obstacle{i + 1}", max_chars=MAX_NAME_CHARS),
                at_sample=at_sample,
                at_distance=at_distance,
                offset=offset,
                xy=xy,
                latlon=latlon,
                velocity=velocity,
                safe_distance=t.take("safe_distance", float, 10.0, low=0.01, high=500.0),
                key=key,
            )
        )
        t.finish()
    return tuple(specs)


def resolved_dict(s: Scenario) -> dict:
    """The scenario as a TOML-ready dict with every default filled in (None values are left out)."""
    return _without_none(_resolved(s))


def _without_none(value):
    if isinstance(value, dict):
        return {k: _without_none(v) for k, v in value.items() if v is not None}
    if isinstance(value, list):
        return [_without_none(v) for v in value]
    return value


def _resolved_route(r: RouteSpec) -> dict:
    return {
        "from": r.start, "to": r.goal, "nodes": list(r.nodes) if r.nodes else None,
        "line": [list(r.line[0]), list(r.line[1])] if r.line else None,
        "speed": r.speed, "turn_radius": r.turn_radius, "max_turn_deg": r.max_turn_deg,
        "max_lateral_accel": r.max_lateral_accel, "decel": r.decel, "stop_at_end": r.stop_at_end,
        "allow_runways": list(r.allow_runways), "sample_dt": r.sample_dt,
    }


def _resolved_controller(c: ControllerSpec) -> dict:
    return {"type": c.kind, **options_dict(c.common), **options_dict(c.options)}


def _resolved_plant(p: PlantSpec) -> dict:
    return {"type": p.kind, **options_dict(p.options)}


def _resolved(s: Scenario) -> dict:
    route = _resolved_route(s.route)
    obstacles = [
        {
            "name": o.name, "at_sample": o.at_sample, "at_distance": o.at_distance,
            "offset": o.offset if (o.at_sample is not None or o.at_distance is not None) else None,
            "xy": list(o.xy) if o.xy else None, "latlon": list(o.latlon) if o.latlon else None,
            "velocity": list(o.velocity), "safe_distance": o.safe_distance,
        }
        for o in s.obstacles
    ]
    return {
        "name": s.name, "description": s.description, "duration": s.duration or 0.0, "seed": s.seed,
        "goal_tolerance": s.goal_tolerance, "airport": s.airport, "aircraft": s.aircraft, "expect": s.expect,
        "route": route,
        "controller": _resolved_controller(s.controller),
        "plant": _resolved_plant(s.plant),
        "disturbance": {
            "force": list(s.disturbance.force), "wind_model": s.disturbance.wind_model,
            "wind_speed": s.disturbance.wind_speed, "wind_from_deg": s.disturbance.wind_from_deg,
        },
        "obstacles": obstacles,
        "model": dict(s.model),
        "output": {"plots": s.plots},
        "sensors": sensing_tables.sensors_resolved(s.sensors),
        "actuation": sensing_tables.actuation_resolved(s.actuation),
        "surface": sensing_tables.surface_resolved(s.surface),
        "loading": sensing_tables.loading_resolved(s.loading),
    } | _resolved_traffic(s)


def _resolved_traffic(s: Scenario) -> dict:
    if s.traffic is None:
        return {}
    from taxitest.traffic.schema import resolved_traffic

    return resolved_traffic(s.traffic, _resolved_route, _resolved_controller, _resolved_plant)


def apply_override(data: dict, item: str, source: str) -> tuple[str, str]:
    """Apply `a.b.c=value` (or `obstacles[1].xy=...`) to the raw scenario data; value is read as TOML,
    else as a bare string. Returns (dotted key, item) for the Origin that blames errors on this flag."""
    key, sep, text = item.partition("=")
    key = key.strip()
    parts = key.split(".")
    if not sep or not all(p.strip() for p in parts):
        raise InputError(f"--set {item!r}: expected dotted.key=value")
    flag = f"--set {item}"
    check_text(item, lambda m: _fail_flag(flag, m), MAX_SET_CHARS)
    if "\n" in text or "\r" in text:
        _fail_flag(flag, "the value spans lines; expected one line")
    try:
        value = loads_toml(f"v = {text}", flag)["v"]
    except InputError as exc:
        if "not valid TOML" not in str(exc):
            raise
        value = text
    node, path = data, ""
    for depth, part in enumerate(parts):
        last = depth == len(parts) - 1
        match = _INDEXED.fullmatch(part)
        name = match.group(1) if match else part
        path = f"{path}.{name}" if path else name
        if not match or not match.group(2):
            if last:
                node[part] = value
                break
            node = node.setdefault(part, {})
            if not isinstance(node, dict):
                raise InputError(f"{flag}: {path} is {_kind_of(node)} in {source}, not a table")
            continue
        seq = node.get(name)
        if seq is None:
            raise InputError(f"{flag}: {source} has no {path}")
        indices = [int(i) for i in re.findall(r"\[(\d+)\]", match.group(2))]
        for k, index in enumerate(indices):
            if not isinstance(seq, list):
                raise InputError(f"{flag}: {path} is {_kind_of(seq)} in {source}, not a list")
            if index >= len(seq):
                count = f"has {len(seq)} items (indices 0 to {len(seq) - 1})" if seq else "is an empty list"
                raise InputError(f"{flag}: {path} {count} in {source}")
            if k < len(indices) - 1:
                seq, path = seq[index], f"{path}[{index}]"
        path = f"{path}[{indices[-1]}]"
        if last:
            seq[indices[-1]] = value
            break
        node = seq[indices[-1]]
        if not isinstance(node, dict):
            raise InputError(f"{flag}: {path} is {_kind_of(node)} in {source}, not a table")
    return key, item


_INDEXED = re.compile(r"([^\[\]]+)((?:\[\d+\])*)")  # a key with its indices: q_diag[5], center[0][1]


def _kind_of(value) -> str:
    return {bool: "a boolean", int: "a number", float: "a number", str: "a string", list: "a list",
            dict: "a table"}.get(type(value), type(value).__name__)


def _fail_flag(flag: str, message: str):
    shown = flag if len(flag) <= 80 else flag[:77] + "..."
    raise InputError(f"{shown.encode('utf-8', 'backslashreplace').decode()}: {message}")
