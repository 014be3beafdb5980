"""Turns a scenario's traffic into parts: one set of run parts per aircraft, the ground vehicles, the safe
distance of every pair, the resolved (re-timed) references, and each controller's view of the others.

Each traffic aircraft is built exactly like the ego (taxitest.scenario.build) from a scenario derived from
the ego's: its own name, aircraft, route, controller, plant and [model], the same airport, disturbance and
static obstacles (placed where the ego's scenario puts them). After conflict resolution every aircraft's
reference is a RetimedReference on the run's clock (a late start and holds); the controllers and safety
monitors are then made on those references, each controller with a MovingObstacle per other vehicle.
"""

from __future__ import annotations

import copy
import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from taxitest.errors import InputError
from taxitest.safety_monitor import SafetyMonitor
from taxitest.traffic.prediction import MovingObstacle, Plan, PlanFeed
from taxitest.traffic.priority import PriorityRule
from taxitest.traffic.resolution import Agent, Resolution, resolve_conflicts
from taxitest.traffic.schema import EGO, LOCAL_EXTENT_M, TrafficSpec, VehicleEntrySpec
from taxitest.traffic.sizes import aircraft_radius, pair_key, pair_safe_distance
from taxitest.traffic.timing import RetimedReference
from taxitest.traffic.vehicles import GroundVehicle, VehicleSpec

DURATION_FACTOR, DURATION_MARGIN_S = 1.3, 30.0  # a run may take this long: factor × its timed reference + margin


@dataclass
class Member:
    """One aircraft: its run parts (reference: the re-timed one), and what traffic needs to know of it."""

    name: str
    parts: object  # taxitest.scenario.build.RunParts
    start_time: float  # [s]
    cooperative: bool
    radius: float  # [m] bounding disc
    corridor: float  # [m] its controller's w
    hold_points: list[tuple[float, str]]
    runway_spans: list[tuple[float, float, str]]
    track: object = None  # its timed track on the run's clock (RetimedReference or PushbackTrack): what is re-timed
    obstacles: list[MovingObstacle] = field(default_factory=list)  # the others, as its controller sees them

    @property
    def reference(self):
        """What its safety monitor judges against (the re-timed reference; after a pushback, the phased one)."""
        return self.parts.reference


class PushbackTrack:
    """The timed track of an aircraft whose route starts with a pushback: the tug's path until the tow ends,
    then its taxi reference re-timed on the run's clock (standing at the taxi start until the handover). Holds
    go on the taxi part only (s: along the taxi path)."""

    def __init__(self, pushback, taxi: RetimedReference):
        self.pushback = pushback
        self.taxi = taxi
        self.duration = taxi.duration
        self.length = taxi.length
        self.holds = taxi.holds

    def with_hold(self, hold) -> "PushbackTrack":
        return PushbackTrack(self.pushback, self.taxi.with_hold(hold))

    def sample(self, t):
        return self.taxi.sample(t)

    def position(self, t) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        towed = np.asarray(self.pushback.path.sample(t).p)
        return np.where((t < self.pushback.t_tow)[..., None], towed, self.taxi.position(t))

    def project(self, point):
        return self.taxi.project(point)

    def at_length(self, s):
        return self.taxi.at_length(s)


@dataclass
class TrafficParts:
    members: list[Member]  # the ego first
    vehicles: dict[str, GroundVehicle]
    cooperative_vehicles: set[str]
    safe: dict[tuple[str, str], float]  # Δ of every pair [m]
    required: dict[tuple[str, str], float]  # what their timed tracks must keep [m]
    resolution: Resolution  # the holds planned (none without resolution) and the conflicts left to the barriers
    feeds: dict[str, PlanFeed]  # the latest plan of every vehicle, one per broadcaster
    duration: float  # [s] the longest the run may take

    def member(self, name: str) -> Member:
        return next(m for m in self.members if m.name == name)


def build_traffic(scenario, traffic: TrafficSpec, ego_parts, build_parts) -> TrafficParts:
    """Traffic parts for a scenario whose ego is already built (ego_parts); build_parts: the scenario builder."""
    source = scenario.source
    airport = ego_parts.airport
    static_specs = _absolute_obstacles(scenario, ego_parts)
    decel = traffic.coordination.hold_decel
    members = [_member(EGO, ego_parts, 0.0, traffic.coordination.cooperative, decel, source)]
    for i, entry in enumerate(traffic.aircraft):
        if scenario.duration and entry.start_time >= scenario.duration:
            raise InputError(f"{source}: key {entry.key}.start_time: {entry.start_time:g} s is not before the run's "
                             f"duration {scenario.duration:g} s; expected a start within the run (or a longer "
                             "duration)")
        derived = dataclasses.replace(
            scenario, name=f"{scenario.name}/{entry.name}", source=f"{source}: traffic[{i}]", aircraft=entry.aircraft,
            route=entry.route, controller=entry.controller, plant=entry.plant, model=entry.model,
            obstacles=static_specs, seed=scenario.seed + 1009 * (i + 1), resolved=copy.deepcopy(scenario.resolved),
            origin=None, traffic=None,
        )
        parts = build_parts(derived)
        members.append(_member(entry.name, parts, entry.start_time, entry.cooperative, decel, f"{source}: {entry.key}"))
        _fold_resolved(scenario.resolved, i, derived.resolved)
    vehicles = {v.name: _vehicle(v, airport, source) for v in traffic.vehicles}
    safe, required = _separations(members, vehicles, traffic, source)
    _check_starts(members, vehicles, safe, source)
    c = traffic.coordination
    if c.resolution:
        rule = PriorityRule(order=c.priority, runway_first=c.runway_first)
        agents = [Agent(m.name, m.track, m.hold_points, rank, m.runway_spans) for rank, m in enumerate(members)]
        resolution = resolve_conflicts(agents, vehicles, required, rule, max_hold_s=c.max_hold_s)
        for m in members:
            _retime(m, resolution.references[m.name])
    else:  # nothing is re-timed; the conflicts found are what the barriers must handle
        resolution = Resolution({m.name: m.track for m in members}, [], _conflicts(members, vehicles, required))
    feeds = {m.name: PlanFeed(Plan.standing(0.0, (m.parts.start.x, m.parts.start.y))) for m in members}
    feeds.update({name: PlanFeed(Plan.standing(0.0, v.position(0.0))) for name, v in vehicles.items()})
    for m in members:
        margin = m.parts.scenario.controller.obstacle_margin
        m.obstacles = [MovingObstacle(other, safe[_key(m.name, other)] + margin, feeds[other])
                       for other in feeds if other != m.name]
    longest = max([DURATION_FACTOR * m.reference.duration + DURATION_MARGIN_S for m in members]
                  + [v.duration + DURATION_MARGIN_S for v in vehicles.values()])
    duration = scenario.duration or longest
    cooperative = {v.name for v in traffic.vehicles if v.cooperative}
    return TrafficParts(members, vehicles, cooperative, safe, required, resolution, feeds, duration)


def _conflicts(members: list[Member], vehicles: dict, required) -> list:
    from taxitest.traffic.conflicts import find_conflicts, time_grid

    tracks = {m.name: m.track for m in members} | dict(vehicles)
    names = list(tracks)
    pairs = [(a, b) for i, a in enumerate(names) for b in names[i + 1:] if a not in vehicles or b not in vehicles]
    t = time_grid(max(tr.duration for tr in tracks.values()) + 5.0)
    return find_conflicts(tracks, required, t, pairs)


def _fold_resolved(resolved: dict, index: int, derived: dict) -> None:
    """What building a traffic aircraft filled in (its turn radius and limit, its whole [model]) goes into
    the scenario's resolved [[traffic]] entry, so that scenario.toml runs again as it is."""
    entries = resolved.get("traffic", [])
    if index < len(entries):
        entry = entries[index]
        for key in ("turn_radius", "max_turn_deg"):
            if derived.get("route", {}).get(key) is not None:
                entry[key] = derived["route"][key]
        entry["model"] = dict(derived.get("model", entry.get("model", {})))


def _key(a: str, b: str) -> tuple[str, str]:
    return (a, b) if a <= b else (b, a)


def _member(name: str, parts, start_time: float, cooperative: bool, decel: float, where: str) -> Member:
    base = parts.reference if parts.pushback is None else parts.reference.taxi  # holds go on the taxi path
    aircraft = parts.aircraft
    radius = aircraft_radius(aircraft.wingspan_m, aircraft.length_m)
    points = [(0.0, "start")]
    spans = []
    route = parts.route
    if route is not None:
        airport = parts.airport
        ids = list(route.taxi_nodes)
        s_of = {}
        for node_id in ids:
            s, _ = base.project(airport.xy(node_id))
            s_of[node_id] = float(s)
            points.append((float(s), airport.nodes[node_id].name or node_id))
        edges = {frozenset((e.a, e.b)): e for e in airport.edges}
        for a, b in zip(ids[:-1], ids[1:]):
            edge = edges.get(frozenset((a, b)))
            if edge is not None and edge.runway:
                spans.append((s_of[a], s_of[b], edge.runway))
    if parts.pushback is None:
        timed = RetimedReference(base, decel=decel, start_delay=start_time)
    elif start_time > 0:
        raise InputError(f"{where}: a route that starts with a pushback (from a stand) starts at start_time = 0 "
                         f"(got {start_time:g} s); expected start_time = 0, or a start that is not a stand")
    else:
        timed = PushbackTrack(parts.pushback, RetimedReference(base, decel=decel, start_delay=parts.pushback.t_taxi))
    member = Member(name, parts, start_time, cooperative, radius, parts.scenario.controller.w, points, spans)
    _retime(member, timed)
    return member


def _retime(member: Member, track) -> None:
    """Put a (re-timed) track into a member's parts: its controller tracks it, its safety monitor judges against
    it (after a pushback: the phased reference, pushback then the re-timed taxi reference)."""
    p = member.parts
    member.track = track
    if isinstance(track, PushbackTrack):
        from taxitest.pushback import PhasedReference

        taxi = track.taxi
        local = RetimedReference(taxi.base, list(taxi.holds), decel=taxi.decel)  # the taxi part on its own clock
        judged = PhasedReference(p.pushback, local)
        member.parts = dataclasses.replace(p, reference=judged, control_reference=taxi,
                                           monitor=SafetyMonitor(judged, p.monitor.obstacles, p.monitor.w))
        return
    member.parts = dataclasses.replace(p, reference=track,
                                       monitor=SafetyMonitor(track, p.monitor.obstacles, p.monitor.w))


def _absolute_obstacles(scenario, ego_parts) -> tuple:
    """The ego's static obstacles where its scenario placed them, as xy specs for the other aircraft."""
    return tuple(dataclasses.replace(spec, at_sample=None, at_distance=None, offset=0.0, latlon=None,
                                     xy=tuple(float(v) for v in ob.position(0.0)))
                 for spec, ob in zip(scenario.obstacles, ego_parts.obstacles))


def _vehicle(v: VehicleEntrySpec, airport, source: str) -> GroundVehicle:
    if v.path is not None:
        points = v.path
    elif v.latlon is not None:
        points = tuple(tuple(float(c) for c in airport.frame.to_local_point(lat, lon)) for lat, lon in v.latlon)
        _on_the_airport(points, v.latlon, f"{v.key}.latlon", airport, source)
    elif v.nodes is not None:
        try:
            points = tuple(tuple(float(c) for c in airport.xy(airport.find_node(n).id)) for n in v.nodes)
        except InputError as exc:
            raise InputError(f"{source}: key {v.key}.nodes: {exc}") from None
    else:
        from taxitest.traffic.service_roads import read_service_roads

        try:
            roads = read_service_roads(v.service_roads)
            latlon = roads.path(v.start, v.goal)
        except InputError as exc:
            raise InputError(f"{source}: key {v.key}.service_roads: {exc}") from None
        points = tuple(tuple(float(c) for c in airport.frame.to_local_point(lat, lon)) for lat, lon in latlon)
        _on_the_airport(points, latlon, f"{v.key}.service_roads", airport, source)
    try:
        return GroundVehicle(VehicleSpec(v.name, points, v.speed, v.start_time, v.accel, v.turn_radius, v.length_m,
                                         v.width_m))
    except InputError as exc:
        raise InputError(f"{source}: key {v.key}: {exc}") from None


def _on_the_airport(points, latlon, key: str, airport, source: str) -> None:
    """Waypoints given in degrees must lie within LOCAL_EXTENT_M of the airport, as a path in metres must
    (swapped [lon, lat], or another airport's apt.dat, put a vehicle where it meets no one)."""
    for i, (p, ll) in enumerate(zip(points, latlon)):
        if not all(abs(c) <= LOCAL_EXTENT_M for c in p):
            where = f"{key}[{i}]" if key.endswith(".latlon") else f"{key} node {i}"
            raise InputError(f"{source}: key {where}: {[float(c) for c in ll]} is {math.hypot(*p) / 1000:.4g} km "
                             f"from {airport.icao}; expected a position within {LOCAL_EXTENT_M / 1000:g} km of the "
                             "airport ([lat, lon] in degrees)")


def _separations(members: list[Member], vehicles: dict[str, GroundVehicle], traffic: TrafficSpec, source: str):
    """(Δ per pair, required track separation per pair) [m]: pairs table > separation_m > the sizes."""
    c = traffic.coordination
    named = dict(c.pairs)
    radius = {m.name: m.radius for m in members} | {n: v.radius for n, v in vehicles.items()}
    corridor = {m.name: m.corridor for m in members} | {n: 0.0 for n in vehicles}
    names = list(radius)
    safe, required = {}, {}
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            key = pair_key(a, b)
            if key in named:
                delta = named[key]
            elif c.separation_m is not None:
                delta = c.separation_m
            else:
                delta = pair_safe_distance(radius[a], radius[b], c.clearance_m)
                if delta <= 0:  # two points without size and no clearance: nothing would ever be unsafe
                    raise InputError(
                        f"{source}: pair {key}: safe distance {delta:g} m from bounding radii {radius[a]:g} m and "
                        f"{radius[b]:g} m and clearance_m = {c.clearance_m:g}; expected a safe distance above 0 "
                        "(give [coordination] clearance_m, separation_m or pairs)")
            buffer = c.buffer_m if c.buffer_m is not None else corridor[a] + corridor[b]
            safe[_key(a, b)] = delta
            required[_key(a, b)] = delta + buffer
    return safe, required


def _check_starts(members: list[Member], vehicles: dict[str, GroundVehicle], safe, source: str) -> None:
    """Two aircraft (or an aircraft and a vehicle) may not start closer than their Δ: the run would begin unsafe."""
    where = {m.name: (np.array([m.parts.start.x, m.parts.start.y]), m.name) for m in members}
    where |= {n: (np.asarray(v.position(0.0)), n) for n, v in vehicles.items()}
    names = list(where)
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            if a in vehicles and b in vehicles:
                continue
            gap = float(np.linalg.norm(where[a][0] - where[b][0]))
            delta = safe[_key(a, b)]
            if gap < delta:
                raise InputError(
                    f"{source}: {a} and {b} start {gap:.1f} m apart, inside their safe distance {delta:.1f} m; "
                    f"expected starts at least that far apart (or a smaller [coordination] pairs value)"
                )
