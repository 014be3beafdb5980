"""Planned routes kept on disk, so that a run of an unchanged scenario reads its route back instead of
building the turn graph (which needs networkx) and projecting the airport's nodes (which needs pyproj).

The planner (taxitest.routing.planner: Dijkstra on the networkx turn graph) stays the definition of a route;
the cache only stores what it returned. One JSON file per query in <cache root>/routes (the root: see
taxitest.disk_cache), named by the query's key: a SHA-256 of the airport file's bytes, the turn limits
(radius, max turn, pushback radius; floats exactly), the start and goal as asked, the runways allowed, the
source text of every module that reads the airport or computes the route (SOURCES) and the versions of
numpy, networkx and pyproj. Floats are written as Python's repr, which reads back as the same float, so a
route read back equals the planned one bit for bit (tests/routing/test_route_cache.py).
A file is written atomically and holds its key and a digest of its route; one whose key, digest or layout
does not match (stale, truncated, corrupt), or whose route is not one of the airport's (on_airport: a hand edit
with its digest made again, a route of another version of the airport file), is planned again and replaced,
never used. A query that fails
(an InputError: no route, an unknown place) is not cached, so its message is the planner's. An airport
without a file, or a cache folder that cannot be read or written, only costs the planning.
"""

from __future__ import annotations

import hashlib
import json
import math
from pathlib import Path

import numpy as np

from taxitest.disk_cache import cache_root, digest_of, read_cache_file, remove_stale_temporaries, write_atomic
from taxitest.routing.route import Manoeuvre, Route

ROUTE_FORMAT = 1  # the file layout below; part of every key
PACKAGES = ("numpy", "networkx", "pyproj")  # what a route's numbers go through
_PACKAGE = Path(__file__).resolve().parents[1]  # taxitest/


def sources() -> tuple[Path, ...]:
    """The modules that read an airport file or plan on it: taxitest/airport/ and taxitest/routing/ whole, and
    the frames, reference, interfaces, units and errors modules they use."""
    files = sorted((_PACKAGE / "airport").glob("*.py")) + sorted((_PACKAGE / "routing").glob("*.py"))
    return tuple(files) + tuple(_PACKAGE / f"{m}.py" for m in ("frames", "reference", "interfaces", "units", "errors"))


def route_key(airport, start: str, goal: str, limits: tuple, allow_runways: set[str]) -> str | None:
    """The cache key of one query (see the module docstring); None when it cannot be cached (an airport without
    a file, a limit that is not a finite float, a source or package that cannot be read)."""
    q, max_turn, push = limits
    numbers = [q, max_turn] + ([] if push is None else [push])
    if airport.file is None or not all(isinstance(x, (int, float)) and math.isfinite(x) for x in numbers):
        return None
    query = json.dumps({
        "format": ROUTE_FORMAT, "start": start, "goal": goal, "allow_runways": sorted(allow_runways),
        "turn_radius_m": float(q).hex(), "max_turn_deg": float(max_turn).hex(),
        "pushback_radius_m": None if push is None else float(push).hex(),
    }, sort_keys=True)
    return digest_of(query, (Path(airport.file), *sources()), PACKAGES)


def cached_route(airport, start: str, goal: str, limits: tuple, allow_runways: set[str],
                 folder: Path | None = None) -> tuple[Route, str]:
    """(the route of plan_route(airport, start, goal, limits, allow_runways=...), where it came from: "cache",
    "planned" or "planned, not cached (why)"). limits: (turn radius [m], max turn [deg], pushback radius [m]
    or None). InputError as plan_route raises it."""
    key = route_key(airport, start, goal, limits, allow_runways)
    if key is None:
        why = "no key: an airport without a file, or a source or package not found"
        return _plan(airport, start, goal, limits, allow_runways), f"planned, not cached ({why})"
    folder = cache_root() / "routes" if folder is None else Path(folder)
    path = folder / f"route-{key[:40]}.json"
    try:
        route = load(path, key)
        if not on_airport(route, airport, limits):
            raise ValueError("a route that is not one of this airport's under these limits")
        return route, "cache"
    except Exception:  # noqa: BLE001 - missing, stale, truncated, corrupt in any way: planned again
        pass
    route = _plan(airport, start, goal, limits, allow_runways)
    try:
        folder.mkdir(parents=True, exist_ok=True)
        save(route, path, key)
    except OSError as exc:
        return route, f"planned, not cached ({exc.strerror or exc})"
    remove_stale_temporaries(path)
    return route, "planned"


def on_airport(route: Route, airport, limits: tuple) -> bool:
    """Whether a route read back is still a route of this airport: its nodes are the airport's, at the airport's
    positions bit for bit, its taxi part keeps the turn rules on the airport's edges, and the waypoints the
    reference follows are the taxi nodes' positions with at most the three points the planner may add (a
    pushback's end, a stand's corner at each end). A file edited by hand with its digest made again (a corner
    cut across the grass) or written from another version of the airport file is so planned again, never used."""
    from taxitest.routing.route_check import route_violations
    from taxitest.routing.turn_graph import directed_edges

    if any(n not in airport.nodes for m in route.manoeuvres for n in m.nodes):
        return False
    if any(n not in airport.nodes for n in route.nodes):
        return False
    if not np.array_equal(route.xy, np.array([airport.xy(n) for n in route.nodes], dtype=float).reshape(-1, 2)):
        return False
    taxi = route.taxi_nodes
    if route_violations(directed_edges(airport), taxi, limits[0], limits[1]):
        return False
    return _subsequence(route.xy[route.taxi_span[0]:route.taxi_span[1]].tolist(), route.taxi_xy.tolist(), 3)


def _subsequence(points: list, waypoints: list, extra: int) -> bool:
    """Whether points are waypoints in order with at most extra others between or around them."""
    k = 0
    for w in waypoints:
        if k < len(points) and w == points[k]:
            k += 1
    return k == len(points) and len(waypoints) - len(points) <= extra


def _plan(airport, start, goal, limits, allow_runways) -> Route:
    from taxitest.routing.planner import plan_route

    return plan_route(airport, start, goal, limits, allow_runways=allow_runways)


def save(route: Route, path: Path, key: str) -> None:
    """Write a route and its key to path atomically."""
    body = route_to_json(route)
    doc = {"format": ROUTE_FORMAT, "key": key, "digest": _digest(body), "route": body}
    write_atomic(Path(path), (json.dumps(doc, sort_keys=True) + "\n").encode())


def load(path: Path, key: str) -> Route:
    """The route in path; ValueError (or OSError, KeyError, TypeError) when it is not a whole route for key."""
    doc = json.loads(read_cache_file(Path(path)))
    if doc.get("format") != ROUTE_FORMAT or doc.get("key") != key:
        raise ValueError("a route file for another key or format")
    if _digest(doc["route"]) != doc.get("digest"):
        raise ValueError("a route file whose route does not match its digest")
    return route_from_json(doc["route"])


def _digest(body: dict) -> str:
    return hashlib.sha256(json.dumps(body, sort_keys=True).encode()).hexdigest()


def route_to_json(route: Route) -> dict:
    """Every field of a route, exactly: arrays as nested lists of floats (written as repr, read back the same)."""
    return {
        "start": route.start, "goal": route.goal, "nodes": list(route.nodes), "names": list(route.names),
        "xy": _points_out(route.xy), "length_m": float(route.length_m),
        "turn_angles_deg": [float(a) for a in route.turn_angles_deg],
        "turn_radius_m": float(route.turn_radius_m), "max_turn_deg": float(route.max_turn_deg),
        "undirected_nodes": None if route.undirected_nodes is None else list(route.undirected_nodes),
        "undirected_length_m": _float_out(route.undirected_length_m), "why": route.why,
        "takeoff_theta": _float_out(route.takeoff_theta), "allowed_runways": sorted(route.allowed_runways),
        "taxi_span": [int(i) for i in route.taxi_span],
        "manoeuvres": [_manoeuvre_out(m) for m in route.manoeuvres],
        "start_theta": _float_out(route.start_theta), "goal_theta": _float_out(route.goal_theta),
        "taxi_waypoints": None if route.taxi_waypoints is None else _points_out(route.taxi_waypoints),
    }


def route_from_json(d: dict) -> Route:
    """The Route of route_to_json's dict; ValueError, KeyError or TypeError when it is not one."""
    nodes, names = _strings(d["nodes"]), _strings(d["names"])
    xy = _points_in(d["xy"])
    first, last = (int(i) for i in d["taxi_span"])
    if not (len(nodes) == len(names) == len(xy) >= 2 and 0 <= first < last <= len(nodes)):
        raise ValueError("a route whose nodes, names, positions and taxi span do not agree")
    und = d["undirected_nodes"]
    return Route(
        start=_string(d["start"]), goal=_string(d["goal"]), nodes=nodes, names=names, xy=xy,
        length_m=_float_in(d["length_m"]), turn_angles_deg=[_float_in(a) for a in d["turn_angles_deg"]],
        turn_radius_m=_float_in(d["turn_radius_m"]), max_turn_deg=_float_in(d["max_turn_deg"]),
        undirected_nodes=None if und is None else _strings(und),
        undirected_length_m=_optional_float(d["undirected_length_m"]), why=_string(d["why"]),
        takeoff_theta=_optional_float(d["takeoff_theta"]), allowed_runways=frozenset(_strings(d["allowed_runways"])),
        taxi_span=(first, last), manoeuvres=[_manoeuvre_in(m) for m in d["manoeuvres"]],
        start_theta=_optional_float(d["start_theta"]), goal_theta=_optional_float(d["goal_theta"]),
        taxi_waypoints=None if d["taxi_waypoints"] is None else _points_in(d["taxi_waypoints"]),
    )


def _manoeuvre_out(m: Manoeuvre) -> dict:
    return {"kind": m.kind, "nodes": list(m.nodes), "names": list(m.names), "xy": _points_out(m.xy),
            "turn_radius_m": float(m.turn_radius_m), "start_theta": float(m.start_theta),
            "end_theta": float(m.end_theta), "reason": m.reason}


def _manoeuvre_in(d: dict) -> Manoeuvre:
    return Manoeuvre(kind=_string(d["kind"]), nodes=tuple(_strings(d["nodes"])), names=tuple(_strings(d["names"])),
                     xy=_points_in(d["xy"]), turn_radius_m=_float_in(d["turn_radius_m"]),
                     start_theta=_float_in(d["start_theta"]), end_theta=_float_in(d["end_theta"]),
                     reason=_string(d["reason"]))


def _points_out(a: np.ndarray) -> list:
    return np.asarray(a, dtype=np.float64).tolist()


def _points_in(rows) -> np.ndarray:
    if not isinstance(rows, list) or not all(isinstance(r, list) and len(r) == 2 for r in rows):
        raise ValueError("expected a list of (x, y) points")
    out = np.array([[_float_in(x), _float_in(y)] for x, y in rows], dtype=np.float64).reshape(-1, 2)
    if not len(out):
        raise ValueError("expected at least one point")
    return out


def _float_out(x) -> float | None:
    return None if x is None else float(x)


def _float_in(x) -> float:
    if isinstance(x, bool) or not isinstance(x, (int, float)):
        raise TypeError(f"expected a number, got {x!r}")
    return float(x)


def _optional_float(x) -> float | None:
    return None if x is None else _float_in(x)


def _string(x) -> str:
    if not isinstance(x, str):
        raise TypeError(f"expected a string, got {x!r}")
    return x


def _strings(xs) -> list[str]:
    if not isinstance(xs, list):
        raise TypeError(f"expected a list of strings, got {xs!r}")
    return [_string(x) for x in xs]
