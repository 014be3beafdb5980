"""Scenario files: strict reading into typed, fully-resolved settings.

A scenario names an airport and a route, the aircraft, the controller, the plant, disturbances and
obstacles. Every key is checked: unknown keys (with the nearest valid key), wrong types, values out of
range and missing fields are InputErrors of one line naming the file and the dotted key. `resolved`
holds the whole scenario with every default filled in; it is written beside the results.
"""

from __future__ import annotations

import copy
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from taxitest.actuation import ActuationSpec
from taxitest.aircraft import MODEL_LOWS
from taxitest.errors import InputError
from taxitest.plants.loading import LoadingSpec
from taxitest.plants.surface import SurfaceSpec
from taxitest.scenario import sensing_tables
from taxitest.sensors import SensorSpec
from taxitest.toml_input import Table, read_toml

CONTROLLERS = ("mpc_cbf", "pid_cbf")
PLANTS = ("unicycle", "jsbsim")
WIND_MODELS = ("none", "side_force", "jsbsim")

PAPER_Q = [1e3, 1e3, 1e3, 1e3, 1e3, 1e3]
PAPER_R = [1e3, 1e3]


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
    kind: str
    rate_hz: float
    w: float  # corridor half-width [m]
    alpha_ref: tuple[float, float]
    alpha_obs: tuple[float, float]
    reference_cbf: bool
    obstacle_cbf: bool
    horizon: int
    q_diag: tuple[float, ...]
    r_diag: tuple[float, ...]
    discrete_cbf: bool
    gamma: float
    slack_weight: float
    observer_gain: float  # MPC disturbance observer L (0 = off, the paper's)
    obstacle_margin: float  # [m] the controller keeps Δ + margin; safety is still judged with Δ
    input_reference: bool  # MPC penalises u − u_ref instead of the paper's u
    pid_gains: dict[str, float]


@dataclass(frozen=True)
class PlantSpec:
    kind: str
    rate_hz: float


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
    resolved: dict = field(repr=False, compare=False, default_factory=dict)


def load_scenario(path: str | Path, overrides: list[str] = ()) -> Scenario:
    """Read and check a scenario file; overrides are `dotted.key=value` (TOML values) applied first."""
    path = Path(path)
    data = read_toml(path)
    for item in overrides:
        _apply_override(data, item, str(path))
    return parse_scenario(data, str(path), base_dir=path.parent)


def parse_scenario(data: dict, source: str, base_dir: Path | None = None) -> Scenario:
    data = copy.deepcopy(data)
    top = Table(data, source)
    name = top.take("name", str, Path(source).stem)
    description = top.take("description", str, "")
    duration = top.take("duration", float, 0.0, low=0.0)
    seed = top.take("seed", int, 0, low=0)
    goal_tolerance = top.take("goal_tolerance", float, 3.0, low=0.0)
    airport = top.take("airport", str, "KLAF")
    aircraft = top.take("aircraft", str, "unicycle")

    route = _route(top.table("route", required=True))
    controller = _controller(top.table("controller"))
    plant = _plant(top.table("plant"))
    disturbance = _disturbance(top.table("disturbance"))
    obstacles = _obstacles(top.take("obstacles", list, []), source)
    model = _model(top.table("model"))
    sensing = {
        "sensors": sensing_tables.parse_sensors(top.table("sensors")),
        "actuation": sensing_tables.parse_actuation(top.table("actuation")),
        "surface": sensing_tables.parse_surface(top.table("surface")),
        "loading": sensing_tables.parse_loading(top.table("loading")),
    }
    out = top.table("output")
    plots = out.take("plots", bool, True)
    out.finish()
    top.finish()

    ratio = plant.rate_hz / controller.rate_hz
    if round(ratio) < 1 or abs(ratio - round(ratio)) > 1e-9:
        raise InputError(
            f"{source}: key plant.rate_hz: {plant.rate_hz} Hz is not a whole multiple of controller.rate_hz "
            f"{controller.rate_hz} Hz; expected e.g. {controller.rate_hz * max(1, round(ratio))}"
        )
    if airport and base_dir is not None and ("/" in airport or airport.endswith((".geojson", ".dat", ".xml"))):
        candidate = (base_dir / airport).resolve()
        airport = str(candidate) if candidate.exists() else airport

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
    )
    object.__setattr__(scenario, "resolved", resolved_dict(scenario))
    return scenario


def _pair(table: Table, name: str, default=...):
    value = table.take(name, list, default)
    if value is None:
        return None
    if len(value) != 2 or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value):
        table.fail(name, f"expected two numbers [a, b], got {value!r}")
    return (float(value[0]), float(value[1]))


def _route(t: Table) -> RouteSpec:
    start = t.take("from", str, None)
    goal = t.take("to", str, None)
    nodes = t.take("nodes", list, None)
    line = t.take("line", list, None)
    chosen = [k for k, v in (("from/to", start or goal), ("nodes", nodes), ("line", line)) if v]
    if len(chosen) != 1:
        t.fail("from", f"give exactly one of from + to, nodes, or line; got {' and '.join(chosen) or 'none'}")
    if (start is None) != (goal is None):
        t.fail("to" if goal is None else "from", "from and to go together; expected both")
    if nodes is not None:
        if len(nodes) < 2 or not all(isinstance(n, str) for n in nodes):
            t.fail("nodes", f"expected a list of at least two node names, got {nodes!r}")
        nodes = tuple(nodes)
    if line is not None:
        ok = len(line) == 2 and all(
            isinstance(p, list) and len(p) == 2 and all(isinstance(c, (int, float)) for c in p) for p in line
        )
        if not ok:
            t.fail("line", f"expected [[x0, y0], [x1, y1]] in local metres, got {line!r}")
        line = (tuple(map(float, line[0])), tuple(map(float, line[1])))
    spec = RouteSpec(
        start=start,
        goal=goal,
        nodes=nodes,
        line=line,
        speed=t.take("speed", float, 3.0, low=0.1, high=30.0),
        turn_radius=t.take("turn_radius", float, None, low=0.5),
        max_turn_deg=t.take("max_turn_deg", float, None, low=0.0, high=179.0),
        max_lateral_accel=t.take("max_lateral_accel", float, None, low=0.01),
        decel=t.take("decel", float, None, low=0.01),
        stop_at_end=t.take("stop_at_end", bool, False),
        allow_runways=tuple(t.take("allow_runways", list, [])),
        sample_dt=t.take("sample_dt", float, 0.1, low=1e-3),
    )
    t.finish()
    return spec


def _controller(t: Table) -> ControllerSpec:
    kind = t.take("type", str, "mpc_cbf", choices=CONTROLLERS)
    rate_hz = t.take("rate_hz", float, 10.0, low=0.1, high=1000.0)
    w = t.take("w", float, 8.0, low=0.01)
    alpha_ref = _pair(t, "alpha_ref", [10.0, 10.0])
    alpha_obs = _pair(t, "alpha_obs", [10.0, 10.0])
    for key, alphas in (("alpha_ref", alpha_ref), ("alpha_obs", alpha_obs)):
        if min(alphas) <= 0:
            t.fail(key, f"{list(alphas)} must be positive class-K gains; expected both > 0")
    reference_cbf = t.take("reference_cbf", bool, True)
    obstacle_cbf = t.take("obstacle_cbf", bool, True)
    horizon = t.take("horizon", int, 20, low=1, high=200)
    q_diag = t.take("q_diag", list, list(PAPER_Q))
    r_diag = t.take("r_diag", list, list(PAPER_R))
    for key, vec, n, positive in (("q_diag", q_diag, 6, False), ("r_diag", r_diag, 2, True)):
        ok = len(vec) == n and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in vec)
        if not ok or any(v < 0 or (positive and v == 0) for v in vec):
            t.fail(key, f"expected {n} {'positive' if positive else 'non-negative'} numbers, got {vec!r}")
    discrete_cbf = t.take("discrete_cbf", bool, False)
    gamma = t.take("gamma", float, 0.2, low=1e-6, high=1.0)
    slack_weight = t.take("slack_weight", float, 1e6, low=0.0)
    observer_gain = t.take("observer_gain", float, 0.0, low=0.0, high=1.0)
    obstacle_margin = t.take("obstacle_margin", float, 0.0, low=0.0, high=50.0)
    input_reference = t.take("input_reference", bool, False)
    pid = t.table("pid")
    gains = {
        name: pid.take(name, float, default, low=0.0)
        for name, default in (
            ("k_s", 1.0), ("k_a", 0.001), ("k_pf", 1.0), ("k_if", 0.5),
            ("k_al", 1.0), ("k_t", 0.01), ("k_pt", 0.001), ("k_dt", 0.22),
        )
    }
    pid.finish()
    t.finish()
    return ControllerSpec(
        kind, rate_hz, w, alpha_ref, alpha_obs, reference_cbf, obstacle_cbf, horizon,
        tuple(float(v) for v in q_diag), tuple(float(v) for v in r_diag), discrete_cbf, gamma, slack_weight,
        observer_gain, obstacle_margin, input_reference, gains,
    )


def _plant(t: Table) -> PlantSpec:
    kind = t.take("type", str, "unicycle", choices=PLANTS)
    rate_hz = t.take("rate_hz", float, 100.0 if kind == "unicycle" else 120.0, low=1.0, high=2000.0)
    t.finish()
    return PlantSpec(kind, rate_hz)


def _disturbance(t: Table) -> DisturbanceSpec:
    spec = DisturbanceSpec(
        force=_pair(t, "force", [0.0, 0.0]),
        wind_model=t.take("wind_model", str, "none", choices=WIND_MODELS),
        wind_speed=t.take("wind_speed", float, 0.0, low=0.0, high=40.0),
        wind_from_deg=t.take("wind_from_deg", float, 0.0, low=-360.0, high=360.0),
    )
    t.finish()
    return spec


def _model(t: Table) -> dict[str, float]:
    """Optional overrides of the aircraft descriptor's [model] values (same names, units and lower bounds;
    the bounds' order is checked once they are applied to the descriptor's values)."""
    values = {k: t.take(k, float, None, low=low) for k, low in MODEL_LOWS.items()}
    t.finish()
    return {k: v for k, v in values.items() if v is not None}


def _obstacles(items: list, source: str) -> tuple[ObstacleSpec, ...]:
    specs = []
    for i, item in enumerate(items):
        key = f"obstacles[{i}]"
        t = Table(item, source, key)
        at_sample = t.take("at_sample", int, None, low=0)
        at_distance = t.take("at_distance", float, None, low=0.0)
        xy = _pair(t, "xy", None)
        latlon = _pair(t, "latlon", None)
        given = (("at_sample", at_sample), ("at_distance", at_distance), ("xy", xy), ("latlon", latlon))
        placements = [k for k, v in given if v is not None]
        if len(placements) != 1:
            t.fail("at_sample", "place the obstacle with exactly one of at_sample, at_distance, xy, latlon; "
                   f"got {', '.join(placements) or 'none'}")
        offset = t.take("offset", float, 0.0)
        if offset and xy is not None or offset and latlon is not None:
            t.fail("offset", "offset applies to at_sample / at_distance placements only")
        specs.append(
            ObstacleSpec(
                name=t.take("name", str, f"obstacle{i + 1}"),
                at_sample=at_sample,
                at_distance=at_distance,
                offset=offset,
                xy=xy,
                latlon=latlon,
                velocity=_pair(t, "velocity", [0.0, 0.0]),
                safe_distance=t.take("safe_distance", float, 10.0, low=0.01),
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


def _resolved(s: Scenario) -> dict:
    r, c = s.route, s.controller
    route = {
        "from": r.start, "to": r.goal, "nodes": list(r.nodes) if r.nodes else None,
        "line": [list(r.line[0]), list(r.line[1])] if r.line else None,
        "speed": r.speed, "turn_radius": r.turn_radius, "max_turn_deg": r.max_turn_deg,
        "max_lateral_accel": r.max_lateral_accel, "decel": r.decel, "stop_at_end": r.stop_at_end,
        "allow_runways": list(r.allow_runways), "sample_dt": r.sample_dt,
    }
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
        "goal_tolerance": s.goal_tolerance, "airport": s.airport, "aircraft": s.aircraft,
        "route": route,
        "controller": {
            "type": c.kind, "rate_hz": c.rate_hz, "w": c.w, "alpha_ref": list(c.alpha_ref),
            "alpha_obs": list(c.alpha_obs), "reference_cbf": c.reference_cbf, "obstacle_cbf": c.obstacle_cbf,
            "horizon": c.horizon, "q_diag": list(c.q_diag), "r_diag": list(c.r_diag),
            "discrete_cbf": c.discrete_cbf, "gamma": c.gamma, "slack_weight": c.slack_weight,
            "observer_gain": c.observer_gain, "obstacle_margin": c.obstacle_margin,
            "input_reference": c.input_reference,
            "pid": dict(c.pid_gains),
        },
        "plant": {"type": s.plant.kind, "rate_hz": s.plant.rate_hz},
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
    }


def _apply_override(data: dict, item: str, source: str):
    """Apply `a.b.c=value` to the raw scenario data; value is read as TOML, else as a bare string."""
    if "=" not in item:
        raise InputError(f"--set {item!r}: expected dotted.key=value")
    key, text = item.split("=", 1)
    key = key.strip()
    try:
        value = tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        value = text
    parts = key.split(".")
    node = data
    for part in parts[:-1]:
        if part.endswith("]") and "[" in part:
            name, index = part[:-1].split("[", 1)
            seq = node.get(name)
            if not isinstance(seq, list) or not index.isdigit() or int(index) >= len(seq):
                raise InputError(f"--set {key}: {source} has no {name}[{index}]")
            node = seq[int(index)]
            continue
        node = node.setdefault(part, {})
        if not isinstance(node, dict):
            raise InputError(f"--set {key}: {part} is not a table in {source}")
    node[parts[-1]] = value
