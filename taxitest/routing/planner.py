"""Shortest turn-feasible route between two places of an airport (Dijkstra on the turn graph), and
how it differs from the shortest path of the undirected taxiway graph.

A place is a node's name, a runway end ("10", "RWY 10", "runway 05") or a node id ("id:103"); see
taxitest.airport.lookup for the order.
Going to a runway end means arriving at its threshold node able to line up: the last leg is within
the turn limit of the takeoff direction. Starting from one, any first edge is fine. A route only
runs along the runways of its two ends (crossing others is fine) unless allow_runways names more.

Stands (parking, hangar, gate) hang off the network on a short spur or a pushback route, and most
carry the heading the aircraft is parked at. Leaving a stand:
  - forward, when the parked heading is within FORWARD_EXIT_MAX_DEG of a spur: the route starts at
    the stand with the parked heading, and the reference first rolls straight along that heading
    and turns onto the spur with a fillet of radius q (a corner off the network, on the apron);
  - otherwise (the stand faces away from its exits, or the source marks the exit as a pushback
    route and gives no heading) with a pushback: a tug moves the aircraft tail first along the
    pushback route (the source's pushback edges up to the first node of the taxi network, else the
    spur) to the pushback point P, swinging the tail so that it stops on the line of the first taxi
    leg P→N, q·tan(Δ/2) + PUSHBACK_STRAIGHT_M beyond P, facing N. Δ, the tail swing, is within the
    aircraft's turn limit. The taxi part starts there.
Arriving at a stand with a parked heading means arriving nose-in: the last leg within
PARK_HEADING_MAX_DEG of that heading, and the reference ends with a fillet that leaves the aircraft
exactly at it. When no route does, the route ends at the spur's junction and the aircraft is towed in
(a tow_in manoeuvre, listed, not simulated). Manoeuvres are in Route.manoeuvres; the turn rules hold
on the taxi part (Route.taxi_nodes); Route.taxi_xy are the waypoints the reference follows.
"""

from __future__ import annotations

import math
from functools import cached_property

import networkx as nx
import numpy as np

from taxitest.airport.lookup import find_place, runway_end_node
from taxitest.airport.model import Airport, Edge, RunwayEnd
from taxitest.errors import InputError
from taxitest.frames import heading_to_theta, wrap_angle
from taxitest.reference import build_reference
from taxitest.routing.route import Manoeuvre, Place, Route
from taxitest.routing.route_check import route_violations, turn_angles
from taxitest.routing.turn_graph import DirectedEdges, build_turn_graph, directed_edges

FORWARD_EXIT_MAX_DEG = 90.0  # a spur more than this off the parked heading is behind the aircraft: no forward exit
PARK_HEADING_MAX_DEG = 90.0  # an arrival more than this off a stand's parked heading cannot park it nose-in
PUSHBACK_STRAIGHT_M = 5.0  # [m] straight the tug pushes along the first taxi leg's line after the tail swing
_ALIGNED_RAD = 1e-3  # [rad] a heading this close to a leg needs no corner to join it


class RoutePlanner:
    """Builds the turn graph of one airport for one aircraft once; plan() answers route queries."""

    def __init__(self, airport: Airport, turn_radius_m: float, max_turn_deg: float, *,
                 pushback_radius_m: float | None = None):
        if not turn_radius_m > 0 or not 0 <= max_turn_deg < 180:
            raise InputError(
                f"turn radius {turn_radius_m!r} m, max turn {max_turn_deg!r}°; expected a radius > 0 and 0 ≤ turn < 180"
            )
        push = turn_radius_m if pushback_radius_m is None else pushback_radius_m
        if not (math.isfinite(push) and 0 < push <= turn_radius_m):
            raise InputError(f"pushback radius {push!r} m; expected a radius > 0 and at most the turn radius "
                             f"{turn_radius_m:g} m (a tug turns the aircraft at least as tightly as it taxis)")
        self.airport = airport
        self.turn_radius_m = float(turn_radius_m)
        self.max_turn_deg = float(max_turn_deg)
        self.pushback_radius_m = float(push)
        self.net: DirectedEdges = directed_edges(airport)
        self.graph = build_turn_graph(airport, turn_radius_m, max_turn_deg, terminals=True, net=self.net)
        self._arrivals: dict[str, list] = {}
        for node, data in self.graph.nodes(data=True):
            edge = data.get("edge")
            if edge is not None:
                self._arrivals.setdefault(edge[1], []).append(node)
        self._links: dict[str, list[tuple[str, Edge]]] = {}
        for e in airport.edges:
            if e.a != e.b:
                self._links.setdefault(e.a, []).append((e.b, e))
                self._links.setdefault(e.b, []).append((e.a, e))
        self._stand_sources: dict[tuple[str, str], object] = {}  # lazily added stand sources and sinks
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

    def _add_line_up_sink(self, place: Place):
        """The virtual goal ("line_up", ident): reached from arrivals at the threshold able to line up."""
        sink = ("line_up", place.runway_end.ident)
        limit = math.radians(self.max_turn_deg) + 1e-12
        g = self.airport.xy(place.node)
        arcs = []
        for gnode in self._arrivals.get(place.node, ()):
            d = g - self.airport.xy(self.graph.nodes[gnode]["edge"][0])
            off = abs(wrap_angle(math.atan2(d[1], d[0]) - place.takeoff_theta))
            if off <= limit:
                arcs.append((gnode, sink, {"weight": 0.0, "turn_deg": math.degrees(off), "runway": None}))
        self.graph.add_node(sink)
        self.graph.add_edges_from(arcs)
        return sink

    def plan(self, start: str, goal: str, *, allow_runways: set[str] | None = None) -> Route:
        """The shortest turn-feasible route from start to goal (names, ids or runway ends).

        Tried in order, the first that exists wins: taxi out and in; pushback, then taxi in; taxi out,
        then tow in; pushback and tow in (pushback and tow-in are for stands only)."""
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
        forward = self._forward_exits(a.node)
        source = ("start", a.node)
        graph = self.graph

        def weight_for(restricted: bool):
            def weight(u, v, d):
                if restricted and u == source and graph.nodes[v]["edge"][1] not in forward:
                    return None
                r = d["runway"]
                return d["weight"] if r is None or r in allowed else None
            return weight

        if b.runway_end is not None:
            sink = self._line_ups[b.runway_end.ident]
        elif self._stand_theta(b.node) is not None:
            sink = self._park_sink(b.node)
        else:
            sink = ("end", b.node)
        sinks = [sink] + ([self._tow_in_sink(b.node)] if self._is_stand(b.node) else [])
        # (source, restricted, what the start is), in order of preference; the first route found wins
        starts = [(source, forward is not None, "")]
        if self._is_stand(a.node):
            starts.append((self._pushback_source(a.node), False, ""))
        tries = [(src, dst, restricted, mode) for src, restricted, mode in starts for dst in sinks]
        tries.sort(key=lambda x: sinks.index(x[1]))  # arriving without a tow-in before any start manoeuvre
        if self._is_stand(a.node):  # last resorts, listed and not simulated: the tug turns or tows it
            if forward is not None:
                tries += [(source, dst, False, "pivot") for dst in sinks]
            tries += [(self._tow_out_source(a.node), dst, False, "") for dst in sinks]
        found, mode = next(((r, m) for src, dst, restricted, m in tries
                            if (r := self._search(src, dst, weight_for(restricted))) is not None), (None, ""))
        if found is None:
            raise InputError(
                f"no feasible route from {start!r} to {goal!r}: no sequence of turns within "
                f"{self.max_turn_deg:g}° at radius {self.turn_radius_m:g} m joins them"
            )
        return self._route(start, goal, a, b, found[1], allowed, pivot=mode == "pivot")

    def _route(self, start: str, goal: str, a: Place, b: Place, path: list, allowed: set[str], *,
               pivot: bool = False) -> Route:
        """The Route of a turn-graph path: nodes, manoeuvres and the waypoints the reference follows.
        pivot: the path leaves the stand along a spur its parked heading cannot join (see plan)."""
        heads = [self.graph.nodes[n]["edge"][1] for n in path[1:-1]]
        manoeuvres = []
        start_theta = self._stand_theta(a.node)
        if pivot:
            here, there = self.airport.xy(a.node), self.airport.xy(heads[0])
            parked = start_theta if start_theta is not None else _direction(here, there)
            manoeuvres.append(Manoeuvre(
                "pivot", (a.node,), (self._label(a.node),), np.array([here]), self.pushback_radius_m, parked,
                _direction(here, there), "neither a forward exit nor a pushback keeps the turn rules",
            ))
            start_theta = None  # the run starts after the pivot, facing the spur
        if path[0][0] == "tow_out":
            j = self.graph.edges[path[0], path[1]]["tow_out"]
            here, there = self.airport.xy(a.node), self.airport.xy(j)
            parked = start_theta if start_theta is not None else _direction(here, there)
            manoeuvres.append(Manoeuvre(
                "tow_out", (a.node, j), (self._label(a.node), self._label(j)), np.array([here, there]),
                self.pushback_radius_m, parked, _direction(there, self.airport.xy(heads[0])),
                "neither a forward exit, a pushback nor a pivot keeps the turn rules",
            ))
            heads = [j] + heads
            start_theta = None  # the run starts where the tug leaves it
        if path[0][0] == "pushback":
            push_nodes, push_xy, end_theta = self.graph.edges[path[0], path[1]]["pushback"]
            nodes = list(push_nodes) + heads
            first = len(push_nodes) - 1
            if start_theta is None:  # no heading in the data: parked nose-in, facing away from its route
                start_theta = math.remainder(_direction(push_xy[0], push_xy[1]) + math.pi, 2 * math.pi)
            reason = ("the source marks its pushback route" if self._marked_pushback(a.node)
                      else "it is parked facing away from its exits" if self._stand_theta(a.node) is not None
                      else "no forward route keeps the turn rules")
            manoeuvres.append(Manoeuvre("pushback", tuple(push_nodes), tuple(self._label(i) for i in push_nodes),
                                        push_xy, self.pushback_radius_m, start_theta, end_theta, reason))
            taxi_head = [push_xy[-1]]
        else:
            nodes = [a.node] + heads
            first = 1 if path[0][0] == "tow_out" else 0
            taxi_head = []
        last = len(nodes)
        goal_theta = None
        if path[-1][0] == "tow_in":
            nodes.append(b.node)
            j = nodes[-2]
            arrive = _direction(self.airport.xy(nodes[-3]), self.airport.xy(j)) if len(nodes) > 2 else start_theta
            goal_theta = self._stand_theta(b.node)
            end_theta = (goal_theta if goal_theta is not None
                         else _direction(self.airport.xy(j), self.airport.xy(b.node)))
            manoeuvres.append(Manoeuvre(
                "tow_in", (j, b.node), (self._label(j), self._label(b.node)),
                np.array([self.airport.xy(j), self.airport.xy(b.node)]), self.turn_radius_m,
                arrive if arrive is not None else end_theta, end_theta,
                "no route arrives nose-in" if goal_theta is not None else "no taxi route keeps the turn rules into it",
            ))
        elif path[-1][0] == "park":
            goal_theta = self._stand_theta(b.node)
        xy = np.array([self.airport.xy(i) for i in nodes])
        taxi = xy[first:last]
        waypoints = self._taxi_waypoints(taxi, taxi_head, start_theta if first == 0 else None, goal_theta
                                         if path[-1][0] == "park" else None)
        push_len = sum(m.length_m for m in manoeuvres)
        length = push_len + float(np.sum(np.linalg.norm(np.diff(waypoints, axis=0), axis=1)))
        und_nodes, und_length = self._undirected_path(a.node, b.node)
        why = self._why(nodes, und_nodes, und_length, allowed, b.takeoff_theta)
        plain = len(waypoints) == len(taxi) and np.allclose(waypoints, taxi)
        return Route(
            start=start, goal=goal, nodes=nodes, names=[self._label(i) for i in nodes], xy=xy,
            length_m=length, turn_angles_deg=np.degrees(turn_angles(taxi)).tolist() if len(taxi) > 2 else [],
            turn_radius_m=self.turn_radius_m, max_turn_deg=self.max_turn_deg,
            undirected_nodes=und_nodes, undirected_length_m=und_length, why=why,
            takeoff_theta=b.takeoff_theta, allowed_runways=frozenset(allowed),
            taxi_span=(first, last), manoeuvres=manoeuvres, start_theta=start_theta, goal_theta=goal_theta,
            taxi_waypoints=None if plain else waypoints,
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

    def _taxi_waypoints(self, taxi: np.ndarray, head: list, start_theta: float | None,
                        goal_theta: float | None) -> np.ndarray:
        """The taxi nodes' positions with a pushback's end point before them and the corners that join a
        stand's parked heading at the start and at the goal, each kept only when the fillets still fit."""
        waypoints = np.vstack(head + [taxi]) if head else taxi
        if head and np.linalg.norm(waypoints[1] - waypoints[0]) < 1e-6:
            waypoints = waypoints[1:]
        for at_start, theta in ((True, start_theta), (False, goal_theta)):
            if theta is None:
                continue
            if at_start:
                corner = _heading_corner(waypoints[0], theta, waypoints[1], self.turn_radius_m)
                candidate = None if corner is None else np.vstack([waypoints[:1], corner, waypoints[1:]])
            else:
                corner = _heading_corner(waypoints[-1], theta + math.pi, waypoints[-2], self.turn_radius_m)
                candidate = None if corner is None else np.vstack([waypoints[:-1], corner, waypoints[-1:]])
            if candidate is not None and _fits(candidate, self.turn_radius_m):
                waypoints = candidate
        return waypoints

    # -- stands ------------------------------------------------------------------------------------
    def _is_stand(self, node_id: str) -> bool:
        return self.airport.nodes[node_id].kind.is_stand

    def _stand_theta(self, node_id: str) -> float | None:
        """A stand's parked heading as a math angle [rad]; None for other nodes and stands without one."""
        node = self.airport.nodes[node_id]
        if not node.kind.is_stand or node.heading_deg is None or not math.isfinite(node.heading_deg):
            return None
        return math.remainder(float(heading_to_theta(node.heading_deg % 360.0)), 2 * math.pi)

    def _marked_pushback(self, node_id: str) -> bool:
        return any(e.pushback for _, e in self._links.get(node_id, ()))

    def _forward_exits(self, node_id: str) -> set[str] | None:
        """Neighbours a stand can roll out to forward (None: not a stand, any first edge). With a parked
        heading: the spurs within FORWARD_EXIT_MAX_DEG of it that a fillet of radius q from that heading
        joins; without: every edge the source does not mark as a pushback route."""
        if not self._is_stand(node_id):
            return None
        theta = self._stand_theta(node_id)
        here = self.airport.xy(node_id)
        limit = math.radians(FORWARD_EXIT_MAX_DEG)
        exits = set()
        for j, e in self._links.get(node_id, ()):
            if theta is None:
                if not e.pushback:
                    exits.add(j)
            elif _joins(here, theta, self.airport.xy(j), self.turn_radius_m, limit):
                exits.add(j)
        return exits

    def _pushback_paths(self, stand: str) -> list[list[str]]:
        """Node paths a tug may push the aircraft along: the source's pushback route (its pushback edges,
        not through other stands) to each of its nodes up to the first that joins the taxi network (the
        source's pushback point); else each spur."""
        links = self._links.get(stand, ())
        if not any(e.pushback for _, e in links):
            return [[stand, j] for j, _ in links]
        joins = {n for n in self._links if not self._is_stand(n)
                 and any(not e.pushback and not self._is_stand(m) for m, e in self._links[n])}
        sub = nx.Graph()
        sub.add_node(stand)
        for n, around in self._links.items():
            for m, e in around:
                if e.pushback and (n == stand or not self._is_stand(n)) and (m == stand or not self._is_stand(m)):
                    sub.add_edge(n, m, weight=float(np.linalg.norm(self.airport.xy(n) - self.airport.xy(m))))
        # every node up to the first join: the tug may leave the aircraft before the source's pushback
        # point (routes such as KLAF's THgr_2-3 push back past a node and then taxi forward to it)
        paths = nx.single_source_dijkstra_path(sub, stand, weight="weight")
        return [p for n, p in paths.items() if len(p) > 1 and not any(k in joins for k in p[1:-1])]

    def _pushback_source(self, stand: str):
        """("pushback", S) → each first taxi move out of a pushback point, with the pushback in the arc's
        "pushback" attribute: (nodes, waypoints [m], heading at the end [rad])."""
        key = ("pushback", stand)
        if key in self._stand_sources:
            return key
        q, limit = self.pushback_radius_m, math.radians(self.max_turn_deg) + 1e-12
        theta = self._stand_theta(stand)
        best: dict = {}
        for nodes in self._pushback_paths(stand):
            pts = [self.airport.xy(i) for i in nodes]
            off = None if theta is None else _angle(_direction(pts[0], pts[1]), theta + math.pi)
            if off is not None and off >= _ALIGNED_RAD:
                # the tug's path leaves along the parked heading reversed and turns onto the route; where
                # that turn does not fit, the tug turns the aircraft as it starts (the towing law's heading
                # term), but not towards a route ahead of the aircraft, away from which it would push
                corner = _heading_corner(pts[0], theta + math.pi, pts[1], q)
                if corner is not None and _fits(np.array([pts[0], corner] + pts[1:]), q):
                    pts = [pts[0], corner] + pts[1:]
                elif off > math.pi / 2:
                    continue
            p, arrive = pts[-1], _unit(pts[-1] - pts[-2])
            along = float(np.sum(np.linalg.norm(np.diff(pts, axis=0), axis=1)))
            starts = self.graph.successors(("start", nodes[-1])) if ("start", nodes[-1]) in self.graph else ()
            for first in starts:
                n = self.graph.nodes[first]["edge"][1]
                if n in nodes or self._is_stand(n):
                    continue
                leg = _unit(self.airport.xy(n) - p)
                swing = _angle(math.atan2(arrive[1], arrive[0]), math.atan2(-leg[1], -leg[0]))
                if swing > limit:
                    continue
                beyond = q * math.tan(swing / 2) + PUSHBACK_STRAIGHT_M
                waypoints = np.array(pts + [p - leg * beyond])
                if not _fits(waypoints, q):
                    continue
                d = self.graph.edges[("start", nodes[-1]), first]
                w = d["weight"] + along + 2 * beyond
                if first not in best or w < best[first]["weight"]:
                    best[first] = {**d, "weight": w,
                                   "pushback": (tuple(nodes), waypoints, math.atan2(leg[1], leg[0]))}
        self.graph.add_node(key)
        self.graph.add_edges_from((key, first, data) for first, data in best.items())
        self._stand_sources[key] = key
        return key

    def _tow_out_source(self, stand: str):
        """("tow_out", S) → each first taxi move out of a neighbour J of S (not back to S, not into a stand),
        with J in the arc's "tow_out" attribute; weight: the spur's length plus the first edge's."""
        key = ("tow_out", stand)
        if key not in self._stand_sources:
            arcs = []
            for j, _ in self._links.get(stand, ()):
                spur = float(np.linalg.norm(self.airport.xy(j) - self.airport.xy(stand)))
                starts = self.graph.successors(("start", j)) if ("start", j) in self.graph else ()
                for first in starts:
                    n = self.graph.nodes[first]["edge"][1]
                    if n != stand and not self._is_stand(n):
                        d = self.graph.edges[("start", j), first]
                        arcs.append((key, first, {**d, "weight": d["weight"] + spur, "tow_out": j}))
            self.graph.add_node(key)
            self.graph.add_edges_from(arcs)
            self._stand_sources[key] = key
        return key

    def _park_sink(self, stand: str):
        """("park", S): reached from arrivals at S within PARK_HEADING_MAX_DEG of its parked heading that a
        fillet of radius q turns onto it."""
        key = ("park", stand)
        if key not in self._stand_sources:
            theta = self._stand_theta(stand)
            here = self.airport.xy(stand)
            limit = math.radians(PARK_HEADING_MAX_DEG)
            arcs = [(g, key, {"weight": 0.0, "turn_deg": 0.0, "runway": None})
                    for g in self._arrivals.get(stand, ())
                    if _joins(here, theta + math.pi, self.airport.xy(self.graph.nodes[g]["edge"][0]),
                              self.turn_radius_m, limit)]
            self.graph.add_node(key)
            self.graph.add_edges_from(arcs)
            self._stand_sources[key] = key
        return key

    def _tow_in_sink(self, stand: str):
        """("tow_in", S): reached from every arrival at a neighbour J of S not coming from S; weight |J S|."""
        key = ("tow_in", stand)
        if key not in self._stand_sources:
            arcs = []
            for j, _ in self._links.get(stand, ()):
                spur = float(np.linalg.norm(self.airport.xy(j) - self.airport.xy(stand)))
                for last in self._arrivals.get(j, ()):
                    if self.graph.nodes[last]["edge"][0] != stand:
                        arcs.append((last, key, {"weight": spur, "turn_deg": 0.0, "runway": None}))
            self.graph.add_node(key)
            self.graph.add_edges_from(arcs)
            self._stand_sources[key] = key
        return key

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
    """One route query. vehicle: an Aircraft (its [routing] table), (turn_radius_m, max_turn_deg) or
    (turn_radius_m, max_turn_deg, pushback_radius_m). For several queries build a RoutePlanner once."""
    q, max_turn, push = _limits(vehicle)
    return RoutePlanner(airport, q, max_turn, pushback_radius_m=push).plan(start, goal, allow_runways=allow_runways)


def _limits(vehicle) -> tuple[float, float, float | None]:
    routing = getattr(vehicle, "routing", None)
    if routing is not None:
        return routing.turn_radius_m, routing.max_turn_deg, getattr(routing, "pushback_radius_m", None)
    q, max_turn, *push = vehicle
    return float(q), float(max_turn), (float(push[0]) if push and push[0] is not None else None)


def _unit(v: np.ndarray) -> np.ndarray:
    return v / float(np.linalg.norm(v))


def _direction(a: np.ndarray, b: np.ndarray) -> float:
    """Math angle [rad] of the leg a → b."""
    return math.atan2(float(b[1] - a[1]), float(b[0] - a[0]))


def _angle(a: float, b: float) -> float:
    """|a − b| wrapped to [0, π] [rad]."""
    return abs(math.remainder(a - b, 2 * math.pi))


def _fits(waypoints: np.ndarray, q: float) -> bool:
    """Whether a reference of radius q [m] can be built through the waypoints (fillets fit, no U-turn)."""
    try:
        build_reference(waypoints, q, 1.0)
    except InputError:
        return False
    return True


def _joins(here: np.ndarray, theta: float, there: np.ndarray, q: float, limit: float) -> bool:
    """Whether a leg from here along heading θ [rad] reaches there: within limit [rad] of the leg
    here → there, and along it or joined to it by a fillet of radius q [m] (_heading_corner)."""
    off = _angle(_direction(here, there), theta)
    return off <= limit and (off < _ALIGNED_RAD or _heading_corner(here, theta, there, q) is not None)


def _heading_corner(start: np.ndarray, theta: float, target: np.ndarray, q: float) -> np.ndarray | None:
    """The corner V = start + λ e(θ) such that a fillet of radius q [m] at V leaves start exactly along
    heading θ [rad] and heads straight for target: λ = q tan(Δ/2), Δ the turn at V (a turn-then-straight
    path). None when start already points at target, or target is inside the turning circle."""
    u = np.array([math.cos(theta), math.sin(theta)])
    if _angle(_direction(start, target), theta) < _ALIGNED_RAD:
        return None

    def gap(lam: float) -> float:
        v = start + lam * u
        turn = _angle(_direction(v, target), theta)
        return lam - q * math.tan(min(turn, math.pi - 1e-9) / 2)

    reach = float(np.linalg.norm(target - start)) + 2 * q
    steps = np.linspace(0.0, reach, 401)
    lo = 0.0
    for hi in steps[1:]:
        if gap(hi) >= 0:
            break
        lo = hi
    else:
        return None
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if gap(mid) < 0 else (lo, mid)
    corner = start + hi * u
    return corner if float(np.linalg.norm(target - corner)) > hi else None
