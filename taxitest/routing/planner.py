"""Shortest turn-feasible route between two places of an airport (Dijkstra on the turn graph), and
how it differs from the shortest path of the undirected taxiway graph.

A place is a node's name, a runway end ("10", "RWY 10", "runway 05") or a node id ("id:103"); see
taxitest.airport.lookup for the order.
Going to a runway end means arriving at its threshold node able to line up: the last leg is within
the turn limit of the takeoff direction. Starting from one, any first edge is fine. A route only
runs along the runways of its two ends (crossing others is fine) unless allow_runways names more.

Stands (parking, hangar, gate) hang off the network on a short spur, often a pushback route or a
link derived by the importer, at whatever angle the data gives. When no route keeps the turn rules
all the way into or out of the stand, the planner lets the aircraft be pushed back (towed) from the
stand to the spur's junction, leaving it free to face any way there, or pivot from the junction
into the stand. Those manoeuvres are listed in Route.manoeuvres; the turn rules hold on the taxi
part (Route.taxi_nodes), which is what the reference trajectory follows.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property

import networkx as nx
import numpy as np

from taxitest.airport.lookup import find_place, runway_end_node
from taxitest.airport.model import Airport, RunwayEnd
from taxitest.errors import InputError
from taxitest.reference import Reference, build_reference
from taxitest.routing.route_check import route_violations, turn_angles
from taxitest.routing.turn_graph import DirectedEdges, build_turn_graph, directed_edges


@dataclass(frozen=True)
class Place:
    """A resolved start or goal: its airport node, and the runway end when it names one."""

    asked: str
    node: str
    runway_end: RunwayEnd | None = None
    takeoff_theta: float | None = None  # [rad] direction of the takeoff roll from that end
    runway: str | None = None  # the runway's name


@dataclass(frozen=True)
class Route:
    """A turn-feasible route. Lengths [m], angles [deg], positions in the airport's local frame [m]."""

    start: str
    goal: str
    nodes: list[str]
    names: list[str]
    xy: np.ndarray
    length_m: float
    turn_angles_deg: list[float]
    turn_radius_m: float
    max_turn_deg: float
    undirected_nodes: list[str] | None
    undirected_length_m: float | None
    why: str  # how it differs from the shortest undirected path ("" when it is that path)
    takeoff_theta: float | None = None
    allowed_runways: frozenset[str] = field(default_factory=frozenset)
    taxi_span: tuple[int, int] = (0, 0)  # nodes[i:j] taxied under the turn rules (the rest: stand manoeuvres)
    manoeuvres: list[str] = field(default_factory=list)

    @property
    def taxi_nodes(self) -> list[str]:
        return self.nodes[self.taxi_span[0]:self.taxi_span[1]]

    @property
    def taxi_xy(self) -> np.ndarray:
        return self.xy[self.taxi_span[0]:self.taxi_span[1]]

    @property
    def max_turn_taken_deg(self) -> float:
        return max(self.turn_angles_deg, default=0.0)

    def reference(self, speed: float, **profile) -> Reference:
        """The reference trajectory of the taxi part at speed [m/s] (keywords: see build_reference)."""
        return build_reference(self.taxi_xy, self.turn_radius_m, speed, **profile)

    def to_dict(self) -> dict:
        return {
            "start": self.start,
            "goal": self.goal,
            "nodes": self.nodes,
            "names": self.names,
            "xy_m": np.round(self.xy, 3).tolist(),
            "length_m": round(self.length_m, 3),
            "turn_angles_deg": [round(a, 2) for a in self.turn_angles_deg],
            "taxi_nodes": self.taxi_nodes,
            "manoeuvres": self.manoeuvres,
            "turn_radius_m": self.turn_radius_m,
            "max_turn_deg": self.max_turn_deg,
            "undirected_nodes": self.undirected_nodes,
            "undirected_length_m": None if self.undirected_length_m is None else round(self.undirected_length_m, 3),
            "same_as_undirected": self.undirected_nodes == self.nodes,
            "why": self.why,
        }


class RoutePlanner:
    """Builds the turn graph of one airport for one aircraft once; plan() answers route queries."""

    def __init__(self, airport: Airport, turn_radius_m: float, max_turn_deg: float):
        if not turn_radius_m > 0 or not 0 <= max_turn_deg < 180:
            raise InputError(
                f"turn radius {turn_radius_m!r} m, max turn {max_turn_deg!r}°; expected a radius > 0 and 0 ≤ turn < 180"
            )
        self.airport = airport
        self.turn_radius_m = float(turn_radius_m)
        self.max_turn_deg = float(max_turn_deg)
        self.net: DirectedEdges = directed_edges(airport)
        self.graph = build_turn_graph(airport, turn_radius_m, max_turn_deg, terminals=True, net=self.net)
        self._arrivals: dict[str, list] = {}
        for node, data in self.graph.nodes(data=True):
            edge = data.get("edge")
            if edge is not None:
                self._arrivals.setdefault(edge[1], []).append(node)
        self._add_stand_manoeuvres()
        self._line_ups = {}
        for rw in airport.runways:
            for end in rw.ends:
                try:
                    place = self._runway_place(end.ident, end)
                except InputError:
                    continue  # a runway end off the network: resolve() reports it when asked
                self._line_ups[end.ident] = self._add_line_up_sink(place)

    def resolve(self, name: str) -> Place:
        """A place by name, runway end or id (see taxitest.airport.lookup); unknown -> InputError."""
        found = find_place(self.airport, name)
        if found.runway_end is None:
            return Place(name, found.node.id)
        return self._runway_place(name, found.runway_end, found.node.id)

    def _runway_place(self, asked: str, end: RunwayEnd, node: str | None = None) -> Place:
        runway = next(rw for rw in self.airport.runways if end in rw.ends)
        ends_xy = self.airport.runway_xy(runway)
        k = runway.ends.index(end)
        here, there = ends_xy[k], ends_xy[1 - k]
        theta = math.atan2(there[1] - here[1], there[0] - here[0])
        node = node or runway_end_node(self.airport, end)
        if node is None:
            raise InputError(f"{self.airport.icao}: runway end {end.ident} has no node on the taxi network")
        return Place(asked, node, end, theta, runway.name)

    def _add_stand_manoeuvres(self) -> None:
        """("pushback", S) → every first taxi move out of a spur's junction J, and every arrival at J →
        ("pivot", S), for each stand S; weights include the spur's length [m]."""
        arcs = []
        neighbours: dict[str, set[str]] = {}
        for e in self.airport.edges:
            neighbours.setdefault(e.a, set()).add(e.b)
            neighbours.setdefault(e.b, set()).add(e.a)
        for stand in self.airport.stands():
            s_id = stand.id
            for j in neighbours.get(s_id, set()) - {s_id}:
                spur = float(np.linalg.norm(self.airport.xy(j) - self.airport.xy(s_id)))
                starts = self.graph.successors(("start", j)) if ("start", j) in self.graph else ()
                for first in starts:
                    if self.graph.nodes[first]["edge"][1] != s_id:
                        d = self.graph.edges[("start", j), first]
                        arcs.append((("pushback", s_id), first, {**d, "weight": d["weight"] + spur}))
                for last in self._arrivals.get(j, ()):
                    if self.graph.nodes[last]["edge"][0] != s_id:
                        arcs.append((last, ("pivot", s_id), {"weight": spur, "turn_deg": 0.0, "runway": None}))
        self.graph.add_edges_from(arcs)

    def _add_line_up_sink(self, place: Place):
        """The virtual goal ("line_up", ident): reached from arrivals at the threshold able to line up."""
        sink = ("line_up", place.runway_end.ident)
        limit = math.radians(self.max_turn_deg) + 1e-12
        g = self.airport.xy(place.node)
        arcs = []
        for gnode in self._arrivals.get(place.node, ()):
            d = g - self.airport.xy(self.graph.nodes[gnode]["edge"][0])
            off = abs(math.remainder(math.atan2(d[1], d[0]) - place.takeoff_theta, 2 * math.pi))
            if off <= limit:
                arcs.append((gnode, sink, {"weight": 0.0, "turn_deg": math.degrees(off), "runway": None}))
        self.graph.add_node(sink)
        self.graph.add_edges_from(arcs)
        return sink

    def plan(self, start: str, goal: str, *, allow_runways: set[str] | None = None) -> Route:
        """The shortest turn-feasible route from start to goal (names, ids or runway ends)."""
        a, b = self.resolve(start), self.resolve(goal)
        if a.node == b.node:
            raise InputError(f"start {start!r} and goal {goal!r} are the same node {a.node}; expected two places")
        allowed = self._runway_names(allow_runways or ())
        for place in (a, b):
            if place.runway:
                allowed.add(place.runway)
            for e in self.airport.edges:
                if e.runway and place.node in (e.a, e.b):
                    allowed.add(e.runway)

        def weight(_u, _v, d):
            r = d["runway"]
            return d["weight"] if r is None or r in allowed else None

        sink = self._line_ups[b.runway_end.ident] if b.runway_end is not None else ("end", b.node)
        found = self._search(("start", a.node), sink, weight)
        if found is None:  # allow the stand manoeuvres, at the start, the end or both
            tries = [(("pushback", a.node), sink), (("start", a.node), ("pivot", b.node)),
                     (("pushback", a.node), ("pivot", b.node))]
            options = [(r, src, dst) for src, dst in tries if (r := self._search(src, dst, weight))]
            if options:
                found, src, dst = min(options, key=lambda o: o[0][0])
        if found is None:
            raise InputError(
                f"no feasible route from {start!r} to {goal!r}: no sequence of turns within "
                f"{self.max_turn_deg:g}° at radius {self.turn_radius_m:g} m joins them"
            )
        length, path = found
        nodes = [a.node] + [self.graph.nodes[n]["edge"][1] for n in path[1:-1]]
        manoeuvres = []
        first, last = 0, len(nodes)
        if path[0][0] == "pushback":
            first_edge = self.graph.nodes[path[1]]["edge"]
            nodes = [a.node, first_edge[0]] + nodes[1:]
            first = 1
            manoeuvres.append(f"pushback from {self._label(a.node)} to {self._label(first_edge[0])}")
        if path[-1][0] == "pivot":
            nodes.append(b.node)
            last = len(nodes) - 1
            manoeuvres.append(f"pivot from {self._label(nodes[-2])} into {self._label(b.node)}")
        xy = np.array([self.airport.xy(i) for i in nodes])
        taxi = xy[first:last]
        und_nodes, und_length = self._undirected_path(a.node, b.node)
        why = self._why(nodes, und_nodes, und_length, allowed, b.takeoff_theta)
        return Route(
            start=start, goal=goal, nodes=nodes, names=[self._label(i) for i in nodes], xy=xy,
            length_m=float(length), turn_angles_deg=np.degrees(turn_angles(taxi)).tolist() if len(taxi) > 2 else [],
            turn_radius_m=self.turn_radius_m, max_turn_deg=self.max_turn_deg,
            undirected_nodes=und_nodes, undirected_length_m=und_length, why=why,
            takeoff_theta=b.takeoff_theta, allowed_runways=frozenset(allowed),
            taxi_span=(first, last), manoeuvres=manoeuvres,
        )

    def _runway_names(self, names) -> set[str]:
        """The airport's names of the runways a route may also run along ("28/10" -> "10/28")."""
        labels = {e.runway for e in self.airport.edges if e.runway}
        out = set()
        for name in names:
            if name in labels:
                out.add(name)
                continue
            try:
                out.add(self.airport.runway_named(name).name)
            except InputError:
                known = ", ".join(sorted(labels | {rw.name for rw in self.airport.runways})) or "(none)"
                raise InputError(
                    f"{self.airport.icao}: no runway {name!r} to allow (--allow-runway, route.allow_runways); "
                    f"the runways are {known}"
                ) from None
        return out

    def _search(self, source, target, weight):
        """(length [m], path) of the turn graph's shortest path, or None."""
        try:
            return nx.bidirectional_dijkstra(self.graph, source, target, weight=weight)
        except (nx.NetworkXNoPath, nx.NodeNotFound):
            return None

    def _label(self, node_id: str) -> str:
        return self.airport.nodes[node_id].name or node_id

    @cached_property
    def _undirected(self) -> nx.Graph:
        graph = nx.Graph()
        graph.add_weighted_edges_from(
            (self.net.ids[a], self.net.ids[b], float(w)) for a, b, w in zip(self.net.frm, self.net.to, self.net.length)
        )
        return graph

    def _undirected_path(self, s: str, g: str):
        """The shortest path of the plain undirected taxiway graph (no turn, one-way or runway rules)."""
        try:
            length, path = nx.single_source_dijkstra(self._undirected, s, g, weight="weight")
        except (nx.NetworkXNoPath, nx.NodeNotFound):
            return None, None
        return path, float(length)

    def _why(self, nodes, und_nodes, und_length, allowed, takeoff_theta) -> str:
        if und_nodes is None:
            return "the undirected taxiway graph has no path either"
        if und_nodes == nodes:
            return ""
        forbidden = {r for r in self.net.runway if r} - allowed
        problems = route_violations(
            self.net, und_nodes, self.turn_radius_m, self.max_turn_deg,
            names={i: self._label(i) for i in und_nodes}, forbidden_runways=forbidden,
            line_up_theta=takeoff_theta,
        )
        head = f"the shortest undirected path ({und_length:.0f} m) "
        if not problems:
            return head + "is as long and also feasible; the planner picked another of equal length"
        return head + "is not taxiable: " + "; ".join(problems)


def plan_route(airport: Airport, start: str, goal: str, vehicle, *, allow_runways: set[str] | None = None) -> Route:
    """One route query. vehicle: an Aircraft (its [routing] table) or (turn_radius_m, max_turn_deg).
    For several queries build a RoutePlanner once and call plan()."""
    q, max_turn = _limits(vehicle)
    return RoutePlanner(airport, q, max_turn).plan(start, goal, allow_runways=allow_runways)


def _limits(vehicle) -> tuple[float, float]:
    routing = getattr(vehicle, "routing", None)
    if routing is not None:
        return routing.turn_radius_m, routing.max_turn_deg
    q, max_turn = vehicle
    return float(q), float(max_turn)
