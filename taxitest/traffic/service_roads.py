"""Service roads from an X-Plane apt.dat file: the ground-vehicle network (rows 1201 and 1206).

In apt.dat (1000 and later) the taxi-route network's nodes are rows `1201 lat lon usage id [name]`; edges
that only ground vehicles use are rows `1206 from to oneway|twoway [name]` between those nodes (aircraft
edges are 1202 rows, read by taxitest.airport.apt_dat). A vehicle's path between two nodes is the shortest
one along the 1206 edges (one-way edges in their direction only). Only the first airport of the file is
read. Errors name the file and the line.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

from taxitest.errors import InputError

_HEADERS = {"1", "16", "17"}


@dataclass
class ServiceRoads:
    source: str
    nodes: dict[str, tuple[float, float]] = field(default_factory=dict)  # id -> (lat, lon) [deg]
    names: dict[str, str] = field(default_factory=dict)  # id -> the 1201 row's name ("" when none)
    edges: list[tuple[str, str, bool, str]] = field(default_factory=list)  # (a, b, one_way, name)

    def find(self, key: str) -> str:
        """A node id from an id or a (unique) 1201 name."""
        if key in self.nodes:
            return key
        matches = [i for i, n in self.names.items() if n and n.lower() == key.lower()]
        if len(matches) == 1:
            return matches[0]
        on_roads = sorted({e[0] for e in self.edges} | {e[1] for e in self.edges})
        if matches:
            raise InputError(f"{self.source}: service-road node name {key!r} is used by nodes {', '.join(matches)}; "
                             "expected an id")
        raise InputError(f"{self.source}: no service-road node {key!r}; the 1206 edges join nodes "
                         f"{', '.join(on_roads[:20])}{' …' if len(on_roads) > 20 else ''}")

    def path(self, start: str, goal: str) -> list[tuple[float, float]]:
        """(lat, lon) [deg] of the nodes on the shortest service-road path from start to goal (ids or names)."""
        import networkx as nx

        a, b = self.find(start), self.find(goal)
        graph = nx.DiGraph()
        for u, v, one_way, _ in self.edges:
            length = _distance(self.nodes[u], self.nodes[v])
            graph.add_edge(u, v, length=length)
            if not one_way:
                graph.add_edge(v, u, length=length)
        if a not in graph or b not in graph:
            missing = a if a not in graph else b
            raise InputError(f"{self.source}: node {missing} is on no service-road (1206) edge")
        try:
            ids = nx.shortest_path(graph, a, b, weight="length")
        except nx.NetworkXNoPath:
            raise InputError(f"{self.source}: no service-road path from {start!r} to {goal!r} "
                             "(one-way 1206 edges are followed in their direction only)") from None
        return [self.nodes[i] for i in ids]


def _distance(p: tuple[float, float], q: tuple[float, float]) -> float:
    """Great-circle distance [m] between two (lat, lon) [deg] (enough to rank paths on one airport)."""
    lat = math.radians(0.5 * (p[0] + q[0]))
    dy = math.radians(q[0] - p[0]) * 6_371_000.0
    dx = math.radians(q[1] - p[1]) * 6_371_000.0 * math.cos(lat)
    return math.hypot(dx, dy)


def read_service_roads(path: str | Path) -> ServiceRoads:
    """The 1201 nodes and 1206 edges of the first airport of an apt.dat file."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8", errors="replace")
    except OSError as exc:
        raise InputError(f"{path}: cannot read the apt.dat file ({exc.strerror})") from None
    roads = ServiceRoads(str(path))
    lines = text.splitlines()
    if not lines or lines[0].strip() not in ("I", "A"):
        raise InputError(f"{path}: line 1: expected 'I' or 'A' (an X-Plane apt.dat file starts with its origin line)")
    seen_header = False
    pending: list[tuple[int, list[str]]] = []
    for number, line in enumerate(lines[2:], start=3):
        fields = line.split()
        if not fields:
            continue
        code = fields[0]
        if code == "99" or (code in _HEADERS and seen_header):
            break
        if code in _HEADERS:
            seen_header = True
        elif code == "1201":
            if len(fields) < 5:
                raise InputError(f"{path}: line {number}: row 1201 ends early; expected 'lat lon usage id [name]'")
            lat, lon = _number(path, number, fields[1], "latitude"), _number(path, number, fields[2], "longitude")
            if not (-90 <= lat <= 90 and -180 <= lon <= 180):
                raise InputError(f"{path}: line {number}: ({lat}, {lon}) is not a latitude/longitude in degrees")
            roads.nodes[fields[4]] = (lat, lon)
            roads.names[fields[4]] = " ".join(fields[5:])
        elif code == "1206":
            if len(fields) < 4 or fields[3] not in ("oneway", "twoway"):
                raise InputError(f"{path}: line {number}: row 1206: expected 'from to oneway|twoway [name]'")
            pending.append((number, fields))
    for number, fields in pending:
        for end in fields[1:3]:
            if end not in roads.nodes:
                raise InputError(f"{path}: line {number}: row 1206: node {end} is not a 1201 node")
        if fields[1] != fields[2]:
            roads.edges.append((fields[1], fields[2], fields[3] == "oneway", " ".join(fields[4:])))
    if not roads.edges:
        raise InputError(f"{path}: no service-road edges (rows 1206) in the first airport of the file")
    return roads


def _number(path: Path, number: int, text: str, what: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise InputError(f"{path}: line {number}: {what} {text!r} is not a number") from None
    if not math.isfinite(value):
        raise InputError(f"{path}: line {number}: {what} {text!r} is not finite")
    return value
