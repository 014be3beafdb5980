"""Turns a checked Scenario into the run's parts: airport, route, reference, obstacles, plant, controller.

This is the one place where the parts are composed. Problems that need the airport or the reference
to see (an unknown node, an obstacle on the start, a start off the airport) become InputErrors that
name the scenario file and the dotted key.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from taxitest import registry
from taxitest.aircraft import Aircraft, bounds_problem, load_aircraft
from taxitest.errors import InputError
from taxitest.interfaces import Pose, Reference, RunInfo
from taxitest.obstacles import Obstacle
from taxitest.safety_monitor import SafetyMonitor
from taxitest.scenario.schema import LOCAL_EXTENT_M, Scenario, check_run_length

START_OFF_AIRPORT_M = 150.0  # a start farther than this from every taxiway is off the airport [m]


@dataclass
class RunParts:
    scenario: Scenario
    airport: object
    aircraft: Aircraft
    route: object | None  # taxitest.routing Route, None for a straight line
    reference: Reference
    obstacles: list[Obstacle]
    start: Pose
    goal: np.ndarray
    duration: float
    monitor: SafetyMonitor
    info: RunInfo
    pushback: object | None = None  # taxitest.pushback.Pushback when the route starts with one
    control_reference: object | None = None  # what the controller tracks (None: reference)

    def surface_in_frame(self):
        """The scenario's surface with its lat/lon regions in local metres, each within LOCAL_EXTENT_M of the
        airport (for a plant that applies a surface)."""
        return _surface_in_frame(self.scenario, self.airport)


def _keyed(scenario: Scenario, key: str, exc: InputError) -> InputError:
    return InputError(f"{scenario.where(key)}: key {key}: {exc}")


def build_parts(scenario: Scenario) -> RunParts:
    """Everything but the plant and controller (which build_plant / build_controller make)."""
    from taxitest.airport import load_airport
    from taxitest.reference import build_reference

    try:
        airport = load_airport(scenario.airport)
    except InputError as exc:
        raise _keyed(scenario, "airport", exc) from None
    try:
        aircraft = load_aircraft(scenario.aircraft)
    except InputError as exc:
        raise _keyed(scenario, "aircraft", exc) from None
    if scenario.model:
        model = dataclasses.replace(aircraft.model, **scenario.model)
        problem = bounds_problem(model)
        if problem:
            raise InputError(
                f"{scenario.where('model')}: key model: {problem} (with the values of {aircraft.name} for the keys "
                "not given)"
            )
        aircraft = dataclasses.replace(aircraft, model=model)
    scenario.resolved["model"] = dataclasses.asdict(aircraft.model)

    r = scenario.route
    q = r.turn_radius if r.turn_radius is not None else aircraft.routing.turn_radius_m
    max_turn = r.max_turn_deg if r.max_turn_deg is not None else aircraft.routing.max_turn_deg
    route = None
    if r.line is not None:
        waypoints = np.array(r.line, dtype=float)
        _check_on_airport(scenario, airport, waypoints[0], "start")
        _check_on_airport(scenario, airport, waypoints[1], "end")
    else:
        push = aircraft.routing.pushback_radius_m
        route = _plan(scenario, airport, q, max_turn, None if push is None else min(push, q))
        waypoints = np.asarray(route.taxi_xy, dtype=float)  # stand manoeuvres (pushback, pivot) are not tracked
    try:
        reference = build_reference(
            waypoints, turn_radius=q, speed=r.speed, max_lateral_accel=r.max_lateral_accel,
            decel=r.decel, stop_at_end=r.stop_at_end,
        )
    except InputError as exc:
        raise _keyed(scenario, "route", exc) from None

    if not reference.length > 2 * scenario.goal_tolerance:
        raise InputError(
            f"{scenario.where('goal_tolerance')}: key goal_tolerance: {scenario.goal_tolerance:g} m is not below "
            f"half the route's length ({reference.length:.3g} m): the run would arrive where it starts; "
            "expected a longer route or a smaller goal_tolerance"
        )
    ref0 = reference.sample(0.0)
    start = Pose(float(ref0.p[0]), float(ref0.p[1]), float(ref0.theta), 0.0)
    if route is not None and route.start_theta is not None:  # a stand: its position and parked heading
        start = Pose(float(route.xy[0][0]), float(route.xy[0][1]), float(route.start_theta), 0.0)
    obstacles = [_place(scenario, spec, airport, reference) for spec in scenario.obstacles]
    for spec, ob in zip(scenario.obstacles, obstacles):
        gap = float(np.linalg.norm(ob.position(0.0) - np.array([start.x, start.y])))
        if gap < ob.safe_distance:
            raise InputError(
                f"{scenario.where(spec.key)}: key {spec.key}: obstacle {ob.name!r} is {gap:.1f} m from the start, "
                f"inside its "
                f"safe distance {ob.safe_distance:g} m; expected the start to be at least that far away"
            )
    pushback, control_reference = None, None
    if route is not None and route.pushback is not None:
        from taxitest.pushback import PhasedReference, ShiftedReference, plan_pushback

        pushback = plan_pushback(route.pushback, _handover_hold_s(scenario, aircraft))
        control_reference = ShiftedReference(reference, pushback.t_taxi)
        reference = PhasedReference(pushback, reference)
    duration = scenario.duration or (1.3 * reference.duration + 30.0)
    check_run_length(scenario.origin or scenario.source, duration, scenario.controller.rate_hz,
                     "duration" if scenario.duration else "route.speed")
    goal = np.asarray(reference.sample(reference.duration).p, dtype=float)
    monitor = SafetyMonitor(reference, tuple(obstacles), scenario.controller.w)
    info = RunInfo(scenario.name, airport.frame, airport.elevation_m, waypoints, start)
    scenario.resolved["route"]["turn_radius"] = q
    scenario.resolved["route"]["max_turn_deg"] = max_turn
    scenario.resolved["duration"] = duration
    return RunParts(scenario, airport, aircraft, route, reference, obstacles, start, goal, duration, monitor, info,
                    pushback, control_reference)


def _handover_hold_s(scenario: Scenario, aircraft: Aircraft) -> float:
    """How long the aircraft stands braked after the tug leaves [s]: the plant type's start hold (JSBSim: engines
    brought to break-away thrust, as at any start), none for a plant without one (the unicycle)."""
    hold = registry.plant_type(scenario.plant.kind).start_hold_s
    if hold is None:
        return 0.0
    try:
        return hold(aircraft)
    except InputError as exc:
        raise InputError(f"{scenario.source}: {exc}") from None


def _plan(scenario: Scenario, airport, q: float, max_turn: float, pushback_radius: float | None):
    """The route: planned from/to with Dijkstra on the turn graph (read back from the route cache when this
    query was planned before, see taxitest.routing.route_cache), or an explicit node list checked against the
    same turn rules."""
    from taxitest.routing.route_cache import cached_route

    r = scenario.route
    if r.nodes:
        return _explicit_route(scenario, airport, q, max_turn)
    try:
        route, _ = cached_route(airport, r.start, r.goal, (q, max_turn, pushback_radius), set(r.allow_runways))
        return route
    except InputError as exc:
        raise _keyed(scenario, "route", exc) from None


def _explicit_route(scenario: Scenario, airport, q: float, max_turn: float):
    from taxitest.routing import Route, directed_edges, route_violations, turn_angles

    try:
        nodes = [airport.find_node(name) for name in scenario.route.nodes]
    except InputError as exc:
        raise _keyed(scenario, "route.nodes", exc) from None
    ids = [n.id for n in nodes]
    problems = route_violations(directed_edges(airport), ids, q, max_turn, names={n.id: n.name for n in nodes})
    if problems:
        raise InputError(
            f"{scenario.where('route.nodes')}: key route.nodes: not a route this aircraft can taxi at radius "
            f"{q:g} m and "
            f"{max_turn:g}° max turn: {'; '.join(problems)}"
        )
    xy = np.array([airport.xy(i) for i in ids])
    turns = [float(np.degrees(a)) for a in turn_angles(xy)]
    length = float(np.sum(np.linalg.norm(np.diff(xy, axis=0), axis=1)))
    return Route(start=ids[0], goal=ids[-1], nodes=ids, names=[n.name for n in nodes], xy=xy, length_m=length,
                 turn_angles_deg=turns, turn_radius_m=q, max_turn_deg=max_turn, undirected_nodes=None,
                 undirected_length_m=None, why="", taxi_span=(0, len(ids)))


def _check_on_airport(scenario: Scenario, airport, point: np.ndarray, which: str = "start"):
    best = np.inf
    for edge in airport.edges:
        a, b = airport.xy(edge.a), airport.xy(edge.b)
        ab = b - a
        f = np.clip(np.dot(point - a, ab) / max(np.dot(ab, ab), 1e-12), 0.0, 1.0)
        best = min(best, float(np.linalg.norm(point - (a + f * ab))))
    if best > START_OFF_AIRPORT_M:
        raise InputError(
            f"{scenario.where('route.line')}: key route.line: the {which} ({point[0]:.0f}, {point[1]:.0f}) m "
            f"is off the "
            f"airport, {best:.0f} m from the nearest taxiway of {airport.icao}; expected a {which} on the airport "
            f"(within {START_OFF_AIRPORT_M:g} m)"
        )


def _place(scenario: Scenario, spec, airport, reference) -> Obstacle:
    if spec.xy is not None:
        p = np.array(spec.xy)
    elif spec.latlon is not None:
        p = np.array(airport.frame.to_local(spec.latlon[0], spec.latlon[1]), dtype=float)
        if not np.all(np.abs(p) <= LOCAL_EXTENT_M):
            raise InputError(
                f"{scenario.where(spec.key + '.latlon')}: key {spec.key}.latlon: {list(spec.latlon)} is "
                f"{float(np.hypot(*p)) / 1000:.4g} km from {airport.icao}; expected a position within "
                f"{LOCAL_EXTENT_M / 1000:g} km of the airport"
            )
    else:
        if spec.at_sample is not None:
            t = spec.at_sample * scenario.route.sample_dt
            if t > reference.duration:
                n = int(reference.duration / scenario.route.sample_dt)
                raise InputError(
                    f"{scenario.where(spec.key + '.at_sample')}: key {spec.key}.at_sample: {spec.at_sample} is past "
                    f"the end of the reference; "
                    f"expected 0 to {n} (samples every {scenario.route.sample_dt:g} s)"
                )
            smp = reference.sample(t)
            base, theta = np.asarray(smp.p), float(smp.theta)
        else:
            if spec.at_distance > reference.length:
                raise InputError(
                    f"{scenario.where(spec.key + '.at_distance')}: key {spec.key}.at_distance: {spec.at_distance:g} m "
                    f"is past the end of the "
                    f"route; expected 0 to {reference.length:.0f} m"
                )
            base, theta, _ = reference.at_length(spec.at_distance)
            base, theta = np.asarray(base), float(theta)
        p = base + spec.offset * np.array([-np.sin(theta), np.cos(theta)])
    return Obstacle(spec.name, (float(p[0]), float(p[1])), spec.velocity, spec.safe_distance)


def build_plant(parts: RunParts):
    """The plant the scenario asks for (its type's build, taxitest.registry), after refusing what the scenario
    asks of it that it would not apply; towed through a pushback first when the route starts with one."""
    s = parts.scenario
    kind = registry.plant_type(s.plant.kind)
    _check_plant_keys(s, kind)
    if parts.pushback is not None and "tow" not in kind.applies:
        raise InputError(f"{s.where('route')}: key route: the route starts with a pushback from a stand, and "
                         f"plant.type = \"{kind.name}\" cannot be towed; expected a route that starts off a stand")
    plant = kind.build(parts, s.plant.options)
    if parts.pushback is None:
        return plant
    from taxitest.plants.tug import TowedPlant

    return TowedPlant(plant, parts.pushback)


def _check_plant_keys(s: Scenario, kind) -> None:
    """Refuse, not ignore, what the scenario asks of a plant that would not apply it (taxitest.registry.FEATURES):
    tyres and a mass distribution on the unicycle (a surface, a loading, a wind model), another plant's actuator
    rate limits."""
    def refuse(key: str, feature: str, what: str):
        takers = [name for name, other in registry.plant_types().items() if feature in other.applies]
        needs = " or ".join(f'plant.type = "{name}"' for name in takers) or "a plant that applies it"
        raise InputError(f"{s.where(key)}: key {key}: {what} needs {needs}; the {kind.name} plant does not apply it")

    d, a = s.disturbance, s.actuation
    if d.wind_model != "none" and "wind" not in kind.applies:
        refuse("disturbance.wind_model", "wind", f"wind_model = {d.wind_model!r}")
    if any(d.force) and "force" not in kind.applies:
        refuse("disturbance.force", "force", "a constant force")
    if not s.surface.is_dry_default and "surface" not in kind.applies:
        surface = s.resolved.get("surface", {})
        key = next((f"surface.{k}" for k, dry in (("friction_factor", None), ("condition", "dry"),
                                                  ("rolling_factor", 1.0), ("regions", []))
                    if k in surface and surface[k] != dry), "surface")
        refuse(key, "surface", "a runway surface other than dry")
    if not s.loading.is_default and "loading" not in kind.applies:
        refuse("loading.payload_kg" if s.loading.payload_kg else "loading.fuel_fraction", "loading", "a loading")
    if a.delay_s and "delay" not in kind.applies:
        refuse("actuation.delay_s", "delay", "a command delay")
    for name in RATE_LIMITS:
        if not math.isinf(getattr(a, name)) and name not in kind.rate_limits:
            owners = " or ".join(f'"{n}"' for n, other in registry.plant_types().items() if name in other.rate_limits)
            own = ", ".join(kind.rate_limits) or "none"
            raise InputError(
                f"{s.where('actuation.' + name)}: key actuation.{name}: limits an actuator of plant.type = "
                f"{owners}; the {kind.name} plant's rate limits are {own}"
            )


RATE_LIMITS = ("throttle_rate", "brake_rate", "steer_rate_deg_s", "force_rate", "torque_rate")  # [actuation] keys


def _surface_in_frame(s: Scenario, airport):
    """The surface with its lat/lon regions in local metres, each within LOCAL_EXTENT_M of the airport."""
    surface = s.surface.in_frame(airport.frame)
    for i, (given, region) in enumerate(zip(s.surface.regions, surface.regions)):
        if not given.geodetic:
            continue
        shape = "center_latlon" if given.center is not None else "polygon_latlon"
        points = [region.center] if region.center is not None else list(region.polygon)
        for j, (x, y) in enumerate(points):
            if not (abs(x) <= LOCAL_EXTENT_M and abs(y) <= LOCAL_EXTENT_M):  # NaN fails too
                key = f"surface.regions[{i}].{shape}[{j}]"
                latlon = (given.center if given.center is not None else given.polygon[j])
                raise InputError(
                    f"{s.where(key)}: key {key}: {list(latlon)} is {math.hypot(x, y) / 1000:.4g} km from "
                    f"{airport.icao}; expected a position within {LOCAL_EXTENT_M / 1000:g} km of the airport"
                )
    return surface


def build_sensing(parts: RunParts, plant):
    """(plant, measure) for the runner: the plant as is and None with perfect sensors; else the plant
    wrapped so that its sensors see every state, and the estimator's measure(t, state)."""
    s = parts.scenario
    spec = s.sensors
    if spec.perfect:
        return plant, None
    from taxitest.perception import ObservedPlant, Perception

    for key, rate in (("gnss_rate_hz", spec.gnss_rate_hz), ("heading_rate_hz", spec.heading_rate_hz),
                      ("yaw_rate_rate_hz", spec.yaw_rate_rate_hz), ("speed_rate_hz", spec.speed_rate_hz)):
        if rate > s.plant.rate_hz * (1.0 + 1e-9):
            raise InputError(
                f"{s.where('sensors.' + key)}: key sensors.{key}: {rate:g} Hz is faster than the plant "
                f"({s.plant.rate_hz:g} Hz); "
                f"expected at most plant.rate_hz (sensors sample plant states)"
            )
    perception = Perception(spec, parts.aircraft.model, plant.dt, s.seed, command_delay_s=s.actuation.delay_s)
    return ObservedPlant(plant, perception), perception.measure


def build_controller(parts: RunParts):
    """The scenario's controller on the taxi reference; after a pushback, idle until the tug hands over."""
    controller = _controller(parts)
    if parts.pushback is None:
        return controller
    from taxitest.pushback import HandoverController

    return HandoverController(controller, parts.pushback)


def _controller(parts: RunParts):
    """The controller type's build (taxitest.registry) on the run's model, reference and obstacles."""
    s = parts.scenario
    c = s.controller
    # The controller may keep a margin beyond Δ (robustness to the plant it does not model); the safety
    # monitor keeps judging with Δ itself.
    obstacles = [dataclasses.replace(o, safe_distance=o.safe_distance + c.obstacle_margin) for o in parts.obstacles]
    reference = parts.reference if parts.control_reference is None else parts.control_reference
    context = registry.ControllerContext(parts.aircraft.model, reference, tuple(obstacles if c.obstacle_cbf else ()),
                                         1.0 / c.rate_hz, c.w, s)
    return registry.controller_type(c.kind).build(context, c.options)
